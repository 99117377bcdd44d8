"""Node placement on gmsh's transfinite pipe patches (used by :mod:`pipeseam.meshing.driver`).

gmsh's transfinite interpolation works in the surface's parameter plane and spaces the
nodes of a transfinite curve by its own arc length.  Two things then go wrong on
seamed pipes: on B-spline sweeps the circumferential parameter is not proportional
to the angle round the pipe and changes from end to end (Frenet sweeps, 3-D splines),
so gmsh's interior grid lines shear away from the axis; and a fitted seam curve has a
small ripple of about a tessellation edge, so equal arc length along it is not equal
progress along the pipe.  Here, after ``generate(2)``:

1. the nodes of the two cuts of every pipe face (the curves between its two patches)
   are re-spaced at equal steps along the pipe's axis, traced by the mid-points of
   opposite points of the cuts (else: equal steps of the curve's arc length smoothed
   over two elements);
2. every circumferential row of every patch is re-spaced along itself by arc length,
   at the fractions of the two loop sides blended across the patch.

Only node positions change (``gmsh.model.mesh.setNode``), never the connectivity, and
nodes on curves stay on their curves, so the mesh stays conforming.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.ndimage import uniform_filter1d

__all__ = ["relocate_patches"]


def _curve_chain(gmsh, c: int) -> list[int] | None:
    """Node tags of curve ``c`` in order along its line elements (ends included)."""
    types, _, enodes = gmsh.model.mesh.getElements(1, c)
    if not len(types):
        return None
    e = np.asarray(enodes[0], dtype=np.int64).reshape(-1, 2)
    nxt = {int(a): int(b) for a, b in e}
    starts = set(nxt) - {int(b) for b in e[:, 1]}
    if len(starts) != 1:
        return None  # a closed curve
    chain = [starts.pop()]
    while chain[-1] in nxt:
        chain.append(nxt[chain[-1]])
    return chain


def _smooth(P: np.ndarray, w: int) -> np.ndarray:
    """Moving average over ``w`` samples, padded by point reflection at both ends (a
    straight line stays exactly as it is)."""
    w = max(1, min(int(w), len(P) - 1))
    if w < 2:
        return P
    pad = w
    head = 2.0 * P[0] - P[pad:0:-1]
    tail = 2.0 * P[-1] - P[-2:-pad - 2:-1]
    ext = np.vstack([head, P, tail])
    return uniform_filter1d(ext, size=w, axis=0, mode="nearest")[pad:pad + len(P)]


def _arclength(P: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])


def _sample(gmsh, c: int, per: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    (t0,), (t1,) = gmsh.model.getParametrizationBounds(1, c)
    t = np.linspace(t0, t1, per * n + 1)
    return t, np.asarray(gmsh.model.getValue(1, c, t.tolist())).reshape(-1, 3)


def _set_chain(gmsh, c: int, chain: list[int], tk: np.ndarray, P0: np.ndarray) -> None:
    """Put the chain's interior nodes at curve parameters ``tk`` (``tk[0]`` at ``P0``)."""
    first = np.asarray(gmsh.model.mesh.getNode(chain[0])[0])
    last = np.asarray(gmsh.model.mesh.getNode(chain[-1])[0])
    if np.linalg.norm(first - P0) > np.linalg.norm(last - P0):
        tk = tk[::-1]
    xyz = np.asarray(gmsh.model.getValue(1, c, tk[1:-1].tolist())).reshape(-1, 3)
    for tag, x, tt in zip(chain[1:-1], xyz, tk[1:-1], strict=True):
        gmsh.model.mesh.setNode(tag, x.tolist(), [float(tt)])


def _respace_curve(gmsh, c: int, chain: list[int], smooth: float) -> None:
    """Move the interior nodes of curve ``c`` to equal steps of its smoothed arc length."""
    n = len(chain) - 1
    if n < 2:
        return
    t, P = _sample(gmsh, c, 64, n)
    length = _arclength(P)[-1]
    if not length > 0:
        return
    s = _arclength(_smooth(P, round(smooth / (length / (len(P) - 1)))))
    _set_chain(gmsh, c, chain, np.interp(np.linspace(0.0, s[-1], n + 1), s, t), P[0])


