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
    V, F, topo: MeshTopology | None = None, *, passes: int = 2, chunk: int = 65536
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
        rows = np.repeat(np.arange(s, t), np.diff(indptr[s : t + 1]))
        cols = nbr[lo:hi]
        d = V[cols] - V[rows]
        # per-vertex length scale makes the height and slope equations comparable
        seg = indptr[s:t] - lo
        dist = np.linalg.norm(d, axis=1)
        h = np.add.reduceat(dist, seg) / np.diff(indptr[s : t + 1])
        hr = h[rows - s]
        E1, E2, Nn = e1[rows], e2[rows], N[rows]
        x = (d * E1).sum(1) / hr
        y = (d * E2).sum(1) / hr
        z = (d * Nn).sum(1) / hr
        nj = N[cols]
        nx = (nj * E1).sum(1)
        ny = (nj * E2).sum(1)
        nz = np.maximum((nj * Nn).sum(1), 0.2)
        gx, gy = -nx / nz, -ny / nz
        zero = np.zeros_like(x)
        one = np.ones_like(x)
        # three equations per neighbour, unknowns (a, b, c, d, e)
        rows_eq = np.stack(
            [
                np.stack([x * x, x * y, y * y, x, y], axis=1),
                np.stack([2 * x, y, zero, one, zero], axis=1),
                np.stack([zero, x, 2 * y, zero, one], axis=1),
            ],
            axis=1,
        )  # (p, 3, 5)
        rhs = np.stack([z, gx, gy], axis=1)  # (p, 3)
        AtA = np.einsum("pki,pkj->pij", rows_eq, rows_eq)
        Atb = np.einsum("pki,pk->pi", rows_eq, rhs)
        M = np.add.reduceat(AtA, seg, axis=0)
        r = np.add.reduceat(Atb, seg, axis=0)
        M += 1e-9 * np.eye(5)
        p = np.linalg.solve(M, r[..., None])[..., 0]
        a, b, c, dd, ee = p.T
        # shape operator of z = h(x, y) at the origin: II v = k I v
        w = 1.0 / np.sqrt(1.0 + dd * dd + ee * ee)
        I = np.stack([np.stack([1 + dd * dd, dd * ee], -1), np.stack([dd * ee, 1 + ee * ee], -1)], -2)
        II = -w[:, None, None] * np.stack([np.stack([2 * a, b], -1), np.stack([b, 2 * c], -1)], -2)
        L = np.linalg.cholesky(I)
        Li = np.linalg.inv(L)
        C = Li @ II @ np.swapaxes(Li, -1, -2)
        C = 0.5 * (C + np.swapaxes(C, -1, -2))
        lam, vec = np.linalg.eigh(C)  # ascending
        wv = np.swapaxes(Li, -1, -2) @ vec  # parameter-space directions
        k1[s:t] = lam[:, 1] / h
        k2[s:t] = lam[:, 0] / h
        w1 = wv[:, :, 1]
        E1s, E2s, Ns = e1[s:t], e2[s:t], N[s:t]
        t3 = w1[:, :1] * (E1s + dd[:, None] * Ns) + w1[:, 1:] * (E2s + ee[:, None] * Ns)
        t3 -= (t3 * Ns).sum(1, keepdims=True) * Ns
        d1[s:t] = t3 / np.linalg.norm(t3, axis=1, keepdims=True)
        nf = Ns - dd[:, None] * E1s - ee[:, None] * E2s
        Nfit[s:t] = nf / np.linalg.norm(nf, axis=1, keepdims=True)
    d2 = np.cross(N, d1)
    return k1, k2, d1, d2, Nfit
