"""Flattening along the seam (LSCM): cutting, the map, distortion ours vs a Dijkstra cut."""

from __future__ import annotations

import numpy as np
import pytest

import pipeseam
from pipeseam.analytic import make_pipe
from pipeseam.flatten import cut_along_path, flatten, lscm
from pipeseam.mesh_topology import boundary_loops


def _grid(nx: int = 6, ny: int = 5):
    x, y = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float))
    V = np.c_[x.ravel(), y.ravel(), np.zeros(nx * ny)]
    idx = np.arange(nx * ny).reshape(ny, nx)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    F = np.vstack([np.c_[a.ravel(), b.ravel(), c.ravel()], np.c_[a.ravel(), c.ravel(), d.ravel()]])
    return V, F


def test_lscm_of_a_plane_is_an_isometry():
    V, F = _grid()
    uv = lscm(V, F, pins=(0, 5))
    assert np.allclose(uv, V[:, :2], atol=1e-9)


def test_cut_opens_an_annulus_into_a_disk():
    pipe = make_pipe("cylinder", 24)
    seam = pipeseam.solve_seam(pipe.vertices, pipe.faces, method="edge")
    V, F = seam.mesh
    V2, F2, dup = cut_along_path(V, F, seam.path[0])
    assert len(V2) == len(V) + len(seam.path[0]) and len(F2) == len(F)
    assert len(boundary_loops(F2)) == 1  # one boundary: a disk
    edges = {tuple(sorted(e)) for t in F2 for e in zip(t, np.roll(t, -1), strict=True)}
    assert len(V2) - len(edges) + len(F2) == 1  # Euler characteristic of a disk


def test_flattened_cylinder_has_no_distortion():
    pipe = make_pipe("cylinder", 32, grid="regular")
    seam = pipeseam.solve_seam(pipe.vertices, pipe.faces)
    fl = flatten(pipe.vertices, pipe.faces, seam)
    assert fl.uv.shape == (len(fl.vertices), 2)
    assert fl.area_distortion < 0.01 and fl.conformal_distortion < 0.01
    assert fl.angle_distortion < 1.0  # degrees; chordal error only


@pytest.mark.parametrize("kind,seed", [("torus", 0), ("torus", 1), ("rmf_3d", 0), ("rmf_3d", 1)])
def test_axial_seam_flattens_with_less_distortion_than_dijkstra(kind, seed):
    pipe = make_pipe(kind, 32, seed=seed)
    ours = pipeseam.solve_seam(pipe.vertices, pipe.faces)
    plain = pipeseam.solve_seam(pipe.vertices, pipe.faces, method="dijkstra")
    assert ours.method == "continuous" and plain.method == "dijkstra"
    a = flatten(pipe.vertices, pipe.faces, ours)
    b = flatten(pipe.vertices, pipe.faces, plain)
    assert a.area_distortion < b.area_distortion
    assert a.conformal_distortion < b.conformal_distortion


def test_flatten_igl_backend_matches_scipy():
    pytest.importorskip("igl")
    pipe = make_pipe("torus", 24)
    seam = pipeseam.solve_seam(pipe.vertices, pipe.faces)
    a = flatten(pipe.vertices, pipe.faces, seam)
    b = flatten(pipe.vertices, pipe.faces, seam, backend="igl")
    assert b.area_distortion == pytest.approx(a.area_distortion, rel=0.05, abs=1e-3)


def test_bad_path_raises():
    V, F = _grid()
    with pytest.raises(pipeseam.MeshError):
        cut_along_path(V, F, np.array([0, 7, 29]))
