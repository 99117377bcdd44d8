"""Accurate face areas, to check that a write-back preserves the area.

``BRepGProp`` is exact enough on analytic surfaces but drifts by ~1e-4 relative on
high-degree rational B-spline surfaces (sweeps), which hides whether a split kept the
area to 1e-6. :func:`face_area` integrates ``|S_u x S_v|`` over the face's parameter
domain with Green's theorem and composite Gauss-Legendre rules instead.
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepGProp import BRepGProp
from OCP.BRepTools import BRepTools
from OCP.GeomAbs import GeomAbs_Cone, GeomAbs_Cylinder, GeomAbs_Plane, GeomAbs_Sphere, GeomAbs_Torus
from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Vec, gp_Vec2d
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_FORWARD, TopAbs_REVERSED
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Face, TopoDS_Shape

__all__ = ["face_area", "shape_area"]

_ANALYTIC = (GeomAbs_Plane, GeomAbs_Cylinder, GeomAbs_Cone, GeomAbs_Sphere, GeomAbs_Torus)
_X, _W = np.polynomial.legendre.leggauss(8)


def _gauss(a: float, b: float, n: int, breaks=()) -> tuple[np.ndarray, np.ndarray]:
    if a == b:
        return np.zeros(0), np.zeros(0)
    lo, hi = min(a, b), max(a, b)
    inner = [x for x in breaks if lo < x < hi]
    cuts = np.unique(np.concatenate([[a, b], inner]))
    if b < a:
        cuts = cuts[::-1]
    m = max(2, -(-n // (len(cuts) - 1)))  # n sub-intervals in all, at least 2 per piece
    edges = np.concatenate(
        [np.linspace(cuts[i], cuts[i + 1], m + 1)[:-1] for i in range(len(cuts) - 1)] + [[b]]
    )
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[:-1] + edges[1:])
    x = (mid[:, None] + half[:, None] * _X[None, :]).ravel()
    w = (half[:, None] * _W[None, :]).ravel()
    return x, w


def face_area(face: TopoDS_Face, segments: int = 48) -> float:
    """Area of a face, accurate to ~1e-9 relative also on B-spline surfaces."""
    if BRepAdaptor_Surface(face).GetType() in _ANALYTIC:
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(face, props, 1e-10)
        return props.Mass()
    fwd = TopoDS.Face_s(face.Oriented(TopAbs_FORWARD))
    surf = BRep_Tool.Surface_s(fwd)
    u_ref, u_max, _, _ = BRepTools.UVBounds_s(fwd)
    span = max(u_max - u_ref, 1e-12)
    uknots, vknots = _knots(surf)
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()

    def g(u: float, v: float) -> float:
        surf.D1(u, v, p, du, dv)
        return du.Crossed(dv).Magnitude()

    total = 0.0
    exp = TopExp_Explorer(fwd, TopAbs_EDGE)
    q, d = gp_Pnt2d(), gp_Vec2d()
    while exp.More():
        edge = TopoDS.Edge_s(exp.Current())
        f, l_ = BRep_Tool.Range_s(edge, fwd)
        c2d = BRep_Tool.CurveOnSurface_s(edge, fwd, f, l_)
        breaks = _crossings(c2d, f, l_, vknots)
        if hasattr(c2d, "NbKnots"):
            breaks += [c2d.Knot(i) for i in range(1, c2d.NbKnots() + 1)]
        ts, ws = _gauss(f, l_, segments, breaks)
        sign = -1.0 if edge.Orientation() == TopAbs_REVERSED else 1.0
        part = 0.0
        for t, w in zip(ts, ws, strict=True):
            c2d.D1(t, q, d)
            if abs(d.Y()) < 1e-14:
                continue
            u, v = q.X(), q.Y()
            n_in = max(1, int(np.ceil(8 * abs(u - u_ref) / span)))
            ss, sw = _gauss(u_ref, u, n_in, uknots)
            inner = sum(wi * g(si, v) for si, wi in zip(ss, sw, strict=True))
            part += w * inner * d.Y()
        total += sign * part
        exp.Next()
    return abs(total)


def _knots(surf) -> tuple[np.ndarray, np.ndarray]:
    if not hasattr(surf, "UKnots") or not hasattr(surf, "NbUKnots"):
        return np.array([]), np.array([])
    uk = np.array([surf.UKnot(i) for i in range(1, surf.NbUKnots() + 1)])
    vk = np.array([surf.VKnot(i) for i in range(1, surf.NbVKnots() + 1)])
    out = []
    for k, per in (
        (uk, surf.IsUPeriodic() and surf.UPeriod()),
        (vk, surf.IsVPeriodic() and surf.VPeriod()),
    ):
        if per:
            k = np.concatenate([k + j * per for j in (-2, -1, 0, 1, 2)])
        out.append(k)
    return out[0], out[1]


def _crossings(c2d, f: float, l_: float, knots: np.ndarray) -> list[float]:
    """Parameters where the pcurve's v crosses a knot value."""
    if not len(knots):
        return []
    ts = np.linspace(f, l_, 257)
    vs = np.array([c2d.Value(t).Y() for t in ts])
    out = []
    for k in knots:
        d = vs - k
        for i in np.nonzero(d[:-1] * d[1:] < 0)[0]:
            a, b = ts[i], ts[i + 1]
            for _ in range(40):
                m = 0.5 * (a + b)
                if (c2d.Value(a).Y() - k) * (c2d.Value(m).Y() - k) <= 0:
                    b = m
                else:
                    a = m
            out.append(0.5 * (a + b))
    return out


def shape_area(shape: TopoDS_Shape) -> float:
    """Sum of :func:`face_area` over the faces of a shape."""
    total = 0.0
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        total += face_area(TopoDS.Face_s(exp.Current()))
        exp.Next()
    return total
