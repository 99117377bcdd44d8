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
opposite the central block's sides, the radial lines in one class).  The split is
first tried on the count solve alone (:func:`_keeps_counts`, the new curves not yet
made) and checked again once made: where it would give the pipe patches other counts
(fewer, or more than :data:`RAISE` more: e.g. a small pipe with 10 around whose disc
wants 12, or counts along a pipe that drop because the discs alone lift it to
``min_around``), the model is read again as it was and no disc is split.  After
meshing, each disc's nodes but the circle's are smoothed (:func:`smooth_discs`).
"""

from __future__ import annotations

import math

import numpy as np

from pipeseam.meshing._free_faces import curve_uses, face_quads, smoothed
from pipeseam.meshing._patch_sides import curve_points

__all__ = ["BULGES", "RHOS", "SMOOTHING", "smooth_discs", "split_discs"]

#: The central block's corners, as fractions of the radius, tried.
RHOS = tuple(np.round(np.arange(0.35, 0.776, 0.025), 3))

#: Degrees by which the central block's sides leave their chords at the corners, tried.
BULGES = tuple(np.arange(0.0, 37.6, 2.5))

#: How much more (a fraction; at least 2) a disc split may make the count solve give
#: a pipe patch curve than it has without the split.
RAISE = 0.2

#: Laplacian smoothing passes over a split disc's nodes (the circle's stay).
SMOOTHING = 60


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
    pts = np.vstack([curve_points(gmsh, cv, 5)[1] for cv in curves])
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
    """(angle, is a vertex) of the circle's nodes as they will be meshed, in order;
    ``disc["on"]``: curve -> the indices of its nodes in that order."""
    c, e1, e2 = disc["centre"], disc["e1"], disc["e2"]
    out: dict[float, bool] = {}
    keys: dict[int, list[float]] = {}
    for cv in disc["curves"]:
        n = counts.get(cv) or max(1, int(round(gmsh.model.occ.getMass(1, cv) / size)))
        for k, x in enumerate(curve_points(gmsh, cv, n + 1)[1]):
            a = math.atan2((x - c) @ e2, (x - c) @ e1) % (2 * math.pi)
            key = round(a, 9)
            if key >= round(2 * math.pi, 9):  # the same as 0
                key = 0.0
            out[key] = out.get(key, False) or k in (0, n)
            keys.setdefault(cv, []).append(key)
    nodes = sorted(out.items())
    at = {k: i for i, (k, _) in enumerate(nodes)}
    disc["on"] = {cv: {at[k] for k in ks} for cv, ks in keys.items()}
    return nodes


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
    the O-grid blocks being what the count solver will give them (remembered: a model
    is often meshed twice, and alike discs are common)."""
    key = (tuple(angles), tuple(arcs), radius, st.size, st.min_elements)
    if key not in _LAYOUTS:
        if len(_LAYOUTS) > 4096:
            _LAYOUTS.clear()
        _LAYOUTS[key] = _best_layout(angles, arcs, radius, st)
    return _LAYOUTS[key]


_LAYOUTS: dict[tuple, tuple[float, float]] = {}


def _best_layout(angles: list[float], arcs: list[int], radius: float, st
                 ) -> tuple[float, float]:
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
                    st, blocks: dict | None = None):
    """The pipe patches' curve counts as the driver will solve them (without the free
    four-sided faces)."""
    from pipeseam.meshing._free_faces import four_sided, rings
    from pipeseam.meshing._patch_sides import PatchSides, patch_sides
    from pipeseam.meshing.driver import _cuts, _solve_with_quads

    tags = sorted(face_of)
    patches = [t for t in tags if patch[face_of[t]]]
    inp_of = {t: inp[face_of[t]] for t in tags}
    cuts = _cuts(gmsh, patches, inp_of)
    sides = {t: patch_sides(gmsh, t, cuts) for t in patches}
    sides = {t: ps for t, ps in sides.items() if ps is not None}
    if not sides:
        return {}, None, {}
    others = [t for t in tags if t not in sides]
    quads = {**four_sided(gmsh, [t for t in others if t not in (blocks or {})],
                          _cuts(gmsh, others, inp_of)), **(blocks or {})}
    ring = rings(gmsh, [t for t in others if t not in quads])
    lengths = {c: gmsh.model.occ.getMass(1, c)
               for ps in [*sides.values(), *quads.values(), *ring.values()]
               for side in ps.sides for c in side}
    counts, _, kept = _solve_with_quads(sides, quads, lengths, inp_of, st, ring)
    if quads and not kept:  # the driver's solve without the free four-sided faces
        quads = {}

    def sub(ps, pieces_of):
        return PatchSides(ps.surface, [[q for c in side for q in pieces_of.get(c, [c])]
                                       for side in ps.sides], ps.corners)

    def solve(pieces_of, lengths_v, blocks):
        sv = {t: sub(ps, pieces_of) for t, ps in sides.items()}
        qv = {**{t: sub(ps, pieces_of) for t, ps in quads.items()}, **blocks}
        rv = {t: sub(ps, pieces_of) for t, ps in ring.items()}
        got, _, kept_v = _solve_with_quads(sv, qv, {**lengths, **lengths_v}, inp_of, st, rv)
        return got if kept_v or not qv else {}

    per_face: dict[int, list] = {}
    for t, ps in sides.items():
        per_face.setdefault(face_of[t], []).append(
            tuple(sum(counts.get(c, 0) for c in side) for side in ps.sides))
    return counts, solve, {k: sorted(v) for k, v in per_face.items()}


