"""B-rep in, seams out: every fixture through ``pipeseam.add_seams`` in both modes."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("OCP")
pytest.importorskip("cadquery")

import pipeseam  # noqa: E402
from pipeseam.occ import faces_of, read_shape, write_shape  # noqa: E402
from pipeseam.occ.pipeline import add_seams_to_shape  # noqa: E402
from tests._brep_checks import (  # noqa: E402
    ALL,
    angle_spread_deg,
    assert_seams_are_output_edges,
    fixture,
    fixture_mode_cases,
    is_valid,
    same_area,
    seam_edge_count,
    seamed,
    tolerance,
)


def _cases():
    return fixture_mode_cases()


CASES = _cases()


def _pipe_entries(report):
    return [f for f in report["faces"] if f["role"] == "pipe"]


def _seamable(entry) -> bool:
    return entry["loops"] == 2


@pytest.mark.parametrize("name,mode", [pytest.param(n, m, id=f"{n}-{m}")
                                       for n in ALL for m in ("split", "seam")])
def test_output_valid_area_and_report(name, mode):
    fx, res = fixture(name), seamed(name, mode)
    assert res.valid and is_valid(res.shape)
    assert same_area(fx.shape, res.shape)
    n_in = len(faces_of(fx.shape))
    assert [f["index"] for f in res.report["faces"]] == list(range(n_in))
    assert res.report["mode"] == mode
    covered = sorted(i for f in res.report["faces"] for i in f["output_faces"])
    assert covered == list(range(len(faces_of(res.shape))))  # no face dropped or doubled
    roles = [f["role"] for f in res.report["faces"]]
    assert roles.count("pipe") == fx.expected_pipes
    assert roles.count("near_planar") >= fx.expected_planar
    for f in res.report["faces"]:
        if f["evidence"].get("surface_type") == "plane":
            assert f["role"] != "pipe"
        if f["role"] == "pipe" and not _seamable(f):  # holes: seamed, or a note says why not
            assert f["seams"] or f["note"]


@pytest.mark.parametrize("name,mode", CASES)
def test_every_pipe_face_seamed(name, mode):
    res = seamed(name, mode)
    missing = [(f["index"], f["note"]) for f in _pipe_entries(res.report)
               if _seamable(f) and not f["seams"]]
    assert not missing


@pytest.mark.parametrize("name,mode", CASES)
def test_seams_are_output_edges(name, mode):
    fx, res = fixture(name), seamed(name, mode)
    assert_seams_are_output_edges(fx.shape, res, _pipe_entries(res.report))


@pytest.mark.parametrize("name,mode", CASES)
def test_seam_angle_spread(name, mode):
    fx, res = fixture(name), seamed(name, mode)
    faces = faces_of(fx.shape)
    spreads = {}
    for f in _pipe_entries(res.report):
        for poly in f["seams"]:
            spreads[f["index"]] = angle_spread_deg(faces[f["index"]], np.array(poly),
                                                   fx.axis_paths)
    assert spreads or not any(_seamable(f) for f in _pipe_entries(res.report))
    assert max(spreads.values(), default=0.0) <= 2.0, spreads


@pytest.mark.parametrize("name,mode", [c for c in CASES if c.values[1] == "seam"])
def test_seam_mode_one_seam_edge_per_pipe_face(name, mode):
    res = seamed(name, mode)
    out = faces_of(res.shape)
    for f in _pipe_entries(res.report):
        if not f["seams"]:
            continue
        assert len(f["output_faces"]) == 1
        # one seam edge per portion (a seam crossing a hole is cut into portions)
        assert seam_edge_count(out[f["output_faces"][0]]) == len(f["seams"])


@pytest.mark.parametrize("name,mode", [("demo_assembly", "split"), ("hollow_pipe", "seam"),
                                       ("fused_bend", "split")])
def test_step_round_trip(name, mode, tmp_path):
    res = seamed(name, mode)
    path = write_shape(res.shape, tmp_path / "out.step")
    back = read_shape(path)
    assert len(faces_of(back)) == len(faces_of(res.shape))
    assert is_valid(back)


def test_box_has_no_pipe_faces():
    import cadquery as cq

    box = cq.Workplane().box(10, 20, 5).val()
    new, report = add_seams_to_shape(box.wrapped)
    assert new.IsSame(box.wrapped)
    assert report["valid"] and "no pipe faces" in report["note"]
    assert all(f["role"] != "pipe" and not f["seams"] for f in report["faces"])
    assert len(report["faces"]) == 6


def test_api_returns_the_input_kind():
    import build123d as bd
    import cadquery as cq

    import pipeseam.build123d
    import pipeseam.cadquery  # noqa: F401

    wp = cq.Workplane().circle(3).extrude(12)
    out = wp.pipeSeams(mode="split")
    assert isinstance(out, cq.Workplane) and out.val().isValid()
    assert out.pipeseam_report["faces"][0]["seams"]
    res = pipeseam.add_seams(wp.val(), mode="seam")
    assert isinstance(res.shape, cq.Shape) and res.shape.isValid()
    assert res.report == res.report and res.seamed_faces()
    part = pipeseam.build123d.add_seams(bd.Cylinder(3, 10))
    assert isinstance(part, bd.Part) and part.is_valid
    res = pipeseam.add_seams(fixture("hollow_pipe").shape)
    from OCP.TopoDS import TopoDS_Shape

    assert isinstance(res.shape, TopoDS_Shape)


def test_unsolvable_face_is_kept_and_others_seamed(monkeypatch):
    """A face whose seam fails is kept unchanged with the reason; the others are seamed."""
    from pipeseam.errors import SeamError
    from pipeseam.occ import pipeline

    real = pipeline._solve_face
    calls = []

    def flaky(fm, role, method, next_id, seed=None, *args, **kw):
        calls.append(fm.index)
        if len(calls) == 1:
            raise SeamError("no path between the loops (test)")
        return real(fm, role, method, next_id, seed, *args, **kw)

    monkeypatch.setattr(pipeline, "_solve_face", flaky)
    new, report = pipeline.add_seams_to_shape(fixture("hollow_pipe").shape)
    first, second = (report["faces"][i] for i in calls[:2])
    assert "no path between the loops" in first["note"] and not first["seams"]
    assert second["seams"] and report["valid"] and is_valid(new)


def test_bad_options():
    from pipeseam.occ import BRepError

    shape = fixture("hollow_pipe").shape
    with pytest.raises(BRepError):
        pipeseam.add_seams(shape, mode="zigzag")
    with pytest.raises(BRepError):
        pipeseam.add_seams(shape, method="nope")
    with pytest.raises(BRepError):
        pipeseam.add_seams(object())


def test_refined_meshes_are_solver_quality():
    res = seamed("demo_assembly", "split")
    for f in _pipe_entries(res.report):
        if _seamable(f):
            mesh = f["evidence"]["mesh"]
            assert mesh["refined"] and mesh["min_angle_deg"] > 15.0


def test_faces_option_selects_faces():
    name = "hollow_pipe"
    pipes = [f["index"] for f in seamed(name, "split").report["faces"] if f["role"] == "pipe"]
    new, report = add_seams_to_shape(fixture(name).shape, faces=[pipes[0]])
    by = {f["index"]: f for f in report["faces"]}
    assert by[pipes[0]]["seams"] and not by[pipes[1]]["seams"]
    assert "not selected" in by[pipes[1]]["note"] and is_valid(new)


def test_core_imports_without_occ_and_front_ends_name_the_extra():
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import pipeseam\n"
        "assert 'OCP' not in sys.modules, 'the core imported OCP'\n"
        "sys.modules['cadquery'] = None\n"
        "sys.modules['build123d'] = None\n"
        "from pipeseam.errors import MissingDependencyError\n"
        "for mod in ('pipeseam.cadquery', 'pipeseam.build123d'):\n"
        "    try:\n"
        "        __import__(mod)\n"
        "    except MissingDependencyError as exc:\n"
        "        assert \"pipeseam[cad]\" in str(exc), exc\n"
        "    else:\n"
        "        raise AssertionError(mod + ' imported without its dependency')\n"
        "assert callable(pipeseam.add_seams)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize("name,mode", [("line_arc_line_sweep", "split"),
                                       ("line_arc_line_sweep", "seam"),
                                       ("fused_bend", "split")])
def test_connected_seams_meet_on_shared_loops(name, mode):
    """Straight - elbow - straight: the seams meet at one point on each of the 2 shared loops."""
    from scipy.spatial import cKDTree

    res = seamed(name, mode)
    ends = np.array([p for f in _pipe_entries(res.report) for poly in f["seams"]
                     for p in (poly[0], poly[-1])])
    assert len(ends) == 6
    d, _ = cKDTree(ends).query(ends, k=2)
    assert int((d[:, 1] <= 1e-6 * tolerance(fixture(name).shape)).sum()) == 4  # exactly


def test_failed_write_back_is_retried_from_another_start(monkeypatch):
    from pipeseam.occ import writeback

    real = writeback.write_seams
    calls = []

    def first_fails(shape, seams, **kw):
        calls.append(sorted(seams))
        wr = real(shape, seams, **kw)
        if len(calls) == 1:
            victim = next(f for f in wr.faces if f.index in seams)
            victim.ok, victim.note = False, "seam fit failed (test)"
        return wr

    monkeypatch.setattr(writeback, "write_seams", first_fails)
    new, report = add_seams_to_shape(fixture("hollow_pipe").shape)
    # the first write, the retried face on its own, then all faces again
    assert len(calls) == 3 and is_valid(new)
    retried = [f for f in report["faces"] if "retry" in f["evidence"].get("mesh", {})]
    assert len(retried) == 1 and retried[0]["seams"]
    assert calls[1] == [retried[0]["index"]] and calls[2] == calls[0]
    assert "seam fit failed (test)" in retried[0]["evidence"]["mesh"]["retry"]


def test_input_returned_when_nothing_is_written_maps_every_face_to_itself(monkeypatch):
    """Split halves merged for solving, then nothing written: the input comes back and
    each input face is its own output face (merged or not)."""
    from cad_fixtures import foreign
    from pipeseam.occ import writeback

    real = writeback.write_seams

    def nothing_writes(shape, seams, **kw):
        wr = real(shape, {}, **kw)
        for f in wr.faces:
            if f.index in seams:
                f.ok, f.note = False, "write-back failed (test)"
        return wr

    monkeypatch.setattr(writeback, "write_seams", nothing_writes)
    vx = foreign.foreign_fixture("hollow_pipe", "split", seed=0)
    new, report = add_seams_to_shape(vx.shape)
    n = len(faces_of(vx.shape))
    assert new.IsSame(vx.shape) and len(faces_of(new)) == n
    assert any(len(f.get("region_faces", [])) > 1 for f in report["faces"])  # merged halves
    assert [f["output_faces"] for f in report["faces"]] == [[i] for i in range(n)]


def test_parts_far_apart_keep_tolerances_of_their_own_size():
    """Two U-pipes (radius 2, about 50 long) 4000 apart: a model-size tolerance (about 4)
    would exceed the pipe radius; the default is 1e-3 of the largest part."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from OCP.gp import gp_Trsf, gp_Vec
    from OCP.TopoDS import TopoDS_Compound

    from cad_fixtures import pipes
    from pipeseam.occ import default_tolerance
    from pipeseam.occ.tessellate import model_size, part_size

    base = pipes.pipe_rack(1).shape
    comp = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(comp)
    for k in range(2):
        t = gp_Trsf()
        t.SetTranslation(gp_Vec(4000.0 * k, 0.0, 0.0))
        builder.Add(comp, BRepBuilderAPI_Transform(base, t, True).Shape())
    assert model_size(comp) > 4000 and part_size(comp) == pytest.approx(model_size(base))
    assert default_tolerance(comp) == pytest.approx(1e-3 * model_size(base))
    new, report = add_seams_to_shape(comp)
    pipes_ = [f for f in report["faces"] if f["role"] == "pipe"]
    assert len(pipes_) == 10 and all(f["seams"] for f in pipes_)
    assert report["valid"] and is_valid(new) and same_area(comp, new)
