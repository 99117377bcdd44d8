"""Solver-quality triangulations of periodic pipe faces with holes (inner loops).

:func:`pipeseam.occ.refine.refine_face_mesh` rebuilds a periodic 2-loop face; this is
the same construction with the face's inner loops kept as holes: the hole loops are
unwrapped in the scaled ``(u, v)`` plane next to the two end loops, lattice points
inside a hole or too close to its loop are dropped, Delaunay triangles inside a hole
are removed, and every hole edge must be a mesh edge used once. All loop nodes keep
their positions, order and ``node_global`` ids.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import cKDTree

from ..errors import MeshError, require

require("OCP", "cad")

from OCP.BRepAdaptor import BRepAdaptor_Surface  # noqa: E402

from .refine import (  # noqa: E402
    RefineError,
    _check_boundary,
    _inside,
    _keep_clear,
    _lattice,
    _metric,
    _open_curve,
    _orient_like,
    _periodic_delaunay,
    _periodic_direction,
    _segment_samples,
    _to_uv,
    _wrap_param,
    _wrapped_steps,
)
from .tessellate import FaceMesh, LoopInfo  # noqa: E402

__all__ = ["refine_holed_face"]


def _hole_polygon(xy: np.ndarray, period: float, x0: float) -> np.ndarray:
    """A hole loop's ``(k, 2)`` points unwrapped into one contiguous polygon near ``x0``."""
    steps = _wrapped_steps(xy[:, 0], period)
    x = xy[0, 0] + np.r_[0.0, np.cumsum(steps)[:-1]]
    x = x - np.floor((x.mean() - x0) / period) * period
    return np.c_[x, xy[:, 1]]


#: Growth of the graded lattice's spacing per unit distance from a hole.
_GRADING = 0.5


