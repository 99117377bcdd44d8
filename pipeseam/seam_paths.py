"""Edge-only seams: shortest paths over the triangulation's edges (paper 7.1 and 7.3).

* :func:`edge_only_seam`: Dijkstra with lengths biased by misalignment with the axis
  field, ``l_ij + r * eps_ij`` (Eqs. 11-12);
* :func:`plain_dijkstra_seam`: the contingency, geometric lengths only (7.3);
* :func:`guided_edge_seam`: the edge path that stays closest to a given level curve of a
  circumferential function (used to snap a continuous seam to the mesh's edges).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from pipeseam.mesh_topology import MeshTopology, row_dot, row_norm, take_rows

__all__ = [
    "edge_misalignment",
    "edge_only_seam",
    "plain_dijkstra_seam",
    "guided_edge_seam",
    "default_start",
]


def default_start(topo: MeshTopology, loop: np.ndarray) -> int:
    """The paper's seed preference on a loop: the vertex with the most edges (lowest index on ties)."""
    deg = topo.degree[loop]
    best = loop[deg == deg.max()]
    return int(best.min())


def edge_misalignment(topo: MeshTopology, axis: np.ndarray) -> np.ndarray:
    """(E,) Eq. 12: mean over both end vertices of the N = 2 misalignment of the edge with the axis."""
    i, j = topo.edges.T
    u = take_rows(topo.V, j) - take_rows(topo.V, i)
    u /= row_norm(u)[:, None]
    ci = np.clip(np.abs(row_dot(u, take_rows(axis, i))), 0, 1)
    cj = np.clip(np.abs(row_dot(u, take_rows(axis, j))), 0, 1)
    # xi(angle, 0) with N = 2 is (1 - cos 2a) / 2 = sin^2 a = 1 - cos^2 a
    return 0.5 * ((1 - ci**2) + (1 - cj**2))


def _path_to_loop(topo: MeshTopology, w: np.ndarray, start: int, target_loop: np.ndarray) -> np.ndarray:
    n = topo.n_vertices
    i, j = topo.edges.T
    G = sp.csr_matrix((np.maximum(w, 1e-300), (i, j)), shape=(n, n))
    dist, pred = dijkstra(G, directed=False, indices=start, return_predecessors=True)
    tgt = int(target_loop[np.argmin(dist[target_loop])])
    path = [tgt]
    while pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
    return np.asarray(path[::-1], dtype=np.int64)


def edge_only_seam(
    topo: MeshTopology, axis: np.ndarray, start: int, target_loop: np.ndarray, weight: float | None = None
) -> np.ndarray:
    """The paper's edge-only seam (Eqs. 11-12): vertex path from ``start`` to ``target_loop``.

    Parameters
    ----------
    topo : MeshTopology
    axis : (n, 3) float, axis directions (sign does not matter)
    start : int, start vertex on one loop
    target_loop : (k,) int, vertices of the other loop
    weight : float, optional
        ``r`` of Eq. 11, in model units; default ``4 * mean edge length``.

    Returns
    -------
    (p,) int64 vertex indices from ``start`` to the nearest (biased) vertex of the other loop
    """
    r = 4.0 * topo.mean_edge_length if weight is None else float(weight)
    w = topo.edge_lengths + r * edge_misalignment(topo, axis)
    return _path_to_loop(topo, w, start, target_loop)


def plain_dijkstra_seam(topo: MeshTopology, start: int, target_loop: np.ndarray) -> np.ndarray:
    """The contingency seam (7.3): geometric shortest path from ``start`` to the other loop."""
    return _path_to_loop(topo, topo.edge_lengths, start, target_loop)


def guided_edge_seam(
    topo: MeshTopology,
    offset: np.ndarray,
    start: int,
    target_loop: np.ndarray,
    axis: np.ndarray | None = None,
    weight: float = 4.0,
) -> np.ndarray:
    """Edge path hugging a level curve: lengths scaled by the distance from it.

    Parameters
    ----------
    offset : (n,) float, signed distance (model units) of each vertex from the curve
    weight : float, how strongly distance from the curve (per mean edge length) lengthens an edge
    axis : (n, 3), optional; adds the Eq. 12 misalignment term with ``r = mean edge length``
    """
    h = topo.mean_edge_length
    i, j = topo.edges.T
    d = 0.5 * (np.abs(offset[i]) + np.abs(offset[j])) / h
    # an edge crossing the curve is as close as its crossing point
    cross = np.sign(offset[i]) != np.sign(offset[j])
    d = np.where(cross, 0.25 * d, d)
    w = topo.edge_lengths * (1.0 + weight * d**2)
    if axis is not None:
        w = w + h * edge_misalignment(topo, axis)
    return _path_to_loop(topo, w, start, target_loop)
