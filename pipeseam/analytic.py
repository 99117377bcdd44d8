"""Analytic pipe meshes with known answers, for tests and benchmarks.

A pipe face is a region of a generalised cylinder ``x(s, theta)``; the ideal seam
is a theta-isoline. :func:`make_pipe` triangulates one of a set of analytic pipes
(see :data:`KINDS`) and returns an :class:`AnalyticPipe` holding the mesh, the
parameters of every vertex, the ideal axis direction ``dx/ds`` and, where simple,
the analytic normal curvatures. Everything is vectorised numpy/scipy.

Example
-------
>>> from pipeseam.analytic import make_pipe
>>> pipe = make_pipe("torus", 48, grid="jitter", seed=1)
>>> s, theta = pipe.project(pipe.vertices[:5])
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.spatial import Delaunay, cKDTree

from pipeseam._analytic_curves import (
    CONE_LENGTH,
    arc_frame,
    bezier,
    circle_section,
    helix,
    profile_cone,
    profile_cylinder,
    profile_fillet,
    profile_revolution,
    profile_sphere,
    rmf_sweep,
)

__all__ = ["KINDS", "GRIDS", "AnalyticPipe", "make_pipe", "bent_pipe"]

TWO_PI = 2.0 * np.pi
KINDS = (
    "cylinder", "cone", "torus", "revolution", "rmf_planar", "rmf_3d", "helix",
    "elliptic", "canal", "fillet", "sphere_zone",
)
GRIDS = ("regular", "jitter", "sheared")
_JITTER = 0.35
_H = 1e-5  # finite-difference step for derivatives

Fn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _wrap(theta: np.ndarray) -> np.ndarray:
    """Wrap angles to [0, 2 pi) (never returning 2 pi itself)."""
    t = np.mod(theta, TWO_PI)
    return np.where(t >= TWO_PI, t - TWO_PI, t)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _args(s: Any, theta: Any) -> tuple[np.ndarray, np.ndarray]:
    return np.broadcast_arrays(np.asarray(s, dtype=float), np.asarray(theta, dtype=float))


# ----------------------------------------------------------------------------- surfaces
@dataclass(eq=False)
class _Surface:
    """An analytic pipe ``x(s, theta)`` on ``s in [s0, s1]``, ``theta`` periodic."""

    name: str
    s0: float
    s1: float
    point: Fn  # (s, theta) broadcast -> (..., 3)
    ref: Fn  # (s, theta) -> (..., 3), positive dot product with the outward normal
    kappa: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
    umbilical: bool = False
    sign: float = 0.0  # +1 if x_s x x_theta is outward, -1 otherwise (set in __post_init__)

    def __post_init__(self) -> None:
        s = np.linspace(self.s0, self.s1, 7)[1:-1, None]
        t = np.linspace(0.0, TWO_PI, 9)[None, :-1]
        xs, xt = self.derivs(s, t)
        d = (np.cross(xs, xt) * self.ref(*_args(s, t))).sum(-1)
        if not (np.all(d > 0) or np.all(d < 0)):
            raise RuntimeError(f"{self.name}: cannot orient the surface")
        self.sign = 1.0 if d.mean() > 0 else -1.0

    def derivs(self, s: Any, theta: Any, h: float = _H) -> tuple[np.ndarray, np.ndarray]:
        """Central differences ``(x_s, x_theta)``, each (..., 3)."""
        s, theta = _args(s, theta)
        xs = (self.point(s + h, theta) - self.point(s - h, theta)) / (2 * h)
        xt = (self.point(s, theta + h) - self.point(s, theta - h)) / (2 * h)
        return xs, xt

    def normal(self, s: Any, theta: Any) -> np.ndarray:
        xs, xt = self.derivs(s, theta)
        return self.sign * _unit(np.cross(xs, xt))


def _revolution(name: str, profile: Callable, s0: float, s1: float, **kw: Any) -> _Surface:
    """Surface of revolution about z. ``profile(s) -> (rho, z, rho', z', rho'', z'')``."""

    def point(s: np.ndarray, t: np.ndarray) -> np.ndarray:
        s, t = _args(s, t)
        rho, z = profile(s)[:2]
        return np.stack([rho * np.cos(t), rho * np.sin(t), z + 0.0 * t], axis=-1)

    def ref(s: np.ndarray, t: np.ndarray) -> np.ndarray:
        s, t = _args(s, t)
        _, _, dr, dz, _, _ = profile(s)
        return np.stack([dz * np.cos(t), dz * np.sin(t), -dr + 0.0 * t], axis=-1)

    def kappa(s: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s, t = _args(s, t)
        rho, _, dr, dz, ddr, ddz = (np.broadcast_to(a, s.shape) for a in profile(s))
        sp2 = dr**2 + dz**2
        nr, nz = dz / np.sqrt(sp2), -dr / np.sqrt(sp2)  # outward profile normal
        return nr / rho, -(ddr * nr + ddz * nz) / sp2

    return _Surface(name, s0, s1, point, ref, kappa, **kw)


def _sweep(name: str, axis: Callable, e1: Callable, e2: Callable,
           section: Callable, s0: float, s1: float, kappa: Callable | None = None) -> _Surface:
    """Sweep ``x = a(s) + c1(theta) e1(s) + c2(theta) e2(s)``."""

    def point(s: np.ndarray, t: np.ndarray) -> np.ndarray:
        s, t = _args(s, t)
        c1, c2 = section(t)
        return axis(s) + c1[..., None] * e1(s) + c2[..., None] * e2(s)

    def ref(s: np.ndarray, t: np.ndarray) -> np.ndarray:
        s, t = _args(s, t)
        return point(s, t) - axis(s)

    return _Surface(name, s0, s1, point, ref, kappa)


def _rmf_tube(name: str, curve: Callable, r: float) -> _Surface:
    sw = rmf_sweep(curve)
    return _sweep(name, sw.axis, sw.e1, sw.e2, circle_section(r), 0.0, sw.length)


def _canal() -> _Surface:
    """Canal surface (envelope of spheres) on a planar arc.

    The characteristic circle at ``s`` has centre ``a - r r' T`` and radius
    ``r sqrt(1 - r'^2)``; a point on it is at RMF angle ``phi`` from the in-plane
    normal. With ``r' != 0`` the curves of constant ``phi`` are *not* orthogonal
    to the circles, so ``theta`` labels the orthogonal trajectories (the other
    family of lines of curvature) by their RMF angle at ``s = 0``: they satisfy
    ``dphi/ds = r' sin(phi) / (R sqrt(1 - r'^2))``, i.e.
    ``tan(phi / 2) = tan(theta / 2) exp(F(s))``, ``F = int_0^s r' / (R sqrt(1 - r'^2))``.
    """
    big_r, length = 4.0, 4.0 * np.deg2rad(100.0)
    w = np.pi / length
    axis, e1, e2 = arc_frame(big_r)
    gx, gw = np.polynomial.legendre.leggauss(16)

    def radius(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return 0.8 + 0.25 * np.sin(w * s), 0.25 * w * np.cos(w * s)

    def big_f(s: np.ndarray) -> np.ndarray:
        x = 0.5 * s[..., None] * (gx + 1.0)
        dr = radius(x)[1]
        return 0.5 * s * (gw * dr / (big_r * np.sqrt(1.0 - dr**2))).sum(-1)

    def point(s: np.ndarray, theta: np.ndarray) -> np.ndarray:
        s, theta = _args(s, theta)
        r, dr = radius(s)
        t = 2.0 * np.arctan2(np.exp(big_f(s)) * np.sin(0.5 * theta), np.cos(0.5 * theta))
        a = s / big_r
        tan = np.stack([-np.sin(a), np.cos(a), np.zeros_like(a)], axis=-1)
        rho = r * np.sqrt(1.0 - dr**2)
        off = (rho * np.cos(t))[..., None] * e1(s) + (rho * np.sin(t))[..., None] * e2(s)
        return axis(s) - (r * dr)[..., None] * tan + off

    def ref(s: np.ndarray, t: np.ndarray) -> np.ndarray:
        s, t = _args(s, t)
        return point(s, t) - axis(s)

    return _Surface("canal", 0.0, length, point, ref)


def _torus_kappa(s: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s, t = _args(s, t)
    return np.ones_like(t), np.cos(t) / (3.0 + np.cos(t))


@cache
def _surface(kind: str) -> _Surface:
    if kind == "cylinder":
        return _revolution(kind, profile_cylinder, 0.0, 4.0)
    if kind == "cone":
        return _revolution(kind, profile_cone, 0.0, CONE_LENGTH)
    if kind == "revolution":
        return _revolution(kind, profile_revolution, 0.0, 4.0)
    if kind == "fillet":
        return _revolution(kind, profile_fillet, 0.0, 0.15 * np.pi)
    if kind == "sphere_zone":
        lat = np.deg2rad([-40.0, 50.0])
        return _revolution(kind, profile_sphere, lat[0], lat[1], umbilical=True)
    if kind == "torus":
        return _sweep(kind, *arc_frame(3.0), circle_section(1.0), 0.0, 1.5 * np.pi, _torus_kappa)
    if kind == "elliptic":
        sec = lambda t: (np.cos(t), 0.6 * np.sin(t))  # noqa: E731
        return _sweep(kind, *arc_frame(4.0), sec, 0.0, 2.0 * np.pi)
    if kind == "canal":
        return _canal()
    if kind == "rmf_planar":
        ctrl = [(0, 0, 0), (3, 0, 0), (1, 3, 0), (4, 3, 0)]
        return _rmf_tube(kind, bezier(np.array(ctrl, float)), 0.5)
    if kind == "rmf_3d":
        ctrl = [(0, 0, 0), (2.5, 0, 0.5), (1.0, 3.0, -0.5), (3.5, 3.0, 2.0)]
        return _rmf_tube(kind, bezier(np.array(ctrl, float)), 0.5)
    if kind == "helix":
        return _rmf_tube(kind, helix(2.0, 3.0, 1.25), 0.4)
    raise ValueError(f"unknown pipe kind {kind!r}; expected one of {KINDS}")


# ----------------------------------------------------------------------------- the pipe
@dataclass(eq=False)
class AnalyticPipe:
    """A triangulated analytic pipe face with its exact parametrisation.

    Attributes
    ----------
    name : str
        The kind (see :data:`KINDS`).
    vertices : (n, 3) float64 array
    faces : (m, 3) int64 array
        Consistently oriented; normals point away from the axis (sphere zone: from
        the centre; fillet: towards the centre of its profile circle).
    s, theta : (n,) float64 arrays
        Parameters of each vertex, ``vertices == point(s, theta)``; theta in [0, 2 pi).
    axis_dir : (n, 3) float64 array
        Unit ``dx/ds``, the ideal axis-field direction.
    kappa_circ, kappa_axis : (n,) float64 arrays or None
        Analytic normal curvature in the circumferential and axial directions
        (positive where the surface bends away from its normal, cylinder: 1/r and 0).
    umbilical : bool
        True for the sphere zone.
    s_range : (float, float)
        The parameter interval; the two boundary loops are ``s = s_range[0]`` and
        ``s = s_range[1]``.
    grid : str
        The grid kind used.
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    s: np.ndarray
    theta: np.ndarray
    axis_dir: np.ndarray
    kappa_circ: np.ndarray | None
    kappa_axis: np.ndarray | None
    umbilical: bool
    s_range: tuple[float, float] = (0.0, 1.0)
    grid: str = "jitter"
    _surf: _Surface | None = field(default=None, repr=False)
    _tree: cKDTree | None = field(default=None, repr=False)

    def point(self, s: Any, theta: Any) -> np.ndarray:
        """Evaluate ``x(s, theta)``; arrays broadcast, result (..., 3)."""
        return self._surf.point(*_args(s, theta))

    def axis_direction(self, s: Any, theta: Any) -> np.ndarray:
        """Unit ``dx/ds`` at ``(s, theta)``, (..., 3)."""
        return _unit(self._surf.derivs(s, theta)[0])

    def normal(self, s: Any, theta: Any) -> np.ndarray:
        """Unit outward surface normal at ``(s, theta)``, (..., 3)."""
        return self._surf.normal(s, theta)

    def project(self, points: np.ndarray, iters: int = 20) -> tuple[np.ndarray, np.ndarray]:
        """Parameters of the closest surface points.

        Starts at the nearest vertex, then Gauss-Newton steps on
        ``|x(s, theta) - p|^2`` with ``s`` clamped to :attr:`s_range`.

        Parameters
        ----------
        points : (k, 3) array
            Points on or near the surface.

        Returns
        -------
        s, theta : (k,) arrays
            ``theta`` wrapped to [0, 2 pi).
        """
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if self._tree is None:
            self._tree = cKDTree(self.vertices)
        idx = self._tree.query(p)[1]
        s, t = self.s[idx].copy(), self.theta[idx].copy()
        s0, s1 = self.s_range
        for _ in range(iters):
            r = self.point(s, t) - p
            xs, xt = self._surf.derivs(s, t)
            a, b, c = (xs * xs).sum(1), (xs * xt).sum(1), (xt * xt).sum(1)
            g1, g2 = (xs * r).sum(1), (xt * r).sum(1)
            det = a * c - b * b
            ds = np.clip(-(c * g1 - b * g2) / det, -0.1 * (s1 - s0), 0.1 * (s1 - s0))
            dt = np.clip(-(a * g2 - b * g1) / det, -0.5, 0.5)
            s_new = np.clip(s + ds, s0, s1)
            step = max(np.abs(s_new - s).max(initial=0.0), np.abs(dt).max(initial=0.0))
            s, t = s_new, t + dt
            if step < 1e-13:
                break
        return s, _wrap(t)

    def theta_spread(self, points: np.ndarray) -> float:
        """Spread (max - min, degrees) of the unwrapped theta along a polyline (k, 3)."""
        th = np.unwrap(self.project(points)[1])
        return float(np.degrees(th.max() - th.min()))

    def mean_axis_angle(self, points: np.ndarray) -> float:
        """Length-weighted mean angle (degrees, 0..90) of polyline segments to ``dx/ds``.

        Parameters
        ----------
        points : (k, 3) array
            Polyline vertices in order.
        """
        p = np.asarray(points, dtype=float)
        seg = p[1:] - p[:-1]
        length = np.linalg.norm(seg, axis=1)
        ok = length > 0
        if not ok.any():
            return 0.0
        seg, length = seg[ok], length[ok]
        s, t = self.project(0.5 * (p[1:] + p[:-1])[ok])
        cos = np.abs((seg * self.axis_direction(s, t)).sum(1)) / length
        ang = np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))
        return float((ang * length).sum() / length.sum())


