"""Flattening a pipe face along its seam: cut, LSCM map to the plane, distortion.

The paper's Fig. 1 measured: a pipe face cut along an axially aligned seam unrolls
into the plane with less distortion than one cut along a plain shortest path.
numpy/scipy only (least-squares conformal maps, Lévy et al. 2002, solved as sparse
normal equations with two pinned vertices); ``backend="igl"`` uses libigl's
``igl.lscm`` instead when it is installed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from pipeseam._blas import one_blas_thread
from pipeseam.errors import MeshError, require

__all__ = ["Flattening", "cut_along_path", "flatten", "lscm"]


@dataclass
class Flattening:
    """A face cut along its seam and mapped to the plane.

    Attributes
    ----------
    uv : (n', 2) float
        Plane coordinates of the cut mesh's vertices, scaled so that the total area
        equals the 3-D area.
    area_distortion : float
        Area-weighted mean of ``|log(A_uv / A_3d)|`` over the triangles (0: equal areas).
    angle_distortion : float
        Mean ``|angle_uv - angle_3d|`` over all triangle corners, in degrees (0: conformal).
    conformal_distortion : float
        Area-weighted mean of ``s1 / s2 - 1``, ``s1 >= s2`` the singular values of each
        triangle's map to the plane (0: conformal); less sensitive to slivers than
        ``angle_distortion``.
    vertices : (n', 3) float
        The cut mesh: the seam's vertices duplicated (the copies at the end).
    faces : (m, 3) int
    duplicated : (k,) int
        Indices of the seam vertices that were duplicated (into ``seam.mesh``).
    """

    uv: np.ndarray
    area_distortion: float
    angle_distortion: float
    conformal_distortion: float
    vertices: np.ndarray
    faces: np.ndarray
    duplicated: np.ndarray


def cut_along_path(V: np.ndarray, F: np.ndarray, path: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cut a triangulation open along a vertex path (a chain of mesh edges).

    The triangles on the left of the path (those using a path edge in the path's own
    direction) and the triangles fanning round to them get copies of the path's vertices.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int, consistently oriented
    path : (k,) int, consecutive vertices joined by mesh edges

    Returns
    -------
    V2 : (n + k, 3) float
        ``V`` with the copies appended.
    F2 : (m, 3) int
    copied : (k,) int, the path vertices (in path order) whose copies were appended

    Raises
    ------
    MeshError
        Two consecutive path vertices are not joined by an edge.
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64).copy()
    path = np.asarray(path, dtype=np.int64)
    cut = {(int(a), int(b)) for a, b in zip(path[:-1], path[1:], strict=True)}
    cut_und = cut | {(b, a) for a, b in cut}
    directed = {}
    for t, tri in enumerate(F):
        for k in range(3):
            directed[(int(tri[k]), int(tri[(k + 1) % 3]))] = t
    for a, b in cut:
        if (a, b) not in directed and (b, a) not in directed:
            raise MeshError(f"the path's vertices {a} and {b} are not joined by a mesh edge")
    left = {directed[e] for e in cut if e in directed}  # triangles left of the path
    vt_rows = np.repeat(np.arange(len(F)), 3)
    inc = sp.csr_matrix((np.ones(3 * len(F)), (F.ravel(), vt_rows)), shape=(len(V), len(F)))
    F2 = F.copy()
    for k, v in enumerate(path):
        tris = inc.indices[inc.indptr[v]:inc.indptr[v + 1]]
        # union the fan round v across its edges that are not cut edges
        parent = {int(t): int(t) for t in tris}

        def find(t: int, parent: dict = parent) -> int:
            while parent[t] != t:
                parent[t] = parent[parent[t]]
                t = parent[t]
            return t

        by_edge: dict[int, list[int]] = {}
        for t in tris:
            for w in F[t]:
                if w != v and (int(v), int(w)) not in cut_und:
                    by_edge.setdefault(int(w), []).append(int(t))
        for ts in by_edge.values():
            for t in ts[1:]:
                parent[find(t)] = find(ts[0])
        roots = {find(int(t)) for t in tris if int(t) in left}
        side = [int(t) for t in tris if find(int(t)) in roots]
        for t in side:
            F2[t][F2[t] == v] = len(V) + k
    return np.vstack([V, V[path]]), F2, path.copy()


def _local_frames(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle's corners in its own plane: (m, 3, 2) coordinates and (m,) areas."""
    p0, p1, p2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1 = p1 - p0
    n = np.cross(e1, p2 - p0)
    area = 0.5 * np.linalg.norm(n, axis=1)
    x = e1 / np.maximum(np.linalg.norm(e1, axis=1, keepdims=True), 1e-300)
    y = np.cross(n / np.maximum(2 * area[:, None], 1e-300), x)
    P = np.stack([p0, p1, p2], axis=1) - p0[:, None]
    return np.stack([np.einsum("mkj,mj->mk", P, x), np.einsum("mkj,mj->mk", P, y)], axis=-1), area


def lscm(V: np.ndarray, F: np.ndarray, pins: tuple[int, int] | None = None) -> np.ndarray:
    """Least-squares conformal map of a disk-like triangulation to the plane.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    pins : (int, int), optional
        The two vertices held at (0, 0) and (d, 0), ``d`` their 3-D distance; default
        two boundary vertices far apart.

    Returns
    -------
    (n, 2) float
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    n, m = len(V), len(F)
    if pins is None:
        pins = _far_pair(V, F)
    X, area = _local_frames(V, F)
    # per triangle and corner j: W_j = (x_{j+2} - x_{j+1}) + i (y_{j+2} - y_{j+1})
    wr = np.roll(X[:, :, 0], -2, axis=1) - np.roll(X[:, :, 0], -1, axis=1)
    wi = np.roll(X[:, :, 1], -2, axis=1) - np.roll(X[:, :, 1], -1, axis=1)
    s = 1.0 / np.sqrt(np.maximum(2.0 * area, 1e-300))[:, None]
    wr, wi = wr * s, wi * s
    rows = np.repeat(np.arange(m), 3)
    cols = F.ravel()
    # unknowns [u; v]; residual Re: sum wr u - wi v, Im: sum wi u + wr v
    A = sp.csr_matrix(
        (np.concatenate([wr.ravel(), -wi.ravel(), wi.ravel(), wr.ravel()]),
         (np.concatenate([rows, rows, rows + m, rows + m]),
          np.concatenate([cols, cols + n, cols, cols + n]))), shape=(2 * m, 2 * n))
    d = float(np.linalg.norm(V[pins[1]] - V[pins[0]]))
    fixed = np.array([pins[0], pins[1], pins[0] + n, pins[1] + n])
    val = np.array([0.0, d, 0.0, 0.0])
    free = np.setdiff1d(np.arange(2 * n), fixed)
    Af, Ap = A[:, free], A[:, fixed]
    rhs = -(Ap @ val)
    x = spsolve((Af.T @ Af).tocsc(), Af.T @ rhs)
    out = np.empty(2 * n)
    out[free], out[fixed] = x, val
    return np.c_[out[:n], out[n:]]


def _far_pair(V: np.ndarray, F: np.ndarray) -> tuple[int, int]:
    from pipeseam.mesh_topology import boundary_loops

    b = np.unique(np.concatenate(boundary_loops(F)))
    a = int(b[np.argmax(np.linalg.norm(V[b] - V[b[0]], axis=1))])
    c = int(b[np.argmax(np.linalg.norm(V[b] - V[a], axis=1))])
    return a, c


def _corner_angles(P: np.ndarray, F: np.ndarray) -> np.ndarray:
    a = P[F]  # (m, 3, d)
    u = np.roll(a, -1, axis=1) - a
    w = np.roll(a, -2, axis=1) - a
    if a.shape[-1] == 2:
        cross = np.abs(u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0])
    else:
        cross = np.linalg.norm(np.cross(u, w), axis=-1)
    return np.degrees(np.arctan2(cross, np.einsum("mkd,mkd->mk", u, w)))


def _areas(P: np.ndarray, F: np.ndarray) -> np.ndarray:
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    if P.shape[1] == 2:
        u, w = b - a, c - a
        return 0.5 * (u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


@one_blas_thread
def flatten(V: np.ndarray, F: np.ndarray, seam, *, backend: str = "scipy") -> Flattening:
    """Cut a pipe face along its seam and map it to the plane (LSCM), with its distortion.

    Parameters
    ----------
    V : (n, 3) float and F : (m, 3) int
        The face as given to :func:`pipeseam.solve_seam` (kept for the signature's
        symmetry; the cut is made on ``seam.mesh``, which contains the seam's edges).
    seam : Seam
        A solved seam; ``seam.path[0]`` (vertex indices into ``seam.mesh``) is the cut.
    backend : {"scipy", "igl"}
        Who solves the LSCM system (``igl`` needs PyPI ``libigl``).

    Returns
    -------
    Flattening

    Raises
    ------
    MeshError
        The seam's path is not a chain of edges of ``seam.mesh``.
    MissingDependencyError
        ``backend="igl"`` without libigl.
    """
    if backend not in ("scipy", "igl"):
        raise ValueError(f"backend must be 'scipy' or 'igl', got {backend!r}")
    V0, F0 = (np.asarray(a) for a in seam.mesh)
    Vc, Fc, dup = cut_along_path(V0, F0, seam.path[0])
    used = np.unique(Fc)
    remap = np.full(len(Vc), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    Vc, Fc = Vc[used], remap[Fc]
    pins = _far_pair(Vc, Fc)
    if backend == "igl":
        igl = require("igl", "bench")
        res = igl.lscm(Vc, Fc, np.array(pins, dtype=np.int64),
                       np.array([[0.0, 0.0], [np.linalg.norm(Vc[pins[1]] - Vc[pins[0]]), 0]]))
        if isinstance(res, tuple):  # (uv, Q) in libigl 2.6, (ok, uv) in older releases
            res = next(r for r in res if isinstance(r, np.ndarray) and r.ndim == 2)
        uv = np.asarray(res, dtype=float)
    else:
        uv = lscm(Vc, Fc, pins)
    a3, a2 = _areas(Vc, Fc), _areas(uv, Fc)
    if a2.sum() < 0:  # mirrored
        uv[:, 1] *= -1.0
        a2 = -a2
    uv *= np.sqrt(a3.sum() / a2.sum())
    a2 = _areas(uv, Fc)
    ratio = np.log(np.maximum(a2, 1e-300) / np.maximum(a3, 1e-300))
    area = float(np.sum(a3 * np.abs(ratio)) / a3.sum())
    angle = float(np.mean(np.abs(_corner_angles(uv, Fc) - _corner_angles(Vc, Fc))))
    return Flattening(uv, area, angle, _conformal(Vc, Fc, uv), Vc, Fc, dup)


def _conformal(V: np.ndarray, F: np.ndarray, uv: np.ndarray) -> float:
    X, area = _local_frames(V, F)
    U = uv[F]
    dX = np.stack([X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]], axis=2)
    dU = np.stack([U[:, 1] - U[:, 0], U[:, 2] - U[:, 0]], axis=2)
    ok = np.abs(np.linalg.det(dX)) > 1e-300
    J = dU[ok] @ np.linalg.inv(dX[ok])
    sv = np.linalg.svd(J, compute_uv=False)
    k = sv[:, 0] / np.maximum(sv[:, 1], 1e-300) - 1.0
    return float(np.sum(area[ok] * k) / area[ok].sum())
