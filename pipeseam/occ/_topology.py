"""Topology helpers for the seam write-back: split points on edges, pieces, rebuilding.

Split points are registered per edge of the input shape and merged when closer than
the tolerance (seams of connected faces then share one vertex). Each edge that
borders a seamed face is replaced by its *pieces*: new edges on the same 3-D curve
between consecutive split points. A closed loop edge whose old vertex is no longer
needed (it only carried native seams that are being replaced) rolls over that vertex,
so the loop is split at the new points only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.Geom import Geom_BSplineCurve, Geom_TrimmedCurve
from OCP.gp import gp_Pnt
from OCP.TopAbs import (
    TopAbs_COMPOUND,
    TopAbs_COMPSOLID,
    TopAbs_EDGE,
    TopAbs_FACE,
    TopAbs_FORWARD,
    TopAbs_REVERSED,
    TopAbs_SHELL,
    TopAbs_SOLID,
    TopAbs_VERTEX,
    TopAbs_WIRE,
)
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import (
    TopoDS,
    TopoDS_Compound,
    TopoDS_CompSolid,
    TopoDS_Edge,
    TopoDS_Face,
    TopoDS_Iterator,
    TopoDS_Shape,
    TopoDS_Shell,
    TopoDS_Solid,
    TopoDS_Vertex,
    TopoDS_Wire,
)
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape, TopTools_IndexedMapOfShape

from ._faceplan import WriteBackError, first_last
from ._pcurve import piece_pcurve, rebased

__all__ = ["Registry", "Piece", "ShapeMaps", "index_map", "rebuild_face_edges", "rebuild_shape"]


def index_map(shape: TopoDS_Shape, kind) -> TopTools_IndexedMapOfShape:
    """``TopExp.MapShapes_s`` of one kind of sub-shape."""
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, kind, m)
    return m


def _list(shapes) -> list:
    return list(iter(shapes))


class ShapeMaps:
    """Index maps of a shape's faces, edges and vertices, and their adjacency."""

    def __init__(self, shape: TopoDS_Shape):
        self.faces = index_map(shape, TopAbs_FACE)
        self.edges = index_map(shape, TopAbs_EDGE)
        self.vertices = index_map(shape, TopAbs_VERTEX)
        self.e2f = TopTools_IndexedDataMapOfShapeListOfShape()
        TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, self.e2f)
        self.v2e = TopTools_IndexedDataMapOfShapeListOfShape()
        TopExp.MapShapesAndAncestors_s(shape, TopAbs_VERTEX, TopAbs_EDGE, self.v2e)

    def edge_faces(self, edge) -> set[int]:
        """0-based indices of the faces that use ``edge``."""
        return {self.faces.FindIndex(f) - 1 for f in _list(self.e2f.FindFromKey(edge))}

    def vertex_edges(self, vertex) -> set[int]:
        """1-based indices of the edges that use ``vertex``."""
        return {self.edges.FindIndex(e) for e in _list(self.v2e.FindFromKey(vertex))}


def _pnt(edge: TopoDS_Edge, t: float) -> np.ndarray:
    p = BRepAdaptor_Curve(edge).Value(t)
    return np.array([p.X(), p.Y(), p.Z()])


def in_range(edge: TopoDS_Edge, t: float) -> float:
    """``t`` brought into the edge's range (by whole periods on a closed edge)."""
    f, l_ = BRep_Tool.Range_s(edge)
    if f - 1e-12 <= t <= l_ + 1e-12:
        return min(max(t, f), l_)
    v1, v2 = first_last(edge)
    if v1.IsSame(v2) and l_ > f:
        t = f + (t - f) % (l_ - f)
        return t
    return min(max(t, f), l_)


@dataclass
class Piece:
    """One new edge replacing part ``[a, b]`` of an input edge (FORWARD sense)."""

    edge: TopoDS_Edge
    a: float
    b: float