# ----------------------------------------------------------------------------- grids
def _metric(surf: _Surface, ns: int = 257, nt: int = 64) -> dict[str, Any]:
    """Sample ``|x_s|`` and ``|x_theta|`` and build a separable near-conformal warp.

    The metric ``E ds^2 + G dtheta^2`` is approximated by ``G q^2 (du^2 + dv^2)``
    with ``du = p(s) ds`` and ``dv = dtheta / q(theta)`` where ``log(p q)`` is the
    least-squares separable fit of ``log sqrt(E / G)``.
    """
    s = np.linspace(surf.s0, surf.s1, ns)
    t = np.arange(nt) * (TWO_PI / nt)
    xs, xt = surf.derivs(s[:, None], t[None, :])
    e, g = np.linalg.norm(xs, axis=-1), np.linalg.norm(xt, axis=-1)
    lam = np.log(e) - np.log(g)
    logp = lam.mean(axis=1)
    p, q = np.exp(logp), np.exp((lam - logp[:, None]).mean(axis=0))
    u = cumulative_trapezoid(p, s, initial=0.0)
    w = 1.0 / q
    v = np.concatenate([[0.0], np.cumsum(0.5 * (w + np.roll(w, -1)) * (TWO_PI / nt))])
    return dict(
        length=float(cumulative_trapezoid(e, s, axis=0)[-1].mean()),
        circumference=float(g.mean(axis=1).mean() * TWO_PI),
        s=s, u=u, theta=np.append(t, TWO_PI), v=v,
    )


