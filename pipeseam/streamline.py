"""Continuous seams: a streamline of the axis field taken as a level curve (paper 7.2).

Tracing the axis field face by face accumulates error along the pipe. Instead, one global
sparse solve gives a *circumferential function* ``theta`` (multi-valued: it grows by 2 pi
once around the pipe) whose gradient is as orthogonal to the axis field as possible:

    minimise  sum_t A_t ( K (u_t . grad theta)^2 + (c_t . grad theta)^2 )

with ``u_t`` the face's axis direction, ``c_t = n_t x u_t`` and ``K`` large. For an exact
field the minimiser's level curves are exactly the field's streamlines (they can only
reparametrise the circumferential angle), and errors average out over the face instead of
accumulating along a trace. The 2 pi period is carried by a dual cut (a strip of triangles
from one loop to the other): corners across it are offset by 2 pi inside each triangle.

The seam is then the level curve ``theta = theta(start)`` from the start vertex, traced
exactly through the piecewise-linear function (bounded by the number of triangles), after
snapping vertex values that lie within a fraction of an edge of the level onto it, so the
later insertion never makes slivers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from scipy.sparse.linalg import splu

from pipeseam.errors import MeshError, SeamError
from pipeseam.level_curve import trace_level_curve
from pipeseam.mesh_topology import MeshTopology, cross, row_dot, row_norm, take_rows

__all__ = [
    "CircumferentialFunction",
    "band_function",
    "circumferential_function",
    "seam_level_curve",
]

TWO_PI = 2 * np.pi


@dataclass
class CircumferentialFunction:
    """Solution of the global circumferential problem.

    Attributes
    ----------
    theta : (n,) float, vertex values (one branch; the period is in ``jumps``)
    jumps : (m, 3) float or None, per-corner offsets (multiples of 2 pi) that make each
        triangle's values continuous across the dual cut (periodic functions only)
    grad_norm : (n,) float, ``|grad theta|`` averaged at the vertices (1 / length units)
    valid : (n,) bool, vertices where the function was solved (all, or a band)
    periodic : bool, True for the whole-face function (period 2 pi), False on a band
    """

    theta: np.ndarray
    jumps: np.ndarray | None
    grad_norm: np.ndarray
    valid: np.ndarray
    periodic: bool

    def level_values(self, level: float) -> np.ndarray:
        """(n,) values relative to ``level`` (wrapped for the periodic function; NaN outside a band)."""
        return wrap(self.theta - level) if self.periodic else self.theta - level

    def offset_from(self, level: float) -> np.ndarray:
        """(n,) signed distance (model units, first order) of each vertex from the level curve;
        infinite outside the solved band."""
        off = self.level_values(level) / np.maximum(self.grad_norm, 1e-300)
        return np.where(self.valid, off, np.inf)


def wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % TWO_PI - np.pi


def _basis_gradients(topo: MeshTopology) -> tuple[np.ndarray, np.ndarray]:
    """(m, 3, 3) gradients of the three hat functions per triangle, and (m,) areas."""
    V, F = topo.V, topo.F
    nrm = topo.face_normals_unnormalized
    dbl = (nrm**2).sum(1)  # (2A)^2
    G = np.empty((len(F), 3, 3))
    for k in range(3):
        opp = V[F[:, (k + 2) % 3]] - V[F[:, (k + 1) % 3]]
        G[:, k] = np.cross(nrm, opp) / dbl[:, None]
    return G, topo.face_areas


def _dual_cut(topo: MeshTopology, loops: list[np.ndarray], start: int) -> np.ndarray:
    """(m, 3) side flags eta in {-1, 0, 1}: a strip of faces from loops[0] to loops[1].

    The strip starts at the loop-A face farthest along the loop from ``start``, so the cut
    stays away from the seam.
    """
    F = topo.F
    ef = topo.edge_faces
    fe = topo.face_edges
    bnd = topo.boundary_edge_mask
    n = topo.n_vertices
    in_a = np.zeros(n, bool)
    in_a[loops[0]] = True
    in_b = np.zeros(n, bool)
    in_b[loops[1]] = True
    e_vert = topo.edges
    bnd_a = bnd & in_a[e_vert[:, 0]] & in_a[e_vert[:, 1]]
    bnd_b = bnd & in_b[e_vert[:, 0]] & in_b[e_vert[:, 1]]
    lp = loops[0]
    k0 = int(np.flatnonzero(lp == start)[0]) if np.any(lp == start) else 0
    far = lp[(k0 + len(lp) // 2) % len(lp)]
    cand = np.flatnonzero(bnd_a & ((e_vert[:, 0] == far) | (e_vert[:, 1] == far)))
    if len(cand) == 0:
        cand = np.flatnonzero(bnd_a)
    e0 = int(cand[0])
    f0 = int(ef[e0, 0])
    inner = np.flatnonzero(~bnd)
    m = len(F)
    D = sp.csr_matrix((np.ones(len(inner)), (ef[inner, 0], ef[inner, 1])), shape=(m, m))
    dist, pred = dijkstra(D, directed=False, indices=f0, unweighted=True, return_predecessors=True)
    tgt_faces = ef[bnd_b, 0]
    if len(tgt_faces) == 0 or not np.isfinite(dist[tgt_faces]).any():
        raise SeamError("the two loops are not connected through the triangles")
    ft = int(tgt_faces[np.argmin(dist[tgt_faces])])
    strip = [ft]
    while pred[strip[-1]] >= 0:
        strip.append(int(pred[strip[-1]]))
    strip = strip[::-1]
    eta = np.zeros((m, 3))
    side = np.flatnonzero(fe[f0] == e0)[0]
    eta[f0, side] = -1.0
    for a, b in zip(strip[:-1], strip[1:], strict=False):
        shared = np.intersect1d(fe[a], fe[b])[0]
        eta[a, np.flatnonzero(fe[a] == shared)[0]] += 1.0
        eta[b, np.flatnonzero(fe[b] == shared)[0]] -= 1.0
    eb = np.flatnonzero(bnd_b[fe[ft]])
    eta[ft, eb[0]] += 1.0
    return eta


def _streamline_function(
    topo: MeshTopology,
    axis: np.ndarray,
    sigma_fixed: dict[int, float] | tuple[np.ndarray, np.ndarray],
    theta_fixed: tuple[np.ndarray, np.ndarray],
    J: np.ndarray,
    anisotropy: float,
    reweight: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Solve the anisotropic problem; returns vertex values and per-face ``|grad theta|``.

    ``sigma_fixed`` and ``theta_fixed`` are (indices, values) of Dirichlet vertices of the
    axial and circumferential problems; ``J`` (m, 3) are per-corner offsets (the period).
    """
    F = topo.F
    n = topo.n_vertices
    fn = topo.face_normals
    u = take_rows(axis, F[:, 0]) + take_rows(axis, F[:, 1]) + take_rows(axis, F[:, 2])
    u -= row_dot(u, fn)[:, None] * fn
    u /= np.maximum(row_norm(u), 1e-300)[:, None]
    c = cross(fn, u)
    G, A = _basis_gradients(topo)
    gu = np.einsum("mkd,md->mk", G, u)
    gc = np.einsum("mkd,md->mk", G, c)
    Suu = A[:, None, None] * gu[:, :, None] * gu[:, None, :]
    Scc = A[:, None, None] * gc[:, :, None] * gc[:, None, :]
    rows = np.repeat(F, 3, axis=1).ravel()
    cols = np.tile(F, (1, 3)).ravel()

    def solve(S: np.ndarray, fixed_idx: np.ndarray, fixed_val: np.ndarray, offsets) -> np.ndarray:
        L = sp.csr_matrix((S.ravel(), (rows, cols)), shape=(n, n))
        x = np.zeros(n)
        x[fixed_idx] = fixed_val
        b = -(L @ x)
        if offsets is not None:
            b -= np.bincount(F.ravel(), weights=np.einsum("mij,mj->mi", S, offsets).ravel(), minlength=n)
        free = np.ones(n, bool)
        free[fixed_idx] = False
        fi = np.flatnonzero(free)
        x[fi] = _solve_spd(L[fi][:, fi].tocsc(), b[fi])
        return x

    # axial coordinate sigma (0 on loop A, 1 on loop B); |grad sigma| ~ C(s) / h_s
    sigma = solve(anisotropy * Scc + Suu, sigma_fixed[0], sigma_fixed[1], None)
    gs = row_norm(np.einsum("mkd,mk->md", G, sigma[F]))
    # weight w of the circumferential term: the exact streamline function g(theta_true) is a
    # minimiser when w h_s g' / h_theta depends on s only, i.e. w = C(s) / (h_s |grad g|);
    # a fixed-point iteration on |grad theta| reaches it
    w = gs / max(float(np.mean(gs)), 1e-300)
    has_j = bool(np.any(J))
    for it in range(1 + reweight):
        S = anisotropy * Suu + w[:, None, None] * Scc
        theta = solve(S, theta_fixed[0], theta_fixed[1], J if has_j else None)
        gt = row_norm(np.einsum("mkd,mk->md", G, theta[F] + J))
        if it < reweight:
            w = gs / np.maximum(gt, 1e-300)
            w /= np.mean(w)
    return theta, gt


