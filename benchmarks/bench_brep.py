"""Benchmark of the ``pipeseam seam`` code path on B-rep models.

Run from the repository root::

    python benchmarks/bench_brep.py [--mode split|seam] [--repeat N]

For the demo assembly and the 50-pipe-face model (``cad_fixtures.BENCH_FIXTURES``)
it writes the model to a STEP file, then times :func:`pipeseam.cli.seam_file`
(reading, tessellation incl. refinement, seam solving, write-back, writing) and
prints a table (best of ``--repeat`` runs).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cad_fixtures import BENCH_FIXTURES, demo_assembly  # noqa: E402
from pipeseam.cli import seam_file  # noqa: E402
from pipeseam.occ import write_shape  # noqa: E402

COLUMNS = ("reading", "tessellation", "solving", "writeback", "total")


def bench(name: str, shape, mode: str, repeat: int, tmp: Path) -> dict:
    src = write_shape(shape, tmp / f"{name}.step")
    best: dict | None = None
    for _ in range(repeat):
        report, t = seam_file(src, tmp / f"{name}_out.step", mode=mode)
        if best is None or t["total"] < best["total"]:
            best = dict(t)
            best["faces"] = len(report["faces"])
            best["pipe faces"] = sum(f["role"] == "pipe" for f in report["faces"])
            best["seamed"] = sum(bool(f["seams"]) for f in report["faces"])
            best["valid"] = report["valid"]
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="time the pipeseam seam code path")
    ap.add_argument("--mode", choices=("split", "seam"), default="split")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    models = {"demo_assembly": demo_assembly().shape}
    for name, gen in BENCH_FIXTURES.items():
        models[name] = gen().shape
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, shape in models.items():
            rows.append((name, bench(name, shape, args.mode, args.repeat, Path(tmp))))
    head = ["model"] + [f"{c} s" for c in COLUMNS] + ["faces", "pipe faces", "seamed", "valid"]
    table = [[name] + [f"{r[c]:.2f}" for c in COLUMNS]
             + [str(r["faces"]), str(r["pipe faces"]), str(r["seamed"]), str(r["valid"])]
             for name, r in rows]
    widths = [max(len(h), *(len(row[i]) for row in table)) for i, h in enumerate(head)]
    print(f"mode: {args.mode}")
    print("| " + " | ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)) + " |")
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for row in table:
        print("| " + " | ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
