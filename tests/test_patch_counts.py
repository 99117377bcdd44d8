"""Node counts of the transfinite patches (``pipeseam.meshing._patch_sides``) balance the
shortest and the longest grid line of a patch, not just its sides.

Known answers:

- an annular sector (radii ``a`` and ``b``, angle ``alpha``) in a plane: the grid lines
  parallel to its arcs are arcs of the same angle, ``a * alpha`` to ``b * alpha`` long,
  and those parallel to its radial sides are all ``b - a`` long (:func:`line_spans`,
  which interpolates the sides' surface parameters as gmsh's transfinite meshing does);
- an elbow with bend radius ``R`` = 19.2 and tube radius ``r`` = 16, seamed at its
  side: its cuts are ``R pi / 2`` long, but its intrados is ``(R - r) pi / 2`` and its
  extrados ``(R + r) pi / 2``.  At 38 elements round the tube (size ``2 pi r / 38``) the
  cuts alone give 11 elements along, whose quads at the intrados are 0.173 as long as
  wide (minSICN at most 0.33).  Counting down from 11, 7 is the first count whose
  quads at both ends are bounded above ``ASPECT_SICN`` = 0.5 (0.27 and 2.98 as long as
  wide);
- an elbow almost as tight as its tube (``R`` = 17, ``r`` = 16, as in a short-radius
  PVC fitting): no count reaches 0.5 (the balanced one, 3, only 0.30), so the count
  from the size (10) is kept and the patch is left to the unstructured remeshing;
- where the grid lines differ less (an equal tee's branch, 15.5 to 27 long, cuts 27, at
  size 1.8), the count from the cuts and the size (15) is kept: its quads' aspect ratios
  alone do not bound minSICN below ``ASPECT_SICN``;
- a band 3 long round a tube of radius 90 at size 10.8 (a flange's rim): one element
  along it (quads 3 by 11.8, minSICN 0.48), not ``min_elements`` = 2 (1.5 by 11.8,
  minSICN 0.25);
- a free four-sided strip narrower than the size (40 long and 1.41 wide at size 4): one
  element across (quads 4 by 1.41, minSICN 0.63), not ``min_elements`` = 2 (4 by 0.71,
  minSICN 0.34); end to end on a chamfered box, whose chamfers' long curves get
  elements as long as the chamfer is wide (the gap rule): square quads, 28 along.
"""

from __future__ import annotations

import math

import pytest

from pipeseam.meshing._patch_sides import ASPECT_SICN, PatchSides, line_spans, solve_counts


def _sector(gmsh, a: float, b: float, alpha: float) -> PatchSides:
    occ = gmsh.model.occ
    o = occ.addPoint(0, 0, 0)
    p = [occ.addPoint(a, 0, 0), occ.addPoint(b, 0, 0),
         occ.addPoint(b * math.cos(alpha), b * math.sin(alpha), 0),
         occ.addPoint(a * math.cos(alpha), a * math.sin(alpha), 0)]
    c = [occ.addLine(p[0], p[1]), occ.addCircleArc(p[1], o, p[2]),
         occ.addLine(p[2], p[3]), occ.addCircleArc(p[3], o, p[0])]
    s = occ.addPlaneSurface([occ.addCurveLoop(c)])
    occ.synchronize()
    corners = [abs(t) for _, t in gmsh.model.getBoundary([(1, c[0])], oriented=False)]
    ends = {k: [abs(t) for _, t in gmsh.model.getBoundary([(1, x)], oriented=False)]
            for k, x in enumerate(c)}
    start = [next(q for q in ends[k] if q in ends[(k - 1) % 4]) for k in range(4)]
    assert start[0] in corners
    return PatchSides(s, [[x] for x in c], start)


def test_line_spans_of_an_annular_sector():
    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize(["-noenv"])
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("sector")
        a, b, alpha = 1.0, 33.0, math.pi / 2
        ps = _sector(gmsh, a, b, alpha)
        lengths = {c: gmsh.model.occ.getMass(1, c) for side in ps.sides for c in side}
        got = line_spans(gmsh, [ps], lengths)
        radial, outer, _, inner = (side[0] for side in ps.sides)
        assert got[radial] == pytest.approx([b - a, b - a], rel=1e-6)
        # the arcs' grid lines are measured as 16 chords each: 0.16 % short
        assert got[outer] == pytest.approx([a * alpha, b * alpha], rel=3e-3)
        assert got[inner] == got[outer]
    finally:
        gmsh.finalize()


def _half_tube(surface: int, cuts: tuple[int, int], loops: tuple[int, int]) -> PatchSides:
    return PatchSides(surface, [[cuts[0]], [loops[0]], [cuts[1]], [loops[1]]], [1, 2, 3, 4])


