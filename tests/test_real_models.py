"""Real STEP models made by other people in other CAD systems (tests/data/real/SOURCES.md).

What is asserted, per model and over all nine:
- the share of pipe surfaces seamed (a pipe surface as a person sees it: faces on one
  surface merged, then those spanning a full period in one direction with two loops;
  :func:`pipeseam.occ.regions.pipe_surfaces`, independent of the pipeline's recognition);
- every pipe surface left unseamed has a note that says why;
- the written STEP re-reads valid, with the same number of faces, and its area is no
  farther from the input's than the input's own OCCT STEP round trip, to 1e-6.
"""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

pytest.importorskip("OCP")

from OCP.BRepCheck import BRepCheck_Analyzer  # noqa: E402

from pipeseam.occ import faces_of, read_shape, write_checked, write_shape  # noqa: E402
from pipeseam.occ.pipeline import _area, run_pipeline  # noqa: E402
from pipeseam.occ.regions import pipe_surfaces  # noqa: E402

DATA = Path(__file__).parent / "data" / "real"
MODELS = sorted(p.stem for p in DATA.glob("*.step"))
MODES = ("split", "seam")
#: the whole module on one xdist worker (``-n 2 --dist loadgroup``), so each model is
#: seamed once per mode (the runs are cached) while the other worker runs the rest
pytestmark = pytest.mark.xdist_group("real_models")


def test_the_nine_models_are_here():
    assert len(MODELS) == 9
    assert (DATA / "SOURCES.md").exists()


@functools.lru_cache(maxsize=None)
def _input(name: str):
    return read_shape(DATA / f"{name}.step")


@functools.lru_cache(maxsize=None)
def _run(name: str, mode: str):
    return run_pipeline(_input(name), mode=mode)


def _seamed_surfaces(name: str, mode: str) -> tuple[int, list[list[int]]]:
    """Number of pipe surfaces and those left unseamed (their input faces)."""
    faces = _run(name, mode).report["faces"]
    surfaces = pipe_surfaces(_input(name))
    unseamed = [m for m in surfaces if not any(faces[i]["seams"] for i in m)]
    return len(surfaces), unseamed


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", MODELS)
def test_report_covers_every_input_face(name, mode):
    res = _run(name, mode)
    n_in = len(faces_of(_input(name)))
    faces = res.report["faces"]
    assert [f["index"] for f in faces] == list(range(n_in))
    n_out = len(faces_of(res.shape))
    for f in faces:
        assert f["output_faces"] and all(0 <= k < n_out for k in f["output_faces"])
    assert res.report["valid"] and BRepCheck_Analyzer(res.shape).IsValid()


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", MODELS)
def test_unseamed_pipe_surfaces_say_why(name, mode):
    faces = _run(name, mode).report["faces"]
    _, unseamed = _seamed_surfaces(name, mode)
    for members in unseamed:
        for i in members:
            note = faces[i]["note"]
            assert note.startswith(("kept unchanged:", "seam not solved:", "not a pipe:")), note
            assert len(note.split(":", 1)[1].strip()) > 15, note


def test_share_of_pipe_surfaces_seamed():
    """At least 98 % of the pipe surfaces of the nine models seamed, in both modes."""
    for mode in MODES:
        total = missing = 0
        for name in MODELS:
            n, unseamed = _seamed_surfaces(name, mode)
            total, missing = total + n, missing + len(unseamed)
        assert total >= 150
        assert (total - missing) / total >= 0.98, (mode, total, missing)


def test_split_half_faces_become_one_seamed_surface():
    """SolidWorks writes each cylinder as two half faces: they are one region, seamed."""
    res = _run("trimesh_featuretype", "split")
    faces = res.report["faces"]
    merged = [r for r in res.report["regions"] if len(r["faces"]) == 2 and r["role"] == "pipe"]
    assert len(merged) >= 15
    for r in merged:
        a, b = (faces[i] for i in r["faces"])
        assert a["region"] == b["region"] == r["region"]
        assert a["seams"] and a["seams"] == b["seams"]
        assert len(a["output_faces"]) == 2  # split mode: two four-sided patches


def _roundtrip(shape, path: Path, heal: bool = True):
    """Write as the command line tool does (re-read check and healing), then read the
    file again independently."""
    if heal:
        write_checked(shape, path)
    else:
        write_shape(shape, path)
    back = read_shape(path)
    return back, bool(BRepCheck_Analyzer(back).IsValid())


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", MODELS)
def test_written_step_rereads_valid_with_same_faces_and_area(name, mode, tmp_path):
    res = _run(name, mode)
    plain, _ = _roundtrip(_input(name), tmp_path / "plain.step", heal=False)
    back, valid = _roundtrip(res.shape, tmp_path / "seamed.step")
    assert valid, f"{name} ({mode}): the written STEP re-reads invalid"
    assert len(faces_of(back)) == len(faces_of(res.shape))
    # no farther from the input's area than OCCT's own round trip of the input, to 1e-6
    # (on ec_exhaust the plain round trip moves 4 B-spline faces by 4e-6 of the total; the
    # checked write heals that, so the seamed file is closer to the input than it)
    a_in, a_plain, a_out = _area(_input(name)), _area(plain), _area(back)
    assert abs(a_out - a_in) <= abs(a_plain - a_in) + 1e-6 * a_in, (a_in, a_plain, a_out)
