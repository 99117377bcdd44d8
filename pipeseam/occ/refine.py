"""Solver-quality triangulations of periodic pipe faces.

``BRepMesh`` gives a straight cylinder only its two rings of boundary nodes
and long slivers between them; the core's 1-ring curvature fit needs interior
vertices and near-isotropic triangles.  :func:`refine_face_mesh` rebuilds the
triangulation of a welded periodic face (a 2-loop annulus) as follows:

1. keep every loop node of the BRepMesh triangulation exactly (same position,
   same order, same ``node_global`` id, so the correspondence with the
   neighbouring faces' nodes is kept); the interior nodes of the native seam
   are dropped (they belong to this face only);
2. unwrap the periodic parameter around the native seam and scale the
   ``(u, v)`` plane by the mean surface metric ``|S_u|``, ``|S_v|``, so that
   distances there approximate distances in 3-D;
3. put interior points on a hexagonal lattice whose spacing is the mean loop
   node spacing (an integer number of points per period), keeping only those
   inside the face and not too close to a loop;
4. Delaunay-triangulate the boundary and interior points in three copies of
   the period side by side, keep the middle copy's triangles that lie inside
   the face, and fold the indices back (this welds the seam again);
5. relax the interior points (a few Laplacian passes, re-triangulating each
   time) and evaluate them with ``BRepAdaptor_Surface.Value``.

The result is checked: every loop edge must be a mesh edge used by exactly one
triangle, the mesh must pass :func:`pipeseam.validate_mesh` as a 2-loop annulus,
and its triangles must face the same way as BRepMesh's.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.spatial import Delaunay, cKDTree

from ..errors import MeshError, require
from .errors import BRepError

require("OCP", "cad")

from OCP.BRepAdaptor import BRepAdaptor_Surface  # noqa: E402
from OCP.gp import gp_Pnt, gp_Vec  # noqa: E402

from .tessellate import FaceMesh, LoopInfo  # noqa: E402

__all__ = ["DEFAULT_ANGULAR_DEFLECTION", "RefineError", "min_angles_deg", "refine_face_mesh"]

#: Angular deflection (radians) for BRepMesh that gives about 48 nodes on a circular loop
#: (BRepMesh puts about ``4 pi / angular_deflection`` nodes on a full circle).
DEFAULT_ANGULAR_DEFLECTION = 2.0 * math.pi / 24.0


class RefineError(BRepError):
    """A face's triangulation could not be refined (the BRepMesh one is kept)."""


