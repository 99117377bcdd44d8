"""Principal curvatures and directions per vertex (paper section 4).

A quadratic height function ``h(x, y) = a x^2 + b x y + c y^2 + d x + e y`` is fitted in
each vertex's tangent frame to its 1-ring: the ring vertices' heights *and* their normals
(the adjacent-normal constraints of Goldfeather and Interrante 2004) are least-squares
constraints. The shape operator of the fitted surface at the vertex gives the principal
curvatures and directions. All vertices are fitted at once, in batches of a few thousand
whose arrays stay in cache: the rings in a padded slot layout, the normal equations formed
from 25 ring sums of monomials and solved as 5x5 LDL^T factorisations side by side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeseam.mesh_topology import MeshTopology, cross, row_norm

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
    e1 = cross(n, a)
    e1 /= row_norm(e1)[:, None]
    e2 = cross(n, e1)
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
        Vertices whose 1-ring sums are formed per batch (bounds memory on large meshes
        and keeps each batch's arrays in cache).

    Returns
    -------
    Curvature
    """
    if topo is None:
        topo = MeshTopology(np.asarray(V, float), np.asarray(F, np.int64))
    ring = _Rings(topo)
    N = topo.vertex_normals
    for _ in range(passes - 1):
        N = _fit(topo, ring, N, chunk, normals_only=True)[4]
    k1, k2, d1, d2, N = _fit(topo, ring, N, chunk)
    return Curvature(k1=k1, k2=k2, d1=d1, d2=d2, normals=N)


class _Rings:
    """The 1-rings of all vertices in a padded layout (shared by the fit passes).

    Slot ``k`` of vertex ``v`` holds its ``k``-th ring neighbour for ``k < D``; a vertex
    with fewer neighbours has itself in its remaining slots, which contribute nothing to
    the fit (a zero offset and the centre's own normal). The sums over the ring are then
    sums over the slot axis. Neighbours beyond slot ``D`` (only at vertices of unusually
    high degree) are kept as a list of (centre, neighbour) pairs.

    Attributes
    ----------
    slots : (D, n) int, the ring neighbours (or the vertex itself)
    count : (n,) int, the ring sizes
    h : (n,) float, per-vertex length scale: the mean distance to the ring
    extra_rows, extra_cols : (q,) int, the (centre, neighbour) pairs beyond slot D
    """

    def __init__(self, topo: MeshTopology, max_slots: int = 12):
        A = topo.adjacency
        indptr, cols = A.indptr, A.indices
        n = topo.n_vertices
        cnt = np.diff(indptr)
        rows = np.repeat(np.arange(n), cnt)
        slot = np.arange(len(cols)) - indptr[rows]
        # D covers the ring of nearly every vertex; padding costs D * n entries
        D = int(cnt.max())
        if D > max_slots:
            D = max(max_slots, int(np.percentile(cnt, 99)))
        main = slot < D
        self.slots = np.tile(np.arange(n), (D, 1))
        self.slots[slot[main], rows[main]] = cols[main]
        self.count = cnt
        self.extra_rows, self.extra_cols = rows[~main], cols[~main]
        # per-vertex length scale (mean distance to the ring) makes the height and slope
        # equations comparable
        e, ln = topo.edges, topo.edge_lengths
        self.h = (np.bincount(e[:, 0], ln, minlength=n) + np.bincount(e[:, 1], ln, minlength=n)) / cnt


def _monomials(x, y, z, gx, gy, P) -> None:
    """Write the 25 monomials whose ring sums make up the normal equations into ``P[q]``."""
    xx, xy, yy = P[9], P[10], P[11]
    np.multiply(x, x, out=xx)
    np.multiply(x, y, out=xy)
    np.multiply(y, y, out=yy)
    np.multiply(xx, xx, out=P[0])  # x^4
    np.multiply(xx, xy, out=P[1])  # x^3 y
    np.multiply(xx, yy, out=P[2])  # x^2 y^2
    np.multiply(xy, yy, out=P[3])  # x y^3
    np.multiply(yy, yy, out=P[4])  # y^4
    np.multiply(xx, x, out=P[5])  # x^3
    np.multiply(xx, y, out=P[6])  # x^2 y
    np.multiply(xy, y, out=P[7])  # x y^2
    np.multiply(yy, y, out=P[8])  # y^3
    P[12], P[13] = x, y
    np.multiply(xx, z, out=P[14])  # x^2 z
    np.multiply(xy, z, out=P[15])  # x y z
    np.multiply(yy, z, out=P[16])  # y^2 z
    np.multiply(x, z, out=P[17])  # x z
    np.multiply(y, z, out=P[18])  # y z
    np.multiply(x, gx, out=P[19])  # x gx
    np.multiply(y, gx, out=P[20])  # y gx
    np.multiply(x, gy, out=P[21])  # x gy
    np.multiply(y, gy, out=P[22])  # y gy
    P[23], P[24] = gx, gy


