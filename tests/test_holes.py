"""Faces with inner loops (paper 3.4): end loops, hole filling, seams split at the holes."""

import time

import numpy as np
import pytest

import pipeseam
from pipeseam.errors import MeshError
from pipeseam.holes import _min_angles, choose_end_loops, fill_holes
from pipeseam.mesh_topology import MeshTopology, validate_mesh


def cut_holes(V, F, centres, radius):
    """Delete the whole triangles with a corner within ``radius`` of a centre.

    Triangles left with two boundary edges (ears) and the triangles at pinched vertices
    are deleted too, so each hole's boundary is a simple loop. Returns the mesh with the
    unused vertices removed, and the old index of each kept vertex.
    """
    d = np.linalg.norm(V[:, None] - np.atleast_2d(centres)[None], axis=2).min(1)
    drop = (d[F] < radius).any(1)
    for _ in range(20):
        topo = MeshTopology(V, F[~drop])
        ecount = np.bincount(topo.halfedge_edge, minlength=len(topo.edges))
        ear = np.flatnonzero(~drop)[(ecount[topo.face_edges] == 1).sum(1) >= 2]
        pinch = topo.nonmanifold_vertices()
        if not len(ear) and not len(pinch):
            break
        drop[ear] = True
        drop |= np.isin(F, pinch).any(1) & (d[F].min(1) < 2 * radius)
    used = np.zeros(len(V), bool)
    used[F[~drop].ravel()] = True
    remap = np.cumsum(used) - 1
    V2, F2, _ = validate_mesh(V[used], remap[F[~drop]], max_loops=None)
    return V2, F2, np.flatnonzero(used)


def dist_to_polyline(P, Q):
    """(k,) distance of points P (k, 3) to the polyline Q (q, 3)."""
    a, ab = Q[:-1], Q[1:] - Q[:-1]
    t = ((P[:, None] - a[None]) * ab[None]).sum(2) / np.maximum((ab * ab).sum(1), 1e-300)[None]
    X = a[None] + np.clip(t, 0, 1)[..., None] * ab[None]
    return np.linalg.norm(P[:, None] - X, axis=2).min(1)


def on_closed_loop(P, V, loop):
    return dist_to_polyline(P, V[np.r_[loop, loop[:1]]])


def area(V, F):
    return MeshTopology(V, F).face_areas.sum()


