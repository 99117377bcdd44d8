"""Triangulation adjustment: insert a traced seam so it becomes a chain of mesh edges (7.2).

The seam is a polyline whose nodes are mesh vertices or points on mesh edges (as made by
:func:`pipeseam.level_curve.trace_level_curve`). Every crossed edge is split at its point;
every crossed triangle is split along the seam segment (into a triangle and a quad cut by
its better diagonal, or into two triangles where the seam leaves through a corner). The
shape of the surface is unchanged: new vertices lie on the old edges.
"""

from __future__ import annotations

import numpy as np

from pipeseam.errors import SeamError
from pipeseam.mesh_topology import MeshTopology

__all__ = ["insert_polyline", "sliver_snaps"]


def _min_angle(P: np.ndarray) -> np.ndarray:
    """(k,) smallest corner angle (radians) of triangles P (k, 3, 3)."""
    out = np.full(len(P), np.pi)
    for k in range(3):
        a = P[:, (k + 1) % 3] - P[:, k]
        b = P[:, (k + 2) % 3] - P[:, k]
        c = (a * b).sum(1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300)
        out = np.minimum(out, np.arccos(np.clip(c, -1, 1)))
    return out


def sliver_snaps(topo: MeshTopology, nodes: np.ndarray, t: np.ndarray, min_angle: float):
    """Which seam points on edges to move onto a corner so that no sliver is made.

    Parameters
    ----------
    nodes : (k,) int, ``v`` for a vertex, ``n + e`` for a point on edge e
    t : (k,) float, position along ``edges[e]``
    min_angle : float, degrees: a point is moved when a triangle from it to a corner of one
        of its edge's triangles would have a smaller angle

    Returns
    -------
    (lo, hi) : (k,) bool masks of points to move to ``edges[e, 0]`` / ``edges[e, 1]``
    """
    n = topo.n_vertices
    on_edge = nodes >= n
    e = np.maximum(nodes - n, 0)
    a, b = topo.edges[e, 0], topo.edges[e, 1]
    p = (1 - t)[:, None] * topo.V[a] + t[:, None] * topo.V[b]
    worst = np.full(len(nodes), np.pi)
    for side in (0, 1):
        f = topo.edge_faces[e, side]
        ok = on_edge & (f >= 0)
        corners = topo.F[np.maximum(f, 0)]
        opp = np.where(ok, corners.sum(1) - a - b, a)  # the third corner of the triangle
        for q in (a, b):
            ang = _min_angle(np.stack([p, topo.V[q], topo.V[opp]], axis=1))
            worst = np.where(ok, np.minimum(worst, ang), worst)
    bad = on_edge & (worst < np.radians(min_angle))
    return bad & (t < 0.5), bad & (t >= 0.5)


def insert_polyline(
    topo: MeshTopology, nodes: np.ndarray, t: np.ndarray, seg_faces: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split the triangles crossed by a seam so that the seam runs along edges.

    Parameters
    ----------
    topo : MeshTopology of the input mesh (V, F)
    nodes : (k,) int, ``v`` for vertex v, ``n + e`` for a point on edge e
    t : (k,) float, the point's position along ``edges[e]`` (ignored for vertices)
    seg_faces : (k - 1,) int, the triangle holding each seam segment

    Returns
    -------
    V2 : (n2, 3) float, input vertices followed by the new ones
    F2 : (m2, 3) int64, consistently oriented like the input
    path : (k,) int64, the seam as vertex indices into V2

    Raises
    ------
    SeamError
        If the seam passes through a triangle more than once.
    """
    V, F = topo.V, topo.F
    n = len(V)
    E = topo.edges
    is_edge = nodes >= n
    e_ids = nodes[is_edge] - n
    new_index = np.full(len(E), -1, dtype=np.int64)
    new_index[e_ids] = n + np.arange(len(e_ids))
    tt = t[is_edge]
    newV = (1 - tt)[:, None] * V[E[e_ids, 0]] + tt[:, None] * V[E[e_ids, 1]]
    V2 = np.concatenate([V, newV])
    path = np.where(is_edge, new_index[np.maximum(nodes - n, 0)], nodes)
    # only segments that actually cut a triangle (not those along an existing edge)
    cutting = is_edge[:-1] | is_edge[1:]
    cf = seg_faces[cutting]
    if len(np.unique(cf)) != len(cf):
        raise SeamError("the seam passes through a triangle twice")
    remove = np.zeros(len(F), bool)
    remove[cf] = True
    tris: list[list[int]] = []
    quads: list[list[int]] = []  # (p, Y, Z, q): cut later by the diagonal with the larger min angle
    fe = topo.face_edges
    for f, a, b in zip(cf, path[:-1][cutting], path[1:][cutting], strict=True):
        corners = F[f]
        split = new_index[fe[f]]  # new vertex on side k (corner k -> k+1), or -1
        on = [int(s) for s in split if s >= 0 and s in (a, b)]
        if len(on) == 2:
            sides = [k for k in range(3) if split[k] in (a, b)]
            # apex: the corner shared by the two crossed sides
            x = ({sides[0], (sides[0] + 1) % 3} & {sides[1], (sides[1] + 1) % 3}).pop()
            y, z = (x + 1) % 3, (x + 2) % 3
            p, q = split[x], split[z]  # p on side x (x->y), q on side z (z->x)
            X, Y, Z = corners[x], corners[y], corners[z]
            tris.append([X, p, q])
            quads.append([p, Y, Z, q])
        elif len(on) == 1:
            p = on[0]
            k = int(np.flatnonzero(split == p)[0])  # side k holds p: corners k, k+1
            x = (k + 2) % 3  # the opposite corner, which is on the seam
            y, z = (x + 1) % 3, (x + 2) % 3
            tris.append([corners[x], corners[y], p])
            tris.append([corners[x], p, corners[z]])
        else:
            raise SeamError(f"seam segment does not cut triangle {int(f)} consistently")
    # triangles next to a split edge that the seam does not cut (the seam ends on a boundary edge
    # only, so every split interior edge has both of its triangles in ``cf``)
    touched = np.flatnonzero((new_index[fe] >= 0).any(1) & ~remove)
    for f in touched:
        corners = F[f]
        split = new_index[fe[f]]
        k = int(np.flatnonzero(split >= 0)[0])
        p = split[k]
        x = (k + 2) % 3
        y, z = (x + 1) % 3, (x + 2) % 3
        tris.append([corners[x], corners[y], p])
        tris.append([corners[x], p, corners[z]])
        remove[f] = True
    if quads:
        Q = np.asarray(quads, dtype=np.int64)
        opt1 = np.stack([Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]], axis=1)
        opt2 = np.stack([Q[:, [0, 1, 3]], Q[:, [3, 1, 2]]], axis=1)
        m1 = _min_angle(V2[opt1.reshape(-1, 3)]).reshape(-1, 2).min(1)
        m2 = _min_angle(V2[opt2.reshape(-1, 3)]).reshape(-1, 2).min(1)
        tris.extend(np.where((m1 >= m2)[:, None, None], opt1, opt2).reshape(-1, 3).tolist())
    F2 = np.concatenate([F[~remove], np.asarray(tris, dtype=np.int64).reshape(-1, 3)])
    return V2, F2, path.astype(np.int64)
