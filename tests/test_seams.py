"""Seams on analytic pipes: edge-only, Dijkstra, continuous (paper 7), umbilical faces (6.2)."""

import logging

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

import pipeseam
from pipeseam.analytic import make_pipe
from pipeseam.mesh_topology import MeshTopology, validate_mesh
from pipeseam.seam_insertion import _min_angle

BENT = ["torus", "rmf_planar", "rmf_3d", "helix", "elliptic", "canal"]
ALL = ["cylinder", "cone", "torus", "revolution", "rmf_planar", "rmf_3d", "helix", "elliptic",
       "canal", "fillet", "sphere_zone"]


def on_loop(point, V, loop, tol):
    return np.min(np.linalg.norm(V[loop] - point, axis=1)) <= tol


@pytest.fixture(scope="module")
def seams(pipe_cache):
    cache = {}

    def get(kind, method, n_around=48, grid="jitter", seed=1):
        key = (kind, method, n_around, grid, seed)
        if key not in cache:
            p = pipe_cache(kind, n_around, grid, seed)
            cache[key] = (p, pipeseam.solve_seam(p.vertices, p.faces, method=method))
        return cache[key]

    return get


@pytest.mark.parametrize("method", ["continuous", "edge", "edge-paper", "dijkstra"])
@pytest.mark.parametrize("kind", ["torus", "helix", "sphere_zone", "cone"])
def test_seam_runs_loop_to_loop(seams, kind, method):
    p, s = seams(kind, method)
    assert s.method == method and len(s.polylines) == 1
    V, F = s.mesh
    topo = MeshTopology(V, F)
    pts = s.polylines[0]
    assert np.array_equal(pts, V[s.path[0]])
    tol = 1e-9 * np.ptp(V, axis=0).max()
    a, b = s.loops
    assert np.allclose(pts[0], p.vertices[s.start])
    assert on_loop(pts[0], p.vertices, a, tol)
    # the end lies on loop B (a vertex of it, or a point on one of its edges)
    bnd = np.flatnonzero(topo.boundary_vertex_mask)
    assert on_loop(pts[-1], V, bnd, tol)
    assert not on_loop(pts[-1], p.vertices, a, 1e-3)
    if method != "dijkstra":
        assert s.axis.shape == p.vertices.shape
    else:
        assert s.axis is None


def test_edge_only_far_below_plain_dijkstra_on_bent_pipes(seams):
    """Improved edge-only seams: spread at most a quarter of plain Dijkstra's (paper Fig. 14 left)."""
    spreads = []
    for kind in BENT:
        p, e = seams(kind, "edge")
        _, d = seams(kind, "dijkstra")
        se, sd = p.theta_spread(e.polylines[0]), p.theta_spread(d.polylines[0])
        assert se <= 0.25 * sd, (kind, se, sd)
        spreads.append(se)
    for kind in ("cylinder", "cone", "revolution", "fillet", "sphere_zone"):
        p, e = seams(kind, "edge")
        spreads.append(p.theta_spread(e.polylines[0]))
    assert np.median(spreads) <= 15.0, spreads


@pytest.mark.parametrize("kind", ["torus", "rmf_planar", "elliptic", "canal"])
def test_paper_edge_only_follows_axis_edges(seams, kind):
    """The paper's Eqs. 11-12 on a triangulation that has edges along the axis: exact seam."""
    p, e = seams(kind, "edge-paper", grid="regular")
    _, d = seams(kind, "dijkstra", grid="regular")
    se, sd = p.theta_spread(e.polylines[0]), p.theta_spread(d.polylines[0])
    assert se <= 0.25 * sd and se < 1.0, (kind, se, sd)
    # the mesh is untouched by edge-only methods
    assert e.mesh[0] is not None and len(e.mesh[0]) == len(p.vertices)


@pytest.mark.parametrize("grid", ["jitter", "sheared"])
def test_continuous_seam_targets(seams, grid):
    spreads, angles = [], []
    for kind in ALL:
        p, s = seams(kind, "continuous", grid=grid)
        assert s.method == "continuous", (kind, s.warnings)
        spreads.append(p.theta_spread(s.polylines[0]))
        angles.append(p.mean_axis_angle(s.polylines[0]))
    assert np.median(spreads) <= 1.0, spreads
    assert np.max(spreads) <= 5.0, spreads
    assert np.median(angles) <= 2.0, angles


def test_continuous_coarse_meshes(seams):
    worst = 0.0
    for kind in ALL:
        for grid in ("jitter", "sheared"):
            p, s = seams(kind, "continuous", n_around=16, grid=grid)
            assert s.method == "continuous"
            worst = max(worst, p.theta_spread(s.polylines[0]))
    assert worst <= 12.0


