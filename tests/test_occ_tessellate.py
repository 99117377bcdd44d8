"""B-rep adapter: reading, tessellation with welded loop topology, pipe recognition."""

from __future__ import annotations

import dataclasses
import functools
import time

import numpy as np
import pytest

pytest.importorskip("OCP")
cq = pytest.importorskip("cadquery")

from cad_fixtures import EXTRA_FIXTURES, FIXTURES  # noqa: E402
from pipeseam.occ import (  # noqa: E402
    BRepError,
    classify_face,
    classify_faces,
    faces_of,
    from_topods,
    model_size,
    read_shape,
    tessellate,
    to_topods,
    write_shape,
)

ALL = {**FIXTURES, **EXTRA_FIXTURES}


@functools.lru_cache(maxsize=None)
def built(name: str):
    t0 = time.perf_counter()
    fx = ALL[name]()
    t1 = time.perf_counter()
    fms = tessellate(fx.shape)
    roles = classify_faces(fms, model_size(fx.shape))
    return fx, fms, roles, t1 - t0


def signed_volume(fms) -> float:
    vol = 0.0
    for fm in fms:
        v = fm.vertices[fm.faces]
        vol += float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum()) / 6.0
    return vol


def shape_volume(shape) -> float:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props)
    return props.Mass()


# ---------------------------------------------------------------- fixtures


@pytest.mark.parametrize("name", sorted(ALL))
def test_every_face_tessellated(name):
    fx, fms, _, build_time = built(name)
    faces = faces_of(fx.shape)
    assert build_time < 10.0  # generous: the CPUs are shared
    assert len(fms) == len(faces) > 0
    for i, (fm, face) in enumerate(zip(fms, faces, strict=True)):
        assert fm.index == i
        assert fm.face.IsSame(face)
        assert fm.error is None, fm.error
        assert fm.warnings == []
        assert len(fm.faces) > 0
        assert fm.vertices.shape == (len(fm.uv), 3)
        assert fm.node_global.shape == (len(fm.vertices),)
        assert fm.faces.min() >= 0 and fm.faces.max() < len(fm.vertices)
        assert len(np.unique(fm.faces)) == len(fm.vertices)  # no unused vertices


@pytest.mark.parametrize("name", sorted(ALL))
def test_roles(name):
    fx, fms, roles, _ = built(name)
    got = [r.role for r in roles]
    assert got.count("pipe") == fx.expected_pipes, [(r.role, r.note) for r in roles]
    assert got.count("near_planar") == fx.expected_planar
    for fm, r in zip(fms, roles, strict=True):
        if fm.surface_type == "plane":
            assert r.role == "near_planar"
        if fm.surface_type in ("cylinder", "torus", "cone") and len(fm.loops) >= 2:
            assert r.role == "pipe", r.note
        if r.role == "pipe":
            assert r.end_loops is not None and len(set(r.end_loops)) == 2
            assert r.evidence["loops"] >= 2


@pytest.mark.parametrize("name", sorted(ALL))
def test_evidence_is_json(name):
    import json

    _, _, roles, _ = built(name)
    for r in roles:
        json.dumps({"role": r.role, "evidence": r.evidence, "note": r.note})
        assert r.note


@pytest.mark.parametrize("name", sorted(ALL))
def test_periodic_faces_are_annuli(name):
    fx, fms, roles, _ = built(name)
    for fm, r in zip(fms, roles, strict=True):
        nloops = len(fm.loops)
        assert r.evidence["components"] == 1
        assert fm.euler_characteristic() == 2 - nloops  # genus 0 everywhere in the fixtures
        if fm.native_seam_edges and r.role == "pipe":
            assert nloops >= 2
            assert fm.euler_characteristic() == 2 - nloops
            if name != "tube_with_radial_hole":
                assert nloops == 2
                assert fm.euler_characteristic() == 0


