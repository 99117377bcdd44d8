"""The four sides of the pipe patches and their node counts (used by :mod:`pipeseam.meshing.driver`).

A pipe patch of the split model is bounded by its two cuts (curves shared with the
other patch of the same face) and two pieces of its loops.  A loop piece may consist
of several curves, where a neighbouring face's seam ended somewhere else on the
shared loop; then the patch has more than four curves and its four corners are the
end points of its cuts (gmsh's ``setTransfiniteSurface(..., cornerTags=...)``).

Node counts are solved globally: curves that are opposite single-curve sides of a
patch form equivalence classes, each class starts at ``round(L / size)`` elements
(``L`` the geometric mean of its lengths, or the longest; moved towards balancing the
shortest and the longest transfinite grid line parallel to them where their quads
would be too long or too thin, :data:`ASPECT_SICN`), and as long as two opposite
sides of some patch differ (sides of several curves), the coarser curve of the smaller
side gets one more element; the counts only grow, so it ends.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["PatchSides", "curve_points", "line_spans", "patch_sides", "raisable_classes",
           "solve_counts", "union_find"]


@dataclass
class PatchSides:
    """One patch: ``sides`` are four lists of curve tags in cyclic order (0 and 2 the
    cuts when known, 1 and 3 the loop pieces), ``corners`` the four corner point tags.

    A ring (an unseamed annulus, meshed unstructured) has sides 0 and 2 empty and its
    two loops as sides 1 and 3: its loops then get equal counts."""

    surface: int
    sides: list[list[int]]
    corners: list[int]


def _ends(gmsh, c: int) -> list[int]:
    return [abs(t) for _, t in gmsh.model.getBoundary([(1, c)], oriented=False)]


def _cycle(gmsh, curves: list[int]) -> list[tuple[int, int, int]] | None:
    """The curves of a boundary in cyclic order as (curve, from point, to point)."""
    ends = {c: _ends(gmsh, c) for c in curves}
    if any(len(e) != 2 or e[0] == e[1] for e in ends.values()):
        return None
    at: dict[int, list[int]] = {}
    for c, (a, b) in ends.items():
        at.setdefault(a, []).append(c)
        at.setdefault(b, []).append(c)
    if any(len(v) != 2 for v in at.values()):
        return None
    c0 = curves[0]
    p = ends[c0][0]
    out, c = [], c0
    while True:
        a, b = ends[c]
        q = b if a == p else a
        out.append((c, p, q))
        nxt = [d for d in at[q] if d != c]
        c, p = nxt[0], q
        if c == c0:
            break
        if len(out) > len(curves):
            return None
    return out if len(out) == len(curves) else None


def patch_sides(gmsh, s: int, cuts: set[int]) -> PatchSides | None:
    """The four sides of surface ``s``; ``cuts`` are the curves known to be cuts.

    Returns None when the boundary is not one cycle that splits into four sides.
    """
    curves = [abs(t) for _, t in gmsh.model.getBoundary([(2, s)], oriented=False)]
    if len(set(curves)) != len(curves):
        return None
    cyc = _cycle(gmsh, curves)
    if cyc is None:
        return None
    if len(cyc) == 4:
        k0 = next((k for k, (c, _, _) in enumerate(cyc) if c in cuts), 0)
        cyc = cyc[k0:] + cyc[:k0]
        return PatchSides(s, [[c] for c, _, _ in cyc], [p for _, p, _ in cyc])
    ks = [k for k, (c, _, _) in enumerate(cyc) if c in cuts]
    if len(ks) != 2 or (ks[1] - ks[0]) in (1, len(cyc) - 1):
        return None
    cyc = cyc[ks[0]:] + cyc[:ks[0]]
    k1 = ks[1] - ks[0]
    sides = [[cyc[0][0]], [c for c, _, _ in cyc[1:k1]], [cyc[k1][0]],
             [c for c, _, _ in cyc[k1 + 1:]]]
    corners = [cyc[0][1], cyc[1][1], cyc[k1][1], cyc[k1 + 1][1]]
    return PatchSides(s, sides, corners)


#: :func:`line_spans` takes this many grid lines each way, and points on each.
SPAN_LINES, SPAN_POINTS = 9, 17
#: ... and trusts a patch's estimate when its first and last lines are its two sides'
#: lengths to within this (else, e.g. where a patch's parameters wrap round a period,
#: the patch adds nothing).
SPAN_CHECK = 0.05


def curve_points(gmsh, c: int, n: int) -> tuple[list[float], np.ndarray]:
    """``n`` parameters of curve ``c`` at equal steps from end to end, and its points
    there (``n`` by 3)."""
    (t0,), (t1,) = gmsh.model.getParametrizationBounds(1, c)
    ts = list(np.linspace(t0, t1, n))
    return ts, np.asarray(gmsh.model.getValue(1, c, ts)).reshape(-1, 3)


def _side_uv(gmsh, s: int, side: list[int], start: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Points of the curves of ``side`` from corner point ``start`` on (8 segments per
    curve): their 3D positions and their parameters on surface ``s``."""
    xs, uvs, at = [], [], start
    for c in side:
        ends = _ends(gmsh, c)
        if at not in ends or len(ends) != 2:
            return None
        ts, xyz = curve_points(gmsh, c, 9)
        uv = np.asarray(gmsh.model.reparametrizeOnSurface(1, c, ts, s)).reshape(-1, 2)
        here = np.asarray(gmsh.model.getValue(0, at, []))
        if np.linalg.norm(xyz[-1] - here) < np.linalg.norm(xyz[0] - here):
            xyz, uv = xyz[::-1], uv[::-1]  # the curve's parameter runs towards ``at``
        xs.append(xyz if not xs else xyz[1:])
        uvs.append(uv if not uvs else uv[1:])
        at = ends[1] if ends[0] == at else ends[0]
    return (np.vstack(xs), np.vstack(uvs)) if xs else None


