"""Faces with inner loops (paper 3.4): choose the pipe's ends, fill the holes, cut the seam.

A face with N > 2 boundary loops is a pipe face with N - 2 holes (branch or bolt holes).
:func:`choose_end_loops` decides which two loops are the pipe's ends, :func:`fill_holes`
closes the others with patches that continue the surface smoothly (a bi-Laplacian fill,
approximately G1), the 2-loop face is solved, and :func:`solve_with_holes` removes the
fill again: where the seam crossed a hole it is split into portions, each of which
starts and ends on a loop.

Everything is numpy/scipy; Python loops run over holes or along the seam only.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from scipy.sparse.linalg import spsolve
from scipy.spatial import Delaunay

from pipeseam.errors import MeshError, SeamError
from pipeseam.mesh_topology import MeshTopology, validate_mesh

__all__ = ["choose_end_loops", "fill_holes", "loop_perimeters", "solve_with_holes"]

_SQRT3_2 = np.sqrt(3.0) / 2.0


def loop_perimeters(V: np.ndarray, loops: Sequence[np.ndarray]) -> np.ndarray:
    """(N,) float: length of each closed loop (vertex cycles into ``V`` (n, 3))."""
    return np.array([np.linalg.norm(V[np.roll(lp, -1)] - V[lp], axis=1).sum() for lp in loops])


def choose_end_loops(topo: MeshTopology, loops: Sequence[np.ndarray], rel_tol: float = 0.2) -> tuple[int, int]:
    """Which two loops are the pipe's ends (the others are holes).

    Rule (scale-free): the ends are the two loops with the largest perimeter. Loops whose
    perimeter is within ``rel_tol`` (relative) of the second largest are near-ties: among
    all pairs of those candidates, the pair farthest apart along the surface (shortest
    edge path between any vertex of one and any vertex of the other) wins. So a hole
    about as large as the pipe's section (or larger) does not displace an end: the ends
    are far apart along the pipe, a hole lies between them.

    Parameters
    ----------
    topo : MeshTopology of the face
    loops : sequence of (k,) int, the face's boundary loops (at least 2)
    rel_tol : float, relative perimeter difference counted as a near-tie

    Returns
    -------
    (i, j) : indices into ``loops`` with ``i < j``
    """
    if len(loops) < 2:
        raise MeshError(f"a pipe face needs at least 2 boundary loops, got {len(loops)}")
    per = loop_perimeters(topo.V, loops)
    second = np.sort(per)[-2]
    cand = np.flatnonzero(per >= (1.0 - rel_tol) * second)
    if len(cand) == 2:
        return int(cand[0]), int(cand[1])
    n = topo.n_vertices
    i, j = topo.edges.T
    G = sp.csr_matrix((np.maximum(topo.edge_lengths, 1e-300), (i, j)), shape=(n, n))
    dist = np.empty((len(cand), len(cand)))
    for a, k in enumerate(cand):
        d = dijkstra(G, directed=False, indices=loops[k], min_only=True)
        dist[a] = [d[loops[m]].min() for m in cand]
    np.fill_diagonal(dist, -np.inf)
    a, b = np.unravel_index(np.argmax(dist), dist.shape)
    return tuple(sorted((int(cand[a]), int(cand[b]))))  # type: ignore[return-value]


# ----------------------------------------------------------------------------- filling
def _disk(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangulation of the unit disc with ``angles`` (k,) as its boundary points.

    Interior points lie on concentric rings spaced like near-equilateral triangles, plus
    the centre. All boundary points lie on the circle, so no Delaunay triangle has three
    boundary corners (its circumcircle would be the unit circle, which holds the centre).

    Returns
    -------
    P : (k + m, 2) float, the boundary points first
    T : (t, 3) int, counter-clockwise triangles
    """
    k = len(angles)
    ds = 2.0 * np.pi / k
    pts = [np.c_[np.cos(angles), np.sin(angles)]]
    r, ring = 1.0 - _SQRT3_2 * ds, 0
    while r >= 0.5 * ds:
        m = max(3, int(round(2.0 * np.pi * r / ds)))
        a = (np.arange(m) + 0.5 * (ring % 2 == 0)) * (2.0 * np.pi / m)
        pts.append(r * np.c_[np.cos(a), np.sin(a)])
        r, ring = r - _SQRT3_2 * ds, ring + 1
    pts.append(np.zeros((1, 2)))
    P = np.concatenate(pts)
    T = Delaunay(P).simplices.astype(np.int64)
    e1, e2 = P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]]
    cw = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    T[cw] = T[cw][:, ::-1]
    return P, T


