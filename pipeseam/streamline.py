"""Continuous seams: a streamline of the axis field taken as a level curve (paper 7.2).

Tracing the axis field face by face accumulates error along the pipe. Instead, one global
sparse solve gives a *circumferential function* ``theta`` (multi-valued: it grows by 2 pi
once around the pipe) whose gradient is as orthogonal to the axis field as possible:

    minimise  sum_t A_t ( K (u_t . grad theta)^2 + (c_t . grad theta)^2 )

with ``u_t`` the face's axis direction, ``c_t = n_t x u_t`` and ``K`` large. For an exact
field the minimiser's level curves are exactly the field's streamlines (they can only
reparametrise the circumferential angle), and errors average out over the face instead of
accumulating along a trace. The 2 pi period is carried by a dual cut (a strip of triangles
from one loop to the other): corners across it are offset by 2 pi inside each triangle.

The seam is then the level curve ``theta = theta(start)`` from the start vertex, traced
exactly through the piecewise-linear function (bounded by the number of triangles), after
snapping vertex values that lie within a fraction of an edge of the level onto it, so the
later insertion never makes slivers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from scipy.sparse.linalg import splu

from pipeseam.errors import SeamError
from pipeseam.mesh_topology import MeshTopology

__all__ = ["CircumferentialFunction", "circumferential_function", "LevelPath", "trace_level_curve"]

TWO_PI = 2 * np.pi


@dataclass
class CircumferentialFunction:
    """Solution of the global circumferential problem.

    Attributes
    ----------
    theta : (n,) float, vertex values (one branch; the period is in ``jumps``)
    jumps : (m, 3) float, per-corner offsets (multiples of 2 pi) that make each triangle's
        values continuous across the dual cut
    grad_norm : (n,) float, ``|grad theta|`` averaged at the vertices (1 / length units)
    """

    theta: np.ndarray
    jumps: np.ndarray
    grad_norm: np.ndarray

    def offset_from(self, level: float) -> np.ndarray:
        """(n,) signed distance (model units, first order) of each vertex from the level curve."""
        return wrap(self.theta - level) / np.maximum(self.grad_norm, 1e-300)


def wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % TWO_PI - np.pi


def _basis_gradients(topo: MeshTopology) -> tuple[np.ndarray, np.ndarray]:
    """(m, 3, 3) gradients of the three hat functions per triangle, and (m,) areas."""
    V, F = topo.V, topo.F
    nrm = topo.face_normals_unnormalized
    dbl = (nrm**2).sum(1)  # (2A)^2
    G = np.empty((len(F), 3, 3))
    for k in range(3):
        opp = V[F[:, (k + 2) % 3]] - V[F[:, (k + 1) % 3]]
        G[:, k] = np.cross(nrm, opp) / dbl[:, None]
    return G, topo.face_areas


def _dual_cut(topo: MeshTopology, loops: list[np.ndarray], start: int) -> np.ndarray:
    """(m, 3) side flags eta in {-1, 0, 1}: a strip of faces from loops[0] to loops[1].

    The strip starts at the loop-A face farthest along the loop from ``start``, so the cut
    stays away from the seam.
    """
    F = topo.F
    ef = topo.edge_faces
    fe = topo.face_edges
    bnd = topo.boundary_edge_mask
    n = topo.n_vertices
    in_a = np.zeros(n, bool)
    in_a[loops[0]] = True
    in_b = np.zeros(n, bool)
    in_b[loops[1]] = True
    e_vert = topo.edges
    bnd_a = bnd & in_a[e_vert[:, 0]] & in_a[e_vert[:, 1]]
    bnd_b = bnd & in_b[e_vert[:, 0]] & in_b[e_vert[:, 1]]
    lp = loops[0]
    k0 = int(np.flatnonzero(lp == start)[0]) if np.any(lp == start) else 0
    far = lp[(k0 + len(lp) // 2) % len(lp)]
    cand = np.flatnonzero(bnd_a & ((e_vert[:, 0] == far) | (e_vert[:, 1] == far)))
    if len(cand) == 0:
        cand = np.flatnonzero(bnd_a)
    e0 = int(cand[0])
    f0 = int(ef[e0, 0])
    inner = np.flatnonzero(~bnd)
    m = len(F)
    D = sp.csr_matrix((np.ones(len(inner)), (ef[inner, 0], ef[inner, 1])), shape=(m, m))
    dist, pred = dijkstra(D, directed=False, indices=f0, unweighted=True, return_predecessors=True)
    tgt_faces = ef[bnd_b, 0]
    if len(tgt_faces) == 0 or not np.isfinite(dist[tgt_faces]).any():
        raise SeamError("the two loops are not connected through the triangles")
    ft = int(tgt_faces[np.argmin(dist[tgt_faces])])
    strip = [ft]
    while pred[strip[-1]] >= 0:
        strip.append(int(pred[strip[-1]]))
    strip = strip[::-1]
    eta = np.zeros((m, 3))
    side = np.flatnonzero(fe[f0] == e0)[0]
    eta[f0, side] = -1.0
    for a, b in zip(strip[:-1], strip[1:], strict=False):
        shared = np.intersect1d(fe[a], fe[b])[0]
        eta[a, np.flatnonzero(fe[a] == shared)[0]] += 1.0
        eta[b, np.flatnonzero(fe[b] == shared)[0]] -= 1.0
    eb = np.flatnonzero(bnd_b[fe[ft]])
    eta[ft, eb[0]] += 1.0
    return eta


def circumferential_function(
    topo: MeshTopology,
    axis: np.ndarray,
    loops: list[np.ndarray],
    start: int,
    anisotropy: float = 100.0,
    reweight: int = 1,
) -> CircumferentialFunction:
    """Solve for the circumferential function of a 2-loop face (see the module docstring).

    Parameters
    ----------
    topo : MeshTopology
    axis : (n, 3) float, axis directions oriented from loops[0] to loops[1]
    loops : [loop A, loop B]
    start : int, the vertex where ``theta = 0`` (the seam's start)
    anisotropy : float, ``K``: weight of the along-axis derivative against the circumferential one
    reweight : int, fixed-point updates of the circumferential weight (each one more solve)
    """
    F = topo.F
    n = topo.n_vertices
    fn = topo.face_normals
    u = axis[F].sum(1)
    u -= (u * fn).sum(1, keepdims=True) * fn
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    c = np.cross(fn, u)
    G, A = _basis_gradients(topo)
    gu = np.einsum("mkd,md->mk", G, u)
    gc = np.einsum("mkd,md->mk", G, c)
    Suu = A[:, None, None] * gu[:, :, None] * gu[:, None, :]
    Scc = A[:, None, None] * gc[:, :, None] * gc[:, None, :]
    rows = np.repeat(F, 3, axis=1).ravel()
    cols = np.tile(F, (1, 3)).ravel()

    def assemble(S: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix((S.ravel(), (rows, cols)), shape=(n, n))

    # axial coordinate sigma (0 on loop A, 1 on loop B); |grad sigma| ~ C(s) / h_s
    fixed = np.zeros(n, bool)
    fixed[loops[0]] = True
    fixed[loops[1]] = True
    sigma = np.zeros(n)
    sigma[loops[1]] = 1.0
    Ls = assemble(anisotropy * Scc + Suu)
    free = np.flatnonzero(~fixed)
    sigma[free] = _solve_spd(Ls[free][:, free].tocsc(), -(Ls[free] @ sigma))
    gs = np.linalg.norm(np.einsum("mkd,mk->md", G, sigma[F]), axis=1)
    eta = _dual_cut(topo, loops, start)
    J = np.stack([np.zeros(len(F)), eta[:, 0], eta[:, 0] + eta[:, 1]], axis=1) * TWO_PI
    keep = np.ones(n, bool)
    keep[start] = False
    idx = np.flatnonzero(keep)
    theta = np.zeros(n)
    # weight w of the circumferential term: the exact streamline function g(theta_true) is a
    # minimiser when w h_s g' / h_theta depends on s only, i.e. w = C(s) / (h_s |grad g|);
    # a fixed-point iteration on |grad theta| reaches it
    w = gs / np.mean(gs)
    for it in range(1 + reweight):
        S = anisotropy * Suu + w[:, None, None] * Scc
        L = assemble(S)
        b = -np.bincount(F.ravel(), weights=np.einsum("mij,mj->mi", S, J).ravel(), minlength=n)
        theta[idx] = _solve_spd(L[idx][:, idx].tocsc(), b[idx])
        if it < reweight:
            gt = np.linalg.norm(np.einsum("mkd,mk->md", G, theta[F] + J), axis=1)
            w = gs / np.maximum(gt, 1e-300)
            w /= np.mean(w)
    # |grad theta| per face (with the jumps), averaged at the vertices
    loc = theta[F] + J
    g = np.einsum("mkd,mk->md", G, loc)
    gn = np.linalg.norm(g, axis=1)
    acc = np.bincount(F.ravel(), weights=np.repeat(gn * A, 3), minlength=n)
    wsum = np.bincount(F.ravel(), weights=np.repeat(A, 3), minlength=n)
    return CircumferentialFunction(theta=theta, jumps=J, grad_norm=acc / np.maximum(wsum, 1e-300))


def _solve_spd(A: sp.csc_matrix, b: np.ndarray) -> np.ndarray:
    """Solve a sparse symmetric positive definite system (SuperLU in symmetric mode)."""
    lu = splu(A, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
    return lu.solve(b)


@dataclass
class LevelPath:
    """A level curve traced through the mesh.

    Attributes
    ----------
    points : (k, 3) float
    nodes : (k,) int, ``v`` for a mesh vertex, ``n + e`` for a point on edge e
    t : (k,) float, position on the edge (``edges[e, 0] -> edges[e, 1]``), 0 for vertices
    faces : (k - 1,) int, the triangle holding each segment
    values : (n,) float, the snapped vertex values relative to the level
    """

    points: np.ndarray
    nodes: np.ndarray
    t: np.ndarray
    faces: np.ndarray
    values: np.ndarray


def trace_level_curve(
    topo: MeshTopology,
    values: np.ndarray,
    start: int,
    target_loop: np.ndarray,
    snap: float = 0.05,
) -> LevelPath:
    """Trace the zero level of a piecewise-linear function from ``start`` to ``target_loop``.

    Parameters
    ----------
    values : (n,) float, wrapped function values relative to the level (``|values| < pi``)
    start : int, a vertex with value 0 (the start of the seam)
    snap : float, crossings closer than this fraction of an edge to a vertex move onto it

    Raises
    ------
    SeamError
        The level curve from ``start`` does not reach ``target_loop``.
    """
    n = topo.n_vertices
    F = topo.F
    E = topo.edges
    w = values.astype(float).copy()
    w[start] = 0.0
    near = np.abs(w) < np.pi / 2
    for _ in range(4):
        a, b = w[E[:, 0]], w[E[:, 1]]
        cross = (a * b < 0) & near[E[:, 0]] & near[E[:, 1]]
        t = np.where(cross, a / np.where(cross, a - b, 1.0), 0.5)
        lo = cross & (t < snap)
        hi = cross & (t > 1 - snap)
        if not (lo.any() or hi.any()):
            break
        w[E[lo, 0]] = 0.0
        w[E[hi, 1]] = 0.0
    a, b = w[E[:, 0]], w[E[:, 1]]
    cross = (a * b < 0) & near[E[:, 0]] & near[E[:, 1]]
    t_edge = np.where(cross, a / np.where(cross, a - b, 1.0), 0.0)
    zero = (w == 0.0) & near
    fe = topo.face_edges
    # level nodes per face: zero corners (ids v) and crossed sides (ids n + e)
    node_ids = np.concatenate([np.where(zero[F], F, -1), np.where(cross[fe], n + fe, -1)], axis=1)
    ok_face = near[F].all(1)
    seg_a, seg_b, seg_f = [], [], []
    cnt = (node_ids >= 0).sum(1) * ok_face
    for k in (2, 3):
        fs = np.flatnonzero(cnt == k)
        if len(fs) == 0:
            continue
        ids = np.sort(node_ids[fs], axis=1)[:, -k:]
        pairs = [(0, 1)] if k == 2 else [(0, 1), (1, 2), (0, 2)]
        for p, q in pairs:
            seg_a.append(ids[:, p])
            seg_b.append(ids[:, q])
            seg_f.append(fs)
    if not seg_a:
        raise SeamError("the level curve of the seam is empty")
    sa, sb, sf = np.concatenate(seg_a), np.concatenate(seg_b), np.concatenate(seg_f)
    pos = np.concatenate([topo.V, (1 - t_edge)[:, None] * topo.V[E[:, 0]] + t_edge[:, None] * topo.V[E[:, 1]]])
    length = np.linalg.norm(pos[sa] - pos[sb], axis=1) + 1e-12 * topo.mean_edge_length
    N = n + len(E)
    G = sp.csr_matrix((length, (sa, sb)), shape=(N, N))
    dist, pred = dijkstra(G, directed=False, indices=start, return_predecessors=True)
    in_b = np.zeros(n, bool)
    in_b[target_loop] = True
    tgt = np.r_[target_loop[zero[target_loop]], n + np.flatnonzero(cross & topo.boundary_edge_mask & in_b[E[:, 0]] & in_b[E[:, 1]])]
    tgt = tgt[np.isfinite(dist[tgt])] if len(tgt) else tgt
    if len(tgt) == 0:
        raise SeamError("the streamline from the start point does not reach the other loop")
    end = int(tgt[np.argmin(dist[tgt])])
    path = [end]
    while pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
    nodes = np.asarray(path[::-1], dtype=np.int64)
    # the face of each segment
    key = np.minimum(sa, sb) * N + np.maximum(sa, sb)
    order = np.argsort(key)
    qa, qb = nodes[:-1], nodes[1:]
    qk = np.minimum(qa, qb) * N + np.maximum(qa, qb)
    faces = sf[order][np.searchsorted(key[order], qk)]
    tt = np.where(nodes >= n, t_edge[np.maximum(nodes - n, 0)], 0.0)
    return LevelPath(points=pos[nodes], nodes=nodes, t=tt, faces=faces, values=w)
