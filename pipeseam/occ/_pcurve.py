"""Curves on surfaces for the seam write-back: projection, fitting, pieces, edges.

Everything here works on one face's own surface and its ``(u, v)`` parameters.
A *shift* is a translation of a pcurve by whole periods of a periodic surface.
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.BRepLib import BRepLib
from OCP.Extrema import Extrema_ExtPC
from OCP.Geom import Geom_Surface
from OCP.Geom2d import Geom2d_BSplineCurve, Geom2d_Curve, Geom2d_TrimmedCurve
from OCP.Geom2dAPI import Geom2dAPI_Interpolate
from OCP.GeomAbs import GeomAbs_BSplineCurve, GeomAbs_C2
from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Vec2d
from OCP.ShapeAnalysis import ShapeAnalysis_Surface
from OCP.TColgp import TColgp_Array1OfPnt2d, TColgp_HArray1OfPnt2d
from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal, TColStd_HArray1OfReal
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


def fit_pcurve(
    uv: np.ndarray,
    params: np.ndarray,
    tol2d: float | np.ndarray,
    scale: np.ndarray | None = None,
) -> Geom2d_BSplineCurve:
    """Approximate points in the parameter plane by a B-spline through both end points.

    A least-squares cubic B-spline with simple knots on ``[params[0], params[-1]]``: it
    starts with a few uniform spans and splits every span that holds a point farther
    than its tolerance from the curve at the median of its points (if that leaves two
    points or more on either side, so that no span is left to wiggle between two
    points), until all points are within tolerance, or :data:`MAX_SPANS` is reached,
    or no span can be split (then the best fit found is returned). The number of poles
    therefore follows the shape of the curve and the tolerance, not the number of
    points, and the cost is linear in the number of points. The end poles are fixed to
    the end points, so the curve passes through them exactly.

    Parameters
    ----------
    uv : (n, 2) ndarray
        The points (n >= 2).
    params : (n,) ndarray
        Non-decreasing curve parameters of the points (e.g. 3-D chord length), with
        ``params[0] < params[-1]``.
    tol2d : float or (n,) ndarray
        Approximation tolerance in the parameter plane, for all points or per point.
    scale : (n, 2) ndarray, optional
        Per point, factors of the u and of the v error (e.g. ``|S_u|`` and ``|S_v|``,
        which make them lengths on the surface): the distance held within ``tol2d``
        (then in those units) is ``|scale * (curve(t) - uv)|``.

    Returns
    -------
    Geom2d_BSplineCurve
        Its first and last poles are exactly ``uv[0]`` and ``uv[-1]``.
    """
    uv = np.asarray(uv, dtype=float)
    params = np.asarray(params, dtype=float)
    if len(uv) < 4:
        pts = TColgp_HArray1OfPnt2d(1, len(uv))
        par = TColStd_HArray1OfReal(1, len(uv))
        for i, (u, v) in enumerate(uv):
            pts.SetValue(i + 1, gp_Pnt2d(float(u), float(v)))
            par.SetValue(i + 1, float(params[i]))
        interp = Geom2dAPI_Interpolate(pts, par, False, 1e-9)
        interp.Perform()
        curve = interp.Curve()
        n = curve.NbPoles()
        curve.SetPole(1, gp_Pnt2d(float(uv[0, 0]), float(uv[0, 1])))
        curve.SetPole(n, gp_Pnt2d(float(uv[-1, 0]), float(uv[-1, 1])))
        return curve
    poles, breaks = _lsq_bspline(uv, params, tol2d, scale)
    return _bspline2d(poles, breaks)


MAX_SPANS = 2048
"""Most knot spans :func:`fit_pcurve` uses (so at most ``MAX_SPANS + 3`` poles)."""

_DEGREE = 3


def _lsq_bspline(
    uv: np.ndarray,
    params: np.ndarray,
    tol: float | np.ndarray,
    scale: np.ndarray | None = None,
    degree: int = _DEGREE,
    max_spans: int = MAX_SPANS,
) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares clamped B-spline through the end points, knots refined to a tolerance.

    Returns ``(poles, breaks)``: the ``(len(breaks) + degree - 1, 2)`` poles and the
    increasing distinct knots (ends of multiplicity ``degree + 1``, inner ones simple).
    See :func:`fit_pcurve`.
    """
    uv = np.asarray(uv, dtype=float)
    t = np.asarray(params, dtype=float)
    tol = np.broadcast_to(np.asarray(tol, dtype=float), (len(t),))
    scale = np.ones(2) if scale is None else np.asarray(scale, dtype=float)
    t0, t1 = float(t[0]), float(t[-1])
    if not t1 > t0:
        raise ValueError("fit_pcurve needs params[-1] > params[0]")
    spans = int(min(4, max(1, len(t) - degree)))
    breaks = np.linspace(t0, t1, spans + 1)
    best = None
    for _ in range(64):
        poles, span, off = _lsq_solve(breaks, t, uv, degree)
        err = np.linalg.norm(off * scale, axis=1)
        worst = float(np.max(err - tol))
        if best is None or worst < best[0]:
            best = (worst, poles, breaks)
        if worst <= 0.0:
            break
        m = len(breaks) - 1
        over = np.zeros(m)
        np.maximum.at(over, span, np.where(err > tol, err - tol, 0.0))
        # split a span at the median of its points, and only with two points or more on
        # either side: spans left with one point or none between close knots would let
        # the curve wiggle there (fitting noise)
        count = np.bincount(span, minlength=m)
        split = np.nonzero((over > 0.0) & (count >= 4))[0]
        mid = np.searchsorted(span, split) + count[split] // 2
        knots = 0.5 * (t[mid - 1] + t[mid])
        eps = 1e-12 * (t1 - t0)
        ok = (knots > breaks[split] + eps) & (knots < breaks[split + 1] - eps)
        split, knots = split[ok], knots[ok]
        room = max_spans - m
        if room <= 0 or not len(split):
            break
        if len(split) > room:
            keep = np.argsort(-over[split], kind="stable")[:room]
            knots = knots[keep]
        breaks = np.union1d(breaks, knots)
    return best[1], best[2]