@dataclass
class Registry:
    """Split points on the edges of one shape, merged within ``tol``.

    A point key is ``("v", vertex_index)`` for an existing vertex or
    ``("e", edge_index, k)`` for the k-th new point on an edge.
    """

    edges: TopTools_IndexedMapOfShape
    vertices: TopTools_IndexedMapOfShape
    tol: float
    points: dict[int, list[list]] = field(default_factory=dict)
    _new_vertices: dict[tuple, TopoDS_Vertex] = field(default_factory=dict)

    def add(self, edge: TopoDS_Edge, t: float) -> tuple:
        """Register parameter ``t`` of ``edge`` as a split point and return its key."""
        eidx = self.edges.FindIndex(edge)
        t = in_range(edge, t)
        p = _pnt(edge, t)
        for v in first_last(edge):
            q = BRep_Tool.Pnt_s(v)
            if np.linalg.norm(p - np.array([q.X(), q.Y(), q.Z()])) <= self.tol:
                return ("v", self.vertices.FindIndex(v))
        pts = self.points.setdefault(eidx, [])
        for k, (_, q) in enumerate(pts):
            if np.linalg.norm(p - q) <= self.tol:
                return ("e", eidx, k)
        pts.append([t, p])
        return ("e", eidx, len(pts) - 1)

    def param(self, key: tuple, edge: TopoDS_Edge) -> float:
        """Parameter of point ``key`` on ``edge`` (an edge it lies on)."""
        if key[0] == "e":
            return self.points[key[1]][key[2]][0]
        v = self.vertices.FindKey(key[1])
        first, last = first_last(edge)
        f, l_ = BRep_Tool.Range_s(edge)
        if first.IsSame(v):
            return f
        if last.IsSame(v):
            return l_
        raise WriteBackError("split vertex is not on the edge")  # pragma: no cover

    def vertex(self, key: tuple) -> TopoDS_Vertex:
        """The vertex of point ``key`` (created on first use)."""
        if key[0] == "v":
            return TopoDS.Vertex_s(self.vertices.FindKey(key[1]))
        if key not in self._new_vertices:
            t, p = self.points[key[1]][key[2]]
            edge = TopoDS.Edge_s(self.edges.FindKey(key[1]))
            v = TopoDS_Vertex()
            BRep_Builder().MakeVertex(
                v, gp_Pnt(*map(float, p)), max(BRep_Tool.Tolerance_s(edge), 1e-7)
            )
            self._new_vertices[key] = v
        return self._new_vertices[key]

    def used_vertices(self, keys) -> set[int]:
        """Indices of existing vertices among ``keys``."""
        return {k[1] for k in keys if k[0] == "v"}


def _periodic_curve(curve, span: float):
    """The curve itself, its basis or a periodic copy valid beyond its range; else None."""
    if isinstance(curve, Geom_TrimmedCurve):
        curve = curve.BasisCurve()
    if curve.IsPeriodic() and abs(curve.Period() - span) < 1e-9 * max(1.0, span):
        return curve
    if isinstance(curve, Geom_BSplineCurve) and curve.IsClosed():
        copy = curve.Copy()
        try:
            copy.SetPeriodic()
        except Exception:  # noqa: BLE001 - OCCT refuses: keep the old vertex
            return None
        if abs(copy.Period() - span) < 1e-9 * max(1.0, span):
            return copy
    return None


