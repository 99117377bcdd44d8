"""Cross-field smoothing (paper Alg. 1) and boundary-aligned initialisation (Alg. 2).

Both work on RoSy representation vectors ``z = exp(4 i phi)`` (Eq. 8), which do not
depend on which of the four cross vectors is the reference one, so no integer matching
enters the averaging. Sweeps are Jacobi sweeps over all vertices at once (one sparse
matrix-vector product each).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from scipy.sparse.linalg import splu

from pipeseam.cross_field import CrossField, FrameField

__all__ = ["SmoothingResult", "smooth_cross_field", "boundary_aligned_field", "polish_cross_field"]


@dataclass
class SmoothingResult:
    """Outcome of :func:`smooth_cross_field`.

    Attributes
    ----------
    field : CrossField
    sweeps : int, sweeps done
    singularities : list of int, singular triangle count before each sweep and after the last
    """

    field: CrossField
    sweeps: int
    singularities: list[int] = field(default_factory=list)

    @property
    def singularity_free(self) -> bool:
        return self.singularities[-1] == 0


def _sweep(T, phi: np.ndarray, self_weight: float = 0.0) -> np.ndarray:
    z = np.exp(4j * phi)
    s = T @ z + self_weight * z
    bad = np.abs(s) < 1e-12
    out = np.angle(s) / 4.0
    out[bad] = phi[bad]
    return out


def smooth_cross_field(cf: CrossField, max_sweeps: int = 5) -> SmoothingResult:
    """Smooth until no triangle is singular, at most ``max_sweeps`` sweeps (section 6.1, step 4).

    Each sweep sets every vertex's cross to the normalised sum of its 1-ring neighbours'
    RoSy vectors carried into its frame (Alg. 1), then the matchings are recomputed.
    """
    T = cf.frames.transport_matrix(4)
    phi = cf.phi.copy()
    hist = [CrossField(cf.frames, phi).count_singularities()]
    sweeps = 0
    while hist[-1] and sweeps < max_sweeps:
        phi = _sweep(T, phi)
        sweeps += 1
        hist.append(CrossField(cf.frames, phi).count_singularities())
    return SmoothingResult(CrossField(cf.frames, phi), sweeps, hist)


def polish_cross_field(
    cf: CrossField, data_phi: np.ndarray, weight: np.ndarray, iterations: int = 10, fidelity: float = 1.0
) -> CrossField:
    """Average out per-vertex noise while staying close to the data (accuracy pass).

    Fixed-point iterations of ``z_i = normalise(fidelity * w_i * z0_i + sum_j T_ij z_j)``
    with ``z0 = exp(4 i data_phi)`` and confidence weights ``w`` (e.g. curvature anisotropy
    times vertex degree). Used after the field is singularity-free; singularity-free
    fields stay so in practice, and the caller checks.
    """
    topo = cf.frames.topo
    cw = topo.cotan_weights
    T = cf.frames.transport_matrix(4, cw / cw.mean())
    z0 = fidelity * weight * np.exp(4j * data_phi)
    phi = cf.phi.copy()
    for _ in range(iterations):
        s = T @ np.exp(4j * phi) + z0
        ok = np.abs(s) > 1e-12
        phi = np.where(ok, np.angle(s) / 4.0, phi)
    return CrossField(cf.frames, phi)


def boundary_aligned_field(frames: FrameField, loops: list[np.ndarray]) -> CrossField:
    """Cross-field initialised from the boundary loops and propagated inwards (Alg. 2).

    Boundary vertices take the loop tangent as reference vector; then, level by level of
    graph distance from the boundary (the narrow band), each vertex takes the normalised
    sum of the RoSy vectors of its already initialised neighbours.
    """
    topo = frames.topo
    V = topo.V
    n = topo.n_vertices
    phi = np.zeros(n)
    known = np.zeros(n, bool)
    for lp in loops:
        t = V[np.roll(lp, -1)] - V[np.roll(lp, 1)]
        tt = t - (t * frames.normals[lp]).sum(1, keepdims=True) * frames.normals[lp]
        phi[lp] = np.arctan2((tt * frames.e2[lp]).sum(1), (tt * frames.e1[lp]).sum(1))
        known[lp] = True
    src = np.flatnonzero(known)
    level = dijkstra(topo.adjacency, directed=False, unweighted=True, indices=src, min_only=True)
    level = np.where(np.isfinite(level), level, -1).astype(np.int64)
    T = frames.transport_matrix(4).tocsr()
    z = np.where(known, np.exp(4j * phi), 0.0)
    for L in range(1, int(level.max()) + 1):
        idx = np.flatnonzero(level == L)
        if len(idx) == 0:
            continue
        s = T[idx] @ z
        z[idx] = s / np.maximum(np.abs(s), 1e-300)
    phi = np.angle(z) / 4.0
    return CrossField(frames, phi)


def harmonic_cross_field(cf: CrossField, fixed: np.ndarray) -> CrossField:
    """The smoothest cross-field that keeps the crosses at ``fixed`` vertices (global solve).

    Minimises ``sum_ij w_ij |z_i - exp(4 i rho_ji) z_j|^2`` (cotangent weights ``w``) over the free vertices' RoSy vectors
    with the fixed ones as Dirichlet data: the converged limit of Alg. 1 sweeps with those
    vertices held. Used after the boundary-aligned initialisation, whose front-by-front
    propagation depends on the triangulation; the global solve does not.

    Parameters
    ----------
    cf : CrossField
    fixed : (n,) bool
    """
    T = cf.frames.transport_matrix(4, cf.frames.topo.cotan_weights)
    deg = np.asarray(abs(T).sum(axis=1)).ravel()
    L = (sp.diags(deg) - T).tocsr()
    free = np.flatnonzero(~fixed)
    if len(free) == 0:
        return cf
    z = np.exp(4j * cf.phi)
    rhs = -(L[free][:, fixed] @ z[fixed])
    lu = splu(L[free][:, free].tocsc(), permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
    zf = lu.solve(rhs.astype(complex))
    phi = cf.phi.copy()
    ok = np.abs(zf) > 1e-12
    phi[free[ok]] = np.angle(zf[ok]) / 4.0
    return CrossField(cf.frames, phi)
