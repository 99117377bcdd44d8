"""Disc end caps as five transfinite blocks (used by :mod:`pipeseam.meshing.driver`).

A planar face bounded by one circle (the end cap of a pipe) meshed unstructured gets a
quad with two sides on the circle somewhere (minSICN about 0.4).  Here it is split, in
gmsh's OCC kernel before anything is meshed, into the classic structured disc: a
central block and four O-grid blocks between it and the circle.  The circle is split
into four arcs at nodes of the discretisation it will have (the count solve of the pipe
patches, done here once beforehand), the arcs two by two of equal counts (``a``,
``N/2 - a``: any even count ``N`` around), at existing vertices of the circle (seam
ends) where that is possible; the central block's corners lie at :data:`RHO` of the
radius towards the arc ends, and its sides are circular arcs bulging outwards by
:data:`BULGE` degrees, so that all twelve angles at its corners are close to 120
degrees.  All five blocks are returned as four-sided faces for the count solver (arcs
opposite the central block's sides, the radial lines in one class).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["BULGES", "RHOS", "SMOOTHING", "smooth_discs", "split_discs"]

#: The central block's corners, as fractions of the radius, tried.
RHOS = tuple(np.round(np.arange(0.35, 0.776, 0.025), 3))

#: Degrees by which the central block's sides leave their chords at the corners, tried.
BULGES = tuple(np.arange(0.0, 37.6, 2.5))

#: Laplacian smoothing passes over a split disc's nodes (the circle's stay).
SMOOTHING = 60

#: Passes of node-by-node improvement after the smoothing.
CLIMB = 20


def _boundary_curves(gmsh, s: int) -> list[int]:
    return [abs(int(c)) for _, c in gmsh.model.getBoundary([(2, s)], combined=False,
                                                          oriented=False)]


def _disc(gmsh, s: int) -> dict | None:
    """Centre, radius, plane basis and circle curves of surface ``s`` if it is a full
    disc bounded by one circle (in one or more curves), else None."""
    if gmsh.model.getType(2, s) != "Plane":
        return None
    try:
        _, loops = gmsh.model.occ.getCurveLoops(s)
    except Exception:  # pragma: no cover - gmsh raises plain Exceptions
        return None
    if len(loops) != 1:
        return None
    curves = _boundary_curves(gmsh, s)
    if not curves or len(set(curves)) != len(curves) or \
            any(gmsh.model.getType(1, c) != "Circle" for c in curves):
        return None
    c = np.asarray(gmsh.model.occ.getCenterOfMass(2, s))
    pts = []
    for cv in curves:
        (t0,), (t1,) = gmsh.model.getParametrizationBounds(1, cv)
        pts.append(np.asarray(gmsh.model.getValue(1, cv, list(np.linspace(t0, t1, 5))))
                   .reshape(-1, 3))
    pts = np.vstack(pts)
    d = np.linalg.norm(pts - c, axis=1)
    r = float(d.mean())
    area = gmsh.model.occ.getMass(2, s)
    if r <= 0 or d.max() - d.min() > 1e-4 * r or abs(area - math.pi * r * r) > 1e-3 * area:
        return None
    uv = gmsh.model.getParametrization(2, s, list(c))
    n = np.asarray(gmsh.model.getNormal(s, list(uv)))
    n /= np.linalg.norm(n)
    e1 = pts[0] - c
    e1 -= (e1 @ n) * n
    e1 /= np.linalg.norm(e1)
    return {"surface": s, "centre": c, "radius": r, "e1": e1, "e2": np.cross(n, e1),
            "curves": curves}


def _nodes(gmsh, disc: dict, counts: dict[int, int], size: float) -> list[tuple[float, bool]]:
    """(angle, is a vertex) of the circle's nodes as they will be meshed, in order."""
    c, e1, e2 = disc["centre"], disc["e1"], disc["e2"]
    out: dict[float, bool] = {}
    for cv in disc["curves"]:
        n = counts.get(cv) or max(1, int(round(gmsh.model.occ.getMass(1, cv) / size)))
        (t0,), (t1,) = gmsh.model.getParametrizationBounds(1, cv)
        xs = np.asarray(gmsh.model.getValue(1, cv, list(np.linspace(t0, t1, n + 1))))
        for k, x in enumerate(xs.reshape(-1, 3)):
            a = math.atan2((x - c) @ e2, (x - c) @ e1) % (2 * math.pi)
            key = round(a, 9)
            out[key] = out.get(key, False) or k in (0, n)
    return sorted(out.items())