def make_pieces(reg: Registry, edge: TopoDS_Edge, drop_vertex: bool) -> tuple[list[Piece], bool]:
    """Split ``edge`` (FORWARD) at its registered points.

    Returns
    -------
    (pieces, rolled)
        The pieces in the edge's own sense and whether the old vertex was dropped.
    """
    edge = TopoDS.Edge_s(edge.Oriented(TopAbs_FORWARD))
    eidx = reg.edges.FindIndex(edge)
    f, l_ = BRep_Tool.Range_s(edge)
    cloc = TopLoc_Location()
    curve = BRep_Tool.Curve_s(edge, cloc, f, l_)
    tol = BRep_Tool.Tolerance_s(edge)
    v1, v2 = first_last(edge)
    pts = sorted(
        ((t, ("e", eidx, k)) for k, (t, _) in enumerate(reg.points.get(eidx, []))),
        key=lambda x: x[0],
    )
    ts = [t for t, _ in pts]
    verts = [reg.vertex(k) for _, k in pts]
    rolled = False
    ranges: list[tuple[float, float, TopoDS_Vertex, TopoDS_Vertex]] = []
    if drop_vertex and pts and v1.IsSame(v2):
        pc = _periodic_curve(curve, l_ - f)
        if pc is not None:
            curve, rolled = pc, True
            n = len(ts)
            for i in range(n):
                b = ts[i + 1] if i + 1 < n else ts[0] + (l_ - f)
                ranges.append((ts[i], b, verts[i], verts[(i + 1) % n]))
    if not rolled:
        bounds = [f, *ts, l_]
        vs = [v1, *verts, v2]
        ranges = [(bounds[i], bounds[i + 1], vs[i], vs[i + 1]) for i in range(len(ts) + 1)]
    builder = BRep_Builder()
    pieces = []
    for a, b, va, vb in ranges:
        e = TopoDS_Edge()
        builder.MakeEdge(e, rebased(curve, a, b) if rolled else curve, cloc, tol)
        builder.Add(e, va.Oriented(TopAbs_FORWARD))
        builder.Add(e, vb.Oriented(TopAbs_REVERSED))
        builder.Range(e, a, b)
        pieces.append(Piece(e, a, b))
    return pieces, rolled


def add_piece_pcurves(
    pieces: list[Piece], edge: TopoDS_Edge, face: TopoDS_Face, target: TopoDS_Face | None = None
) -> list:
    """Give each piece the pcurve of ``edge`` on ``face`` (restricted / rolled over).

    The pcurves are registered on ``target``'s surface (``face``'s when None) and also
    returned, in the order of ``pieces``.
    """
    f, l_ = BRep_Tool.Range_s(edge, face)
    c2d = BRep_Tool.CurveOnSurface_s(edge, face, f, l_)
    if c2d is None:
        raise WriteBackError("loop edge has no pcurve on its face")
    out = [piece_pcurve(c2d, f, l_, p.a, p.b) for p in pieces]
    if target is not None:
        builder = BRep_Builder()
        tol = BRep_Tool.Tolerance_s(edge)
        for p, c in zip(pieces, out, strict=True):
            builder.UpdateEdge(p.edge, c, target, tol)
            builder.Range(p.edge, p.a, p.b)
    return out


def oriented_pieces(pieces: list[Piece], edge: TopoDS_Edge) -> list[TopoDS_Edge]:
    """The pieces in the traversal order of the oriented ``edge``."""
    if edge.Orientation() == TopAbs_REVERSED:
        return [TopoDS.Edge_s(p.edge.Reversed()) for p in reversed(pieces)]
    return [p.edge for p in pieces]


def _uses(face: TopoDS_Face, edge: TopoDS_Edge) -> int:
    """How often ``edge`` occurs in the face's wires (an edge on a surface shared by two
    faces, e.g. torus quarters, has two pcurves on it but is used once per face)."""
    n = 0
    exp = TopExp_Explorer(face, TopAbs_EDGE)
    while exp.More():
        n += exp.Current().IsSame(edge)
        exp.Next()
    return n


