"""Axis and circumferential directions from a singularity-free cross-field (paper 6.1).

1. relative matchings ``a`` by marching from a reference vertex over the edge graph,
   ``a_j = (a_i - m_ij) mod 4`` (Eq. 9, corrected);
2. the two orthogonal 2-RoSy fields ``u_k = R((a_i + k - 1) pi/2, n_i) d_i`` (Eq. 10);
3. the axis field is the one better aligned (Eq. 7, N = 2) with the shortest edge path
   between the two loops (multi-source, multi-target Dijkstra).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import breadth_first_order, dijkstra

from pipeseam.cross_field import QUARTER, CrossField
from pipeseam.errors import SeamError
from pipeseam.mesh_topology import MeshTopology, cross, row_dot

__all__ = ["AxisField", "relative_matchings", "axis_field", "loop_to_loop_path", "edge_ids",
           "parameter_axis", "parametric_axis"]


@dataclass
class AxisField:
    """The axis (quasi theta-isoparametric) direction field of a pipe face.

    Attributes
    ----------
    axis : (n, 3) float, unit axis direction per vertex, oriented from ``loops[0]`` to ``loops[1]``
    circumferential : (n, 3) float, unit, ``normal x axis``
    psi : (n,) float, angle of the axis direction in the vertex frames
    misalignment : (2,) float, mean Eq. 7 misalignment of u_1 and u_2 with the loop-to-loop path
    path : (k,) int, the loop-to-loop shortest path used to choose
    consistent : bool, False when the cross-field does not split into two 2-RoSy fields
    """

    axis: np.ndarray
    circumferential: np.ndarray
    psi: np.ndarray
    misalignment: np.ndarray
    path: np.ndarray
    consistent: bool


def edge_ids(topo: MeshTopology, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Indices into ``topo.edges`` of the undirected edges (a, b) (arrays of equal length)."""
    n = topo.n_vertices
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    key = np.minimum(a, b) * n + np.maximum(a, b)
    ek = topo.edges[:, 0] * n + topo.edges[:, 1]
    idx = np.searchsorted(ek, key)
    if np.any(idx >= len(ek)) or np.any(ek[np.minimum(idx, len(ek) - 1)] != key):
        raise SeamError("vertex pair is not an edge of the mesh")
    return idx


def relative_matchings(cf: CrossField, root: int = 0) -> tuple[np.ndarray, int]:
    """Matching of every vertex's cross relative to ``root`` (Eq. 9), by BFS marching.

    Returns
    -------
    a : (n,) int in {0..3}
    odd : int, number of edges whose matching is off by an odd number of quarter turns
        (then the field does not split into two 2-RoSy fields)
    flips : int, number of edges off by a half turn (the 2-RoSy fields change sign there)
    """
    topo = cf.frames.topo
    m, _ = cf.matchings()
    order, pred = breadth_first_order(topo.adjacency, root, directed=False, return_predecessors=True)
    n = topo.n_vertices
    child = order[1:].astype(np.int64)
    par = pred[child].astype(np.int64)
    e = edge_ids(topo, par, child)
    m_dir = np.where(topo.edges[e, 0] == par, m[e], -m[e])
    acc = np.zeros(n, np.int64)
    acc[child] = -m_dir
    anc = np.arange(n)
    anc[child] = par
    # pointer doubling: accumulate -m along the tree path to the root
    anc[root] = root
    while np.any(anc != root):
        acc = acc + acc[anc]
        anc = anc[anc]
    a = acc % 4
    i, j = topo.edges.T
    r = (a[i] - m - a[j]) % 4
    return a, int(np.count_nonzero(r % 2)), int(np.count_nonzero(r == 2))


def loop_to_loop_path(topo: MeshTopology, loops: list[np.ndarray], weights=None) -> np.ndarray:
    """Shortest edge path from any vertex of ``loops[0]`` to any of ``loops[1]`` (vertex indices)."""
    G = _graph(topo, topo.edge_lengths if weights is None else weights)
    dist, pred, _ = dijkstra(G, directed=False, indices=loops[0], min_only=True, return_predecessors=True)
    tgt = loops[1][np.argmin(dist[loops[1]])]
    return _follow(pred, int(tgt))


