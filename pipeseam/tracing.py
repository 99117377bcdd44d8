"""Face-by-face streamline tracing of an oriented direction field (paper 7.2, first pass).

The field is taken constant per triangle. From a point inside a triangle the trace runs
straight along the triangle's direction to the side it leaves through, and goes on in the
neighbour across that side. This is exact for the piecewise-constant field and needs one
step per crossed triangle, but its errors add up along long pipes; pipeseam uses it as the
guide for the band in which the streamline function is solved
(:func:`pipeseam.streamline.seam_level_curve`), which removes that drift.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeseam.errors import SeamError
from pipeseam.mesh_topology import MeshTopology, row_dot, row_norm, take_rows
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
    F = topo.F
    u = take_rows(axis, F[:, 0]) + take_rows(axis, F[:, 1]) + take_rows(axis, F[:, 2])
    u -= row_dot(u, fn)[:, None] * fn
    return u / np.maximum(row_norm(u), 1e-300)[:, None]


def _first_face(topo: MeshTopology, v: int, d: np.ndarray, exclude: int = -1) -> int:
    """The triangle at vertex ``v`` whose corner wedge holds direction ``d``."""
    vf = topo.vertex_faces
    faces = vf.indices[vf.indptr[v] : vf.indptr[v + 1]]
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

    Each step is done in the triangle's own 2-D frame with plain floats (the loop runs over
    the path, not the mesh).

    Raises
    ------
    SeamError
        The trace leaves the face elsewhere, or takes more than ``max_steps`` triangles
        (default: twice the number of triangles), so it never loops forever.
    """
    V, F = topo.V, topo.F
    fe = topo.face_edges
    ef = topo.edge_faces
    E = topo.edges
    frames: dict[int, tuple[list, list]] = {}
    fnormals = topo.face_normals

    def frame(g: int) -> tuple[list, list]:
        """2-D corners and direction of triangle g in its own plane (computed once per
        triangle, in plain floats): x along the side from corner 0 to corner 1, y = n x x."""
        if g not in frames:
            (ox, oy, oz), (p1x, p1y, p1z), (p2x, p2y, p2z) = V[F[g]].tolist()
            nx, ny, nz = fnormals[g].tolist()
            fx, fy, fz = face_dir[g].tolist()
            ax, ay, az = p1x - ox, p1y - oy, p1z - oz
            l1 = math.sqrt(ax * ax + ay * ay + az * az)
            ax, ay, az = ax / l1, ay / l1, az / l1
            bx, by, bz = ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax
            cx, cy, cz = p2x - ox, p2y - oy, p2z - oz
            frames[g] = (
                [[0.0, 0.0], [l1, 0.0], [cx * ax + cy * ay + cz * az, cx * bx + cy * by + cz * bz]],
                [fx * ax + fy * ay + fz * az, fx * bx + fy * by + fz * bz],
            )
        return frames[g]
    in_b = np.zeros(topo.n_vertices, bool)
    in_b[target_loop] = True
    bnd = topo.boundary_vertex_mask
    steps = 2 * len(F) if max_steps is None else int(max_steps)
    vf = topo.vertex_faces
    f = _first_face(topo, start, face_dir[vf.indices[vf.indptr[start] : vf.indptr[start + 1]]].mean(0))
    k0 = int(np.flatnonzero(F[f] == start)[0])
    q = frame(f)[0][k0]
    entry = -1
    faces: list[int] = []
    nodes, ts = [int(start)], [0.0]
    nv = topo.n_vertices

    def done():
        nd = np.asarray(nodes)
        tt = np.asarray(ts)
        on = nd >= nv
        ee = E[np.maximum(nd - nv, 0)]
        pts = np.where(on[:, None], (1 - tt)[:, None] * V[ee[:, 0]] + tt[:, None] * V[ee[:, 1]], V[np.minimum(nd, nv - 1)])
        return Streamline(pts, np.asarray(faces, dtype=np.int64), nd, tt)

    for _ in range(steps):
        cs, (dx, dy) = frame(f)
        fes = fe[f].tolist()
        best_t, best_k, best_s = np.inf, -1, 0.5
        qx, qy = q
        for k in range(3):
            if fes[k] == entry:
                continue
            ax, ay = cs[k]
            bx, by = cs[(k + 1) % 3]
            ebx, eby = bx - ax, by - ay
            den = dx * eby - dy * ebx
            if abs(den) < 1e-300:
                continue
            wx, wy = ax - qx, ay - qy
            t = (wx * eby - wy * ebx) / den
            sk = (wx * dy - wy * dx) / den
            if t > 1e-12 * topo.mean_edge_length and -1e-9 <= sk <= 1 + 1e-9 and t < best_t:
                best_t, best_k, best_s = t, k, sk
        if best_k < 0:
            raise SeamError(f"the streamline stalls in triangle {int(f)}")
        faces.append(f)
        e = fes[best_k]
        i, j = int(E[e, 0]), int(E[e, 1])
        # s along the edge's own direction (i -> j)
        se = best_s if int(F[f, best_k]) == i else 1.0 - best_s
        if se < 1e-7 or se > 1 - 1e-7:
            # through a corner: go on in the triangle whose corner wedge holds the direction
            v = i if se < 0.5 else j
            nodes.append(v)
            ts.append(0.0)
            if in_b[v]:
                return done()
            if bnd[v]:
                raise SeamError("the streamline leaves the face through the loop it started from")
            f = _first_face(topo, v, face_dir[f], exclude=f)
            q = frame(f)[0][int(np.flatnonzero(F[f] == v)[0])]
            entry = -1
            continue
        nodes.append(nv + e)
        ts.append(float(se))
        g0, g1 = ef[e]
        if g1 < 0:
            if in_b[i] and in_b[j]:
                return done()
            raise SeamError("the streamline leaves the face through the loop it started from")
        g = int(g0 if g1 == f else g1)
        kg = int(np.flatnonzero(fe[g] == e)[0])
        # position on side kg of g (corner kg -> kg+1 runs the other way round)
        sg = se if int(F[g, kg]) == i else 1.0 - se
        cg = frame(g)[0]
        a2, b2 = cg[kg], cg[(kg + 1) % 3]
        q = [a2[0] + sg * (b2[0] - a2[0]), a2[1] + sg * (b2[1] - a2[1])]
        f = g
        entry = e
    raise SeamError(f"the streamline did not reach the other loop within {steps} triangles")
