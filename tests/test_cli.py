"""The ``pipeseam seam`` command: every fixture in both modes, bad input, a box."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("OCP")
pytest.importorskip("cadquery")

from pipeseam.cli import main  # noqa: E402
from pipeseam.occ import faces_of, read_shape, write_shape  # noqa: E402
from tests._brep_checks import fixture, fixture_mode_cases, is_valid, same_area  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "pipeseam.cli", *args], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=ROOT)


def _cases():
    return fixture_mode_cases()


@pytest.mark.parametrize("name,mode", _cases())
def test_cli_seams_every_fixture(name, mode, tmp_path, capsys):
    fx = fixture(name)
    src = write_shape(fx.shape, tmp_path / f"{name}.step")
    shape_in = read_shape(src)
    out, rep = tmp_path / "out.step", tmp_path / "report.json"
    assert main(["seam", str(src), "-o", str(out), "--report", str(rep), "--mode", mode,
                 "--quiet"]) == 0
    assert capsys.readouterr().err == ""  # --quiet: nothing on stderr
    report = json.loads(rep.read_text())
    assert report["input"] == str(src) and report["output"] == str(out)
    assert report["mode"] == mode and report["valid"] is True
    assert [f["index"] for f in report["faces"]] == list(range(len(faces_of(shape_in))))
    assert sum(f["role"] == "pipe" for f in report["faces"]) == fx.expected_pipes
    back = read_shape(out)
    assert is_valid(back)
    assert len(faces_of(back)) == 1 + max(i for f in report["faces"] for i in f["output_faces"])
    assert same_area(shape_in, back)
    unseamed = [f["index"] for f in report["faces"]
                if f["role"] == "pipe" and f["loops"] == 2 and not f["seams"]]
    assert not unseamed
    for f in report["faces"]:
        for poly in f["seams"]:
            assert len(poly) >= 2 and all(len(p) == 3 for p in poly)


def test_cli_progress_and_summary(tmp_path):
    src = write_shape(fixture("line_arc_line_sweep").shape, tmp_path / "lal.brep")
    res = _run("seam", str(src), "-o", str(tmp_path / "o.brep"))
    assert res.returncode == 0, res.stderr
    assert "3 pipe faces" in res.stderr and "seamed (split)" in res.stderr
    assert res.stdout == ""


def test_box_output_equals_input(tmp_path):
    import cadquery as cq

    src = write_shape(cq.Workplane().box(10, 20, 5).val(), tmp_path / "box.brep")
    out, rep = tmp_path / "box_out.brep", tmp_path / "box.json"
    assert main(["seam", str(src), "-o", str(out), "--report", str(rep), "--quiet"]) == 0
    report = json.loads(rep.read_text())
    assert "no pipe faces" in report["note"] and report["valid"]
    assert all(f["role"] != "pipe" for f in report["faces"])
    assert out.read_bytes() == src.read_bytes()


def _bad_inputs(tmp_path):
    empty = tmp_path / "empty.step"
    empty.write_bytes(b"")
    corrupt = tmp_path / "corrupt.step"
    corrupt.write_text("ISO-10303-21;\nHEADER;\nthis is not STEP\n")
    garbage = tmp_path / "garbage.brep"
    garbage.write_text("not a brep file at all\n")
    txt = tmp_path / "model.txt"
    txt.write_text("hello")
    nofaces = tmp_path / "nofaces.brep"
    import cadquery as cq

    write_shape(cq.Edge.makeLine(cq.Vector(0, 0, 0), cq.Vector(1, 0, 0)), nofaces)
    return {
        "missing": [str(tmp_path / "missing.step"), "-o", str(tmp_path / "o.step")],
        "empty": [str(empty), "-o", str(tmp_path / "o.step")],
        "corrupt": [str(corrupt), "-o", str(tmp_path / "o.step")],
        "garbage": [str(garbage), "-o", str(tmp_path / "o.step")],
        "extension": [str(txt), "-o", str(tmp_path / "o.step")],
        "out-extension": [str(empty), "-o", str(tmp_path / "o.obj")],
        "no-faces": [str(nofaces), "-o", str(tmp_path / "o.step")],
        "bad-mode": [str(empty), "-o", str(tmp_path / "o.step"), "--mode", "zigzag"],
    }


@pytest.mark.parametrize("case", ["missing", "empty", "corrupt", "garbage", "extension",
                                  "out-extension", "no-faces", "bad-mode"])
def test_bad_input_exit_2(case, tmp_path):
    args = _bad_inputs(tmp_path)[case]
    res = _run("seam", *args, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pipeseam: error: "), res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "o.step").exists()


@pytest.mark.parametrize("method", ["edge", "dijkstra"])
def test_cli_methods_and_tolerance(method, tmp_path):
    src = write_shape(fixture("hollow_pipe").shape, tmp_path / "pipe.step")
    rep = tmp_path / "r.json"
    assert main(["seam", str(src), "-o", str(tmp_path / "o.step"), "--report", str(rep),
                 "--method", method, "--tolerance", "0.05", "--quiet"]) == 0
    report = json.loads(rep.read_text())
    assert report["method"] == method
    pipes = [f for f in report["faces"] if f["role"] == "pipe"]
    assert pipes and all(f["method"] in (method, "dijkstra") for f in pipes)
    assert report["valid"]