@pytest.mark.parametrize("name", sorted(ALL))
def test_loops_lie_on_brep_edges(name):
    _, fms, _, _ = built(name)
    for fm in fms:
        for lp in fm.loops:
            assert -1 not in lp.edges
            assert len(lp.nodes) == len(set(lp.nodes.tolist()))
            # edge runs concatenate to the loop, sharing their end nodes
            chain = np.concatenate([en[:-1] for en in lp.edge_nodes])
            assert np.array_equal(chain, lp.nodes)
            assert lp.edge_nodes[-1][-1] == lp.nodes[0]
            assert not set(lp.edges) & set(fm.native_seam_edges)
        # seam nodes are interior after welding
        loop_nodes = {int(n) for lp in fm.loops for n in lp.nodes}
        for sn in fm.seam_nodes:
            assert not set(sn[1:-1].tolist()) & loop_nodes


@pytest.mark.parametrize("name", ["fused_bend", "line_arc_line_sweep", "pipe_on_plate_fillet",
                                  "demo_assembly", "tube_with_radial_hole"])
def test_shared_edges_match(name):
    _, fms, _, _ = built(name)
    uses: dict[int, list] = {}
    for fm in fms:
        assert len(np.unique(fm.node_global)) == len(fm.node_global)
        for lp in fm.loops:
            for e, en in zip(lp.edges, lp.edge_nodes, strict=True):
                uses.setdefault(e, []).append((fm, en))
    shared = [u for u in uses.values() if len(u) == 2]
    assert shared
    for (fa, na), (fb, nb) in shared:
        ga, gb = fa.node_global[na], fb.node_global[nb]
        assert set(ga.tolist()) == set(gb.tolist())
        pos_b = dict(zip(gb.tolist(), fb.vertices[nb], strict=True))
        for g, p in zip(ga.tolist(), fa.vertices[na], strict=True):
            assert np.allclose(p, pos_b[g], atol=1e-9)

        def pairs(g):
            return {tuple(sorted(x)) for x in zip(g[:-1].tolist(), g[1:].tolist(), strict=True)}

        assert pairs(ga) == pairs(gb)  # same order along the edge
    # interior nodes have ids of their own
    interior = []
    for fm in fms:
        on_loop = np.zeros(len(fm.vertices), bool)
        for lp in fm.loops:
            on_loop[lp.nodes] = True
        interior.append(fm.node_global[~on_loop])
    interior = np.concatenate(interior)
    assert len(np.unique(interior)) == len(interior)


@pytest.mark.parametrize("name", ["hollow_pipe", "fused_bend", "pipe_on_plate_fillet"])
def test_triangles_point_outwards(name):
    fx, fms, _, _ = built(name)
    assert signed_volume(fms) == pytest.approx(shape_volume(fx.shape), rel=0.03)


# ---------------------------------------------------------------- single faces


def test_cylinder_face_is_an_annulus():
    fms = tessellate(cq.Workplane().cylinder(10, 3))
    cyl = [fm for fm in fms if fm.surface_type == "cylinder"]
    assert len(cyl) == 1
    fm = cyl[0]
    assert fm.euler_characteristic() == 0
    assert len(fm.loops) == 2
    assert len(fm.native_seam_edges) == 1
    # every boundary edge of the welded triangulation lies on a B-rep edge polygon
    e = np.sort(fm.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    und, cnt = np.unique(e, axis=0, return_counts=True)
    boundary = {tuple(x) for x in und[cnt == 1].tolist()}
    on_loops = set()
    for lp in fm.loops:
        for en in lp.edge_nodes:
            on_loops |= {tuple(sorted(p)) for p in zip(en[:-1].tolist(), en[1:].tolist(),
                                                          strict=True)}
    assert boundary == on_loops
    z = fm.vertices[:, 2]
    assert {round(float(z[lp.nodes].mean()), 6) for lp in fm.loops} == {-5.0, 5.0}


def test_default_deflection_relative_to_model_size():
    small = tessellate(cq.Workplane().cylinder(10, 3))
    big = tessellate(cq.Workplane().cylinder(10, 3).val().scale(100.0))
    assert len(small[0].vertices) == len(big[0].vertices)
    fine = tessellate(cq.Workplane().cylinder(10, 3), linear_deflection=0.001,
                      angular_deflection=0.1)
    assert len(fine[0].vertices) > len(small[0].vertices)


def test_failed_face_has_empty_mesh_and_reason():
    from OCP.BRepTools import BRepTools
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_VERTEX
    from OCP.TopExp import TopExp
    from OCP.TopTools import TopTools_IndexedMapOfShape

    from pipeseam.occ.tessellate import _mesh_face

    shape = cq.Workplane().box(1, 2, 3).val().wrapped
    BRepTools.Clean_s(shape)  # no triangulation at all
    emap, vmap = TopTools_IndexedMapOfShape(), TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, emap)
    TopExp.MapShapes_s(shape, TopAbs_VERTEX, vmap)
    fm = _mesh_face(0, faces_of(shape)[0], emap, vmap)
    assert fm.is_empty and fm.error and fm.loops == []
    role = classify_face(fm, 1.0)
    assert role.role == "other" and "no mesh" in role.note