def min_angles_deg(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Smallest interior angle of each triangle, in degrees.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int

    Returns
    -------
    (m,) float
    """
    p = vertices[faces]
    out = np.full(len(faces), 180.0)
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        c = np.einsum("ij,ij->i", a, b)
        s = np.linalg.norm(np.cross(a, b), axis=1)
        out = np.minimum(out, np.degrees(np.arctan2(s, c)))
    return out


def _wrapped_steps(x: np.ndarray, period: float) -> np.ndarray:
    """Steps along a closed cycle of values, each wrapped into [-P/2, P/2)."""
    d = np.diff(np.r_[x, x[:1]])
    return (d + 0.5 * period) % period - 0.5 * period


def _periodic_direction(surf, loops_uv: list[np.ndarray]) -> tuple[int, float]:
    """The parameter (0 = u, 1 = v) both loops wind around once, and its period."""
    cands = []
    if surf.IsUPeriodic():
        cands.append((0, surf.UPeriod()))
    elif surf.IsUClosed():
        cands.append((0, surf.LastUParameter() - surf.FirstUParameter()))
    if surf.IsVPeriodic():
        cands.append((1, surf.VPeriod()))
    elif surf.IsVClosed():
        cands.append((1, surf.LastVParameter() - surf.FirstVParameter()))
    for d, period in cands:
        if not period > 0:
            continue
        nets = [abs(_wrapped_steps(uv[:, d], period).sum()) for uv in loops_uv]
        if all(abs(n - period) < 0.25 * period for n in nets):
            return d, float(period)
    raise RefineError("the loops do not wind around a periodic parameter of the surface")


def _open_curve(xy: np.ndarray, period: float) -> np.ndarray:
    """A closed loop of (x, y) points (x periodic) unwrapped into an open curve with
    ``k + 1`` points running in +x, its last point one period after its first."""
    steps = _wrapped_steps(xy[:, 0], period)
    x = xy[0, 0] + np.r_[0.0, np.cumsum(steps)]
    y = np.r_[xy[:, 1], xy[:1, 1]]
    curve = np.c_[x, y]
    return curve if x[-1] > x[0] else curve[::-1]


def _periodic_strands(curves: list[np.ndarray], x0: float, length: float,
                      reach: int = 2) -> list[np.ndarray]:
    """Each open curve (``k + 1`` points, running one period in +x) repeated into one
    strand over several periods, aligned with the window ``[x0, x0 + length)``.

    The loops need not start at the same x (BRepMesh starts each loop at a vertex of
    its own, anywhere in the period): each curve is first shifted by whole periods so
    that it starts in ``(x0 - length, x0]``, then copied ``reach`` periods either side.
    Every strand then covers ``[x0 - reach * length, x0 + reach * length]`` whatever the
    loops' starting points, and the two edges closing the polygon made of the two
    strands lie beyond one period either side of the window, where no point is tested.
    """
    out = []
    for c in curves:
        c = c + [math.floor((x0 - c[0, 0]) / length) * length, 0.0]  # start in (x0 - L, x0]
        if c[0, 0] > x0:  # rounding at a start exactly one period before x0
            c = c - [length, 0.0]
        ks = range(-reach, reach + 1)
        out.append(np.vstack([c[:-1] + [k * length, 0.0] for k in ks]
                             + [c[-1:] + [reach * length, 0.0]]))
    return out


def _inside(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test; ``polygon`` ``(k, 2)`` closed implicitly.

    Points are sorted by y once; each polygon edge then tests only the points in its
    own y band (a slice of that order), so the cost follows the crossings, not
    points x edges.
    """
    points = np.asarray(points, dtype=float)
    a = np.asarray(polygon, dtype=float)
    b = np.roll(a, -1, axis=0)
    order = np.argsort(points[:, 1], kind="stable")
    ys = points[order, 1]
    xs = points[order, 0]
    parity = np.zeros(len(points), dtype=np.int64)
    lo_y, hi_y = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    # a point crosses edge (a, b) when min(ay, by) <= py < max(ay, by): (a.y > py) != (b.y > py)
    lo = np.searchsorted(ys, lo_y, side="left")
    hi = np.searchsorted(ys, hi_y, side="left")
    for k in np.flatnonzero(hi > lo):
        sl = slice(lo[k], hi[k])
        ay, by = a[k, 1], b[k, 1]
        x = a[k, 0] + (ys[sl] - ay) * (b[k, 0] - a[k, 0]) / (by - ay)
        parity[sl] += xs[sl] < x
    out = np.empty(len(points), dtype=bool)
    out[order] = (parity % 2) == 1
    return out


def _metric(surf, d: int, samples: np.ndarray) -> tuple[float, float]:
    """Mean ``|S_x|`` and ``|S_y|`` at ``samples`` ``(k, 2)`` (x the periodic parameter)."""
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
    nu, nv = [], []
    for u, v in samples:
        surf.D1(float(u), float(v), p, du, dv)
        nu.append(du.Magnitude())
        nv.append(dv.Magnitude())
    su, sv = float(np.mean(nu)), float(np.mean(nv))
    return (su, sv) if d == 0 else (sv, su)


def _to_uv(xy: np.ndarray, d: int) -> np.ndarray:
    return xy if d == 0 else xy[:, ::-1]


def _wrap_param(uv: np.ndarray, surf, d: int, period: float) -> np.ndarray:
    first = surf.FirstUParameter() if d == 0 else surf.FirstVParameter()
    out = uv.copy()
    out[:, d] = first + (out[:, d] - first) % period
    return out


def _lattice(xmin: float, length: float, ymin: float, ymax: float, h: float) -> np.ndarray:
    nx = max(3, int(round(length / h)))
    hx = length / nx
    hy = hx * math.sqrt(3.0) / 2.0
    ny = int(math.ceil((ymax - ymin) / hy)) + 1
    j = np.arange(ny)
    i = np.arange(nx)
    x = xmin + (i[None, :] + 0.5 * (j[:, None] % 2)) * hx
    y = np.broadcast_to(ymin + j[:, None] * hy, x.shape)
    return np.c_[x.ravel(), y.ravel()], hx


def _segment_samples(chains: list[np.ndarray], per: int = 5) -> np.ndarray:
    """``per`` evenly spaced points on every segment of the open ``(k, 2)`` chains (a
    segment's end is its successor's start), for distances to the loops."""
    out = []
    for c in chains:
        seg = np.diff(c, axis=0)
        out.extend(c[:-1] + f * seg for f in np.linspace(0.0, 1.0, per, endpoint=False))
    return np.vstack(out)


def _keep_clear(points: np.ndarray, spacing, chains: list[np.ndarray]) -> np.ndarray:
    """Mask of the lattice ``points`` that may join the loop nodes: farther than 0.6 of
    their ``spacing`` from every loop (``chains``) and outside every loop segment's
    diametral circle (:func:`_clear_diametral`)."""
    if not len(points):
        return np.zeros(0, dtype=bool)
    dist, _ = cKDTree(_segment_samples(chains)).query(points)
    return (dist > 0.6 * np.asarray(spacing)) & _clear_diametral(points, chains)


def _clear_diametral(points: np.ndarray, chains: list[np.ndarray]) -> np.ndarray:
    """Mask of the ``points`` outside every diametral circle of the chains' segments
    (open ``(k, 2)`` point chains): with none inside, each segment is a Gabriel edge,
    hence an edge of the Delaunay triangulation (long loop edges next to a fine
    lattice otherwise go missing)."""
    keep = np.ones(len(points), dtype=bool)
    if not len(points):
        return keep
    a = np.vstack([c[:-1] for c in chains])
    b = np.vstack([c[1:] for c in chains])
    mid, rad = 0.5 * (a + b), 0.5 * np.linalg.norm(b - a, axis=1)
    tree = cKDTree(points)
    for hits in tree.query_ball_point(mid, rad * (1.0 + 1e-9)):
        keep[hits] = False
    return keep


def _periodic_delaunay(pts: np.ndarray, length: float, x0: float, polygon: np.ndarray,
                       n_fixed: int, h: float, band: float | None):
    """A Delaunay triangulation periodic in x: the points wrapped into ``[x0, x0 + length)``,
    the triangles (indices into them) and each corner's period offset."""
    n = len(pts)
    base = pts.copy()
    base[:, 0] = x0 + (base[:, 0] - x0) % length
    # a fixed tiny perturbation, the same in every copy, decides cocircular cases
    # (regular loops next to the lattice) consistently in all three copies
    jit = np.random.default_rng(0).uniform(-1.0, 1.0, base.shape) * (2e-3 * h)
    jit[:n_fixed] = 0.0  # loop nodes stay put (a loop can be a straight row)
    # the period plus a band of copies on either side (wide enough for the circumcircles
    # of a good triangulation; the whole period when it is narrow)
    w = length if band is None else min(length, band * h)
    lo = np.flatnonzero(base[:, 0] >= x0 + length - w)
    hi = np.flatnonzero(base[:, 0] < x0 + w)
    ids = np.r_[lo, np.arange(n), hi]
    copy = np.r_[np.full(len(lo), -1), np.zeros(n, dtype=int), np.ones(len(hi), dtype=int)]
    shift = np.c_[copy * length, np.zeros(len(ids))]
    tri = Delaunay(base[ids] + jit[ids] + shift).simplices
    cen = (base[ids] + shift)[tri].mean(axis=1)
    eps = 1e-6 * length
    keep = (cen[:, 0] >= x0 - eps) & (cen[:, 0] < x0 + length + eps)
    tri, cen = tri[keep], cen[keep]
    # a triangle with an interior point as a corner is inside the face once the loop
    # edges are mesh edges (checked afterwards); test the others' centroids
    loop_only = np.all((tri % n) < n_fixed, axis=1)
    inside = np.ones(len(tri), dtype=bool)
    inside[loop_only] = _inside(cen[loop_only], polygon)
    tri = tri[inside]
    idx, offs = ids[tri], copy[tri]
    # the copies at either end of the period: keep each triangle once (key: its
    # corners sorted by index with their period offsets relative to the first)
    o = np.argsort(idx, axis=1, kind="stable")
    si = np.take_along_axis(idx, o, axis=1)
    so = np.take_along_axis(offs, o, axis=1)
    key = np.c_[si, so - so[:, :1]]
    _, first = np.unique(key, axis=0, return_index=True)
    first = np.sort(first)
    return base, idx[first], offs[first]


def _signed_areas(pts: np.ndarray, tris: np.ndarray, offs: np.ndarray,
                  length: float) -> np.ndarray:
    """Signed areas of the triangles in the unwrapped (periodic) plane."""
    q = pts[tris] + np.stack([offs * length, np.zeros_like(offs, dtype=float)], axis=-1)
    a, b = q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]
    return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])


