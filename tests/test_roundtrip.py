"""Files that re-read as written: ``pipeseam.occ.roundtrip.write_checked`` and the CLI's report.

Every check of a written file is made again here, independently of the module: the
file is read back with ``read_shape`` and checked with ``BRepCheck_Analyzer`` (the
whole shape and face by face) and ``pipeline._same_area``.  What healing did is
measured from the plain write, never assumed.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import pytest

pytest.importorskip("OCP")

from OCP.BRepCheck import BRepCheck_Analyzer  # noqa: E402

from pipeseam.occ import BRepError, faces_of, read_shape, write_shape  # noqa: E402
from pipeseam.occ.pipeline import _same_area  # noqa: E402
from pipeseam.occ.roundtrip import AREA_REL, RoundTrip, check_file, write_checked  # noqa: E402

REAL = Path(__file__).resolve().parent / "data" / "real"
REAL_FILES = sorted(p.name for p in REAL.glob("*.step"))
needs_real = pytest.mark.skipif(not REAL_FILES, reason="tests/data/real/ holds no models")


def _reread(path: Path):
    """``(shape, valid, invalid face indices)`` of a file, checked independently."""
    back = read_shape(path)
    valid = bool(BRepCheck_Analyzer(back).IsValid())
    bad = [i for i, f in enumerate(faces_of(back)) if not BRepCheck_Analyzer(f).IsValid()]
    return back, valid, bad


def _attempt_ok(a: dict, faces: int) -> bool:
    return (a["valid"] and a["faces_read"] == faces and not a["error"]
            and abs(a["area_change"]) <= AREA_REL and not a["changed_faces"])


def _check_measured(rt: RoundTrip, shape, path: Path, tmp_path: Path) -> None:
    """The result agrees with an independent re-read; its heals were measured."""
    back, valid, bad = _reread(path)
    assert rt.path == str(path)
    assert rt.valid == valid
    assert rt.faces_written == len(faces_of(shape))
    assert rt.faces_read == len(faces_of(back))
    if rt.ok:
        assert valid and rt.faces_read == rt.faces_written
        assert abs(rt.area_change) <= AREA_REL
        assert _same_area(shape, back, AREA_REL)[0]
    else:  # OCCT cannot: the result says so, face by face
        assert rt.note
        assert (not rt.valid or rt.faces_read != rt.faces_written or not rt.same_area
                or rt.changed_faces)
        if not valid:
            assert set(bad) <= set(rt.invalid_faces)
            for i in rt.invalid_faces:
                assert f" {i} (" in rt.note
    # the plain write is the first attempt: an independent plain write re-reads the same
    plain = rt.attempts[0]
    assert plain["healed"] == []
    plain_path = write_shape(shape, tmp_path / f"plain{path.suffix}")
    _, plain_valid, plain_bad = _reread(plain_path)
    assert plain["valid"] == plain_valid and set(plain_bad) <= set(plain["invalid_faces"])
    if rt.healed:  # a heal is kept only when the plain file was not right, and it is better
        assert not _attempt_ok(plain, rt.faces_written) or plain["area_changes"] > 0
        kept = next(a for a in rt.attempts if a["healed"] == rt.healed)
        assert kept["valid"] == rt.valid and kept["faces_read"] == rt.faces_read
        assert (_attempt_ok(kept, rt.faces_written) >= _attempt_ok(plain, rt.faces_written))
    else:
        assert rt.attempts[0]["valid"] == rt.valid


@needs_real
@pytest.mark.parametrize("name", REAL_FILES)
def test_real_model_re_reads_as_written(name, tmp_path):
    shape = read_shape(REAL / name)
    out = tmp_path / "out.step"
    rt = write_checked(shape, out)
    _check_measured(rt, shape, out, tmp_path)
    # every model here re-reads right after healing (measured; see the cases below)
    assert rt.ok, rt.note
    assert rt.valid_in
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.step", "plain.step"]


@needs_real
def test_dn15_plain_step_write_re_reads_invalid_and_is_healed(tmp_path):
    """OCCT's STEP writer splits the vertex where the hole touches the seam (face 2)."""
    shape = read_shape(REAL / "fcl_dn15_fig130.step")
    write_shape(shape, tmp_path / "plain.step")
    _, valid, bad = _reread(tmp_path / "plain.step")
    if valid:
        pytest.skip("this OCCT writes and re-reads fcl_dn15_fig130.step valid")
    assert bad == [2]
    rt = write_checked(shape, tmp_path / "out.step")
    assert rt.attempts[0]["valid"] is False and rt.attempts[0]["invalid_faces"] == [2]
    assert rt.ok and rt.healed == ["merge-shared-vertex-wires (faces [2])"]
    back, valid, bad = _reread(tmp_path / "out.step")
    assert valid and not bad and len(faces_of(back)) == 10
    assert _same_area(shape, back, AREA_REL)[0]