def _respace_pair(gmsh, cl: int, cr: int, chains: dict, surface: int, smooth: float) -> bool:
    """Re-space the two cuts of one pipe face at equal steps along the pipe's axis.

    The cuts lie half-way round from each other, so the surface normal line at a point
    of one cut passes (nearly) through the point of the other cut on the same cross
    section; the mid-points of such pairs trace the axis, and both cuts get their nodes
    at equal steps of its arc length.  False (nothing moved) when the pairing fails,
    e.g. on a fillet ring whose cross-section is not closed.
    """
    n = len(chains[cl]) - 1
    if n < 2 or len(chains[cr]) - 1 != n:
        return False
    tl, PL = _sample(gmsh, cl, 16, n)
    tr, PR = _sample(gmsh, cr, 16, n)
    uv = np.asarray(gmsh.model.reparametrizeOnSurface(1, cl, tl.tolist(), surface))
    N = np.asarray(gmsh.model.getNormal(surface, uv.tolist())).reshape(-1, 3)
    N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    j = np.empty(len(PL), dtype=np.int64)
    off = np.empty(len(PL))
    for a in range(0, len(PL), 256):  # distance of every R sample to each normal line
        d = PR[None] - PL[a:a + 256, None]
        cr_ = np.cross(d, N[a:a + 256, None])
        dist = np.linalg.norm(cr_, axis=2)
        j[a:a + 256] = np.argmin(dist, axis=1)
        off[a:a + 256] = dist[np.arange(len(dist)), j[a:a + 256]]
    diam = np.linalg.norm(PR[j] - PL, axis=1)
    if np.any(off > 0.05 * diam + 2.0 * np.linalg.norm(PR[1] - PR[0])):
        return False
    step = np.diff(j)
    if not (np.all(step >= 0) or np.all(step <= 0)):
        j = np.maximum.accumulate(j) if j[-1] >= j[0] else np.minimum.accumulate(j)
    C = 0.5 * (PL + PR[j])
    length = _arclength(C)[-1]
    if not length > 0:
        return False
    s = _arclength(_smooth(C, round(smooth / (length / (len(C) - 1)))))
    sk = np.linspace(0.0, s[-1], n + 1)
    _set_chain(gmsh, cl, chains[cl], np.interp(sk, s, tl), PL[0])
    _set_chain(gmsh, cr, chains[cr], np.interp(sk, s, tr[j]), PR[j[0]])
    return True


def _unwrap(uv: np.ndarray, periods: np.ndarray) -> np.ndarray:
    out = uv.copy()
    for k in range(2):
        if periods[k] > 0:
            d = np.diff(out[:, k])
            jump = np.round(d / periods[k]) * periods[k]
            jump[np.abs(d) < 0.5 * periods[k]] = 0.0
            out[1:, k] -= np.cumsum(jump)
    return out


def _periods(gmsh, s: int) -> np.ndarray:
    """The surface's periods in u and v (0 where it is not closed in that direction)."""
    (u0, v0), (u1, v1) = gmsh.model.getParametrizationBounds(2, s)
    out = np.zeros(2)
    w = np.linspace(0.1, 0.9, 3)
    for k, (a0, a1, b0, b1) in enumerate(((u0, u1, v0, v1), (v0, v1, u0, u1))):
        b = b0 + w * (b1 - b0)
        lo = np.c_[np.full(3, a0), b] if k == 0 else np.c_[b, np.full(3, a0)]
        hi = np.c_[np.full(3, a1), b] if k == 0 else np.c_[b, np.full(3, a1)]
        P = np.asarray(gmsh.model.getValue(2, s, lo.ravel().tolist())).reshape(-1, 3)
        Q = np.asarray(gmsh.model.getValue(2, s, hi.ravel().tolist())).reshape(-1, 3)
        size = float(np.ptp(np.vstack([P, Q]), axis=0).max()) or 1.0
        if np.linalg.norm(P - Q, axis=1).max() < 1e-7 * size:
            out[k] = a1 - a0
    return out


