"""What a face's geometry lets a quad mesh reach; pipe patches that are too poor; rings.

Known answers:
- a corner of interior angle ``theta`` below 90 degrees lies in one quad of any
  conforming quad mesh, so that quad's minSICN is at most ``sin(theta)`` (a rhombus has
  exactly that): a plate with a 10 degree corner has its top and bottom faces' corner at
  10 degrees, their bound ``sin(10 deg) = 0.174``, and gmsh's minSICN of their meshes is
  not above it;
- a reflex corner (270 degrees, an L-shaped plate) bounds nothing: the L's faces have
  their sharpest corner at 90 degrees and no bound;
- a tangent (cusp) corner, a line running into an arc that touches it, has no angle at
  all; an element of length ``l`` there sees the chord angle ``l / 2r`` (the arc of
  radius ``r`` rises by ``l^2 / 2r``), 5.7 degrees at ``l = 1``, ``r = 5``: the face is
  listed as corner-limited and its minSICN is low;
- the tight 90-degree elbow of the real PVC model (torus R 17, r 16: its inner side is
  1 long against 52 outside) has a transfinite patch of minSICN 0.12; it is meshed
  unstructured instead (minSICN 0.40, all quads), and the report says so;
- a planar face between two loops of similar length (a nut's face between its hexagon
  and a circle) gets the same number of elements on both loops, so that a ring of quads
  fits between them; a plate with a hole a tenth of its size does not (its loops keep
  their own counts, about length / size).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("OCP")
pytest.importorskip("cadquery")
pytest.importorskip("gmsh")

import cadquery as cq  # noqa: E402

from pipeseam.meshing import mesh  # noqa: E402
from pipeseam.occ import read_shape  # noqa: E402
from pipeseam.occ.tessellate import model_size  # noqa: E402

DATA = Path(__file__).parent / "data" / "real"


def _planar(res) -> list[dict]:
    """The faces of a plate lying in z = const (top and bottom)."""
    out = []
    for f in res.report["faces"]:
        tags = set(f["surfaces"])
        nodes = np.unique(np.concatenate(
            [np.r_[s.quads.ravel(), s.triangles.ravel()] for s in res.surfaces if s.tag in tags]))
        if np.ptp(res.nodes[nodes][:, 2]) < 1e-9:
            out.append(f)
    return out


def test_sharp_corner_bounds_the_quality():
    theta = 10.0
    a = math.radians(theta)
    plate = (cq.Workplane("XY").polyline([(0, 0), (40, 0), (40 * math.cos(a), 40 * math.sin(a))])
             .close().extrude(2.0))
    res = mesh(plate.val(), size=2.0)
    flat = _planar(res)
    assert len(flat) == 2
    for f in flat:
        assert f["corner_deg"] == pytest.approx(theta, abs=0.5)
        assert f["sicn_bound"] == pytest.approx(math.sin(a), abs=0.01)
        assert f["min_sicn"]["min"] <= f["sicn_bound"] + 0.02  # the bound holds
    limited = {f["index"] for f in res.report["corner_limited"]}
    assert {f["index"] for f in flat} <= limited
    assert res.report["overall"]["sicn_bound"] == pytest.approx(math.sin(a), abs=0.01)
    assert any("corners under" in n for n in res.report["notes"])


def test_reflex_corner_bounds_nothing():
    plate = (cq.Workplane("XY").polyline([(0, 0), (20, 0), (20, 8), (8, 8), (8, 20), (0, 20)])
             .close().extrude(2.0))
    res = mesh(plate.val(), size=2.0)
    flat = _planar(res)
    assert len(flat) == 2
    for f in flat:
        assert f["corner_deg"] == pytest.approx(90.0, abs=0.5)  # not 270's 90 between chords
        assert f["sicn_bound"] == pytest.approx(1.0)
    assert res.report["corner_limited"] == []
    assert res.report["overall"]["sicn_bound"] == pytest.approx(1.0)


def test_cusp_bounds_the_quality_by_almost_nothing():
    # the x axis from 0 to 5, x = 5 up to y = 5, back along the circle of radius 5
    # centred at (0, 5), which touches the x axis at the origin (and x = 5 at (5, 5))
    r = 5.0
    mid = (r * math.sin(math.pi / 4), r - r * math.cos(math.pi / 4))
    plate = (cq.Workplane("XY").moveTo(0, 0).lineTo(r, 0).lineTo(r, r)
             .threePointArc(mid, (0, 0)).close().extrude(1.0))
    res = mesh(plate.val(), size=1.0)
    flat = _planar(res)
    assert len(flat) == 2
    limited = {f["index"] for f in res.report["corner_limited"]}
    for f in flat:  # the arc rises by l^2 / 2r over an element of length l = 1 (chord
        # angle l / 2r, 5.7 degrees): what an element at the cusp sees
        assert f["corner_deg"] == pytest.approx(math.degrees(1.0 / (2 * r)), abs=1.0)
        assert f["sicn_bound"] < 0.15 and f["index"] in limited
        assert f["min_sicn"]["min"] < 0.3  # low indeed, as the bound warns


def test_real_tight_elbow_meshed_unstructured():
    shape = read_shape(DATA / "fcl_pvc_elbow90_32mm.step")
    res = mesh(shape, size=model_size(shape) / 60.0)
    faces = {f["index"]: f for f in res.report["faces"]}
    poor = res.report["free_faces"]["pipe_faces_unstructured"]
    assert poor == [17]
    tight = faces[17]
    assert tight["role"] == "pipe" and not tight["structured"]
    assert tight["quad_share"] == 1.0 and tight["min_sicn"]["min"] >= 0.3
    assert any("meshed unstructured" in n for n in res.report["notes"])
    others = [f for i, f in faces.items() if f["role"] == "pipe" and i != 17]
    assert others and all(f["structured"] for f in others)  # the rest stay transfinite
    # the inner elbow (R 17, r 14), seamed at its side, has its count along balanced
    # between its intrados and its extrados (0.40 with the count from its cuts)
    assert faces[4]["structured"] and faces[4]["min_sicn"]["min"] >= 0.5, faces[4]
    q = np.concatenate([s.quality for s in res.surfaces])
    assert q.min() >= 0.45 and all(len(s.triangles) == 0 for s in res.surfaces)
    assert res.report["conforming"]


def test_real_tight_elbow_at_the_default_size_unstructured_all_quads():
    """At the default size the tight bend's unstructured meshes all leave triangles
    (the best 0.48 with them); filled to quads (0.40) it beats its transfinite mesh
    (0.12: ten elements along an intrados 1.6 long), which it did not with triangles."""
    res = mesh(read_shape(DATA / "fcl_pvc_elbow90_32mm.step"))
    tight = {f["index"]: f for f in res.report["faces"]}[17]
    assert res.report["free_faces"]["pipe_faces_unstructured"] == [17]
    assert not tight["structured"] and tight["quad_share"] == 1.0
    assert tight["min_sicn"]["min"] >= 0.3, tight
    q = np.concatenate([s.quality for s in res.surfaces])
    assert q.min() >= 0.3 and all(len(s.triangles) == 0 for s in res.surfaces)
    assert res.report["conforming"]


def _loop_edges(res, index: int) -> list[int]:
    """Boundary edges of face ``index``'s mesh, per loop (largest first)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from pipeseam.meshing.quality import edge_use_counts, element_edges

    ss = [s for s in res.surfaces if s.input_face == index]
    edges = np.vstack([element_edges(s.quads, s.triangles) for s in ss])
    e, n = edge_use_counts(edges)
    b = e[n == 1]
    nodes, inv = np.unique(b, return_inverse=True)
    inv = inv.reshape(-1, 2)
    g = coo_matrix((np.ones(len(b)), (inv[:, 0], inv[:, 1])), shape=(len(nodes),) * 2)
    k, lab = connected_components(g, directed=False)
    return sorted((int(np.sum(lab[inv[:, 0]] == i)) for i in range(k)), reverse=True)


