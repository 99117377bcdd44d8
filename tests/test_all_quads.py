"""The triangles recombination leaves, made quads (``pipeseam.meshing._all_quads``).

Known answers: on a strip of quads with a triangle at each end, the one pairing path
runs along the strip, so every quad is split in two along its middle and each triangle
becomes a quad: 2 + 2 x 4 quads, the boundary unchanged, the area unchanged.  On gmsh
meshes of planar faces with triangles left by simple recombination: all quads, the
boundary edges kept, the area kept, nothing inverted after smoothing.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipeseam.meshing._all_quads import all_quads, pair_paths
from pipeseam.meshing._free_faces import gmsh_order, quad_quality, smoothed


def _edges(elements) -> dict[tuple[int, int], int]:
    out: dict[tuple[int, int], int] = {}
    for e in elements:
        for i in range(len(e)):
            k = tuple(sorted((int(e[i]), int(e[(i + 1) % len(e)]))))
            out[k] = out.get(k, 0) + 1
    return out


def _area(x, elements) -> float:
    total = 0.0
    for e in elements:
        p = x[list(e)]
        total += 0.5 * float(np.cross(p - p[0], np.roll(p, -1, axis=0) - p[0])[:, 2].sum())
    return total


def _strip(n: int = 4):
    """Quads ``b_i b_{i+1} t_{i+1} t_i`` with a triangle at each end (apex nodes)."""
    b = [[i, 0.0, 0.0] for i in range(n + 1)]
    t = [[i, 1.0, 0.0] for i in range(n + 1)]
    x = np.array(b + t + [[-0.6, 0.5, 0.0], [n + 0.6, 0.5, 0.0]])
    bi, ti, pl, pr = list(range(n + 1)), list(range(n + 1, 2 * n + 2)), 2 * n + 2, 2 * n + 3
    el = [[pl, bi[0], ti[0]]] + [[bi[i], bi[i + 1], ti[i + 1], ti[i]] for i in range(n)]
    el.append([bi[n], pr, ti[n]])
    return x, el


def test_strip_triangles_paired_along_the_strip():
    x, el = _strip(4)
    (marked,) = pair_paths(x, el)[:1]
    assert marked == {(i, i + 5) for i in range(5)}  # every rung b_i t_i crossed once
    y, q, changed = all_quads(x, el)
    assert q.shape == (2 + 2 * 4, 4)
    assert len(y) == len(x) + 5 and changed.all()
    bound = {k for k, c in _edges(el).items() if c == 1}
    after = _edges(q)
    assert bound <= {k for k, c in after.items() if c == 1}  # the boundary stays
    assert all(c <= 2 for c in after.values())  # conforming
    assert _area(y, q) == pytest.approx(_area(x, el), rel=1e-12)
    assert quad_quality(y, q, np.array([0.0, 0.0, 1.0])).min() > 0


def test_adjacent_triangles_merged_into_one_quad():
    x = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    y, q, _ = all_quads(x, [[0, 1, 2], [0, 2, 3]])
    assert len(y) == 4 and len(q) == 1
    assert q[0].tolist() in [list(np.roll([0, 1, 2, 3], k)) for k in range(4)]
    assert quad_quality(y, q, np.array([0.0, 0.0, 1.0])).min() == pytest.approx(1.0)


def test_odd_or_cut_off_triangles_cannot_be_paired():
    x = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0.5, 0]], dtype=float)
    assert all_quads(x, [[0, 1, 2, 3], [1, 4, 2]]) is None  # one triangle
    x2, el = _strip(2)
    rungs = {(i, i + 3) for i in range(3)}
    assert all_quads(x2, el, fixed_edges={(1, 4)}) is None  # a curve across the strip
    assert all_quads(x2, el, fixed_edges=rungs - {(1, 4)}) is None


@pytest.mark.parametrize("shape", ["disc", "plate_with_hole"])
def test_gmsh_left_triangles_made_quads(shape):
    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize(["-noenv"])
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add(shape)
        if shape == "disc":
            s = gmsh.model.occ.addDisk(0, 0, 0, 1.0, 0.7)
        else:
            r = gmsh.model.occ.addRectangle(0, 0, 0, 3.0, 1.7)
            h = gmsh.model.occ.addDisk(1.1, 0.8, 0, 0.45, 0.45)
            s = gmsh.model.occ.cut([(2, r)], [(2, h)])[0][0][1]
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.13)
        gmsh.option.setNumber("Mesh.RecombinationAlgorithm", 0)  # simple: leaves triangles
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.model.mesh.setRecombine(2, s)
        gmsh.model.mesh.generate(2)
        types, _, enodes = gmsh.model.mesh.getElements(2, s)
        tags, xs, _ = gmsh.model.mesh.getNodes()
        row = {int(t): i for i, t in enumerate(tags)}
        x = np.asarray(xs).reshape(-1, 3)
        el = [[row[int(v)] for v in e] for t, en in zip(types, enodes, strict=True)
              for e in np.asarray(en).reshape(-1, 3 if t == 2 else 4)]
    finally:
        gmsh.finalize()
    n_tri = sum(len(e) == 3 for e in el)
    assert n_tri >= 2 and n_tri % 2 == 0
    y, q, changed = all_quads(x, el)
    bound = {k for k, c in _edges(el).items() if c == 1}
    after = _edges(q)
    assert bound == {k for k, c in after.items() if c == 1}
    assert _area(y, q) == pytest.approx(_area(x, el), rel=1e-9)
    on_boundary = np.zeros(len(y), dtype=bool)
    on_boundary[np.array(sorted(bound)).ravel()] = True
    z, _, after_q = smoothed(y, q, np.array([0.0, 0.0, 1.0]), changed & ~on_boundary)
    assert after_q > 0.1, after_q
    assert _area(z, q) == pytest.approx(_area(x, el), rel=1e-9)


def test_parity_solution_flips_exactly_the_odd_faces():
    # the spanning forest of the parity fix links faces through raises that flip one or
    # two faces; a class of patch curves can flip four (the pneumatic cylinder's big
    # planar faces stayed odd, 81 triangles each): solved over GF(2)
    from pipeseam.meshing._free_faces import _flips, _parity_solution

    uses = {"A": {1: 1, 10: 1}, "B": {2: 1, 10: 1}, "C": {3: 1}, "D": {4: 1},
            "E": {5: 2}}  # E: a seam curve, used twice: raising it flips nothing
    groups = [[1, 2, 3, 4], [5]]
    counts = {10: 3}  # a free curve between A and B
    for odd in ({"A", "B", "C", "D"}, {"C", "D"}, {"A", "B"}):
        parity = {s: int(s in odd) for s in uses}
        got = _parity_solution(uses, counts, groups, parity)
        flipped = {s for s, u in uses.items() if sum(_flips(u, w, groups) for w in got) % 2}
        assert flipped == odd, (odd, got)
    assert _parity_solution(uses, counts, groups, {s: int(s == "C") for s in uses}) == []


def test_poor_merge_is_two_triangles_at_a_straight_boundary():
    """Two triangles ``i a b`` and ``i b c`` with ``a b c`` on a straight line merge into
    a quad with a 180-degree corner at ``b`` (least corner quality 0): a poor merge.  The
    two halves of a unit square across its diagonal merge into the square (quality 1)."""
    from pipeseam.meshing._all_quads import MERGE_FLOOR, _poor_merges

    x = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0]], dtype=float)  # a b c i
    el = [[3, 0, 1], [3, 1, 2]]
    assert _poor_merges(x, el, np.array([[0, 1]]), np.array([[1, 3]])).tolist() == [True]
    sq = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    el = [[0, 1, 2], [0, 2, 3]]
    assert _poor_merges(sq, el, np.array([[0, 1]]), np.array([[0, 2]])).tolist() == [False]
    assert 0 < MERGE_FLOOR < 1


def test_keep_returns_the_best_rated_splits_and_the_first_pairing():
    """With ``keep``, :func:`all_quads` returns up to that many all-quad splits, the best
    rated first and the first pairing of :func:`pair_paths` among them; each is all quads
    with the strip's area."""
    x, el = _strip(4)
    nz = np.array([0.0, 0.0, 1.0])
    got = all_quads(x, el, score=lambda y, q: quad_quality(y, q, nz).min(), keep=3)
    assert 1 <= len(got) <= 3
    first = all_quads(x, el)
    assert any(np.array_equal(q, first[1]) for _, q, _ in got)
    rates = [quad_quality(y, q, nz).min() for y, q, _ in got]
    assert rates[0] == max(rates)
    for y, q, _ in got:
        assert q.shape[1] == 4 and _area(y, q) == pytest.approx(_area(x, el), rel=1e-12)