def _graph(topo: MeshTopology, w: np.ndarray):
    import scipy.sparse as sp

    n = topo.n_vertices
    i, j = topo.edges.T
    return sp.csr_matrix((np.maximum(w, 1e-300), (i, j)), shape=(n, n))


def _follow(pred: np.ndarray, tgt: int) -> np.ndarray:
    path = [tgt]
    while pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
    return np.asarray(path[::-1], dtype=np.int64)


def path_tangents(V: np.ndarray, path: np.ndarray) -> np.ndarray:
    """(k, 3) unit tangents at path vertices: the average of the adjacent segment directions."""
    seg = np.diff(V[path], axis=0)
    seg /= np.linalg.norm(seg, axis=1, keepdims=True)
    t = np.zeros((len(path), 3))
    t[:-1] += seg
    t[1:] += seg
    return t / np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)


def axis_field(cf: CrossField, loops: list[np.ndarray]) -> AxisField:
    """Split a singularity-free cross-field into axis and circumferential fields (6.1 steps 5-6)."""
    frames = cf.frames
    topo = frames.topo
    V = topo.V
    a, odd, flips = relative_matchings(cf, root=0)
    psi1 = cf.phi + a * QUARTER
    u1 = frames.vector(psi1)
    u2 = frames.vector(psi1 + QUARTER)
    path = loop_to_loop_path(topo, loops)
    t = path_tangents(V, path)
    n = frames.normals[path]
    t = t - (t * n).sum(1, keepdims=True) * n
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
    xi = np.array([np.mean(1.0 - (t * u[path]).sum(1) ** 2) for u in (u1, u2)])
    k = int(np.argmin(xi))
    psi = psi1 + k * QUARTER
    axis = u2 if k else u1
    if flips == 0:
        # one continuous vector field: one sign, taken from the loop-to-loop path
        tt = path_tangents(V, path)
        axis = axis * (1.0 if (tt * axis[path]).sum() >= 0 else -1.0)
    else:
        axis = axis * _orientation(topo, loops, axis)[:, None]
    psi = np.arctan2(row_dot(axis, frames.e2), row_dot(axis, frames.e1))
    circ = cross(frames.normals, axis)
    return AxisField(axis=axis, circumferential=circ, psi=psi, misalignment=xi, path=path, consistent=odd == 0)


def _orientation(topo: MeshTopology, loops: list[np.ndarray], axis: np.ndarray) -> np.ndarray:
    """(n,) signs making ``axis`` point from loops[0] towards loops[1]."""
    G = _graph(topo, topo.edge_lengths)
    dA = dijkstra(G, directed=False, indices=loops[0], min_only=True)
    dB = dijkstra(G, directed=False, indices=loops[1], min_only=True)
    h = dA / np.maximum(dA + dB, 1e-300)
    V, F = topo.V, topo.F
    # per-face gradient of the piecewise linear h, accumulated at the vertices
    nrm = topo.face_normals_unnormalized
    g = np.zeros((len(F), 3))
    for k in range(3):
        opp = V[F[:, (k + 2) % 3]] - V[F[:, (k + 1) % 3]]
        g += h[F[:, k], None] * np.cross(nrm, opp)
    g /= (nrm**2).sum(1, keepdims=True)
    gv = np.zeros_like(V)
    for k in range(3):
        for d in range(3):
            gv[:, d] += np.bincount(F[:, k], weights=g[:, d], minlength=len(V))
    s = np.sign((gv * axis).sum(1))
    s[s == 0] = 1.0
    return s


def parameter_axis(du: np.ndarray, dv: np.ndarray, normals: np.ndarray,
                   hint: np.ndarray | None) -> np.ndarray | None:
    """Axis direction from a surface's parameter directions: ``n x dS/dc``.

    ``c`` is the circumferential parameter (whose isolines are the pipe's cross
    sections on sweeps, surfaces of revolution, tori): the one of ``u``, ``v`` most
    nearly orthogonal to ``hint`` (e.g. the principal axis field); the axis is
    orthogonal to it in the tangent plane, exact on such surfaces whatever the sweep's
    frame does.

    Parameters
    ----------
    du, dv, normals : (k, 3) float
        Surface derivatives and unit normals at k points.
    hint : (k, 3) float or None
        Approximate axis directions; None: no choice can be made (returns None).

    Returns
    -------
    (k, 3) float or None
        Unit vectors (sign arbitrary).
    """
    if hint is None or len(du) == 0:
        return None

    def unit(x):
        return x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-300)

    cu = np.abs(np.einsum("ij,ij->i", unit(du), hint)).mean()
    cv = np.abs(np.einsum("ij,ij->i", unit(dv), hint)).mean()
    return unit(np.cross(normals, du if cu < cv else dv))