def _umbrella(n: int, F: np.ndarray) -> sp.csr_matrix:
    """(n, n) uniform (umbrella) Laplacian ``I - D^-1 A`` of a triangulation."""
    he = np.stack([F, np.roll(F, -1, axis=1)], axis=-1).reshape(-1, 2)
    A = sp.coo_matrix((np.ones(2 * len(he)), (np.r_[he[:, 0], he[:, 1]], np.r_[he[:, 1], he[:, 0]])), shape=(n, n))
    A = A.tocsr()
    A.data[:] = 1.0
    deg = np.asarray(A.sum(axis=1)).ravel()
    return (sp.identity(n, format="csr") - sp.diags(1.0 / deg) @ A).tocsr()


def _fair(V2: np.ndarray, F2: np.ndarray, n: int) -> None:
    """Place the vertices ``n:`` of (V2, F2) in place by solving ``L^2 x = 0`` (uniform L), others fixed."""
    M = _umbrella(len(V2), F2)
    M = (M @ M).tocsr()[n:]
    V2[n:] = np.atleast_2d(spsolve(M[:, n:].tocsc(), -(M[:, :n] @ V2[:n]))).reshape(-1, 3)


def _min_angles(P: np.ndarray) -> np.ndarray:
    """(k,) smallest corner angle (radians) of triangles ``P`` (k, 3, 3)."""
    out = np.full(len(P), np.pi)
    for q in range(3):
        a, b = P[:, (q + 1) % 3] - P[:, q], P[:, (q + 2) % 3] - P[:, q]
        c = (a * b).sum(1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300)
        out = np.minimum(out, np.arccos(np.clip(c, -1.0, 1.0)))
    return out


def _flip_fill(V: np.ndarray, F: np.ndarray, fill: np.ndarray, passes: int = 10) -> int:
    """Flip edges between two fill triangles where that raises the pair's smallest angle.

    Vectorised passes: every triangle takes its most improving edge, and an edge is flipped
    when it is the choice of both its triangles. Flips never make an edge that exists
    already and never fold the pair over. ``F`` is changed in place; returns the flip count.
    """
    total = 0
    n = len(V)
    sub = np.flatnonzero(fill)  # the passes work on the fill's triangles alone
    G = F[sub]
    # edges of the other triangles between fill vertices: a flip must not make one again
    rest = F[~fill]
    he = np.sort(np.stack([rest, np.roll(rest, -1, axis=1)], axis=-1).reshape(-1, 2), axis=1)
    inside = np.zeros(n, bool)
    inside[G.ravel()] = True
    he = he[inside[he].all(1)]
    rest_keys = he[:, 0] * n + he[:, 1]
    for _ in range(passes):
        topo = MeshTopology(V, G)
        ef = topo.edge_faces
        e = np.flatnonzero((ef >= 0).all(1))
        if not len(e):
            break
        f1, f2 = ef[e, 0], ef[e, 1]
        k = np.argmax(topo.face_edges[f1] == e[:, None], axis=1)
        a, b, c = (G[f1, (k + q) % 3] for q in range(3))
        d = G[f2].sum(1) - a - b
        old = np.stack([G[f1], G[f2]], axis=1)
        new = np.stack([np.c_[c, a, d], np.c_[d, b, c]], axis=1)
        gain = _min_angles(V[new.reshape(-1, 3)]).reshape(-1, 2).min(1) - _min_angles(
            V[old.reshape(-1, 3)]
        ).reshape(-1, 2).min(1)
        nrm = np.cross(V[new[:, :, 1]] - V[new[:, :, 0]], V[new[:, :, 2]] - V[new[:, :, 0]])
        ref = topo.face_normals_unnormalized[f1] + topo.face_normals_unnormalized[f2]
        fold = ((nrm * ref[:, None]).sum(2) <= 0).any(1) | ((nrm[:, 0] * nrm[:, 1]).sum(1) <= 0)
        ekeys = np.r_[topo.edges[:, 0] * n + topo.edges[:, 1], rest_keys]
        nkey = np.minimum(c, d) * n + np.maximum(c, d)
        ok = (gain > 1e-3) & ~fold & ~np.isin(nkey, ekeys)
        if not ok.any():
            break
        cand = np.flatnonzero(ok)[np.argsort(-gain[ok], kind="stable")]
        tri = np.r_[f1[cand], f2[cand]]
        _, first = np.unique(tri, return_index=True)
        won = np.zeros(len(tri), bool)
        won[first] = True
        pick = cand[won[: len(cand)] & won[len(cand) :]]
        pick = pick[np.unique(nkey[pick], return_index=True)[1]]
        G[f1[pick]], G[f2[pick]] = new[pick, 0], new[pick, 1]
        total += len(pick)
    F[sub] = G
    return total