def _basis(breaks: np.ndarray, t: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Non-zero B-spline basis functions at ``t`` (Cox-de Boor, vectorised).

    Returns ``(span, values)``: the knot span of each parameter and the ``degree + 1``
    basis values there, of the poles ``span .. span + degree``.
    """
    p = degree
    m = len(breaks) - 1
    knots = np.concatenate([np.full(p, breaks[0]), breaks, np.full(p, breaks[-1])])
    span = np.clip(np.searchsorted(breaks, t, side="right") - 1, 0, m - 1)
    k = span + p
    n = len(t)
    val = np.zeros((n, p + 1))
    val[:, 0] = 1.0
    left = np.zeros((n, p + 1))
    right = np.zeros((n, p + 1))
    for j in range(1, p + 1):
        left[:, j] = t - knots[k + 1 - j]
        right[:, j] = knots[k + j] - t
        saved = np.zeros(n)
        for r in range(j):
            temp = val[:, r] / (right[:, r + 1] + left[:, j - r])
            val[:, r] = saved + right[:, r + 1] * temp
            saved = left[:, j - r] * temp
        val[:, j] = saved
    return span, val


def _lsq_solve(breaks: np.ndarray, t: np.ndarray, uv: np.ndarray, degree: int):
    """Poles of the least-squares fit on fixed knots, end poles fixed to the end points.

    A tiny penalty on the poles' second differences keeps spans without points (gaps in
    the data) well posed: their poles continue their neighbours' smoothly.

    Returns ``(poles, span, off)`` with the offset ``curve(t) - uv`` of each point.
    """
    from scipy.sparse import csc_matrix, diags
    from scipy.sparse.linalg import spsolve

    p = degree
    n = len(t)
    n_poles = len(breaks) - 1 + p
    span, val = _basis(breaks, t, p)
    rows = np.repeat(np.arange(n), p + 1)
    cols = (span[:, None] + np.arange(p + 1)).ravel()
    a = csc_matrix((val.ravel(), (rows, cols)), shape=(n, n_poles))
    d2 = diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(n_poles - 2, n_poles), format="csc")
    ata = (a.T @ a).tocsc()
    normal = (ata + 1e-8 * float(ata.diagonal().mean()) * (d2.T @ d2)).tocsc()
    poles = np.zeros((n_poles, 2))
    poles[0], poles[-1] = uv[0], uv[-1]
    rhs = a.T @ uv - normal @ poles
    free = np.arange(1, n_poles - 1)
    sol = spsolve(normal[free][:, free].tocsc(), rhs[free])
    poles[free] = np.asarray(sol).reshape(len(free), 2)
    vals = val[:, :, None] * poles[span[:, None] + np.arange(p + 1)]
    return poles, span, vals.sum(axis=1) - uv


def _bspline2d(poles: np.ndarray, breaks: np.ndarray, degree: int = _DEGREE):
    """A clamped ``Geom2d_BSplineCurve`` from poles and distinct knots."""
    arr = _arr2d(poles)
    knots = TColStd_Array1OfReal(1, len(breaks))
    mults = TColStd_Array1OfInteger(1, len(breaks))
    for i, k in enumerate(breaks):
        knots.SetValue(i + 1, float(k))
        mults.SetValue(i + 1, degree + 1 if i in (0, len(breaks) - 1) else 1)
    return Geom2d_BSplineCurve(arr, knots, mults, degree)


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

    A piece inside ``[first, last]`` gets ``c2d`` itself, or a B-spline pcurve cut to
    ``[a, b]`` (:func:`_segmented`).
    """
    if b <= last + 1e-12 and a >= first - 1e-12:
        return _segmented(c2d, a, b)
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