#: The parametric axis replaces the principal one when it is within this many degrees
#: of it at 99 % of the vertices, and within :data:`PARAMETRIC_MAX_DEG` everywhere.
PARAMETRIC_P99_DEG = 5.0
PARAMETRIC_MAX_DEG = 15.0


def parametric_axis(af: AxisField, frames, derivatives: tuple[np.ndarray, np.ndarray]
                    ) -> tuple[AxisField, dict]:
    """``af`` replaced by the surface's own axial direction (:func:`parameter_axis`)
    where the surface's parameter lines are the pipe's sections and their orthogonal
    trajectories, i.e. where that direction agrees with the principal field to within
    a few degrees everywhere.

    The principal directions are the theta-isolines of tubes of constant radius,
    surfaces of revolution and canal surfaces, but not of a tube swept along a bent
    axis with a varying radius: there the second fundamental form has a mixed term
    ``~ r r' kappa`` and the principal lines drift about the axis by up to a few
    degrees over the face.  A CAD surface knows its sections (a sweep's profile
    parameter, a fillet's arcs), so its orthogonal trajectories are the seam's lines.

    Parameters
    ----------
    derivatives : ((n, 3), (n, 3)) float
        dS/du and dS/dv at the vertices; rows of NaN where unknown (e.g. the fill of
        holes): those vertices take the average of their neighbours' directions,
        repeated until it settles (the field continued smoothly into the fill).

    Returns
    -------
    AxisField, dict
        The field (``af`` itself when not replaced) and ``{"applied", "turn_p99_deg",
        "turn_max_deg"}``.
    """
    du, dv = (np.asarray(d, dtype=float) for d in derivatives)
    info: dict = {"applied": False, "turn_p99_deg": None, "turn_max_deg": None}
    n = frames.normals
    known = np.all(np.isfinite(du), axis=1) & np.all(np.isfinite(dv), axis=1)
    known &= (np.linalg.norm(du, axis=1) > 0) & (np.linalg.norm(dv, axis=1) > 0)
    if du.shape != n.shape or dv.shape != n.shape or known.sum() < 3:
        return af, info
    p = parameter_axis(du[known], dv[known], n[known], af.axis[known])
    p -= (p * n[known]).sum(axis=1)[:, None] * n[known]
    p /= np.maximum(np.linalg.norm(p, axis=1, keepdims=True), 1e-300)
    p *= np.where((p * af.axis[known]).sum(axis=1) < 0, -1.0, 1.0)[:, None]
    turn = np.degrees(np.arccos(np.clip((p * af.axis[known]).sum(axis=1), -1.0, 1.0)))
    info["turn_p99_deg"] = round(float(np.percentile(turn, 99)), 3)
    info["turn_max_deg"] = round(float(turn.max()), 3)
    if info["turn_p99_deg"] > PARAMETRIC_P99_DEG or info["turn_max_deg"] > PARAMETRIC_MAX_DEG:
        return af, info
    axis = af.axis.copy()
    axis[known] = p
    if not known.all():  # unknown rows continue the field from their known neighbours
        A = frames.topo.adjacency
        for _ in range(100):
            m = A @ axis
            m -= (m * n).sum(axis=1)[:, None] * n
            m /= np.maximum(np.linalg.norm(m, axis=1, keepdims=True), 1e-300)
            step = float(np.abs(m[~known] - axis[~known]).max())
            axis[~known] = m[~known]
            if step < 1e-6:
                break
    psi = np.arctan2(row_dot(axis, frames.e2), row_dot(axis, frames.e1))
    info["applied"] = True
    return AxisField(axis=axis, circumferential=cross(n, axis), psi=psi,
                     misalignment=af.misalignment, path=af.path, consistent=af.consistent), info