def _default_rows(length: float, spacing: float, factor: float) -> int:
    return max(3, int(round(length / (factor * spacing))) + 1)


def _grid_structured(surf: _Surface, met: dict, n_around: int, n_along: int | None,
                     shear: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Structured (s, theta) grid; row ``i`` rotated by ``shear * i`` columns."""
    if n_along is None:
        factor = np.sqrt(3.0) / 2 if shear else 1.0
        n_along = _default_rows(met["length"], met["circumference"] / n_around, factor)
    i = np.arange(n_along)[:, None]
    j = np.arange(n_around)[None, :]
    s = np.broadcast_to(np.linspace(surf.s0, surf.s1, n_along)[:, None], (n_along, n_around))
    t = (j + shear * i) * (TWO_PI / n_around)
    ii, jj = i[:-1], j
    a = ii * n_around + jj
    b = a + n_around
    c = (ii + 1) * n_around + (jj + 1) % n_around
    d = ii * n_around + (jj + 1) % n_around
    a, b, c, d = (np.broadcast_to(x, (n_along - 1, n_around)).ravel() for x in (a, b, c, d))
    if shear:
        faces = np.concatenate([np.stack([a, b, d], 1), np.stack([d, b, c], 1)])
    else:
        faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return s.ravel().copy(), np.broadcast_to(t, s.shape).ravel().copy(), faces


def _grid_jitter(surf: _Surface, met: dict, n_around: int, n_along: int | None,
                 seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Jittered offset-row point set, periodic Delaunay in the warped (u, v) domain."""
    big_u, big_v = met["u"][-1], met["v"][-1]
    hv = big_v / n_around
    if n_along is None:
        n_along = _default_rows(big_u, hv, np.sqrt(3.0) / 2)
    hu = big_u / (n_along - 1)
    i = np.arange(n_along)[:, None]
    u = np.broadcast_to(i * hu, (n_along, n_around)).copy()
    v = (np.arange(n_around)[None, :] + 0.5 * (i % 2)) * hv
    rng = np.random.default_rng(seed)
    inner = (n_along - 2, n_around)
    if n_along > 2:  # uniform in a disc of radius 0.35 spacing (per axis)
        rad = _JITTER * np.sqrt(rng.uniform(0.0, 1.0, inner))
        ang = rng.uniform(0.0, TWO_PI, inner)
        u[1:-1] += rad * np.cos(ang) * hu
        v[1:-1] += rad * np.sin(ang) * hv
    u, v = u.ravel(), np.mod(v.ravel(), big_v)
    n = u.size
    # periodic copies of a strip on each side
    margin = min(4.0 * max(hu, hv), big_v)
    lo, hi = np.flatnonzero(v < margin), np.flatnonzero(v >= big_v - margin)
    pu = np.concatenate([u, u[lo], u[hi]])
    pv = np.concatenate([v, v[lo] + big_v, v[hi] - big_v])
    orig = np.concatenate([np.arange(n), lo, hi])
    shift = np.concatenate([np.zeros(n, int), np.ones(lo.size, int), -np.ones(hi.size, int)])
    tri = Delaunay(np.column_stack([pu, pv])).simplices.astype(np.int64)
    tri = tri[shift[tri].min(axis=1) == 0]
    du1, dv1 = pu[tri[:, 1]] - pu[tri[:, 0]], pv[tri[:, 1]] - pv[tri[:, 0]]
    du2, dv2 = pu[tri[:, 2]] - pu[tri[:, 0]], pv[tri[:, 2]] - pv[tri[:, 0]]
    area = du1 * dv2 - dv1 * du2
    tri = tri[np.abs(area) > 1e-12 * hu * hv]
    neg = (area[np.abs(area) > 1e-12 * hu * hv]) < 0
    tri[neg] = tri[neg][:, [0, 2, 1]]
    faces = orig[tri]
    s = np.interp(u, met["u"], met["s"])
    s[:n_around], s[-n_around:] = surf.s0, surf.s1
    t = np.interp(v, met["v"], met["theta"])
    return s, t, faces


def make_pipe(kind: str, n_around: int = 48, n_along: int | None = None, *,
              grid: str = "jitter", seed: int = 0) -> AnalyticPipe:
    """Triangulate an analytic pipe face.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    n_around : int
        Vertices around every ring (both boundary loops have exactly this many).
    n_along : int, optional
        Number of vertex rows along ``s``, boundary loops included. By default
        chosen so that triangles are close to equilateral in 3-D.
    grid : {"jitter", "regular", "sheared"}
        ``"regular"``: structured (s, theta) grid, quads split by one diagonal;
        ``"sheared"``: row ``i`` rotated by half a column per row (no edge along
        the axis); ``"jitter"``: interior points jittered by up to 0.35 of the
        spacing and Delaunay-triangulated periodically in a near-conformal
        unrolling of the surface.
    seed : int
        Seed of the jitter.

    Returns
    -------
    AnalyticPipe
    """
    surf = _surface(kind)
    if grid not in GRIDS:
        raise ValueError(f"unknown grid {grid!r}; expected one of {GRIDS}")
    if n_around < (8 if grid == "jitter" else 3):
        raise ValueError("n_around too small")
    if n_along is not None and n_along < 2:
        raise ValueError("n_along must be at least 2")
    met = _metric(surf)
    if grid == "jitter":
        s, t, faces = _grid_jitter(surf, met, n_around, n_along, seed)
    else:
        s, t, faces = _grid_structured(surf, met, n_around, n_along,
                                       0.5 if grid == "sheared" else 0.0)
    t = _wrap(t)
    if surf.sign < 0:
        faces = faces[:, [0, 2, 1]]
    if len(faces) != 2 * len(s) - 2 * n_around:
        raise RuntimeError(f"{kind}/{grid}: triangulation is not an annulus")
    kc = ka = None
    if surf.kappa is not None:
        kc, ka = (np.ascontiguousarray(k, dtype=float) for k in surf.kappa(s, t))
    return AnalyticPipe(
        name=kind, vertices=surf.point(s, t), faces=np.ascontiguousarray(faces, np.int64),
        s=s, theta=t, axis_dir=_unit(surf.derivs(s, t)[0]), kappa_circ=kc, kappa_axis=ka,
        umbilical=surf.umbilical, s_range=(surf.s0, surf.s1), grid=grid, _surf=surf,
    )


def bent_pipe(n_vertices: int, seed: int = 0, kind: str = "torus") -> AnalyticPipe:
    """A jittered ``"torus"`` (or ``"rmf_3d"``) pipe with about ``n_vertices`` vertices.

    Parameters
    ----------
    n_vertices : int
        Target vertex count (met to a few percent).
    seed : int
        Jitter seed.
    kind : {"torus", "rmf_3d"}
    """
    if kind not in ("torus", "rmf_3d"):
        raise ValueError("bent_pipe kind must be 'torus' or 'rmf_3d'")
    met = _metric(_surface(kind))
    ratio = met["v"][-1] / met["u"][-1]  # circumference / length in the warped domain
    n_around = max(8, int(round(np.sqrt(n_vertices * ratio * np.sqrt(3.0) / 2))))
    n_along = max(3, int(round(n_vertices / n_around)))
    return make_pipe(kind, n_around, n_along, grid="jitter", seed=seed)
