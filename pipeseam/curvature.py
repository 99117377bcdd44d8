"""Principal curvatures and directions per vertex (paper section 4).

A quadratic height function ``h(x, y) = a x^2 + b x y + c y^2 + d x + e y`` is fitted in
each vertex's tangent frame to its 1-ring: the ring vertices' heights *and* their normals
(the adjacent-normal constraints of Goldfeather and Interrante 2004) are least-squares
constraints. The shape operator of the fitted surface at the vertex gives the principal
curvatures and directions. All vertices are fitted at once (batched 5x5 normal equations).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeseam.mesh_topology import MeshTopology

__all__ = ["Curvature", "principal_curvature", "tangent_frames"]


@dataclass
class Curvature:
    """Principal curvatures of a triangulation.

    Attributes
    ----------
    k1, k2 : (n,) float
        Principal curvatures, ``k1 >= k2``; positive where the surface bends away from
        the normal side (a sphere with outward normals has ``k1 = k2 = 1/r``).
    d1, d2 : (n, 3) float
        Unit principal directions, tangent to the vertex normal plane, ``d2 = n x d1``.
    normals : (n, 3) float
        The vertex normals used.
    """

    k1: np.ndarray
    k2: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    normals: np.ndarray

    @property
    def anisotropy(self) -> np.ndarray:
        """(n,) ``|k1 - k2| / (|k1| + |k2|)``: 0 at umbilics, 1 where one curvature vanishes."""
        return np.abs(self.k1 - self.k2) / np.maximum(np.abs(self.k1) + np.abs(self.k2), 1e-300)


def tangent_frames(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal tangent frames ``(e1, e2)`` with ``e2 = n x e1`` for unit normals (n, 3)."""
    n = normals
    a = np.zeros_like(n)
    idx = np.argmin(np.abs(n), axis=1)
    a[np.arange(len(n)), idx] = 1.0
    e1 = np.cross(n, a)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(n, e1)
    return e1, e2


def principal_curvature(
    V, F, topo: MeshTopology | None = None, *, passes: int = 2, chunk: int = 2048
) -> Curvature:
    """Principal curvatures and directions by the 1-ring quadratic fit with normals.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    topo : MeshTopology, optional
        Reused when given (normals and adjacency are taken from it).
    passes : int
        Fits done; after each but the last, every vertex normal is replaced by the normal
        of its fitted height function, which sharpens the next fit's normal constraints.
    chunk : int
        Vertices fitted per batch (bounds memory on large meshes).

    Returns
    -------
    Curvature
    """
    if topo is None:
        topo = MeshTopology(np.asarray(V, float), np.asarray(F, np.int64))
    N = topo.vertex_normals
    for _ in range(passes - 1):
        N = _fit(topo, N, chunk)[4]
    k1, k2, d1, d2, N = _fit(topo, N, chunk)
    return Curvature(k1=k1, k2=k2, d1=d1, d2=d2, normals=N)


