"""``pipeseam.mesh`` on whole models: the faces that are not pipe patches, real models.

What is asserted, measured on the mesh itself (element types and gmsh's minSICN):
- the faces that are not pipe patches (annuli, planar faces, fillets, B-spline patches)
  are all quads with no inverted element, and on the fixtures no face is below what
  gmsh alone (``Mesh.Algorithm = 11``, ``RecombineAll``, unseamed) gives it at the same
  size;
- on real models (``tests/data/real``) at bounding-box diagonal / 60 and at the default
  size (diagonal / 40): all quads, no inverted element, minSICN min at least gmsh
  alone's on the same model and size.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("OCP")
pytest.importorskip("cadquery")
pytest.importorskip("gmsh")

from pipeseam.meshing import mesh  # noqa: E402
from pipeseam.meshing.driver import _face_props  # noqa: E402
from pipeseam.meshing.quality import edge_use_counts, element_edges  # noqa: E402
from pipeseam.occ import read_shape  # noqa: E402
from pipeseam.occ.tessellate import model_size  # noqa: E402
from tests._brep_checks import fixture  # noqa: E402

DATA = Path(__file__).parent / "data" / "real"
_FIXTURE_NAMES = ("rmf_sweep_circle_planar_spline", "rmf_sweep_circle_3d_spline",
                  "rmf_sweep_ellipse", "frenet_helix_sweep", "line_arc_line_sweep",
                  "fused_bend", "pipe_on_plate_fillet", "tube_with_radial_hole",
                  "hollow_pipe", "demo_assembly")

#: gmsh alone's minSICN min over the whole model at diagonal / 60 (gmsh 4.15.2,
#: ``python benchmarks/bench_mesh.py --set real``; gmsh alone takes 5-150 s per model,
#: too long to run here).
GMSH_ALONE_MIN = {"fcl_dn15_fig130": 0.04, "fcl_hvac_round_bend_reduction": 0.28,
                  "fcl_key_ring_18_9mm": 0.57, "fcl_pvc_elbow90_32mm": -0.70,
                  "fcl_racor_fitting": -0.07, "occt_ec_exhaust": -0.44,
                  "trimesh_featuretype": 0.13}
#: The same at the default size (diagonal / 40, ``bench_mesh.py --set real
#: --size-factor 1.5``), for the real models that are all quads there.
GMSH_ALONE_MIN_DEFAULT = {"fcl_dn15_fig130": 0.06, "fcl_hvac_round_bend_reduction": -0.59,
                          "fcl_key_ring_18_9mm": -0.54, "fcl_pvc_elbow90_32mm": -0.62,
                          "fcl_racor_fitting": -0.05, "occt_ec_exhaust": -0.42,
                          "trimesh_featuretype": 0.21}
#: The real models whose minSICN min reaches the issue's 0.3 overall, at diagonal / 60
#: and at the default size (the HVAC bend since its counts along balance its bands and
#: elbows, the PVC elbow since its tight bend is meshed unstructured and filled).
AT_LEAST_03 = ("fcl_hvac_round_bend_reduction", "fcl_key_ring_18_9mm",
               "fcl_pvc_elbow90_32mm", "trimesh_featuretype")
AT_LEAST_03_DEFAULT = ("fcl_hvac_round_bend_reduction", "fcl_key_ring_18_9mm",
                       "fcl_pvc_elbow90_32mm")
#: The real models that keep a few triangles (small faces where an all-quad fill would
#: invert an element), with gmsh alone's minSICN min and our share of quads at least.
#: (The racor was one until its thread flank's fill, a lens between helices meeting at 2
#: degrees, was split with a smaller push and kept for its corner's bound.)
WITH_TRIANGLES = {"fcl_pneumatic_cyl_ptr32_25": (0.00, 0.995)}


def _elements(res, pred=lambda s: True) -> tuple[int, int, np.ndarray]:
    surfs = [s for s in res.surfaces if pred(s)]
    q = np.concatenate([s.quality for s in surfs]) if surfs else np.zeros(0)
    return sum(len(s.quads) for s in surfs), sum(len(s.triangles) for s in surfs), q


@functools.lru_cache(maxsize=None)
def _ours_and_alone(name: str):
    shape = fixture(name).shape
    ours = mesh(shape)
    alone = mesh(shape, size=ours.report["size"], structured=False,
                 seam_report=ours.seam_report)
    return ours, alone


def _face_min(res) -> dict[int, float]:
    out: dict[int, float] = {}
    for s in res.surfaces:
        if len(s.quality):
            out[s.input_face] = min(out.get(s.input_face, 1.0), float(s.quality.min()))
    return out


@pytest.mark.parametrize("name", ["hollow_pipe", "pipe_on_plate_fillet", "fused_bend"])
def test_other_faces_all_quads_none_inverted(name):
    ours, _ = _ours_and_alone(name)
    nq, nt, q = _elements(ours, lambda s: not s.structured)
    assert nq > 0 and nt == 0 and q.min() > 0
    nq, nt, q = _elements(ours)
    assert nt == 0 and q.min() > 0 and ours.report["overall"]["quad_share"] == 1.0
    assert ours.report["conforming"] and ours.report["free_faces"]["odd_boundary"] == []


def test_annuli_transfinite_and_better_than_gmsh_alone():
    ours, alone = _ours_and_alone("hollow_pipe")
    rep = ours.report
    annuli = [f["index"] for f in rep["faces"] if f["role"] == "near_planar"]
    assert len(annuli) == 2 and rep["free_faces"]["transfinite"] == annuli
    mine, ref = _face_min(ours), _face_min(alone)
    for i in annuli:
        ss = [s for s in ours.surfaces if s.input_face == i]
        assert all(len(s.triangles) == 0 for s in ss)
        # a transfinite half annulus: radial rows, every interior node of valence 4
        assert mine[i] >= max(ref[i], 0.8), (i, mine[i], ref[i])


def test_plate_faces_no_worse_than_gmsh_alone():
    ours, alone = _ours_and_alone("pipe_on_plate_fillet")
    mine, ref = _face_min(ours), _face_min(alone)
    assert len(_discs(ours)) == 1  # the top cap
    for f in ours.report["faces"]:
        if f["role"] != "pipe":
            assert mine[f["index"]] >= ref[f["index"]] - 0.01, f


def _discs(res) -> set[int]:
    """Input faces bounded by one circle, split into a central block and four O-grid
    blocks (end caps)."""
    return {f["index"] for f in res.report["faces"]
            if f["role"] != "pipe" and f["loops"] == 1 and len(f["surfaces"]) == 5
            and f["index"] in res.report["free_faces"]["transfinite"]}


def test_disc_end_caps_no_worse_than_gmsh_alone():
    # 14 elements around: arcs of 3, 4, 3 and 4 elements, a 3 x 4 central block; the
    # transfinite blocks give 0.81, smoothed 0.86 (gmsh alone: 0.85)
    ours, alone = _ours_and_alone("fused_bend")
    mine, ref = _face_min(ours), _face_min(alone)
    discs = _discs(ours)
    assert len(discs) == 2
    assert all(mine[i] >= max(ref[i] - 0.01, 0.8) for i in discs), \
        [(mine[i], ref[i]) for i in discs]
    for i in discs:
        ss = [s for s in ours.surfaces if s.input_face == i]
        assert all(len(s.triangles) == 0 for s in ss) and sum(len(s.quads) for s in ss) == 40


def _by_model(names):
    """Params whose tests share a model's mesh (:func:`_real`, cached per worker) on one
    xdist worker (``--dist loadgroup``), the models spread over the workers."""
    return [pytest.param(n, marks=pytest.mark.xdist_group(f"real-{n}")) for n in names]


@functools.lru_cache(maxsize=None)
def _real(name: str):
    shape = read_shape(DATA / f"{name}.step")
    return mesh(shape, size=model_size(shape) / 60.0)


@pytest.mark.parametrize("name", _by_model(sorted(GMSH_ALONE_MIN)))
def test_real_model_all_quads_and_no_worse_than_gmsh_alone(name):
    res = _real(name)
    nq, nt, q = _elements(res)
    assert nt == 0 and nq > 0, (name, nt)
    assert q.min() > 0, (name, int(np.sum(q <= 0)))
    assert q.min() >= GMSH_ALONE_MIN[name], (name, q.min())
    assert name not in AT_LEAST_03 or q.min() >= 0.3, (name, q.min())
    assert res.report["conforming"]
    if name == "fcl_racor_fitting":  # the worst element is where a corner's bound is:
        # a thread's end, corners of 1.8 degrees
        assert res.report["overall"]["sicn_bound"] < 0.05
        assert q.min() <= res.report["overall"]["sicn_bound"] + 0.02
    # the surface stays where it is (smoothing puts nodes back on it); the exhaust's
    # mesh was 2.0 % short before any smoothing of free faces (gmsh alone's: 0.7 %); the
    # key ring's wire has 8 elements round it: chords 2.5 % shorter than the circle
    rel = {"occt_ec_exhaust": 0.025, "fcl_key_ring_18_9mm": 0.03}.get(name, 0.01)
    assert _area(res) == pytest.approx(float(np.sum(_face_props(res.shape)[1])), rel=rel)


@pytest.mark.parametrize("name", sorted(GMSH_ALONE_MIN_DEFAULT))
def test_real_model_at_the_default_size_all_quads_and_no_worse_than_gmsh_alone(name):
    # the feature part was below gmsh alone here (0.18 against 0.21: a quad across the
    # web between a hole and its plate's edge) until narrow webs were meshed finer
    res = mesh(read_shape(DATA / f"{name}.step"))
    nq, nt, q = _elements(res)
    assert nt == 0 and nq > 0 and q.min() > 0, (name, nt, q.min())
    assert q.min() >= GMSH_ALONE_MIN_DEFAULT[name], (name, q.min())
    assert name not in AT_LEAST_03_DEFAULT or q.min() >= 0.3, (name, q.min())
    assert res.report["conforming"]


@pytest.mark.parametrize("name", _by_model(sorted(WITH_TRIANGLES)))
def test_real_model_with_triangles_meshed_and_no_worse_than_gmsh_alone(name):
    # the pneumatic cylinder crashed the process (gmsh 4.15, a segmentation fault) when
    # its poor cone patches were meshed again with Frontal-Delaunay for quads
    res = _real(name)
    alone_min, share = WITH_TRIANGLES[name]
    nq, nt, q = _elements(res)
    assert nq / (nq + nt) >= share, (name, nt)
    assert q.min() > 0 and q.min() >= alone_min, (name, q.min())
    assert res.report["conforming"]
    assert all(len(s.quads) + len(s.triangles) for s in res.surfaces)  # no face dropped


def _area(res) -> float:
    """Total area of the mesh's elements (quads split into two triangles)."""
    total = 0.0
    for s in res.surfaces:
        X = res.nodes
        for tri in [s.quads[:, [0, 1, 2]], s.quads[:, [0, 2, 3]], s.triangles]:
            if len(tri):
                a, b, c = X[tri[:, 0]], X[tri[:, 1]], X[tri[:, 2]]
                total += 0.5 * float(np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())
    return total