@needs_real
def test_exhaust_plain_step_write_changes_the_area_and_is_healed(tmp_path):
    """Large edge tolerances: with the default writer precision the reader moves faces."""
    shape = read_shape(REAL / "occt_ec_exhaust.step")
    rt = write_checked(shape, tmp_path / "out.step")
    plain = rt.attempts[0]
    if _attempt_ok(plain, rt.faces_written) and not plain["area_changes"]:
        pytest.skip("this OCCT writes and re-reads occt_ec_exhaust.step unchanged")
    assert plain["valid"] and abs(plain["area_change"]) > AREA_REL
    assert rt.ok and rt.healed and abs(rt.area_change) < abs(plain["area_change"])
    back, valid, _ = _reread(tmp_path / "out.step")
    assert valid and _same_area(shape, back, AREA_REL)[0]


@needs_real
@pytest.mark.parametrize("name, changed", [("occt_ec_exhaust", True), ("fcl_dn15_fig130", False)])
def test_worker_measured_round_trip_is_the_same(name, changed, tmp_path, monkeypatch):
    """``jobs=2`` measures the shape in memory and the re-read faces in forked workers:
    the same heals, faces changed and areas as in one process."""
    from pipeseam.occ import _pool

    monkeypatch.setattr(_pool, "FORK_MIN_FACES", 1)  # workers for small models too
    shape = read_shape(REAL / f"{name}.step")
    one = write_checked(shape, tmp_path / "one.step")
    two = write_checked(shape, tmp_path / "two.step", jobs=2)
    assert two.attempts == one.attempts and two.area_changes == one.area_changes
    assert (two.ok, two.valid, two.area_in, two.area_read) == (one.ok, one.valid, one.area_in,
                                                                one.area_read)
    # exhaust: faces measured one by one (changed within tolerance); dn15: healed
    assert (one.attempts[0]["area_changes"] > 0) == changed and len(one.attempts) == 2


@needs_real
def test_real_model_brep_round_trip_is_exact(tmp_path):
    shape = read_shape(REAL / "fcl_dn15_fig130.step")
    rt = write_checked(shape, tmp_path / "out.brep")
    assert rt.ok and rt.healed == [] and len(rt.attempts) == 1
    assert rt.area_change == 0.0 and rt.area_changes == []
    _check_measured(rt, shape, tmp_path / "out.brep", tmp_path)


# ------------------------------------------------------------------ a generated model


def _tee():
    """Two cylinders of one radius at right angles: the hole in the run touches its seam."""
    cq = pytest.importorskip("cadquery")
    run = cq.Solid.makeCylinder(13.5, 54, cq.Vector(0, 0, -27), cq.Vector(0, 0, 1))
    branch = cq.Solid.makeCylinder(13.5, 30, cq.Vector(0, 0, 0), cq.Vector(0, 1, 0))
    return run.fuse(branch).clean().wrapped


def test_tee_hole_on_the_seam_is_healed(tmp_path):
    tee = _tee()
    write_shape(tee, tmp_path / "plain.step")
    _, valid, bad = _reread(tmp_path / "plain.step")
    rt = write_checked(tee, tmp_path / "tee.step")
    _check_measured(rt, tee, tmp_path / "tee.step", tmp_path)
    assert rt.ok, rt.note
    if valid:
        pytest.skip("this OCCT writes and re-reads the tee valid")
    assert bad == [0] and rt.attempts[0]["invalid_faces"] == [0]
    assert rt.healed == ["merge-shared-vertex-wires (faces [0])"]
    assert "healed" in rt.note


def test_unhealed_invalid_file_is_reported_face_by_face(tmp_path):
    tee = _tee()
    rt = write_checked(tee, tmp_path / "tee.step", heal=False)
    _, valid, bad = _reread(tmp_path / "tee.step")
    if valid:
        pytest.skip("this OCCT writes and re-reads the tee valid")
    assert not rt.ok and not rt.valid and rt.valid_in
    assert rt.invalid_faces == bad == [0]
    assert rt.face_checks == {0: ["IntersectingWires"]}
    assert "faces 0 (IntersectingWires)" in rt.note
    d = rt.to_dict()
    assert d["ok"] is False and d["face_checks"] == {"0": ["IntersectingWires"]}
    json.dumps(d)  # JSON-ready
    # check_file on the same file says the same
    again = check_file(tmp_path / "tee.step", tee)
    assert again.invalid_faces == [0] and not again.ok