def _fit(topo: MeshTopology, N: np.ndarray, chunk: int):
    """One batched fit with normals ``N``; returns k1, k2, d1, d2 and the fitted normals."""
    V = topo.V
    e1, e2 = tangent_frames(N)
    A = topo.adjacency
    indptr, nbr = A.indptr, A.indices
    n = len(V)
    k1 = np.empty(n)
    k2 = np.empty(n)
    d1 = np.empty((n, 3))
    Nfit = np.empty((n, 3))
    for s in range(0, n, chunk):
        t = min(n, s + chunk)
        lo, hi = indptr[s], indptr[t]
        cnt = np.diff(indptr[s : t + 1])
        rows = np.repeat(np.arange(s, t), cnt)
        cols = nbr[lo:hi]
        seg = indptr[s:t] - lo
        d = V[cols] - V[rows]
        # per-vertex length scale makes the height and slope equations comparable
        h = np.add.reduceat(np.sqrt(np.einsum("pd,pd->p", d, d)), seg) / cnt
        d /= h[rows - s, None]
        E1, E2, Nn = e1[rows], e2[rows], N[rows]
        x = np.einsum("pd,pd->p", d, E1)
        y = np.einsum("pd,pd->p", d, E2)
        z = np.einsum("pd,pd->p", d, Nn)
        nj = N[cols]
        nz = np.maximum(np.einsum("pd,pd->p", nj, Nn), 0.2)
        gx = -np.einsum("pd,pd->p", nj, E1) / nz
        gy = -np.einsum("pd,pd->p", nj, E2) / nz
        # normal equations of the rows (x^2, xy, y^2, x, y | z), (2x, y, 0, 1, 0 | gx),
        # (0, x, 2y, 0, 1 | gy) for the unknowns (a, b, c, d, e), summed per vertex
        xx, xy, yy = x * x, x * y, y * y
        cols_ = [
            xx * xx + 4 * xx,  # aa
            xx * xy + 2 * xy,  # ab
            xx * yy,  # ac
            xx * x + 2 * x,  # ad
            xx * y,  # ae
            xy * xy + yy + xx,  # bb
            xy * yy + 2 * xy,  # bc
            xy * x + y,  # bd
            xy * y + x,  # be
            yy * yy + 4 * yy,  # cc
            yy * x,  # cd
            yy * y + 2 * y,  # ce
            xx + 1.0,  # dd
            xy,  # de
            yy + 1.0,  # ee
            xx * z + 2 * x * gx,  # r_a
            xy * z + y * gx + x * gy,  # r_b
            yy * z + 2 * y * gy,  # r_c
            x * z + gx,  # r_d
            y * z + gy,  # r_e
        ]
        P = np.empty((len(x), len(cols_)))
        for q, col in enumerate(cols_):
            P[:, q] = col
        S = np.add.reduceat(P, seg, axis=0)
        iu = [(0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 1), (1, 2), (1, 3), (1, 4), (2, 2), (2, 3), (2, 4), (3, 3), (3, 4), (4, 4)]
        M = np.empty((t - s, 5, 5))
        for q, (i, j) in enumerate(iu):
            M[:, i, j] = S[:, q]
            M[:, j, i] = S[:, q]
        M += 1e-9 * np.eye(5)
        a, b, c, dd, ee = np.linalg.solve(M, S[:, 15:, None])[..., 0].T
        # shape operator S = I^-1 II of z = h(x, y) at the origin, closed form for 2x2
        w = -1.0 / np.sqrt(1.0 + dd * dd + ee * ee)
        I11, I12, I22 = 1 + dd * dd, dd * ee, 1 + ee * ee
        L11, L12, L22 = 2 * a * w, b * w, 2 * c * w
        det = I11 * I22 - I12 * I12
        S11 = (I22 * L11 - I12 * L12) / det
        S12 = (I22 * L12 - I12 * L22) / det
        S21 = (I11 * L12 - I12 * L11) / det
        S22 = (I11 * L22 - I12 * L12) / det
        half = 0.5 * (S11 + S22)
        disc = np.sqrt(np.maximum(0.25 * (S11 - S22) ** 2 + S12 * S21, 0.0))
        kmax, kmin = half + disc, half - disc
        # eigenvector of kmax in parameter space: the better conditioned of two candidates
        va = np.stack([S12, kmax - S11], axis=1)
        vb = np.stack([kmax - S22, S21], axis=1)
        na, nb = (va**2).sum(1), (vb**2).sum(1)
        wv = np.where((na >= nb)[:, None], va, vb)
        iso = np.maximum(na, nb) < 1e-30
        wv[iso] = (1.0, 0.0)
        k1[s:t] = kmax / h
        k2[s:t] = kmin / h
        E1s, E2s, Ns = e1[s:t], e2[s:t], N[s:t]
        t3 = wv[:, :1] * (E1s + dd[:, None] * Ns) + wv[:, 1:] * (E2s + ee[:, None] * Ns)
        t3 -= (t3 * Ns).sum(1, keepdims=True) * Ns
        d1[s:t] = t3 / np.linalg.norm(t3, axis=1, keepdims=True)
        nf = Ns - dd[:, None] * E1s - ee[:, None] * E2s
        Nfit[s:t] = nf / np.linalg.norm(nf, axis=1, keepdims=True)
    d2 = np.cross(N, d1)
    return k1, k2, d1, d2, Nfit
