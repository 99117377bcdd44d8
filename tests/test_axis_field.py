"""Axis fields (paper 5-6) against the true dx/ds of analytic pipes."""

import numpy as np
import pytest

import pipeseam
from pipeseam.cross_field import CrossField, FrameField
from pipeseam.curvature import principal_curvature
from pipeseam.smoothing import smooth_cross_field
from tests.conftest import axis_errors_deg, topo_of

NON_UMBILICAL = ["cylinder", "cone", "torus", "revolution", "rmf_planar", "rmf_3d", "helix", "elliptic", "canal"]


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("kind", NON_UMBILICAL)
def test_axis_field_targets_48_around(pipe_cache, kind, seed):
    """Quality targets: median <= 0.5 deg, 95th percentile <= 2 deg on irregular meshes."""
    p = pipe_cache(kind, 48, "jitter", seed)
    topo = topo_of(p)
    fr = pipeseam.estimate_axis_field(topo, topo.loops)
    assert fr.axis is not None and fr.init == "curvature" and not fr.umbilical
    err = axis_errors_deg(p, fr.axis.axis)
    assert np.median(err) <= 0.5, np.median(err)
    assert np.percentile(err, 95) <= 2.0, np.percentile(err, 95)


@pytest.mark.parametrize("kind", ["cylinder", "torus", "rmf_3d", "cone", "revolution"])
@pytest.mark.parametrize("n_around,med,p95", [(24, 1.5, 5.0), (96, 0.3, 1.2)])
def test_axis_field_other_resolutions(pipe_cache, kind, n_around, med, p95):
    p = pipe_cache(kind, n_around, "jitter", 3)
    topo = topo_of(p)
    err = axis_errors_deg(p, pipeseam.estimate_axis_field(topo, topo.loops).axis.axis)
    assert np.median(err) <= med and np.percentile(err, 95) <= p95


@pytest.mark.parametrize("grid", ["regular", "sheared"])
def test_axis_field_structured_grids(pipe_cache, grid):
    for kind in ("torus", "rmf_3d", "helix"):
        p = pipe_cache(kind, 48, grid)
        topo = topo_of(p)
        err = axis_errors_deg(p, pipeseam.estimate_axis_field(topo, topo.loops).axis.axis)
        assert np.median(err) <= 0.5 and np.percentile(err, 95) <= 2.0, (kind, grid)


def test_axis_points_from_first_loop_to_second(pipe_cache):
    p = pipe_cache("torus", 48, "jitter")
    topo = topo_of(p)
    fr = pipeseam.estimate_axis_field(topo, topo.loops)
    s0 = p.s[topo.loops[0][0]]
    # dx/ds points towards increasing s; the field points away from loops[0]
    sign = 1.0 if np.isclose(s0, p.s.min()) else -1.0
    dots = sign * (fr.axis.axis * p.axis_dir).sum(1)
    assert np.mean(dots > 0) > 0.99


def test_fillet_swapped_curvatures_still_axial(pipe_cache):
    """On a fillet the axis is the *high* curvature direction: no magnitude rule is used."""
    p = pipe_cache("fillet", 96, "jitter")
    topo = topo_of(p)
    fr = pipeseam.estimate_axis_field(topo, topo.loops)
    curv = fr.curvature
    inner = ~topo.boundary_vertex_mask
    assert np.median(np.abs(curv.k2[inner])) > 3 * np.median(np.abs(curv.k1[inner]))
    err = axis_errors_deg(p, fr.axis.axis)
    assert np.median(err[inner]) < 2.0


def test_matchings_and_singularity_index():
    """A cross-field rotating by a quarter turn around a vertex has index +-1 there."""
    from pipeseam.analytic import make_pipe

    p = make_pipe("cylinder", 16, grid="regular")
    topo = topo_of(p)
    fr = FrameField.build(topo)
    curv = principal_curvature(p.vertices, p.faces, topo)
    cf = CrossField(fr, fr.angle_of(curv.d1))
    m, dth = cf.matchings()
    assert set(np.unique(m)) <= {0, 1, 2, 3}
    assert np.all(np.abs(dth) <= np.pi / 4 + 1e-12)
    assert cf.count_singularities() == 0


def test_singularity_index_of_a_quarter_vortex():
    """A cross turning by a quarter turn around one triangle: index -1 there, 0 elsewhere."""
    from pipeseam.mesh_topology import MeshTopology

    x, y = np.meshgrid(np.arange(10.0), np.arange(10.0))
    V = np.c_[x.ravel(), y.ravel(), np.zeros(100)]
    F = []
    for i in range(9):
        for j in range(9):
            a = i * 10 + j
            F += [[a, a + 1, a + 11], [a, a + 11, a + 10]]
    topo = MeshTopology(V, np.array(F))
    fr = FrameField.build(topo)
    f = 80
    c = V[topo.F[f]].mean(0)
    polar = np.arctan2(V[:, 1] - c[1], V[:, 0] - c[0])
    world = np.c_[np.cos(polar / 4), np.sin(polar / 4), np.zeros(100)]
    # a branch cut of polar/4 is a quarter turn: invisible to a cross-field
    k = CrossField(fr, fr.angle_of(world)).singularity_index()
    assert abs(k[f]) == 1
    assert np.count_nonzero(k) == 1


def test_smoothing_removes_noise_singularities(pipe_cache):
    p = pipe_cache("torus", 48, "jitter")
    topo = topo_of(p)
    fr = FrameField.build(topo)
    rng = np.random.default_rng(0)
    curv = principal_curvature(p.vertices, p.faces, topo)
    noisy = fr.angle_of(curv.d1) + rng.normal(0, 0.3, topo.n_vertices)
    cf = CrossField(fr, noisy)
    assert cf.count_singularities() > 100
    res = smooth_cross_field(cf, 5)
    assert res.singularity_free and res.sweeps <= 5
    assert res.singularities[0] == cf.count_singularities()
