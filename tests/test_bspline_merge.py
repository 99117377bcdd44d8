"""pipeseam.occ.bspline_merge: strips of separate B-spline surfaces merged into one
periodic face per tube.

The split variants of the B-spline fixtures (``cad_fixtures.foreign.split_closed``: each
pipe face cut in halves or thirds, every piece on its own B-spline surface) must merge
back to the fixture's face count: valid, the area kept, the merged face periodic with a
native seam and two loops, its neighbours untouched.  Pieces written in other
parameters (shifted, reversed, u and v swapped, scaled across) merge the same way.
Groups whose surfaces do not join exactly, open strips and analytic models are left
alone.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

pytest.importorskip("OCP")
pytest.importorskip("cadquery")

from OCP.BRep import BRep_Builder, BRep_Tool  # noqa: E402
from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy  # noqa: E402
from OCP.BRepCheck import BRepCheck_Analyzer  # noqa: E402
from OCP.BRepTools import BRepTools_ReShape  # noqa: E402
from OCP.Geom import Geom_BezierSurface, Geom_RectangularTrimmedSurface  # noqa: E402
from OCP.GeomLProp import GeomLProp_SLProps  # noqa: E402
from OCP.gp import gp_Ax1, gp_Dir, gp_Pnt, gp_Trsf, gp_Vec  # noqa: E402
from OCP.TColStd import TColStd_Array1OfReal  # noqa: E402
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FORWARD, TopAbs_REVERSED, TopAbs_VERTEX  # noqa: E402
from OCP.TopExp import TopExp_Explorer  # noqa: E402
from OCP.TopLoc import TopLoc_Location  # noqa: E402
from OCP.TopoDS import TopoDS, TopoDS_Face, TopoDS_Iterator, TopoDS_Wire  # noqa: E402

from cad_fixtures import EXTRA_FIXTURES, FIXTURES  # noqa: E402
from cad_fixtures.foreign import foreign_shape, seam_edges, split_closed  # noqa: E402
from pipeseam.occ import faces_of  # noqa: E402
from pipeseam.occ._area import face_area  # noqa: E402
from pipeseam.occ.bspline_merge import _map_pcurve, merge_bspline_strips  # noqa: E402
from pipeseam.occ.io import make_compound  # noqa: E402
from pipeseam.occ.regions import _boundary_loops, spans_full_period  # noqa: E402

SWEEPS = ("rmf_sweep_circle_planar_spline", "rmf_sweep_circle_3d_spline",
          "rmf_sweep_ellipse", "frenet_helix_sweep", "lofted_tube")


@functools.lru_cache(maxsize=None)
def original(name: str):
    return {**FIXTURES, **EXTRA_FIXTURES}[name]()


def _valid(shape) -> bool:
    return bool(BRepCheck_Analyzer(shape).IsValid())


def _edges(shape) -> list:
    out = []
    ex = TopExp_Explorer(shape, TopAbs_EDGE)
    while ex.More():
        out.append(ex.Current())
        ex.Next()
    return out


def _compound(*shapes):
    return make_compound(list(shapes))


def _check_merged(src, res, n_expected: int, source_area: float | None = None,
                  seams: int = 1, loops: int = 2) -> None:
    """``res`` (of ``merge_bspline_strips(src)``) has ``n_expected`` faces, is valid,
    and each merged face is periodic with a native seam (``seams`` edges) and ``loops``
    loops, of the pieces' area; the other faces are the input's own and share the
    merged face's edges; ``region_of`` says where each face went."""
    faces_in, faces_out = faces_of(src), faces_of(res.shape)
    assert len(faces_out) == n_expected
    assert _valid(res.shape)
    assert _valid(src), "the input must stay valid"
    assert len(res.region_of) == len(faces_in)
    merged = [g for g in res.groups if g.merged]
    assert merged
    for g in merged:
        face = faces_out[g.face]
        assert sorted(g.faces) == res.members[g.face]
        assert all(res.region_of[i] == g.face for i in g.faces)
        area = face_area(face)
        assert area == pytest.approx(g.merged_area, rel=1e-12)
        assert area == pytest.approx(g.area, rel=1e-6)  # the pieces' total
        if source_area is not None:
            assert area == pytest.approx(source_area, rel=1e-6)
        surf = BRep_Tool.Surface_s(face)
        assert surf.IsUPeriodic() and g.periodic
        assert len(seam_edges(face)) == seams
        assert _boundary_loops(face) == loops
        assert spans_full_period(face)
        assert g.deviation <= res.tolerance
    # every other face is an input face itself (same TShape), sharing the merged edges
    merged_idx = {g.face for g in merged}
    for k, f in enumerate(faces_out):
        if k in merged_idx:
            continue
        (i,) = res.members[k]
        assert f.IsSame(faces_in[i])
    for g in merged:
        mine = _edges(faces_out[g.face])
        theirs = [x for i in g.faces for x in _edges(faces_in[i])]
        for i, f in enumerate(faces_in):
            if i in g.faces:
                continue
            for e in _edges(f):
                if any(e.IsSame(x) for x in theirs):
                    assert any(e.IsSame(x) for x in mine)