def _bfs(adj: dict[int, set[int]], sources: list[int]) -> dict[int, int]:
    dist = {s: 0 for s in sources}
    q = deque(sources)
    while q:
        a = q.popleft()
        for b in adj[a]:
            if b not in dist:
                dist[b] = dist[a] + 1
                q.append(b)
    return dist


def _fractions(gmsh, chain: list[int]) -> np.ndarray:
    X = np.array([gmsh.model.mesh.getNode(t)[0] for t in chain]).reshape(-1, 3)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(X, axis=0), axis=1))])
    return s / s[-1] if s[-1] > 0 else np.linspace(0, 1, len(chain))


def _surface_uv(gmsh, s: int, tags: list[int]) -> np.ndarray:
    out = []
    for t in tags:
        x, par, dim, ent = gmsh.model.mesh.getNode(t)
        if dim == 2 and ent == s:
            out.append(list(par))
        elif dim == 1:
            out.append(list(gmsh.model.reparametrizeOnSurface(1, ent, list(par), s)))
        else:  # a corner: project
            out.append(list(gmsh.model.getParametrization(2, s, list(x))))
    return np.asarray(out, dtype=float).reshape(-1, 2)


def _join(chains: list[list[int]]) -> list[int] | None:
    """Node chains of consecutive curves joined into one (each flipped as needed)."""
    out = list(chains[0])
    for ch in chains[1:]:
        if len(chains) > 1 and len(out) == len(chains[0]) and out[0] in (ch[0], ch[-1]):
            out = out[::-1]
        if ch[0] == out[-1]:
            out += ch[1:]
        elif ch[-1] == out[-1]:
            out += ch[::-1][1:]
        else:
            return None
    return out


def _patch_rows(gmsh, ps, sides: dict[int, list[int] | None], axial: set[int]):
    """The circumferential rows of transfinite patch ``ps`` (a PatchSides) as
    ``(tags, uv, xi)`` with the target arc-length fractions ``xi``; None when the patch
    is not a clean grid between two cuts."""
    s = ps.surface
    if len(ps.sides[0]) != 1 or len(ps.sides[2]) != 1 or \
            not {ps.sides[0][0], ps.sides[2][0]} <= axial:
        return None
    if any(sides.get(c) is None for side in ps.sides for c in side):
        return None
    types, _, enodes = gmsh.model.mesh.getElements(2, s)
    if len(types) != 1 or types[0] != 3:
        return None
    quads = np.asarray(enodes[0], dtype=np.int64).reshape(-1, 4)
    adj: dict[int, set[int]] = {}
    for a, b in np.stack([quads, np.roll(quads, -1, axis=1)], axis=-1).reshape(-1, 2):
        adj.setdefault(int(a), set()).add(int(b))
        adj.setdefault(int(b), set()).add(int(a))
    left, right = list(sides[ps.sides[0][0]]), list(sides[ps.sides[2][0]])
    bottom = _join([sides[c] for c in ps.sides[1]])
    top = _join([sides[c] for c in ps.sides[3]])
    if bottom is None or top is None:
        return None
    nc, na = len(bottom) - 1, len(left) - 1
    if len(top) != nc + 1 or len(right) != na + 1:
        return None
    # orient the sides: bottom/top start on the left side, left/right on the bottom
    bottom = bottom if bottom[0] in left else bottom[::-1]
    top = top if top[0] in left else top[::-1]
    left = left if left[0] in bottom else left[::-1]
    right = right if right[0] in bottom else right[::-1]
    if not (bottom[0] in left and top[0] in left and left[0] in bottom and right[0] in bottom):
        return None
    di, dj = _bfs(adj, left), _bfs(adj, bottom)
    fb, ft = _fractions(gmsh, bottom), _fractions(gmsh, top)
    periods = _periods(gmsh, s)
    rows: dict[int, list[tuple[int, int]]] = {}
    for node, j in dj.items():
        if 0 < j < na:
            rows.setdefault(j, []).append((di.get(node, -1), node))
    out = []
    for j, row in sorted(rows.items()):
        row.sort()
        tags = [t for _, t in row]
        if [i for i, _ in row] != list(range(nc + 1)) or tags[0] != left[j] \
                or tags[-1] != right[j]:
            return None
        uv = _unwrap(_surface_uv(gmsh, s, tags), periods)
        eta = j / na
        out.append((tags, uv, (1.0 - eta) * fb + eta * ft, periods))
    return out