def _duplicates(res, tol: float) -> int:
    from scipy.spatial import cKDTree

    used = np.unique(np.concatenate([s.quads.ravel() for s in res.surfaces]
                                    + [s.triangles.ravel() for s in res.surfaces]))
    return len(cKDTree(res.nodes[used]).query_pairs(tol))


@pytest.mark.xdist_group("real-fcl_hvac_round_bend_reduction")
def test_assembly_shared_face_carries_one_mesh():
    name = "fcl_hvac_round_bend_reduction"  # 4 solids: an elbow inside an insulation shell
    shape = read_shape(DATA / f"{name}.step")
    diag = model_size(shape)
    res, apart = _real(name), mesh(shape, size=diag / 60.0, conformal=False)
    info = res.report["conformal"]
    assert info["applied"] and info["solids"] == info["solids_after"] == 4
    assert (info["faces_before"], info["faces_after"]) == (16, 15)  # the shared torus
    assert len(res.report["faces"]) == 15 and len(apart.report["faces"]) == 16
    # one mesh on the shared face: no two nodes at one spot (the solids as they are: the
    # shared torus meshed twice, its and its loops' nodes doubled)
    tol = 1e-6 * diag
    assert _duplicates(apart, tol) > 100 and _duplicates(res, tol) == 0
    # and the mesh covers the shared parts once, not twice: the shared torus (111033 mm^2)
    # and where the flanges touch the shell's end faces
    shared = float(_face_props(apart.shape)[1].sum() - _face_props(res.shape)[1].sum())
    assert shared > 111033.0
    assert _area(apart) - _area(res) == pytest.approx(shared, rel=0.01)
    # the elements of both solids meet on it: its curves carry elements of 3-4 faces
    edges = np.vstack([element_edges(s.quads, s.triangles) for s in res.surfaces])
    _, counts = edge_use_counts(edges)
    assert counts.min() == 2 and counts.max() == 4 and res.report["conforming"]


