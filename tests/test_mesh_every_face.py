"""Every face of a model carries elements (``pipeseam.mesh``): no holes in the mesh.

The Inventor cylinder block (``tests/data/real``) has four lens-shaped slivers (0.04 mm²,
two curves of 0.7 mm each where a small fillet meets a cone) at an element size of
about 4 mm: one element per curve left them with a two-sided boundary that gmsh does
not mesh, and the mesh was not conforming round them.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("OCP")
pytest.importorskip("gmsh")

from pipeseam.meshing import mesh  # noqa: E402
from pipeseam.occ import faces_of, read_shape  # noqa: E402
from pipeseam.occ.tessellate import model_size  # noqa: E402

BLOCK = Path(__file__).parent / "data" / "real" / "pyocc_cylinder_block.step"


def test_slivers_are_meshed_and_the_block_conforms():
    shape = read_shape(BLOCK)
    res = mesh(shape, size=model_size(shape) / 60.0)
    empty = [s.input_face for s in res.surfaces if len(s.quads) + len(s.triangles) == 0]
    assert empty == []
    assert {s.input_face for s in res.surfaces} == set(range(len(faces_of(shape))))
    assert res.report["conforming"], res.report["nonconforming_edges"]
    slivers = [f for f in res.report["faces"] if f["index"] in (0, 1, 2, 3)]
    assert all(f["elements"] >= 1 and f["min_sicn"]["min"] > 0 for f in slivers), slivers
    # the all-quad fill is kept where gmsh finds nothing inverted: with the smoothing
    # climbing gmsh's own measure (corners in their own planes, quads written in the
    # node order it rates best), 22 triangles are left on slivers and at tips of a few
    # degrees; 58 when it climbed the corners' shadows in the tangent plane (fills that
    # gmsh then rated inverted were put back)
    tri = sum(len(s.triangles) for s in res.surfaces)
    quads = sum(len(s.quads) for s in res.surfaces)
    assert tri <= 30 and quads > 20000, (tri, quads)
    assert min(float(s.quality.min()) for s in res.surfaces if len(s.quality)) > 0
