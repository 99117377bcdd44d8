"""``--jobs``: one model's groups of pipe faces solved side by side.

Run from the repository root::

    python benchmarks/bench_parallel.py [--jobs 1 2] [--pipes 10] [--repeat 1]

Seams ``pipe_rack_50`` (10 separate U-shaped pipes, 50 pipe faces, 10 groups) with each
``--jobs`` value in one run and prints the wall-clock seconds per stage, the speed-up over
the first value, and whether the reports are byte-identical (timings are not in them).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cad_fixtures import pipes  # noqa: E402
from pipeseam.occ.pipeline import run_pipeline  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--pipes", type=int, default=10, help="U-pipes (5 pipe faces each)")
    ap.add_argument("--repeat", type=int, default=1, help="fastest of this many runs")
    args = ap.parse_args(argv)
    fx = pipes.pipe_rack(args.pipes)
    rows, reports = [], {}
    for jobs in args.jobs:
        best = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = run_pipeline(fx.shape, jobs=jobs)
            wall = time.perf_counter() - t0
            if best is None or wall < best[0]:
                best = (wall, res)
        wall, res = best
        reports[jobs] = json.dumps(res.report, sort_keys=True, default=str)
        seamed = sum(f["role"] == "pipe" and bool(f["seams"]) for f in res.report["faces"])
        rows.append((jobs, wall, res.timings, seamed))
    base = rows[0][1]
    print(f"{fx.name}: {fx.notes}")
    print("| jobs | wall s | speed-up | recognition s | tessellation s (with refinement) "
          "| solving s | writeback s | pipe faces seamed | report as jobs="
          f"{args.jobs[0]} |")
    print("|---|---|---|---|---|---|---|---|---|")
    for jobs, wall, t, seamed in rows:
        same = reports[jobs] == reports[args.jobs[0]]
        print(f"| {jobs} | {wall:.2f} | {base / wall:.2f}x | {t['recognition']:.2f} | "
              f"{t['tessellation']:.2f} | {t['solving']:.2f} | {t['writeback']:.2f} | "
              f"{seamed} | {'identical' if same else 'DIFFERENT'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