def test_hexagon_split_mends_a_flat_pair_of_quads():
    from pipeseam.meshing._free_faces import quad_quality, repaired

    # a flat hexagon cut along its long diagonal: two thin trapezoids
    x = np.array([(0, 0, 0), (1, -0.3, 0), (2, -0.3, 0), (3, 0, 0), (2, 0.3, 0), (1, 0.3, 0)],
                 dtype=float)
    quads = np.array([[0, 1, 2, 3], [3, 4, 5, 0]])
    normal = np.array([0.0, 0.0, 1.0])
    before = quad_quality(x, quads, normal).min()
    x2, q2 = repaired(x, quads, lambda p: np.broadcast_to(normal, (len(p), 3)))
    after = quad_quality(x2, q2, normal)
    assert before < 0.35 and after.min() > before + 0.02 and np.all(after > 0)
    # the same six boundary nodes, the same area
    assert set(np.unique(q2)) >= set(range(6))

    def area(xx, qq):
        p = xx[qq]
        return 0.5 * float(np.abs(np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])[:, 2]).sum())

    assert area(x2, q2) == pytest.approx(area(x, quads))


def test_smoothing_moves_only_free_nodes_and_lifts_the_worst_quad():
    from pipeseam.meshing._free_faces import quad_quality, smoothed

    g = np.linspace(0.0, 1.0, 5)
    X, Y = np.meshgrid(g, g, indexing="ij")
    x = np.c_[X.ravel(), Y.ravel(), np.zeros(25)]
    ids = np.arange(25).reshape(5, 5)
    quads = np.array([[ids[i, j], ids[i + 1, j], ids[i + 1, j + 1], ids[i, j + 1]]
                      for i in range(4) for j in range(4)])
    free = np.zeros(25, dtype=bool)
    free[ids[1:-1, 1:-1].ravel()] = True
    x[ids[2, 2]] += (0.18, 0.15, 0.0)  # one interior node pushed off
    normal = np.array([0.0, 0.0, 1.0])
    y, q0, q1 = smoothed(x, quads, normal, free)
    assert q0 == pytest.approx(quad_quality(x, quads, normal).min())
    assert q1 > q0 + 0.2 and q1 == pytest.approx(quad_quality(y, quads, normal).min())
    assert np.array_equal(y[~free], x[~free])