def test_tracking_puts_moved_nodes_back_on_a_cylinder():
    """Smoothing's projection on a curved face (Gauss-Newton steps from each node's
    last parameters): points moved off a cylinder of radius 2 (along it and outwards)
    come back onto it, within 1e-3 of their exact closest points (the radial ones)."""
    gmsh = pytest.importorskip("gmsh")
    from pipeseam.meshing._free_faces import _face_frame, _tracking

    gmsh.initialize(["-noenv"])
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("cylinder")
        gmsh.model.occ.addCylinder(0, 0, 0, 0, 0, 10, 2.0)
        gmsh.model.occ.synchronize()
        (s,) = [t for _, t in gmsh.model.getEntities(2) if gmsh.model.getType(2, t) == "Cylinder"]
        th = np.linspace(0.3, 5.5, 12)
        z = np.linspace(1.0, 9.0, 12)
        x0 = np.c_[2 * np.cos(th), 2 * np.sin(th), z]
        _, project, planar = _face_frame(gmsh, s, x0, 0.5)
        assert not planar
        along = _tracking(project, x0)
        tangent = np.c_[-np.sin(th), np.cos(th), np.zeros_like(th)]
        moved = x0 + 0.25 * tangent + 0.05 * x0 / 2 + [0.0, 0.0, 0.1]
        got = along.many(np.arange(len(x0)), moved)
        exact = np.c_[2 * moved[:, :2] / np.linalg.norm(moved[:, :2], axis=1)[:, None],
                      moved[:, 2]]
        assert np.linalg.norm(got[:, :2], axis=1) == pytest.approx(2.0, abs=1e-9)
        assert np.abs(got - exact).max() < 1e-3
        one = along(3, got[3] + 0.1 * tangent[3])  # one node at a time, from where it is
        assert np.linalg.norm(one[:2]) == pytest.approx(2.0, abs=1e-9)
    finally:
        gmsh.finalize()