def _uv_at(side: tuple[np.ndarray, np.ndarray], n: int) -> np.ndarray:
    """Surface parameters at ``n`` equal fractions of a side's 3D length."""
    X, uv = side
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(X, axis=0), axis=1))])
    t = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(t, s, uv[:, k]) for k in range(2)])


def _grid_line_lengths(gmsh, p: PatchSides, a: int, lengths: dict[int, float]
                       ) -> np.ndarray | None:
    """Lengths of the transfinite grid lines of patch ``p`` parallel to its side ``a``
    (side ``a`` first, the opposite side last), by transfinite interpolation of the
    sides' surface parameters, as gmsh places a transfinite surface's nodes."""
    b, c, d = (a + 1) % 4, (a + 2) % 4, (a + 3) % 4
    got = [_side_uv(gmsh, p.surface, p.sides[a], p.corners[a]),
           _side_uv(gmsh, p.surface, p.sides[b], p.corners[b]),
           _side_uv(gmsh, p.surface, p.sides[c][::-1], p.corners[d]),
           _side_uv(gmsh, p.surface, p.sides[d][::-1], p.corners[a])]
    if any(g is None for g in got):
        return None
    A, C = (_uv_at(g, SPAN_POINTS) for g in (got[0], got[2]))  # lines' ends: D to B
    B, D = (_uv_at(g, SPAN_LINES) for g in (got[1], got[3]))
    span = np.ptp(np.vstack([A, B, C, D]), axis=0).max()
    if not span > 0 or max(np.abs(A[0] - D[0]).max(), np.abs(A[-1] - B[0]).max(),
                           np.abs(C[0] - D[-1]).max(), np.abs(C[-1] - B[-1]).max()) > 1e-3 * span:
        return None  # the sides' parameters do not meet at the corners (a period)
    t = np.linspace(0.0, 1.0, SPAN_LINES)[:, None, None]
    sg = np.linspace(0.0, 1.0, SPAN_POINTS)[None, :, None]
    uv = ((1 - t) * A[None] + t * C[None] + (1 - sg) * D[:, None] + sg * B[:, None]
          - ((1 - sg) * (1 - t) * A[0] + sg * (1 - t) * A[-1]
             + (1 - sg) * t * C[0] + sg * t * C[-1]))
    X = np.asarray(gmsh.model.getValue(2, p.surface, uv.reshape(-1).tolist())).reshape(
        SPAN_LINES, SPAN_POINTS, 3)
    out = np.linalg.norm(np.diff(X, axis=1), axis=2).sum(axis=1)
    la, lc = (sum(lengths[x] for x in p.sides[k]) for k in (a, c))
    if abs(out[0] - la) > SPAN_CHECK * la or abs(out[-1] - lc) > SPAN_CHECK * lc:
        return None
    return out