def _virtual(d: dict, nodes: list, idx: list[int], next_id) -> tuple[dict, dict, list]:
    """The split of disc ``d`` as curve ids not yet made (negative): circle curve ->
    its pieces, piece or line -> (length, planned count or None), and the five
    blocks' sides."""
    from pipeseam.meshing._patch_sides import PatchSides

    nn, r = len(nodes), d["radius"]
    breaks = sorted({i for i, (_, v) in enumerate(nodes) if v} | set(idx))
    pieces_of: dict[int, list[int]] = {}
    info: dict[int, tuple[float, int | None]] = {}
    arc_of_piece = {}
    ends = sorted(idx)
    for j, b0 in enumerate(breaks):
        b1 = breaks[(j + 1) % len(breaks)]
        span = (b1 - b0) % nn or nn
        mid = {(b0 + k) % nn for k in range(span + 1)}
        cv = next((cv for cv, on in d["on"].items() if mid <= on), None)
        if cv is None:
            return {}, {}, []
        pid = next_id()
        pieces_of.setdefault(cv, []).append(pid)
        ang = (nodes[b1][0] - nodes[b0][0]) % (2 * math.pi) or 2 * math.pi
        info[pid] = (r * ang, span)
        arc_of_piece[pid] = next(k for k in range(4) if (b0 - ends[k]) % nn
                                 < (ends[(k + 1) % 4] - ends[k]) % nn)
    radial = [next_id() for _ in range(4)]
    inner = [next_id() for _ in range(4)]
    rho, b = d["rho"], math.radians(d["bulge"])
    for t in radial:
        info[t] = ((1 - rho) * r, None)
    ang = [nodes[k][0] for k in ends]
    for k, t in enumerate(inner):
        da = (ang[(k + 1) % 4] - ang[k]) % (2 * math.pi)
        chord = 2 * rho * r * math.sin(da / 2)
        info[t] = (chord * (b / math.sin(b) if b > 0 else 1.0), None)
    blocks = [PatchSides(next_id(), [[radial[k]], [p for p in arc_of_piece
                                                   if arc_of_piece[p] == k],
                                     [radial[(k + 1) % 4]], [inner[k]]], [])
              for k in range(4)]
    blocks.append(PatchSides(next_id(), [[t] for t in inner], []))
    return pieces_of, info, blocks


def _keeps_counts(plan, counts: dict[int, int], chosen: list) -> bool:
    """Whether the count solve with the discs ``chosen`` split (``(disc, nodes, ends)``)
    gives every pipe patch curve (a split circle curve: its pieces together) at least
    the count it has without them and at most :data:`RAISE` more (else the discs
    would change the pipe patches' meshes: counts along a pipe that fall where the
    discs alone give the pipe enough elements around, counts that run away)."""
    solve = plan
    ids = iter(range(-1, -10 ** 9, -1))
    pieces_of, info, blocks = {}, {}, []
    for d, nodes, idx in chosen:
        p, i, b = _virtual(d, nodes, idx, lambda: next(ids))
        if not b:
            return False
        pieces_of.update(p)
        info.update(i)
        blocks += b
    got = solve(pieces_of, {c: v[0] for c, v in info.items()}, {b.surface: b for b in blocks})
    if not got:
        return False
    for c, n in counts.items():
        m = sum(got.get(q, 0) for q in pieces_of[c]) if c in pieces_of else got.get(c, 0)
        if not n <= m <= n + max(2, math.ceil(RAISE * n)):
            return False
    return True


