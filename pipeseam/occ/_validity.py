"""Validity of rebuilt faces: small repairs, and which faces make a shape invalid.

:func:`valid_after_repair`: a rebuilt face whose edges' pcurves miss their 3-D
curves by a little more than the edge tolerance (a B-spline loop edge split into
pieces) is repaired by raising those edges' tolerances to the measured deviation,
as long as that stays well within the write-back tolerance.

Every rebuilt face may be valid on its own while the shape they form is not: an
edge of a loop that one face split and its neighbour did not leaves a free edge,
and the shell is then open.  :func:`culprits` names the input faces to blame, so
the write-back can keep just those unchanged (issue: one bad face must never
revert the whole model).  When nothing local can be blamed the caller bisects.
"""

from __future__ import annotations

from OCP.BRep import BRep_Tool
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.ShapeFix import ShapeFix_Edge, ShapeFix_ShapeTolerance
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_VERTEX
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape, TopTools_IndexedMapOfShape

from ._topology import ShapeMaps

__all__ = ["culprits", "free_edge_count", "valid_after_repair"]


def valid_after_repair(face, max_tolerance: float) -> bool:
    """Whether ``face`` is valid, after raising the tolerance of edges whose curve on
    the face's surface misses their 3-D curve (``ShapeFix_Edge.FixSameParameter``).

    The repair is kept only where each such edge's tolerance stays within
    ``max_tolerance``; the edges are changed in place (shared pieces too, which is
    what their neighbours need as well).  When the face is not valid after all, every
    tolerance the repair raised is set back: the edges' vertices are often the input
    shape's own, and a rejected repair must not leave them (and the input) with a
    tolerance of the size of the pcurve's error.
    """
    an = BRepCheck_Analyzer(face)
    if an.IsValid():
        return True
    fe = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(face, TopAbs_EDGE, fe)
    fixed = False
    before: list[tuple[object, float]] = []
    for j in range(1, fe.Extent() + 1):
        e = TopoDS.Edge_s(fe.FindKey(j))
        res = an.Result(e)
        if res is None or not any(int(st) for st in res.StatusOnShape(face)):
            continue
        ends = (TopExp.FirstVertex_s(e), TopExp.LastVertex_s(e))
        before += [(e, BRep_Tool.Tolerance_s(e))]
        before += [(v, BRep_Tool.Tolerance_s(v)) for v in ends if not v.IsNull()]
        ShapeFix_Edge().FixSameParameter(e)
        fixed = True
        if BRep_Tool.Tolerance_s(e) > max_tolerance:
            break
    else:
        if fixed and BRepCheck_Analyzer(face).IsValid():
            return True
    _restore(before)
    return False


def _restore(tolerances: list[tuple[object, float]]) -> None:
    """Set the tolerances of edges and vertices back (the first value noted of each)."""
    fix = ShapeFix_ShapeTolerance()
    for shape, tol in reversed(tolerances):
        kind = TopAbs_VERTEX if shape.ShapeType() == TopAbs_VERTEX else TopAbs_EDGE
        fix.SetTolerance(shape, tol, kind)


def _edge_faces(shape: TopoDS_Shape) -> TopTools_IndexedDataMapOfShapeListOfShape:
    m = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, m)
    return m


def _free_edges(m: TopTools_IndexedDataMapOfShapeListOfShape) -> list[tuple[object, list]]:
    out = []
    for i in range(1, m.Extent() + 1):
        faces = list(m.FindFromIndex(i))
        e = TopoDS.Edge_s(m.FindKey(i))
        if len(faces) == 1 and not BRep_Tool.Degenerated_s(e):
            if not BRep_Tool.IsClosed_s(e, TopoDS.Face_s(faces[0])):
                out.append((e, faces))
    return out


def free_edge_count(shape: TopoDS_Shape) -> int:
    """Edges used by exactly one face (not seams, not degenerated)."""
    return len(_free_edges(_edge_faces(shape)))


def culprits(new_shape: TopoDS_Shape, replace: dict[int, list], maps: ShapeMaps,
             planned: set[int], free_before: int) -> set[int]:
    """Input faces (0-based, among ``planned``) to blame for ``new_shape`` being invalid.

    Parameters
    ----------
    new_shape : the combined shape
    replace : ``{input face index + 1: [new faces]}`` (seamed and rebuilt neighbours)
    maps : the input's :class:`ShapeMaps`
    planned : the input faces that were seamed
    free_before : free edges of the input (an open shell has some already)

    Returns
    -------
    set of int
        Seamed faces whose output faces are invalid, or that touch a new free edge;
        a rebuilt neighbour is blamed on the seamed faces it shares an edge with.
        Empty when nothing local was found.
    """
    rebuilt = TopTools_IndexedMapOfShape()  # the new faces, and which input face each is
    origin: list[int] = []
    for key, new in replace.items():
        for f in new:
            if rebuilt.Add(f) > len(origin):
                origin.append(key - 1)

    def source(face) -> int:
        k = rebuilt.FindIndex(face)
        return origin[k - 1] if k else maps.faces.FindIndex(face) - 1

    bad: set[int] = set()
    fmap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(new_shape, TopAbs_FACE, fmap)
    for i in range(1, fmap.Extent() + 1):
        face = TopoDS.Face_s(fmap.FindKey(i))
        if not BRepCheck_Analyzer(face).IsValid():
            bad.add(source(face))
    free = _free_edges(_edge_faces(new_shape))
    if len(free) > free_before:
        for _, faces in free:
            bad.update(source(f) for f in faces)
    blamed = {b for b in bad if b in planned}
    for b in bad - planned:  # a rebuilt neighbour: blame the seamed faces beside it
        if b < 0:
            continue
        face = maps.faces.FindKey(b + 1)
        fe = TopTools_IndexedMapOfShape()
        TopExp.MapShapes_s(face, TopAbs_EDGE, fe)
        for j in range(1, fe.Extent() + 1):
            blamed |= maps.edge_faces(fe.FindKey(j)) & planned
    return blamed
