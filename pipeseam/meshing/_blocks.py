"""The four sides of the blocks of holed pipe faces (used by :mod:`pipeseam.meshing.driver`).

The blocks (:mod:`pipeseam.occ.blocks`: O-grids round the holes and the tensor grid of
axial and circumferential lines between them) are four-sided, but a side may consist
of several curves (a hole's loop with a vertex of its bore's seam, an end loop split by
another face's cut), and almost all their curves are cuts (curves between two patches
of one input face), so :func:`~pipeseam.meshing._patch_sides.patch_sides` cannot tell
their sides.  Here the corners are found by angle: the four points of the boundary
where it turns most (the corners of a block are about 45 to 135 degrees, its other
points about 180).
"""

from __future__ import annotations

import math

import numpy as np

from pipeseam.meshing._free_faces import _corner_angle
from pipeseam.meshing._patch_sides import PatchSides, _cycle

__all__ = ["block_sides", "grade_spokes"]

#: A boundary point with an angle below this (degrees) is a corner.
CORNER_MAX = 155.0


def block_sides(gmsh, surfaces: list[int]) -> dict[int, PatchSides]:
    """Surface -> its four sides, for the block surfaces whose boundary is one cycle with
    exactly four corners (the others are left out: meshed as free faces)."""
    out = {}
    for s in surfaces:
        curves = [abs(t) for _, t in gmsh.model.getBoundary([(2, s)], oriented=False)]
        if len(set(curves)) != len(curves):
            continue
        cyc = _cycle(gmsh, curves)
        if cyc is None:
            continue
        ks = []
        for k, (_, p, _) in enumerate(cyc):
            a = _corner_angle(gmsh, p, curves)
            if a is not None and a < CORNER_MAX:
                ks.append(k)
        if len(ks) != 4:
            continue
        cyc = cyc[ks[0]:] + cyc[:ks[0]]
        ks = [k - ks[0] for k in ks] + [len(cyc)]
        sides = [[c for c, _, _ in cyc[ks[i]:ks[i + 1]]] for i in range(4)]
        out[s] = PatchSides(s, sides, [cyc[k][1] for k in ks[:4]])
    return out


#: Largest ratio of consecutive element lengths along a graded spoke.
MAX_RATIO = 1.3


def _mid(gmsh, c: int) -> np.ndarray:
    (t0,), (t1,) = gmsh.model.getParametrizationBounds(1, c)
    return np.asarray(gmsh.model.getValue(1, c, [0.5 * (t0 + t1)]))


def _end_points(gmsh, c: int) -> tuple[np.ndarray, np.ndarray]:
    (t0,), (t1,) = gmsh.model.getParametrizationBounds(1, c)
    return (np.asarray(gmsh.model.getValue(1, c, [t0])),
            np.asarray(gmsh.model.getValue(1, c, [t1])))


def _radial_class(blocks: dict[int, PatchSides], spokes: set[int]) -> tuple[set, list] | None:
    """The spokes and the curves opposite them in the O-grid blocks (a seam cut that
    runs into the hole is one more spoke), and those blocks with the index of one of
    their radial sides; None when they are not a closed class of single curves."""
    radial, grown = set(spokes), True
    while grown:
        grown = False
        for ps in blocks.values():
            for k in range(4):
                side, opp = ps.sides[k], ps.sides[(k + 2) % 4]
                if len(side) == 1 and side[0] in radial and \
                        (len(opp) != 1 or opp[0] not in radial):
                    if len(opp) != 1:
                        return None
                    radial.add(opp[0])
                    grown = True
    ogrid = []
    for t, ps in blocks.items():
        on = [k for k in range(4) if any(c in radial for c in ps.sides[k])]
        if not on:
            continue
        if len(on) != 2 or on[1] - on[0] != 2 or \
                any(len(ps.sides[k]) != 1 for k in on):
            return None
        ogrid.append((t, on[0]))
    return radial, ogrid


def grade_spokes(gmsh, blocks: dict[int, PatchSides], counts: dict[int, int],
                 spokes: tuple, tol: float) -> dict:
    """Grade the O-grids' spokes: elements as long as the hole's arc elements at the
    hole, growing (ratio at most :data:`MAX_RATIO`) to those of the box's sides at its
    corners; the spokes of one hole form a class of their own, so their count may
    change (``counts`` is updated).  Call after the counts were set
    (``setTransfiniteCurve``), before meshing.  Returns ``{"holes", "spokes"}`` graded.
    """
    if not spokes or not blocks:
        return {"holes": 0, "spokes": 0}
    curves = sorted({c for ps in blocks.values() for side in ps.sides for c in side})
    mids = np.array([_mid(gmsh, c) for c in curves])
    by_hole: dict[tuple, set[int]] = {}
    for centre, mid in spokes:
        d = np.linalg.norm(mids - np.asarray(mid), axis=1)
        k = int(np.argmin(d))
        if d[k] <= tol:
            by_hole.setdefault(tuple(centre), set()).add(curves[k])
    length = {c: gmsh.model.occ.getMass(1, c) for c in curves}
    n_holes = n_spokes = 0
    for centre, found in by_hole.items():
        got = _radial_class(blocks, found)
        if got is None:
            continue
        radial, ogrid = got
        centre = np.asarray(centre)
        arc = box = arc_n = box_n = 0.0
        for t, k in ogrid:
            ps = blocks[t]
            a, b = ps.sides[(k + 1) % 4], ps.sides[(k + 3) % 4]
            da, db = (min(np.linalg.norm(_mid(gmsh, c) - centre) for c in s) for s in (a, b))
            hole, outer = (a, b) if da < db else (b, a)
            arc += sum(length[c] for c in hole)
            arc_n += sum(counts[c] for c in hole)
            box += sum(length[c] for c in outer)
            box_n += sum(counts[c] for c in outer)
        if not arc_n or not box_n:
            continue
        first, last = arc / arc_n, box / box_n
        span = max(length[c] for c in radial)
        n = max(counts[c] for c in radial)
        if last > first and span > last:
            q = min(MAX_RATIO, (span - first) / (span - last))
            n = max(2, int(round(math.log(1.0 + span * (q - 1.0) / first) / math.log(q))))
        q = min(MAX_RATIO, (last / first) ** (1.0 / max(1, n - 1))) if last > first else 1.0
        for c in radial:
            p0, p1 = _end_points(gmsh, c)
            grow = np.linalg.norm(p0 - centre) < np.linalg.norm(p1 - centre)
            counts[c] = n
            gmsh.model.mesh.setTransfiniteCurve(c, n + 1, "Progression",
                                                q if grow else 1.0 / q)
        n_holes += 1
        n_spokes += len(radial)
    return {"holes": n_holes, "spokes": n_spokes}
