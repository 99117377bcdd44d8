"""Level curves of a piecewise-linear function, traced exactly through the triangles.

The seam of the continuous method is the level curve of the streamline function through
the start vertex (:mod:`pipeseam.streamline`). Vertex values within a sliver's reach of the
level are first moved onto it (so the later insertion makes no thin triangles); then the
level set's segments form a graph whose shortest path from the start to the other loop is
the curve: no step-by-step integration, bounded by the number of triangles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from pipeseam.errors import SeamError
from pipeseam.mesh_topology import MeshTopology
from pipeseam.seam_insertion import sliver_snaps

__all__ = ["LevelPath", "trace_level_curve"]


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


def _changes_sign(w: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m,) bool: triangles whose corner values reach both <= 0 and >= 0."""
    a, b, c = w[F[:, 0]], w[F[:, 1]], w[F[:, 2]]
    return (np.minimum(np.minimum(a, b), c) <= 0.0) & (np.maximum(np.maximum(a, b), c) >= 0.0)


def trace_level_curve(
    topo: MeshTopology,
    values: np.ndarray,
    start: int,
    target_loop: np.ndarray,
    snap: float = 1.5,
    valid: np.ndarray | None = None,
) -> LevelPath:
    """Trace the zero level of a piecewise-linear function from ``start`` to ``target_loop``.

    Parameters
    ----------
    values : (n,) float, function values relative to the level
    valid : (n,) bool, optional, where ``values`` mean something; default ``|values| < pi / 2``
        (for wrapped periodic values: away from the opposite side)
    start : int, a vertex with value 0 (the start of the seam)
    snap : float, degrees: a crossing that would make a triangle with a smaller angle when
        inserted moves onto the nearer corner (see :func:`pipeseam.seam_insertion.sliver_snaps`)

    Raises
    ------
    SeamError
        The level curve from ``start`` does not reach ``target_loop``.
    """
    n = topo.n_vertices
    F = topo.F
    E = topo.edges
    fe = topo.face_edges
    w = np.asarray(values, dtype=float).copy()
    near = (np.abs(w) < np.pi / 2) if valid is None else (valid & np.isfinite(w))
    w[~near] = np.pi
    w[start] = 0.0
    # only triangles whose values change sign (or vanish) can hold the level curve;
    # snapping below only moves values onto 0, so their edges hold every crossing
    cand = _changes_sign(w, F)
    ce_all = np.unique(fe[cand])
    ce_all = ce_all[near[E[ce_all, 0]] & near[E[ce_all, 1]]]
    for _ in range(4):
        a, b = w[E[ce_all, 0]], w[E[ce_all, 1]]
        ce = ce_all[a * b < 0]
        a, b = w[E[ce, 0]], w[E[ce, 1]]
        t = a / (a - b)
        lo, hi = sliver_snaps(topo, n + ce, t, snap)
        if not (lo.any() or hi.any()):
            break
        w[E[ce[lo], 0]] = 0.0
        w[E[ce[hi], 1]] = 0.0
    a, b = w[E[ce_all, 0]], w[E[ce_all, 1]]
    crossing = a * b < 0
    ce = ce_all[crossing]
    cross = np.zeros(len(E), bool)
    cross[ce] = True
    t_edge = np.zeros(len(E))
    t_edge[ce] = a[crossing] / (a[crossing] - b[crossing])
    zero = (w == 0.0) & near
    # level nodes per face: zero corners (ids v) and crossed sides (ids n + e)
    fs_all = np.flatnonzero(_changes_sign(w, F) & near[F[:, 0]] & near[F[:, 1]] & near[F[:, 2]])
    Fc, fec = F[fs_all], fe[fs_all]
    node_ids = np.concatenate([np.where(zero[Fc], Fc, -1), np.where(cross[fec], n + fec, -1)], axis=1)
    seg_a, seg_b, seg_f = [], [], []
    cnt = (node_ids >= 0).sum(1)
    for k in (2, 3):
        sel = np.flatnonzero(cnt == k)
        if len(sel) == 0:
            continue
        ids = np.sort(node_ids[sel], axis=1)[:, -k:]
        pairs = [(0, 1)] if k == 2 else [(0, 1), (1, 2), (0, 2)]
        for p, q in pairs:
            seg_a.append(ids[:, p])
            seg_b.append(ids[:, q])
            seg_f.append(fs_all[sel])
    if not seg_a:
        raise SeamError("the level curve of the seam is empty")
    sa, sb, sf = np.concatenate(seg_a), np.concatenate(seg_b), np.concatenate(seg_f)
    N = n + len(E)

    def position(nodes: np.ndarray) -> np.ndarray:
        e = E[np.maximum(nodes - n, 0)]
        tn = t_edge[np.maximum(nodes - n, 0)][:, None]
        on_edge = (nodes >= n)[:, None]
        return np.where(on_edge, (1 - tn) * topo.V[e[:, 0]] + tn * topo.V[e[:, 1]], topo.V[np.minimum(nodes, n - 1)])

    length = np.linalg.norm(position(sa) - position(sb), axis=1) + 1e-12 * topo.mean_edge_length
    # the graph on the level curve's nodes only (numbered in the same order as their ids)
    used, local = np.unique(np.concatenate([sa, sb, [start]]), return_inverse=True)
    la, lb = local[: len(sa)], local[len(sa) : 2 * len(sa)]
    G = sp.csr_matrix((length, (la, lb)), shape=(len(used), len(used)))
    dist, pred = dijkstra(G, directed=False, indices=int(local[-1]), return_predecessors=True)
    in_b = np.zeros(n, bool)
    in_b[target_loop] = True
    tgt = np.r_[target_loop[zero[target_loop]], n + ce[topo.boundary_edge_mask[ce] & in_b[E[ce, 0]] & in_b[E[ce, 1]]]]
    pos_t = np.searchsorted(used, tgt)
    ok = pos_t < len(used)
    ok[ok] = used[pos_t[ok]] == tgt[ok]
    tgt, pos_t = tgt[ok], pos_t[ok]
    fin = np.isfinite(dist[pos_t])
    tgt, pos_t = tgt[fin], pos_t[fin]
    if len(tgt) == 0:
        raise SeamError("the streamline from the start point does not reach the other loop")
    end = int(pos_t[np.argmin(dist[pos_t])])
    path = [end]
    while pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
    nodes = used[np.asarray(path[::-1], dtype=np.int64)]
    # the face of each segment
    key = np.minimum(sa, sb) * N + np.maximum(sa, sb)
    order = np.argsort(key)
    qa, qb = nodes[:-1], nodes[1:]
    qk = np.minimum(qa, qb) * N + np.maximum(qa, qb)
    faces = sf[order][np.searchsorted(key[order], qk)]
    tt = np.where(nodes >= n, t_edge[np.maximum(nodes - n, 0)], 0.0)
    return LevelPath(points=position(nodes), nodes=nodes, t=tt, faces=faces, values=w)