def _local(d, nj, E1, E2, Nc, h):
    """Ring offsets ``d`` (3, ...) scaled by ``1 / h`` and ring normals ``nj`` (3, ...) in the
    centre frames ``E1, E2, Nc`` (3, ...): returns x, y, z and the slopes gx, gy."""

    def dot(a, b):
        out = a[0] * b[0]
        out += a[1] * b[1]
        out += a[2] * b[2]
        return out

    x, y, z = dot(d, E1) / h, dot(d, E2) / h, dot(d, Nc) / h
    nz = np.maximum(dot(nj, Nc), 0.2)
    gx = dot(nj, E1)
    gx /= nz
    np.negative(gx, out=gx)
    gy = dot(nj, E2)
    gy /= nz
    np.negative(gy, out=gy)
    return x, y, z, gx, gy


def _fit(topo: MeshTopology, ring: _Rings, N: np.ndarray, chunk: int, normals_only: bool = False):
    """One batched fit with normals ``N``; returns k1, k2, d1, d2 and the fitted normals.

    Each batch of ``chunk`` vertices is carried from the ring sums to the curvatures in
    one go, so that its arrays stay in cache however large the mesh. With
    ``normals_only`` only the fitted normals are computed (the others are None).
    """
    e1, e2 = tangent_frames(N)
    VT, NT = np.ascontiguousarray(topo.V.T), np.ascontiguousarray(N.T)
    E1T, E2T = np.ascontiguousarray(e1.T), np.ascontiguousarray(e2.T)
    slots, h, cnt = ring.slots, ring.h, ring.count.astype(float)
    r, c = ring.extra_rows, ring.extra_cols
    n = len(N)
    k1, k2 = np.empty(n), np.empty(n)
    d1T, NfitT = np.empty((3, n)), np.empty((3, n))
    P = np.empty((len(slots), 25, min(chunk, n)))
    S = np.empty((25, min(chunk, n)))
    for s in range(0, n, chunk):
        t = min(n, s + chunk)
        k = t - s
        sl = slots[:, s:t]
        E1, E2, Nc = E1T[:, s:t], E2T[:, s:t], NT[:, s:t]
        d = np.take(VT, sl, axis=1) - VT[:, None, s:t]  # (3, D, k); zero in the padding slots
        loc = _local(d, np.take(NT, sl, axis=1), E1[:, None], E2[:, None], Nc[:, None], h[s:t])
        Pk, Sk = P[:, :, :k], S[:, :k]
        _monomials(*loc, Pk.transpose(1, 0, 2))
        Pk.sum(0, out=Sk)
        lo, hi = np.searchsorted(r, (s, t))
        if hi > lo:  # ring neighbours beyond the slots
            re, ce = r[lo:hi], c[lo:hi]
            loc = _local((topo.V[ce] - topo.V[re]).T, NT[:, ce], E1T[:, re], E2T[:, re], NT[:, re], h[re])
            Pe = np.empty((25, hi - lo))
            _monomials(*loc, Pe)
            first = np.r_[0, np.flatnonzero(re[1:] != re[:-1]) + 1]
            Sk[:, re[first] - s] += np.add.reduceat(Pe, first, axis=1)
        a, b, c2, dd, ee = _solve_normal_equations(Sk, cnt[s:t])
        nf = Nc - dd * E1 - ee * E2
        NfitT[:, s:t] = nf / np.sqrt((nf * nf).sum(0))
        if normals_only:
            continue
        # shape operator S = I^-1 II of z = h(x, y) at the origin, closed form for 2x2
        w = -1.0 / np.sqrt(1.0 + dd * dd + ee * ee)
        I11, I12, I22 = 1 + dd * dd, dd * ee, 1 + ee * ee
        L11, L12, L22 = 2 * a * w, b * w, 2 * c2 * w
        det = I11 * I22 - I12 * I12
        S11 = (I22 * L11 - I12 * L12) / det
        S12 = (I22 * L12 - I12 * L22) / det
        S21 = (I11 * L12 - I12 * L11) / det
        S22 = (I11 * L22 - I12 * L12) / det
        half = 0.5 * (S11 + S22)
        disc = np.sqrt(np.maximum(0.25 * (S11 - S22) ** 2 + S12 * S21, 0.0))
        kmax, kmin = half + disc, half - disc
        # eigenvector of kmax in parameter space: the better conditioned of two candidates
        va0, va1 = S12, kmax - S11
        vb0, vb1 = kmax - S22, S21
        na, nb = va0 * va0 + va1 * va1, vb0 * vb0 + vb1 * vb1
        use_a = na >= nb
        w0, w1 = np.where(use_a, va0, vb0), np.where(use_a, va1, vb1)
        iso = np.maximum(na, nb) < 1e-30
        w0[iso], w1[iso] = 1.0, 0.0
        hs = h[s:t]
        k1[s:t] = kmax / hs
        k2[s:t] = kmin / hs
        t3 = w0 * (E1 + dd * Nc) + w1 * (E2 + ee * Nc)
        t3 -= (t3 * Nc).sum(0) * Nc
        d1T[:, s:t] = t3 / np.sqrt((t3 * t3).sum(0))
    if normals_only:
        return None, None, None, None, np.ascontiguousarray(NfitT.T)
    d1 = np.ascontiguousarray(d1T.T)
    d2 = cross(N, d1)
    return k1, k2, d1, d2, np.ascontiguousarray(NfitT.T)