@pytest.mark.xdist_group("real-trimesh_featuretype")
def test_real_model_free_faces_mended_and_smoothed():
    # the worst quad of trimesh_featuretype (0.21) had three edges on a slot's boundary,
    # none of its nodes free to move: mended by splitting it and its neighbour again
    res = _real("trimesh_featuretype")
    assert res.report["overall"]["min_sicn"]["min"] >= 0.3
    assert res.report["conforming"] and res.report["overall"]["quad_share"] == 1.0


@pytest.mark.parametrize("tip", ["cone", "pencil"])
@pytest.mark.parametrize("size", [0.5, 0.4])
def test_cone_apex_faces_meshed(tip, size):
    # gmsh's Frontal-Delaunay for quads crashed the process on a cone face with its apex
    # (now Frontal-Delaunay there); the apex's degenerate curve has no mesh edge, so it
    # counts for no face's parity (it made the pneumatic cylinder's cones odd); where
    # gmsh still fails on a face (it re-meshes curves and drops its neighbours' meshes)
    # the model is meshed like gmsh alone, and the report says so
    import cadquery as cq

    r, h = 3.0, 5.0
    shape = cq.Solid.makeCone(r, 0.0, h)
    area = np.pi * r * np.hypot(r, h) + np.pi * r * r
    if tip == "pencil":
        shape = shape.fuse(cq.Solid.makeCylinder(r, 4.0, cq.Vector(0, 0, -4.0)))
        area += 2 * np.pi * r * 4.0
    res = mesh(shape, size=size)
    assert all(len(s.quads) + len(s.triangles) for s in res.surfaces)  # no face dropped
    nq, nt, q = _elements(res)
    assert nq > 0 and nt <= 0.01 * nq and q.min() > 0, (nt, q.min())  # (a triangle
    fallback = res.report.get("fallback")  # pair near the apex may stay)
    if fallback is None:
        assert q.min() > 0.3
    else:
        assert fallback["unmeshed"] and any("quasi-structured" in n for n in res.report["notes"])
    assert res.report["conforming"]
    assert _area(res) == pytest.approx(area, rel=0.01)


