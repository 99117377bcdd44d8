"""Mesh topology of a triangulated face: edges, adjacency, normals, boundary loops.

Everything here is vectorised numpy over ``(V, F)`` arrays; :func:`validate_mesh`
is the one place where bad input is rejected with a :class:`~pipeseam.errors.MeshError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from pipeseam.errors import MeshError

__all__ = ["MeshTopology", "validate_mesh", "boundary_loops"]


def _as_arrays(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    try:
        V = np.asarray(vertices)
    except Exception as exc:  # ragged lists and the like
        raise MeshError(f"vertices cannot be read as an array: {exc}") from None
    try:
        F = np.asarray(faces)
    except Exception as exc:
        raise MeshError(f"faces cannot be read as an array: {exc}") from None
    if V.ndim != 2 or V.shape[1] != 3:
        raise MeshError(f"vertices must have shape (n, 3), got {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3:
        raise MeshError(f"faces must have shape (m, 3), got {F.shape}")
    if not np.issubdtype(V.dtype, np.number) or np.issubdtype(V.dtype, np.complexfloating):
        raise MeshError(f"vertices must be real numbers, got dtype {V.dtype}")
    if F.dtype == bool or not np.issubdtype(F.dtype, np.integer):
        raise MeshError(f"faces must have an integer dtype, got {F.dtype}")
    if len(V) < 3 or len(F) < 1:
        raise MeshError(f"mesh is empty: {len(V)} vertices, {len(F)} faces")
    return V.astype(np.float64, copy=False), F.astype(np.int64, copy=False)


def validate_mesh(vertices, faces, *, max_loops: int | None = 2, min_loops: int = 2):
    """Check a triangulated face and return it as ``(V float64, F int64)``.

    Parameters
    ----------
    vertices : (n, 3) array_like of float
    faces : (m, 3) array_like of int (any integer dtype)
    max_loops, min_loops : int
        Accepted number of boundary loops (an annulus by default: exactly 2).
        ``max_loops=None`` accepts any number >= ``min_loops`` (faces with holes).

    Returns
    -------
    V : (n, 3) float64
    F : (m, 3) int64, the same triangles ordered by their lowest vertex index
    topo : MeshTopology of (V, F)

    Raises
    ------
    MeshError
        Wrong shapes or dtypes, indices out of range, NaN or infinite coordinates,
        degenerate triangles, unused vertices, inconsistent orientation, non-manifold
        edges or vertices, several connected components, a handle, or a wrong number
        of boundary loops. The message names the offending element.
    """
    V, F = _as_arrays(vertices, faces)
    n = len(V)
    if not np.isfinite(V).all():
        bad = ~np.isfinite(V).all(axis=1)
        i = int(np.flatnonzero(bad)[0])
        raise MeshError(
            f"{int(bad.sum())} vertices have NaN or infinite coordinates (first: vertex {i} = {V[i]})"
        )
    lo, hi = int(F.min()), int(F.max())
    if lo < 0 or hi >= n:
        f = int(np.flatnonzero(((F < 0) | (F >= n)).any(axis=1))[0])
        raise MeshError(
            f"face indices out of range [0, {n}): face {f} = {F[f].tolist()}"
        )
    rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    if rep.any():
        f = int(np.flatnonzero(rep)[0])
        raise MeshError(f"{int(rep.sum())} degenerate triangles repeat a vertex (first: face {f} = {F[f].tolist()})")
    # triangles ordered by their lowest vertex: neighbouring triangles sit close in memory,
    # which speeds every later gather on large meshes from unordered (e.g. Delaunay) input
    key = np.minimum(np.minimum(F[:, 0], F[:, 1]), F[:, 2])
    perm = None
    if np.any(key[1:] < key[:-1]):
        perm = np.argsort(key, kind="stable")
    topo = MeshTopology(V, F if perm is None else F[perm])
    # zero-area triangles, from the geometry the topology keeps (named by input index)
    area2 = topo._double_areas
    sq = topo._face_geometry[2]
    scale2 = np.maximum(sq[0], sq[2])  # sides from corner 0
    zero = area2 <= 1e-12 * np.maximum(scale2, np.finfo(float).tiny)
    if zero.any():
        bad = np.flatnonzero(zero) if perm is None else np.sort(perm[zero])
        f = int(bad[0])
        raise MeshError(
            f"{int(zero.sum())} degenerate (zero-area) triangles (first: face {f} = {F[f].tolist()})"
        )
    used = np.zeros(n, bool)
    used[F.ravel()] = True
    if not used.all():
        i = int(np.flatnonzero(~used)[0])
        raise MeshError(f"{int((~used).sum())} vertices are not used by any triangle (first: vertex {i})")
    F = topo.F
    # edges with more than two faces, or used twice in the same direction
    he = topo.halfedges
    ecount = np.bincount(topo.halfedge_edge, minlength=len(topo.edges))
    if (ecount > 2).any():
        e = int(np.flatnonzero(ecount > 2)[0])
        raise MeshError(
            f"{int((ecount > 2).sum())} non-manifold edges are shared by more than two triangles "
            f"(first: edge {topo.edges[e].tolist()} in {int(ecount[e])} triangles)"
        )
    eh = topo.edge_halfedges
    pair = (eh >= 0).all(1)
    same = np.zeros(len(eh), bool)
    same[pair] = he[eh[pair, 0], 0] == he[eh[pair, 1], 0]
    if same.any():
        e = int(np.flatnonzero(same)[0])
        raise MeshError(
            f"triangles are not consistently oriented: edge {topo.edges[e].tolist()} is used twice in the "
            "same direction (fix the winding, e.g. trimesh.repair.fix_winding)"
        )
    nonman = topo.nonmanifold_vertices()
    if len(nonman):
        raise MeshError(
            f"{len(nonman)} non-manifold vertices join separate fans of triangles (first: vertex {int(nonman[0])})"
        )
    ncomp, labels = connected_components(topo.adjacency, directed=False)
    if ncomp > 1:
        sizes = np.bincount(labels)
        raise MeshError(
            f"mesh has {ncomp} connected components (vertex counts {sorted(sizes.tolist(), reverse=True)[:6]}); "
            "a face must be one connected piece"
        )
    nloops = len(topo.loops)
    chi = n - len(topo.edges) + len(F)
    genus2 = 2 - nloops - chi
    if genus2 != 0:
        raise MeshError(
            f"face is not a sphere with holes: Euler characteristic {chi} with {nloops} boundary loops "
            f"means {genus2 // 2} handle(s)"
        )
    if nloops < min_loops or (max_loops is not None and nloops > max_loops):
        want = f"exactly {min_loops}" if max_loops == min_loops else f"at least {min_loops}"
        sizes = [len(lp) for lp in topo.loops]
        raise MeshError(
            f"face is not an annulus: found {nloops} boundary loops (sizes {sizes}), need {want}"
            + ("; faces with holes need solve_seam(..., holes=True)" if nloops > 2 else "")
        )
    return V, F, topo


def _rowdot(a: np.ndarray) -> np.ndarray:
    """(k,) squared norms of the rows of a (k, 3) array."""
    return np.einsum("ij,ij->i", a, a)


def row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k,) dot products of the rows of two (k, 3) arrays (``(a * b).sum(1)``, faster)."""
    return np.einsum("ij,ij->i", a, b)