def _solve_normal_equations(S: np.ndarray, cnt: np.ndarray):
    """The fit's coefficients (a, b, c, d, e), each (k,), from the ring sums ``S`` (25, k).

    The normal equations of the rows ``(x^2, xy, y^2, x, y | z)``, ``(2x, y, 0, 1, 0 | gx)``
    and ``(0, x, 2y, 0, 1 | gy)`` summed over each ring, slightly regularised.
    """
    x4, x3y, x2y2, xy3, y4, x3, x2y, xy2, y3, x2, xy, y2, sx, sy = S[:14]
    x2z, xyz, y2z, xz, yz, xgx, ygx, xgy, ygy, sgx, sgy = S[14:]
    m = {
        (0, 0): x4 + 4 * x2,
        (1, 0): x3y + 2 * xy,
        (2, 0): x2y2,
        (3, 0): x3 + 2 * sx,
        (4, 0): x2y,
        (1, 1): x2y2 + y2 + x2,
        (2, 1): xy3 + 2 * xy,
        (3, 1): x2y + sy,
        (4, 1): xy2 + sx,
        (2, 2): y4 + 4 * y2,
        (3, 2): xy2,
        (4, 2): y3 + 2 * sy,
        (3, 3): x2 + cnt,
        (4, 3): xy,
        (4, 4): y2 + cnt,
    }
    for i in range(5):
        m[i, i] += 1e-9
    rhs = [x2z + 2 * xgx, xyz + ygx + xgy, y2z + 2 * ygy, xz + sgx, yz + sgy]
    # the symmetric positive definite 5x5 systems solved side by side: M = L D L^T
    L: dict[tuple[int, int], np.ndarray] = {}
    diag = []
    for j in range(5):
        dj = m[j, j] - sum(L[j, q] * L[j, q] * diag[q] for q in range(j)) if j else m[j, j]
        diag.append(dj)
        for i in range(j + 1, 5):
            v = m[i, j] - sum(L[i, q] * L[j, q] * diag[q] for q in range(j)) if j else m[i, j]
            L[i, j] = v / dj
    y = []
    for i in range(5):
        y.append(rhs[i] - sum(L[i, q] * y[q] for q in range(i)) if i else rhs[i])
    x: list[np.ndarray] = [np.empty(0)] * 5
    for i in reversed(range(5)):
        x[i] = y[i] / diag[i] - sum(L[q, i] * x[q] for q in range(i + 1, 5)) if i < 4 else y[i] / diag[i]
    return x