def test_raisable_classes_keep_patches_balanced():
    # raising the single curve 9 by one, opposite the two curves 8 and 7, unbalanced the
    # patch: gmsh then meshed that pipe patch unstructured (117 triangles on the helix
    # sweep with its native seam turned)
    from pipeseam.meshing._patch_sides import PatchSides, raisable_classes

    p1 = PatchSides(1, [[3], [4, 5], [6], [1, 2]], [1, 2, 3, 4])
    p2 = PatchSides(2, [[3], [9], [6], [8, 7]], [1, 2, 3, 4])
    p3 = PatchSides(3, [[10], [11], [12], [13]], [5, 6, 7, 8])
    p4 = PatchSides(4, [[14], [1, 15], [16], [17]], [9, 10, 11, 12])  # shares curve 1
    patches = [p1, p2, p3, p4]
    for lengths, want in (({c: float(c) for c in range(20)}, [{8, 9}, {2, 5}, {15, 17}]),
                          ({**{c: float(c) for c in range(20)}, 1: 99.0}, [{1, 5, 17}])):
        classes = raisable_classes(patches, lengths)
        assert [3, 6] in classes and [10, 12] in classes and [11, 13] in classes
        for cls in classes:  # each balanced by itself: opposite sides raised alike
            for p in patches:
                got = [sum(c in cls for c in side) for side in p.sides]
                assert got[0] == got[2] and got[1] == got[3], (cls, p)
        assert all(w in [set(c) for c in classes] for w in want), classes


@pytest.mark.xdist_group("foreign-frenet_helix_sweep")
def test_foreign_helix_pipe_patches_stay_structured():
    from cad_fixtures import FIXTURES, foreign

    shape = foreign.foreign_fixture("frenet_helix_sweep", "rotated", seed=0,
                                    base=FIXTURES["frenet_helix_sweep"]()).shape
    res = mesh(shape)
    pipes = [s for s in res.surfaces if s.role == "pipe"]
    assert len(pipes) == 2 and res.report["transfinite_patches"] == 2
    assert all(len(s.triangles) == 0 and s.quality.min() > 0.85 for s in pipes)
    assert res.report["conforming"]


