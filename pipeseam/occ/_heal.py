"""Heals of a shape whose STEP file does not re-read as written, for :mod:`.roundtrip`.

``merge-shared-vertex-wires`` (:func:`_heal_shared_vertices`: the wires of a face that
share a vertex joined into one wire through it), ``shapefix-faces``
(:func:`_heal_faces`: ``ShapeFix_Face`` on given faces) and :func:`_shapefix`
(``ShapeFix_Shape``); each returns the healed shape, the order they are tried in is
:func:`pipeseam.occ.roundtrip._heal`'s.
"""

from __future__ import annotations

import math

from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepTools import BRepTools_ReShape, BRepTools_WireExplorer
from OCP.ShapeFix import ShapeFix_Face, ShapeFix_Shape
from OCP.TopAbs import TopAbs_FORWARD, TopAbs_VERTEX, TopAbs_WIRE
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Face, TopoDS_Shape, TopoDS_Wire

from .io import faces_of


def _wires(face: TopoDS_Face) -> list[TopoDS_Wire]:
    out = []
    exp = TopExp_Explorer(face, TopAbs_WIRE)
    while exp.More():
        out.append(TopoDS.Wire_s(exp.Current()))
        exp.Next()
    return out


def _ordered_edges(wire: TopoDS_Wire, face: TopoDS_Face) -> list:
    out = []
    exp = BRepTools_WireExplorer(wire, face)
    while exp.More():
        out.append(exp.Current())
        exp.Next()
    return out


def _uv(edge, face: TopoDS_Face, end: bool):
    first, last = BRep_Tool.Range_s(edge, face)
    c2d = BRep_Tool.CurveOnSurface_s(edge, face, first, last)
    if c2d is None:
        return None
    reversed_ = edge.Orientation() != TopAbs_FORWARD
    return c2d.Value(first if end == reversed_ else last)


def _vertex_keys(wire: TopoDS_Wire) -> set:
    keys = set()
    exp = TopExp_Explorer(wire, TopAbs_VERTEX)
    while exp.More():
        keys.add(hash(exp.Current()))  # OCP hashes as IsSame: TShape and location
        exp.Next()
    return keys


def _shares_vertex(face: TopoDS_Face) -> bool:
    """Two wires of the face use the same vertex."""
    wires = _wires(face)
    if len(wires) < 2:
        return False
    seen: set = set()
    for w in wires:
        keys = _vertex_keys(w)
        if keys & seen:
            return True
        seen |= keys
    return False


def _splice(a: list, b: list, face: TopoDS_Face) -> list | None:
    """Edges of wire ``a`` with wire ``b`` inserted where they share a vertex, or None.

    Of the places where an edge of ``a`` ends in a vertex that an edge of ``b``
    starts from, the one where the pcurves meet in (u, v) is taken (a seam vertex
    is on both sides of the parameter domain).
    """
    best = None
    tol = 0.0
    for k, e in enumerate(a):
        v = TopExp.LastVertex_s(e, True)
        p = _uv(e, face, end=True)
        if p is None:
            return None
        for m, f in enumerate(b):
            if not TopExp.FirstVertex_s(f, True).IsSame(v):
                continue
            q = _uv(f, face, end=False)
            if q is None:
                return None
            d = p.Distance(q)
            if best is None or d < best[0]:
                best = (d, k, m)
                tol = BRep_Tool.Tolerance_s(v)
    if best is None:
        return None
    surf = BRepAdaptor_Surface(face)
    u0, u1, v0, v1 = surf.FirstUParameter(), surf.LastUParameter(), surf.FirstVParameter(), \
        surf.LastVParameter()
    span = max(abs(u1 - u0), abs(v1 - v0), 1.0) if all(map(math.isfinite, (u0, u1, v0, v1))) \
        else 1.0
    # the pcurves meet within the vertex's tolerance (in u, v), not across the seam
    if best[0] > max(10 * max(surf.UResolution(tol), surf.VResolution(tol)), 1e-7 * span):
        return None
    _, k, m = best
    return a[: k + 1] + b[m:] + b[:m] + a[k + 1:]


def _merge_shared_vertex_wires(face: TopoDS_Face) -> TopoDS_Face | None:
    """The face with its wires that share a vertex joined into one wire, or None."""
    fwd = TopoDS.Face_s(face.Oriented(TopAbs_FORWARD))
    wires = _wires(fwd)
    edges = [_ordered_edges(w, fwd) for w in wires]
    keys = [_vertex_keys(w) for w in wires]
    joined = False
    while True:
        pair = next(((i, j) for i in range(len(edges)) for j in range(len(edges))
                     if i != j and keys[i] & keys[j]), None)
        if pair is None:
            break
        i, j = pair
        seq = _splice(edges[i], edges[j], fwd)
        if seq is None:
            seq = _splice(edges[j], edges[i], fwd)
            i, j = j, i
        if seq is None:
            return None
        edges[i], keys[i] = seq, keys[i] | keys[j]
        del edges[j], keys[j]
        joined = True
    if not joined:
        return None
    builder = BRep_Builder()
    new = TopoDS.Face_s(fwd.EmptyCopied())
    for seq in edges:
        wire = TopoDS_Wire()
        builder.MakeWire(wire)
        for e in seq:
            builder.Add(wire, e)
        wire.Closed(True)
        builder.Add(new, wire)
    if not BRepCheck_Analyzer(new).IsValid():
        return None
    return TopoDS.Face_s(new.Oriented(face.Orientation()))


def _replace_faces(shape: TopoDS_Shape, new: dict[int, TopoDS_Face]) -> TopoDS_Shape:
    faces = faces_of(shape)
    reshape = BRepTools_ReShape()
    for i, f in new.items():
        reshape.Replace(faces[i], f)
    return reshape.Apply(shape)


def _heal_shared_vertices(shape: TopoDS_Shape) -> tuple[TopoDS_Shape, str] | None:
    new = {}
    for i, face in enumerate(faces_of(shape)):
        if _shares_vertex(face):
            merged = _merge_shared_vertex_wires(face)
            if merged is not None:
                new[i] = merged
    if not new:
        return None
    return _replace_faces(shape, new), f"merge-shared-vertex-wires (faces {sorted(new)})"


def _shapefix(shape: TopoDS_Shape) -> TopoDS_Shape:
    fix = ShapeFix_Shape(shape)
    fix.Perform()
    return fix.Shape()


def _heal_faces(shape: TopoDS_Shape, indices: list[int]) -> tuple[TopoDS_Shape, str] | None:
    faces = faces_of(shape)
    new = {}
    for i in indices:
        if i >= len(faces):
            continue
        fix = ShapeFix_Face(faces[i])
        fix.Perform()
        face = fix.Face()
        if not face.IsSame(faces[i]):
            new[i] = TopoDS.Face_s(face)
    if not new:
        return None
    return _replace_faces(shape, new), f"shapefix-faces (faces {sorted(new)})"