def _signature(gmsh, s: int) -> tuple[np.ndarray, float]:
    return np.asarray(gmsh.model.occ.getCenterOfMass(2, s)), gmsh.model.occ.getMass(2, s)


def split_discs(gmsh, face_of: dict[int, int], inp: list[int], patch: list[bool], st,
                brep) -> tuple[dict[int, int], dict]:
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
    brep : path
        The model's file, read again (tags as before) when the split would change
        the counts of the pipe patches after all (then no disc is split).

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
    counts, plan, before = _planned_counts(gmsh, face_of, inp, patch, st)
    cands = []
    for d in discs:
        nodes = _nodes(gmsh, d, counts, st.size)
        idx = _ends(nodes)
        if idx is not None:
            angles = [nodes[k][0] for k in idx]
            arcs = [(idx[1] - idx[0]) % len(nodes), (idx[2] - idx[1]) % len(nodes)]
            d["rho"], d["bulge"] = _layout(angles, arcs, d["radius"], st)
            cands.append((d, nodes, idx))
    if plan is not None and cands and not _keeps_counts(plan, counts, cands):
        kept: list = []
        for cand in cands:  # one by one: those that change no pipe patch's counts
            if _keeps_counts(plan, counts, kept + [cand]):
                kept.append(cand)
        cands = kept
    todo = [(d, [nodes[k][0] for k in idx]) for d, nodes, idx in cands]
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
    new_face_of, blocks = _remap(gmsh, old, [d for d, _ in todo], face_of)
    if plan is None:
        return new_face_of, blocks
    after = _planned_counts(gmsh, new_face_of, inp, patch, st, blocks)[2]
    if _close(before, after) and len(blocks) == 5 * len(todo):
        return new_face_of, blocks
    # the split changes the pipe patches' counts after all: the model as it was
    gmsh.model.remove()
    gmsh.model.add("pipeseam")
    gmsh.model.occ.importShapes(str(brep))
    gmsh.model.occ.synchronize()
    return face_of, {}


def _close(before: dict, after: dict) -> bool:
    """Whether the pipe patches' side counts ``after`` (per model face, per patch)
    are those ``before`` or at most :data:`RAISE` more."""
    if set(before) != set(after):
        return False
    for k, rows in before.items():
        if len(rows) != len(after[k]):
            return False
        for r0, r1 in zip(rows, after[k], strict=True):
            if any(not n <= m <= n + max(2, math.ceil(RAISE * n))
                   for n, m in zip(r0, r1, strict=True)):
                return False
    return True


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


def _smooth_one(gmsh, ts: list[int], iters: int) -> bool:
    """Laplacian smoothing of the blocks ``ts`` of one disc: every node but the
    circle's moves to the mean of its neighbours, in the disc's plane; the best of the
    passes (least quad corner quality) is kept if it is better than the transfinite
    grid.  The nodes on the cuts between blocks move too (the cuts are construction
    lines inside one planar face); then node by node
    (:func:`~pipeseam.meshing._free_faces.smoothed`).  True if the nodes were moved."""
    got = face_quads(gmsh, ts)
    if got is None:
        return False
    tags, qi, x = got
    uses: dict[int, int] = {}
    for t in ts:
        for c, k in curve_uses(gmsh, t).items():
            uses[c] = uses.get(c, 0) + k
    fixed: set[int] = set()
    for c in (c for c, k in uses.items() if k == 1):
        fixed.update(int(n) for n in gmsh.model.mesh.getNodes(1, c, includeBoundary=True)[0])
    row = {int(n): i for i, n in enumerate(tags)}
    a, b = x[qi[:, 1]] - x[qi[:, 0]], x[qi[:, 3]] - x[qi[:, 0]]
    normal = np.cross(a, b).sum(0)
    normal /= np.linalg.norm(normal)
    best, start, best_q = smoothed(x, qi, normal, np.array([int(n) not in fixed
                                                            for n in tags]), iters)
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
        if n in fixed:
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
