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

__all__ = ["AreaCheck", "face_area", "plain_area", "remembered", "shape_area"]

_ANALYTIC = (GeomAbs_Plane, GeomAbs_Cylinder, GeomAbs_Cone, GeomAbs_Sphere, GeomAbs_Torus)
_X, _W = np.polynomial.legendre.leggauss(8)


#: Breaks closer than this fraction of an interval to each other (or to its ends) are one
#: break: a knot a rounding error away from a pcurve's end must not make a piece of its own.
_BREAK_MERGE = 1e-9


def _gauss(a: float, b: float, n: int, breaks=()) -> tuple[np.ndarray, np.ndarray]:
    """Composite 8-point Gauss-Legendre nodes and weights on ``[a, b]`` (signed), cut at
    ``breaks`` (knots: the integrand is smooth only between them).

    Each piece between breaks gets its share of the ``n`` sub-intervals by its length (at
    least 2), so the rule is everywhere at least as fine as ``n`` equal sub-intervals: a
    short piece does not take sub-intervals from the long ones.
    """
    if a == b:
        return np.zeros(0), np.zeros(0)
    lo, hi = min(a, b), max(a, b)
    eps = _BREAK_MERGE * (hi - lo)
    cuts = [lo]
    for x in sorted(x for x in breaks if lo + eps < x < hi - eps):
        if x - cuts[-1] > eps:
            cuts.append(x)
    cuts = np.array(cuts + [hi])
    if b < a:
        cuts = cuts[::-1]
    span = hi - lo
    edges = np.concatenate(
        [np.linspace(cuts[i], cuts[i + 1],
                     max(2, int(np.ceil(n * abs(cuts[i + 1] - cuts[i]) / span))) + 1)[:-1]
         for i in range(len(cuts) - 1)] + [[b]]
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


def plain_area(face: TopoDS_Shape) -> float:
    """Plain BRepGProp (fixed Gauss order): fast, and the same for identical faces.

    Only a fingerprint: on faces bounded by B-spline pcurves it can be far off, even
    negative.
    """
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props)
    return props.Mass()


def _fingerprint(face: TopoDS_Shape) -> tuple[float, int]:
    """Plain area and edge count: equal for faces built the same way again (a write-back's
    next attempt), so their slow measures can be remembered."""
    n = 0
    exp = TopExp_Explorer(face, TopAbs_EDGE)
    while exp.More():
        n += 1
        exp.Next()
    return plain_area(face), n


def remembered(cache: dict, measure, face: TopoDS_Shape, *args) -> float:
    """``measure(face, *args)``, remembered in ``cache`` by the face itself (the same
    object asked again) and by its fingerprint (the same face built again)."""
    same = cache.setdefault(("by face", measure.__name__, *args), {})
    if face in same:
        return same[face]
    key = (measure.__name__, *args, *_fingerprint(face))
    if key not in cache:
        cache[key] = measure(face, *args)
    same[face] = cache[key]
    return cache[key]


def _gprop_area(face, eps: float = 1e-9) -> float:
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props, eps)
    return props.Mass()


class AreaCheck:
    """Whether a write-back kept a shape's area, and which seamed faces did not.

    Only the faces the write-back replaced are measured (the others are the same
    objects): ``BRepGProp`` first; the faces whose change exceeds a tenth of the budget
    are measured again accurately (:func:`face_area`).  Input areas are kept across
    calls, so a write-back that is retried is measured cheaply.

    Parameters
    ----------
    input_faces : list of TopoDS_Face
        The input's faces, in index order.
    total : float
        The model's area (the scale of ``rel``).
    rel : float
        Allowed change of the total area, relative to ``total``.
    """

    def __init__(self, input_faces: list, total: float, rel: float = 1e-6):
        self.faces, self.total = input_faces, total
        self.budget = rel * max(abs(total), 1e-300)
        self._fast: dict[int, float] = {}
        self._accurate: dict[int, float] = {}
        self._new: dict = {}  # measures of new faces, by fingerprint (see remembered)
        self._eps: dict[int, float] = {}

    def eps(self, index: int) -> float:
        """BRepGProp's relative accuracy for input face ``index`` and its replacements:
        errors a thousandth of the budget on this face (at most 1e-6, at least 1e-9; a
        tighter estimate costs twice the time and tells nothing the budget needs)."""
        if index not in self._eps:
            rough = abs(_gprop_area(self.faces[index], 1e-5))
            self._eps[index] = float(min(1e-6, max(1e-9, 1e-3 * self.budget / max(rough, 1e-300))))
        return self._eps[index]

    def _measure(self, index: int, faces: list) -> float:
        e = self.eps(index)
        return sum(remembered(self._new, _gprop_area, f, e) for f in faces)

    def fast(self, index: int, new_faces: list) -> tuple[float, float]:
        """BRepGProp's areas of input face ``index`` and of ``new_faces`` (both kept)."""
        if index not in self._fast:
            self._fast[index] = _gprop_area(self.faces[index], self.eps(index))
        return self._fast[index], self._measure(index, new_faces)

    def face_change(self, index: int, new_faces: list) -> float:
        """``|change|`` of input face ``index``'s area when replaced by ``new_faces``:
        BRepGProp first, the accurate area where that exceeds a tenth of the budget; 0.0
        when within it (for the write-back, so a face is dropped in the same pass)."""
        a0, a1 = self.fast(index, new_faces)
        d = abs(a1 - a0)
        if d <= 0.1 * self.budget:
            return 0.0
        if index not in self._accurate:
            self._accurate[index] = face_area(self.faces[index])
        d = abs(sum(remembered(self._new, face_area, f) for f in new_faces)
                - self._accurate[index])
        return d if d > 0.1 * self.budget else 0.0

    def check(self, output_faces: list, results) -> tuple[bool, dict[int, float]]:
        """``(ok, {input face: |change|})`` for a write-back's per-face ``results``
        (``index``, ``output_faces``); the dict names the faces whose area changed by
        more than a tenth of the budget."""
        change: dict[int, float] = {}
        replaced: dict[int, list] = {}
        for fr in results:
            new = [output_faces[k] for k in fr.output_faces]
            if len(new) == 1 and new[0].IsSame(self.faces[fr.index]):
                continue
            replaced[fr.index] = new
            a0, a1 = self.fast(fr.index, new)
            change[fr.index] = a1 - a0
        if abs(sum(change.values())) <= self.budget and \
                all(abs(d) <= 0.1 * self.budget for d in change.values()):
            return True, {}
        for i, d in change.items():
            if abs(d) > 0.1 * self.budget:
                a0 = self._accurate.setdefault(i, face_area(self.faces[i]))
                change[i] = sum(remembered(self._new, face_area, f) for f in replaced[i]) - a0
        blamed = {i: abs(d) for i, d in change.items() if abs(d) > 0.1 * self.budget}
        return not blamed and abs(sum(change.values())) <= self.budget, blamed