@pytest.mark.parametrize("kind", ["split", "rotated"])
@pytest.mark.parametrize("name", sorted(_FIXTURE_NAMES))
def test_foreign_style_variants_all_quads(name, kind):
    # what other CAD systems write (cad_fixtures.foreign: pipe faces split in halves,
    # native seams turned), whole models at the default size: all quads, nothing
    # inverted, conforming, the pipe faces structured (python benchmarks/bench_mesh.py
    # --set foreign has gmsh alone beside them)
    from cad_fixtures import FIXTURES, foreign

    shape = foreign.foreign_fixture(name, kind, seed=0, base=FIXTURES[name]()).shape
    res = mesh(shape)
    nq, nt, q = _elements(res)
    assert nt == 0 and nq > 0 and q.min() > 0, (nt, q.min())
    assert res.report["conforming"]
    pipe_min = res.report["pipe"]["min_sicn"]["min"]
    if (name, kind) == ("demo_assembly", "rotated"):  # strict: says so once it is fixed
        assert pipe_min < 0.5, "fixed: drop this branch"
        pytest.xfail("two elbow patches of the assembly with turned native seams have a "
                     "loop piece 0.13 long (the seam ends that close to the turned native "
                     "seam's vertex) in a side of two curves: one element on it, a sliver "
                     "column (minSICN 0.12)")
    assert pipe_min >= 0.5
    # the whole model at 0.3 or more (the demo assembly's flange ring, split in halves,
    # had 0.24 with two elements across; one across: 0.45)
    assert q.min() >= 0.3, q.min()


def test_patch_smoothing_keeps_the_elements_and_lifts_the_worst_quad():
    """``improve_faces(mend=False)`` (poor pipe patches): a transfinite 6 x 6 square
    with one interior node pushed off keeps every element as it was (still structured)
    and its worst quad rises; the boundary nodes stay."""
    import gmsh

    from pipeseam.meshing._free_faces import improve_faces, score_face

    gmsh.initialize(["-noenv"])
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("square")
        s = gmsh.model.occ.addRectangle(0, 0, 0, 1.0, 1.0)
        gmsh.model.occ.synchronize()
        for _, c in gmsh.model.getBoundary([(2, s)], oriented=False):
            gmsh.model.mesh.setTransfiniteCurve(abs(c), 7)
        gmsh.model.mesh.setTransfiniteSurface(s)
        gmsh.model.mesh.setRecombine(2, s)
        gmsh.model.mesh.generate(2)
        inner, xs, uv = gmsh.model.mesh.getNodes(2, s, returnParametricCoord=True)
        k = int(np.argmin(np.linalg.norm(np.asarray(xs).reshape(-1, 3)[:, :2] - 0.5, axis=1)))
        p = np.asarray(xs).reshape(-1, 3)[k] + (0.07, 0.06, 0.0)
        gmsh.model.mesh.setNode(int(inner[k]), p.tolist(), p[:2].tolist())
        _, _, before_el = gmsh.model.mesh.getElements(2, s)
        _, bx, _ = gmsh.model.mesh.getNodes(1, -1, includeBoundary=True)
        before = score_face(gmsh, s).min_sicn
        got = improve_faces(gmsh, [s], mend=False)
        _, _, after_el = gmsh.model.mesh.getElements(2, s)
        _, bx2, _ = gmsh.model.mesh.getNodes(1, -1, includeBoundary=True)
        assert before < 0.6 and s in got and got[s][1] > before + 0.2
        assert np.array_equal(np.asarray(before_el[0]), np.asarray(after_el[0]))
        assert np.array_equal(np.asarray(bx), np.asarray(bx2))
    finally:
        gmsh.finalize()
