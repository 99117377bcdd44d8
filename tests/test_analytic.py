"""Tests of the analytic pipe meshes (pipeseam.analytic)."""

from __future__ import annotations

import time
from functools import cache

import numpy as np
import pytest

from pipeseam.analytic import GRIDS, KINDS, AnalyticPipe, bent_pipe, make_pipe

N_AROUND = 24
ANALYTIC_KAPPA = {"cylinder", "cone", "torus", "revolution", "fillet", "sphere_zone"}
CASES = [(k, g) for k in KINDS for g in GRIDS]


@cache
def pipe(kind: str, grid: str) -> AnalyticPipe:
    return make_pipe(kind, N_AROUND, grid=grid, seed=3)


def face_normals(p: AnalyticPipe) -> tuple[np.ndarray, np.ndarray]:
    v = p.vertices[p.faces]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    area = 0.5 * np.linalg.norm(n, axis=1)
    return n / (2 * area[:, None]), area


def min_angles(p: AnalyticPipe) -> np.ndarray:
    v = p.vertices[p.faces]
    out = []
    for k in range(3):
        e1, e2 = v[:, (k + 1) % 3] - v[:, k], v[:, (k + 2) % 3] - v[:, k]
        c = (e1 * e2).sum(1) / np.linalg.norm(e1, axis=1) / np.linalg.norm(e2, axis=1)
        out.append(np.degrees(np.arccos(np.clip(c, -1, 1))))
    return np.min(out, axis=0)


def dtheta(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b)))))