def test_write_is_atomic_and_keeps_the_mode(tmp_path):
    tee = _tee()
    out = tmp_path / "tee.step"
    out.write_text("old")
    os.chmod(out, 0o640)
    rt = write_checked(tee, out)
    assert rt.ok
    assert stat.S_IMODE(out.stat().st_mode) == 0o640
    assert [p.name for p in tmp_path.iterdir()] == ["tee.step"]  # no temporary files left
    new = tmp_path / "new.brep"
    write_checked(tee, new)
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(new.stat().st_mode) == 0o666 & ~umask


def test_errors_name_the_file(tmp_path):
    tee = _tee()
    with pytest.raises(BRepError, match="nowhere"):
        write_checked(tee, tmp_path / "nowhere" / "x.step")
    with pytest.raises(BRepError, match=r"x\.iges"):
        write_checked(tee, tmp_path / "x.iges")
    with pytest.raises(BRepError, match="missing.step"):
        check_file(tmp_path / "missing.step", tee)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ the CLI


def _cli(tmp_path, src: Path, *extra: str) -> tuple[dict, Path]:
    from pipeseam.cli import main

    out, rep = tmp_path / "out.step", tmp_path / "report.json"
    assert main(["seam", str(src), "-o", str(out), "--report", str(rep), *extra]) == 0
    return json.loads(rep.read_text()), out


def test_cli_reports_the_round_trip_of_a_fixture(tmp_path, capsys):
    pytest.importorskip("cadquery")
    from tests._brep_checks import fixture

    src = write_shape(fixture("hollow_pipe").shape, tmp_path / "hollow_pipe.step")
    report, out = _cli(tmp_path, src, "--quiet")
    assert capsys.readouterr().err == ""  # re-reads right: no warning
    rt = report["roundtrip"]
    back, valid, bad = _reread(out)
    assert rt["path"] == str(out) and rt["ok"] is True and rt["valid"] is valid is True
    assert rt["faces_read"] == rt["faces_written"] == len(faces_of(back))
    assert rt["faces_written"] == 1 + max(i for f in report["faces"] for i in f["output_faces"])
    assert abs(rt["area_change"]) <= AREA_REL and rt["invalid_faces"] == [] == bad
    assert rt["attempts"][0]["healed"] == [] and rt["note"] == ""
    assert _same_area(read_shape(src), back, AREA_REL)[0]  # seams keep the area


def test_cli_heals_the_seamed_tee(tmp_path, capsys):
    src = write_shape(_tee(), tmp_path / "tee.brep")
    report, out = _cli(tmp_path, src)
    err = capsys.readouterr().err
    rt = report["roundtrip"]
    back, valid, bad = _reread(out)
    assert rt["ok"] and valid and not bad and rt["faces_read"] == len(faces_of(back))
    assert _same_area(read_shape(src), back, AREA_REL)[0]
    assert "warning" not in err
    if rt["healed"]:  # measured: the plain write of the seamed shape re-read invalid
        assert rt["attempts"][0]["valid"] is False
        assert f"{out}: healed (" in err


def test_cli_warns_when_the_file_re_reads_invalid(tmp_path, capsys, monkeypatch):
    import pipeseam.occ.roundtrip as roundtrip

    real = roundtrip.write_checked
    monkeypatch.setattr(roundtrip, "write_checked",
                        lambda shape, path, **kw: real(shape, path, heal=False))
    src = write_shape(_tee(), tmp_path / "tee.brep")
    report, out = _cli(tmp_path, src, "--quiet")
    rt = report["roundtrip"]
    _, valid, bad = _reread(out)
    if valid:
        pytest.skip("this OCCT writes and re-reads the seamed tee valid")
    assert rt["ok"] is False and rt["invalid_faces"] == bad
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"pipeseam: warning: {out}: ")
    assert "re-reads invalid" in lines[0]


def test_cli_copy_of_an_unchanged_input_is_checked_too(tmp_path):
    cq = pytest.importorskip("cadquery")
    src = write_shape(cq.Workplane().box(10, 20, 5).val(), tmp_path / "box.step")
    report, out = _cli(tmp_path, src, "--quiet")
    assert out.read_bytes() == src.read_bytes()
    rt = report["roundtrip"]
    assert rt["ok"] and rt["healed"] == [] and rt["faces_read"] == 6
