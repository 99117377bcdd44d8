"""Many files in one run: ``pipeseam seam a.step b.step -o OUTDIR/`` (and ``pipeseam mesh``).

Each input ``NAME.EXT`` gives ``OUTDIR/NAME.EXT`` (``seam``; ``mesh``: ``OUTDIR/NAME`` with
the mesh format's extension) and its report ``OUTDIR/NAME.json``; ``OUTDIR/summary.json``
lists every file (its outputs, whether it worked, the error if not, the seconds, the pipe
faces seamed).  A file that fails is recorded and the others go on.

Where the files run:

- here, one after the other (``jobs=1``), each file's groups solved with ``jobs``
  processes when there is one file;
- side by side in ``jobs`` local processes (several files);
- as tasks on a Dask cluster (``scheduler``: the address of a ``distributed`` scheduler,
  e.g. ``tcp://10.0.0.5:8786``, or a ``distributed.Client``).  The workers read the inputs
  and write the outputs themselves, so every worker must see the same paths (a shared
  file system); their reports come back to the client, which writes the summary.

The results do not depend on where the files ran (reports are identical but for their
timings).
"""

from __future__ import annotations

import json
import multiprocessing
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from . import _options
from .errors import MissingDependencyError, PathError, PipeseamError

__all__ = ["KINDS", "plan", "run_batch", "run_one"]

KINDS = ("seam", "mesh")


def plan(kind: str, inputs: Sequence[str | Path], outdir: str | Path,
         mesh_format: str = ".msh") -> list[tuple[Path, Path, Path]]:
    """``(input, output, report)`` for each input; a :class:`PathError` when two inputs
    would write the same output or an output would overwrite an input."""
    if kind not in KINDS:
        raise PipeseamError(f"batch kind must be one of {KINDS}, got {kind!r}")
    if not inputs:
        raise PathError("no input files")
    outdir = Path(outdir)
    rows, seen = [], {}
    for src in map(Path, inputs):
        ext = src.suffix if kind == "seam" else mesh_format
        out = outdir / f"{src.stem}{ext}"
        if src.stem in seen or src.stem == "summary":
            other = seen.get(src.stem, "the batch summary")
            raise PathError(f"{src} and {other} would both write {outdir / src.stem}.*: "
                            "rename one of them")
        seen[src.stem] = src
        rows.append((src, out, outdir / f"{src.stem}.json"))
    outputs = [(f"output of {r[0].name}", r[1]) for r in rows]
    outputs += [(f"report of {r[0].name}", r[2]) for r in rows]
    outputs.append(("summary", outdir / "summary.json"))
    _options.check_outputs([r[0] for r in rows], outputs,
                           make_folders=[label for label, _ in outputs])
    return rows


def run_one(kind: str, src: str | Path, out: str | Path, report: str | Path,
            options: dict[str, Any] | None = None) -> dict:
    """Seam or mesh one file; a summary row (errors are recorded, not raised)."""
    options = dict(options or {})
    t0 = time.perf_counter()
    row: dict[str, Any] = {"input": str(src), "output": str(out), "report": str(report),
                           "ok": False, "error": None}
    try:
        if kind == "seam":
            from .cli import seam_file

            rep, _ = seam_file(src, out, report, **options)
            faces = rep["faces"]
            row["pipe_faces"] = sum(f["role"] == "pipe" for f in faces)
            row["seamed"] = sum(f["role"] == "pipe" and bool(f["seams"]) for f in faces)
            row["valid"] = bool(rep["valid"])
            row["file_ok"] = bool(rep["roundtrip"]["ok"])
            row["ok"] = row["valid"] and row["file_ok"]
        else:
            from .meshing import mesh_file

            rep = mesh_file(src, out, report, **options)
            row["ok"] = True
            row["elements"] = rep.get("elements", rep.get("n_elements"))
    except (PipeseamError, OSError, ValueError) as exc:  # BRepError is a PipeseamError
        row["error"] = " ".join(str(exc).split()) or type(exc).__name__
    row["seconds"] = time.perf_counter() - t0
    return row


def _local(kind, rows, options, jobs, on_row):
    if jobs <= 1 or len(rows) == 1:
        if len(rows) == 1 and kind == "seam":
            options = {**options, "jobs": jobs}  # one file: its groups side by side
        for src, out, rep in rows:
            on_row(run_one(kind, src, out, rep, options))
        return
    # fresh processes (spawn): a fork would inherit OCCT's thread pool from this process,
    # which deadlocks the child's parallel BRepMesh
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, len(rows)), mp_context=ctx) as ex:
        futs = [ex.submit(run_one, kind, src, out, rep, options) for src, out, rep in rows]
        for fut in as_completed(futs):
            on_row(fut.result())


def _dask(kind, rows, options, scheduler, on_row):
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError as exc:
        raise MissingDependencyError(
            "--scheduler needs Dask distributed: pip install 'pipeseam[cluster]'") from exc
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        futs = [client.submit(run_one, kind, str(src), str(out), str(rep), options, pure=False)
                for src, out, rep in rows]
        for fut in dask_completed(futs):
            on_row(fut.result())
    finally:
        if client is not scheduler:
            client.close()


def run_batch(kind: str, inputs: Sequence[str | Path], outdir: str | Path, *,
              options: dict[str, Any] | None = None, jobs: int = 1, scheduler: Any = None,
              mesh_format: str = ".msh",
              on_row: Callable[[dict], None] | None = None) -> dict:
    """Seam or mesh every input into ``outdir`` (see the module docstring).

    Parameters
    ----------
    kind : {"seam", "mesh"}
    inputs : paths of the models
    outdir : the output folder (made if missing)
    options : keyword arguments of :func:`pipeseam.cli.seam_file` or
        :func:`pipeseam.meshing.mesh_file` (checked here, before any work)
    jobs : local processes
    scheduler : a Dask scheduler address or ``distributed.Client``; ``None``: local
    mesh_format : the mesh files' extension (``mesh``)
    on_row : called with each file's summary row as it finishes

    Returns
    -------
    dict
        The summary, also written to ``outdir/summary.json``: ``files`` (one row per
        input, in input order), ``ok`` (all worked), ``failed``, ``seconds``, ``where``.
    """
    options = dict(options or {})
    if kind == "seam":
        options.update(_options.seam_options(
            {k: options.get(k) for k in ("tolerance", "linear_deflection", "angular_deflection")}))
    jobs = _options.count("jobs", jobs)
    if kind == "mesh":
        from .meshing import FORMATS

        if mesh_format not in FORMATS:
            raise _options.OptionError(f"mesh format must be one of {', '.join(FORMATS)}, "
                                       f"got {mesh_format!r}")
    outdir = Path(outdir)
    rows = plan(kind, inputs, outdir, mesh_format)
    outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    done: dict[str, dict] = {}

    def record(row: dict) -> None:
        done[row["input"]] = row
        if on_row is not None:
            on_row(row)

    if scheduler is not None:
        _dask(kind, rows, options, scheduler, record)
        where = f"dask scheduler {getattr(scheduler, 'scheduler', scheduler)}"
    else:
        _local(kind, rows, options, jobs, record)
        where = f"local, {jobs} process(es)"
    files = [done[str(src)] for src, _, _ in rows]
    failed = [r["input"] for r in files if not r["ok"]]
    summary = {"kind": kind, "where": where, "ok": not failed, "failed": failed,
               "seconds": time.perf_counter() - t0, "files": files}
    _options.atomic_write_text(outdir / "summary.json", json.dumps(summary, indent=1))
    return summary
