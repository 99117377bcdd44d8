"""Curves of free faces near another curve of the face get elements about as long as
the gap (``pipeseam.meshing._free_faces.gap_sizes``).

Known answers: a 100 x 40 plate with a hole of radius 5 whose rim comes within ``g`` of
the plate's top edge; at size 5, the rim and the top edge get elements ``g`` long
(``g`` = 2), or a quarter of the size where the gap is narrower (``g`` = 0.5); the other
edges, far from every curve they do not touch, keep the size.  Meshed whole, a box plate
with such a hole is all quads, above what a quad across the web at the size can be,
and no worse than gmsh alone on the same model and size.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeseam.meshing._free_faces import MAX_REFINE, curve_uses, gap_sizes


def _plate(gmsh, gap: float):
    r = gmsh.model.occ.addRectangle(0, 0, 0, 100.0, 40.0)
    h = gmsh.model.occ.addDisk(30.0, 40.0 - gap - 5.0, 0, 5.0, 5.0)
    s = gmsh.model.occ.cut([(2, r)], [(2, h)])[0][0][1]
    gmsh.model.occ.synchronize()
    return s


@pytest.mark.parametrize("gap", [2.0, 0.5])
def test_rim_and_near_edge_get_the_gap_the_rest_the_size(gap):
    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize(["-noenv"])
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("plate")
        s = _plate(gmsh, gap)
        size = 5.0
        got = gap_sizes(gmsh, {s: curve_uses(gmsh, s)}, size)
        mid = {c: np.asarray(gmsh.model.occ.getCenterOfMass(1, c)) for c in curve_uses(gmsh, s)}
        rim = [c for c, m in mid.items() if abs(m[0] - 30.0) < 1e-6 and m[1] < 39.0]
        top = [c for c, m in mid.items() if abs(m[1] - 40.0) < 1e-6]
        assert len(rim) == 1 and len(top) == 1 and set(got) == {rim[0], top[0]}
        want = max(gap, size / MAX_REFINE)
        # sampled curves: the nearest samples are at most half a spacing (size / 16) off
        for c in got:
            assert want <= got[c] <= np.hypot(want, size / 16) + 1e-9, (c, got[c])
    finally:
        gmsh.finalize()


def test_plate_with_hole_near_its_edge_all_quads_and_better_than_at_the_size():
    """A box plate with a hole whose rim comes within 0.5 of the plate's edge, at size 5:
    a quad across the web at the size (0.5 by 5) is bounded at 2gh / (g^2 + h^2) = 0.198
    (what the plate got before); with the web's curves finer, the whole model is above
    it, all quads, and no worse than gmsh alone (-0.11)."""
    cq = pytest.importorskip("cadquery")
    from pipeseam.meshing import mesh

    g, h = 0.5, 5.0
    plate = (cq.Workplane("XY").box(100, 40, 4).faces(">Z").workplane()
             .center(-20, 20 - g - 5.0).hole(10.0)).val().wrapped
    ours = mesh(plate, size=h)
    alone = mesh(plate, size=h, structured=False)
    q = np.concatenate([s.quality for s in ours.surfaces])
    assert all(len(s.triangles) == 0 for s in ours.surfaces) and ours.report["conforming"]
    assert q.min() > 2 * g * h / (g * g + h * h) + 0.05, q.min()
    assert q.min() >= np.concatenate([s.quality for s in alone.surfaces]).min(), q.min()
    # the report names the holed faces (top and bottom: the hole runs through) among
    # those made finer (the sides too: 4 thick, below the size)
    narrow = ours.report["free_faces"]["narrow_gaps"]
    assert sum(ours.report["faces"][i]["loops"] == 2 for i in narrow) == 2
    assert any("meshed finer" in n for n in ours.report["notes"])
    assert alone.report["free_faces"]["narrow_gaps"] == []


@pytest.mark.parametrize("thickness", [4.0, 20.0])
def test_hole_near_the_edge_finer_round_its_wall_whose_quads_stay_square(thickness):
    """The same plate, 4 and 20 thick, at size 5: the hole's wall is a pipe patch, so its
    rim's count is shared by both of the plate's faces and by the wall.  The rim takes
    the web's gap, but not below half the size (``PIPE_GAP_REFINE``): at least
    2 pi 5 / 2.5 = 12.6 elements round it, 12 rounded (8 at the size); the wall's cuts
    are then made finer too, so that its quads stay within 1.25 of square
    (``PIPE_GAP_ASPECT``: minSICN 2 * 1.25 / (1 + 1.25^2) = 0.976 for a rectangle; its
    chords are flat)."""
    cq = pytest.importorskip("cadquery")
    from pipeseam.meshing import mesh
    from pipeseam.meshing.driver import PIPE_GAP_ASPECT, PIPE_GAP_REFINE

    g, h, r = 0.5, 5.0, 5.0
    plate = (cq.Workplane("XY").box(100, 40, thickness).faces(">Z").workplane()
             .center(-20, 20 - g - r).hole(2 * r)).val().wrapped
    ours = mesh(plate, size=h)
    pipe = [f["index"] for f in ours.report["faces"] if f["role"] == "pipe"]
    assert len(pipe) == 1
    wall = [s for s in ours.surfaces if s.input_face == pipe[0]]
    nodes = np.unique(np.vstack([s.quads for s in wall]))
    z = ours.nodes[nodes, 2]
    rim = np.sum(np.abs(z - z.max()) < 1e-6 * h)
    assert rim >= math.floor(2 * math.pi * r / (h / PIPE_GAP_REFINE)), rim  # rounded
    a = PIPE_GAP_ASPECT
    wall_q = np.concatenate([s.quality for s in wall])
    assert wall_q.min() >= 2 * a / (1 + a * a) - 0.01, wall_q.min()
    q = np.concatenate([s.quality for s in ours.surfaces])
    assert all(len(s.triangles) == 0 for s in ours.surfaces) and ours.report["conforming"]
    assert q.min() > 2 * g * h / (g * g + h * h) + 0.05, q.min()
    alone = mesh(plate, size=h, structured=False)
    assert q.min() >= np.concatenate([s.quality for s in alone.surfaces]).min(), q.min()