def _segmented(c2d: Geom2d_Curve, a: float, b: float) -> Geom2d_Curve:
    """``c2d`` cut to ``[a, b]`` when it is a (trimmed) non-periodic B-spline reaching
    beyond that range, else ``c2d`` itself.

    Same points, same parameters (knots inserted at ``a`` and ``b``).  A piece of an edge
    whose B-spline pcurve runs on beyond the piece's range is written to STEP with the
    whole curve; the reader then re-approximates it, off by 1e-4 of the piece's length
    with the edge tolerance left at 1e-7, and the face's area changes beyond it.
    """
    basis = c2d
    while isinstance(basis, Geom2d_TrimmedCurve):
        basis = basis.BasisCurve()
    if not isinstance(basis, Geom2d_BSplineCurve) or basis.IsPeriodic():
        return c2d
    lo, hi = basis.FirstParameter(), basis.LastParameter()
    eps = 1e-12 * max(1.0, abs(lo), abs(hi))
    if not (lo - eps <= a < b <= hi + eps) or (a <= lo + eps and b >= hi - eps):
        return c2d
    copy = basis.Copy()
    try:
        copy.Segment(max(a, lo), min(b, hi))
    except Exception:  # noqa: BLE001 - OCCT refuses: keep the whole curve
        return c2d
    return copy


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
    """Largest distance from the points to the edge's 3-D curve (within its range).

    The closest curve point of each point is searched for between the neighbours of
    its two nearest samples of the curve (a few per knot span), not on the whole
    curve, so the cost is linear in the number of points. It never underestimates:
    every candidate (samples, which include the ends, and extrema) is a curve point.
    """
    from scipy.spatial import cKDTree

    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if not len(pts):
        return 0.0
    first, last = BRep_Tool.Range_s(edge)
    adaptor = BRepAdaptor_Curve(edge)  # global coordinates
    spans = max(1, adaptor.NbIntervals(GeomAbs_C2))
    if adaptor.GetType() == GeomAbs_BSplineCurve:
        spans = max(spans, adaptor.NbKnots() - 1)
    ts = np.linspace(first, last, max(257, 16 * spans + 1))
    samples = np.array([_xyz(adaptor.Value(float(t))) for t in ts])
    dist, nearest = cKDTree(samples).query(pts, k=2)
    # an upper bound per point, close to its distance: the curve point at the parameter
    # of its projection onto the sample chords beside its nearest sample
    j = nearest[:, 0]
    best_s = np.full(len(pts), np.inf)
    t_star = ts[j].copy()
    for lo_i, hi_i in ((np.maximum(j - 1, 0), j), (j, np.minimum(j + 1, len(ts) - 1))):
        a, b = samples[lo_i], samples[hi_i]
        ab = b - a
        den = np.einsum("ij,ij->i", ab, ab)
        f = np.clip(np.einsum("ij,ij->i", pts - a, ab) / np.where(den > 0, den, 1.0), 0.0, 1.0)
        dd = np.linalg.norm(a + f[:, None] * ab - pts, axis=1)
        better = dd < best_s
        best_s[better] = dd[better]
        t_star[better] = (ts[lo_i] + f * (ts[hi_i] - ts[lo_i]))[better]
    on_curve = np.array([_xyz(adaptor.Value(float(t))) for t in t_star])
    bound = np.minimum(dist[:, 0], np.linalg.norm(on_curve - pts, axis=1))
    ext = Extrema_ExtPC()
    worst = 0.0
    # points are refined from the largest bound down; once a bound is below the worst
    # found, no later point can exceed it (the same maximum as refining every point)
    for m in np.argsort(-bound, kind="stable"):
        p, near = pts[m], nearest[m]
        if bound[m] <= worst:
            break
        best = float(bound[m])
        gp = gp_Pnt(*map(float, p))
        for j in sorted(set(int(k) for k in near)):
            lo, hi = ts[max(j - 1, 0)], ts[min(j + 1, len(ts) - 1)]
            ext.Initialize(adaptor, float(lo), float(hi), 1e-10)
            ext.Perform(gp)
            if ext.IsDone():
                for i in range(1, ext.NbExt() + 1):
                    if ext.IsMin(i):
                        best = min(best, float(np.sqrt(ext.SquareDistance(i))))
        worst = max(worst, best)
    return worst


def _xyz(p: gp_Pnt) -> tuple[float, float, float]:
    return p.X(), p.Y(), p.Z()
