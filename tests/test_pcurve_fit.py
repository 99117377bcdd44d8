"""Fitting seam pcurves to long polylines (pipeseam.occ._pcurve.fit_pcurve).

The fit must stay within its tolerance, keep the end points exactly and use a number of
poles that follows the curve's shape, not the number of points.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("OCP")

from OCP.BRep import BRep_Tool  # noqa: E402
from OCP.TopAbs import TopAbs_FACE  # noqa: E402
from OCP.TopExp import TopExp  # noqa: E402
from OCP.TopoDS import TopoDS  # noqa: E402
from OCP.TopTools import TopTools_IndexedMapOfShape  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from pipeseam.occ._pcurve import MAX_SPANS, edge_deviation, fit_pcurve, uv_of  # noqa: E402

TOL2D = 1e-4


def helix_uv(n: int, turns: float = 6.0, noise: float = 0.0, seed: int = 3):
    """A helix-like curve in the parameter plane: u winds on, v wiggles (n points)."""
    s = np.linspace(0.0, 1.0, n)
    u = 2 * math.pi * turns * s + 0.05 * np.sin(7 * math.pi * s)
    v = 3.0 * s + 0.2 * np.sin(2 * math.pi * turns * s)
    uv = np.c_[u, v]
    if noise:
        uv[1:-1] += np.random.default_rng(seed).uniform(-noise, noise, (n - 2, 2))
    return uv


def chord_params(uv: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(uv, axis=0), axis=1))])


def curve_uv(curve, ts) -> np.ndarray:
    return np.array([uv_of(curve, float(t)) for t in ts])


def check_fit(curve, uv, par, tol):
    dev = np.linalg.norm(curve_uv(curve, par) - uv, axis=1)
    assert dev.max() <= tol
    assert curve.FirstParameter() == par[0] and curve.LastParameter() == par[-1]
    first, last = curve.Value(curve.FirstParameter()), curve.Value(curve.LastParameter())
    assert (first.X(), first.Y()) == (uv[0, 0], uv[0, 1])
    assert (last.X(), last.Y()) == (uv[-1, 0], uv[-1, 1])
    p1, pn = curve.Pole(1), curve.Pole(curve.NbPoles())
    assert (p1.X(), p1.Y(), pn.X(), pn.Y()) == (uv[0, 0], uv[0, 1], uv[-1, 0], uv[-1, 1])
    return dev.max()


def test_long_polyline_within_tolerance_with_bounded_poles():
    poles = {}
    for n in (3000, 12000, 40000):
        uv = helix_uv(n)
        par = chord_params(uv)
        curve = fit_pcurve(uv, par, TOL2D)
        check_fit(curve, uv, par, TOL2D)
        poles[n] = curve.NbPoles()
        assert curve.Degree() == 3
    # the shape needs the poles, not the points: four to thirteen times the points give
    # (about) the same curve
    assert poles[40000] <= 1.25 * poles[3000]
    assert poles[12000] <= 1.25 * poles[3000]
    assert poles[3000] < 3000 / 4


def test_between_the_points_the_fit_follows_the_curve():
    uv = helix_uv(5000)
    curve = fit_pcurve(uv, chord_params(uv), TOL2D)
    dense = helix_uv(400001)
    ts = np.linspace(curve.FirstParameter(), curve.LastParameter(), 20011)
    dist, _ = cKDTree(dense).query(curve_uv(curve, ts))
    assert dist.max() <= 2 * TOL2D  # no wiggles between the fitted points


def test_noise_below_tolerance_is_smoothed_not_followed():
    uv = helix_uv(20000, noise=0.3 * TOL2D)
    par = chord_params(uv)
    curve = fit_pcurve(uv, par, TOL2D)
    check_fit(curve, uv, par, TOL2D)
    assert curve.NbPoles() <= MAX_SPANS + 3
    clean = fit_pcurve(helix_uv(20000), par, TOL2D)
    assert curve.NbPoles() <= 2 * clean.NbPoles()


def test_per_point_tolerance_and_gaps():
    uv = helix_uv(6000, turns=2.0)
    par = chord_params(uv)
    keep = np.ones(len(uv), bool)
    keep[1500:2200] = False  # a gap, as where points outside the face are dropped
    tol = np.where(np.arange(len(uv)) < 3000, TOL2D, 10 * TOL2D)
    uv, par, tol = uv[keep], par[keep], tol[keep]
    curve = fit_pcurve(uv, par, tol)
    dev = np.linalg.norm(curve_uv(curve, par) - uv, axis=1)
    assert np.all(dev <= tol)
    # across the gap the curve stays near the left-out points (smooth, no overshoot)
    full = helix_uv(6000, turns=2.0)
    gap = curve_uv(curve, chord_params(full)[1500:2200])
    assert np.linalg.norm(gap - full[1500:2200], axis=1).max() < 0.05


@pytest.mark.parametrize("n", [2, 3, 4, 5, 9])
def test_few_points(n):
    uv = np.c_[np.linspace(0.0, 1.0, n), np.linspace(0.0, 1.0, n) ** 2]
    par = chord_params(uv)
    curve = fit_pcurve(uv, par, 1e-9 if n < 5 else 1e-3)
    first, last = curve.Value(curve.FirstParameter()), curve.Value(curve.LastParameter())
    assert (first.X(), first.Y(), last.X(), last.Y()) == (0.0, 0.0, 1.0, 1.0)
    assert np.linalg.norm(curve_uv(curve, par) - uv, axis=1).max() <= 1e-3


def test_helical_seam_on_a_cylinder_written_back():
    """Write-back of a three-turn helical seam of 6000 points: within tolerance, same area."""
    cq = pytest.importorskip("cadquery")
    from pipeseam.occ._area import shape_area
    from pipeseam.occ.writeback import write_seams

    radius, height, tol = 2.0, 10.0, 2e-3
    shape = cq.Workplane().cylinder(height, radius).val().wrapped
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, m)
    faces = [TopoDS.Face_s(m.FindKey(i + 1)) for i in range(m.Extent())]
    (idx,) = [i for i, f in enumerate(faces) if BRep_Tool.Surface_s(f).IsUPeriodic()]
    z = np.linspace(-height / 2, height / 2, 6000)
    th = 0.7 + 3 * 2 * math.pi * (z + height / 2) / height
    poly = np.c_[radius * np.cos(th), radius * np.sin(th), z]
    poly[1:-1] += np.random.default_rng(5).uniform(-1e-4, 1e-4, (len(poly) - 2, 3))
    res = write_seams(shape, {idx: [poly]}, mode="split", tolerance=tol)
    fr = res.faces[idx]
    assert res.valid and fr.ok, fr.note
    assert fr.deviation <= tol
    (edge,) = fr.seam_edges
    assert edge_deviation(edge, poly) == pytest.approx(fr.deviation)
    out = [TopoDS.Face_s(f) for f in _faces_of(res.shape)]
    f0, l0 = BRep_Tool.Range_s(edge)
    c2d = BRep_Tool.CurveOnSurface_s(edge, out[fr.output_faces[0]], f0, l0)
    assert c2d is not None and c2d.NbPoles() < 200
    a0, a1 = shape_area(shape), shape_area(res.shape)
    assert abs(a1 - a0) <= 1e-6 * a0


def _faces_of(shape):
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, m)
    return [m.FindKey(i + 1) for i in range(m.Extent())]
