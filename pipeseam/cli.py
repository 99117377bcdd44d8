"""The ``pipeseam`` command line tool.

::

    pipeseam seam INPUT -o OUTPUT [--report REPORT.json] [--mode split|seam]
                  [--method continuous|edge|dijkstra] [--tolerance T] [--no-groups]
                  [--jobs N] [--quiet]
    pipeseam mesh INPUT -o OUTPUT.msh|.vtk|.inp [--size H] [--min-around N]
                  [--report REPORT.json] [--png PICTURE.png] [--quiet]
    pipeseam seam|mesh INPUT... -o OUTDIR/ [--jobs N] [--scheduler ADDRESS] [...]

Several inputs, or an output that is a folder (an existing one, or a name ending in
``/``), make a batch (:mod:`pipeseam.batch`): one output and one report per input in
the folder, and ``summary.json``; ``--jobs`` files side by side (default: the cores),
``--scheduler`` on a Dask cluster.  With one input, ``--jobs`` solves the model's
groups of pipe faces side by side (the same result for every value).

Exit status 0 on success, 1 when some files of a batch failed (each is named), 2 on
bad input (a one-line ``pipeseam: error: ...`` message on stderr, no traceback), 130
when interrupted (Ctrl-C).  Numeric options
must be positive finite numbers (checked by :mod:`pipeseam._options`, as in the Python
API); outputs may not overwrite the input; every file is written atomically, so a
failure or an interrupt leaves no half-written output.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from . import _options

__all__ = ["main", "seam_file"]

EXIT_OK = 0
EXIT_SOME_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse's own convention)
        self.exit(EXIT_BAD_INPUT, f"pipeseam: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="pipeseam",
                description="Axially aligned seams on the pipe faces of B-rep models.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("seam", help="seam every pipe face of a STEP/BREP model")
    s.add_argument("inputs", nargs="+", metavar="input",
                   help="input model(s) (.step, .stp, .brep)")
    s.add_argument("-o", "--output", required=True,
                   help="output model (.step, .stp, .brep), or a folder for a batch")
    s.add_argument("--report", help="write the JSON report here")
    s.add_argument("--mode", choices=("split", "seam"), default="split",
                   help="split: cut pipe faces into 4-sided patches (default); "
                        "seam: one seam edge per pipe face")
    s.add_argument("--method", choices=("continuous", "edge", "edge-paper", "dijkstra"),
                   default="continuous", help="seam method (default: continuous)")
    s.add_argument("--tolerance", type=_options.cli_number("tolerance"), default=None,
                   help="write-back tolerance in model units (default 1e-3 of the largest solid's size)")
    s.add_argument("--linear-deflection", type=_options.cli_number("linear deflection"),
                   default=None,
                   help="tessellation chordal tolerance (default 1e-3 of the largest solid's size)")
    s.add_argument("--angular-deflection",
                   type=_options.cli_number("angular deflection", _options.angle), default=None,
                   help="tessellation angular tolerance in radians (default ~48 nodes/circle)")
    s.add_argument("--no-groups", action="store_true",
                   help="seam every pipe face on its own (default: connected faces as "
                        "groups, their seams meeting on the shared loops)")
    _parallel_options(s)
    s.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    m = sub.add_parser("mesh", help="seam a model and mesh it with gmsh (structured quads)")
    m.add_argument("inputs", nargs="+", metavar="input",
                   help="input model(s) (.step, .stp, .brep)")
    m.add_argument("-o", "--output", required=True,
                   help="output mesh (.msh, .vtk, .inp, ...), or a folder for a batch")
    m.add_argument("--format", default=".msh",
                   help="mesh format (extension) of a batch's outputs (default .msh)")
    m.add_argument("--size", type=_options.cli_number("size"), default=None,
                   help="element size in model units (default 1/40 of the model size)")
    m.add_argument("--min-around", type=float, default=8, metavar="N",
                   help="fewest elements around a pipe face (default 8): used where the "
                        "size gives fewer, and the report says so")
    m.add_argument("--volume", action="store_true",
                   help="also mesh the solids: hexahedra on pipe-like solids (hollow pipes "
                        "in layers, rods as O-grids), tetrahedra on the others")
    m.add_argument("--layers", type=_options.cli_number("layers", _options.count),
                   default=None, metavar="N",
                   help="with --volume: elements through a hollow pipe's wall (default from "
                        "the size, at least 2)")
    m.add_argument("--only-hex", action="store_true",
                   help="with --volume: leave the solids that are not pipe-like unmeshed")
    m.add_argument("--report", help="write the JSON mesh report here")
    m.add_argument("--png", help="write a picture of the mesh here")
    _parallel_options(m)
    m.add_argument("-q", "--quiet", action="store_true", help="no summary")
    return p


def _parallel_options(p: argparse.ArgumentParser) -> None:
    from ._options import default_jobs

    p.add_argument("--jobs", type=_options.cli_number("jobs", _options.count), default=None,
                   metavar="N", help=f"processes (default: the cores, {default_jobs()} here)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run the batch on this Dask scheduler (tcp://host:8786); needs "
                        "pipeseam[cluster] and paths every worker can see")


def _is_batch(args) -> bool:
    out = args.output
    return (len(args.inputs) > 1 or args.scheduler is not None or out.endswith(("/", "\\"))
            or Path(out).is_dir())


def _batch_command(args) -> int:
    """``pipeseam seam|mesh INPUT... -o OUTDIR/``: see :mod:`pipeseam.batch`."""
    from ._options import default_jobs
    from .batch import run_batch
    from .errors import MissingDependencyError, PipeseamError

    for flag in ("report", "png"):
        if getattr(args, flag, None):
            print(f"pipeseam: error: --{flag} names one file: a batch writes a report per "
                  "input into the output folder", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.command == "mesh" and (args.volume or args.only_hex or args.layers is not None):
        print("pipeseam: error: --volume, --layers and --only-hex mesh one input (not a "
              "batch)", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.command == "seam":
        options = {"mode": args.mode, "method": args.method, "tolerance": args.tolerance,
                   "linear_deflection": args.linear_deflection,
                   "angular_deflection": args.angular_deflection,
                   "groups": not args.no_groups}
    else:
        options = {"size": args.size, "min_around": args.min_around}

    def line(row: dict) -> None:
        if not args.quiet or not row["ok"]:  # a failed file is named also with --quiet
            what = "ok" if row["ok"] else f"FAILED: {row['error'] or 'see its report'}"
            print(f"pipeseam: {row['input']}: {what} ({row['seconds']:.1f} s)", file=sys.stderr)

    try:
        summary = run_batch(args.command, args.inputs, args.output, options=options,
                            jobs=args.jobs or default_jobs(), scheduler=args.scheduler,
                            mesh_format=getattr(args, "format", ".msh"), on_row=line)
    except (MissingDependencyError, PipeseamError, OSError) as exc:
        print(f"pipeseam: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    n, bad = len(summary["files"]), len(summary["failed"])
    if not args.quiet or bad:
        print(f"pipeseam: {n - bad} of {n} files done in {summary['seconds']:.1f} s "
              f"({summary['where']}); summary in {Path(args.output) / 'summary.json'}",
              file=sys.stderr)
    return EXIT_SOME_FAILED if bad else EXIT_OK


class _RichProgress:
    """A rich progress bar on stderr, one task per stage."""

    def __init__(self):
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

        self.bar = Progress(TextColumn("{task.description:<22}"), BarColumn(),
                            MofNCompleteColumn(), console=Console(stderr=True), transient=True)
        self.tasks: dict[str, int] = {}
        self.names = {"tessellate": "tessellating", "solve": "solving seams",
                      "write": "writing seams back"}

        self.started = False

    def close(self) -> None:
        """Remove the bar (it is shown from the first update on)."""
        if self.started:
            self.bar.stop()
            self.started = False

    def __call__(self, stage: str, done: int, total: int) -> None:
        if not self.started:
            if stage != "solve" or total < 2:  # a bar only for models with several faces
                return
            self.bar.start()
            self.started = True
        if stage not in self.tasks:
            self.tasks[stage] = self.bar.add_task(self.names.get(stage, stage), total=total)
        self.bar.update(self.tasks[stage], completed=done, total=max(total, 1))


def seam_file(
    input_path: str | Path,
    output_path: str | Path,
    report_path: str | Path | None = None,
    *,
    mode: str = "split",
    method: str = "continuous",
    tolerance: float | None = None,
    linear_deflection: float | None = None,
    angular_deflection: float | None = None,
    progress=None,
    groups: bool = True,
    jobs: int = 1,
) -> tuple[dict, dict]:
    """Read a model, seam it, write the output (and the report); the CLI's code path.

    ``jobs``: processes solving the model's groups side by side (the same result for
    every value: :func:`pipeseam.occ.grouping.solve_groups`).

    Returns
    -------
    report : dict
        The report, with ``input`` and ``output`` set to the paths, and ``roundtrip``:
        how the output file re-reads compared with the shape in memory
        (:meth:`pipeseam.occ.roundtrip.RoundTrip.to_dict`; ``ok`` false means the file
        is invalid or differs even after healing, ``note`` says how).
    timings : dict
        Seconds for "reading", "tessellation", "solving", "writeback", "writing" (with
        the re-read check), "total".

    Raises
    ------
    pipeseam.errors.OptionError
        A numeric option is not a positive finite number (see :mod:`pipeseam._options`).
    pipeseam.errors.PathError
        The output or the report would overwrite the input (or each other), or their
        folder is missing or not writable; raised before the model is read.
    pipeseam.occ.BRepError
        Unreadable input, unknown extension, no faces, or the output cannot be written.
    """
    from .occ.io import read_shape
    from .occ.pipeline import run_pipeline
    from .occ.roundtrip import check_file, write_checked

    t0 = time.perf_counter()
    output_path = Path(output_path)
    from .occ.io import _kind

    _kind(output_path)  # reject an unknown output extension before the work
    opts = _options.seam_options({"tolerance": tolerance, "linear_deflection": linear_deflection,
                                  "angular_deflection": angular_deflection})
    jobs = _options.count("jobs", jobs)
    _options.check_outputs([input_path], [("output", output_path), ("report", report_path)])
    shape = read_shape(input_path)
    t1 = time.perf_counter()
    res = run_pipeline(shape, mode=mode, method=method, progress=progress, groups=groups,
                       jobs=jobs, **opts)
    t2 = time.perf_counter()
    unchanged = res.shape.IsSame(shape) and not any(f["seams"] for f in res.report["faces"])
    if unchanged and _kind(Path(input_path)) == _kind(output_path):
        # nothing was seamed: the output is the input file itself, byte for byte
        with _options.atomic_output(output_path) as tmp:
            shutil.copyfile(input_path, tmp)
        roundtrip = check_file(output_path, shape)
    else:
        # written, re-read and compared with the shape in memory; healed where they differ
        roundtrip = write_checked(res.shape, output_path, valid=bool(res.report["valid"]), jobs=jobs)
    report = dict(res.report)
    report["input"], report["output"] = str(input_path), str(output_path)
    report["roundtrip"] = roundtrip.to_dict()
    report = {k: report[k] for k in ("input", "output", "valid", "mode", "method", "note",
                                     "groups", "faces", "roundtrip")}
    if report_path is not None:
        _options.atomic_write_text(report_path, json.dumps(report, indent=1))
    t3 = time.perf_counter()
    timings = {"reading": t1 - t0, **res.timings, "writing": t3 - t2, "total": t3 - t0}
    return report, timings


def _summary(report: dict, seconds: float) -> str:
    faces = report["faces"]
    pipes = sum(f["role"] == "pipe" for f in faces)
    seamed = sum(bool(f["seams"]) for f in faces)
    line = (f"pipeseam: {len(faces)} faces, {pipes} pipe faces, {seamed} seamed "
            f"({report['mode']}), valid: {report['valid']}, {seconds:.1f} s -> {report['output']}")
    line += f"\npipeseam: {report['note']}" if report.get("note") else ""
    rt = report.get("roundtrip") or {}
    if rt.get("ok") and rt.get("note"):  # healed, or faces changed within tolerance
        line += f"\npipeseam: {report['output']}: {rt['note']}"
    return line


def _roundtrip_warning(report: dict) -> str | None:
    """One line when the file written does not re-read as the shape in memory."""
    rt = report.get("roundtrip") or {}
    if not rt or rt.get("ok"):
        return None
    return f"pipeseam: warning: {report['output']}: {rt.get('note') or 'differs when re-read'}"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pipeseam`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if _is_batch(args):
            return _batch_command(args)
        args.input = args.inputs[0]
        if args.command == "mesh":
            return _mesh_command(args)
        return _seam_command(args)
    except KeyboardInterrupt:  # outputs are written atomically: nothing half-written is left
        print("pipeseam: interrupted (files are written whole or not at all)", file=sys.stderr)
        return EXIT_INTERRUPTED


def _seam_command(args) -> int:
    """``pipeseam seam``: see :func:`seam_file`."""
    from ._options import default_jobs
    from .errors import MissingDependencyError, PipeseamError

    try:
        from .occ.errors import BRepError
    except MissingDependencyError as exc:
        print(f"pipeseam: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    bar = None
    if not args.quiet:
        try:
            from .occ.io import read_shape  # noqa: F401 - fail early on missing OCP

            # on a terminal only: elsewhere a transient bar leaves blank lines
            bar = _RichProgress() if sys.stderr.isatty() else None
        except ImportError:  # rich missing: no bar
            bar = None
    t0 = time.perf_counter()
    try:
        report, _ = seam_file(args.input, args.output, args.report, mode=args.mode,
                              method=args.method, tolerance=args.tolerance,
                              linear_deflection=args.linear_deflection,
                              angular_deflection=args.angular_deflection,
                              progress=bar, groups=not args.no_groups,
                              jobs=args.jobs or default_jobs())
    except (BRepError, PipeseamError, OSError) as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        print(f"pipeseam: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:  # also on an interrupt
        if bar is not None:
            bar.close()
    if not args.quiet:
        print(_summary(report, time.perf_counter() - t0), file=sys.stderr)
    warning = _roundtrip_warning(report)
    if warning is not None:  # also with --quiet: the file is not what was written
        print(warning, file=sys.stderr)
    return EXIT_OK


def _mesh_command(args) -> int:
    """``pipeseam mesh``: see :func:`pipeseam.meshing.mesh_file`."""
    from .errors import MissingDependencyError, PipeseamError

    try:
        from .meshing import mesh_file, summary_line

        report = mesh_file(args.input, args.output, args.report, size=args.size, png=args.png,
                           min_around=args.min_around, volume=args.volume,
                           layers=args.layers, only_hex=args.only_hex)
    except (MissingDependencyError, PipeseamError, OSError) as exc:  # BRepError included
        print(f"pipeseam: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not args.quiet:
        print(summary_line(report), file=sys.stderr)
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
