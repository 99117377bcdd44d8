"""Holed pipe faces meshed structured (issue 11 item 1): O-grids round the holes.

``pipeseam.mesh`` cuts a seamed pipe face with holes into four-sided blocks
(:mod:`pipeseam.occ.blocks`: a box round each hole joined to it by four spokes, the
boxes' sides continued as axial and circumferential lines) and meshes every block
transfinite; where no layout exists the face is meshed as a free face, with a note.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

pytest.importorskip("OCP")
pytest.importorskip("cadquery")
pytest.importorskip("gmsh")

from cad_fixtures import pipes  # noqa: E402
from pipeseam.meshing import mesh  # noqa: E402
from pipeseam.meshing.quality import edge_use_counts, element_edges  # noqa: E402
from pipeseam.occ import face_area, faces_of  # noqa: E402

HOLED = ["tube_with_side_hole", "tube_with_radial_hole"]


@functools.lru_cache(maxsize=None)
def fixture(name: str):
    return getattr(pipes, name)()


@functools.lru_cache(maxsize=None)
def meshed(name: str):
    return mesh(fixture(name).shape)


def _holed_faces(res) -> list[tuple[dict, dict]]:
    """(holed report entry, face report entry) of the faces cut into blocks."""
    faces = {f["index"]: f for f in res.report["faces"]}
    return [(h, faces[h["index"]]) for h in res.report["holed"] if h["layout"] == "o-grid"]


def _quads_of(res, index: int) -> list:
    return [s for s in res.surfaces if s.input_face == index]


@pytest.mark.parametrize("name", HOLED)
def test_holed_faces_are_cut_into_blocks(name):
    res = meshed(name)
    holed = _holed_faces(res)
    # the outer and the inner cylinder each have the bore's hole
    assert len(holed) == 2, res.report["holed"]
    for h, f in holed:
        assert h["holes"] == 1
        assert h["blocks"] >= 12  # an O-grid of 4 (6 with a seam cut into the hole) + grid
        assert len(f["surfaces"]) == h["blocks"]
        assert f["structured"], f  # every block transfinite


@pytest.mark.parametrize("name", HOLED)
def test_holed_faces_quality(name):
    res = meshed(name)
    assert res.report["conforming"] and res.report["nonconforming_edges"] == 0
    for _, f in _holed_faces(res):
        assert f["quad_share"] == 1.0, f
        q = f["min_sicn"]
        assert q["min"] >= 0.5 and q["mean"] >= 0.9, (f["index"], q)


@pytest.mark.parametrize("name", HOLED)
def test_irregular_nodes_only_at_box_corners(name):
    """Every interior node of valence other than 4 is a corner of the box round the hole:
    valence 5 (the axial and circumferential lines through it and the spoke), a corner of
    five blocks; there are four of them per hole."""
    res = meshed(name)
    for h, f in _holed_faces(res):
        surfs = _quads_of(res, f["index"])
        quads = np.vstack([s.quads for s in surfs])
        assert f["irregular_interior"] == 4 * h["holes"], f
        uniq, n = edge_use_counts(element_edges(quads))
        boundary = set(np.unique(uniq[n == 1]).tolist())
        valence = np.bincount(uniq.ravel())
        irregular = [v for v in np.unique(quads).tolist()
                     if v not in boundary and valence[v] != 4]
        assert len(irregular) == 4 * h["holes"]
        for v in irregular:
            assert valence[v] == 5
            touching = sum(bool(np.any(s.quads == v)) for s in surfs)
            assert touching == 5, (v, touching)


@pytest.mark.parametrize("name", HOLED)
def test_holed_mesh_covers_the_face(name):
    """The blocks' meshes cover the CAD face: same area (flat quads on a cylinder of
    radius 4-5 at element size 0.83 lose well under 1 %), no element inverted."""
    res = meshed(name)
    cad = faces_of(fixture(name).shape)
    for _, f in _holed_faces(res):
        quads = np.vstack([s.quads for s in _quads_of(res, f["index"])])
        X = res.nodes
        a = X[quads[:, 1]] - X[quads[:, 0]]
        b = X[quads[:, 2]] - X[quads[:, 0]]
        c = X[quads[:, 3]] - X[quads[:, 0]]
        area = 0.5 * (np.linalg.norm(np.cross(a, b), axis=1)
                      + np.linalg.norm(np.cross(b, c), axis=1)).sum()
        want = face_area(cad[f["index"]])
        assert abs(area - want) < 0.01 * want, (f["index"], area, want)
        assert f["min_sicn"]["min"] > 0


@pytest.mark.parametrize("name", HOLED)
def test_holed_faces_elements_around(name):
    """The count round the pipe is that of the end loops' mesh (not a sum over blocks)."""
    res = meshed(name)
    for _, f in _holed_faces(res):
        assert 8 <= f["elements_around"] <= 60, f


def test_many_small_holes_fall_back_with_a_note():
    """30 holes (r 1.6) at the default size (1.7): a radius under 1.25 elements, no
    layout; the face is meshed as a free face (all quads, conforming) and the report
    says why."""
    res = meshed("tube_with_many_holes")
    (h,) = res.report["holed"]
    assert h["layout"] == "free" and h["holes"] == 30 and h["blocks"] == 0
    assert "too small" in h["reason"]
    assert any(n.startswith("holed pipe face 0 meshed as a free face: no block layout, a "
                            "hole too small") for n in res.report["notes"])
    assert res.report["conforming"]
    assert res.report["overall"]["quad_share"] == 1.0


def test_holes_on_a_finer_mesh_get_o_grids():
    """The same 30 holes at size 0.8: room for an element between the boxes, so every
    hole gets its O-grid (irregular nodes: four per hole), all quads, conforming."""
    res = mesh(fixture("tube_with_many_holes").shape, size=0.8)
    (h,) = res.report["holed"]
    assert h["layout"] == "o-grid" and h["holes"] == 30
    f = res.report["faces"][0]
    assert f["structured"] and f["quad_share"] == 1.0
    assert f["irregular_interior"] == 4 * 30
    assert f["min_sicn"]["min"] >= 0.5
    assert res.report["conforming"]


@pytest.mark.parametrize("name", HOLED)
def test_bore_between_the_two_o_grids_does_not_twist(name):
    """The hole's bore joins the outer and the inner wall's O-grids: its two loops are
    cut into pieces alike, the pieces get the same counts one by one, and its grid runs
    along its axis (the pipe faces' target: within 5 degrees), not twisted."""
    res = meshed(name)
    holed = {h["index"] for h in res.report["holed"]}
    bores = [f for f in res.report["faces"] if f["role"] == "pipe" and f["loops"] == 2
             and f["index"] not in holed]
    assert bores, res.report["faces"]
    for f in bores:
        assert f["structured"] and f["irregular_interior"] == 0
        assert f["axis_angle_deg"] <= 5.0, f
        assert f["min_sicn"]["min"] >= 0.85, f