def rebuild_face_edges(
    face: TopoDS_Face,
    edges: TopTools_IndexedMapOfShape,
    pieces: dict[int, list[Piece]],
    alias: dict[int, tuple] | None = None,
) -> TopoDS_Face:
    """A copy of ``face`` on the same surface with replaced edges swapped for their pieces.

    ``alias`` maps the arcs of a merged loop to ``(merged index, merged edge)``: the
    first arc met in a wire is replaced by all the merged edge's pieces, the others
    are dropped.
    """
    alias = alias or {}
    fwd = TopoDS.Face_s(face.Oriented(TopAbs_FORWARD))
    loc = TopLoc_Location()
    surf = BRep_Tool.Surface_s(fwd, loc)
    builder = BRep_Builder()
    new = TopoDS_Face()
    builder.MakeFace(new, surf, loc, BRep_Tool.Tolerance_s(fwd))
    builder.NaturalRestriction(new, BRep_Tool.NaturalRestriction_s(fwd))
    exp = TopExp_Explorer(fwd, TopAbs_WIRE)
    while exp.More():
        wire = TopoDS_Wire()
        builder.MakeWire(wire)
        it = TopoDS_Iterator(exp.Current())
        done: set[int] = set()
        while it.More():
            e = TopoDS.Edge_s(it.Value())
            idx = edges.FindIndex(e)
            if idx in alias:
                mi, merged = alias[idx]
                if mi not in done:
                    done.add(mi)
                    m = TopoDS.Edge_s(merged.Oriented(e.Orientation()))
                    add_piece_pcurves(pieces[mi], m, fwd, new)
                    for p in oriented_pieces(pieces[mi], m):
                        builder.Add(wire, p)
            elif idx in pieces:
                if BRep_Tool.IsClosed_s(e, fwd) and _uses(fwd, e) > 1:
                    raise WriteBackError("a split edge is a seam of a neighbouring face")
                add_piece_pcurves(pieces[idx], e, fwd, new)
                for p in oriented_pieces(pieces[idx], e):
                    builder.Add(wire, p)
            else:
                builder.Add(wire, e)
            it.Next()
        wire.Closed(True)
        builder.Add(new, wire)
        exp.Next()
    return TopoDS.Face_s(new.Oriented(face.Orientation()))


_MAKERS = {
    TopAbs_COMPOUND: (TopoDS_Compound, "MakeCompound"),
    TopAbs_COMPSOLID: (TopoDS_CompSolid, "MakeCompSolid"),
    TopAbs_SOLID: (TopoDS_Solid, "MakeSolid"),
    TopAbs_SHELL: (TopoDS_Shell, "MakeShell"),
}


def rebuild_shape(
    shape: TopoDS_Shape, faces: TopTools_IndexedMapOfShape, replace: dict[int, list[TopoDS_Face]]
) -> TopoDS_Shape:
    """``shape`` with faces replaced (index -> new faces); untouched sub-shapes are reused."""
    new, _ = _rebuild(shape, faces, replace)
    return new


def _as_used(new: list, mapped, used) -> list:
    """The new faces oriented for one use of a face (a face shared by two solids is used
    with both orientations; the replacements carry the mapped occurrence's)."""
    if used.Orientation() == mapped.Orientation():
        return new
    return [TopoDS.Face_s(f.Reversed()) for f in new]


def _rebuild(shape, faces, replace):
    kind = shape.ShapeType()
    if kind == TopAbs_FACE:
        idx = faces.FindIndex(shape)
        if idx in replace:
            new = _as_used(replace[idx], faces.FindKey(idx), shape)
            if len(new) == 1:
                return new[0], True
            shell = TopoDS_Shell()
            BRep_Builder().MakeShell(shell)
            for f in new:
                BRep_Builder().Add(shell, f)
            return shell, True
        return shape, False
    if kind not in _MAKERS:
        return shape, False
    children, changed = [], False
    it = TopoDS_Iterator(shape)
    while it.More():
        child = it.Value()
        if kind == TopAbs_SHELL and child.ShapeType() == TopAbs_FACE:
            idx = faces.FindIndex(child)
            if idx in replace:
                children.extend(_as_used(replace[idx], faces.FindKey(idx), child))
                changed = True
            else:
                children.append(child)
        else:
            c, ch = _rebuild(child, faces, replace)
            children.append(c)
            changed |= ch
        it.Next()
    if not changed:
        return shape, False
    cls, maker = _MAKERS[kind]
    out = cls()
    builder = BRep_Builder()
    getattr(builder, maker)(out)
    for c in children:
        builder.Add(out, c)
    if kind == TopAbs_SHELL:
        out.Closed(BRep_Tool.IsClosed_s(out))
    elif kind == TopAbs_SOLID:
        out.Closed(True)
    return out, True