def line_spans(gmsh, patches: list[PatchSides], lengths: dict[int, float]
               ) -> dict[int, list[float]]:
    """Curve -> the shortest and the longest transfinite grid line parallel to it in the
    patches it is a single-curve side of.

    On a tight elbow seamed at its side, the seam is the bend radius times the angle
    long, but the intrados is much shorter and the extrados much longer: the count along
    must balance those, not the seam (:func:`solve_counts`).  A patch whose grid lines
    cannot be estimated (its sides' surface parameters do not join up) adds nothing."""
    out: dict[int, list[float]] = {}
    for p in patches:
        if any(not side for side in p.sides):
            continue
        for a in (0, 1):
            est = _grid_line_lengths(gmsh, p, a, lengths)
            if est is None:
                continue
            for k in (a, a + 2):
                if len(p.sides[k]) == 1:
                    got = out.setdefault(p.sides[k][0], [np.inf, 0.0])
                    got[0], got[1] = min(got[0], float(est.min())), max(got[1], float(est.max()))
    return out


#: Opposite sides of several curves each are linked curve by curve when their curves
#: split the two sides at the same fractions of their lengths, to within this.
MATCHING_SPLITS = 0.05


def _matching(a: list[int], b: list[int], lengths: dict[int, float] | None) -> bool:
    """Whether side ``a``'s curves and side ``b``'s, the latter taken backwards (opposite
    sides run in opposite directions round a patch), split them alike."""
    if lengths is None or len(a) != len(b) or len(a) < 2:
        return False
    fa = np.cumsum([lengths[c] for c in a])[:-1] / sum(lengths[c] for c in a)
    fb = np.cumsum([lengths[c] for c in b[::-1]])[:-1] / sum(lengths[c] for c in b)
    return bool(np.abs(fa - fb).max() <= MATCHING_SPLITS)


def union_find() -> tuple[dict[int, int], Callable[[int], int]]:
    """An empty union-find over curve tags: its parent map (``parent[find(a)] =
    find(b)`` joins two sets) and its ``find`` (with path halving)."""
    parent: dict[int, int] = {}

    def find(c: int) -> int:
        while parent.setdefault(c, c) != c:
            parent[c] = parent[parent[c]]
            c = parent[c]
        return c

    return parent, find


def _classes(patches: list[PatchSides], lengths: dict[int, float] | None = None
             ) -> dict[int, int]:
    """Curve -> class root, linking the single curves of opposite sides, and (with
    ``lengths``) the curves of opposite sides that split alike one by one (a pipe face
    between two holes' O-grids: its loops' pieces then carry the same nodes, so the
    grid does not twist)."""
    parent, find = union_find()
    for p in patches:
        for a, b in ((0, 2), (1, 3)):
            for c in p.sides[a] + p.sides[b]:
                find(c)
            if len(p.sides[a]) == 1 and len(p.sides[b]) == 1:
                parent[find(p.sides[a][0])] = find(p.sides[b][0])
            elif _matching(p.sides[a], p.sides[b], lengths):
                for ca, cb in zip(p.sides[a], p.sides[b][::-1], strict=True):
                    parent[find(ca)] = find(cb)
    return {c: find(c) for c in list(parent)}