def _graded_lattice(x0: float, length: float, ymin: float, ymax: float, H: float,
                    holes: list[np.ndarray], hole_h: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """Points of triangular lattices graded from each hole's spacing ``hole_h[k]`` (at the
    hole) to ``H`` (away from the holes), periodic in x over ``[x0, x0 + length)``.

    The target spacing at ``p`` is ``min(H, min_k hole_h[k] + _GRADING * dist(p, hole k))``;
    level ``L`` (spacing ``h0 * 2**L``, the last level ``H``) contributes the points whose
    target lies in its band, and a point closer than 0.6 of its spacing to a finer level's
    point is dropped.  Returns the points and each point's spacing.
    """
    h0 = min(hole_h)
    levels = [h0]
    while levels[-1] * 2.0 < H / 1.25:
        levels.append(levels[-1] * 2.0)
    levels.append(H)
    samples, owner = [], []
    for k, hp in enumerate(holes):
        pts = _segment_samples([np.vstack([hp, hp[:1]])], 4)
        for shift in (-length, 0.0, length):
            samples.append(pts + [shift, 0.0])
            owner.append(np.full(len(pts), k))
    samples, owner = np.vstack(samples), np.concatenate(owner)
    base_h = np.asarray(hole_h)[owner]
    reach = (H - h0) / _GRADING
    ylo = max(ymin, float(min(hp[:, 1].min() for hp in holes)) - reach)
    yhi = min(ymax, float(max(hp[:, 1].max() for hp in holes)) + reach)
    tree = cKDTree(samples)
    out, spacing = [], []
    accepted = None
    for L, hl in enumerate(levels):
        top = L == len(levels) - 1
        lat, hx = _lattice(x0, length, ymin, ymax, hl) if top else _lattice(x0, length, ylo, yhi, hl)
        if not len(lat):
            continue
        # the target spacing: nearest few hole samples (holes of different spacing)
        kq = min(8, len(samples))
        d, j = tree.query(lat, k=kq)
        d, j = np.atleast_2d(d), np.atleast_2d(j)
        target = np.minimum(H, np.min(base_h[j] + _GRADING * d, axis=1))
        sel = target >= hl if top else (target < levels[L + 1]) & (target >= (hl if L else 0.0))
        lat = lat[sel]
        if accepted is not None and len(lat):
            wrapped = np.vstack([accepted + [shift, 0.0] for shift in (-length, 0.0, length)])
            dd, _ = cKDTree(wrapped).query(lat)
            lat = lat[dd > 0.6 * hx]
        if not len(lat):
            continue
        out.append(lat)
        spacing.append(np.full(len(lat), hx))
        accepted = lat if accepted is None else np.vstack([accepted, lat])
    if not out:
        return np.zeros((0, 2)), np.zeros(0)
    return np.vstack(out), np.concatenate(spacing)


def refine_holed_face(fm: FaceMesh, ends: tuple[int, int], *, first_id: int = 0) -> FaceMesh:
    """Rebuild the triangulation of a periodic pipe face with holes.

    Parameters
    ----------
    fm : FaceMesh
        Welded BRepMesh triangulation of a periodic face with more than two loops.
    ends : (int, int)
        Indices into ``fm.loops`` of the two end loops (they wind around the period).
    first_id : int
        ``node_global`` id of the first new interior node.

    Returns
    -------
    FaceMesh
        A copy of ``fm`` with the new mesh; ``loops`` in the same order as ``fm.loops``.

    Raises
    ------
    RefineError
        Not periodic, or the new triangulation failed a check.
    """
    if fm.is_empty or len(fm.loops) <= 2 or not fm.native_seam_edges:
        raise RefineError("only periodic faces with holes are refined here")
    surf = BRepAdaptor_Surface(fm.face)
    holes = [k for k in range(len(fm.loops)) if k not in ends]
    loops_old = [fm.loops[k].nodes for k in (*ends, *holes)]
    uv_all = [fm.uv[n] for n in loops_old]
    d, period = _periodic_direction(surf, uv_all[:2])
    xy = [uv if d == 0 else uv[:, ::-1] for uv in uv_all]
    curves = [_open_curve(c, period) for c in xy[:2]]
    # the two end curves side by side (their first nodes need not be at the same angle)
    curves[1] = curves[1] - [np.round((curves[1][:, 0].mean() - curves[0][:, 0].mean()) / period) * period, 0.0]
    samples = np.vstack([c[:-1] for c in curves])
    sx, sy = _metric(surf, d, _wrap_param(_to_uv(samples, d), surf, d, period))
    if not (sx > 0 and sy > 0):
        raise RefineError("degenerate surface metric")
    scale = np.array([sx, sy])
    length = period * sx
    sc = [c * scale for c in curves]
    x0 = float(sc[0][0, 0])
    hole_polys = [_hole_polygon(h, period, x0 / sx) * scale for h in xy[2:]]
    loop_pts = [fm.vertices[n] for n in loops_old]
    spacing = [np.linalg.norm(np.roll(p, -1, 0) - p, axis=1) for p in loop_pts]
    # the end loops' spacing, but at most twice the holes' (the hole fill needs the
    # triangles around a hole not much larger than its loop's edges)
    H = float(np.mean(np.concatenate(spacing[:2])))
    h = float(min(H, 2.0 * np.mean(np.concatenate(spacing[2:]))))
    three = [np.vstack([c[:-1] + [k * length, 0.0] for k in (-1, 0, 1)] + [c[-1:] + [length, 0.0]]) for c in sc]
    polygon = np.vstack([three[0], three[1][::-1]])
    hole_copies = [hp + [k * length, 0.0] for hp in hole_polys for k in (-1, 0, 1)]
    ymin = float(min(c[:, 1].min() for c in sc))
    ymax = float(max(c[:, 1].max() for c in sc))
    if h >= H / 2.0:
        lat, hx = _lattice(x0, length, ymin, ymax, h)
        local = np.full(len(lat), hx)
    else:
        # holes much finer than the end loops: a lattice graded from the holes' spacing
        # out to the end loops' (a uniform one at the holes' spacing can be 50x larger)
        hole_h = [min(H, 2.0 * float(np.mean(sp))) for sp in spacing[2:]]
        lat, local = _graded_lattice(x0, length, ymin, ymax, H, hole_polys, hole_h)
        hx = float(local.min()) if len(local) else h
    keep = _inside(lat, polygon) if len(lat) else np.zeros(0, bool)
    for hp in hole_copies:
        if keep.any():
            keep &= ~_inside(lat, hp)
    lat, local = lat[keep], local[keep]
    # clear of the end loops and the holes (their copies a period either side too)
    lat = lat[_keep_clear(lat, local, three + [np.vstack([hp, hp[:1]]) for hp in hole_copies])]
    nb = [len(n) for n in loops_old]
    bnd = np.vstack([xy[0], xy[1]] + [hp / scale for hp in hole_polys]) * scale
    n_fixed = len(bnd)
    pts = np.vstack([bnd, lat]) if len(lat) else bnd
    starts = np.r_[0, np.cumsum(nb)[:-1]]
    loops_new = [s + np.arange(k) for s, k in zip(starts, nb, strict=True)]
    base, tris, offs = _periodic_delaunay(pts, length, x0, polygon, n_fixed, hx, None)
    cen = (base[tris] + np.stack([offs * length, np.zeros_like(offs, dtype=float)], -1)).mean(1)
    in_hole = np.zeros(len(tris), bool)
    for hp in hole_copies:
        in_hole |= _inside(cen, hp)
    tris = tris[~in_hole]
    _check_boundary(tris, loops_new)
    used = np.zeros(len(base), bool)
    used[tris.ravel()] = True
    if not used[:n_fixed].all():
        raise RefineError("a loop node is not used by the refined triangulation")
    if not used.all():
        new = np.cumsum(used) - 1
        base, tris = base[used], new[tris]
    inner_uv = _wrap_param(_to_uv(base[n_fixed:] / scale, d), surf, d, period)
    inner = np.array([[q.X(), q.Y(), q.Z()] for q in (surf.Value(float(u), float(v)) for u, v in inner_uv)])
    order = np.concatenate(loops_old)
    verts = np.vstack([fm.vertices[order], inner.reshape(-1, 3)])
    uv = np.vstack([fm.uv[order], inner_uv])
    tris = _orient_like(fm, order, verts, tris)
    from ..mesh_topology import validate_mesh

    try:
        validate_mesh(verts, tris, max_loops=None)
    except MeshError as exc:
        raise RefineError(f"the refined mesh is not valid: {exc}") from exc
    remap = -np.ones(len(fm.vertices), dtype=np.int64)
    remap[order] = np.arange(len(order))
    loops = [
        LoopInfo(nodes=remap[lp.nodes], edges=list(lp.edges), edge_nodes=[remap[e] for e in lp.edge_nodes])
        for lp in fm.loops
    ]
    node_global = np.r_[fm.node_global[order], first_id + np.arange(len(inner), dtype=np.int64)]
    return dataclasses.replace(
        fm, vertices=verts, faces=tris.astype(np.int64), uv=uv, loops=loops, node_global=node_global,
        seam_nodes=[remap[s[[0, -1]]] for s in fm.seam_nodes], warnings=list(fm.warnings),
    )