def _elbow(big_r: float, r: float, around: int, spans: bool) -> tuple[dict, float]:
    size = 2 * math.pi * r / around
    # two half tubes sharing the seam (1) and the cut (2), loops 3-6
    patches = [_half_tube(10, (1, 2), (3, 4)), _half_tube(11, (2, 1), (5, 6))]
    lengths = {1: big_r * math.pi / 2, 2: big_r * math.pi / 2,
               **{c: math.pi * r for c in (3, 4, 5, 6)}}
    sp = {1: [(big_r - r) * math.pi / 2, (big_r + r) * math.pi / 2]} if spans else None
    return solve_counts(patches, lengths, size, spans=sp), size


def _worst(big_r: float, r: float, m: int, size: float) -> float:
    """minSICN bound of the intrados' and the extrados' quads with ``m`` along."""
    q = [(big_r + s * r) * math.pi / 2 / m / size for s in (-1, 1)]
    return min(2 * x / (1 + x * x) for x in q)


def test_elbow_counts_balance_intrados_and_extrados():
    big_r, r = 19.2, 16.0
    plain, size = _elbow(big_r, r, 38, spans=False)
    assert plain[1] == plain[2] == round(big_r * math.pi / 2 / size) == 11
    assert _worst(big_r, r, 11, size) < 0.34
    got, _ = _elbow(big_r, r, 38, spans=True)
    assert got[1] == got[2] == 7
    assert got[3] == got[4] == 19  # round the tube: unchanged
    assert _worst(big_r, r, 7, size) >= ASPECT_SICN > _worst(big_r, r, 8, size)


def test_elbow_too_tight_for_any_count_keeps_the_size():
    big_r, r = 17.0, 16.0
    got, size = _elbow(big_r, r, 38, spans=True)
    assert got[1] == got[2] == 10
    assert max(_worst(big_r, r, m, size) for m in range(1, 12)) < ASPECT_SICN


def test_moderate_spread_keeps_the_count_from_the_size():
    patches = [_half_tube(10, (1, 2), (3, 4)), _half_tube(11, (2, 1), (5, 6))]
    lengths = {1: 27.0, 2: 27.0, **{c: math.pi * 13.5 for c in (3, 4, 5, 6)}}
    got = solve_counts(patches, lengths, 1.8, spans={1: [15.5, 27.0]})
    assert got[1] == got[2] == 15
    a = 15.5 / (15 * 1.8)
    assert 2 * a / (1 + a * a) >= ASPECT_SICN


def test_short_band_may_be_one_element_long():
    size, radius, length = 10.8, 90.0, 3.0
    patches = [_half_tube(10, (1, 2), (3, 4)), _half_tube(11, (2, 1), (5, 6))]
    lengths = {1: length, 2: length, **{c: math.pi * radius for c in (3, 4, 5, 6)}}
    assert solve_counts(patches, lengths, size)[1] == 2
    got = solve_counts(patches, lengths, size, min_sides={10: (1, 2), 11: (1, 2)})
    assert got[1] == got[2] == 1
    assert got[3] >= 2  # the loops keep min_elements
    ratio = (math.pi * radius / got[3]) / length
    assert 2 * ratio / (1 + ratio ** 2) > 0.45


def test_narrow_free_strip_may_be_one_element_across():
    size, width, length = 4.0, 2.0 ** 0.5, 40.0
    strip = [PatchSides(20, [[1], [2], [3], [4]], [1, 2, 3, 4])]
    lengths = {1: width, 2: length, 3: width, 4: length}
    assert solve_counts(strip, lengths, size)[1] == 2
    got = solve_counts(strip, lengths, size, min_sides={20: (1, 1)})
    assert got[1] == got[3] == 1 and got[2] == got[4] == 10
    # min_loop still applies on sides 1 and 3
    assert solve_counts(strip, lengths, size, min_sides={20: (1, 1)},
                        min_loop={20: 12})[2] == 12


def test_chamfer_strip_meshed_one_element_across():
    cq = pytest.importorskip("cadquery")
    pytest.importorskip("gmsh")
    from pipeseam.meshing import mesh

    box = cq.Workplane("XY").box(40, 40, 10).edges("|X and >Z").chamfer(1.0).val().wrapped
    res = mesh(box, size=4.0)
    rep = res.report
    assert rep["overall"]["quad_share"] == 1.0
    # the two chamfers (the top edges along x): the faces 40 long and sqrt(2) wide.  Their
    # long curves run sqrt(2) apart, so the gap rule gives them elements sqrt(2) long
    # (28 along); one element across makes the quads square (two: 0.71 by 1.41, 0.8)
    strips = [s for s in res.surfaces if abs(_area(res, s) - 40 * 2 ** 0.5) < 0.5]
    assert len(strips) == 2
    for s in strips:
        assert len(s.quads) == round(40 / 2 ** 0.5) == 28 and not len(s.triangles)
        assert min(s.quality) >= 0.95


def _area(res, s) -> float:
    import numpy as np

    x = res.nodes[np.asarray(s.quads)] if len(s.quads) else np.zeros((0, 4, 3))
    d1, d2 = x[:, 2] - x[:, 0], x[:, 3] - x[:, 1]
    return float(0.5 * np.linalg.norm(np.cross(d1, d2), axis=1).sum())
