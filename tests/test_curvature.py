"""Curvature estimation (paper section 4) against closed-form curvatures."""

import numpy as np
import pytest

from pipeseam.curvature import principal_curvature
from tests.conftest import topo_of


@pytest.mark.parametrize("grid", ["regular", "jitter"])
@pytest.mark.parametrize("n_around", [32, 48])
def test_cylinder_curvature_is_one_over_r(pipe_cache, grid, n_around):
    p = pipe_cache("cylinder", n_around, grid)
    c = principal_curvature(p.vertices, p.faces)
    inner = ~topo_of(p).boundary_vertex_mask
    # radius 1: k1 = 1/r around, k2 = 0 along; the chordal bias is second order in the
    # circumferential spacing h / r = 2 pi / n
    h2 = (2 * np.pi / n_around) ** 2
    assert np.median(np.abs(c.k1[inner] - 1.0)) < 0.6 * h2 + 0.003
    assert np.percentile(np.abs(c.k1[inner] - 1.0), 95) < h2 + 0.01
    assert np.percentile(np.abs(c.k2[inner]), 95) < 0.05
    # the zero-curvature direction is the cylinder axis (z)
    ang = np.degrees(np.arccos(np.clip(np.abs(c.d2[inner, 2]), 0, 1)))
    assert np.median(ang) < 0.5 and np.percentile(ang, 95) < 2.0


@pytest.mark.parametrize("kind", ["torus", "cone", "revolution", "sphere_zone", "fillet"])
def test_curvatures_match_closed_form(pipe_cache, kind):
    # the fillet (profile radius 0.3 on a 1.3 radius ring) has only ~0.6 profile radii per
    # triangle row at 48 around, so its rows next to the loops are coarse: median only
    loose = kind == "fillet"
    p = pipe_cache(kind, 48, "jitter")
    c = principal_curvature(p.vertices, p.faces)
    inner = ~topo_of(p).boundary_vertex_mask
    exact = np.sort(np.stack([p.kappa_circ, p.kappa_axis], 1), axis=1)[:, ::-1]
    est = np.stack([c.k1, c.k2], 1)
    scale = np.abs(exact).max()
    err = np.abs(est - exact)[inner] / scale
    assert np.median(err) < (0.04 if loose else 0.02), kind
    if not loose:
        assert np.percentile(err, 90) < 0.06, kind


def test_sphere_is_umbilical(pipe_cache):
    p = pipe_cache("sphere_zone", 48, "jitter")
    c = principal_curvature(p.vertices, p.faces)
    assert np.median(c.anisotropy) < 0.1
    cyl = pipe_cache("cylinder", 48, "jitter")
    assert np.median(principal_curvature(cyl.vertices, cyl.faces).anisotropy) > 0.9


def test_high_valence_vertices_on_a_sphere():
    """Vertices with more than 12 neighbours (a UV sphere's poles have 32) take the fit's
    other path; on a sphere of radius 2 both principal curvatures are 1/2 there too."""
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.creation.uv_sphere(radius=2.0, count=[32, 32])
    V, F = np.asarray(m.vertices), np.asarray(m.faces)
    deg = np.bincount(np.unique(np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), 1), axis=0)
                      .ravel(), minlength=len(V))
    poles = np.flatnonzero(deg > 12)
    assert len(poles) == 2
    c = principal_curvature(V, F)
    assert np.allclose(c.k1[poles], 0.5, rtol=0.02) and np.allclose(c.k2[poles], 0.5, rtol=0.02)
    n = V[poles] / np.linalg.norm(V[poles], axis=1, keepdims=True)
    assert np.allclose(np.abs((c.normals[poles] * n).sum(1)), 1.0, atol=1e-6)
    others = np.setdiff1d(np.arange(len(V)), poles)
    assert np.allclose(c.k1[others], 0.5, rtol=0.05)