def _vertex_average(topo: MeshTopology, per_face: np.ndarray) -> np.ndarray:
    A = topo.face_areas
    F = topo.F
    acc = np.bincount(F.ravel(), weights=np.repeat(per_face * A, 3), minlength=topo.n_vertices)
    wsum = np.bincount(F.ravel(), weights=np.repeat(A, 3), minlength=topo.n_vertices)
    return acc / np.maximum(wsum, 1e-300)


def circumferential_function(
    topo: MeshTopology,
    axis: np.ndarray,
    loops: list[np.ndarray],
    start: int,
    anisotropy: float = 100.0,
    reweight: int = 1,
) -> CircumferentialFunction:
    """Solve for the circumferential function of a 2-loop face over the whole face.

    Parameters
    ----------
    topo : MeshTopology
    axis : (n, 3) float, axis directions oriented from loops[0] to loops[1]
    loops : [loop A, loop B]
    start : int, the vertex where ``theta = 0`` (the seam's start)
    anisotropy : float, ``K``: weight of the along-axis derivative against the circumferential one
    reweight : int, fixed-point updates of the circumferential weight (each one more solve)
    """
    F = topo.F
    eta = _dual_cut(topo, loops, start)
    J = np.stack([np.zeros(len(F)), eta[:, 0], eta[:, 0] + eta[:, 1]], axis=1) * TWO_PI
    ends = np.r_[loops[0], loops[1]]
    vals = np.r_[np.zeros(len(loops[0])), np.ones(len(loops[1]))]
    theta, gt = _streamline_function(
        topo, axis, (ends, vals), (np.array([start]), np.zeros(1)), J, anisotropy, reweight
    )
    return CircumferentialFunction(
        theta=theta,
        jumps=J,
        grad_norm=_vertex_average(topo, gt),
        valid=np.ones(topo.n_vertices, bool),
        periodic=True,
    )


