"""Tubes written as strips on different surfaces (pipeseam.occ.strips)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

pytest.importorskip("OCP")

from OCP.BRepCheck import BRepCheck_Analyzer  # noqa: E402

from cad_fixtures.strips import obround_duct  # noqa: E402
from pipeseam.occ import faces_of  # noqa: E402
from pipeseam.occ.pipeline import run_pipeline  # noqa: E402


@functools.lru_cache(maxsize=None)
def _run(kinked: bool, mode: str):
    fx = obround_duct(kinked)
    return fx, run_pipeline(fx.shape, mode=mode)


@pytest.mark.parametrize("mode", ("split", "seam"))
def test_tangent_strips_are_one_region_seamed_by_their_axial_split_edges(mode):
    fx, res = _run(False, mode)
    rep = res.report
    assert rep["valid"] and BRepCheck_Analyzer(res.shape).IsValid()
    assert len(faces_of(res.shape)) == len(faces_of(fx.shape))  # nothing needed cutting
    (region,) = rep["strip_regions"]
    assert region["seamed"] and sorted(region["faces"]) == [0, 1, 2, 3]
    # the duct's split edges are lines along x: their measured theta spread is ~0
    assert len(region["split_edges"]) == 4
    assert max(region["split_edges"].values()) < 0.5
    length = fx.meta["length"]
    for i in region["faces"]:
        f = rep["faces"][i]
        assert f["role"] == "pipe" and f["strip_region"] == 0 and len(f["seams"]) == 2
        for poly in map(np.asarray, f["seams"]):
            assert np.ptp(poly[:, 0]) == pytest.approx(length, rel=1e-6)  # loop to loop
            assert np.ptp(poly[:, 1:], axis=0).max() < 1e-6 * length     # exactly axial


def test_kinked_strips_are_separate_faces_and_say_so():
    _, res = _run(True, "split")
    rep = res.report
    assert rep["valid"] and rep["strip_regions"] == []
    for f in rep["faces"][:4]:
        assert f["role"] == "other" and not f["seams"]
        assert "kinks" in f["note"] and "separate face" in f["note"]