def raisable_classes(patches: list[PatchSides], lengths: dict[int, float] | None = None
                     ) -> list[list[int]]:
    """Sets of curves that can all be given one more element without unbalancing a
    patch (each patch's opposite sides keep equal totals).

    First the classes of curves linked through opposite single-curve sides none of
    whose curves is part of a side of several curves, or of a side opposite one.  Then,
    from each side of several curves, a closure that raises one of its curves (the
    longest, with ``lengths``), the side opposite by one of its curves, and so on
    through every side the raised curves are on; a closure that would raise a side
    twice is dropped.  The sets may overlap (each is balanced by itself)."""
    multi = set()
    for p in patches:
        for a, b in ((0, 2), (1, 3), (2, 0), (3, 1)):
            if len(p.sides[a]) > 1 or len(p.sides[b]) > 1:
                multi.update(p.sides[a])
    members: dict[int, list[int]] = {}
    for c, r in _classes(patches).items():
        members.setdefault(r, []).append(c)
    out = [sorted(cs) for cs in members.values() if not multi & set(cs)]
    on: dict[int, list[tuple[int, int]]] = {}
    for i, p in enumerate(patches):
        for k, side in enumerate(p.sides):
            for c in side:
                on.setdefault(c, []).append((i, k))
    seen: set[frozenset] = set()
    for i, p in enumerate(patches):
        for k, side in enumerate(p.sides):
            if len(side) > 1:
                got = _closure(patches, on, (i, k), lengths)
                if got is not None and frozenset(got) not in seen:
                    seen.add(frozenset(got))
                    out.append(sorted(got))
    return out


#: :func:`_closure` gives up beyond this many curves.
MAX_CLOSURE = 2000


def _closure(patches: list[PatchSides], on: dict, start: tuple[int, int],
             lengths: dict[int, float] | None) -> set[int] | None:
    """Curves to raise by one so that side ``start`` (patch, side) and every side that
    then changes are raised exactly once with their opposite sides; None on a
    conflict."""
    raised: set[tuple[int, int]] = set()
    chosen: set[int] = set()
    todo = [start]
    while todo:
        i, k = todo.pop()
        if (i, k) in raised:
            continue
        side = patches[i].sides[k]
        if not side:
            return None
        free = [c for c in side if all(sk not in raised for sk in on[c])]
        if not free:
            return None
        c = max(free, key=lambda c: (lengths or {}).get(c, 0.0))
        chosen.add(c)
        if len(chosen) > MAX_CLOSURE:
            return None
        for sk in on[c]:
            if sk in raised:
                return None
            raised.add(sk)
            opp = (sk[0], (sk[1] + 2) % 4)
            if opp not in raised:
                todo.append(opp)
    for i, k in raised:  # every raised side's opposite raised too
        if (i, (k + 2) % 4) not in raised:
            return None
    return chosen


#: A class's count from its lengths and the size is kept unless a grid line parallel to
#: its curves would then have quads whose aspect ratio alone bounds minSICN below this;
#: then it moves towards the count that balances the shortest and the longest line, as
#: far as needed to reach this, and stays where no count does.
ASPECT_SICN = 0.5


def _aspect_sicn(lines: np.ndarray, n: int, size: float) -> float:
    """minSICN of ``L / n`` by ``size`` rectangles over the line lengths ``L``."""
    a = lines / (n * size)
    return float(np.min(2 * a / (1 + a * a)))


def _start_count(members: list[float], lines: list[float], size: float, rule: str) -> int:
    """The start count of a class of linked curves with lengths ``members``, whose
    patches have grid lines ``lines`` parallel to them (the members included)."""
    if rule == "longest":
        return max(1, int(round(max(members) / size)))
    n0 = max(1, int(round(float(np.exp(np.mean(np.log(np.maximum(members, 1e-300)))))
                          / size)))
    ls = np.maximum(np.asarray(lines, dtype=float), 1e-300)
    if _aspect_sicn(ls, n0, size) >= ASPECT_SICN:
        return n0
    n_bal = max(1, int(round(float(np.sqrt(ls.min() * ls.max())) / size)))
    step = 1 if n_bal > n0 else -1
    for n in range(n0 + step, n_bal + step, step):
        if _aspect_sicn(ls, n, size) >= ASPECT_SICN:
            return n
    return n0  # no count makes it good: the size's (an elbow almost as tight as its
    # tube, whose transfinite patch is then meshed again unstructured, POOR_PATCH)


