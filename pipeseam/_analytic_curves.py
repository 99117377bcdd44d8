"""Curve helpers for :mod:`pipeseam.analytic`: Bézier curves, helices, circular
arcs, profiles of surfaces of revolution and rotation-minimising frames (RMF)
by the double-reflection method.

All functions are numpy/scipy only. A swept frame is returned as splines in
the arc length ``s`` so that sweeps can be evaluated (vectorised) anywhere.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from math import comb
from typing import Any

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline

CurveFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def bezier(ctrl: np.ndarray) -> CurveFn:
    """Return ``c(t) -> (position, derivative)`` of a Bézier curve.

    Parameters
    ----------
    ctrl : (k, 3) array
        Control points.

    Returns
    -------
    callable
        ``f(t)`` with ``t`` of shape (n,) returning two (n, 3) arrays.
    """
    p = np.asarray(ctrl, dtype=float)
    deg = len(p) - 1
    dp = deg * (p[1:] - p[:-1])

    def bern(q: np.ndarray, t: np.ndarray) -> np.ndarray:
        n = len(q) - 1
        tt = t[:, None]
        return sum(comb(n, k) * tt**k * (1.0 - tt) ** (n - k) * q[k] for k in range(n + 1))

    def f(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        return bern(p, t), bern(dp, t)

    return f


def helix(radius: float, pitch: float, turns: float) -> CurveFn:
    """Return ``c(t) -> (position, derivative)`` of a helix about z, t in [0, 1].

    Parameters
    ----------
    radius, pitch, turns : float
        Helix radius, rise per turn and number of turns.
    """
    w = 2.0 * np.pi * turns
    h = pitch * turns

    def f(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        c, s = np.cos(w * t), np.sin(w * t)
        pos = np.stack([radius * c, radius * s, h * t], axis=-1)
        der = np.stack([-radius * w * s, radius * w * c, np.full_like(t, h)], axis=-1)
        return pos, der

    return f


def arc_frame(radius: float) -> tuple[Callable, Callable, Callable]:
    """Planar circular arc about z (unit speed) with its RMF (radial, z).

    Returns ``(axis, e1, e2)``, callables mapping ``s`` (...) to (..., 3).
    """

    def e1(s: np.ndarray) -> np.ndarray:
        a = s / radius
        return np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=-1)

    def axis(s: np.ndarray) -> np.ndarray:
        return radius * e1(s)

    def e2(s: np.ndarray) -> np.ndarray:
        out = np.zeros(np.shape(s) + (3,))
        out[..., 2] = 1.0
        return out

    return axis, e1, e2


def circle_section(r: float) -> Callable:
    """Cross-section ``theta -> (r cos theta, r sin theta)``."""
    return lambda t: (r * np.cos(t), r * np.sin(t))


# Profiles of surfaces of revolution about z, each ``s -> (rho, z, rho', z', rho'', z'')``
# (scalars or arrays shaped like ``s``); the outward normal is ``(z', -rho')`` (normalised).
Profile = tuple[Any, Any, Any, Any, Any, Any]
CONE_LENGTH = float(np.hypot(3.0, 0.5))  # generator length of the cone frustum


def profile_cylinder(s: np.ndarray) -> Profile:
    """Cylinder r = 1, s = z."""
    return 1.0, s, 0.0, 1.0, 0.0, 0.0


def profile_cone(s: np.ndarray) -> Profile:
    """Frustum r = 1 -> 0.5 over height 3, s = generator arc length."""
    k = 1.0 / CONE_LENGTH
    return 1.0 - 0.5 * k * s, 3.0 * k * s, -0.5 * k, 3.0 * k, 0.0, 0.0


def profile_revolution(s: np.ndarray) -> Profile:
    """r(z) = 1 + 0.3 sin(1.5 z), s = z."""
    return (1.0 + 0.3 * np.sin(1.5 * s), s, 0.45 * np.cos(1.5 * s), 1.0,
            -0.675 * np.sin(1.5 * s), 0.0)


def profile_fillet(s: np.ndarray) -> Profile:
    """Quarter circle of radius 0.3 centred at (1.3, 0.3), from the plate (1.3, 0)
    to the cylinder (1, 0.3); s = arc length."""
    f = s / 0.3
    return (1.3 - 0.3 * np.sin(f), 0.3 - 0.3 * np.cos(f), -np.cos(f), np.sin(f),
            np.sin(f) / 0.3, np.cos(f) / 0.3)


def profile_sphere(s: np.ndarray) -> Profile:
    """Unit sphere meridian, s = latitude."""
    return np.cos(s), np.sin(s), -np.sin(s), np.cos(s), -np.cos(s), -np.sin(s)


def double_reflection(x: np.ndarray, tan: np.ndarray, r0: np.ndarray) -> np.ndarray:
    """Rotation-minimising frame by double reflection (Wang et al. 2008).

    Parameters
    ----------
    x : (n, 3) array
        Sample points of the curve.
    tan : (n, 3) array
        Unit tangents at the samples.
    r0 : (3,) array
        Initial reference vector, orthogonal to ``tan[0]``.

    Returns
    -------
    (n, 3) array
        Unit reference vectors ``r_i`` orthogonal to ``tan[i]``.
    """
    n = len(x)
    r = np.empty((n, 3))
    r[0] = r0 / np.linalg.norm(r0)
    for i in range(n - 1):
        v1 = x[i + 1] - x[i]
        c1 = v1 @ v1
        r_l = r[i] - (2.0 / c1) * (v1 @ r[i]) * v1
        t_l = tan[i] - (2.0 / c1) * (v1 @ tan[i]) * v1
        v2 = tan[i + 1] - t_l
        c2 = v2 @ v2
        ri = r_l if c2 < 1e-300 else r_l - (2.0 / c2) * (v2 @ r_l) * v2
        ri = ri - (ri @ tan[i + 1]) * tan[i + 1]
        r[i + 1] = ri / np.linalg.norm(ri)
    return r


@dataclass
class RMFSweep:
    """Axis curve and rotation-minimising frame as cubic splines in arc length.

    Attributes
    ----------
    length : float
        Arc length of the axis curve; ``s`` runs over [0, length].
    axis : CubicHermiteSpline
        ``axis(s)`` -> (..., 3) point of the axis curve.
    e1, e2 : CubicSpline
        ``e1(s)``, ``e2(s)`` -> (..., 3) frame vectors normal to the axis.
    """

    length: float
    axis: CubicHermiteSpline
    e1: CubicSpline
    e2: CubicSpline


def rmf_sweep(curve: CurveFn, n_samples: int = 4097, r0: np.ndarray | None = None) -> RMFSweep:
    """Sample ``curve`` on t in [0, 1], parametrise by arc length and build its RMF.

    Parameters
    ----------
    curve : callable
        ``curve(t) -> (pos (n,3), dpos/dt (n,3))``.
    n_samples : int
        Number of samples of the curve (the RMF is computed on them).
    r0 : (3,) array, optional
        Initial reference direction (projected orthogonally to the start tangent).

    Returns
    -------
    RMFSweep
    """
    t = np.linspace(0.0, 1.0, n_samples)
    # arc length by 5-point Gauss-Legendre on every interval
    gx, gw = np.polynomial.legendre.leggauss(5)
    a, b = t[:-1, None], t[1:, None]
    tq = 0.5 * (a + b) + 0.5 * (b - a) * gx[None, :]
    _, dq = curve(tq.ravel())
    speed = np.linalg.norm(dq, axis=1).reshape(tq.shape)
    seg = 0.5 * (b[:, 0] - a[:, 0]) * (speed * gw[None, :]).sum(axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    x, dx = curve(t)
    tan = dx / np.linalg.norm(dx, axis=1, keepdims=True)
    if r0 is None:
        r0 = np.cross(tan[0], [0.0, 0.0, 1.0])
        if np.linalg.norm(r0) < 1e-6:
            r0 = np.cross(tan[0], [1.0, 0.0, 0.0])
    r0 = np.asarray(r0, dtype=float)
    r0 = r0 - (r0 @ tan[0]) * tan[0]
    r = double_reflection(x, tan, r0)
    q = np.cross(tan, r)
    return RMFSweep(
        length=float(s[-1]),
        axis=CubicHermiteSpline(s, x, tan),
        e1=CubicSpline(s, r),
        e2=CubicSpline(s, q),
    )
