"""Fuzzed pipe models (issue 13, item 1): 50 seeded models of :mod:`cad_fixtures.fuzz`
through the pipeline, each held to the issue's targets -- every pipe face seamed, the
output valid and valid after a STEP round trip, the area preserved to 1e-6, the theta
spread of every seam about the known axis path at most 3 degrees.

The 1,000-model run is ``python benchmarks/fuzz.py``; these are the same models (seeds
picked so that every kind appears 5-6 times).
"""

from __future__ import annotations

from collections import Counter

import pytest

pytest.importorskip("OCP")
pytest.importorskip("cadquery")

from cad_fixtures import fuzz  # noqa: E402

#: Fixed seeds: the first 5 (6 for the more varied kinds) of every kind of
#: :data:`cad_fixtures.fuzz.KINDS`, in seed order.
SEEDS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22,
         23, 24, 25, 26, 27, 28, 29, 31, 32, 33, 34, 35, 36, 38, 39, 44, 45, 50, 57, 60, 67,
         69, 71, 94, 105, 107, 117)

#: Models of the 1,000-model run (``benchmarks/fuzz.py``) that failed once, run after the
#: 50 so that the fixes stay fixed: seed -> what failed and why.
FOUND: dict[int, str] = {
    123: "law-swept tube, native seam rotated, the seam on the native seam line: the "
         "patches' pcurves a period beyond the surface's range, evaluated on the wrong "
         "knot span by BRepCheck (write-back failed in both modes)",
    311: "elliptic sweep, native seam rotated: the accurate area of the input face off "
         "by 1e-4 (a knot a rounding error inside the face made a piece of its own), "
         "split refused for 'its area changed'",
    635: "elliptic sweep: the section turned 8 degrees near the path's start by the "
         "corrected-Frenet frame (now swept by a rotation-minimising frame)",
    671: "hollow tube with radial holes: a loop piece kept its edge's whole B-spline "
         "pcurve, the STEP reader re-approximated it and face 11's area changed",
    294: "law-swept tube of varying radius (1.29-1.96) along a bent spline: theta spread "
         "3.06 degrees with the principal field (where the radius changes along a bend "
         "the lines of curvature are not the lines of constant angle about the path); "
         "now 0.33 degrees with the surface's own axial direction (parametric_axis)",
}

#: Known shortfalls of pipeseam, run and reported as strict xfails (not hidden): seed ->
#: the failure measured.
KNOWN: dict[int, str] = {}

def _cases():
    return [pytest.param(s, id=f"seed{s}-{fuzz.plan(s)[0]}",
                         marks=[pytest.mark.xfail(reason=KNOWN[s], strict=True)]
                         if s in KNOWN else [])
            for s in SEEDS + tuple(FOUND) + tuple(k for k in KNOWN if k not in FOUND)]


def test_seeds_cover_every_kind_and_variant():
    kinds = Counter(fuzz.plan(s)[0] for s in SEEDS)
    variants = Counter(fuzz.plan(s)[1] for s in SEEDS)
    assert len(SEEDS) == len(set(SEEDS)) == 50
    assert set(kinds) == set(fuzz.KINDS) and min(kinds.values()) >= 5, kinds
    assert set(variants) == set(fuzz.FOREIGN_WEIGHTS) and min(variants.values()) >= 5


def test_generator_is_deterministic():
    from pipeseam.occ import faces_of
    from pipeseam.occ.pipeline import _area

    a, b, c = fuzz.fuzz_model(16), fuzz.fuzz_model(16), fuzz.fuzz_model(17)
    assert a.meta["params"] == b.meta["params"] and a.notes == b.notes
    assert a.meta["params"] != c.meta["params"]
    assert len(faces_of(a.shape)) == len(faces_of(b.shape))
    assert _area(a.shape) == pytest.approx(_area(b.shape), rel=1e-12)
    assert a.meta["foreign"] == "split" and a.expected_pipes == 2 * len(
        {a.meta["source"][j] for j in a.meta["pipe_faces"]})


@pytest.mark.parametrize("seed", _cases())
def test_fuzzed_model_meets_targets(seed, tmp_path):
    o = fuzz.run_seed(seed, "split", tmp_path)
    assert o.built, o.failures
    assert o.pipe_faces >= 1
    assert o.seamed and o.seamed_faces == o.pipe_faces, o.failures
    assert o.valid and o.roundtrip_ok, o.failures
    assert o.area_error <= fuzz.TARGETS["area"], o.failures
    assert o.spread_deg <= fuzz.TARGETS["spread_deg"], o.failures
    assert o.ok, o.failures
