"""FreeCAD FEM hand-off: seam a pipe in FreeCAD, mesh it with FEM's gmsh tool.

Run it either way (both headless)::

    freecadcmd examples/freecad_fem_example.py      # inside FreeCAD
    .venv/bin/python examples/freecad_fem_example.py  # starts freecadcmd itself

A pipe run (straight, elbow, straight) gets a *Pipe Seams* feature (mode ``split``);
FEM's ``femmesh.gmshtools`` meshes it (FEM hands the shape to gmsh as BREP, so the seam
edges reach the mesher).  The FEM preferences point to the ``gmsh`` of the PyPI wheel
(``GMSH_BIN``, else ``bin/gmsh`` beside the Python running pipeseam, else ``gmsh`` on
``PATH``).  The example then shows that the mesh follows the seams: FEM finds mesh
nodes on every seam edge (``FemMesh.getNodesByEdge``), all within rounding of the
curve, while the mesh of the unseamed model has at most the end points there.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MARK = "FEM_RESULT "


def _relaunch() -> int:
    """Not inside FreeCAD: run this file with freecadcmd and pass its output on."""
    sys.path.insert(0, str(ROOT / "freecad_workbench"))
    from PipeSeams.launch import run_freecad

    with tempfile.TemporaryDirectory(prefix="pipeseams_fem_") as home:
        try:
            res = run_freecad(Path(__file__).resolve(), home, timeout=300)
        except FileNotFoundError as exc:
            print(f"freecad_fem_example: {exc}", file=sys.stderr)
            return 2
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("FEM")]
    print("\n".join(lines))
    ok = any(ln.startswith(MARK) for ln in lines)
    if res.returncode != 0 or not ok:
        print(res.stdout[-3000:], res.stderr[-3000:], file=sys.stderr)
        return 1
    return 0


def _gmsh_binary() -> str:
    """The gmsh executable for FEM; a Python-script gmsh (the wheel's) gets its
    interpreter's folder first on PATH, since its first line is ``#!/usr/bin/env python``."""
    cands = [os.environ.get("GMSH_BIN", "")]
    py = os.environ.get("PIPESEAM_PYTHON", "")
    if py:
        cands.append(str(Path(py).parent / "gmsh"))
    cands.append(shutil.which("gmsh") or "")
    for c in cands:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            with open(c, "rb") as fh:
                first = fh.readline()
            if first.startswith(b"#!") and b"python" in first:
                os.environ["PATH"] = str(Path(c).parent) + os.pathsep + os.environ["PATH"]
            return c
    raise RuntimeError("no gmsh executable found: pip install gmsh, or set GMSH_BIN")


def _mesh(doc, part_obj, name: str, size: float):
    import ObjectsFem
    from femmesh.gmshtools import GmshTools

    mesh = ObjectsFem.makeMeshGmsh(doc, name)
    mesh.Part = part_obj
    mesh.CharacteristicLengthMax = size
    mesh.CharacteristicLengthMin = 0.8 * size
    mesh.ElementDimension = "2D"
    mesh.ElementOrder = "1st"
    doc.recompute()
    error = GmshTools(mesh).create_mesh()
    if error:
        raise RuntimeError(f"gmsh failed: {error}")
    return mesh.FemMesh


def _distance_to_polyline(pts, poly):
    """(n,) distance of each point of ``pts`` (n, 3) to the polyline ``poly`` (k, 3)."""
    import numpy as np

    a, d = poly[:-1], poly[1:] - poly[:-1]
    t = np.einsum("nkj,kj->nk", pts[:, None] - a[None], d) / np.maximum(
        np.einsum("kj,kj->k", d, d), 1e-300)
    foot = a[None] + np.clip(t, 0.0, 1.0)[..., None] * d[None]
    return np.linalg.norm(pts[:, None] - foot, axis=2).min(axis=1)


def _seam_edges(shape, report: dict, tol: float) -> list:
    """Edges of ``shape`` that lie on the written seam polylines."""
    import numpy as np

    polys = [np.asarray(s, float) for f in report["faces"] for s in f["seams"]]
    out = []
    for e in shape.Edges:
        samples = np.array([tuple(p) for p in e.discretize(9)])
        if min(_distance_to_polyline(samples, p).max() for p in polys) <= tol:
            out.append(e)
    return out


def main() -> dict:
    """Seam, mesh, measure; the numbers (also printed as one ``FEM_RESULT`` JSON line)."""
    import FreeCAD
    import numpy as np
    import Part
    from PipeSeams import feature, samples
    from PipeSeams.pipeseams_core import SeamOptions

    gmsh = _gmsh_binary()
    prefs = FreeCAD.ParamGet("User parameter:BaseApp/Preferences/Mod/Fem/Gmsh")
    prefs.SetBool("UseStandardGmshLocation", False)
    prefs.SetString("gmshBinaryPath", gmsh)

    doc = FreeCAD.newDocument("FemSeams")
    src = doc.addObject("Part::Feature", "PipeRun")
    src.Shape = samples.pipe_run()
    doc.recompute()
    seams = feature.make_seams_feature(doc, src, options=SeamOptions(mode="split"))
    report = json.loads(seams.ReportData)
    size = seams.Shape.BoundBox.DiagonalLength
    tol = 1e-3 * size
    edges = _seam_edges(seams.Shape, report, tol)

    if not edges:
        raise RuntimeError("no seam edge found in the seamed shape")
    on = 1e-6 * size  # "on the edge": rounding, far below the mesh size

    def nodes_on(fem, edge) -> int:
        """Mesh nodes within ``on`` of ``edge`` (candidates by a dense polyline first)."""
        pts = np.array([tuple(v) for v in fem.Nodes.values()])
        near = _distance_to_polyline(pts, np.array([tuple(p) for p in edge.discretize(400)]))
        return sum(edge.distToShape(Part.Vertex(FreeCAD.Vector(*pts[i])))[0] <= on
                   for i in np.flatnonzero(near <= 0.01 * size))

    h = 2.5
    fem = _mesh(doc, seams, "SeamedMesh", h)
    per_edge = [int(nodes_on(fem, e)) for e in edges]
    expected = [int(round(e.Length / h)) + 1 for e in edges]
    plain = _mesh(doc, src, "PlainMesh", h)
    plain_on = [int(nodes_on(plain, e)) for e in edges]
    # FEM's own query (within each edge's tolerance) for comparison
    fem_query = [len(fem.getNodesByEdge(e)) for e in edges]
    result = {
        "valid": bool(seams.Shape.isValid()),
        "pipe_faces": int(seams.PipeFaces), "seamed_faces": int(seams.SeamedFaces),
        "faces_before": len(src.Shape.Faces), "faces_after": len(seams.Shape.Faces),
        "seam_edges": len(edges), "nodes_on_seam_edges": per_edge,
        "expected_nodes_per_seam": expected, "fem_getNodesByEdge": fem_query,
        "on_tolerance": on, "mesh_size": h,
        "mesh_nodes": int(fem.NodeCount), "mesh_triangles": int(fem.TriangleCount),
        "unseamed_nodes_on_seam_curves": plain_on, "gmsh": gmsh,
    }
    print(f"FEM: seamed shape valid: {result['valid']}; {result['seamed_faces']} of "
          f"{result['pipe_faces']} pipe faces seamed, {result['faces_before']} -> "
          f"{result['faces_after']} faces")
    print(f"FEM: gmsh mesh ({gmsh}): {result['mesh_nodes']} nodes, "
          f"{result['mesh_triangles']} triangles; mesh nodes on the {len(edges)} seam edges "
          f"(within {on:.1e}): {per_edge} (length / mesh size + 1: {expected})")
    print(f"FEM: the unseamed model's mesh has {plain_on} nodes on those curves")
    print(MARK + json.dumps(result))
    return result


if "FreeCAD" in sys.modules:  # inside freecadcmd (which may or may not name us __main__)
    main()
elif __name__ == "__main__":
    sys.exit(_relaunch())