def _check_boundary(tris: np.ndarray, loops: list[np.ndarray]) -> None:
    n = int(tris.max()) + 1
    e = np.sort(tris[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    keys, counts = np.unique(e[:, 0] * n + e[:, 1], return_counts=True)
    if np.any(counts > 2):
        raise RefineError("the refined triangulation has non-manifold edges")
    for lp in loops:
        le = np.sort(np.c_[lp, np.roll(lp, -1)], axis=1)
        lk = le[:, 0] * n + le[:, 1]
        pos = np.clip(np.searchsorted(keys, lk), 0, len(keys) - 1)
        if not (np.all(keys[pos] == lk) and np.all(counts[pos] == 1)):
            raise RefineError("a loop edge is missing from the refined triangulation")


def _relax(pts: np.ndarray, tris: np.ndarray, offs: np.ndarray, n_fixed: int,
           length: float) -> np.ndarray:
    """One Laplacian pass over the interior points (x periodic with ``length``)."""
    acc = np.zeros_like(pts)
    cnt = np.zeros(len(pts))
    for a in range(3):
        for b in range(3):
            if a == b:
                continue
            i, j = tris[:, a], tris[:, b]
            q = pts[j] + np.c_[(offs[:, b] - offs[:, a]) * length, np.zeros(len(j))]
            np.add.at(acc, i, q)
            np.add.at(cnt, i, 1.0)
    out = pts.copy()
    free = np.arange(len(pts)) >= n_fixed
    free &= cnt > 0
    out[free] = 0.5 * pts[free] + 0.5 * acc[free] / cnt[free, None]
    return out


def refine_face_mesh(
    fm: FaceMesh,
    *,
    edge_length: float | None = None,
    relax: int = 1,
    first_id: int = 0,
    band: float | None = 8.0,
) -> FaceMesh:
    """A solver-quality triangulation of a welded periodic 2-loop face.

    Parameters
    ----------
    fm : FaceMesh
        The welded BRepMesh triangulation (from :func:`pipeseam.occ.tessellate`)
        of a face with a native seam and two loops winding around it.
    edge_length : float, optional
        Target edge length in model units; default the mean loop edge length.
    relax : int
        Laplacian smoothing passes of the interior points.
    first_id : int
        ``node_global`` id of the first new interior node (pass one more than the
        largest id in the model, so ids stay unique).
    band : float or None
        Width, in edge lengths, of the band of periodic copies triangulated on either
        side of the period (``None``: a whole period each side, slower but safe for
        faces whose triangles are large compared with the lattice).

    Returns
    -------
    FaceMesh
        A copy of ``fm`` with the new vertices, triangles, ``uv`` (the interior
        points' parameters wrapped into the surface's range), loops (same nodes
        in the same order, renumbered: loop nodes come first) and ids.

    Raises
    ------
    RefineError
        The face is not a periodic 2-loop annulus, or the refined triangulation
        failed a check.
    """
    if fm.is_empty or len(fm.loops) != 2 or not fm.native_seam_edges:
        raise RefineError("only periodic faces with two loops are refined")
    surf = BRepAdaptor_Surface(fm.face)
    loops_old = [lp.nodes for lp in fm.loops]
    loops_uv = [fm.uv[n] for n in loops_old]
    d, period = _periodic_direction(surf, loops_uv)
    xy_loops = [uv if d == 0 else uv[:, ::-1] for uv in loops_uv]
    curves = [_open_curve(xy, period) for xy in xy_loops]

    # metric from samples on the loops and blends between them
    m = 16
    blends = []
    for t in (0.25, 0.5, 0.75):
        s = np.linspace(0, 1, m, endpoint=False)
        ca = np.array([np.interp(s * (len(c) - 1), np.arange(len(c)), c[:, k]).T
                       for c in curves for k in (0, 1)]).reshape(2, 2, m)
        blends.append(((1 - t) * ca[0] + t * ca[1]).T)
    samples_xy = np.vstack([c[:-1] for c in curves] + blends)
    samples_uv = _wrap_param(_to_uv(samples_xy, d), surf, d, period)
    sx, sy = _metric(surf, d, samples_uv)
    if not (sx > 0 and sy > 0):
        raise RefineError("degenerate surface metric")
    scale = np.array([sx, sy])
    length = period * sx

    loop_pts = [fm.vertices[n] for n in loops_old]
    spacing = float(np.mean(np.concatenate(
        [np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1) for p in loop_pts])))
    h = float(edge_length) if edge_length else spacing
    if not h > 0:
        raise RefineError("zero loop spacing")

    sc = [c * scale for c in curves]  # scaled open curves, k+1 points each
    x0 = float(sc[0][0, 0])
    # the face between the loops, a few periods wide around the lattice's window (the
    # loops' copies aligned with it, so that the polygon's closing edges stay far away)
    strands = _periodic_strands(sc, x0, length)
    polygon = np.vstack([strands[0], strands[1][::-1]])
    ymin = float(min(c[:, 1].min() for c in sc))
    ymax = float(max(c[:, 1].max() for c in sc))
    lat, hx = _lattice(x0, length, ymin, ymax, h)
    lat = lat[_inside(lat, polygon)] if len(lat) else lat
    # clear of the loops (all the strands' periods)
    lat = lat[_keep_clear(lat, hx, strands)]

    nb = [len(n) for n in loops_old]
    bnd = np.vstack(xy_loops) * scale
    n_fixed = len(bnd)
    pts = np.vstack([bnd, lat]) if len(lat) else bnd
    loops_new = [np.arange(nb[0]), nb[0] + np.arange(nb[1])]

    pts, tris, offs = _periodic_delaunay(pts, length, x0, polygon, n_fixed, hx, band)
    for _ in range(relax):
        moved = _relax(pts, tris, offs, n_fixed, length)
        before, after = _signed_areas(pts, tris, offs, length), _signed_areas(moved, tris,
                                                                               offs, length)
        pts = moved
        if np.any(np.sign(after) != np.sign(before)) or np.any(np.abs(after) < 1e-3 * hx**2):
            # a triangle folded over: triangulate the relaxed points afresh
            pts, tris, offs = _periodic_delaunay(pts, length, x0, polygon, n_fixed, hx, band)
    _check_boundary(tris, loops_new)
    used = np.zeros(len(pts), dtype=bool)
    used[tris.ravel()] = True
    if not used[:n_fixed].all():
        raise RefineError("a loop node is not used by the refined triangulation")
    if not used.all():  # interior points that fell outside: drop them
        new = np.cumsum(used) - 1
        pts, tris = pts[used], new[tris]

    # 3-D positions: loop nodes exactly as before, interior points on the surface
    inner_xy = pts[n_fixed:] / scale
    inner_uv = _wrap_param(_to_uv(inner_xy, d), surf, d, period)
    inner = np.empty((len(inner_uv), 3))
    for i, (u, v) in enumerate(inner_uv):
        p = surf.Value(float(u), float(v))
        inner[i] = (p.X(), p.Y(), p.Z())
    order = np.concatenate(loops_old)
    verts = np.vstack([fm.vertices[order], inner])
    uv = np.vstack([fm.uv[order], inner_uv])
    tris = _orient_like(fm, order, verts, tris)
    from ..mesh_topology import validate_mesh

    try:
        validate_mesh(verts, tris)
    except MeshError as exc:
        raise RefineError(f"the refined mesh is not valid: {exc}") from exc
    remap = -np.ones(len(fm.vertices), dtype=np.int64)
    remap[order] = np.arange(len(order))
    loops = [LoopInfo(nodes=remap[lp.nodes], edges=list(lp.edges),
                      edge_nodes=[remap[e] for e in lp.edge_nodes]) for lp in fm.loops]
    node_global = np.r_[fm.node_global[order],
                        first_id + np.arange(len(inner), dtype=np.int64)]
    seam_nodes = [remap[s[[0, -1]]] for s in fm.seam_nodes]
    return dataclasses.replace(
        fm, vertices=verts, faces=tris.astype(np.int64), uv=uv, loops=loops,
        node_global=node_global, seam_nodes=seam_nodes,
        warnings=list(fm.warnings),
    )


def _orient_like(fm: FaceMesh, order: np.ndarray, verts: np.ndarray,
                 tris: np.ndarray) -> np.ndarray:
    """Flip ``tris`` if their normals at the loop nodes oppose BRepMesh's."""
    from .classify import vertex_normals

    old = vertex_normals(fm.vertices, fm.faces)[order]
    new = vertex_normals(verts, tris)[: len(order)]
    if float(np.einsum("ij,ij->i", old, new).sum()) < 0:
        tris = tris[:, [0, 2, 1]]
    return tris
