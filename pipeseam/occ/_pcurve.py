"""Curves on surfaces for the seam write-back: projection, fitting, pieces, edges.

Everything here works on one face's own surface and its ``(u, v)`` parameters.
A *shift* is a translation of a pcurve by whole periods of a periodic surface.
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.BRepLib import BRepLib
from OCP.Geom import Geom_Surface
from OCP.Geom2d import Geom2d_BSplineCurve, Geom2d_Curve, Geom2d_TrimmedCurve
from OCP.Geom2dAPI import Geom2dAPI_Interpolate, Geom2dAPI_PointsToBSpline
from OCP.GeomAbs import GeomAbs_C2
from OCP.GeomAPI import GeomAPI_ProjectPointOnCurve
from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Vec2d
from OCP.ShapeAnalysis import ShapeAnalysis_Surface
from OCP.TColgp import TColgp_Array1OfPnt2d, TColgp_HArray1OfPnt2d
from OCP.TColStd import TColStd_Array1OfReal, TColStd_HArray1OfReal
from OCP.TopAbs import TopAbs_FORWARD, TopAbs_REVERSED
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS_Edge, TopoDS_Vertex

__all__ = [
    "project_polyline",
    "fit_pcurve",
    "translated",
    "piece_pcurve",
    "edge_from_pcurve",
    "edge_deviation",
    "uv_of",
    "rebased",
    "settle_tolerance",
]


def uv_of(c2d: Geom2d_Curve, t: float) -> np.ndarray:
    """Return the point of a pcurve at parameter ``t`` as an array ``(u, v)``."""
    p = c2d.Value(t)
    return np.array([p.X(), p.Y()])


def project_polyline(
    surf: Geom_Surface,
    points: np.ndarray,
    tol: float,
    periods: tuple[float | None, float | None],
    uv_box: tuple[float, float, float, float],
) -> np.ndarray:
    """Project 3-D points onto a surface and unwrap the periodic parameters.

    Parameters
    ----------
    surf : Geom_Surface
        The surface, located (global coordinates).
    points : (n, 3) ndarray
        The polyline.
    tol : float
        Projection precision.
    periods : (float or None, float or None)
        Period of u and of v, ``None`` where not periodic.
    uv_box : (umin, umax, vmin, vmax)
        The face's parameter box; the unwrapped curve is shifted by whole periods so its
        middle lies closest to the box centre.

    Returns
    -------
    (n, 2) ndarray
        ``(u, v)`` per point, continuous across the periods.
    """
    sas = ShapeAnalysis_Surface(surf)
    uv = np.empty((len(points), 2))
    prev = None
    for i, p in enumerate(np.asarray(points, dtype=float)):
        gp = gp_Pnt(*map(float, p))
        q = sas.ValueOfUV(gp, tol) if prev is None else sas.NextValueOfUV(prev, gp, tol)
        uv[i] = (q.X(), q.Y())
        prev = q
    centre = ((uv_box[0] + uv_box[1]) / 2, (uv_box[2] + uv_box[3]) / 2)
    for k, per in enumerate(periods):
        if per:
            uv[:, k] = np.unwrap(uv[:, k], period=per)
            mid = uv[len(uv) // 2, k]
            uv[:, k] += per * np.round((centre[k] - mid) / per)
    return uv


def _arr2d(uv: np.ndarray) -> TColgp_Array1OfPnt2d:
    arr = TColgp_Array1OfPnt2d(1, len(uv))
    for i, (u, v) in enumerate(uv):
        arr.SetValue(i + 1, gp_Pnt2d(float(u), float(v)))
    return arr


def fit_pcurve(uv: np.ndarray, params: np.ndarray, tol2d: float) -> Geom2d_BSplineCurve:
    """Approximate points in the parameter plane by a B-spline through both end points.

    Parameters
    ----------
    uv : (n, 2) ndarray
        The points (n >= 2).
    params : (n,) ndarray
        Increasing curve parameters of the points (e.g. 3-D chord length).
    tol2d : float
        Approximation tolerance in the parameter plane.

    Returns
    -------
    Geom2d_BSplineCurve
        Its first and last poles are exactly ``uv[0]`` and ``uv[-1]``.
    """
    uv = np.asarray(uv, dtype=float)
    if len(uv) < 4:
        pts = TColgp_HArray1OfPnt2d(1, len(uv))
        par = TColStd_HArray1OfReal(1, len(uv))
        for i, (u, v) in enumerate(uv):
            pts.SetValue(i + 1, gp_Pnt2d(float(u), float(v)))
            par.SetValue(i + 1, float(params[i]))
        interp = Geom2dAPI_Interpolate(pts, par, False, 1e-9)
        interp.Perform()
        curve = interp.Curve()
    else:
        par = TColStd_Array1OfReal(1, len(uv))
        for i, t in enumerate(params):
            par.SetValue(i + 1, float(t))
        curve = Geom2dAPI_PointsToBSpline(_arr2d(uv), par, 3, 8, GeomAbs_C2, tol2d).Curve()
    # move the ends onto the exact points by a correction spread linearly over all poles
    # (moving only the end poles would put a hook at the ends that can cross the loop)
    n = curve.NbPoles()
    p0, p1 = curve.Pole(1), curve.Pole(n)
    d0 = uv[0] - np.array([p0.X(), p0.Y()])
    d1 = uv[-1] - np.array([p1.X(), p1.Y()])
    for i in range(1, n + 1):
        w = (i - 1) / max(n - 1, 1)
        p = curve.Pole(i)
        q = np.array([p.X(), p.Y()]) + (1 - w) * d0 + w * d1
        curve.SetPole(i, gp_Pnt2d(float(q[0]), float(q[1])))
    curve.SetPole(1, gp_Pnt2d(float(uv[0, 0]), float(uv[0, 1])))
    curve.SetPole(n, gp_Pnt2d(float(uv[-1, 0]), float(uv[-1, 1])))
    return curve


def translated(c2d: Geom2d_Curve, shift: np.ndarray) -> Geom2d_Curve:
    """Return ``c2d`` (the same handle when ``shift`` is zero) translated by ``shift``."""
    if abs(shift[0]) < 1e-15 and abs(shift[1]) < 1e-15:
        return c2d
    return c2d.Translated(gp_Vec2d(float(shift[0]), float(shift[1])))


def piece_pcurve(c2d: Geom2d_Curve, first: float, last: float, a: float, b: float) -> Geom2d_Curve:
    """Return a pcurve valid on ``[a, b]`` for a piece of an edge whose pcurve is ``c2d``.

    ``c2d`` is the pcurve of a closed edge on ``[first, last]``; for ``b > last`` (a piece
    that rolls over the old vertex) the curve continues as ``c2d(t - (last - first))``
    translated by ``c2d(last) - c2d(first)``. Lines and periodic curves continue
    naturally and are returned as they are; other curves are re-interpolated.
    """
    if b <= last + 1e-12 and a >= first - 1e-12:
        return c2d
    period = last - first
    jump = uv_of(c2d, last) - uv_of(c2d, first)

    def wanted(t: float) -> np.ndarray:
        if t <= last:
            return uv_of(c2d, t)
        return uv_of(c2d, t - period) + jump

    ts = np.linspace(a, b, 9)
    candidates = [c2d]
    if isinstance(c2d, Geom2d_TrimmedCurve):
        candidates.append(c2d.BasisCurve())  # e.g. a trimmed line continues as the line
    for cand in candidates:
        if cand.IsPeriodic() or (cand.LastParameter() >= b and cand.FirstParameter() <= a):
            if all(np.linalg.norm(uv_of(cand, t) - wanted(t)) < 1e-9 for t in ts):
                return rebased(cand, a, b)
    if np.linalg.norm(jump) < 1e-12 and hasattr(c2d, "SetPeriodic") and not c2d.IsPeriodic():
        copy = c2d.Copy()
        try:
            copy.SetPeriodic()
        except Exception:  # noqa: BLE001 - not closed: interpolate below
            copy = None
        if copy is not None and abs(copy.Period() - period) < 1e-9 * max(1.0, period):
            copy = rebased(copy, a, b)
            if all(np.linalg.norm(uv_of(copy, t) - wanted(t)) < 1e-9 for t in ts):
                return copy
    ts = np.linspace(a, b, 129)
    pts = TColgp_HArray1OfPnt2d(1, len(ts))
    par = TColStd_HArray1OfReal(1, len(ts))
    for i, t in enumerate(ts):
        w = wanted(t)
        pts.SetValue(i + 1, gp_Pnt2d(float(w[0]), float(w[1])))
        par.SetValue(i + 1, float(t))
    interp = Geom2dAPI_Interpolate(pts, par, False, 1e-12)
    interp.Perform()
    return interp.Curve()


def rebased(curve, a: float, b: float):
    """A periodic B-spline curve whose nominal range contains ``[a, b]``.

    OCCT evaluates periodic curves anywhere, but some algorithms (``BRepGProp``) only
    integrate well inside the nominal range; a copy with its origin moved to ``a``
    (a knot inserted there) fixes that. Other curves are returned unchanged.
    """
    if not hasattr(curve, "SetOrigin") or not curve.IsPeriodic():
        return curve
    if curve.FirstParameter() - 1e-12 <= a and b <= curve.LastParameter() + 1e-12:
        return curve
    period = curve.LastParameter() - curve.FirstParameter()
    u = curve.FirstParameter() + (a - curve.FirstParameter()) % period
    copy = curve.Copy()
    try:
        copy.InsertKnot(u, 1, 1e-12)
        index = min(range(1, copy.NbKnots() + 1), key=lambda i: abs(copy.Knot(i) - u))
        copy.SetOrigin(index)
    except Exception:  # noqa: BLE001 - keep the curve as it is
        return curve
    ok = copy.FirstParameter() - 1e-9 <= a and b <= copy.LastParameter() + 1e-9
    for t in np.linspace(a, b, 7):
        p, q = curve.Value(t), copy.Value(t)
        ok = ok and p.Distance(q) < 1e-9
    return copy if ok else curve


def edge_from_pcurve(
    c2d: Geom2d_Curve,
    surf: Geom_Surface,
    loc: TopLoc_Location,
    v1: TopoDS_Vertex,
    v2: TopoDS_Vertex,
    first: float,
    last: float,
    tol: float,
) -> TopoDS_Edge:
    """Make an edge from a pcurve on a (located) surface between two given vertices.

    The 3-D curve is computed from the pcurve (``BRepLib.BuildCurves3d_s``).
    """
    builder = BRep_Builder()
    edge = TopoDS_Edge()
    builder.MakeEdge(edge)
    builder.UpdateEdge(edge, c2d, surf, loc, tol)
    builder.Add(edge, v1.Oriented(TopAbs_FORWARD))
    builder.Add(edge, v2.Oriented(TopAbs_REVERSED))
    builder.Range(edge, first, last)
    BRepLib.BuildCurves3d_s(edge, 1e-7)
    settle_tolerance(edge, tol)
    return edge


def settle_tolerance(edge: TopoDS_Edge, tol: float) -> None:
    """Re-check the edge's curves against each other and raise its tolerance as needed.

    ``BuildCurves3d`` marks the edge SameParameter with the requested tolerance even
    where its 3-D approximation deviates a little more (tori: ~1e-7); clearing the flag
    makes ``BRepLib.SameParameter_s`` measure and store the true deviation.
    """
    BRep_Builder().SameParameter(edge, False)
    BRepLib.SameParameter_s(edge, tol)


def edge_deviation(edge: TopoDS_Edge, points: np.ndarray) -> float:
    """Largest distance from the points to the edge's 3-D curve (within its range)."""
    first, last = BRep_Tool.Range_s(edge)
    loc = TopLoc_Location()
    curve = BRep_Tool.Curve_s(edge, loc, first, last)
    trsf = loc.Transformation()
    adaptor = BRepAdaptor_Curve(edge)
    p0, p1 = adaptor.Value(first), adaptor.Value(last)
    worst = 0.0
    for p in np.asarray(points, dtype=float):
        gp = gp_Pnt(*map(float, p))
        best = min(gp.Distance(p0), gp.Distance(p1))
        local = gp.Transformed(trsf.Inverted())
        proj = GeomAPI_ProjectPointOnCurve(local, curve, first, last)
        if proj.NbPoints() > 0:
            best = min(best, proj.LowerDistance())
        worst = max(worst, best)
    return worst
