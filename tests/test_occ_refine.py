"""Solver-quality triangulations of pipe faces (pipeseam.occ.refine)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

pytest.importorskip("OCP")
pytest.importorskip("cadquery")

from OCP.BRepAdaptor import BRepAdaptor_Surface  # noqa: E402
from OCP.GeomAbs import GeomAbs_SurfaceType  # noqa: E402

from pipeseam import validate_mesh  # noqa: E402
from pipeseam.occ import classify_faces, model_size, tessellate  # noqa: E402
from pipeseam.occ.refine import (  # noqa: E402
    DEFAULT_ANGULAR_DEFLECTION,
    RefineError,
    min_angles_deg,
    refine_face_mesh,
)
from tests._brep_checks import ALL, fixture  # noqa: E402


@functools.lru_cache(maxsize=None)
def _meshes(name: str):
    fx = fixture(name)
    fms = tessellate(fx.shape, angular_deflection=DEFAULT_ANGULAR_DEFLECTION)
    roles = classify_faces(fms, model_size(fx.shape))
    return [fm for fm, r in zip(fms, roles, strict=True)
            if r.role == "pipe" and len(fm.loops) == 2]


def _refine(fm):
    first = int(fm.node_global.max()) + 1
    try:
        return refine_face_mesh(fm, first_id=first)
    except RefineError:
        return refine_face_mesh(fm, first_id=first, band=None)


@pytest.mark.parametrize("name", list(ALL))
def test_refined_faces_are_quality_annuli(name):
    for fm in _meshes(name):
        rf = _refine(fm)
        V, F, topo = validate_mesh(rf.vertices, rf.faces)  # a 2-loop annulus
        assert len(topo.loops) == 2
        assert min_angles_deg(V, F).min() > 15.0
        assert len(rf.vertices) > sum(len(lp.nodes) for lp in rf.loops)  # interior nodes


@pytest.mark.parametrize("name", ["hollow_pipe", "fused_bend", "rmf_sweep_circle_3d_spline"])
def test_loop_nodes_kept_exactly(name):
    for fm in _meshes(name):
        rf = _refine(fm)
        for old, new in zip(fm.loops, rf.loops, strict=True):
            assert np.array_equal(fm.vertices[old.nodes], rf.vertices[new.nodes])
            assert np.array_equal(fm.node_global[old.nodes], rf.node_global[new.nodes])
            assert old.edges == new.edges
            for a, b in zip(old.edge_nodes, new.edge_nodes, strict=True):
                assert np.array_equal(fm.node_global[a], rf.node_global[b])
        inner = np.setdiff1d(np.arange(len(rf.vertices)),
                             np.concatenate([lp.nodes for lp in rf.loops]))
        assert len(np.intersect1d(rf.node_global[inner], fm.node_global)) == 0


def test_about_48_nodes_per_circular_loop():
    for fm in _meshes("hollow_pipe"):
        for lp in fm.loops:
            assert 44 <= len(lp.nodes) <= 52


def test_interior_points_on_the_surface_and_isotropic():
    for fm in _meshes("hollow_pipe") + _meshes("fused_bend"):
        rf = _refine(fm)
        kind = BRepAdaptor_Surface(fm.face).GetType()
        if kind == GeomAbs_SurfaceType.GeomAbs_Cylinder:
            cyl = BRepAdaptor_Surface(fm.face).Cylinder()
            p, d = cyl.Axis().Location(), cyl.Axis().Direction()
            c, a = np.array([p.X(), p.Y(), p.Z()]), np.array([d.X(), d.Y(), d.Z()])
            rel = rf.vertices - c
            dist = np.linalg.norm(rel - np.outer(rel @ a, a), axis=1)
            assert np.allclose(dist, cyl.Radius(), rtol=1e-9, atol=1e-9)
        e = rf.vertices[rf.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)]
        lengths = np.linalg.norm(e[:, 0] - e[:, 1], axis=1)
        loop = np.concatenate([np.linalg.norm(np.diff(rf.vertices[np.r_[lp.nodes, lp.nodes[:1]]],
                                                      axis=0), axis=1) for lp in rf.loops])
        assert 0.6 < np.median(lengths) / loop.mean() < 1.4


def test_faces_with_holes_are_not_refined():
    fx = fixture("tube_with_radial_hole")
    fms = tessellate(fx.shape, angular_deflection=DEFAULT_ANGULAR_DEFLECTION)
    holed = [fm for fm in fms if len(fm.loops) > 2]
    assert holed
    with pytest.raises(RefineError):
        refine_face_mesh(holed[0])