# ----------------------------------------------------------------------------- merges
@pytest.mark.parametrize("name", SWEEPS)
def test_split_halves_merge_back(name):
    fx = original(name)
    src = split_closed(fx.shape)
    assert len(faces_of(src)) == len(faces_of(fx.shape)) + 1
    res = merge_bspline_strips(src)
    _check_merged(src, res, len(faces_of(fx.shape)), face_area(faces_of(fx.shape)[0]))
    assert res.merged
    pieces = [i for i, k in enumerate(res.region_of) if k == res.groups[0].face]
    assert sum(face_area(faces_of(src)[i]) for i in pieces) == pytest.approx(
        res.groups[0].area, rel=1e-12)
    shape, region_of = res  # unpacks as a tuple
    assert shape is res.shape and region_of == res.region_of


@pytest.mark.parametrize("name", ["rmf_sweep_circle_3d_spline", "lofted_tube"])
def test_split_thirds_merge_back(name):
    fx = original(name)
    src = split_closed(fx.shape, 3)
    res = merge_bspline_strips(src)
    _check_merged(src, res, len(faces_of(fx.shape)), face_area(faces_of(fx.shape)[0]))
    (g,) = res.groups
    assert len(g.faces) == 3


def test_rotated_then_split_merges_back():
    fx = original("rmf_sweep_circle_3d_spline")
    src = foreign_shape(fx.shape, seed=0, mode="both").shape
    res = merge_bspline_strips(src)
    _check_merged(src, res, len(faces_of(fx.shape)), face_area(faces_of(fx.shape)[0]))


def test_merged_surface_is_the_original():
    """Halves of a periodic sweep join into the sweep's own surface: the junction knot
    is removed again and the pole count is the original's."""
    fx = original("rmf_sweep_circle_3d_spline")
    res = merge_bspline_strips(split_closed(fx.shape))
    new = BRep_Tool.Surface_s(faces_of(res.shape)[res.groups[0].face])
    old = BRep_Tool.Surface_s(faces_of(fx.shape)[0])
    assert (new.NbUPoles(), new.NbVPoles()) == (old.NbUPoles(), old.NbVPoles())
    assert new.NbUKnots() == old.NbUKnots()
    for u in np.linspace(0.0, 2 * np.pi, 7):
        for v in np.linspace(*old.Bounds()[2:], 5):
            assert new.Value(u, v).Distance(old.Value(u, v)) < 1e-9


def test_located_shapes_merge():
    """A moved model, and two instances of one part (faces sharing their TShapes)."""
    src = split_closed(original("frenet_helix_sweep").shape)
    rot = gp_Trsf()
    rot.SetRotation(gp_Ax1(gp_Pnt(1, 2, 3), gp_Dir(0, 1, 1)), 0.7)
    rot.SetTranslationPart(gp_Vec(5, 0, -3))
    moved = src.Moved(TopLoc_Location(rot))
    res = merge_bspline_strips(moved)
    _check_merged(moved, res, 3)
    shift = gp_Trsf()
    shift.SetTranslation(gp_Vec(50, 0, 0))
    pair = _compound(src, src.Moved(TopLoc_Location(shift)))
    res = merge_bspline_strips(pair)
    _check_merged(pair, res, 6)
    assert sum(g.merged for g in res.groups) == 2


def _drilled(name: str, us, v: float = 40.0, r: float = 1.0):
    """Fixture ``name`` with radial holes through its pipe wall at ``(u, v)``."""
    import cadquery as cq

    fx = original(name)
    solid = cq.Shape.cast(fx.shape)
    surf = BRep_Tool.Surface_s(faces_of(fx.shape)[0])
    for u in us:
        props = GeomLProp_SLProps(surf, u, v, 1, 1e-9)
        p, n = props.Value(), props.Normal()
        base = cq.Vector(p.X() - 5 * n.X(), p.Y() - 5 * n.Y(), p.Z() - 5 * n.Z())
        solid = solid.cut(cq.Solid.makeCylinder(r, 10, base, cq.Vector(n.X(), n.Y(), n.Z())))
    return solid.wrapped


