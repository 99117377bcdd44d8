"""One bad face never loses the model: the faces that make the combined shape invalid,
or change its area, are found and kept unchanged; every other face keeps its seam."""

from __future__ import annotations

import pytest

pytest.importorskip("OCP")

from OCP.BRepCheck import BRepCheck_Analyzer  # noqa: E402

from cad_fixtures import FIXTURES  # noqa: E402
from pipeseam.occ import writeback  # noqa: E402
from pipeseam.occ.pipeline import run_pipeline  # noqa: E402


def _pipes(report):
    return [f["index"] for f in report["faces"] if f["role"] == "pipe"]


@pytest.fixture(scope="module")
def model():
    return FIXTURES["line_arc_line_sweep"]().shape


@pytest.mark.parametrize("local", (True, False), ids=("blamed", "bisected"))
def test_a_face_that_breaks_the_combined_shape_is_kept_alone(model, monkeypatch, local):
    """The combined shape is made to fail whenever one chosen face is seamed; with the
    free-edge blame (``local``) or, when nothing local can be blamed, by bisection, only
    that face is kept unchanged."""
    plain = run_pipeline(model)
    pipes = _pipes(plain.report)
    assert len(pipes) >= 3 and all(plain.report["faces"][i]["seams"] for i in pipes)
    victim = pipes[1]
    real_attempt, real_analyzer = writeback._attempt, writeback.BRepCheck_Analyzer
    tainted = []

    def attempt(shape, maps, seams, *args):
        built, failed = real_attempt(shape, maps, seams, *args)
        if built is not None and victim in built[2]:
            tainted.append(built[0])
        return built, failed

    class Analyzer:
        def __init__(self, shape):
            self.shape, self.real = shape, real_analyzer(shape)

        def IsValid(self):
            return self.real.IsValid() and not any(self.shape.IsSame(t) for t in tainted)

    monkeypatch.setattr(writeback, "_attempt", attempt)
    monkeypatch.setattr(writeback, "BRepCheck_Analyzer", Analyzer)
    blame = (lambda new, replace, maps, planned, free: {victim} & planned) if local else \
        (lambda *a: set())
    monkeypatch.setattr(writeback, "culprits", blame)
    res = run_pipeline(model)
    faces = res.report["faces"]
    assert res.report["valid"] and real_analyzer(res.shape).IsValid()
    assert not faces[victim]["seams"]
    assert "made the shape invalid" in faces[victim]["note"]
    assert all(faces[i]["seams"] for i in pipes if i != victim)


def test_a_face_whose_area_changes_is_kept_alone(model, monkeypatch):
    """The area check names the face whose area changed; it is solved again, then kept
    unchanged when it still fails, and the others keep their seams."""
    from pipeseam.occ import _area

    plain = run_pipeline(model)
    pipes = _pipes(plain.report)
    victim = pipes[0]
    real_check = _area.AreaCheck.check

    def check(self, output_faces, results):
        ok, blamed = real_check(self, output_faces, results)
        changed = [fr for fr in results if fr.index == victim and len(fr.output_faces) > 1]
        if changed:
            return False, {**blamed, victim: 1.0}
        return ok, blamed

    monkeypatch.setattr(_area.AreaCheck, "check", check)
    res = run_pipeline(model)
    faces = res.report["faces"]
    assert res.report["valid"] and BRepCheck_Analyzer(res.shape).IsValid()
    assert not faces[victim]["seams"] and "area changed" in faces[victim]["note"]
    assert "retry" in faces[victim]["evidence"]["mesh"]  # solved again before giving up
    assert all(faces[i]["seams"] for i in pipes if i != victim)