def _cap(res) -> dict:
    """The top face (z = 2) of a 2-thick plate."""
    for f in _planar(res):
        tags = set(f["surfaces"])
        if any(res.nodes[s.quads.ravel()][:, 2].mean() > 1.0 for s in res.surfaces
               if s.tag in tags and len(s.quads)):
            return f
    raise AssertionError("no top face")


def test_nut_face_is_a_ring_of_equal_loops():
    a = 10.0  # hexagon side (circumradius); the hole's radius 7: loops 60 and 44
    hexagon = [(a * math.cos(k * math.pi / 3), a * math.sin(k * math.pi / 3)) for k in range(6)]
    nut = cq.Workplane("XY").polyline(hexagon).close().extrude(2.0).faces(">Z").workplane() \
        .hole(14.0)
    res = mesh(nut.val(), size=2.0)
    top = _cap(res)
    loops = _loop_edges(res, top["index"])
    assert len(loops) == 2 and loops[0] == loops[1], loops
    assert top["quad_share"] == 1.0 and top["min_sicn"]["min"] >= 0.5


def test_plate_with_small_hole_keeps_its_loops_counts():
    plate = cq.Workplane("XY").rect(40.0, 40.0).extrude(2.0).faces(">Z").workplane().hole(4.0)
    res = mesh(plate.val(), size=2.0)
    loops = _loop_edges(res, _cap(res)["index"])
    assert len(loops) == 2
    assert loops[0] == pytest.approx(160 / 2.0, rel=0.1)  # the square: 160 long
    assert loops[1] == pytest.approx(4 * math.pi / 2.0, abs=3)  # the hole: 12.6 long
