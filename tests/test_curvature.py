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
