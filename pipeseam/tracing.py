"""Face-by-face streamline tracing of an oriented direction field (paper 7.2, first pass).

The field is taken constant per triangle. From a point inside a triangle the trace runs
straight along the triangle's direction to the side it leaves through, and goes on in the
neighbour across that side. This is exact for the piecewise-constant field and needs one
step per crossed triangle, but its errors add up along long pipes; pipeseam uses it as the
guide for the band in which the streamline function is solved
(:func:`pipeseam.streamline.seam_level_curve`), which removes that drift.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeseam.errors import SeamError
from pipeseam.mesh_topology import MeshTopology
from pipeseam.seam_insertion import sliver_snaps

__all__ = ["Streamline", "face_directions", "trace_streamline"]


@dataclass
class Streamline:
    """A traced streamline.

    Attributes
    ----------
    points : (k, 3) float, from the start vertex to a point on the target loop
    faces : (k - 1,) int, the triangle of each segment
    nodes : (k,) int, ``v`` for a mesh vertex, ``n + e`` for a point on edge e
    t : (k,) float, position along ``edges[e]`` (0 for vertices)
    """

    points: np.ndarray
    faces: np.ndarray
    nodes: np.ndarray
    t: np.ndarray

    def snapped(self, topo: MeshTopology, min_angle: float = 1.5) -> "Streamline":
        """The same path with points moved onto a corner where they would make slivers.

        A point on an edge is moved to the edge's nearer end when a triangle from it to an
        opposite corner of the edge's triangles has an angle below ``min_angle`` degrees;
        consecutive repeats are merged, so segments stay inside their triangles.
        """
        n = topo.n_vertices
        nodes, t = self.nodes.copy(), self.t.copy()
        lo, hi = sliver_snaps(topo, nodes, t, min_angle)
        e = np.maximum(nodes - n, 0)
        nodes[lo] = topo.edges[e[lo], 0]
        nodes[hi] = topo.edges[e[hi], 1]
        t[lo | hi] = 0.0
        keep = np.r_[True, nodes[1:] != nodes[:-1]]
        # a segment is kept with the face of its first piece
        idx = np.flatnonzero(keep)
        faces = self.faces[idx[1:] - 1] if len(idx) > 1 else self.faces[:0]
        nodes, t = nodes[keep], t[keep]
        pts = np.where(
            (nodes >= n)[:, None],
            (1 - t)[:, None] * topo.V[topo.edges[np.maximum(nodes - n, 0), 0]]
            + t[:, None] * topo.V[topo.edges[np.maximum(nodes - n, 0), 1]],
            topo.V[np.minimum(nodes, n - 1)],
        )
        return Streamline(pts, faces, nodes, t)


def face_directions(topo: MeshTopology, axis: np.ndarray) -> np.ndarray:
    """(m, 3) unit per-triangle directions: the corner average projected into the triangle."""
    fn = topo.face_normals
    u = axis[topo.F].sum(1)
    u -= (u * fn).sum(1, keepdims=True) * fn
    return u / np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)


def _first_face(topo: MeshTopology, v: int, d: np.ndarray, exclude: int = -1) -> int:
    """The triangle at vertex ``v`` whose corner wedge holds direction ``d``."""
    faces = np.flatnonzero((topo.F == v).any(1))
    faces = faces[faces != exclude]
    best, score = int(faces[0]), -np.inf
    for f in faces:
        k = int(np.flatnonzero(topo.F[f] == v)[0])
        a = topo.V[topo.F[f, (k + 1) % 3]] - topo.V[v]
        b = topo.V[topo.F[f, (k + 2) % 3]] - topo.V[v]
        n = topo.face_normals[f]
        dd = d - (d @ n) * n
        # inside the wedge when d is on the inner side of both corner edges
        s1 = np.cross(a, dd) @ n
        s2 = np.cross(dd, b) @ n
        nd = max(float(np.linalg.norm(dd)), 1e-300)
        if min(s1, s2) > 0:
            sc = min(s1, s2) / nd
        else:  # outside every wedge (d points out of the face): the closest bisector
            bis = a / np.linalg.norm(a) + b / np.linalg.norm(b)
            sc = (dd @ bis) / (np.linalg.norm(bis) * nd) - 3.0
        if sc > score:
            best, score = int(f), sc
    return best


def trace_streamline(
    topo: MeshTopology, face_dir: np.ndarray, start: int, target_loop: np.ndarray, max_steps: int | None = None
) -> Streamline:
    """Trace the field ``face_dir`` (m, 3) from vertex ``start`` until it leaves through ``target_loop``.

    Raises
    ------
    SeamError
        The trace leaves the face elsewhere, or takes more than ``max_steps`` triangles
        (default: twice the number of triangles), so it never loops forever.
    """
    V, F = topo.V, topo.F
    fe = topo.face_edges
    ef = topo.edge_faces
    in_b = np.zeros(topo.n_vertices, bool)
    in_b[target_loop] = True
    steps = 2 * len(F) if max_steps is None else int(max_steps)
    p = V[start].copy()
    f = _first_face(topo, start, face_dir[np.flatnonzero((F == start).any(1))].mean(0))
    entry = -1
    pts, faces = [p.copy()], []
    nodes, ts = [int(start)], [0.0]
    nv = topo.n_vertices

    def done():
        return Streamline(np.asarray(pts), np.asarray(faces, dtype=np.int64), np.asarray(nodes), np.asarray(ts))

    for _ in range(steps):
        d = face_dir[f]
        n = topo.face_normals[f]
        best_t, best_e, best_s = np.inf, -1, 0.5
        for k in range(3):
            e = fe[f, k]
            if e == entry:
                continue
            a, b = V[F[f, k]], V[F[f, (k + 1) % 3]]
            # p + t d = a + s (b - a), in the triangle's plane
            eb = b - a
            den = np.cross(d, eb) @ n
            if abs(den) < 1e-300:
                continue
            t = np.cross(a - p, eb) @ n / den
            s = np.cross(a - p, d) @ n / den
            if t > 1e-12 * topo.mean_edge_length and -1e-9 <= s <= 1 + 1e-9 and t < best_t:
                best_t, best_e, best_s = t, e, (s if F[f, k] == topo.edges[e, 0] else 1 - s)
        if best_e < 0:
            raise SeamError(f"the streamline stalls in triangle {int(f)}")
        faces.append(f)
        i, j = topo.edges[best_e]
        if best_s < 1e-7 or best_s > 1 - 1e-7:
            # through a corner: go on in the triangle whose corner wedge holds the direction
            v = int(i if best_s < 0.5 else j)
            p = V[v].copy()
            pts.append(p.copy())
            nodes.append(v)
            ts.append(0.0)
            if in_b[v]:
                return done()
            if topo.boundary_vertex_mask[v]:
                raise SeamError("the streamline leaves the face through the loop it started from")
            f = _first_face(topo, v, d, exclude=f)
            entry = -1
            continue
        # the exact point on the edge (no drift off the surface)
        p = (1 - best_s) * V[i] + best_s * V[j]
        pts.append(p.copy())
        nodes.append(nv + int(best_e))
        ts.append(float(best_s))
        nxt = ef[best_e]
        if nxt[1] < 0:
            if in_b[i] and in_b[j]:
                return done()
            raise SeamError("the streamline leaves the face through the loop it started from")
        f = int(nxt[0] if nxt[1] == f else nxt[1])
        entry = best_e
    raise SeamError(f"the streamline did not reach the other loop within {steps} triangles")