@pytest.fixture(scope="module")
def holed(pipe_cache):
    """(pipe, plain seam, hole centre, holed mesh, holed seam) per (kind, where, method)."""
    cache = {}

    def get(kind, where, method="continuous", radius=0.3):
        key = (kind, where, method, radius)
        if key not in cache:
            p = pipe_cache(kind, 48, "jitter", 1)
            plain = pipeseam.solve_seam(p.vertices, p.faces, method=method)
            mid = plain.polylines[0][len(plain.polylines[0]) // 2]
            s, th = p.project(mid[None])
            c = p.point(s, th + (np.pi if where == "far" else 0.0))[0]
            V, F, old = cut_holes(p.vertices, p.faces, c, radius)
            cache[key] = (p, plain, c, (V, F, old), pipeseam.solve_seam(V, F, method=method))
        return cache[key]

    return get


@pytest.mark.parametrize("kind", ["cylinder", "torus"])
def test_hole_on_the_seam_splits_it(holed, kind):
    p, plain, c, (V, F, _), s = holed(kind, "on")
    assert s.method == "continuous" and len(s.polylines) == 2 and len(s.path) == 2
    V3, F3, topo3 = validate_mesh(*s.mesh, max_loops=None)
    assert np.array_equal(V3[: len(V)], V)  # the input's vertices keep their indices
    assert len(topo3.loops) == 3 and np.isclose(area(V3, F3), area(V, F), rtol=1e-12)
    tol = 1e-9 * np.ptp(V, axis=0).max()
    ends, hole = s.loops[:2], s.loops[2]
    assert len(s.loops) == 3 and s.start in ends[0]
    for path, pts in zip(s.path, s.polylines, strict=True):
        assert np.array_equal(pts, V3[path]) and topo3.boundary_vertex_mask[path[[0, -1]]].all()
        assert p.theta_spread(pts) <= 2.0
    (a0, a1), (b0, b1) = s.polylines[0][[0, -1]], s.polylines[1][[0, -1]]
    assert np.allclose(a0, V[s.start])
    assert on_closed_loop(np.array([a1, b0]), V, hole).max() <= tol  # in and out of the hole
    assert on_closed_loop(b1[None], V, ends[1])[0] <= tol
    # unchanged away from the hole (2 hole radii): 95 % of the points within 2 % of an edge
    # length of the plain seam, all within 10 % (a seam point snapped to another corner)
    h = MeshTopology(V, F).mean_edge_length
    pts = np.concatenate(s.polylines)
    d = dist_to_polyline(pts[np.linalg.norm(pts - c, axis=1) > 0.6], plain.polylines[0])
    assert np.percentile(d, 95) <= 0.02 * h and d.max() <= 0.1 * h


@pytest.mark.parametrize("kind", ["cylinder", "torus"])
def test_hole_away_from_the_seam(holed, kind):
    p, plain, _, (V, F, _), s = holed(kind, "far")
    assert s.method == "continuous" and len(s.polylines) == 1
    h = MeshTopology(V, F).mean_edge_length
    assert dist_to_polyline(s.polylines[0], plain.polylines[0]).max() <= 0.02 * h
    assert p.theta_spread(s.polylines[0]) <= 2.0
    assert s.axis.shape == V.shape


@pytest.mark.parametrize("method", ["edge", "edge-paper", "dijkstra"])
def test_edge_methods_split_on_the_input_mesh(holed, method):
    _, _, _, (V, F, _), s = holed("cylinder", "on", method)
    assert s.method == method and len(s.polylines) >= 1
    assert np.array_equal(s.mesh[0], V) and np.array_equal(s.mesh[1], F)
    topo = MeshTopology(V, F)
    edges = {tuple(e) for e in topo.edges.tolist()}
    for path in s.path:
        assert topo.boundary_vertex_mask[path[[0, -1]]].all()
        assert all((min(a, b), max(a, b)) in edges for a, b in zip(path[:-1], path[1:], strict=True))


def test_thirty_holes(pipe_cache):
    p = pipe_cache("cylinder", 48, "jitter", 1)
    s_, t_ = np.meshgrid(np.linspace(0.7, 3.3, 6), np.arange(5) * (2 * np.pi / 5))
    t_ = t_ + 0.6 * np.arange(6)[None]  # stagger the rows
    V, F, _ = cut_holes(p.vertices, p.faces, p.point(s_.ravel(), t_.ravel()), 0.15)
    assert len(MeshTopology(V, F).loops) == 32
    t0 = time.perf_counter()
    s = pipeseam.solve_seam(V, F)
    dt = time.perf_counter() - t0
    assert dt < 5.0, dt
    V3, _, topo3 = validate_mesh(*s.mesh, max_loops=None)
    assert len(topo3.loops) == 32 and len(s.loops) == 32
    for path, pts in zip(s.path, s.polylines, strict=True):
        assert topo3.boundary_vertex_mask[path[[0, -1]]].all()
        assert p.theta_spread(pts) <= 2.0


def _end_loops(p, V, old, topo):
    """Indices of the loops at s = s0 and s = s1 of an analytic pipe."""
    s = p.s[old]
    return tuple(sorted(int(np.argmin([abs(s[lp] - e).max() for lp in topo.loops])) for e in p.s_range))


@pytest.mark.parametrize("radius", [0.3, 1.1])
def test_choose_end_loops(pipe_cache, radius):
    p = pipe_cache("cylinder", 48, "jitter", 1)
    centres = p.point(np.array([1.5, 2.5]), np.array([0.0, 2.0]))
    V, F, old = cut_holes(p.vertices, p.faces, centres if radius < 1 else centres[:1], radius)
    topo = MeshTopology(V, F)
    per = [np.linalg.norm(V[np.roll(lp, -1)] - V[lp], axis=1).sum() for lp in topo.loops]
    if radius > 1:  # the hole's loop is longer than the end circles
        assert max(per) > 1.05 * 2 * np.pi
    assert choose_end_loops(topo, topo.loops) == _end_loops(p, V, old, topo)


def test_fill_continues_the_surface(pipe_cache):
    p = pipe_cache("cylinder", 48, "jitter", 1)
    V, F, _ = cut_holes(p.vertices, p.faces, p.point(2.0, 1.0), 0.3)
    topo = MeshTopology(V, F)
    i, j = choose_end_loops(topo, topo.loops)
    hole = [lp for k, lp in enumerate(topo.loops) if k not in (i, j)]
    V2, F2, ff, fv = fill_holes(V, F, [hole[0][::-1]])  # either direction of the loop
    _, _, t2 = validate_mesh(V2, F2)  # a 2-loop annulus: manifold, consistently oriented
    assert np.array_equal(V2[: len(V)], V) and np.array_equal(F2[: len(F)], F)
    assert fv.sum() == len(V2) - len(V) > 0 and ff.sum() == len(F2) - len(F)
    assert np.degrees(_min_angles(V2[F2[ff]]).min()) > 5.0
    assert np.abs(np.hypot(V2[fv, 0], V2[fv, 1]) - 1.0).max() < 0.05  # radius r = 1
    with pytest.raises(MeshError, match="not a boundary loop"):
        fill_holes(V, F, [np.arange(5)])


def test_bad_input(holed):
    _, _, _, (V, F, _), s = holed("cylinder", "on")
    hole = s.loops[2]
    with pytest.raises(MeshError, match=f"start vertex {int(hole[0])} is on an inner loop"):
        pipeseam.solve_seam(V, F, start=int(hole[0]))
    with pytest.raises(MeshError, match="found 3 boundary loops"):
        pipeseam.solve_seam(V, F, holes=False)
    # a start on the other end loop is fine
    other = s.loops[1]
    s2 = pipeseam.solve_seam(V, F, start=int(other[0]))
    assert s2.start == int(other[0]) and np.allclose(s2.polylines[0][0], V[other[0]])


def test_two_loop_faces_unchanged(pipe_cache):
    p = pipe_cache("cylinder", 48, "jitter", 1)
    a = pipeseam.solve_seam(p.vertices, p.faces)
    b = pipeseam.solve_seam(p.vertices, p.faces, holes=False)
    assert len(a.polylines) == 1 and np.array_equal(a.polylines[0], b.polylines[0])