def band_function(
    topo: MeshTopology,
    axis: np.ndarray,
    loops: list[np.ndarray],
    start: int,
    guide: np.ndarray,
    rings: int,
    anisotropy: float = 100.0,
    reweight: int = 1,
) -> tuple[CircumferentialFunction, np.ndarray] | None:
    """The streamline function on a band of ``rings`` vertex rings around a guide path.

    The band is a disc from loop A to loop B; its two long sides get the values -1 and +1,
    the loop parts are free, and the level curves in the band's middle are streamlines
    (side effects decay over ``1 / sqrt(K)`` of the disturbance wavelength). Only the
    band's vertices are solved for, so the cost follows the band, not the face.

    Returns
    -------
    (function, side_distance) or None when the band is not a disc with two sides (then the
    whole face must be solved). ``side_distance`` (n,) is the ring distance from the sides.
    """
    n = topo.n_vertices
    d = dijkstra(topo.adjacency, directed=False, unweighted=True, indices=guide, limit=rings + 0.5, min_only=True)
    inband = np.isfinite(d)
    fmask = inband[topo.F[:, 0]] & inband[topo.F[:, 1]] & inband[topo.F[:, 2]]
    if fmask.sum() > 0.6 * len(topo.F):
        return None
    sub_old = np.flatnonzero(inband)
    remap = np.full(n, -1, dtype=np.int64)
    remap[sub_old] = np.arange(len(sub_old))
    Fs = remap[topo.F[fmask]]
    used = np.zeros(len(sub_old), bool)
    used[Fs.ravel()] = True
    if not used.all():  # vertices of the band touching it only at a corner
        keep = np.flatnonzero(used)
        remap2 = np.full(len(sub_old), -1, dtype=np.int64)
        remap2[keep] = np.arange(len(keep))
        Fs = remap2[Fs]
        sub_old = sub_old[keep]
    sub = MeshTopology(topo.V[sub_old], Fs)
    try:
        sub_loops = sub.loops
    except (SeamError, MeshError):  # the band pinches (touches itself at a vertex)
        return None
    nb_edges = len(sub.edges)
    if len(sub_loops) != 1 or len(sub_old) - nb_edges + len(Fs) != 1 or len(sub.nonmanifold_vertices()):
        return None
    cyc = sub_loops[0]
    in_a = np.zeros(n, bool)
    in_a[loops[0]] = True
    in_b = np.zeros(n, bool)
    in_b[loops[1]] = True
    g = sub_old[cyc]
    # a boundary edge of the band lies on a loop when both ends do and it is a face boundary edge
    on_loop = (in_a[g] & in_a[np.roll(g, -1)]) | (in_b[g] & in_b[np.roll(g, -1)])
    side_v = ~(in_a[g] | in_b[g])
    # runs of side vertices along the cycle (rotate so that the cycle starts on a loop edge)
    if on_loop.all() or not side_v.any():
        return None
    k0 = int(np.flatnonzero(on_loop)[0]) + 1
    order = np.roll(np.arange(len(cyc)), -k0)
    sv = side_v[order]
    runs = np.flatnonzero(np.diff(np.r_[0, sv.astype(int), 0]) == 1)
    if len(runs) != 2:
        return None
    label = np.cumsum(np.diff(np.r_[0, sv.astype(int)]) == 1) * sv
    side_idx = cyc[order][sv]
    side_val = np.where(label[sv] == 1, -1.0, 1.0)
    sub_axis = axis[sub_old]
    sa = remap_of(sub_old, loops[0])
    sb = remap_of(sub_old, loops[1])
    ends = np.r_[sa, sb]
    vals = np.r_[np.zeros(len(sa)), np.ones(len(sb))]
    J = np.zeros((len(Fs), 3))
    theta_s, gt = _streamline_function(sub, sub_axis, (ends, vals), (side_idx, side_val), J, anisotropy, reweight)
    theta = np.full(n, np.nan)
    theta[sub_old] = theta_s
    valid = np.zeros(n, bool)
    valid[sub_old] = True
    gn = np.zeros(n)
    gn[sub_old] = _vertex_average(sub, gt)
    sd = dijkstra(sub.adjacency, directed=False, unweighted=True, indices=side_idx, min_only=True)
    side_distance = np.full(n, np.inf)
    side_distance[sub_old] = sd
    return CircumferentialFunction(theta=theta, jumps=None, grad_norm=gn, valid=valid, periodic=False), side_distance


