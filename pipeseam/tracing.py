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

__all__ = ["Streamline", "face_directions", "trace_streamline"]


@dataclass
class Streamline:
    """A traced streamline.

    Attributes
    ----------
    points : (k, 3) float, from the start vertex to a point on the target loop
    faces : (k - 1,) int, the triangle of each segment
    """

    points: np.ndarray
    faces: np.ndarray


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
            if in_b[v]:
                return Streamline(np.asarray(pts), np.asarray(faces, dtype=np.int64))
            if topo.boundary_vertex_mask[v]:
                raise SeamError("the streamline leaves the face through the loop it started from")
            f = _first_face(topo, v, d, exclude=f)
            entry = -1
            continue
        p = p + best_t * d
        pts.append(p.copy())
        nxt = ef[best_e]
        if nxt[1] < 0:
            if in_b[i] and in_b[j]:
                return Streamline(np.asarray(pts), np.asarray(faces, dtype=np.int64))
            raise SeamError("the streamline leaves the face through the loop it started from")
        f = int(nxt[0] if nxt[1] == f else nxt[1])
        entry = best_e
    raise SeamError(f"the streamline did not reach the other loop within {steps} triangles")
