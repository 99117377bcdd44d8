"""Benchmark on real STEP models made in other CAD systems (``tests/data/real``).

Run from the repository root::

    python benchmarks/bench_real.py [--mode split|seam] [--repeat N] [MODEL ...]

One row per model: its faces, its pipe surfaces (faces on one surface merged, those
spanning a full period in one direction with two loops:
:func:`pipeseam.occ.regions.pipe_surfaces`), how many were seamed, and the seconds
spent per stage: reading the STEP file, recognition (merging faces on one surface),
tessellation (with the pipe faces' refinement), solving, write-back, and the
re-read check of the written file (:func:`pipeseam.occ.roundtrip.write_checked`).
The fastest of ``--repeat`` runs is shown; ``--jobs`` (default: the cores, as the
command line) solves the groups side by side. ``cpu s`` is the CPU time over the same stages
(all threads, and the ``--jobs`` worker processes): on a busy machine it tells what the wall-clock total does not.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipeseam._options import default_jobs  # noqa: E402
from pipeseam.occ import faces_of, read_shape  # noqa: E402
from pipeseam.occ.pipeline import run_pipeline  # noqa: E402
from pipeseam.occ.regions import pipe_surfaces  # noqa: E402
from pipeseam.occ.roundtrip import write_checked  # noqa: E402

DATA = ROOT / "tests" / "data" / "real"
STAGES = ("read", "recognition", "tessellation", "solving", "writeback", "reread")


def _cpu() -> float:
    """CPU seconds of this process and of its finished children (the --jobs workers)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def bench(path: Path, mode: str, tmp: Path, jobs: int = 1) -> dict:
    c0 = _cpu()
    t0 = time.perf_counter()
    shape = read_shape(path)
    t_read = time.perf_counter() - t0
    res = run_pipeline(shape, mode=mode, jobs=jobs)
    t1 = time.perf_counter()
    rt = write_checked(res.shape, tmp / f"{path.stem}_out.step", valid=res.report["valid"], jobs=jobs)
    t_check = time.perf_counter() - t1
    cpu = _cpu() - c0
    faces = res.report["faces"]
    surfaces = pipe_surfaces(shape)
    unseamed = [m for m in surfaces if not any(faces[i]["seams"] for i in m)]
    row = {"read": t_read, "reread": t_check, **res.timings}
    row["total"] = sum(row[s] for s in STAGES)
    row["cpu"] = cpu
    row.update(faces=len(faces_of(shape)), surfaces=len(surfaces),
               seamed=len(surfaces) - len(unseamed), valid=res.report["valid"],
               file_ok=rt.ok, notes=sorted({faces[m[0]]["note"] for m in unseamed}))
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="time pipeseam on the real STEP models")
    ap.add_argument("models", nargs="*", help="model names (default: all in tests/data/real)")
    ap.add_argument("--mode", choices=("split", "seam"), default="split")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=default_jobs(),
                    help="processes for the groups (default: the cores, as the command line)")
    args = ap.parse_args(argv)
    names = args.models or sorted(p.stem for p in DATA.glob("*.step"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            runs = [bench(DATA / f"{name}.step", args.mode, Path(tmp), args.jobs)
                    for _ in range(args.repeat)]
            rows.append((name, min(runs, key=lambda r: r["total"])))
    head = (["model", "faces", "pipe surfaces", "seamed"] + [f"{s} s" for s in STAGES]
            + ["total s", "cpu s", "valid", "file re-reads"])
    table = [[name, str(r["faces"]), str(r["surfaces"]), str(r["seamed"])]
             + [f"{r[s]:.2f}" for s in STAGES]
             + [f"{r['total']:.2f}", f"{r['cpu']:.2f}", str(r["valid"]), str(r["file_ok"])]
             for name, r in rows]
    n = sum(r["surfaces"] for _, r in rows)
    s = sum(r["seamed"] for _, r in rows)
    print(f"mode: {args.mode}, jobs: {args.jobs}")
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---" for _ in head) + "|")
    for row in table:
        print("| " + " | ".join(row) + " |")
    print(f"\npipe surfaces seamed: {s} of {n} ({100 * s / max(n, 1):.1f} %)")
    for name, r in rows:
        for note in r["notes"]:
            print(f"  {name}: {note}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