def remap_of(sub_old: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Positions in ``sub_old`` (sorted) of those ``idx`` that are in it."""
    pos = np.searchsorted(sub_old, idx)
    pos = np.minimum(pos, len(sub_old) - 1)
    return pos[sub_old[pos] == idx]


def _solve_spd(A: sp.csc_matrix, b: np.ndarray) -> np.ndarray:
    """Solve a sparse symmetric positive definite system (SuperLU in symmetric mode: a
    minimum-degree ordering of A + A^T and diagonal pivots, less fill than COLAMD)."""
    lu = splu(A, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
    return lu.solve(b)


def _distance_from_level(topo: MeshTopology, circ: CircumferentialFunction, level: float, nodes, t):
    """(k,) distance (model units, first order) of path nodes from the level curve; inf off the band."""
    n = topo.n_vertices
    off = circ.offset_from(level)
    on_edge = nodes >= n
    e = topo.edges[np.maximum(nodes - n, 0)]
    d = off[np.minimum(nodes, n - 1)].copy()
    oe = np.flatnonzero(on_edge)
    te = t[oe]
    d[oe] = (1 - te) * off[e[oe, 0]] + te * off[e[oe, 1]]
    return np.abs(d)


def seam_level_curve(
    topo: MeshTopology,
    axis: np.ndarray,
    loops: list[np.ndarray],
    start: int,
    guide: np.ndarray,
    anisotropy: float = 100.0,
    rings: int | None = None,
    trace=None,
    trace_tolerance: float = 0.25,
):
    """The streamline through ``start``: solved on a band around ``guide``, else on the face.

    The band starts ``rings`` vertex rings wide on each side of the guide path (default 12)
    and doubles while the traced curve comes
    within a third of that of the band's sides; when the band would cover most of the face,
    or is not a disc, the whole face is solved (the periodic function).

    When a face-by-face ``trace`` (:class:`pipeseam.tracing.Streamline`) is given and stays
    within ``trace_tolerance`` mean edge lengths of the level curve everywhere, it is
    returned as the path: it is straighter inside each triangle, and the level curve bounds
    its drift.

    Returns
    -------
    circ : CircumferentialFunction
    path : LevelPath or Streamline, with ``nodes``, ``t``, ``faces``, ``points``
    kind : "level" or "trace"
    """
    r = 12 if rings is None else int(rings)
    circ = lvl = None
    for _ in range(3):
        res = band_function(topo, axis, loops, start, guide, r, anisotropy)
        if res is None:
            break
        circ_b, side_dist = res
        try:
            lvl_b = trace_level_curve(
                topo, circ_b.level_values(circ_b.theta[start]), start, loops[1], valid=circ_b.valid
            )
        except SeamError:
            r *= 2
            continue
        if side_dist[topo.F[lvl_b.faces]].min() >= max(2.0, r / 3):
            circ, lvl = circ_b, lvl_b
            break
        r *= 2
    if circ is None:
        circ = circumferential_function(topo, axis, loops, start, anisotropy)
        lvl = trace_level_curve(topo, circ.level_values(circ.theta[start]), start, loops[1])
    if trace is not None:
        d = _distance_from_level(topo, circ, circ.theta[start], trace.nodes, trace.t)
        if np.all(np.isfinite(d)) and d.max() <= trace_tolerance * topo.mean_edge_length:
            return circ, trace, "trace"
    return circ, lvl, "level"
