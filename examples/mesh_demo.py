"""Meshing with the seams: the demo assembly as a structured quad mesh, and two pictures.

Run from the repository root::

    python examples/mesh_demo.py [--out out] [--docs docs]

It seams the ``cad_fixtures`` demo assembly (split mode) and meshes it with gmsh
(transfinite quads on every pipe patch), writes ``out/demo_mesh.msh`` and
``out/demo_mesh_report.json``, and the pictures ``docs/demo_seams.png`` (pipe faces
coloured, seams thick, axis field strokes) and ``docs/demo_mesh.png`` (the quad mesh).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # cad_fixtures lives in the repo

from cad_fixtures import demo_assembly  # noqa: E402
from pipeseam.meshing import mesh  # noqa: E402
from pipeseam.render import render_mesh, render_seams  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="mesh and report directory (default: out)")
    ap.add_argument("--docs", default="docs", help="picture directory (default: docs)")
    ap.add_argument("--size", type=float, default=None, help="element size (default: auto)")
    args = ap.parse_args(argv)
    out, docs = Path(args.out), Path(args.docs)
    out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    shape = demo_assembly().shape
    res = mesh(shape, size=args.size, output=out / "demo_mesh.msh")
    rep = res.report
    (out / "demo_mesh_report.json").write_text(json.dumps(rep, indent=1))
    p = rep["pipe"]
    render_seams(shape, res.seam_report, docs / "demo_seams.png", axis_field=True,
                 title="demo assembly: pipe faces (blue), seams (red), axis field")
    render_mesh(res, docs / "demo_mesh.png",
                title=f"{rep['elements']} elements; pipe faces {100 * p['quad_share']:.0f}% "
                      f"quads, minSICN min {p['min_sicn']['min']:.2f} "
                      f"mean {p['min_sicn']['mean']:.2f}")
    rows = [
        ("elements", f"{rep['elements']} (requested {rep['requested_elements']})"),
        ("pipe faces", str(p["faces"])),
        ("pipe quads", f"{100 * p['quad_share']:.1f} %"),
        ("pipe minSICN", f"min {p['min_sicn']['min']:.3f}, p5 {p['min_sicn']['p5']:.3f}, "
                         f"mean {p['min_sicn']['mean']:.3f}"),
        ("irregular nodes", f"{100 * p['irregular_share']:.2f} %"),
        ("axis angle", f"{p['axis_angle_deg']:.2f} deg"),
        ("conforming", str(rep["conforming"])),
        ("seams valid", str(res.seam_report["valid"])),
        ("time (s)", f"{time.perf_counter() - t0:.1f}"),
    ]
    width = max(len(k) for k, _ in rows)
    print(f"pipeseam mesh demo -> {out / 'demo_mesh.msh'}, {docs / 'demo_mesh.png'}")
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")
    return 0 if rep["conforming"] and res.seam_report["valid"] else 1


if __name__ == "__main__":
    sys.exit(main())