def test_holes_on_the_cut_lines():
    """Holes on both cut lines: a junction of two edges disappears, the closure's two
    edges become the seam (two portions), the holes' loops are kept."""
    shape = _drilled("rmf_sweep_circle_planar_spline", [np.pi, 0.0])
    (pipe,) = [f for f in faces_of(shape)
               if BRep_Tool.Surface_s(f).__class__.__name__ == "Geom_BSplineSurface"]
    src = split_closed(shape)  # the holes' cylinders are split too: USD's job, not ours
    res = merge_bspline_strips(src)
    _check_merged(src, res, len(faces_of(src)) - 1, face_area(pipe), seams=2, loops=4)
    (g,) = res.groups
    assert len(g.faces) == 2


def test_unsplit_model_is_returned_unchanged():
    src = original("rmf_sweep_circle_3d_spline").shape
    res = merge_bspline_strips(src)
    assert res.shape is src and res.region_of == [0, 1, 2] and not res.groups


def _reparametrised(shape, index: int, kind: str):
    """A copy of ``shape`` whose face ``index`` lies on a re-parametrised copy of its
    B-spline surface (``shift``: u + 10; ``reverse``: u reversed; ``swap``: u and v
    exchanged; ``scale``: v times 2.5; ``trimmed``: a rectangular trimmed surface on
    it; ``bezier``: the same patch as a Bezier surface), pcurves carried along, the
    shape the same."""
    shape = BRepBuilderAPI_Copy(shape, True, False).Shape()
    face = faces_of(shape)[index]
    surf = BRep_Tool.Surface_s(face).Copy()
    u0, u1, _, _ = surf.Bounds()
    m, off = np.eye(2), np.zeros(2)
    if kind == "shift":
        knots = TColStd_Array1OfReal(1, surf.NbUKnots())
        for i in range(1, surf.NbUKnots() + 1):
            knots.SetValue(i, surf.UKnot(i) + 10.0)
        surf.SetUKnots(knots)
        off = np.array([10.0, 0.0])
    elif kind == "reverse":
        surf.UReverse()
        m, off = np.diag([-1.0, 1.0]), np.array([u0 + u1, 0.0])
    elif kind == "swap":
        surf.ExchangeUV()
        m = np.array([[0.0, 1.0], [1.0, 0.0]])
    elif kind == "scale":
        knots = TColStd_Array1OfReal(1, surf.NbVKnots())
        for i in range(1, surf.NbVKnots() + 1):
            knots.SetValue(i, surf.VKnot(i) * 2.5)
        surf.SetVKnots(knots)
        m = np.diag([1.0, 2.5])
    elif kind == "trimmed":
        surf = Geom_RectangularTrimmedSurface(surf, *surf.Bounds())
    elif kind == "bezier":  # a single-span B-spline written as a Bezier patch, on [0, 1]^2
        assert surf.NbUKnots() == 2 and surf.NbVKnots() == 2
        _, _, v0, v1 = surf.Bounds()
        surf = Geom_BezierSurface(surf.Poles(), surf.Weights())
        m = np.diag([1.0 / (u1 - u0), 1.0 / (v1 - v0)])
        off = np.array([-u0 / (u1 - u0), -v0 / (v1 - v0)])
    flip = np.linalg.det(m) < 0
    builder, loc = BRep_Builder(), TopLoc_Location()
    fwd = TopoDS.Face_s(face.Oriented(TopAbs_FORWARD))
    new = TopoDS_Face()
    builder.MakeFace(new, surf, loc, BRep_Tool.Tolerance_s(face))
    wires = TopoDS_Iterator(fwd)
    while wires.More():
        w = TopoDS_Wire()
        builder.MakeWire(w)
        it = TopoDS_Iterator(wires.Value())
        while it.More():
            e = TopoDS.Edge_s(it.Value())
            f, l = BRep_Tool.Range_s(e, fwd)
            c = BRep_Tool.CurveOnSurface_s(e, fwd, 0.0, 0.0)
            builder.UpdateEdge(e, _map_pcurve(c, f, l, m, off), surf, loc, BRep_Tool.Tolerance_s(e))
            builder.Range(e, surf, loc, f, l)
            builder.Add(w, TopoDS.Edge_s(e.Reversed()) if flip else e)
            it.Next()
        w.Closed(True)
        builder.Add(new, w)
        wires.Next()
    o = face.Orientation()
    new.Orientation(o if not flip else (TopAbs_REVERSED if o == TopAbs_FORWARD else TopAbs_FORWARD))
    rs = BRepTools_ReShape()
    rs.Replace(face, new)
    out = rs.Apply(shape)
    assert _valid(out)
    return out


@pytest.mark.parametrize("kind,index", [("shift", 1), ("reverse", 1), ("swap", 1),
                                        ("swap", 0), ("scale", 1)])
