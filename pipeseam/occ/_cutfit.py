"""The pcurves of cuts for the seam write-back: fitting a solved seam, moving a copy.

:func:`fit_cut` fits the pcurve of a solved seam (a polyline on the face) between two
end points snapped to the loops, within the tolerance in 3-D and inside the face;
:func:`offset_cut` moves a cut by a shift and bends it to new end points (the extra cut
of ``split`` mode). The face itself is described by ``_faceplan.FaceInfo``.
"""

from __future__ import annotations

import numpy as np
from OCP.BRepTools import BRepTools
from OCP.Geom import Geom_Surface
from OCP.Geom2d import Geom2d_BSplineCurve
from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Vec

from ._faceplan import FaceInfo, WriteBackError, nearest_shift
from ._pcurve import fit_pcurve, project_polyline, uv_of

__all__ = ["fit_cut", "offset_cut"]


def _metric(surf: Geom_Surface, uv: np.ndarray) -> tuple[float, float]:
    """``(|S_u|, |S_v|)`` at ``uv``, the smaller kept above 1e-3 of the larger."""
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
    surf.D1(float(uv[0]), float(uv[1]), p, du, dv)
    big = max(du.Magnitude(), dv.Magnitude(), 1e-12)
    return max(du.Magnitude(), 1e-3 * big), max(dv.Magnitude(), 1e-3 * big)


def fit_cut(
    info: FaceInfo,
    points: np.ndarray,
    uv_a: np.ndarray,
    uv_b: np.ndarray,
    p_a: np.ndarray,
    p_b: np.ndarray,
    tol: float,
) -> tuple[Geom2d_BSplineCurve, float, np.ndarray]:
    """Fit the pcurve of a solved seam whose ends are snapped to given loop points.

    Parameters
    ----------
    points : (n, 3) ndarray
        The polyline, oriented from loop ``a`` to loop ``b``.
    uv_a, uv_b : ndarray (2,)
        Exact parameters of the snapped end points (only their class modulo the period
        matters; they are shifted next to the projected polyline).
    p_a, p_b : ndarray (3,)
        The snapped end points in 3-D.
    tol : float
        Allowed deviation from the polyline.

    Returns
    -------
    (curve, length, uv)
        The pcurve on ``[0, length]`` and the parameter-plane points it was fitted to.
    """
    pts = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    spacing = float(seg.mean()) if len(seg) else 0.0
    u0, u1, v0, v1 = BRepTools.UVBounds_s(info.face)
    periods = list(info.periods())
    if periods[0] is None and info.gsurf.IsUPeriodic():
        periods[0] = info.gsurf.UPeriod()  # e.g. a torus elbow: u periodic, face not closed
    if periods[1] is None and info.gsurf.IsVPeriodic():
        periods[1] = info.gsurf.VPeriod()
    inside = _classifier(info, (u0, u1, v0, v1))
    uv_all = project_polyline(info.gsurf, pts, min(tol, 1e-6), tuple(periods), (u0, u1, v0, v1))
    d_end = np.minimum(np.linalg.norm(pts - p_a, axis=1), np.linalg.norm(pts - p_b, axis=1))
    radius = max(2 * tol, 0.3 * spacing)
    # interior points: away from the ends and inside the face (tessellation noise can
    # put points just beyond a loop, and the fit would then cross it)
    keep = [i for i in range(1, len(pts) - 1) if d_end[i] > radius and inside(uv_all[i], True)]
    sel = np.vstack([p_a, pts[keep], p_b])
    uv = np.vstack([uv_all[:1], uv_all[keep], uv_all[-1:]])
    uv[0] = uv_a + nearest_shift(info, uv[1 if len(uv) > 2 else 0] - uv_a)
    uv[-1] = uv_b + nearest_shift(info, uv[-2 if len(uv) > 2 else -1] - uv_b)
    if len(uv) == 2:
        uv[-1] = uv_b + nearest_shift(info, uv[0] - uv_b)
    par = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(sel, axis=0), axis=1))])
    if par[-1] <= 0:
        raise WriteBackError("degenerate seam polyline")
    if len(uv) > 2:  # straight fillers from each end to its first kept point
        w = np.linspace(0.0, 1.0, 5)[1:-1, None]
        head_uv, tail_uv = uv[0] + w * (uv[1] - uv[0]), uv[-2] + w * (uv[-1] - uv[-2])
        head_t, tail_t = (
            par[0] + w[:, 0] * (par[1] - par[0]),
            par[-2] + w[:, 0] * (par[-1] - par[-2]),
        )
        uv = np.vstack([uv[:1], head_uv, uv[1:-1], tail_uv, uv[-1:]])
        par = np.concatenate([par[:1], head_t, par[1:-1], tail_t, par[-1:]])
    # |S_u du + S_v dv| <= sqrt(2) |(|S_u| du, |S_v| dv)|: the fit's tolerance in 3-D terms
    scale = np.array([_metric(info.gsurf, q) for q in uv])
    tol2d = np.full(len(uv), 0.25 * tol)
    on_surface = _surface_points(info.gsurf, uv)
    mids = 0.5 * (par[1:] + par[:-1])
    mid_scale = 0.5 * (scale[1:] + scale[:-1])
    sagitta = _sagitta(uv, mid_scale)
    why = ""
    for attempt in range(4):
        curve = fit_pcurve(uv, par, tol2d, scale)
        f, l_ = curve.FirstParameter(), curve.LastParameter()
        # the fit's own share of the deviation, in 3-D, at the fitted points: half the
        # tolerance (the rest is the polyline's distance to the surface), all of it at
        # last; half-way between them (no wiggles), within the tolerance of the uv chords
        # beyond their sagitta (in lengths on the surface)
        mapped = _surface_points(info.gsurf, np.array([uv_of(curve, t) for t in par]))
        dev = np.linalg.norm(mapped - on_surface, axis=1)
        between = np.array([uv_of(curve, t) for t in mids])
        gap = _chord_distance(between, uv, mid_scale) - sagitta
        if dev.max() > (0.5 if attempt < 3 else 1.0) * tol or gap.max() > tol:
            worst = max(dev.max(), gap.max())
            why = f"the seam's pcurve deviates {worst:.3g} from the polyline (tolerance {tol:.3g})"
            tighten = dev > 0.25 * tol
            tighten[:-1] |= gap > tol
            tighten[1:] |= gap > tol
            tol2d = np.where(tighten, tol2d / 4, tol2d)
            continue
        ts = np.linspace(f, l_, 203)[1:-1]
        if all(inside(uv_of(curve, t), strict=False) for t in ts):
            return curve, float(l_), uv
        why = "the seam's pcurve leaves the face near a loop"
        tol2d = tol2d / 4
    raise WriteBackError(why)