def _ends(nodes: list[tuple[float, bool]]) -> list[int] | None:
    """Indices of the four arc ends: ``i, i + a, i + h, i + h + a`` with ``h = N // 2``
    and ``a`` about ``h / 2``, as many of them vertices as possible, the arcs as close
    to quarter circles as possible."""
    nn = len(nodes)
    if nn < 8:
        return None
    h = nn // 2
    best, pick = None, None
    for a in sorted({h // 2, h - h // 2}):
        for i in range(nn):
            idx = [i % nn, (i + a) % nn, (i + h) % nn, (i + h + a) % nn]
            ang = [nodes[k][0] for k in idx]
            arcs = [(ang[(k + 1) % 4] - ang[k]) % (2 * math.pi) for k in range(4)]
            dev = max(abs(x - math.pi / 2) for x in arcs)
            score = (sum(nodes[k][1] for k in idx), -round(dev, 6))
            if best is None or score > best:
                best, pick = score, idx
    return pick


def _inner_side(p: np.ndarray, q: np.ndarray, bulge: float, n: int) -> np.ndarray:
    """``n + 1`` points evenly along the central block's side from ``p`` to ``q`` (2-D,
    the disc's centre at the origin): a circular arc leaving the chord by ``bulge``
    radians, outwards."""
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    if bulge <= 0:
        return p + t * (q - p)
    mid, chord = 0.5 * (p + q), float(np.linalg.norm(q - p))
    out = mid / np.linalg.norm(mid)
    rad = chord / (2 * math.sin(bulge))
    c = mid - rad * math.cos(bulge) * out
    a0, a1 = (math.atan2(*(x - c)[::-1]) for x in (p, q))
    da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
    a = a0 + t[:, 0] * da
    return c + rad * np.c_[np.cos(a), np.sin(a)]


def _coons(bottom: np.ndarray, top: np.ndarray, left: np.ndarray, right: np.ndarray
           ) -> np.ndarray:
    """Transfinite interpolation: grid ``x[i, j]`` with ``x[:, 0] = bottom``,
    ``x[:, -1] = top``, ``x[0] = left``, ``x[-1] = right``."""
    u = np.linspace(0, 1, len(bottom))[:, None, None]
    v = np.linspace(0, 1, len(left))[None, :, None]
    return ((1 - v) * bottom[:, None] + v * top[:, None] + (1 - u) * left[None]
            + u * right[None] - ((1 - u) * (1 - v) * bottom[0] + u * (1 - v) * bottom[-1]
                                 + (1 - u) * v * top[0] + u * v * top[-1]))


def _grid_quality(x: np.ndarray) -> float:
    """Least inverse condition number at the corners of the quads of grid ``x`` (-1 if
    one is inverted)."""
    cs = [x[:-1, :-1], x[1:, :-1], x[1:, 1:], x[:-1, 1:]]
    dets, icns = [], []
    for k in range(4):
        a, b = cs[(k + 1) % 4] - cs[k], cs[k - 1] - cs[k]
        det = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
        dets.append(det)
        icns.append(2 * np.abs(det) / np.maximum((a ** 2).sum(-1) + (b ** 2).sum(-1), 1e-300))
    d = np.concatenate([x.ravel() for x in dets])
    if not (np.all(d > 0) or np.all(d < 0)):
        return -1.0
    return float(min(q.min() for q in icns))


def _layout_quality(angles: list[float], arcs: list[int], m: int, rho: float,
                    bulge: float) -> float:
    """The predicted least quality of the five blocks on the unit disc: ``arcs[k]``
    elements on the arc from ``angles[k]`` to the next, ``m`` across the O-grid
    blocks, the central block's corners at ``rho``, its sides bulging by ``bulge``
    radians."""
    arcs = [arcs[0], arcs[1], arcs[0], arcs[1]]
    u = [np.array([math.cos(a), math.sin(a)]) for a in angles]
    inner = [rho * v for v in u]
    sides = [_inner_side(inner[k], inner[(k + 1) % 4], bulge, arcs[k]) for k in range(4)]
    r = np.linspace(rho, 1.0, m + 1)[:, None]
    worst = 1.0
    for k in range(4):
        da = (angles[(k + 1) % 4] - angles[k]) % (2 * math.pi)
        t = angles[k] + np.linspace(0, da, arcs[k] + 1)
        arc = np.c_[np.cos(t), np.sin(t)]
        worst = min(worst, _grid_quality(_coons(sides[k], arc, r * u[k], r * u[(k + 1) % 4])))
    centre = _coons(sides[0], sides[2][::-1], sides[3][::-1], sides[1])
    return min(worst, _grid_quality(centre))


def _layout(angles: list[float], arcs: list[int], radius: float, st) -> tuple[float, float]:
    """The central block's corner radius (fraction of the radius) and bulge (degrees)
    that give the best predicted quality (:func:`_layout_quality`), the count across
    the O-grid blocks being what the count solver will give them."""
    best = None
    for rho in RHOS:
        m = max(st.min_elements, int(round((1 - rho) * radius / st.size)))
        for bulge in BULGES:
            q = _layout_quality(angles, arcs, m, rho, math.radians(bulge))
            if best is None or q > best[0] + 1e-9:
                best = (q, rho, bulge)
    return best[1], best[2]


def _point(gmsh, x: np.ndarray) -> int:
    return gmsh.model.occ.addPoint(*map(float, x))


def _cut_lines(gmsh, disc: dict, angles: list[float], rho: float, bulge: float
               ) -> list[tuple[int, int]]:
    """The four radial lines and the central block's four sides, in the OCC kernel."""
    c, r, e1, e2 = disc["centre"], disc["radius"], disc["e1"], disc["e2"]
    u = [math.cos(a) * e1 + math.sin(a) * e2 for a in angles]
    outer = [_point(gmsh, c + r * v) for v in u]
    inner_x = [c + rho * r * v for v in u]
    inner = [_point(gmsh, x) for x in inner_x]
    lines = [gmsh.model.occ.addLine(o, i) for o, i in zip(outer, inner, strict=True)]
    b = math.radians(bulge)
    for k in range(4):
        p, q = inner_x[k], inner_x[(k + 1) % 4]
        mid, chord = 0.5 * (p + q), np.linalg.norm(q - p)
        if b <= 0:
            lines.append(gmsh.model.occ.addLine(inner[k], inner[(k + 1) % 4]))
            continue
        out = mid - c
        out /= np.linalg.norm(out)
        rad = chord / (2 * math.sin(b))
        centre = _point(gmsh, mid - rad * math.cos(b) * out)
        lines.append(gmsh.model.occ.addCircleArc(inner[k], centre, inner[(k + 1) % 4]))
        gmsh.model.occ.remove([(0, centre)])
    return [(1, t) for t in lines]


def _planned_counts(gmsh, face_of: dict[int, int], inp: list[int], patch: list[bool],
                    st) -> dict[int, int]:
    """The pipe patches' curve counts as the driver will solve them (without the free
    four-sided faces)."""
    from pipeseam.meshing._patch_sides import patch_sides
    from pipeseam.meshing.driver import _cuts, _solve_patch_counts

    tags = sorted(face_of)
    patches = [t for t in tags if patch[face_of[t]]]
    inp_of = {t: inp[face_of[t]] for t in tags}
    cuts = _cuts(gmsh, patches, inp_of)
    sides = {t: patch_sides(gmsh, t, cuts) for t in patches}
    sides = {t: ps for t, ps in sides.items() if ps is not None}
    if not sides:
        return {}
    lengths = {c: gmsh.model.occ.getMass(1, c) for ps in sides.values()
               for side in ps.sides for c in side}
    counts, _ = _solve_patch_counts(sides, lengths, inp_of, st)
    return counts


def _signature(gmsh, s: int) -> tuple[np.ndarray, float]:
    return np.asarray(gmsh.model.occ.getCenterOfMass(2, s)), gmsh.model.occ.getMass(2, s)


def split_discs(gmsh, face_of: dict[int, int], inp: list[int], patch: list[bool], st
                ) -> tuple[dict[int, int], dict]:
    """Split the disc end caps among the surfaces that are not pipe patches.

    Parameters
    ----------
    gmsh : module
        With the model read and synchronised, not meshed.
    face_of : dict
        gmsh surface tag -> index of the model's face.
    inp, patch : list
        Per model face: its input face, and whether it is a pipe patch.
    st : driver settings (``size``, ...)

    Returns
    -------
    face_of : dict
        The same for the surfaces after the split (tags may all have changed).
    blocks : dict
        Surface -> :class:`~pipeseam.meshing._patch_sides.PatchSides` of the discs'
        blocks.
    """
    discs = [d for t in sorted(face_of) if not patch[face_of[t]]
             for d in [_disc(gmsh, t)] if d is not None]
    if not discs:
        return face_of, {}
    counts = _planned_counts(gmsh, face_of, inp, patch, st)
    todo = []
    for d in discs:
        nodes = _nodes(gmsh, d, counts, st.size)
        idx = _ends(nodes)
        if idx is not None:
            angles = [nodes[k][0] for k in idx]
            arcs = [(idx[1] - idx[0]) % len(nodes), (idx[2] - idx[1]) % len(nodes)]
            d["rho"], d["bulge"] = _layout(angles, arcs, d["radius"], st)
            todo.append((d, angles))
    if not todo:
        return face_of, {}
    old = {t: (*_signature(gmsh, t), face_of[t]) for t in face_of}
    groups: dict[tuple, list] = {}
    for d, angles in todo:
        up = tuple(sorted(int(v) for v in gmsh.model.getAdjacencies(2, d["surface"])[0]))
        groups.setdefault(up, []).append((d, angles))
    new_lines: dict[int, list[tuple[int, int]]] = {}
    for up, members in groups.items():
        tools = []
        for d, angles in members:
            lines = _cut_lines(gmsh, d, angles, d["rho"], d["bulge"])
            new_lines[d["surface"]] = lines
            tools += lines
        objects = [(3, v) for v in up] or [(2, d["surface"]) for d, _ in members]
        gmsh.model.occ.fragment(objects, tools)
    gmsh.model.occ.synchronize()
    return _remap(gmsh, old, [d for d, _ in todo], face_of)


def _remap(gmsh, old: dict, discs: list[dict], face_of: dict[int, int]
           ) -> tuple[dict[int, int], dict]:
    """gmsh surface -> model face after the split, by centre of mass and area (the
    surfaces not split) or by lying in a disc; and the discs' blocks."""
    from pipeseam.meshing._patch_sides import patch_sides

    scale = max(d["radius"] for d in discs)
    disc_faces = {d["surface"]: face_of[d["surface"]] for d in discs}
    keep = [(c, a, k) for t, (c, a, k) in old.items() if t not in disc_faces]
    out: dict[int, int] = {}
    pieces: dict[int, list[int]] = {}
    for _, t in gmsh.model.getEntities(2):
        c, a = _signature(gmsh, t)
        hit = next((k for c0, a0, k in keep if np.linalg.norm(c - c0) <= 1e-6 * scale
                    and abs(a - a0) <= 1e-6 * max(a0, 1e-300)), None)
        if hit is None:
            for d in discs:
                off = c - d["centre"]
                n = np.cross(d["e1"], d["e2"])
                if abs(off @ n) <= 1e-6 * d["radius"] and np.linalg.norm(off) < d["radius"]:
                    hit = disc_faces[d["surface"]]
                    pieces.setdefault(d["surface"], []).append(t)
                    break
        if hit is None:  # pragma: no cover - nothing else changes
            c0, a0, hit = min(keep, key=lambda e: np.linalg.norm(c - e[0]))
        out[t] = hit
    blocks = {}
    for _, ts in pieces.items():
        if len(ts) != 5:
            continue
        shared: dict[int, int] = {}
        for t in ts:
            for c in _boundary_curves(gmsh, t):
                shared[c] = shared.get(c, 0) + 1
        inner = {c for c, k in shared.items() if k == 2}
        found = {}
        for t in ts:
            ps = patch_sides(gmsh, t, {c for c in _boundary_curves(gmsh, t)
                                       if c in inner and gmsh.model.getType(1, c) == "Line"})
            if ps is None or any(not side for side in ps.sides):
                break
            found[t] = ps
        else:
            blocks.update(found)
    return out, blocks


def _per_quad(x: np.ndarray, quads: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Each quad's least signed inverse condition number at its corners (3-D, planar:
    about gmsh's minSICN)."""
    p = x[quads]
    worst = np.full(len(quads), np.inf)
    for k in range(4):
        a, b = p[:, (k + 1) % 4] - p[:, k], p[:, k - 1] - p[:, k]
        det = np.cross(a, b) @ normal
        worst = np.minimum(worst, 2 * det / np.maximum((a ** 2).sum(1) + (b ** 2).sum(1),
                                                       1e-300))
    return worst


def _icn(x: np.ndarray, quads: np.ndarray, normal: np.ndarray) -> float:
    return float(_per_quad(x, quads, normal).min())


def _climb(x: np.ndarray, quads: np.ndarray, normal: np.ndarray, free: np.ndarray,
           passes: int = CLIMB) -> tuple[np.ndarray, float]:
    """Node by node, move each free node where the least quality of its quads is
    largest (the mean of its neighbours, or a step along the plane's axes), if that is
    better; returns the nodes and the least quality over all quads."""
    x = x.copy()
    at: dict[int, list[int]] = {}
    for k, q in enumerate(quads):
        for n in q:
            at.setdefault(int(n), []).append(k)
    nbrs = {n: np.unique(np.concatenate([quads[k] for k in ks])) for n, ks in at.items()}
    e1 = np.cross(normal, [1.0, 0.0, 0.0])
    if np.linalg.norm(e1) < 0.5:
        e1 = np.cross(normal, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    steps = np.array([e1, -e1, e2, -e2, e1 + e2, e1 - e2, -e1 + e2, -e1 - e2])
    for _ in range(passes):
        moved = False
        pq = _per_quad(x, quads, normal)
        low = np.zeros(len(x), dtype=bool)
        low[quads[pq < pq.min() + 0.1].ravel()] = True
        for n in np.flatnonzero(free & low):
            qs = quads[at[int(n)]]
            here = _icn(x, qs, normal)
            nb = nbrs[int(n)]
            h = float(np.min(np.linalg.norm(x[nb[nb != n]] - x[n], axis=1)))
            cands = x[n] + 0.05 * h * steps
            best_q, best_p = here, None
            for p in cands:
                old = x[n].copy()
                x[n] = p
                q = _icn(x, qs, normal)
                x[n] = old
                if q > best_q + 1e-9:
                    best_q, best_p = q, p
            if best_p is not None:
                x[n] = best_p
                moved = True
        if not moved:
            break
    return x, _icn(x, quads, normal)


def _smooth_one(gmsh, ts: list[int], iters: int) -> bool:
    """Laplacian smoothing of the blocks ``ts`` of one disc: every node but the
    circle's moves to the mean of its neighbours, in the disc's plane; the best of the
    passes (least quad corner quality) is kept if it is better than the transfinite
    grid.  The nodes on the cuts between blocks move too (the cuts are construction
    lines inside one planar face).  True if the nodes were moved."""
    quads, uses = [], {}
    for t in ts:
        types, _, enodes = gmsh.model.mesh.getElements(2, t)
        if list(types) != [3]:
            return False
        quads.append(np.asarray(enodes[0], dtype=np.int64).reshape(-1, 4))
        for c in _boundary_curves(gmsh, t):
            uses[c] = uses.get(c, 0) + 1
    q = np.vstack(quads)
    tags = np.unique(q)
    fixed: set[int] = set()
    for c in (c for c, k in uses.items() if k == 1):
        fixed.update(int(n) for n in gmsh.model.mesh.getNodes(1, c, includeBoundary=True)[0])
    row = {int(n): i for i, n in enumerate(tags)}
    x = np.array([gmsh.model.mesh.getNode(int(n))[0] for n in tags], dtype=float)
    qi = np.vectorize(row.get)(q)
    a, b = x[qi[:, 1]] - x[qi[:, 0]], x[qi[:, 3]] - x[qi[:, 0]]
    normal = np.cross(a, b).sum(0)
    normal /= np.linalg.norm(normal)
    edges = np.vstack([qi[:, [k, (k + 1) % 4]] for k in range(4)])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    free = np.array([int(n) not in fixed for n in tags])
    deg = np.bincount(edges.ravel(), minlength=len(tags)).astype(float)
    start = best_q = _icn(x, qi, normal)
    best = x
    for _ in range(iters):
        acc = np.zeros_like(x)
        np.add.at(acc, edges[:, 0], x[edges[:, 1]])
        np.add.at(acc, edges[:, 1], x[edges[:, 0]])
        y = x.copy()
        y[free] = acc[free] / deg[free, None]
        x = y
        qq = _icn(x, qi, normal)
        if qq > best_q:
            best_q, best = qq, x
    best, best_q = _climb(best, qi, normal, free)
    if best_q <= start + 1e-6:
        return False
    dims = {}
    for t in ts:
        for n in gmsh.model.mesh.getNodes(2, t)[0]:
            dims[int(n)] = (2, t)
    for c in (c for c, k in uses.items() if k == 2):
        for n in gmsh.model.mesh.getNodes(1, c)[0]:
            dims[int(n)] = (1, c)
    for n, i in row.items():
        if not free[i]:
            continue
        dim_tag = dims.get(n)
        par = (list(gmsh.model.getParametrization(*dim_tag, list(best[i])))
               if dim_tag is not None else [])
        gmsh.model.mesh.setNode(n, list(map(float, best[i])), par)
    return True


def smooth_discs(gmsh, blocks: dict, face_of: dict[int, int], iters: int = SMOOTHING
                 ) -> list[int]:
    """Smooth the meshes of the split discs (:func:`_smooth_one`, one disc at a time);
    returns the model faces smoothed."""
    by_face: dict[int, list[int]] = {}
    for t in blocks:
        by_face.setdefault(face_of[t], []).append(t)
    return [k for k, ts in sorted(by_face.items()) if _smooth_one(gmsh, ts, iters)]
