"""Quad meshes of the fixtures: gmsh alone against gmsh with our seams, side by side.

Run from the repository root::

    python benchmarks/bench_mesh.py [--size-factor F] [--fixtures NAME ...] [--json OUT.json]

For every fixture (``cad_fixtures.FIXTURES``) at the same element size (1/40 of the
model size, times ``--size-factor``):

* **gmsh alone**: the unseamed model, quasi-structured quads (``Mesh.Algorithm = 11``,
  ``Mesh.RecombineAll = 1``);
* **ours**: :func:`pipeseam.mesh`, split-mode seams, transfinite recombined pipe patches
  with globally solved node counts, gmsh quads elsewhere.

Printed per fixture and method: the share of quads on pipe faces, minSICN min / mean on
pipe faces, the share of interior nodes on pipe faces whose valence is not 4, the mean
angle of axial element edges to the axis, elements over requested (area / size**2), and
whether the mesh is conforming.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cad_fixtures import FIXTURES  # noqa: E402
from pipeseam.meshing import mesh  # noqa: E402

HEAD = ("fixture", "method", "quads %", "minSICN min", "mean", "irregular %",
        "axis deg", "elements/req", "conf", "s")


def _row(name: str, method: str, rep: dict, seconds: float) -> tuple:
    p = rep["pipe"]
    q = p["min_sicn"]
    ang = "-" if p["axis_angle_deg"] is None else f"{p['axis_angle_deg']:.2f}"
    return (name, method, f"{100 * (p['quad_share'] or 0):.1f}",
            "-" if q["min"] is None else f"{q['min']:.3f}",
            "-" if q["mean"] is None else f"{q['mean']:.3f}",
            f"{100 * p['irregular_share']:.2f}", ang,
            f"{rep['elements'] / max(rep['requested_elements'], 1):.2f}",
            "yes" if rep["conforming"] else "NO", f"{seconds:.1f}")


def bench(name: str, factor: float) -> tuple[list[tuple], dict]:
    shape = FIXTURES[name]().shape
    t0 = time.perf_counter()
    ours = mesh(shape, size=None)
    t1 = time.perf_counter()
    size = ours.report["size"] * factor
    if factor != 1.0:
        ours = mesh(shape, size=size)
        t1 = time.perf_counter()
    alone = mesh(shape, size=size, structured=False, seam_report=ours.seam_report)
    t2 = time.perf_counter()
    return [_row(name, "gmsh alone", alone.report, t2 - t1),
            _row(name, "ours", ours.report, t1 - t0)], {"gmsh_alone": alone.report,
                                                        "ours": ours.report}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size-factor", type=float, default=1.0,
                    help="element size relative to the default 1/40 of the model size")
    ap.add_argument("--fixtures", nargs="*", default=list(FIXTURES), choices=list(FIXTURES))
    ap.add_argument("--json", help="write both reports per fixture here")
    args = ap.parse_args(argv)
    rows, reports = [], {}
    for name in args.fixtures:
        r, rep = bench(name, args.size_factor)
        rows += r
        reports[name] = rep
        print(f"  {name}: done", file=sys.stderr, flush=True)
    widths = [max(len(str(x)) for x in col) for col in zip(HEAD, *rows, strict=True)]
    fmt = "| " + " | ".join(f"{{:<{w}}}" for w in widths) + " |"
    print(fmt.format(*HEAD))
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print(fmt.format(*r))
    if args.json:
        Path(args.json).write_text(json.dumps(reports, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
