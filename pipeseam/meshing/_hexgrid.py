"""Structured grids of pipe walls and the hexahedra built on them (numpy only).

The quad mesh of a seamed pipe wall (the transfinite patches of its faces, conforming
across the faces of a run) is a topological cylinder grid: :func:`cylinder_rings`
recovers its rings of nodes (around) in order along the axis from the quads alone.
On those rings the hexahedra of a hollow pipe are layers between the outer ring and its
foot on the inner wall (:func:`layered_hexes`); those of a solid rod are an O-grid per
ring swept along the axis (:class:`OGrid`): a central (m1 x m2) block and four blocks
around it.  :func:`hex_corner_sj` measures the scaled Jacobian at the eight corners.

gmsh hexahedron node order (element type 5): nodes 0-3 one face, 4-7 the opposite face,
node ``i + 4`` across from node ``i``; positive when ``(x1 - x0) x (x3 - x0)`` points
towards ``x4 - x0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["GridError", "OGrid", "boundary_loops", "cylinder_rings", "hex_corner_sj",
           "hex_volumes", "layered_hexes", "map_template", "ogrid_template", "orient_hexes",
           "quad_components", "quad_corner_ratio"]

#: Corner i of a hexahedron and its three edge neighbours, ordered so that the triple
#: product is positive on a positively oriented element.
_CORNERS = np.array([[0, 1, 3, 4], [1, 2, 0, 5], [2, 3, 1, 6], [3, 0, 2, 7],
                     [4, 7, 5, 0], [5, 4, 6, 1], [6, 5, 7, 2], [7, 6, 4, 3]])


class GridError(ValueError):
    """The quads are not a cylinder grid (the reason is the message)."""


def quad_components(quads: np.ndarray) -> list[np.ndarray]:
    """Row indices of the quads in each edge-connected component."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    q = np.asarray(quads, dtype=np.int64).reshape(-1, 4)
    if not len(q):
        return []
    e = np.sort(np.stack([q, np.roll(q, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    _, inv = np.unique(e, axis=0, return_inverse=True)
    inv = inv.ravel()
    owner = np.repeat(np.arange(len(q)), 4)
    g = coo_matrix((np.ones(len(inv)), (owner, inv + len(q))),
                   shape=(len(q) + inv.max() + 1,) * 2)
    _, lab = connected_components(g, directed=False)
    lab = lab[:len(q)]
    return [np.flatnonzero(lab == c) for c in np.unique(lab)]


def _edge_map(q: np.ndarray) -> dict[tuple[int, int], list[int]]:
    out: dict[tuple[int, int], list[int]] = {}
    for r, quad in enumerate(q.tolist()):
        for k in range(4):
            a, b = quad[k], quad[(k + 1) % 4]
            out.setdefault((a, b) if a < b else (b, a), []).append(r)
    return out


def boundary_loops(quads: np.ndarray) -> list[list[int]]:
    """The closed loops of boundary edges (edges of one quad), each as ordered nodes.

    Raises
    ------
    GridError
        An edge shared by more than two quads, or a boundary node on more than two
        boundary edges (the boundary is not a set of simple loops).
    """
    q = np.asarray(quads, dtype=np.int64).reshape(-1, 4)
    em = _edge_map(q)
    if any(len(v) > 2 for v in em.values()):
        raise GridError("an edge is shared by more than two quads")
    nbr: dict[int, list[int]] = {}
    for (a, b), v in em.items():
        if len(v) == 1:
            nbr.setdefault(a, []).append(b)
            nbr.setdefault(b, []).append(a)
    if any(len(v) != 2 for v in nbr.values()):
        raise GridError("the boundary is not a set of simple loops")
    loops, seen = [], set()
    for start in nbr:
        if start in seen:
            continue
        loop, prev, cur = [start], None, start
        seen.add(start)
        while True:
            a, b = nbr[cur]
            nxt = b if a == prev else a
            if nxt == start:
                break
            loop.append(nxt)
            seen.add(nxt)
            prev, cur = cur, nxt
        loops.append(loop)
    return loops


def cylinder_rings(quads: np.ndarray, start: list[int] | None = None) -> np.ndarray:
    """The rings of a cylinder grid of quads: ``(n_rings, n_around)`` node ids.

    Row 0 is one boundary loop (``start``, in its order, if given: it must be one of
    the two loops), the last row the other; ``rings[j + 1, i]`` is the node across a
    quad from ``rings[j, i]``.

    Raises
    ------
    GridError
        Not two boundary loops, or the quads are not a grid of rings (a node of valence
        other than 4 inside, loops of different lengths, quads left over).
    """
    q = np.asarray(quads, dtype=np.int64).reshape(-1, 4)
    loops = boundary_loops(q)
    if len(loops) != 2:
        raise GridError(f"{len(loops)} boundary loops, not 2")
    if start is not None:
        keys = [set(lp) for lp in loops]
        if set(start) not in keys:
            raise GridError("the start ring is not a boundary loop")
        other = loops[1 - keys.index(set(start))]
        ring = list(start)
    else:
        ring, other = loops
    if len(ring) != len(other):
        raise GridError(f"boundary loops of {len(ring)} and {len(other)} nodes")
    em = _edge_map(q)
    used = np.zeros(len(q), dtype=bool)
    quads_l = q.tolist()
    n = len(ring)
    rings = [ring]
    target = set(other)
    while True:
        nxt = [-1] * n
        moved = 0
        for i in range(n):
            a, b = ring[i], ring[(i + 1) % n]
            cand = [r for r in em.get((a, b) if a < b else (b, a), ()) if not used[r]]
            if not cand:
                continue
            if len(cand) > 1:
                raise GridError("an edge of a ring has two unused quads")
            r = cand[0]
            used[r] = True
            moved += 1
            quad = quads_l[r]
            pa, pb = quad.index(a), quad.index(b)
            across_a = quad[(pa + 1) % 4] if quad[(pa + 3) % 4] == b else quad[(pa + 3) % 4]
            across_b = quad[(pb + 1) % 4] if quad[(pb + 3) % 4] == a else quad[(pb + 3) % 4]
            for k, v in ((i, across_a), ((i + 1) % n, across_b)):
                if nxt[k] not in (-1, v):
                    raise GridError("a node inside the wall is not of valence 4")
                nxt[k] = v
        if moved == 0:
            break
        if moved != n or len(set(nxt)) != n:
            raise GridError("the quads are not a grid of rings")
        ring = nxt
        rings.append(ring)
    if set(ring) != target or not used.all():
        raise GridError("the walk from one boundary loop does not end on the other")
    return np.asarray(rings, dtype=np.int64)


def layered_hexes(grid: np.ndarray) -> np.ndarray:
    """Hexahedra of a layered tube: ``grid[j, i, k]`` node ids (ring j along, i around,
    cyclic, layer k through the wall); unoriented (see :func:`orient_hexes`)."""
    g = np.asarray(grid)
    nj, ni, nk = g.shape
    j, i, k = np.meshgrid(np.arange(nj - 1), np.arange(ni), np.arange(nk - 1), indexing="ij")
    j, i, k = j.ravel(), i.ravel(), k.ravel()
    i1 = (i + 1) % ni
    return np.stack([g[j, i, k], g[j, i1, k], g[j, i1, k + 1], g[j, i, k + 1],
                     g[j + 1, i, k], g[j + 1, i1, k], g[j + 1, i1, k + 1], g[j + 1, i, k + 1]],
                    axis=1)


def hex_corner_sj(x: np.ndarray, hexes: np.ndarray) -> np.ndarray:
    """Scaled Jacobian at the eight corners: ``(e, 8)``; the triple product of the three
    unit edge vectors from the corner (1 for a cube, negative where inverted)."""
    p = x[np.asarray(hexes)]
    c = _CORNERS
    e1 = p[:, c[:, 1]] - p[:, c[:, 0]]
    e2 = p[:, c[:, 2]] - p[:, c[:, 0]]
    e3 = p[:, c[:, 3]] - p[:, c[:, 0]]
    det = np.einsum("ecj,ecj->ec", np.cross(e1, e2), e3)
    norm = (np.linalg.norm(e1, axis=2) * np.linalg.norm(e2, axis=2)
            * np.linalg.norm(e3, axis=2))
    return det / np.maximum(norm, 1e-300)


def hex_volumes(x: np.ndarray, hexes: np.ndarray) -> np.ndarray:
    """Volume of each (trilinear) hexahedron, by its six square pyramids to the centre
    (each face split along both diagonals: exact for planar faces, symmetric otherwise)."""
    p = x[np.asarray(hexes)]
    ctr = p.mean(axis=1)
    faces = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6),
             (3, 0, 4, 7)]
    vol = np.zeros(len(p))
    for f in faces:
        a, b, c, d = (p[:, v] for v in f)
        fc = 0.25 * (a + b + c + d)
        for u, w in ((a, b), (b, c), (c, d), (d, a)):
            vol += np.einsum("ej,ej->e", np.cross(w - fc, u - fc), ctr - fc) / 6.0
    return vol


def orient_hexes(x: np.ndarray, hexes: np.ndarray) -> np.ndarray:
    """``hexes`` with the two faces swapped where the element is negatively oriented
    (by its volume)."""
    h = np.array(hexes, dtype=np.int64, copy=True)
    neg = hex_volumes(x, h) < 0
    h[neg] = h[neg][:, [4, 5, 6, 7, 0, 1, 2, 3]]
    return h


@dataclass
class OGrid:
    """The O-grid of a disc bounded by a ring of ``n = 2 (m1 + m2)`` nodes.

    A central block of ``m1 x m2`` quads and four blocks around it, ``layers`` quads
    from the block to the ring.  Disc node ``d`` is central node ``(a, b)`` (``a * (m2 +
    1) + b``) or level ``r`` (1 .. layers) node ``i`` around (``nc + (r - 1) n + i``);
    level ``layers`` is the ring itself (:attr:`ring_nodes`).
    """

    m1: int
    m2: int
    layers: int

    @classmethod
    def for_ring(cls, n: int, layers: int = 1) -> OGrid:
        if n < 8 or n % 2:
            raise GridError(f"an O-grid needs an even number (>= 8) of nodes around, got {n}")
        half = n // 2
        return cls(half // 2, half - half // 2, layers)

    @property
    def n(self) -> int:
        return 2 * (self.m1 + self.m2)

    @property
    def nc(self) -> int:
        return (self.m1 + 1) * (self.m2 + 1)

    @property
    def n_nodes(self) -> int:
        return self.nc + self.layers * self.n

    def corners(self) -> np.ndarray:
        m1, m2 = self.m1, self.m2
        return np.array([0, m1, m1 + m2, 2 * m1 + m2])

    def square(self) -> np.ndarray:
        """Disc node of each position around the central block (level 0), ``(n,)``."""
        m1, m2, n = self.m1, self.m2, self.n
        ab = []
        for i in range(n):
            if i <= m1:
                ab.append((i, 0))
            elif i <= m1 + m2:
                ab.append((m1, i - m1))
            elif i <= 2 * m1 + m2:
                ab.append((2 * m1 + m2 - i, m2))
            else:
                ab.append((0, n - i))
        a, b = np.array(ab).T
        return a * (m2 + 1) + b

    def level(self, r: int) -> np.ndarray:
        """Disc nodes of level ``r`` around (0: the central block's boundary)."""
        if r == 0:
            return self.square()
        return self.nc + (r - 1) * self.n + np.arange(self.n)

    @property
    def ring_nodes(self) -> np.ndarray:
        return self.level(self.layers)

    def quads(self) -> np.ndarray:
        """The disc's quads (disc node indices), consistently oriented."""
        m2 = self.m2
        a, b = np.meshgrid(np.arange(self.m1), np.arange(m2), indexing="ij")
        a, b = a.ravel(), b.ravel()
        c = np.stack([a * (m2 + 1) + b, (a + 1) * (m2 + 1) + b, (a + 1) * (m2 + 1) + b + 1,
                      a * (m2 + 1) + b + 1], axis=1)
        out = [c]
        for r in range(1, self.layers + 1):
            lo, hi = self.level(r - 1), self.level(r)
            out.append(np.stack([lo, np.roll(lo, -1), np.roll(hi, -1), hi], axis=1))
        return np.vstack(out)

    def edges(self) -> np.ndarray:
        q = self.quads()
        e = np.sort(np.stack([q, np.roll(q, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
        return np.unique(e, axis=0)

    def positions(self, ring: np.ndarray, *, shrink: float = 0.55, round_: float = 0.45,
                  sweeps: int = 30, relax: float = 0.8) -> np.ndarray:
        """Disc node positions for rings of points ``ring`` ``(R, n, 3)``: ``(R, n_nodes,
        3)``.

        The central block's boundary starts as a rounded rectangle (corners at
        ``shrink`` of the way from the ring's centroid to the ring's corner nodes, its
        sides bent towards the ring by ``round_``), its inside by transfinite
        interpolation, the levels between it and the ring linearly; then ``sweeps``
        Jacobi sweeps of Laplacian smoothing (relaxation ``relax``) move every node but
        the ring's.
        """
        w = np.asarray(ring, dtype=float)
        nr, n, _ = w.shape
        if n != self.n:
            raise GridError(f"ring of {n} nodes for an O-grid of {self.n}")
        m1, m2 = self.m1, self.m2
        ctr = w.mean(axis=1, keepdims=True)
        cidx = self.corners()
        pc = ctr + shrink * (w[:, cidx] - ctr)  # (R, 4, 3)
        s = np.empty_like(w)
        counts = [m1, m2, m1, m2]
        for side in range(4):
            i0, cnt = cidx[side], counts[side]
            t = np.arange(cnt + 1) / cnt
            idx = (i0 + np.arange(cnt + 1)) % n
            straight = (pc[:, side, None] * (1 - t)[None, :, None]
                        + pc[:, (side + 1) % 4, None] * t[None, :, None])
            rounded = ctr + shrink * (w[:, idx] - ctr)
            bend = np.sin(np.pi * t)[None, :, None] * round_
            s[:, idx] = straight * (1 - bend) + rounded * bend
        x = np.zeros((nr, self.n_nodes, 3))
        sq = self.square()
        x[:, sq] = s
        # Coons patch of the central block
        grid = np.zeros((nr, m1 + 1, m2 + 1, 3))
        bottom = s[:, 0:m1 + 1]                                      # (a, 0)
        right = s[:, m1:m1 + m2 + 1]                                 # (m1, b)
        top = s[:, (2 * m1 + m2 - np.arange(m1 + 1)) % n]            # (a, m2)
        left = s[:, (n - np.arange(m2 + 1)) % n]                     # (0, b)
        u = (np.arange(m1 + 1) / m1)[None, :, None, None]
        v = (np.arange(m2 + 1) / m2)[None, None, :, None]
        grid = ((1 - v) * bottom[:, :, None] + v * top[:, :, None]
                + (1 - u) * left[:, None, :] + u * right[:, None, :]
                - ((1 - u) * (1 - v) * bottom[:, None, None, 0] + u * (1 - v) * bottom[:, None, None, m1]
                   + u * v * top[:, None, None, m1] + (1 - u) * v * top[:, None, None, 0]))
        inner = np.ones((m1 + 1, m2 + 1), dtype=bool)
        inner[[0, -1], :] = False
        inner[:, [0, -1]] = False
        flat = grid.reshape(nr, -1, 3)
        ids = np.flatnonzero(inner.ravel())
        x[:, ids] = flat[:, ids]
        for r in range(1, self.layers + 1):
            x[:, self.level(r)] = s + (w - s) * (r / self.layers)
        return self.smooth(x, sweeps=sweeps, relax=relax)

    def smooth(self, x: np.ndarray, *, sweeps: int = 30, relax: float = 0.8) -> np.ndarray:
        """Jacobi sweeps of Laplacian smoothing on every node but the ring's."""
        from scipy.sparse import coo_matrix

        e = self.edges()
        nn = self.n_nodes
        a = coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                       shape=(nn, nn)).tocsr()
        deg = np.asarray(a.sum(axis=1)).ravel()
        free = np.ones(nn, dtype=bool)
        free[self.ring_nodes] = False
        nr = x.shape[0]
        flat = np.transpose(x, (1, 0, 2)).reshape(nn, nr * 3)
        for _ in range(sweeps):
            avg = (a @ flat) / deg[:, None]
            flat[free] += relax * (avg[free] - flat[free])
        return np.transpose(flat.reshape(nn, nr, 3), (1, 0, 2))


def quad_corner_ratio(x: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Per planar quad (2-D points ``x``) and corner: the Jacobian at the corner over its
    mean over the corners, ``(q, 4)`` (the measure behind gmsh's ``minSJ`` of a
    hexahedron extruded from the quad: 1 for a parallelogram)."""
    p = x[quads]
    a = np.roll(p, -1, axis=1) - p
    b = np.roll(p, 1, axis=1) - p
    j = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return j / j.mean(axis=1, keepdims=True)


#: Weight of the shear term (corner angles) beside the taper term in the O-grid template.
SHEAR_WEIGHT = 0.15


def _template_energy(free_xy: np.ndarray, x0: np.ndarray, free: np.ndarray, quads: np.ndarray,
                     beta: float, shear: float = SHEAR_WEIGHT) -> tuple[float, np.ndarray]:
    """Soft minimum of two per-corner measures of the quads, and its gradient: the corner
    Jacobian over the quad's mean (taper: gmsh's minSJ of the extruded hexahedron) and
    the sine of the corner angle (shear: the corner scaled Jacobian)."""
    x = x0.copy()
    x[free] = free_xy.reshape(-1, 2)
    p = x[quads]
    a = np.roll(p, -1, axis=1) - p
    b = np.roll(p, 1, axis=1) - p
    j = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]            # (q, 4)
    j0 = j.mean(axis=1, keepdims=True)
    if (j0 <= 0).any():
        return 1e30, np.zeros_like(free_xy)
    la, lb = np.linalg.norm(a, axis=-1), np.linalg.norm(b, axis=-1)
    r = j / j0
    sn = j / (la * lb)
    er, es = np.exp(-beta * (r - 1.0)), shear * np.exp(-beta * (sn - 1.0))
    energy = float(er.sum() + es.sum())
    de_dr, de_ds = -beta * er, -beta * es
    # r_c = j_c / j0, j0 = mean(j): dr_c/dj_k = delta_ck / j0 - j_c / (4 j0^2)
    de_dj = (de_dr / j0 - (de_dr * j).sum(axis=1, keepdims=True) / (4 * j0 ** 2)
             + de_ds / (la * lb))
    ga = np.stack([b[..., 1], -b[..., 0]], axis=-1) * de_dj[..., None]   # d/da
    gb = np.stack([-a[..., 1], a[..., 0]], axis=-1) * de_dj[..., None]   # d/db
    # s = j / (|a| |b|): the lengths' part
    ga -= (de_ds * sn / la ** 2)[..., None] * a
    gb -= (de_ds * sn / lb ** 2)[..., None] * b
    g = np.zeros_like(x)
    nxt, prv = np.roll(quads, -1, axis=1), np.roll(quads, 1, axis=1)
    np.add.at(g, nxt, ga)
    np.add.at(g, prv, gb)
    np.add.at(g, quads, -(ga + gb))
    return energy, g[free].ravel()


def _descend(x: np.ndarray, free: np.ndarray, quads: np.ndarray, beta: float,
             iters: int = 400) -> np.ndarray:
    """Gradient descent with backtracking on :func:`_template_energy` (each step lowers
    the energy and keeps every quad positive)."""
    z = x[free].ravel().copy()
    e, g = _template_energy(z, x, free, quads, beta)
    step = 0.01 / max(float(np.abs(g).max()), 1e-300)
    for _ in range(iters):
        for _ in range(30):
            z1 = z - step * g
            e1, g1 = _template_energy(z1, x, free, quads, beta)
            if e1 < e:
                break
            step *= 0.5
        else:
            break
        if e - e1 < 1e-10 * e:
            z = z1
            break
        z, e, g = z1, e1, g1
        step *= 1.3
    return z.reshape(-1, 2)


_TEMPLATES: dict[tuple[int, int, int], np.ndarray] = {}


def ogrid_template(og: OGrid) -> np.ndarray:
    """The O-grid's nodes on the unit disc (ring node ``i`` at angle ``2 pi i / n``),
    ``(n_nodes, 2)``: the rounded-rectangle start of :meth:`OGrid.positions`, then the
    free nodes moved by gradient descent on a soft minimum over the quads' corners of
    two measures (:func:`_template_energy`): the corner Jacobian over the quad's mean
    (what gmsh's ``minSJ`` of a hexahedron sees: taper) and, weighted by
    :data:`SHEAR_WEIGHT`, the sine of the corner angle (shear, which gmsh's ``minSJ``
    does not see but ``minSICN`` and solvers do); first loose (the mean), then tight
    (the worst), a bounded number of steps each.  Cached per layout."""
    key = (og.m1, og.m2, og.layers)
    if key in _TEMPLATES:
        return _TEMPLATES[key]
    n = og.n
    th = 2 * np.pi * np.arange(n) / n
    ring = np.c_[np.cos(th), np.sin(th), np.zeros(n)]
    x0 = og.positions(ring[None], shrink=0.6, round_=0.5, sweeps=0)[0, :, :2]
    quads = og.quads()
    neg = _quad_areas(x0, quads) < 0
    quads[neg] = quads[neg][:, ::-1]
    free = np.ones(og.n_nodes, dtype=bool)
    free[og.ring_nodes] = False
    x = x0.copy()
    for beta in (3.0, 10.0):  # the mean first, then the worst
        x[free] = _descend(x, free, quads, beta)
    _TEMPLATES[key] = x
    return x


def _quad_areas(x: np.ndarray, quads: np.ndarray) -> np.ndarray:
    p = x[quads]
    return 0.5 * np.sum(p[:, :, 0] * np.roll(p[:, :, 1], -1, axis=1)
                        - np.roll(p[:, :, 0], -1, axis=1) * p[:, :, 1], axis=1)


def map_template(og: OGrid, rings: np.ndarray) -> np.ndarray:
    """The O-grid of each ring ``(R, n, 3)``: every template node (polar radius rho,
    angle phi on the unit disc) placed at ``c + rho (w(phi) - c)``, c the ring's
    centroid and w the ring interpolated at fractional index ``phi n / (2 pi)``;
    ``(R, n_nodes, 3)``, the ring nodes themselves exact."""
    t = ogrid_template(og)
    w = np.asarray(rings, dtype=float)
    n = og.n
    rho = np.linalg.norm(t, axis=1)
    s = (np.arctan2(t[:, 1], t[:, 0]) % (2 * np.pi)) * n / (2 * np.pi)
    i0 = np.floor(s).astype(np.int64) % n
    f = (s - np.floor(s))[None, :, None]
    wi = w[:, i0] * (1 - f) + w[:, (i0 + 1) % n] * f
    c = w.mean(axis=1, keepdims=True)
    x = c + rho[None, :, None] * (wi - c)
    x[:, og.ring_nodes] = w
    return x
