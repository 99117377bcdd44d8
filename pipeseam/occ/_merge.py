"""Merging a loop made of several arcs of one circle into one closed edge.

Fused primitives (a bend built from a cylinder and a torus, fused) have loops split at
the other face's native seam vertex. When both native seams are being replaced, those
vertices carry nothing any more; merging the arcs into one closed edge lets the loop be
split at the new seam points only, so ``split`` patches keep four sides.
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.Geom import Geom_Circle, Geom_TrimmedCurve
from OCP.Geom2d import Geom2d_TrimmedCurve
from OCP.TopAbs import TopAbs_FORWARD, TopAbs_REVERSED
from OCP.TopExp import TopExp
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS, TopoDS_Edge, TopoDS_Face

from ._faceplan import first_last
from ._pcurve import uv_of

__all__ = ["merged_loop_edge", "merge_loops"]


def _circle(edge: TopoDS_Edge):
    loc = TopLoc_Location()
    f, l_ = BRep_Tool.Range_s(edge)
    curve = BRep_Tool.Curve_s(edge, loc, f, l_)
    if isinstance(curve, Geom_TrimmedCurve):
        curve = curve.BasisCurve()
    if not isinstance(curve, Geom_Circle):
        return None
    circ = curve.Circ().Transformed(loc.Transformation())
    return curve, loc, circ


def _offset(a, b) -> float | None:
    """Angle to add to a parameter of circle ``b`` to get that of circle ``a``, or None.

    The circles must coincide with the same sense (their parameter origins may differ).
    """
    pa, pb = a.Position(), b.Position()
    tol = 1e-9 * max(1.0, a.Radius())
    if not (
        abs(a.Radius() - b.Radius()) <= tol
        and pa.Location().Distance(pb.Location()) <= tol
        and pa.Direction().IsEqual(pb.Direction(), 1e-9)
    ):
        return None
    xb = pb.XDirection()
    return float(np.arctan2(xb.Dot(pa.YDirection()), xb.Dot(pa.XDirection())))


def merged_loop_edge(
    loop: list[TopoDS_Edge],
    faces: list[TopoDS_Face],
    periods: dict[int, np.ndarray],
) -> TopoDS_Edge | None:
    """One closed edge on the circle of a loop's arcs, with pcurves on ``faces``; or None.

    Parameters
    ----------
    loop : list of TopoDS_Edge
        The loop's edges (oriented as in one face's wire), two or more.
    faces : list of TopoDS_Face
        Every face that uses the loop's edges (FORWARD); the merged edge gets a pcurve
        on each, continuing the first arc's pcurve (lines and periodic curves only).
    periods : dict
        Position in ``faces`` -> period vector by which the arcs' pcurves on that face
        may be shifted against each other (only faces being seamed; others: none).

    Returns
    -------
    TopoDS_Edge or None
        FORWARD in the circle's sense, its vertex the first arc's first vertex.
    """
    circles = [_circle(e) for e in loop]
    if any(c is None for c in circles):
        return None
    offsets = [_offset(circles[0][2], c[2]) for c in circles]
    if any(d is None for d in offsets):
        return None
    ranges = [BRep_Tool.Range_s(e) for e in loop]
    if abs(sum(b - a for a, b in ranges) - 2 * np.pi) > 1e-9:
        return None
    e1 = TopoDS.Edge_s(loop[0].Oriented(TopAbs_FORWARD))
    a1 = ranges[0][0]
    pcurves = []
    for k, face in enumerate(faces):
        c1 = BRep_Tool.CurveOnSurface_s(e1, face, 0.0, 0.0)
        if c1 is None:
            return None
        if isinstance(c1, Geom2d_TrimmedCurve):
            c1 = c1.BasisCurve()
        if not (c1.IsPeriodic() or c1.LastParameter() > 1e50):
            return None
        per = periods.get(k, np.zeros(2))
        for e, (a, b), dj in zip(loop, ranges, offsets, strict=True):
            cj = BRep_Tool.CurveOnSurface_s(TopoDS.Edge_s(e.Oriented(TopAbs_FORWARD)), face, 0, 0)
            if cj is None:
                return None
            for t in np.linspace(a, b, 4):
                tm = a1 + (t + dj - a1) % (2 * np.pi)
                d = uv_of(c1, tm) - uv_of(cj, t)
                if np.linalg.norm(per) > 0:
                    k_ = np.dot(d, per) / np.dot(per, per)
                    d = d - np.round(k_) * per
                if np.linalg.norm(d) > 1e-7:
                    return None
        pcurves.append(c1)
    curve, loc, _ = circles[0]
    v1, _ = first_last(e1)
    builder = BRep_Builder()
    tol = max(BRep_Tool.Tolerance_s(e) for e in loop)
    merged = TopoDS_Edge()
    builder.MakeEdge(merged, curve, loc, tol)
    builder.Add(merged, v1.Oriented(TopAbs_FORWARD))
    builder.Add(merged, v1.Oriented(TopAbs_REVERSED))
    for face, c in zip(faces, pcurves, strict=True):
        builder.UpdateEdge(merged, c, face, tol)
    builder.Range(merged, a1, a1 + 2 * np.pi)
    return merged


def merge_loops(plans, maps, edges, removed: set[int], keep: set[int] = frozenset()
                ) -> dict[int, tuple]:
    """Merge loops made of arcs of one circle whose inner vertices carry nothing else.

    Replaces such loops in the plans by one closed edge (added to ``edges``), adds the
    arcs to ``removed`` and returns ``{arc index: (merged index, merged edge)}``.
    Loops of the faces in ``keep`` stay as they are.
    """
    alias: dict[int, tuple] = {}
    merged: dict[frozenset, TopoDS_Edge] = {}
    kept = {maps.edges.FindIndex(e) for f in keep if f in plans
            for loop in plans[f].info.loops for e in loop}
    for plan in plans.values():
        for li, loop in enumerate(plan.info.loops):
            if len(loop) < 2:
                continue
            idxs = frozenset(maps.edges.FindIndex(e) for e in loop)
            if idxs & kept:
                continue
            if idxs not in merged:
                verts = [v for e in loop for v in (TopExp.FirstVertex_s(e), TopExp.LastVertex_s(e))]
                if not all(maps.vertex_edges(v) <= idxs | removed for v in verts):
                    continue
                fids = sorted(set().union(*(maps.edge_faces(maps.edges.FindKey(i)) for i in idxs)))
                faces = [
                    TopoDS.Face_s(maps.faces.FindKey(f + 1).Oriented(TopAbs_FORWARD)) for f in fids
                ]
                periods = {k: plans[f].info.period for k, f in enumerate(fids) if f in plans}
                try:
                    m = merged_loop_edge(loop, faces, periods)
                except Exception:  # noqa: BLE001 - OCCT failure: keep the arcs
                    m = None
                if m is None:
                    continue
                merged[idxs] = m
                mi = edges.Add(m)
                for i in idxs:
                    alias[i] = (mi, m)
            m = merged[idxs]
            first = next(e for e in loop if maps.edges.FindIndex(e) == min(idxs))
            # the merged edge runs in the sense of its first arc (FORWARD)
            ref = TopoDS.Edge_s(first)
            plan.info.loops[li] = [TopoDS.Edge_s(m.Oriented(ref.Orientation()))]
            removed |= idxs
    return alias