def row_norm(a: np.ndarray) -> np.ndarray:
    """(k,) Euclidean norms of the rows of a (k, 3) array."""
    return np.sqrt(np.einsum("ij,ij->i", a, a))


def take_rows(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``a[idx]`` for an integer index array (``np.take`` along axis 0, faster for 2-D ``a``)."""
    return np.take(a, idx, axis=0)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of two (k, 3) arrays (``np.cross``, without its temporaries)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    np.multiply(a1, b2, out=out[..., 0])
    out[..., 0] -= a2 * b1
    np.multiply(a2, b0, out=out[..., 1])
    out[..., 1] -= a0 * b2
    np.multiply(a0, b1, out=out[..., 2])
    out[..., 2] -= a1 * b0
    return out


def _coldot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k,) dot products of the columns of two (3, k) arrays."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def boundary_loops(faces: np.ndarray) -> list[np.ndarray]:
    """Ordered boundary loops of a manifold, consistently oriented triangulation.

    Parameters
    ----------
    faces : (m, 3) int

    Returns
    -------
    list of (k,) int64 arrays, each a closed vertex cycle following the triangles'
    orientation, sorted by their smallest vertex index.
    """
    F = np.asarray(faces, dtype=np.int64)
    he = np.stack([F, np.roll(F, -1, axis=1)], axis=-1).reshape(-1, 2)
    n = int(F.max()) + 1
    fwd = he[:, 0] * n + he[:, 1]
    rev = he[:, 1] * n + he[:, 0]
    return _chain_loops(he[~np.isin(fwd, rev)])


def _chain_loops(bnd: np.ndarray) -> list[np.ndarray]:
    """Chain boundary halfedges (k, 2) into closed vertex cycles."""
    if len(bnd) == 0:
        return []
    nxt = {}
    for a, b in bnd.tolist():
        if a in nxt:
            raise MeshError(f"non-manifold boundary at vertex {a}")
        nxt[a] = b
    seen: set[int] = set()
    loops = []
    for a0 in sorted(nxt):
        if a0 in seen:
            continue
        cyc = [a0]
        seen.add(a0)
        a = nxt[a0]
        while a != a0:
            if a in seen or a not in nxt:
                raise MeshError(f"boundary is not a set of simple loops near vertex {a}")
            cyc.append(a)
            seen.add(a)
            a = nxt[a]
        loops.append(np.asarray(cyc, dtype=np.int64))
    return loops


@dataclass
class MeshTopology:
    """Derived connectivity of a triangulation, computed lazily and cached.

    Attributes (all cached properties)
    ----------------------------------
    edges : (E, 2) int64, unique undirected edges with ``edges[:, 0] < edges[:, 1]``
    halfedges : (3m, 2) int64, ``F[f, k] -> F[f, (k+1) % 3]`` in face order
    halfedge_edge : (3m,) int64, undirected edge of each halfedge
    face_edges : (m, 3) int64, edge of side k (from corner k to k+1) of each face
    edge_faces : (E, 2) int64, the faces on each edge (-1 where there is none)
    adjacency : (n, n) CSR matrix of vertex neighbours (symmetric, data = 1)
    loops : list of (k,) int64 ordered boundary cycles
    """

    V: np.ndarray
    F: np.ndarray

    @property
    def n_vertices(self) -> int:
        return len(self.V)

    @cached_property
    def halfedges(self) -> np.ndarray:
        F = self.F
        he = np.empty((len(F), 3, 2), dtype=F.dtype)
        he[:, :, 0] = F
        he[:, :2, 1] = F[:, 1:]
        he[:, 2, 1] = F[:, 0]
        return he.reshape(-1, 2)

    @cached_property
    def _edge_index(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Edges, halfedge -> edge, halfedges sorted by edge, and the sorted position of
        each edge's first halfedge: from one stable sort of the halfedges' edge keys."""
        he = self.halfedges
        n = self.n_vertices
        lo = np.minimum(he[:, 0], he[:, 1])
        hi = np.maximum(he[:, 0], he[:, 1])
        key = lo * n + hi
        order = np.argsort(key, kind="stable")
        ks = key[order]
        new = np.empty(len(order), bool)
        new[:1] = True
        np.not_equal(ks[1:], ks[:-1], out=new[1:])
        ids = np.cumsum(new) - 1
        inv = np.empty(len(order), dtype=np.int64)
        inv[order] = ids
        pos = np.flatnonzero(new)
        first = order[pos]
        edges = np.stack([lo[first], hi[first]], axis=1)
        return edges, inv, order, pos

    @cached_property
    def edges(self) -> np.ndarray:
        return self._edge_index[0]

    @cached_property
    def halfedge_edge(self) -> np.ndarray:
        return self._edge_index[1]

    @cached_property
    def _halfedge_order(self) -> np.ndarray:
        """Halfedges sorted by undirected edge (the two halves of an edge are adjacent)."""
        return self._edge_index[2]

    @cached_property
    def edge_halfedges(self) -> np.ndarray:
        """(E, 2) int64: the halfedges of each edge (-1 where the edge has one; a third or
        later halfedge of a non-manifold edge is not listed)."""
        _, _, order, pos = self._edge_index  # edge e's halfedges start at sorted position pos[e]
        out = np.full((len(self.edges), 2), -1, dtype=np.int64)
        out[:, 0] = order[pos]
        nxt = pos + 1  # the second halfedge, if the next edge does not start there
        two = np.ones(len(pos), bool)
        two[:-1] = nxt[:-1] < pos[1:]
        two[-1] = nxt[-1] < len(order)
        out[two, 1] = order[nxt[two]]
        return out

    @cached_property
    def face_edges(self) -> np.ndarray:
        return self.halfedge_edge.reshape(-1, 3)

    @cached_property
    def edge_faces(self) -> np.ndarray:
        eh = self.edge_halfedges
        return np.where(eh >= 0, eh // 3, -1)

    @cached_property
    def boundary_edge_mask(self) -> np.ndarray:
        return self.edge_faces[:, 1] < 0

    @cached_property
    def _adjacency_index(self) -> tuple[sp.csr_matrix, np.ndarray]:
        """The adjacency matrix and the edge of each of its stored entries (one CSR build)."""
        n = self.n_vertices
        e = self.edges
        i = np.concatenate([e[:, 0], e[:, 1]])
        j = np.concatenate([e[:, 1], e[:, 0]])
        # edge number + 1 as the entries (exact in float64; never 0, so never dropped)
        ids = np.arange(1, len(e) + 1, dtype=np.float64)
        A = sp.coo_matrix((np.concatenate([ids, ids]), (i, j)), shape=(n, n)).tocsr()
        A.sort_indices()
        eid = A.data.astype(np.int64) - 1
        A.data = np.ones(len(eid))
        return A, eid

    @cached_property
    def adjacency(self) -> sp.csr_matrix:
        return self._adjacency_index[0]

    @cached_property
    def adjacency_edges(self) -> np.ndarray:
        """(nnz,) int64: the edge (index into ``edges``) of each stored entry of ``adjacency``,
        so that matrices on the same pattern are filled without a sort."""
        return self._adjacency_index[1]

    @cached_property
    def adjacency_forward(self) -> np.ndarray:
        """(nnz,) bool: whether each stored entry ``(i, j)`` of ``adjacency`` has ``i < j``."""
        A = self.adjacency
        r = np.repeat(np.arange(self.n_vertices), np.diff(A.indptr))
        return r < A.indices

    @cached_property
    def face_edge_sign(self) -> np.ndarray:
        """(m, 3) float: +1 where side k of a face (corner k -> k+1) runs along its stored edge
        ``edges[face_edges[f, k]]`` (from the lower vertex index to the higher), else -1."""
        F = self.F
        nxt = np.empty_like(F)
        nxt[:, :2] = F[:, 1:]
        nxt[:, 2] = F[:, 0]
        return np.where(F < nxt, 1.0, -1.0)

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        e = self.edges
        return row_norm(take_rows(self.V, e[:, 1]) - take_rows(self.V, e[:, 0]))

    @cached_property
    def mean_edge_length(self) -> float:
        return float(self.edge_lengths.mean())

    @cached_property
    def _face_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """From one pass over the triangles' sides: (m, 3) unnormalised face normals, (3, m)
        dot products of the two sides leaving each corner (``|a| |b| cos`` of its angle),
        and (3, m) squared side lengths (side k runs from corner k to corner k+1)."""
        VT = np.ascontiguousarray(self.V.T)
        P = [VT[:, self.F[:, k]] for k in range(3)]
        s = [P[1] - P[0], P[2] - P[1], P[0] - P[2]]  # side k: corner k -> k+1
        a, b = s[0], -s[2]  # corner 0 -> 1 and corner 0 -> 2
        nrm = np.empty((len(self.F), 3))
        nrm[:, 0] = a[1] * b[2] - a[2] * b[1]
        nrm[:, 1] = a[2] * b[0] - a[0] * b[2]
        nrm[:, 2] = a[0] * b[1] - a[1] * b[0]
        dots = -np.stack([_coldot(s[k], s[(k + 2) % 3]) for k in range(3)])
        sq = np.stack([_coldot(s[k], s[k]) for k in range(3)])
        return nrm, dots, sq

    @cached_property
    def _double_areas(self) -> np.ndarray:
        """(m,) twice the triangle areas."""
        return np.sqrt(_rowdot(self.face_normals_unnormalized))

    @cached_property
    def face_normals_unnormalized(self) -> np.ndarray:
        return self._face_geometry[0]

    @cached_property
    def longest_side_sq(self) -> np.ndarray:
        """(m,) squared length of each triangle's longest side."""
        sq = self._face_geometry[2]
        return np.maximum(np.maximum(sq[0], sq[1]), sq[2])

    @cached_property
    def face_areas(self) -> np.ndarray:
        return 0.5 * self._double_areas

    @cached_property
    def face_normals(self) -> np.ndarray:
        return self.face_normals_unnormalized / self._double_areas[:, None]

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """(n, 3) unit normals, weighted by the triangles' corner angles."""
        # the angle at a corner from its sides' dot product and the triangle's |cross|
        ang = np.arctan2(self._double_areas, self._face_geometry[1])
        fn = self.face_normals
        n, F = self.n_vertices, self.F
        out = np.empty((n, 3))
        for d in range(3):
            out[:, d] = np.bincount(F.ravel(), weights=(ang * fn[:, d]).T.ravel(), minlength=n)
        return out / np.sqrt(_rowdot(out))[:, None]

    @cached_property
    def loops(self) -> list[np.ndarray]:
        eh = self.edge_halfedges
        bnd = self.halfedges[eh[eh[:, 1] < 0, 0]]
        return _chain_loops(bnd)

    @cached_property
    def boundary_vertex_mask(self) -> np.ndarray:
        m = np.zeros(self.n_vertices, bool)
        for lp in self.loops:
            m[lp] = True
        return m

    @cached_property
    def cotan_weights(self) -> np.ndarray:
        """(E,) cotangent weights ``(cot a + cot b) / 2``, clamped to a small positive value."""
        # cot of the corner opposite side k (corner k -> k+1), which is corner k+2
        cot = self._face_geometry[1][[2, 0, 1]] / np.maximum(self._double_areas, 1e-300)
        w = np.bincount(self.face_edges.ravel(), weights=0.5 * cot.T.ravel(), minlength=len(self.edges))
        return np.maximum(w, 1e-3 * np.abs(w).mean())

    @cached_property
    def vertex_faces(self) -> sp.csr_matrix:
        """(n, m) CSR incidence: ``indices[indptr[v]:indptr[v+1]]`` are the triangles at v."""
        m = len(self.F)
        return sp.csr_matrix(
            (np.ones(3 * m), (self.F.ravel(), np.repeat(np.arange(m), 3))), shape=(self.n_vertices, m)
        )

    @cached_property
    def degree(self) -> np.ndarray:
        return np.diff(self.adjacency.indptr)

    def nonmanifold_vertices(self) -> np.ndarray:
        """Vertices whose incident triangles form more than one fan (edges must be manifold).

        Corners are chained around their vertex (corner at v in f -> the corner at v in the
        triangle across f's edge leaving v). A vertex has ``degree - corners`` open fans, so
        two or more of them make it non-manifold; otherwise the chain is walked from the
        start of its open fan (or any corner) and must reach all of the vertex's corners.
        """
        F = self.F
        n = self.n_vertices
        m3 = 3 * len(F)
        eh = self.edge_halfedges
        both = eh[eh[:, 1] >= 0]
        c = np.arange(m3)
        # the next corner of the same triangle, where the twin of a halfedge ends
        after = c.reshape(-1, 3)[:, [1, 2, 0]].ravel()
        nxt = c.copy()
        nxt[both[:, 0]] = after[both[:, 1]]
        nxt[both[:, 1]] = after[both[:, 0]]
        Fr = F.ravel()
        corners = np.bincount(Fr, minlength=n)
        bad = (self.degree - corners) > 1
        start = np.empty(n, np.int64)
        start[Fr] = c
        has_pred = np.zeros(m3, bool)
        has_pred[nxt[nxt != c]] = True
        first = np.flatnonzero(~has_pred)  # the first corner of each open fan
        start[Fr[first]] = first
        v = np.flatnonzero(~bad & (corners > 0))
        cur = s0 = start[v]
        seen = np.minimum(corners, 1)
        for _ in range(int(corners.max())):  # no walk is longer than its vertex's corners
            nc = nxt[cur]
            go = (nc != cur) & (nc != s0)
            v, cur, s0 = v[go], nc[go], s0[go]
            if len(v) == 0:
                break
            seen[v] += 1
        bad |= seen != corners
        return np.flatnonzero(bad)