def solve_counts(patches: list[PatchSides], lengths: dict[int, float], size: float,
                 min_elements: int = 2, rule: str = "balanced",
                 max_rounds: int = 100000, min_loop: dict[int, int] | None = None,
                 local_size: dict[int, float] | None = None,
                 min_sides: dict[int, tuple[int, int]] | None = None,
                 spans: dict[int, list[float]] | None = None) -> dict[int, int] | None:
    """Elements per curve so that opposite sides of every patch have equal totals.

    Parameters
    ----------
    patches : list of PatchSides
    lengths : dict
        Curve tag -> length.
    size : float
        Target element size.
    min_elements : int
        Fewest elements on a side (but see ``min_sides``).
    rule : {"balanced", "longest"}
        The start count of a class of curves linked through opposite sides: from the
        geometric mean of their lengths ("balanced"; where the quads on the shortest or
        the longest of their lengths and ``spans`` would then be bounded below
        :data:`ASPECT_SICN` by their aspect ratio, e.g. on the intrados of an elbow
        seamed at its side, the count moves towards balancing those two) or from the
        longest ("longest": no element longer than ``size``).
    max_rounds : int
        Give up (None) after this many increments.
    min_loop : dict, optional
        Surface tag -> fewest elements on each of its loop sides (sides 1 and 3), e.g.
        so that a pipe face gets at least so many elements around.
    local_size : dict, optional
        Curve tag -> a smaller target size for it; a class of linked curves takes the
        smallest of its members' sizes.
    min_sides : dict, optional
        Surface tag -> fewest elements on each of its sides 0 and 2, and on each of its
        sides 1 and 3, instead of ``min_elements`` (``min_loop`` still applies): one
        where two would make a patch narrower than the size twice as thin.  A pipe
        patch's cuts (sides 0 and 2) run along the axis, so a band shorter than the size
        may be one element long, ``(1, min_elements)``; a four-sided free face may be
        one element across either way, ``(1, 1)``.
    spans : dict, optional
        Curve -> lengths of grid lines parallel to it (:func:`line_spans`), taken as
        members of its class for the start count.

    Returns
    -------
    dict or None
        Curve tag -> number of elements.
    """
    if rule not in ("balanced", "longest"):
        raise ValueError(f"rule must be 'balanced' or 'longest', got {rule!r}")
    root = _classes(patches, lengths)
    members: dict[int, list[float]] = {}
    lines: dict[int, list[float]] = {}
    for c, r in root.items():
        members.setdefault(r, []).append(lengths[c])
        lines.setdefault(r, []).extend([lengths[c], *(spans or {}).get(c, [])])
    local = local_size or {}
    csize: dict[int, float] = {}
    for c, r in root.items():
        csize[r] = min(csize.get(r, size), local.get(c, size))
    start = {r: _start_count(ls, lines[r], csize[r], rule) for r, ls in members.items()}
    n = {c: start[root[c]] for c in root}
    min_loop = min_loop or {}
    min_sides = min_sides or {}
    for p in patches:
        for k, side in enumerate(p.sides):
            fewest = min_sides.get(p.surface, (min_elements, min_elements))[k % 2]
            least = max(fewest, min_loop.get(p.surface, 0)) if k % 2 else fewest
            while side and sum(n[c] for c in side) < least:
                c = max(side, key=lambda c: lengths[c] / n[c])
                n[c] += 1
    rounds = 0
    changed = True
    while changed:
        changed = False
        for p in patches:
            for a, b in ((0, 2), (1, 3)):
                sa, sb = (sum(n[c] for c in p.sides[k]) for k in (a, b))
                while sa != sb:
                    small = p.sides[a] if sa < sb else p.sides[b]
                    c = max(small, key=lambda c: lengths[c] / n[c])
                    n[c] += 1
                    sa, sb = (sum(n[c] for c in p.sides[k]) for k in (a, b))
                    changed = True
                    rounds += 1
                    if rounds > max_rounds:
                        return None
    return n
