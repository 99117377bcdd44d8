"""The axis field from a CAD surface's own parameters (``derivatives=`` of the core).

On a tube swept along a bend with its radius varying (sections in the bend's normal
planes), the principal curvature lines are not the lines of constant angle about the
axis: the second fundamental form has a mixed term ``~ r r' kappa``, and a seam along
them drifts around the pipe.  Given the surface's derivatives, the seam follows the
orthogonal trajectories of the sections instead.  Measured here on an analytic sweep
(bend radius 4, a quarter turn, radius 1 -> 1.6): the angle of the seam about the bend,
known exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

import pipeseam

BEND, R0, R1 = 4.0, 1.0, 1.6
LENGTH = BEND * np.pi / 2


def _swept(n_s: int = 90, n_t: int = 48):
    """Vertices, triangles and dS/ds, dS/dtheta of the varying-radius bend."""
    s = np.linspace(0.0, LENGTH, n_s)
    t = np.linspace(0.0, 2 * np.pi, n_t, endpoint=False)
    S, T = np.meshgrid(s, t, indexing="ij")
    phi = S / BEND
    r = R0 + (R1 - R0) * S / LENGTH
    dr = (R1 - R0) / LENGTH
    n1 = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=-1)  # out of the bend
    tan = np.stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=-1)
    n2 = np.broadcast_to([0.0, 0.0, 1.0], n1.shape)
    e = np.cos(T)[..., None] * n1 + np.sin(T)[..., None] * n2
    et = -np.sin(T)[..., None] * n1 + np.cos(T)[..., None] * n2
    X = BEND * n1 + r[..., None] * e
    g = 1.0 + r * np.cos(T) / BEND
    ds = g[..., None] * tan + dr * e
    dt = r[..., None] * et
    idx = np.arange(n_s * n_t).reshape(n_s, n_t)
    a, b = idx[:-1], np.roll(idx, -1, axis=1)[:-1]
    c, d = idx[1:], np.roll(idx, -1, axis=1)[1:]
    F = np.vstack([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    return X.reshape(-1, 3), F, ds.reshape(-1, 3), dt.reshape(-1, 3)


def _angle_about_bend(P: np.ndarray) -> np.ndarray:
    phi = np.arctan2(P[:, 1], P[:, 0])
    n1 = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=1)
    e = P - BEND * n1
    return np.unwrap(np.arctan2(e[:, 2], (e * n1).sum(axis=1)))


def _spread_deg(seam) -> float:
    P = np.vstack(seam.polylines)[1:-1]
    th = _angle_about_bend(P)
    return float(np.degrees(th.max() - th.min()))


@pytest.fixture(scope="module")
def swept():
    return _swept()


@pytest.fixture(scope="module")
def start(swept):
    """A vertex of the first loop a quarter turn from the bend's plane (where the
    principal lines drift most)."""
    X = swept[0]
    first = np.nonzero(np.isclose(np.arctan2(X[:, 1], X[:, 0]), 0.0, atol=1e-9))[0]
    return int(first[np.argmax(X[first, 2])])


def test_principal_lines_drift_on_a_varying_radius_bend(swept, start):
    V, F, _, _ = swept
    seam = pipeseam.solve_seam(V, F, start=start)
    assert not seam.parametric
    assert _spread_deg(seam) > 3.0  # what the parameters fix (about r' kappa * length)


def test_parameters_give_the_lines_of_constant_angle(swept, start):
    V, F, ds, dt = swept
    seam = pipeseam.solve_seam(V, F, start=start, derivatives=(ds, dt))
    assert seam.parametric
    assert _spread_deg(seam) < 0.3
    # either order of the two parameters
    other = pipeseam.solve_seam(V, F, start=start, derivatives=(dt, ds))
    assert other.parametric and _spread_deg(other) < 0.3


def test_parameters_not_along_the_pipe_are_ignored(swept, start):
    """A parametrisation whose lines are not the sections (here turned by 30 degrees in
    the tangent plane) is not used: the principal field stays."""
    V, F, ds, dt = swept
    u = ds / np.linalg.norm(ds, axis=1, keepdims=True)
    v = dt / np.linalg.norm(dt, axis=1, keepdims=True)
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    seam = pipeseam.solve_seam(V, F, start=start, derivatives=(c * u + s * v, -s * u + c * v))
    plain = pipeseam.solve_seam(V, F, start=start)
    assert not seam.parametric
    assert np.allclose(np.vstack(seam.polylines), np.vstack(plain.polylines))


def test_unknown_rows_continue_the_field(swept, start):
    """NaN rows (e.g. the fill of holes) take their neighbours' direction: a band of
    unknown rows around the pipe changes nothing."""
    V, F, ds, dt = swept
    ds, dt = ds.copy(), dt.copy()
    band = np.abs(np.arctan2(V[:, 1], V[:, 0]) - np.pi / 4) < 0.1  # 45 degrees round the bend
    assert 0 < band.sum() < len(V) // 5
    ds[band] = np.nan
    seam = pipeseam.solve_seam(V, F, start=start, derivatives=(ds, dt))
    assert seam.parametric and _spread_deg(seam) < 0.3


def test_cad_sweep_of_varying_radius_uses_its_parameters():
    """Through the B-rep pipeline: the fuzzer's law-swept tube of varying radius (seed
    294, 3.06 degrees with the principal field) keeps its seam within the target."""
    pytest.importorskip("OCP")
    pytest.importorskip("cadquery")
    from cad_fixtures import fuzz

    fx = fuzz.fuzz_model(294)
    outcome = fuzz.check_model(fx)
    assert outcome.ok, outcome
    assert outcome.spread_deg < 1.0


@pytest.mark.parametrize("bad", ["x", (np.zeros((3, 3)), np.zeros((3, 3))), (np.zeros((5, 2)),),
                                 lambda n: (np.full((n, 3), np.inf), np.zeros((n, 3)))])
def test_bad_derivatives_are_named(swept, bad):
    V, F, _, _ = swept
    bad = bad(len(V)) if callable(bad) else bad
    with pytest.raises(pipeseam.MeshError, match="derivatives"):
        pipeseam.solve_seam(V, F, derivatives=bad)