def _oriented(F: np.ndarray, n: int, loops: Sequence[np.ndarray]) -> list[np.ndarray]:
    """The loops as boundary cycles following the triangles' orientation; MeshError if not boundary."""
    he = np.stack([F, np.roll(F, -1, axis=1)], axis=-1).reshape(-1, 2)
    keys = np.sort(he[:, 0] * n + he[:, 1])

    def has(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        k = a * n + b
        pos = np.minimum(np.searchsorted(keys, k), len(keys) - 1)
        return keys[pos] == k

    out = []
    for q, lp in enumerate(loops):
        lp = np.asarray(lp, dtype=np.int64)
        nxt = np.roll(lp, -1)
        fwd, bwd = has(lp, nxt), has(nxt, lp)
        if len(lp) < 3 or len(np.unique(lp)) != len(lp) or not np.all(fwd ^ bwd) or not (fwd.all() or bwd.all()):
            raise MeshError(f"loop {q} to fill ({len(lp)} vertices, first {lp[:3].tolist()}) is not a boundary loop")
        out.append(lp if fwd.all() else lp[::-1].copy())
    return out


def fill_holes(
    V: np.ndarray, F: np.ndarray, loops_to_fill: Sequence[np.ndarray], rounds: int = 3
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Close boundary loops with patches that continue the surface smoothly (~G1).

    Each loop is mapped to the unit circle by arc length and the disc is triangulated
    with interior points spaced like the loop's edges (:func:`_disk`); the new vertices'
    positions then solve the bi-Laplacian ``L^2 x = 0`` (uniform Laplacian ``L`` of the
    filled mesh) with every other vertex fixed. ``L^2`` at a new vertex reaches the
    loop and the first ring of triangles outside it, so the fill meets the surface with
    a matching tangent plane; non-planar (saddle) loops are fine. Then, for ``rounds``
    rounds, fill edges are flipped where that raises the smallest angle (the disc's
    connectivity need not suit an irregular loop) and the solve is repeated. Fill
    triangles are oriented like the triangles around them.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int, a manifold, consistently oriented triangulation
    loops_to_fill : sequence of (k,) int, boundary loops of (V, F), either direction
    rounds : int, flip-and-solve rounds

    Returns
    -------
    V2 : (n + p, 3) float, ``V`` followed by the fill's interior vertices
    F2 : (m + q, 3) int64, ``F`` followed by the fill triangles
    fill_faces_mask : (m + q,) bool, True for fill triangles
    fill_vertex_mask : (n + p,) bool, True for the fill's interior vertices

    Raises
    ------
    MeshError
        A loop is not a boundary loop of the mesh.
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    n = len(V)
    loops = _oriented(F, n, loops_to_fill)
    newP, newT, nxt = [], [], n
    for lp in loops:
        seg = np.linalg.norm(V[np.roll(lp, -1)] - V[lp], axis=1)
        ang = 2.0 * np.pi * np.r_[0.0, np.cumsum(seg)[:-1]] / seg.sum()
        P, T = _disk(ang)
        k = len(lp)
        ids = np.r_[lp, nxt + np.arange(len(P) - k)]
        newP.append(np.zeros((len(P) - k, 3)))  # placed by the solve below
        newT.append(ids[T][:, ::-1])  # reversed: loop edges run against the outer triangles
        nxt += len(P) - k
    if not loops:
        return V.copy(), F.copy(), np.zeros(len(F), bool), np.zeros(n, bool)
    V2 = np.concatenate([V, *newP])
    F2 = np.concatenate([F, *newT])
    fill_f = np.r_[np.zeros(len(F), bool), np.ones(len(F2) - len(F), bool)]
    _fair(V2, F2, n)
    for _ in range(rounds):
        if not _flip_fill(V2, F2, fill_f):
            break
        _fair(V2, F2, n)
    N = len(V2)
    fill_v = np.r_[np.zeros(n, bool), np.ones(N - n, bool)]
    return V2, F2, fill_f, fill_v


# ----------------------------------------------------------------------------- cutting the seam
def _sorted_keys(T: np.ndarray, n: int) -> np.ndarray:
    s = np.sort(T, axis=1)
    return (s[:, 0] * n + s[:, 1]) * n + s[:, 2]


def _fill_after_split(Vf: np.ndarray, Ff: np.ndarray, fill_f: np.ndarray, V2: np.ndarray, F2: np.ndarray) -> np.ndarray:
    """(m2,) bool: which triangles of the adjusted mesh (V2, F2) lie in a fill triangle of (Vf, Ff).

    Unchanged triangles are matched by their corners; a triangle split by the seam has at
    least one corner of its parent (vertices ``< len(Vf)``), and its centroid lies inside
    the parent, which is found among the triangles at that corner by barycentric coordinates.
    """
    nf = len(Vf)
    N = max(len(V2), nf)
    kf = _sorted_keys(Ff, N)
    order = np.argsort(kf)
    k2 = _sorted_keys(F2, N)
    pos = np.minimum(np.searchsorted(kf[order], k2), len(kf) - 1)
    match = (kf[order][pos] == k2) & (F2 < nf).all(1)
    parent = np.where(match, order[pos], -1)
    rest = np.flatnonzero(~match)
    if len(rest):
        T = F2[rest]
        corner = np.where(T < nf, T, np.iinfo(np.int64).max).min(1)
        if (corner >= nf).any():
            raise SeamError("a triangle of the adjusted mesh has no corner of the filled mesh")
        vf = MeshTopology(Vf, Ff).vertex_faces
        cnt = np.diff(vf.indptr)[corner]
        sub = np.repeat(np.arange(len(rest)), cnt)
        first = np.repeat(vf.indptr[corner], cnt)
        offs = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        cand = vf.indices[first + offs]
        P = V2[T].mean(1)[sub]
        A, B, C = (Vf[Ff[cand, q]] for q in range(3))
        e0, e1, d = B - A, C - A, P - A
        d00, d01, d11 = (e0 * e0).sum(1), (e0 * e1).sum(1), (e1 * e1).sum(1)
        d20, d21 = (d * e0).sum(1), (d * e1).sum(1)
        den = np.maximum(d00 * d11 - d01**2, 1e-300)
        b1 = (d11 * d20 - d01 * d21) / den
        b2 = (d00 * d21 - d01 * d20) / den
        minbary = np.minimum(np.minimum(b1, b2), 1.0 - b1 - b2)
        nrm = np.cross(e0, e1)
        off = np.abs((d * nrm).sum(1)) / np.maximum(np.linalg.norm(nrm, axis=1), 1e-300)
        inside = minbary >= -1e-6  # the parent: centroid inside it, nearest to its plane
        best = np.lexsort((np.where(inside, off, -minbary), ~inside, sub))
        head = np.r_[True, sub[best][1:] != sub[best][:-1]]
        parent[rest] = cand[best[head]]
    return fill_f[parent]


def _portions(V2: np.ndarray, F2: np.ndarray, fill2: np.ndarray, path: np.ndarray) -> list[np.ndarray]:
    """Runs of the path's segments that border at least one triangle outside the fill."""
    topo = MeshTopology(V2, F2)
    n = len(V2)
    ekey = topo.edges[:, 0] * n + topo.edges[:, 1]
    a, b = path[:-1], path[1:]
    skey = np.minimum(a, b) * n + np.maximum(a, b)
    pos = np.minimum(np.searchsorted(ekey, skey), len(ekey) - 1)
    if not np.all(ekey[pos] == skey):
        raise SeamError("the seam path does not run along mesh edges")
    ef = topo.edge_faces[pos]
    inside = np.where(ef >= 0, fill2[np.maximum(ef, 0)], True).all(1)
    out = np.r_[False, ~inside, False].astype(np.int8)
    starts = np.flatnonzero(np.diff(out) == 1)
    ends = np.flatnonzero(np.diff(out) == -1)
    return [path[s : e + 1] for s, e in zip(starts, ends, strict=True)]


def solve_with_holes(
    solver: Callable, V: np.ndarray, F: np.ndarray, topo: MeshTopology, method: str, start: int | None,
    end_loops: tuple[int, int] | None = None, **kw
):
    """Seam of a face with more than 2 loops: fill the holes, solve, remove the fill.

    Parameters
    ----------
    solver : :func:`pipeseam.seam.solve_seam` (called on the filled 2-loop face)
    V : (n, 3) float, F : (m, 3) int64, topo : the validated face and its topology
    method, start, kw : as for ``solve_seam``; ``start`` must lie on an end loop
    end_loops : (int, int), optional, a vertex on each end loop (default: :func:`choose_end_loops`)

    Returns
    -------
    Seam
        ``polylines``/``path``: the portions outside the fill, each starting and ending on a
        loop; ``mesh``: the (adjusted) triangulation without the fill, the input's vertices
        first with their indices; ``loops``: the two end loops (``loops[0]`` holds
        ``start``), then the holes; ``axis``: (n, 3) for the input's vertices.

    Raises
    ------
    MeshError
        ``start`` is not on a loop, or is on a hole's loop; the holes cannot be filled;
        ``end_loops`` are not two vertices on two different loops.
    """
    loops = list(topo.loops)
    if end_loops is None:
        i, j = choose_end_loops(topo, loops)
    else:
        on = [[q for q, lp in enumerate(loops) if np.any(lp == int(v))] for v in end_loops]
        if not all(on) or on[0][0] == on[1][0]:
            raise MeshError(f"end_loops {tuple(end_loops)} must be a vertex on each of two "
                            "different boundary loops")
        i, j = sorted((on[0][0], on[1][0]))
    holes = [lp for q, lp in enumerate(loops) if q not in (i, j)]
    if start is not None:
        start = int(start)
        where = [q for q, lp in enumerate(loops) if np.any(lp == start)]
        if not where:
            raise MeshError(f"start vertex {start} is not on a boundary loop of the face")
        if where[0] not in (i, j):
            raise MeshError(
                f"start vertex {start} is on an inner loop (a hole with {len(loops[where[0]])} vertices), "
                f"not on one of the pipe's two end loops (the loops holding vertices {int(loops[i][0])} "
                f"and {int(loops[j][0])}); start the seam on an end loop"
            )
    Vf, Ff, fill_f, _ = fill_holes(V, F, holes)
    try:
        validate_mesh(Vf, Ff)
    except MeshError as exc:
        raise MeshError(f"filling the face's {len(holes)} inner loops did not give an annulus: {exc}") from None
    if kw.get("derivatives") is not None:  # the fill's vertices have none
        pad = np.full((len(Vf) - len(V), 3), np.nan)
        kw["derivatives"] = tuple(np.vstack([np.asarray(d, dtype=float), pad])
                                  for d in kw["derivatives"])
    seam = solver(Vf, Ff, method, start, holes=False, **kw)
    V2, F2 = seam.mesh
    same = len(F2) == len(Ff) and np.array_equal(F2, Ff)
    fill2 = fill_f if same else _fill_after_split(Vf, Ff, fill_f, V2, F2)
    portions = _portions(V2, F2, fill2, seam.path[0])
    keep = ~fill2
    used = np.zeros(len(V2), bool)
    used[F2[keep].ravel()] = True
    remap = np.cumsum(used) - 1
    V3, F3 = V2[used], remap[F2[keep]]
    paths = [remap[p] for p in portions]
    return dataclasses.replace(
        seam,
        polylines=[V3[p] for p in paths],
        axis=None if seam.axis is None else seam.axis[: len(V)],
        mesh=(V3, F3),
        path=paths,
        loops=list(seam.loops) + holes,
    )