def test_not_pipes():
    # a half cylinder with a hole: 2 loops, but the loops do not encircle the surface
    half = cq.Solid.makeCylinder(5, 20, angleDegrees=180)
    drill = cq.Solid.makeCylinder(1, 20, cq.Vector(0, 10, 10), cq.Vector(0, -1, 0))
    shape = half.cut(drill)
    fms = tessellate(shape)
    roles = classify_faces(fms, model_size(shape.wrapped))
    curved = [(fm, r) for fm, r in zip(fms, roles, strict=True)
              if fm.surface_type == "cylinder" and len(fm.loops) == 2 and not fm.native_seam_edges]
    assert curved and all(r.role == "other" for _, r in curved)
    # full sphere: no loop; spherical cap: one loop; box faces: planar
    for shp in (cq.Workplane().sphere(3), cq.Workplane().sphere(3).box(8, 8, 3, combine="cut"),
                cq.Workplane().box(1, 2, 3)):
        fms = tessellate(shp)
        assert all(r.role != "pipe" for r in classify_faces(fms))


def test_cone_frustum_is_pipe_and_apex_cone_is_not():
    for solid, expect in ((cq.Solid.makeCone(3, 1.5, 5), "pipe"), (cq.Solid.makeCone(3, 0, 5),
                                                                    "other")):
        fms = tessellate(solid)
        cone = next(i for i, f in enumerate(fms) if f.surface_type == "cone")
        assert classify_faces(fms)[cone].role == expect
    apex = next(f for f in tessellate(cq.Solid.makeCone(3, 0, 5)) if f.surface_type == "cone")
    assert len(apex.loops) == 1 and apex.euler_characteristic() == 1  # apex welded to one node


def test_surface_of_revolution_face_is_pipe():
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeRevol
    from OCP.gp import gp_Ax1, gp_Dir, gp_Pnt

    prof = cq.Edge.makeSpline([cq.Vector(3, 0, 0), cq.Vector(5, 0, 4), cq.Vector(4, 0, 8),
                               cq.Vector(6, 0, 12)])
    shape = BRepPrimAPI_MakeRevol(prof.wrapped, gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1))).Shape()
    fms = tessellate(shape)  # a lone face (no solid) is fine
    assert [f.surface_type for f in fms] == ["revolution"]
    assert len(fms[0].loops) == 2 and fms[0].euler_characteristic() == 0
    role = classify_faces(fms)[0]
    assert role.role == "pipe"
    bare = dataclasses.replace(fms[0], native_seam_edges=[], seam_nodes=[])
    assert classify_face(bare, 20.0).evidence["tube_test"]


def test_tube_test_without_native_seam():
    fx, fms, _, _ = built("rmf_sweep_circle_3d_spline")
    fm = next(f for f in fms if f.surface_type == "bspline")
    bare = dataclasses.replace(fm, native_seam_edges=[], seam_nodes=[])
    role = classify_face(bare, model_size(fx.shape))
    assert role.role == "pipe" and role.evidence["tube_test"]
    fx, fms, _, _ = built("pipe_on_plate_fillet")
    fm = next(f for f in fms if f.surface_type == "torus")
    role = classify_face(dataclasses.replace(fm, native_seam_edges=[], seam_nodes=[]),
                         model_size(fx.shape))
    assert role.role == "pipe"