def _chord_distance(mid: np.ndarray, pts: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Distance of ``mid[i]`` to the nearest of the chords ``i - 1``, ``i``, ``i + 1`` of
    ``pts``, coordinates multiplied by ``scale[i]``."""
    a, ab = pts[:-1], np.diff(pts, axis=0)
    out = np.full(len(mid), np.inf)
    for k in (-1, 0, 1):
        j = np.clip(np.arange(len(mid)) + k, 0, len(ab) - 1)
        w, c = (mid - a[j]) * scale, ab[j] * scale
        s = np.einsum("ij,ij->i", w, c) / np.maximum(np.einsum("ij,ij->i", c, c), 1e-300)
        out = np.minimum(out, np.linalg.norm(w - np.clip(s, 0.0, 1.0)[:, None] * c, axis=1))
    return out


def _sagitta(pts: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Per chord of a polyline, a bound on how far a smooth curve through it bulges out:
    half the larger second difference at its two ends (a sagitta is about 1/8 of it),
    coordinates multiplied by ``scale`` (one row per chord)."""
    out = np.zeros(len(pts) - 1)
    if len(pts) > 2:
        second = pts[:-2] - 2 * pts[1:-1] + pts[2:]
        out[:-1] = np.maximum(out[:-1], np.linalg.norm(second * scale[:-1], axis=1))
        out[1:] = np.maximum(out[1:], np.linalg.norm(second * scale[1:], axis=1))
    return 0.5 * out


def _surface_points(surf: Geom_Surface, uv: np.ndarray) -> np.ndarray:
    out = np.empty((len(uv), 3))
    for i, (u, v) in enumerate(uv):
        p = surf.Value(float(u), float(v))
        out[i] = (p.X(), p.Y(), p.Z())
    return out


def _classifier(info: FaceInfo, box):
    """``inside(uv, strict)``: is a parameter point in the face (modulo its periods)?"""
    from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
    from OCP.TopAbs import TopAbs_IN, TopAbs_ON

    fc = BRepTopAdaptor_FClass2d(info.face, 1e-9)
    lows = (box[0], box[2])
    periods = info.periods()

    def inside(uv: np.ndarray, strict: bool) -> bool:
        q = np.array(uv, dtype=float)
        for k, per in enumerate(periods):
            if per:
                q[k] = lows[k] + (q[k] - lows[k]) % per
        state = fc.Perform(gp_Pnt2d(float(q[0]), float(q[1])))
        return state == TopAbs_IN or (not strict and state == TopAbs_ON)

    return inside


def offset_cut(
    curve: Geom2d_BSplineCurve, shift: np.ndarray, uv_a: np.ndarray, uv_b: np.ndarray
) -> Geom2d_BSplineCurve:
    """A copy of ``curve`` moved by ``shift``, bent linearly so it runs from ``uv_a`` to ``uv_b``."""
    out = curve.Copy()
    n = out.NbPoles()
    start = uv_of(curve, curve.FirstParameter()) + shift
    end = uv_of(curve, curve.LastParameter()) + shift
    da, db = uv_a - start, uv_b - end
    for i in range(1, n + 1):
        w = (i - 1) / max(n - 1, 1)
        p = out.Pole(i)
        q = np.array([p.X(), p.Y()]) + shift + (1 - w) * da + w * db
        out.SetPole(i, gp_Pnt2d(float(q[0]), float(q[1])))
    return out
