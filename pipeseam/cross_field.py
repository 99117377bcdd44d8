"""Discrete cross-fields (4-RoSy) on a triangulation (paper section 5).

A cross-field is stored per vertex as the angle ``phi`` of its reference vector ``d`` in
the vertex's tangent frame ``(e1, e2)``. Per undirected edge ``(i, j)``, ``i < j``, the
connection angle ``rho`` is the angle, in j's frame, of i's ``e1`` carried to j's tangent
plane by the minimal rotation taking ``n_i`` to ``n_j``; carrying ``d_i`` to j then gives
the angle ``phi_i + rho`` (and ``phi_j - rho`` the other way).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from pipeseam.curvature import tangent_frames
from pipeseam.mesh_topology import MeshTopology, row_dot, take_rows

__all__ = ["FrameField", "CrossField", "wrap_angle", "misalignment"]

QUARTER = np.pi / 2


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into ``[-pi, pi)``."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def misalignment(t1: np.ndarray, t2: np.ndarray, N: int) -> np.ndarray:
    """The paper's Eq. 7: ``(1 - cos(N (t1 - t2))) / 2``, 0 aligned, 1 off by ``pi/N``."""
    return 0.5 * (1.0 - np.cos(N * (np.asarray(t1) - np.asarray(t2))))


@dataclass
class FrameField:
    """Tangent frames and the discrete connection of a mesh.

    Attributes
    ----------
    normals, e1, e2 : (n, 3) float
    rho : (E,) float, connection angle of each edge ``topo.edges[e] = (i, j)``, i to j
    """

    topo: MeshTopology
    normals: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    rho: np.ndarray

    @classmethod
    def build(cls, topo: MeshTopology, normals: np.ndarray | None = None) -> "FrameField":
        N = topo.vertex_normals if normals is None else normals
        e1, e2 = tangent_frames(N)
        i, j = topo.edges[:, 0], topo.edges[:, 1]
        ni, nj = take_rows(N, i), take_rows(N, j)
        c = row_dot(ni, nj)
        t = take_rows(e1, i)
        t = t - (row_dot(nj, t) / np.maximum(1.0 + c, 1e-12))[:, None] * (ni + nj)
        rho = np.arctan2(row_dot(t, take_rows(e2, j)), row_dot(t, take_rows(e1, j)))
        return cls(topo=topo, normals=N, e1=e1, e2=e2, rho=rho)

    def angle_of(self, vectors: np.ndarray) -> np.ndarray:
        """(n,) angles of tangent vectors (n, 3) in the vertex frames."""
        return np.arctan2(row_dot(vectors, self.e2), row_dot(vectors, self.e1))

    def vector(self, phi: np.ndarray) -> np.ndarray:
        """(n, 3) unit tangent vectors of angles ``phi`` (n,)."""
        return np.cos(phi)[:, None] * self.e1 + np.sin(phi)[:, None] * self.e2

    def transport_matrix(self, N: int, weights: np.ndarray | None = None) -> sp.csr_matrix:
        """Complex (n, n) matrix ``T`` with ``(T z)_i = sum_j w_ij exp(i N rho_ji) z_j``.

        Applied to RoSy vectors ``z = exp(i N phi)``, it sums the neighbours' directions
        carried into each vertex's frame; ``weights`` (E,) default to 1.
        """
        topo = self.topo
        n = topo.n_vertices
        w = np.exp(1j * N * self.rho)
        if weights is not None:
            w = w * weights
        # into i from j: phi_j - rho ; into j from i: phi_i + rho
        data = w[topo.adjacency_edges]
        np.conjugate(data, out=data, where=topo.adjacency_forward)
        A = topo.adjacency
        return sp.csr_matrix((data, A.indices.copy(), A.indptr.copy()), shape=(n, n))


@dataclass
class CrossField:
    """A cross-field: one reference angle per vertex, with its edge matchings.

    Attributes
    ----------
    frames : FrameField
    phi : (n,) float, reference-vector angle in each vertex frame
    """

    frames: FrameField
    phi: np.ndarray

    @property
    def theta(self) -> np.ndarray:
        """(E,) angle in [0, 2pi) from the carried ``d_i`` to ``d_j`` at j, per edge."""
        i, j = self.frames.topo.edges.T
        return (self.phi[j] - self.phi[i] - self.frames.rho) % (2 * np.pi)

    def matchings(self) -> tuple[np.ndarray, np.ndarray]:
        """Optimal matching and angle change per edge (Eqs. 4-5, quarter turns).

        Returns
        -------
        m : (E,) int in {0, 1, 2, 3}
        dtheta : (E,) float in [-pi/4, pi/4]
        """
        th = self.theta
        m = np.round(th / QUARTER).astype(np.int64)
        dth = th - m * QUARTER
        return m % 4, dth

    def singularity_index(self) -> np.ndarray:
        """(m,) int singularity index of each triangle (Eq. 6)."""
        topo = self.frames.topo
        _, dth = self.matchings()
        fe = topo.face_edges
        # sign +1 where side k of the face runs along the stored edge direction (i -> j)
        s = topo.face_edge_sign
        tot = s[:, 0] * dth[fe[:, 0]] + s[:, 1] * dth[fe[:, 1]] + s[:, 2] * dth[fe[:, 2]]
        return -np.round(tot / QUARTER).astype(np.int64)

    def count_singularities(self) -> int:
        return int(np.count_nonzero(self.singularity_index()))