# ---------------------------------------------------------------- files and kinds


def _signature(fms, roles):
    return [(f.surface_type, len(f.loops), len(f.native_seam_edges), f.euler_characteristic(),
             r.role) for f, r in zip(fms, roles, strict=True)]


@pytest.mark.parametrize("name, suffix", [(n, ".step") for n in sorted(ALL)]
                         + [("demo_assembly", ".brep"), ("hollow_pipe", ".stp")])
def test_round_trip(tmp_path, name, suffix):
    """Written and re-read, a model gives the same faces in the same order."""
    fx, fms, roles, _ = built(name)
    path = write_shape(fx.shape, tmp_path / f"model{suffix}")
    back = read_shape(path)
    fms2 = tessellate(back)
    assert _signature(fms2, classify_faces(fms2)) == _signature(fms, roles)


def test_bad_files(tmp_path):
    cases = {}
    cases["missing.step"] = None
    (tmp_path / "empty.step").write_bytes(b"")
    cases["empty.step"] = "empty"
    rng = np.random.default_rng(0)
    for name in ("garbage.step", "garbage.brep"):
        (tmp_path / name).write_bytes(rng.integers(0, 256, 3000, dtype=np.uint8).tobytes())
        cases[name] = "not a readable"
    (tmp_path / "model.iges").write_text("hello")
    cases["model.iges"] = "unknown file type"
    edge = cq.Edge.makeLine(cq.Vector(0, 0, 0), cq.Vector(1, 0, 0))
    write_shape(edge.wrapped, tmp_path / "edge.brep")
    cases["edge.brep"] = "no faces"
    (tmp_path / "nothing.step").write_text(
        "ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\nENDSEC;\nEND-ISO-10303-21;\n")
    cases["nothing.step"] = "no shapes"
    for name, words in cases.items():
        with pytest.raises(BRepError) as err:
            read_shape(tmp_path / name)
        assert name in str(err.value)
        if words:
            assert words in str(err.value)
    with pytest.raises(BRepError, match="unknown file type"):
        write_shape(edge.wrapped, tmp_path / "x.stl")
    assert isinstance(BRepError("x"), ValueError)


def test_kinds():
    from OCP.TopoDS import TopoDS_Compound, TopoDS_Shape

    wp = cq.Workplane().box(1, 1, 1)
    assert isinstance(to_topods(wp), TopoDS_Shape)
    assert to_topods(wp.val()).IsSame(wp.val().wrapped)
    two = cq.Workplane().pushPoints([(0, 0), (5, 0)]).box(1, 1, 1, combine=False)
    assert isinstance(to_topods(two), TopoDS_Compound)
    assert len(faces_of(to_topods(two))) == 12
    back = from_topods(to_topods(wp), wp)
    assert isinstance(back, cq.Workplane) and back.val().isValid()
    assert isinstance(from_topods(wp.val().wrapped, wp.val()), cq.Shape)
    raw = wp.val().wrapped
    assert from_topods(raw, raw) is raw
    with pytest.raises(BRepError):
        to_topods(42)
    with pytest.raises(BRepError):
        to_topods(cq.Workplane())


def test_build123d_kinds():
    bd = pytest.importorskip("build123d")
    part = bd.Box(1, 2, 3)
    shape = to_topods(part)
    assert len(faces_of(shape)) == 6
    back = from_topods(shape, part)
    assert isinstance(back, bd.Part) and back.volume == pytest.approx(6.0)
    with bd.BuildPart() as bp:
        bd.Cylinder(1, 4)
    assert len(faces_of(to_topods(bp))) == 3


def test_located_shape():
    base = cq.Workplane().cylinder(10, 3).val()
    moved = base.moved(cq.Location(cq.Vector(100, 0, 0)))
    a, b = tessellate(base), tessellate(moved)
    for fa, fb in zip(a, b, strict=True):
        assert np.allclose(fb.vertices - fa.vertices, [100, 0, 0], atol=1e-6)
        assert len(fb.loops) == len(fa.loops)
    # the same solid instanced twice: two sets of faces with their own global ids
    from pipeseam.occ.io import make_compound

    fms = tessellate(make_compound([base.wrapped, moved.wrapped]))
    assert len(fms) == 6 and all(not f.warnings for f in fms)
    assert np.allclose(fms[3].vertices - fms[0].vertices, [100, 0, 0], atol=1e-6)
    assert not set(fms[0].node_global.tolist()) & set(fms[3].node_global.tolist())
    assert [r.role for r in classify_faces(fms)].count("pipe") == 2