def _respace_row(gmsh, s: int, tags: list[int], uv_old: np.ndarray, xi: np.ndarray,
                 periods: np.ndarray, m: int = 8) -> None:
    """Place the interior nodes of one row at arc-length fractions ``xi`` along it.

    The row's path is its old polyline in the parameter plane, moved by the (blended)
    displacement of its two end nodes, which may have moved along their seam curves.
    """
    ends = _surface_uv(gmsh, s, [tags[0], tags[-1]])
    d0, d1 = ends[0] - uv_old[0], ends[1] - uv_old[-1]
    per = np.where(periods > 0, periods, np.inf)
    d0 -= np.where(periods > 0, np.round(d0 / per) * periods, 0.0)
    d1 -= np.where(periods > 0, np.round(d1 / per) * periods, 0.0)
    f = np.linspace(0.0, 1.0, len(tags))[:, None]
    uv = uv_old + (1.0 - f) * d0 + f * d1
    a = np.repeat(uv[:-1], m, axis=0)
    b = np.repeat(uv[1:], m, axis=0)
    w = np.tile(np.arange(m) / m, len(uv) - 1)[:, None]
    dense = np.vstack([a + w * (b - a), uv[-1:]])
    X = np.asarray(gmsh.model.getValue(2, s, dense.ravel().tolist())).reshape(-1, 3)
    sl = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(X, axis=0), axis=1))])
    target = xi[1:-1] * sl[-1]
    new = np.c_[np.interp(target, sl, dense[:, 0]), np.interp(target, sl, dense[:, 1])]
    xyz = np.asarray(gmsh.model.getValue(2, s, new.ravel().tolist())).reshape(-1, 3)
    for tag, x, p in zip(tags[1:-1], xyz, new, strict=True):
        gmsh.model.mesh.setNode(tag, x.tolist(), p.tolist())


def relocate_patches(gmsh, patches: list, face_of_surface: dict[int, int], cuts: set[int],
                     size: float) -> dict:
    """Re-space the nodes of the transfinite pipe patches (see the module docstring).

    Parameters
    ----------
    gmsh : module
        The gmsh module, with the model meshed.
    patches : list of PatchSides
        The transfinite pipe patches with their sides (sides 0 and 2 the cuts).
    face_of_surface : dict
        Surface tag -> input face index.
    cuts : set of int
        The curves between two patches of the same face.
    size : float
        Element size (the smoothing length of the seam curves is twice it).

    Returns
    -------
    dict
        ``{"cut_pairs", "seam_curves", "patches"}``: how many cut pairs were re-spaced
        along the axis, single curves along their smoothed length, patches row by row.
    """
    sides: dict[int, list[int] | None] = {}
    for ps in patches:
        for side in ps.sides:
            for c in side:
                if c not in sides:
                    sides[c] = _curve_chain(gmsh, c)
    axial = {c for c in cuts if c in sides}
    rows = {ps.surface: _patch_rows(gmsh, ps, sides, axial) for ps in patches}
    by_face: dict[int, set[int]] = {}
    for c in axial:
        up, _ = gmsh.model.getAdjacencies(1, c)
        by_face.setdefault(face_of_surface[int(up[0])], set()).add(c)
    n_curves = n_pairs = 0
    for _, cs in sorted(by_face.items()):
        cs = sorted(c for c in cs if sides.get(c))
        if len(cs) == 2:
            up, _ = gmsh.model.getAdjacencies(1, cs[0])
            if _respace_pair(gmsh, cs[0], cs[1], sides, int(up[0]), size):
                n_pairs += 1
                continue
        for c in cs:
            _respace_curve(gmsh, c, sides[c], 2.0 * size)
            n_curves += 1
    for s, rs in rows.items():
        for tags, uv, xi, periods in rs or []:
            _respace_row(gmsh, s, tags, uv, xi, periods)
    return {"cut_pairs": n_pairs, "seam_curves": n_curves,
            "patches": sum(r is not None for r in rows.values())}