@pytest.mark.parametrize("kind", ["torus", "helix", "sphere_zone", "fillet", "elliptic"])
@pytest.mark.parametrize("grid", ["jitter", "regular", "sheared"])
def test_adjusted_triangulation(seams, kind, grid):
    p, s = seams(kind, "continuous", grid=grid)
    V2, F2 = s.mesh
    V2, F2, topo = validate_mesh(V2, F2)  # manifold, consistently oriented annulus
    assert np.allclose(V2[: len(p.vertices)], p.vertices)
    old = _min_angle(p.vertices[p.faces]).min()
    assert _min_angle(V2[F2]).min() >= min(np.radians(1.0), old)
    # same surface: the area is unchanged
    assert np.isclose(topo.face_areas.sum(), MeshTopology(p.vertices, p.faces).face_areas.sum(), rtol=1e-12)
    path = s.path[0]
    assert len(np.unique(path)) == len(path)
    e = {tuple(x) for x in topo.edges.tolist()}
    assert all((min(a, b), max(a, b)) in e for a, b in zip(path[:-1], path[1:], strict=True))
    # interior seam vertices are interior mesh vertices; cutting along it keeps one piece
    assert not topo.boundary_vertex_mask[path[1:-1]].any()
    assert topo.boundary_vertex_mask[path[[0, -1]]].all()
    pe = set(zip(np.minimum(path[:-1], path[1:]).tolist(), np.maximum(path[:-1], path[1:]).tolist(), strict=True))
    keep = np.array([tuple(x) not in pe for x in topo.edges.tolist()]) & (topo.edge_faces[:, 1] >= 0)
    ef = topo.edge_faces[keep]
    G = sp.coo_matrix((np.ones(len(ef)), (ef[:, 0], ef[:, 1])), shape=(len(F2), len(F2)))
    assert connected_components(G, directed=False)[0] == 1
    # cut open, V - E + F = 1: a disc
    chi = (len(V2) + len(path)) - (len(topo.edges) + len(path) - 1) + len(F2)
    assert chi == 1


def test_sphere_zone_seam_is_a_meridian(seams):
    for grid in ("jitter", "regular", "sheared"):
        p, s = seams("sphere_zone", "continuous", grid=grid)
        assert s.init == "boundary"
        assert p.theta_spread(s.polylines[0]) <= 2.0, grid
    p = make_pipe("sphere_zone", 48, grid="jitter", seed=1)
    forced = pipeseam.solve_seam(p.vertices, p.faces, init="boundary")
    assert forced.init == "boundary"


def test_start_on_either_loop(pipe_cache):
    p = pipe_cache("torus", 48, "jitter")
    topo = MeshTopology(p.vertices, p.faces)
    for loop in topo.loops:
        v = int(loop[len(loop) // 3])
        s = pipeseam.solve_seam(p.vertices, p.faces, start=v)
        assert s.start == v and np.allclose(s.polylines[0][0], p.vertices[v])
        assert np.array_equal(np.sort(s.loops[0]), np.sort(loop))
        assert p.theta_spread(s.polylines[0]) <= 2.0
        th0 = p.project(p.vertices[v : v + 1])[1][0]
        th = p.project(s.polylines[0])[1]
        assert np.degrees(np.abs(np.angle(np.exp(1j * (th - th0))))).max() <= 2.0


def test_contingency_when_no_singularity_free_field(caplog):
    p = make_pipe("cylinder", 32, grid="jitter", seed=4)
    rng = np.random.default_rng(1)
    V = p.vertices + rng.normal(0, 0.02, p.vertices.shape)  # rough: curvature directions are noise
    with caplog.at_level(logging.WARNING, logger="pipeseam"):
        s = pipeseam.solve_seam(V, p.faces, init="curvature", max_sweeps=0)
    assert s.method == "dijkstra" and s.axis is None
    assert "contingency" in s.warnings[0] and "contingency" in caplog.text
    assert len(s.polylines) == 1 and len(s.polylines[0]) > 2


def test_streamline_that_cannot_reach_the_other_loop_stops(pipe_cache):
    """A circumferential field never reaches loop B: bounded trace, clear error, no partial seam."""
    from pipeseam.errors import SeamError
    from pipeseam.seam import continuous_seam
    from pipeseam.tracing import face_directions, trace_streamline

    p = pipe_cache("cylinder", 24, "jitter")
    topo = MeshTopology(p.vertices, p.faces)
    z = np.array([0.0, 0.0, 1.0])
    circ = np.cross(z, topo.vertex_normals)
    circ /= np.linalg.norm(circ, axis=1, keepdims=True)
    start = int(topo.loops[0][0])
    with pytest.raises(SeamError):
        trace_streamline(topo, face_directions(topo, circ), start, topo.loops[1], max_steps=5000)
    with pytest.raises(SeamError):
        continuous_seam(topo, circ, topo.loops, start)


def test_elongated_triangles_are_reported():
    p = make_pipe("torus", 48, n_along=5, grid="regular")
    s = pipeseam.solve_seam(p.vertices, p.faces)
    assert any("elongated" in w for w in s.warnings)
    q = make_pipe("torus", 48, grid="jitter")
    assert not any("elongated" in w for w in pipeseam.solve_seam(q.vertices, q.faces).warnings)


def test_continuous_keeps_existing_axial_edges(pipe_cache):
    """Where the mesh has edges along the seam, the continuous seam is that edge path (no new vertices)."""
    p = pipe_cache("torus", 48, "regular")
    s = pipeseam.solve_seam(p.vertices, p.faces)
    assert s.method == "continuous" and len(s.mesh[0]) == len(p.vertices)
    assert p.theta_spread(s.polylines[0]) < 1e-6


def test_seam_mesh_exports_through_trimesh(pipe_cache, tmp_path):
    import trimesh

    p = pipe_cache("torus", 24, "jitter")
    s = pipeseam.solve_seam(p.vertices, p.faces)
    tm = s.to_trimesh()
    assert len(tm.vertices) == len(s.mesh[0]) and tm.metadata["seam_paths"][0] == s.path[0].tolist()
    out = tmp_path / "face.ply"
    tm.export(out)
    back = trimesh.load(out, process=False)
    assert np.allclose(back.vertices, s.mesh[0]) and len(back.faces) == len(s.mesh[1])
