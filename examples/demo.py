"""The demo: seam the pipe faces of a small piping assembly.

Run from the repository root::

    python examples/demo.py --out out

It builds the ``cad_fixtures`` demo assembly (a flange plate with a bent pipe
fused on it and a separate hollow elbow pipe), writes ``out/demo_input.step``,
runs the same code path as ``pipeseam seam`` to write ``out/demo_seamed.step``
and ``out/demo_report.json``, draws ``out/demo_seams.png`` (pipe faces coloured, seams
thick), and prints a short summary.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # cad_fixtures lives in the repo

from cad_fixtures import demo_assembly  # noqa: E402
from pipeseam.cli import seam_file  # noqa: E402
from pipeseam.occ import read_shape, write_shape  # noqa: E402
from pipeseam.render import render_seams  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output directory (default: out)")
    ap.add_argument("--mode", choices=("split", "seam"), default="split")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    src = write_shape(demo_assembly().shape, out / "demo_input.step")
    report, timings = seam_file(src, out / "demo_seamed.step", out / "demo_report.json",
                                mode=args.mode)
    picture = render_seams(read_shape(src), report, out / "demo_seams.png")
    total = time.perf_counter() - t0

    faces = report["faces"]
    rows = [
        ("faces", str(len(faces))),
        ("pipe faces", str(sum(f["role"] == "pipe" for f in faces))),
        ("seams written", str(sum(len(f["seams"]) for f in faces))),
        ("mode", report["mode"]),
        ("valid", str(report["valid"])),
        ("time (s)", f"{total:.1f}"),
    ]
    width = max(len(k) for k, _ in rows)
    print(f"pipeseam demo -> {out / 'demo_seamed.step'}, {picture}")
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")
    if report["note"]:
        print(f"  note: {report['note']}")
    return 0 if report["valid"] else 1


if __name__ == "__main__":
    sys.exit(main())