def test_reparametrised_pieces_merge(kind, index):
    fx = original("rmf_sweep_ellipse")
    src = _reparametrised(split_closed(fx.shape), index, kind)
    res = merge_bspline_strips(src)
    _check_merged(src, res, len(faces_of(fx.shape)), face_area(faces_of(fx.shape)[0]))


def test_bezier_and_trimmed_pieces_merge():
    fx = original("lofted_tube")
    src = _reparametrised(_reparametrised(split_closed(fx.shape), 0, "bezier"), 1, "trimmed")
    kinds = [BRep_Tool.Surface_s(f).__class__.__name__ for f in faces_of(src)[:2]]
    assert kinds == ["Geom_BezierSurface", "Geom_RectangularTrimmedSurface"]
    res = merge_bspline_strips(src)
    _check_merged(src, res, len(faces_of(fx.shape)), face_area(faces_of(fx.shape)[0]))


# ----------------------------------------------------------------------------- refusals
def _moved_piece(shape, index: int, delta: float):
    """A copy of ``shape`` whose face ``index``'s surface is moved by ``delta`` (the
    edges stay; their tolerances are raised so the shape stays valid): the pieces still
    meet within tolerance, but their surfaces do not join exactly."""
    shape = BRepBuilderAPI_Copy(shape, True, False).Shape()
    face = faces_of(shape)[index]
    BRep_Tool.Surface_s(face).Translate(gp_Vec(delta, delta, delta))
    b = BRep_Builder()
    ex = TopExp_Explorer(face, TopAbs_EDGE)
    while ex.More():
        b.UpdateEdge(TopoDS.Edge_s(ex.Current()), 4 * delta)
        ex.Next()
    ex = TopExp_Explorer(face, TopAbs_VERTEX)
    while ex.More():
        b.UpdateVertex(TopoDS.Vertex_s(ex.Current()), 5 * delta)
        ex.Next()
    b.UpdateFace(face, 4 * delta)
    assert _valid(shape)
    return shape


def test_surfaces_not_joining_exactly_are_left_alone():
    src = _moved_piece(split_closed(original("frenet_helix_sweep").shape), 1, 1e-4)
    res = merge_bspline_strips(src)
    assert res.shape is src
    assert res.region_of == list(range(len(faces_of(src))))
    (g,) = res.groups
    assert not g.merged and "join" in g.note


def test_groups_are_independent():
    """One tube merges, the other (surfaces moved apart) stays as it was."""
    good = split_closed(original("rmf_sweep_circle_planar_spline").shape)
    bad = _moved_piece(split_closed(original("frenet_helix_sweep").shape), 0, 1e-4)
    src = _compound(good, bad)
    res = merge_bspline_strips(src)
    assert len(faces_of(res.shape)) == len(faces_of(src)) - 1
    assert _valid(res.shape)
    assert sorted(g.merged for g in res.groups) == [False, True]
    faces_in, faces_out = faces_of(src), faces_of(res.shape)
    kept = [g for g in res.groups if not g.merged][0]
    for i in kept.faces:
        assert faces_out[res.region_of[i]].IsSame(faces_in[i])


def test_open_strip_is_left_alone():
    """Two of three pieces of a tube: no closed cycle, nothing merged."""
    src3 = split_closed(original("rmf_sweep_circle_3d_spline").shape, 3)
    pieces = [f for f in faces_of(src3)
              if BRep_Tool.Surface_s(f).__class__.__name__ == "Geom_BSplineSurface"][:2]
    src = _compound(*pieces)
    res = merge_bspline_strips(src)
    assert res.shape is src and res.region_of == [0, 1] and not res.groups


@pytest.mark.parametrize("name", ["hollow_pipe", "fused_bend"])
def test_analytic_model_is_returned_unchanged(name):
    src = split_closed(original(name).shape)
    res = merge_bspline_strips(src)
    assert res.shape is src
    assert res.region_of == list(range(len(faces_of(src))))
    assert not res.groups and not res.merged


def test_invalid_result_is_refused(monkeypatch):
    """Where the merged shape would be invalid while the input is valid, the group is
    left alone (here every checked result is made to fail) and the input is returned."""
    from OCP.TopAbs import TopAbs_FACE

    import pipeseam.occ.bspline_merge as bm

    src = split_closed(original("frenet_helix_sweep").shape)
    real = bm._valid
    monkeypatch.setattr(bm, "_valid", lambda s: s.ShapeType() == TopAbs_FACE and real(s)
                        or s.IsSame(src))
    res = merge_bspline_strips(src)
    assert res.shape is src and res.region_of == list(range(len(faces_of(src))))
    (g,) = res.groups
    assert not g.merged and g.face == -1 and "invalid" in g.note
    monkeypatch.undo()
    assert _valid(src)
    # the input's edges lost the pcurves on the refused surface: merging again works
    _check_merged(src, merge_bspline_strips(src), 3)
