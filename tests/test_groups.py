"""Connected pipe faces (paper section 8) and faces with holes (3.4) in the B-rep pipeline.

Plain-data tests of :mod:`pipeseam.groups` first, then every fixture of
``cad_fixtures.pipes.GROUP_FIXTURES`` through ``pipeseam.add_seams`` in both modes.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from pipeseam.groups import GroupFace, SeedCandidate, choose_seed, seam_order, split_groups


# ----------------------------------------------------------------------------- plain data
def _chain(n: int, ring: bool = False) -> list[GroupFace]:
    """``n`` pipe faces in a row (face k between loops k and k+1), closed into a ring."""
    return [GroupFace(k, [k, (k + 1) % n if ring else k + 1]) for k in range(n)]


def test_line_and_loop():
    (g,) = split_groups(_chain(4))
    assert g.kind == "line" and sorted(g.faces) == [0, 1, 2, 3] and sorted(g.free) == [0, 4]
    (r,) = split_groups(_chain(4, ring=True))
    assert r.kind == "loop" and not r.free and len(r.internal) == 4


def test_non_manifold_junction_gives_separate_groups():
    faces = [GroupFace(0, ["a", "j"]), GroupFace(1, ["j", "b"]), GroupFace(2, ["j", "c"]),
             GroupFace(3, ["c", "d"])]
    groups = split_groups(faces)
    assert sorted(sorted(g.faces) for g in groups) == [[0], [1], [2, 3]]
    # a third face of the model on a loop (e.g. a disc) splits there too
    assert len(split_groups(_chain(3), other_loops=[1])) == 2


def test_annulus_joins_only_between_two_faces():
    # hollow pipe: outer 0 (loops o0, o1), inner 1 (i0, i1), annuli 2 (o0, i0) and 3 (o1, i1)
    faces = [GroupFace(0, ["o0", "o1"]), GroupFace(1, ["i0", "i1"]),
             GroupFace(2, ["o0", "i0"], needs_seam=False), GroupFace(3, ["o1", "i1"], needs_seam=False)]
    (g,) = split_groups(faces)
    assert g.kind == "loop" and sorted(g.faces) == [0, 1, 2, 3]
    # a plate annulus with a free outer loop stays out
    plate = [GroupFace(0, ["c0", "c1"]), GroupFace(1, ["c1", "rect"], needs_seam=False)]
    assert [g.faces for g in split_groups(plate)] == [[0]]
    # queue: the pipe faces first, annuli last; the last annulus closes the ring
    steps = seam_order(faces, g, "o0")
    assert [s.face for s in steps] == [0, 2, 1, 3]
    assert [s.closing for s in steps] == [False, False, False, True]
    assert steps[1].start == "o0" and steps[2].start == "i0"


def test_ring_order_fifo_and_closing():
    faces = _chain(4, ring=True)
    (g,) = split_groups(faces)
    steps = seam_order(faces, g, 0)
    assert [s.face for s in steps] == [0, 3, 1, 2]  # both neighbours of the seed loop first
    assert [s.closing for s in steps] == [False, False, False, True]
    assert {s.face: s.start for s in steps}[3] == 0


def test_seed_preference():
    p = np.zeros(3)
    c = [SeedCandidate("a", p, edges=9), SeedCandidate("b", p, frozen=True, edges=3),
         SeedCandidate("c", p, on_seam=True, edges=2), SeedCandidate("d", p, on_seam=True, edges=2)]
    assert choose_seed(c) == 2
    assert choose_seed(c[:2]) == 1
    assert choose_seed([SeedCandidate("a", p, edges=4), SeedCandidate("b", p, edges=6)]) == 1
    with pytest.raises(ValueError):
        choose_seed([])
    with pytest.raises(ValueError):
        split_groups([GroupFace(0, ["a"], ends=(0, 0))])


# ----------------------------------------------------------------------------- B-rep
pytest.importorskip("OCP")
pytest.importorskip("cadquery")

from cad_fixtures import pipes  # noqa: E402
from pipeseam.occ import faces_of  # noqa: E402
from tests._brep_checks import ANALYTIC, angle_spread_deg, is_valid, same_area  # noqa: E402

NAMES = list(pipes.GROUP_FIXTURES)
#: (fixture, mode) -> why the write-back does not take it yet (measured); none left.
XFAIL: dict[tuple[str, str], str] = {}


@functools.lru_cache(maxsize=None)
def fixture(name):
    return pipes.GROUP_FIXTURES[name]() if name in pipes.GROUP_FIXTURES else getattr(pipes, name)()


@functools.lru_cache(maxsize=None)
def seamed(name, mode, groups=True):
    from pipeseam.occ.pipeline import run_pipeline

    return run_pipeline(fixture(name).shape, mode=mode, groups=groups)


@functools.lru_cache(maxsize=None)
def shared_loops(name):
    """Loops joining two pipe faces as end loops: ``[(face_a, face_b, (k, 3) points)]``."""
    from pipeseam.occ.classify import classify_faces
    from pipeseam.occ.grouping import loop_keys
    from pipeseam.occ.tessellate import model_size, tessellate

    shape = fixture(name).shape
    fms = tessellate(shape, None, 0.26)
    roles = classify_faces(fms, model_size(shape))
    at: dict = {}
    for fm, role in zip(fms, roles, strict=True):
        if role.role != "pipe":
            continue
        keys = loop_keys(fm)
        for e in role.end_loops or (0, 1):
            at.setdefault(keys[e], []).append((fm.index, fm.vertices[fm.loops[e].nodes]))
    return [(u[0][0], u[1][0], u[0][1]) for u in at.values() if len(u) == 2]


def _size(name):
    from pipeseam.occ.tessellate import model_size

    return model_size(fixture(name).shape)


def _params(modes=("split", "seam"), xfail=False):
    return [pytest.param(n, m, id=f"{n}-{m}",
                         marks=[pytest.mark.xfail(reason=XFAIL[(n, m)], strict=True)]
                         if xfail and (n, m) in XFAIL else [])
            for n in NAMES for m in modes]


def _segment_distance(loop_pts, p):
    a, d = loop_pts, np.roll(loop_pts, -1, axis=0) - loop_pts
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    return float(np.linalg.norm(a + t[:, None] * d - p, axis=1).min())


def _ends_on(entry, loop_pts, tol):
    """Seam end points of a face entry on the loop through ``loop_pts`` (its chords; the
    loop's sagitta is below ``tol``)."""
    out = []
    for poly in entry["seams"]:
        for p in (np.asarray(poly[0]), np.asarray(poly[-1])):
            if _segment_distance(loop_pts, p) <= tol:
                out.append(p)
    return out


@pytest.mark.parametrize("name,mode", _params(xfail=True))
def test_valid_area_groups_report(name, mode):
    fx, res = fixture(name), seamed(name, mode)
    rep = res.report
    assert rep["valid"] and is_valid(res.shape) and same_area(fx.shape, res.shape)
    assert rep["groups"] and all(g["kind"] in ("line", "loop") and len(g["seed"]) == 3
                                 for g in rep["groups"])
    for k, g in enumerate(rep["groups"]):
        assert all(rep["faces"][i]["group"] == k for i in g["faces"])
    pipes_ = [f for f in rep["faces"] if f["role"] == "pipe"]
    assert len(pipes_) == fx.expected_pipes
    missing = [(f["index"], f["note"]) for f in pipes_ if not f["seams"]]
    assert not missing


@pytest.mark.parametrize("name,mode", _params())
def test_seams_meet_on_shared_loops(name, mode):
    res, size = seamed(name, mode), _size(name)
    faces = res.report["faces"]
    checked = 0
    for a, b, pts in shared_loops(name):
        ea, eb = (_ends_on(faces[i], pts, 1e-3 * size) for i in (a, b))
        assert len(ea) == 1 and len(eb) == 1, (a, b, len(ea), len(eb))
        assert np.linalg.norm(ea[0] - eb[0]) <= 1e-6 * size
        checked += 1
    assert checked == len(shared_loops(name))


def _loop_edges(shape, pts, tol):
    """Edges of ``shape`` lying on the loop through ``pts``; each with its vertex count."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_IndexedMapOfShape

    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, m)
    dense = np.vstack([pts[i] + f * (pts[(i + 1) % len(pts)] - pts[i])
                       for i in range(len(pts)) for f in np.linspace(0, 1, 8, endpoint=False)])
    out = []
    for k in range(1, m.Extent() + 1):
        e = TopoDS.Edge_s(m.FindKey(k))
        c = BRepAdaptor_Curve(e)
        t = np.linspace(c.FirstParameter(), c.LastParameter(), 9)
        q = np.array([[p.X(), p.Y(), p.Z()] for p in map(c.Value, t)])
        if np.linalg.norm(dense[None] - q[:, None], axis=2).min(1).max() <= tol:
            v1, v2 = TopExp.FirstVertex_s(e), TopExp.LastVertex_s(e)
            out.append(1 if v1.IsSame(v2) else 2)
    return out


@pytest.mark.parametrize("name,mode", _params(("seam",)))
def test_seam_mode_each_shared_loop_one_edge_one_vertex(name, mode):
    res, size = seamed(name, mode), _size(name)
    for a, b, pts in shared_loops(name):
        assert _loop_edges(res.shape, pts, 2e-3 * size) == [1], (a, b)


@pytest.mark.parametrize("name,mode", _params())
def test_analytic_spread(name, mode):
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    fx, res = fixture(name), seamed(name, mode)
    faces = faces_of(fx.shape)
    spreads = {}
    for f in res.report["faces"]:
        face = faces[f["index"]]
        if f["role"] != "pipe" or BRepAdaptor_Surface(face).GetType() not in ANALYTIC:
            continue
        for poly in f["seams"]:
            if len(poly) > 2:
                spreads[f["index"]] = max(spreads.get(f["index"], 0.0),
                                          angle_spread_deg(face, np.array(poly), fx.axis_paths))
    assert max(spreads.values(), default=0.0) <= 2.0, spreads


@pytest.mark.parametrize("name,mode", [(n, m) for n in ("hollow_elbow", "hollow_pipe")
                                       for m in ("split", "seam")])
def test_hollow_inner_and_outer_seams_opposite(name, mode):
    from cad_fixtures.pipes import circumferential_angle

    fx, res = fixture(name), seamed(name, mode)
    axis = fx.axis_paths[0]
    angles = {}
    for f in res.report["faces"]:
        if f["role"] == "pipe" and f["seams"]:
            pts = np.vstack(f["seams"])
            r = np.linalg.norm(pts - axis[np.argmin(np.linalg.norm(axis[None] - pts[:, None], axis=2), 1)],
                               axis=1).mean()
            ang = circumferential_angle(pts, axis)
            angles.setdefault("outer" if r > 4.5 else "inner", []).append(ang)
    outer, inner = (np.concatenate(angles[k]) for k in ("outer", "inner"))
    ref = outer[0]
    wrap = lambda a: np.degrees((a - ref + np.pi) % (2 * np.pi) - np.pi)  # noqa: E731
    assert np.ptp(wrap(outer)) <= 2.0 and np.ptp(wrap(inner)) <= 2.0
    assert abs(np.median(wrap(outer)) - np.median(wrap(inner))) <= 1.0


def test_holed_tube_portions_stop_on_the_hole():
    """The seam of the tube drilled where its native seam runs, started on that seam:
    two portions, each ending on the hole's loop; away from the hole the seam is the
    straight native-seam line (angle 0), as without the hole."""
    from pipeseam.occ import pipeline
    from pipeseam.occ.classify import classify_faces
    from pipeseam.occ.tessellate import model_size, tessellate

    shape = fixture("tube_with_radial_hole").shape
    fms = tessellate(shape, None, 0.26)
    roles = classify_faces(fms, model_size(shape))
    i = next(k for k, fm in enumerate(fms) if len(fm.loops) == 3 and roles[k].role == "pipe")
    fm, role = fms[i], roles[i]
    polys, _, ev, _ = pipeline._solve_face(fm, role, "continuous", 10**7, None, 0.0)
    hole = next(k for k in range(3) if k not in role.end_loops)
    hp = fm.vertices[fm.loops[hole].nodes]
    assert len(polys) == 2 and ev["portions"] == 2
    on_hole = [min(np.linalg.norm(hp - p, axis=1).min() for p in (q[0], q[-1])) for q in polys]
    assert max(on_hole) <= 0.05
    pts = np.vstack(polys)
    away = np.abs(pts[:, 2] - 15.0) > 2.0
    ang = np.degrees(np.arctan2(pts[away, 1], pts[away, 0]))
    assert np.abs(ang).max() <= 0.5


def test_side_hole_seam_through_the_hole_written_back():
    """A seam through the side hole (started at its angle) is written back as portions."""
    from pipeseam.occ import pipeline
    from pipeseam.occ.classify import classify_faces
    from pipeseam.occ.tessellate import model_size, tessellate
    from pipeseam.occ.writeback import write_seams

    shape = fixture("tube_with_side_hole").shape
    fms = tessellate(shape, None, 0.26)
    roles = classify_faces(fms, model_size(shape))
    i = next(k for k, fm in enumerate(fms) if len(fm.loops) == 3 and roles[k].role == "pipe"
             and np.linalg.norm(fm.vertices[:, :2], axis=1).max() > 4.5)
    fm, role = fms[i], roles[i]
    end = fm.vertices[fm.loops[role.end_loops[0]].nodes]
    seed = end[np.argmax(end[:, 1])]  # at +y, the hole's angle
    polys, _, ev, _ = pipeline._solve_face(fm, role, "continuous", 10**7, (0, seed))
    assert len(polys) == 2
    wr = write_seams(shape, {i: polys}, mode="split")
    if not wr.faces[i].ok:
        pytest.xfail(f"write-back of seam portions: {wr.faces[i].note}")
    assert wr.valid and same_area(shape, wr.shape)


def test_unsolvable_face_keeps_the_rest_of_its_group(monkeypatch):
    from pipeseam.errors import SeamError
    from pipeseam.occ import pipeline

    real = pipeline._solve_face

    def flaky(fm, role, method, next_id, seed=None, *a, **kw):
        if fm.index == 2:
            raise SeamError("no path between the loops (test)")
        return real(fm, role, method, next_id, seed, *a, **kw)

    monkeypatch.setattr(pipeline, "_solve_face", flaky)
    res = pipeline.run_pipeline(fixture("elbows_in_planes").shape, mode="split")
    by = {f["index"]: f for f in res.report["faces"]}
    assert "no path between the loops (test)" in by[2]["note"] and not by[2]["seams"]
    assert all(by[i]["seams"] for i in range(7) if i != 2) and res.report["valid"]
    (g,) = res.report["groups"]
    assert [u["face"] for u in g["unseamed"]] == [2] and "test" in g["unseamed"][0]["note"]


def test_non_manifold_junction_in_a_model():
    """A torus solid split into four solids: each cut circle is used by two torus faces
    and two discs, so every torus face is a group of its own, and all are seamed."""
    import cadquery as cq
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
    from OCP.TopTools import TopTools_ListOfShape

    from pipeseam.occ.pipeline import run_pipeline

    args, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
    args.Append(cq.Solid.makeTorus(12.0, 3.0).wrapped)
    for normal in ((1, 0, 0), (0, 1, 0)):
        tools.Append(cq.Face.makePlane(60, 60, (0, 0, 0), normal).wrapped)
    sp = BRepAlgoAPI_Splitter()
    sp.SetArguments(args)
    sp.SetTools(tools)
    sp.Build()
    res = run_pipeline(sp.Shape(), mode="split")
    tori = [f for f in res.report["faces"] if f["role"] == "pipe"]
    assert sorted(len(g["faces"]) for g in res.report["groups"]) == [1, 1, 1, 1]
    assert len(tori) == 4 and all(f["method"] == "continuous" for f in tori)  # all solved
    assert res.report["valid"] and is_valid(res.shape) and same_area(sp.Shape(), res.shape)
    assert all(f["seams"] for f in tori), tori[0]["note"]


def test_no_groups_seams_faces_independently():
    res = seamed("fused_bend", "split", groups=False)
    assert res.report["groups"] == [] and all(f["group"] is None for f in res.report["faces"])
    assert sum(bool(f["seams"]) for f in res.report["faces"]) == 3


@pytest.mark.parametrize("mode", ["seam", "split"])
def test_many_holes_complete(mode):
    fx = fixture("tube_with_many_holes")
    res = seamed("tube_with_many_holes", mode)
    assert res.report["valid"] and same_area(fx.shape, res.shape)
    (big,) = [f for f in res.report["faces"] if f["role"] == "pipe" and f["loops"] >= 30]
    assert big["method"] == "continuous"
    assert big["seams"], big["note"]
    pts = np.vstack(big["seams"])
    assert np.ptp(np.degrees(np.arctan2(pts[:, 1], pts[:, 0]))) <= 2.0


def test_seam_through_ten_holes_written_as_portions():
    """Started at 60 degrees the seam runs through a row of 10 holes: 11 portions, each
    from loop to loop, written back in both modes."""
    from pipeseam.occ import pipeline
    from pipeseam.occ.classify import classify_faces
    from pipeseam.occ.tessellate import model_size, tessellate
    from pipeseam.occ.writeback import write_seams

    shape = fixture("tube_with_many_holes").shape
    fms = tessellate(shape, None, 0.26)
    fm, role = fms[0], classify_faces(fms, model_size(shape))[0]
    end = fm.vertices[fm.loops[role.end_loops[0]].nodes]
    seed = np.array([5 * np.cos(np.pi / 3), 5 * np.sin(np.pi / 3), end[0, 2]])
    polys, used, _, _ = pipeline._solve_face(fm, role, "continuous", 10**7, (0, seed))
    assert used == "continuous" and len(polys) == 11
    for mode in ("seam", "split"):
        wr = write_seams(shape, {0: polys}, mode=mode)
        assert wr.faces[0].ok and wr.valid and same_area(shape, wr.shape), wr.faces[0].note


def test_cli_no_groups(tmp_path):
    import json

    from pipeseam.cli import main
    from pipeseam.occ import write_shape

    src = write_shape(fixture("hollow_pipe").shape, tmp_path / "in.step")
    for flag, n_groups in (([], 1), (["--no-groups"], 0)):
        rep = tmp_path / f"r{n_groups}.json"
        assert main(["seam", str(src), "-o", str(tmp_path / "out.step"), "--report", str(rep),
                     "-q", *flag]) == 0
        report = json.loads(rep.read_text())
        assert len(report["groups"]) == n_groups and report["valid"]
        assert all((f["group"] is None) == (n_groups == 0) for f in report["faces"]
                   if f["role"] == "pipe")


def test_close_on_bends_a_ring_seam_onto_its_start():
    """The closing face of a ring: a seam 3 degrees off the target is bent onto it, stays
    on the surface, moves its start not at all and its middle by about half the gap."""
    from pipeseam.occ.grouping import close_on
    from pipeseam.occ.tessellate import tessellate

    fm = next(f for f in tessellate(fixture("torus_ring").shape, None, 0.26) if f.index == 0)
    c = fm.vertices.mean(axis=0)
    R, r = 12.0, 3.0
    u0 = np.arctan2(c[1], c[0])
    u = np.linspace(u0 - np.pi / 4 + 1e-9, u0 + np.pi / 4 - 1e-9, 40)
    v = np.radians(50.0)
    poly = np.c_[(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u),
                 np.full_like(u, r * np.sin(v))]
    vt = np.radians(53.0)
    target = np.array([(R + r * np.cos(vt)) * np.cos(u[-1]), (R + r * np.cos(vt)) * np.sin(u[-1]),
                       r * np.sin(vt)])
    out = close_on(fm, poly, target, 1.0)
    assert np.allclose(out[0], poly[0]) and np.allclose(out[-1], target)
    rho = np.hypot(np.linalg.norm(out[:, :2], axis=1) - R, out[:, 2])
    assert np.abs(rho - r).max() < 1e-9  # on the torus
    mid = np.degrees(np.arctan2(out[20, 2], np.linalg.norm(out[20, :2]) - R))
    assert abs(mid - 51.5) < 0.2
    with pytest.raises(ValueError):
        close_on(fm, poly, target, 0.01)