def test_surface_uv_gives_the_nodes_parameters_on_a_meshed_torus():
    """The parameters of a meshed torus's nodes (what the free faces' rewrite stores
    and their normals are taken at) put the surface back at the nodes, to rounding."""
    gmsh = pytest.importorskip("gmsh")
    from pipeseam.meshing._free_faces import surface_uv

    gmsh.initialize(["-noenv"])
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("torus")
        gmsh.model.occ.addTorus(0, 0, 0, 5.0, 1.5)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.6)
        gmsh.model.mesh.generate(2)
        (s,) = [t for _, t in gmsh.model.getEntities(2)]
        _, xs, _ = gmsh.model.mesh.getNodes(2, s)
        x = np.asarray(xs).reshape(-1, 3)
        uv = surface_uv(gmsh, s, x, 0.15)
        back = np.asarray(gmsh.model.getValue(2, s, uv.ravel().tolist())).reshape(-1, 3)
        assert len(x) > 100 and np.abs(back - x).max() < 1e-9 * 6.5
        r = np.hypot(np.hypot(x[:, 0], x[:, 1]) - 5.0, x[:, 2])  # on the torus: tube 1.5
        assert r == pytest.approx(1.5, abs=1e-9)
    finally:
        gmsh.finalize()


def test_quad_quality_is_gmsh_min_sicn_on_twisted_and_non_convex_quads():
    """gmsh rates a quad by its corners in their own planes, signed against the normal
    of its first three nodes: the measure the smoothing climbs must be that one (a quad
    on a coarse curved face whose corner is straight in the tangent plane but bends
    along the curve is inverted for gmsh), with the quads written in the node order
    gmsh rates best (a thin quad's first three nodes can be almost in a line), either
    way round (gmsh reverses a face's elements where it finds them facing against the
    surface).  Known answer: gmsh's own ``getElementQualities`` on 400 random quads,
    most twisted, some non-convex, in their order, in :func:`gmsh_order` and that
    reversed."""
    gmsh = pytest.importorskip("gmsh")
    rng = np.random.default_rng(7)
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    quads = np.array([square + rng.normal(0.0, s, (4, 3))
                      for s in (0.03, 0.1, 0.2, 0.35) for _ in range(100)])
    n = len(quads)
    x = quads.reshape(-1, 3)
    q = np.arange(4 * n).reshape(-1, 4)
    up = np.array([0.0, 0.0, 1.0])
    turned = gmsh_order(x, q, up)
    gmsh.initialize(["-noenv"])
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("quads")
        s = gmsh.model.addDiscreteEntity(2)
        gmsh.model.mesh.addNodes(2, s, list(range(1, 4 * n + 1)), x.ravel().tolist())
        reversed_ = turned[:, [0, 3, 2, 1]]  # what gmsh makes of a face it reverses
        gmsh.model.mesh.addElementsByType(
            s, 3, list(range(1, 3 * n + 1)),
            (np.vstack([q, turned, reversed_]) + 1).ravel().tolist())
        ref = np.asarray(gmsh.model.mesh.getElementQualities(list(range(1, 3 * n + 1)),
                                                             "minSICN"))
    finally:
        gmsh.finalize()
    as_given, as_turned = ref[:n], np.minimum(ref[n:2 * n], ref[2 * n:])
    assert (as_given < 0).sum() > 20 and (as_given > 0).sum() > 300  # both kinds
    got = quad_quality(x, q, up)
    t = x[turned]
    facing = np.cross(t[:, 2] - t[:, 1], t[:, 0] - t[:, 1])[:, 2] > 0  # not flipped
    assert facing.sum() > 380
    valid = (as_turned > 0) & facing
    np.testing.assert_allclose(got[valid], as_turned[valid], atol=1e-9)
    assert np.all(got[~valid] < 0)  # inverted (gmsh's values inside one are not its
    #                                  corners' alone) or flipped against the surface
    # the best order, either way round, lifts some quads out of inversion
    assert ((as_given < 0) & (as_turned > 0)).sum() >= 1
    # a quad flipped against the surface is negative, which gmsh cannot see
    corners_up = np.all([np.cross(quads[:, (k + 1) % 4] - quads[:, k],
                                  quads[:, k - 1] - quads[:, k])[:, 2] > 0
                         for k in range(4)], axis=0)
    assert corners_up.sum() > 350
    assert quad_quality(x, q[:, [2, 1, 0, 3]], up)[corners_up].max() < 0