def _densify(path: np.ndarray, n: int = 4000) -> np.ndarray:
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, path[:, k]) for k in range(3)], axis=1)


@pytest.mark.parametrize("name, low, high", [
    ("frenet_helix_sweep", 95.0, 130.0),
    ("rmf_sweep_circle_planar_spline", 0.0, 1.0),
    ("line_arc_line_sweep", 0.0, 1.0),
    ("fused_bend", 0.0, 1.0),
])
def test_native_seam_spread(name, low, high):
    """The fixtures' native seams spiral as documented (measured in an RMF of the axis)."""
    from cad_fixtures.pipes import circumferential_angle

    fx, fms, _, _ = built(name)
    path = _densify(fx.axis_paths[0])
    spreads = []
    for fm in fms:
        for sn in fm.seam_nodes:
            th = np.unwrap(circumferential_angle(fm.vertices[sn], path))
            spreads.append(np.degrees(th.max() - th.min()))
    assert spreads and all(low <= s <= high for s in spreads), spreads


def test_fused_bend_native_seams_at_unrelated_angles():
    from cad_fixtures.pipes import circumferential_angle

    fx, fms, _, _ = built("fused_bend")
    path = _densify(fx.axis_paths[0])
    means = [float(np.angle(np.exp(1j * circumferential_angle(fm.vertices[sn], path)).mean()))
             for fm in fms for sn in fm.seam_nodes]
    assert len(means) == 3
    for i in range(3):
        for j in range(i + 1, 3):
            d = abs(np.angle(np.exp(1j * (means[i] - means[j]))))
            assert np.degrees(d) > 20.0


def test_pipe_rack_benchmark_model():
    from cad_fixtures import BENCH_FIXTURES

    fx = BENCH_FIXTURES["pipe_rack_50"]()
    fms = tessellate(fx.shape)
    roles = [r.role for r in classify_faces(fms)]
    assert roles.count("pipe") == fx.expected_pipes == 50
    assert roles.count("near_planar") == fx.expected_planar


def test_missing_ocp_is_reported(tmp_path):
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['OCP'] = None\n"
        "from pipeseam.errors import MissingDependencyError\n"
        "try:\n"
        "    import pipeseam.occ\n"
        "except MissingDependencyError as exc:\n"
        "    print('missing:', exc)\n"
    )
    import pipeseam

    root = str(__import__("pathlib").Path(pipeseam.__file__).parent.parent)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=root, timeout=60)
    assert "missing:" in out.stdout and "pipeseam[cad]" in out.stdout, out.stderr


def test_faces_meshed_in_workers_are_the_same():
    """``jobs=2`` reads the faces' triangulations in forked workers: the same meshes,
    loops and model-wide node ids as in one process (a 298-face SolidWorks model)."""
    from pathlib import Path

    from pipeseam.occ import read_shape

    path = Path(__file__).parent / "data" / "real" / "fcl_pneumatic_cyl_ptr32_25.step"
    if not path.exists():
        pytest.skip("tests/data/real/ holds no models")
    shape = read_shape(path)
    one = tessellate(shape, None, 0.3)
    two = tessellate(shape, None, 0.3, jobs=2)
    assert len(one) == len(two) == 298
    for a, b in zip(one, two, strict=True):
        assert b.face.IsSame(a.face) and b.error == a.error
        assert np.array_equal(a.node_global, b.node_global) and np.array_equal(a.faces, b.faces)
        assert [lp.edges for lp in a.loops] == [lp.edges for lp in b.loops]
    shared = np.concatenate([fm.node_global for fm in one])
    assert len(np.unique(shared)) < len(shared)  # nodes on shared edges have one id