def interior_params(p: AnalyticPipe, n: int = 200, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    s0, s1 = p.s_range
    m = 0.05 * (s1 - s0)
    return rng.uniform(s0 + m, s1 - m, n), rng.uniform(0, 2 * np.pi, n)


@pytest.mark.parametrize("kind,grid", CASES)
def test_arrays(kind: str, grid: str) -> None:
    p = pipe(kind, grid)
    n = len(p.vertices)
    assert p.name == kind and p.grid == grid
    assert p.vertices.shape == (n, 3) and p.vertices.dtype == np.float64
    assert p.faces.ndim == 2 and p.faces.shape[1] == 3 and p.faces.dtype == np.int64
    assert p.s.shape == p.theta.shape == (n,) and p.axis_dir.shape == (n, 3)
    assert np.all((p.theta >= 0) & (p.theta < 2 * np.pi))
    assert np.all((p.s >= p.s_range[0]) & (p.s <= p.s_range[1]))
    assert np.unique(p.faces).size == n  # every vertex used
    assert p.umbilical == (kind == "sphere_zone")
    np.testing.assert_allclose(p.point(p.s, p.theta), p.vertices, rtol=0, atol=1e-9)


@pytest.mark.parametrize("kind,grid", CASES)
def test_annulus_topology_and_orientation(kind: str, grid: str) -> None:
    p = pipe(kind, grid)
    f = p.faces
    assert np.all(f[:, 0] != f[:, 1]) and np.all(f[:, 1] != f[:, 2]) and np.all(f[:, 0] != f[:, 2])
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    n = len(p.vertices)
    key = directed[:, 0] * n + directed[:, 1]
    assert np.unique(key).size == key.size, "a directed edge is used twice (orientation)"
    rev = directed[:, 1] * n + directed[:, 0]
    boundary = directed[~np.isin(rev, key)]
    und = np.unique(np.sort(directed, axis=1)[:, 0] * n + np.sort(directed, axis=1)[:, 1])
    assert n - und.size + len(f) == 0  # Euler characteristic of an annulus
    # boundary: each boundary vertex has one outgoing boundary edge; count the loops
    nxt = dict(zip(boundary[:, 0].tolist(), boundary[:, 1].tolist(), strict=True))
    assert len(nxt) == len(boundary)
    loops, seen = [], set()
    for start in nxt:
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt[v]
        loops.append(loop)
    assert len(loops) == 2
    for loop in loops:
        s = p.s[loop]
        assert len(loop) == N_AROUND
        assert np.all(s == s[0]) and s[0] in p.s_range


@pytest.mark.parametrize("kind,grid", CASES)
def test_triangle_quality(kind: str, grid: str) -> None:
    p = pipe(kind, grid)
    assert min_angles(p).min() > 10.0
    assert face_normals(p)[1].min() > 0


@pytest.mark.parametrize("kind,grid", CASES)
def test_normals_outward(kind: str, grid: str) -> None:
    p = pipe(kind, grid)
    fn, _ = face_normals(p)
    fs = p.s[p.faces].mean(1)
    ft = np.angle(np.exp(1j * p.theta[p.faces]).mean(1))
    cosang = (fn * p.normal(fs, ft)).sum(1)
    tol = 30.0 if kind == "fillet" else 20.0  # chord effect: the fillet has only 3 rows
    assert cosang.min() > np.cos(np.radians(tol))
    # the analytic normal itself points away from the axis: check against ring centroids
    s, t = interior_params(p)
    ring = p.point(s[:, None], np.linspace(0, 2 * np.pi, 73)[None, :-1]).mean(axis=1)
    nrm = p.normal(s, t)
    x = p.point(s, t)
    assert np.all((nrm * (x - ring)).sum(1) > 0)
    if kind == "sphere_zone":
        np.testing.assert_allclose((nrm * x).sum(1), 1.0, atol=1e-8)
    if kind == "fillet":  # towards the profile centre: up and out
        assert np.all(nrm[:, 2] > 0)


@pytest.mark.parametrize("kind,grid", CASES)
def test_axis_dir(kind: str, grid: str) -> None:
    p = pipe(kind, grid)
    np.testing.assert_allclose(np.linalg.norm(p.axis_dir, axis=1), 1.0, atol=1e-12)
    fn, area = face_normals(p)
    vn = np.zeros_like(p.vertices)
    for k in range(3):
        np.add.at(vn, p.faces[:, k], fn * area[:, None])
    vn /= np.linalg.norm(vn, axis=1, keepdims=True)
    inner = (p.s > p.s_range[0]) & (p.s < p.s_range[1])
    off = np.degrees(np.arcsin(np.abs((vn * p.axis_dir).sum(1))))
    # chord effects of a coarse mesh (24 around); the fillet has only 3 rows over 90 degrees
    tol, med = (12.0, 6.0) if kind == "fillet" else (6.0, 2.0)
    assert off[inner].max() < tol and np.median(off[inner]) < med
    # against the exact normal: orthogonal
    assert np.abs((p.normal(p.s, p.theta) * p.axis_dir).sum(1)).max() < 1e-8


@pytest.mark.parametrize("kind", KINDS)
def test_orthogonal_parametrisation(kind: str) -> None:
    """x_s . x_theta = 0: the theta-isolines are orthogonal to the rings (lines of curvature)."""
    p = pipe(kind, "regular")
    s, t = interior_params(p)
    h = 1e-5
    xt = (p.point(s, t + h) - p.point(s, t - h)) / (2 * h)
    xt /= np.linalg.norm(xt, axis=1, keepdims=True)
    assert np.abs((xt * p.axis_direction(s, t)).sum(1)).max() < 1e-5


@pytest.mark.parametrize("kind,grid", CASES)
def test_project(kind: str, grid: str) -> None:
    p = pipe(kind, grid)
    s, t = p.project(p.vertices)
    assert np.abs(s - p.s).max() < 1e-6
    assert dtheta(t, p.theta).max() < 1e-6
    assert np.all((t >= 0) & (t < 2 * np.pi))
    # points off the surface along the normal, starting far from a vertex
    s0, t0 = interior_params(p, 100, seed=7)
    q = p.point(s0, t0) + 2e-3 * p.normal(s0, t0)
    s1, t1 = p.project(q)
    assert np.abs(s1 - s0).max() < 1e-6
    assert dtheta(t1, t0).max() < 1e-6


@pytest.mark.parametrize("kind", KINDS)
def test_seam_measures(kind: str) -> None:
    p = pipe(kind, "jitter")
    s0, s1 = p.s_range
    s = np.linspace(s0, s1, 60)
    for th in (1.0, 1e-4, 2 * np.pi - 1e-4):
        iso = p.point(s, th)
        assert p.theta_spread(iso) < 1e-6
        assert p.mean_axis_angle(iso) < 0.1
    ring = p.point(0.5 * (s0 + s1), np.linspace(0, 2 * np.pi, 97))
    assert abs(p.mean_axis_angle(ring) - 90.0) < 0.5
    assert p.theta_spread(ring) > 350.0
    diag = p.point(s, np.linspace(0, 1, 60))
    assert abs(p.theta_spread(diag) - np.degrees(1.0)) < 1e-5


@pytest.mark.parametrize("kind", KINDS)
def test_kappa(kind: str) -> None:
    p = pipe(kind, "regular")
    if kind not in ANALYTIC_KAPPA:
        assert p.kappa_circ is None and p.kappa_axis is None
        return
    assert p.kappa_circ.shape == p.kappa_axis.shape == (len(p.vertices),)
    # numerical normal curvatures along the parameter lines (orthogonal parametrisation)
    s, t = p.s, p.theta
    h = 1e-4
    n = p.normal(s, t)
    x = p.vertices
    xss = (p.point(s + h, t) - 2 * x + p.point(s - h, t)) / h**2
    xtt = (p.point(s, t + h) - 2 * x + p.point(s, t - h)) / h**2
    xs = (p.point(s + h, t) - p.point(s - h, t)) / (2 * h)
    xt = (p.point(s, t + h) - p.point(s, t - h)) / (2 * h)
    ka = -(xss * n).sum(1) / (xs * xs).sum(1)
    kc = -(xtt * n).sum(1) / (xt * xt).sum(1)
    np.testing.assert_allclose(p.kappa_axis, ka, atol=1e-5)
    np.testing.assert_allclose(p.kappa_circ, kc, atol=1e-5)
    if kind == "cylinder":
        np.testing.assert_allclose(p.kappa_circ, 1.0)
        np.testing.assert_allclose(p.kappa_axis, 0.0)
    if kind == "sphere_zone":
        np.testing.assert_allclose(p.kappa_circ, 1.0)
        np.testing.assert_allclose(p.kappa_axis, 1.0)
    if kind == "fillet":  # swapped: the larger curvature (concave) is along the axis
        assert np.all(np.abs(p.kappa_axis) > np.abs(p.kappa_circ))


@pytest.mark.parametrize("kind", ["rmf_planar", "rmf_3d", "helix"])
def test_rmf_tube_curvature_radius(kind: str) -> None:
    p = pipe(kind, "regular")
    s = np.linspace(*p.s_range, 2001)
    a = p.point(s[:, None], np.linspace(0, 2 * np.pi, 33)[None, :-1]).mean(axis=1)  # the axis
    da = np.gradient(a, s, axis=0)
    dda = np.gradient(da, s, axis=0)
    kappa = np.linalg.norm(np.cross(da, dda), axis=1) / np.linalg.norm(da, axis=1) ** 3
    r = np.linalg.norm(p.vertices[0] - a[0])
    assert 1.0 / kappa[5:-5].max() > 1.5 * r
    np.testing.assert_allclose(np.linalg.norm(da, axis=1), 1.0, atol=1e-4)  # s = arc length


def test_cylinder_area() -> None:
    for grid in GRIDS:
        p = make_pipe("cylinder", 48, grid=grid)
        area = face_normals(p)[1].sum()
        exact = 2 * np.pi * 1.0 * 4.0
        chord = 48 * np.sin(np.pi / 48) / np.pi  # inscribed polygon perimeter ratio
        assert exact * chord * 0.999 < area <= exact * 1.0000001


def test_seed_and_sizes() -> None:
    a, b = make_pipe("torus", 32, seed=1), make_pipe("torus", 32, seed=1)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)
    c = make_pipe("torus", 32, seed=2)
    assert not np.array_equal(a.vertices, c.vertices) or not np.array_equal(a.faces, c.faces)
    for grid in GRIDS:
        p = make_pipe("cone", 20, 9, grid=grid)
        assert len(p.vertices) == 20 * 9
    q = bent_pipe(5000)
    assert q.name == "torus" and abs(len(q.vertices) - 5000) < 250
    q = bent_pipe(3000, kind="rmf_3d")
    assert q.name == "rmf_3d" and abs(len(q.vertices) - 3000) < 150


def test_default_is_fast() -> None:
    t = time.perf_counter()
    for kind in ("torus", "rmf_3d"):
        make_pipe(kind, 48, seed=11)
    assert time.perf_counter() - t < 2.0


def test_bad_arguments() -> None:
    with pytest.raises(ValueError):
        make_pipe("banana")
    with pytest.raises(ValueError):
        make_pipe("cylinder", grid="hex")
    with pytest.raises(ValueError):
        make_pipe("cylinder", 24, 1)