def test_cusp_triangle_split_with_a_small_push():
    """A curved strip whose sides meet at 2 degrees (a thread flank's run-out), one
    element across, a triangle at each end: the pairing path runs along it and splits
    every rung; the tip triangle's new node, pushed a quarter of its height along the
    chord from the tip, leaves the band between the sides where it bends (an inverted
    quad next to the tip); pushed a twentieth, it stays in it, and the scored fill takes
    that split: every quad valid."""
    from pipeseam.meshing._all_quads import PUSH, PUSH_THIN, _element_edges, _split

    radius, n, t = 5.0, 6, np.tan(np.radians(1.0))

    def centre(s):
        return np.array([radius * np.sin(s / radius), radius * (1 - np.cos(s / radius)), 0.0])

    def across(s):
        return np.array([-np.sin(s / radius), np.cos(s / radius), 0.0])

    side1 = [centre(i) + i * t * across(i) for i in range(1, n + 1)]
    side2 = [centre(i) - i * t * across(i) for i in range(1, n + 1)]
    x = np.array([centre(0.0)] + side1 + side2 + [centre(n + 0.5)])
    el = ([[0, n + 1, 1]] + [[n + i, n + i + 1, i + 1, i] for i in range(1, n)]
          + [[2 * n, 2 * n + 1, n]])
    up = np.array([0.0, 0.0, 1.0])
    (marked,) = pair_paths(x, el)[:1]
    rates = {}
    for push in (PUSH, PUSH_THIN):
        y, q, _ = _split(x, el, marked, _element_edges(el), push)
        assert len(q) == 2 * (n - 1) + 2
        rates[push] = quad_quality(y, q, up).min()
    assert rates[PUSH] < 0 < rates[PUSH_THIN]
    y, q, _ = all_quads(x, el, score=lambda y, q: quad_quality(y, q, up).min())
    assert quad_quality(y, q, up).min() == pytest.approx(rates[PUSH_THIN])
