"""Foreign-style models: every fixture with its pipe faces split in halves ("split") and
with its native seams at random angles ("rotated"), through ``pipeseam.add_seams`` with
the checks of ``test_pipeline.py`` / ``test_groups.py``.

First the generator itself (:mod:`cad_fixtures.foreign`): valid, same area, the closed
faces doubled, the seams and cut lines where they should be.  Then the pipeline on the
variants, checked per *input* face: every piece of a source pipe face is reported as a
pipe with a seam (the pipeline merges the pieces of one surface and names the merged
face in each entry's ``region``).  ``"both"`` (rotated, then split) runs on a few
fixtures only.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

pytest.importorskip("OCP")
pytest.importorskip("cadquery")

import pipeseam  # noqa: E402
from cad_fixtures import foreign  # noqa: E402
from pipeseam.occ import faces_of  # noqa: E402
from tests._brep_checks import (  # noqa: E402
    ALL,
    angle_spread_deg,
    assert_seams_are_output_edges,
    is_valid,
    same_area,
    seam_edge_count,
    tolerance,
)
from tests._brep_checks import fixture as original  # noqa: E402

KINDS = ("split", "rotated")
MODES = ("split", "seam")
#: "both" (seams rotated, then the faces split opposite and along them): a B-spline
#: sweep, an analytic line of faces, faces with a hole.
BOTH = ("rmf_sweep_circle_3d_spline", "fused_bend", "tube_with_radial_hole")


@functools.lru_cache(maxsize=None)
def variant(name: str, kind: str):
    return foreign.foreign_fixture(name, kind, seed=0, base=original(name))


@functools.lru_cache(maxsize=None)
def seamed(name: str, kind: str, mode: str):
    return pipeseam.add_seams(variant(name, kind).shape, mode=mode)


def _info(name: str, kind: str) -> dict:
    return variant(name, kind).meta["foreign"]


def _pipe_sources(name: str, kind: str) -> set[int]:
    """Faces of the variant that come from a pipe face of the fixture: from its closed
    faces (``test_generator_valid_area_and_faces`` checks that there are as many as the
    fixture's ``expected_pipes``)."""
    info = _info(name, kind)
    closed = set(info["closed"])
    return {j for j, i in enumerate(info["source"]) if i in closed}


def _region(entry) -> int:
    return entry.get("region", entry["index"])


def _pipe_entries(report):
    """The pipe entries, one per region (the pieces of a merged surface share it)."""
    seen, out = set(), []
    for f in report["faces"]:
        if f["role"] == "pipe" and _region(f) not in seen:
            seen.add(_region(f))
            out.append(f)
    return out


def _seamable(entry) -> bool:
    return entry["loops"] == 2


#: Known shortfalls, run and reported as xfail (not hidden): (test, fixture, variant,
#: mode or None for both) -> what is wrong.
KNOWN: dict[tuple, str] = {}


def _known(request, test, name, kind, mode):
    why = KNOWN.get((test, name, kind, mode)) or KNOWN.get((test, name, kind, None))
    if why:
        request.applymarker(pytest.mark.xfail(reason=why, strict=False))


def _ids(cases):
    """Params named by their values; a fixture's cases share one xdist worker
    (``--dist loadgroup``), where its variants are built and seamed once (cached)."""
    return [pytest.param(*c, id="-".join(c), marks=pytest.mark.xdist_group(f"foreign-{c[0]}"))
            for c in cases]


GEN_CASES = _ids([(n, k) for n in ALL for k in (*KINDS, "both")])
CASES = _ids([(n, k, m) for n in ALL for k in KINDS for m in MODES]
             + [(n, "both", m) for n in BOTH for m in MODES])
SEAM_CASES = [c for c in CASES if c.values[2] == "seam"]


# ----------------------------------------------------------------------------- generator
def _volume(shape) -> float:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props)
    return props.Mass()


def _surface_type(face):
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    return BRepAdaptor_Surface(face).GetType()


@pytest.mark.parametrize("name,kind", GEN_CASES)
def test_generator_valid_area_and_faces(name, kind):
    fx, vx = original(name), variant(name, kind)
    info = vx.meta["foreign"]
    assert is_valid(vx.shape) and same_area(fx.shape, vx.shape)
    v0, v1 = _volume(fx.shape), _volume(vx.shape)
    assert abs(v1 - v0) <= 1e-4 * abs(v0)  # no face turned inside out (BRepGProp drifts)
    src, out = faces_of(fx.shape), faces_of(vx.shape)
    closed = info["closed"]
    assert len(closed) == fx.expected_pipes  # the fixtures' pipe faces are the closed ones
    pieces = 1 if kind == "rotated" else 2
    assert len(out) == len(src) + (pieces - 1) * len(closed)
    assert sorted(info["source"]) == sorted(
        i for i in range(len(src)) for _ in range(pieces if i in closed else 1))
    for j, i in enumerate(info["source"]):
        assert _surface_type(out[j]) == _surface_type(src[i]), (j, i)
        has_seam = bool(foreign.seam_edges(out[j]))
        assert has_seam == (i in closed and kind == "rotated"), (j, i)
    assert vx.expected_pipes == fx.expected_pipes * pieces
    assert all(a is b for a, b in zip(vx.axis_paths, fx.axis_paths, strict=True))


@pytest.mark.parametrize("name,kind", GEN_CASES)
def test_generator_cut_lines(name, kind):
    """The axial lines of every piece, located on the source face's surface: the split
    halves are cut at the native seam and opposite it; a rotated seam lies 15-85 % of
    the period away from the native one (54-306 degrees on analytic faces)."""
    fx, vx = original(name), variant(name, kind)
    info = vx.meta["foreign"]
    src, out = faces_of(fx.shape), faces_of(vx.shape)
    checked = 0
    for j, i in enumerate(info["source"]):
        if i not in info["closed"]:
            continue
        got = foreign.cut_positions(src[i], out[j])
        shift = info["shifts"].get(j)
        if kind == "split":
            want = [0.0, 0.5]
        else:
            lo, hi = foreign.SHIFT_RANGE
            assert shift is not None and lo <= shift <= hi, (j, shift)
            want = [shift] if kind == "rotated" else sorted([shift, (shift + 0.5) % 1.0])
        assert len(got) == len(want) and np.allclose(got, want, atol=1e-6), (j, got, want)
        checked += 1
    assert checked == len(info["closed"]) * (1 if kind == "rotated" else 2)


def test_generator_seeded_and_input_untouched():
    fx = original("line_arc_line_sweep")
    before = [foreign.cut_positions(f, f) for f in faces_of(fx.shape)
              if foreign.closed_direction(f) is not None]
    a = foreign.foreign_shape(fx.shape, seed=3, mode="rotated")
    b = foreign.foreign_shape(fx.shape, seed=3, mode="rotated")
    c = foreign.foreign_shape(fx.shape, seed=4, mode="rotated")
    assert a.shifts == b.shifts and a.shifts != c.shifts
    after = [foreign.cut_positions(f, f) for f in faces_of(fx.shape)
             if foreign.closed_direction(f) is not None]
    assert before == after == [[0.0]] * 3 and is_valid(fx.shape)
    with pytest.raises(ValueError):
        foreign.foreign_style(fx.shape, mode="zigzag")
    assert set(foreign.FOREIGN_FIXTURES) == {f"{n}@{m}" for n in ALL
                                             for m in foreign.FOREIGN_MODES}


def test_split_closed_in_three():
    fx = original("hollow_pipe")
    out = foreign.split_closed(fx.shape, n=3)
    assert is_valid(out) and same_area(fx.shape, out) and len(faces_of(out)) == 4 + 2 * 2
    res = foreign.foreign_shape(fx.shape, mode="split", n=3)
    src, faces = faces_of(fx.shape), faces_of(res.shape)
    for i in (0, 1):
        cuts = {tuple(np.round(foreign.cut_positions(src[i], faces[j]), 6))
                for j, s in enumerate(res.source) if s == i}
        assert cuts == {(0.0, 0.333333), (0.333333, 0.666667), (0.0, 0.666667)}, cuts


def test_rotated_seam_through_a_hole():
    """Seams moved onto the side hole (a quarter turn): the tube's outer and inner faces
    get a seam of two portions, one each side of the hole."""
    from cad_fixtures.pipes import tube_with_side_hole

    fx = tube_with_side_hole()
    src = faces_of(fx.shape)
    shifts = {i: 0.25 for i, f in enumerate(src) if foreign.closed_direction(f) is not None}
    res = foreign.foreign_shape(fx.shape, mode="rotated")  # the random shifts work too
    assert is_valid(res.shape) and same_area(fx.shape, res.shape)
    res = foreign._rotate_seams(fx.shape, 0, shifts)
    assert is_valid(res.shape) and same_area(fx.shape, res.shape)
    out = faces_of(res.shape)
    portions = sorted(len(foreign.seam_edges(out[j])) for j in res.shifts)
    assert portions == [1, 2, 2]  # the hole's bore, the inner and outer faces
    for j in res.shifts:
        assert foreign.cut_positions(src[res.source[j]], out[j]) == pytest.approx([0.25])
    with pytest.raises(foreign.ForeignError):
        foreign.rotate_seams(fx.shape, shifts={0: 0.001})


# ----------------------------------------------------------------------------- pipeline
@pytest.mark.parametrize("name,kind,mode", CASES)
def test_output_valid_area_and_report(name, kind, mode, request):
    _known(request, "area", name, kind, mode)
    vx, res = variant(name, kind), seamed(name, kind, mode)
    assert res.valid and is_valid(res.shape)
    assert same_area(vx.shape, res.shape)
    n_in = len(faces_of(vx.shape))
    assert [f["index"] for f in res.report["faces"]] == list(range(n_in))
    assert res.report["mode"] == mode
    by_region = {}
    for f in res.report["faces"]:
        by_region.setdefault(_region(f), f["output_faces"])
    covered = sorted(i for outs in by_region.values() for i in outs)
    assert covered == list(range(len(faces_of(res.shape))))  # no face dropped or doubled
    roles = [f["role"] for f in res.report["faces"]]
    assert roles.count("pipe") == vx.expected_pipes, roles
    assert roles.count("near_planar") >= vx.expected_planar
    for f in res.report["faces"]:
        if f["evidence"].get("surface_type") == "plane":
            assert f["role"] != "pipe"
        if f["role"] == "pipe" and not _seamable(f):  # holes: seamed, or a note says why not
            assert f["seams"] or f["note"]


@pytest.mark.parametrize("name,kind,mode", CASES)
def test_every_pipe_face_seamed(name, kind, mode):
    """Every piece of a source pipe face is reported as a pipe, and seamed when its
    surface has two loops."""
    res = seamed(name, kind, mode)
    faces = res.report["faces"]
    wrong = [(j, faces[j]["role"], faces[j]["note"]) for j in sorted(_pipe_sources(name, kind))
             if faces[j]["role"] != "pipe"
             or (_seamable(faces[j]) and not faces[j]["seams"])]
    assert not wrong


@pytest.mark.parametrize("name,kind,mode", CASES)
def test_seams_are_output_edges(name, kind, mode):
    vx, res = variant(name, kind), seamed(name, kind, mode)
    assert_seams_are_output_edges(vx.shape, res, _pipe_entries(res.report))


@pytest.mark.parametrize("name,kind,mode", CASES)
def test_seam_angle_spread(name, kind, mode, request):
    """Spread of the circumferential angle along every seam, measured on the source
    face of the fixture (same geometry, a full period)."""
    _known(request, "spread", name, kind, mode)
    fx, res = original(name), seamed(name, kind, mode)
    src = faces_of(fx.shape)
    source = _info(name, kind)["source"]
    spreads = {}
    for f in _pipe_entries(res.report):
        face = src[source[f["index"]]]
        for poly in f["seams"]:
            s = angle_spread_deg(face, np.array(poly), fx.axis_paths)
            spreads[f["index"]] = max(spreads.get(f["index"], 0.0), s)
    assert spreads or not any(_seamable(f) for f in _pipe_entries(res.report))
    assert max(spreads.values(), default=0.0) <= 2.0, spreads


@pytest.mark.parametrize("name,kind,mode", SEAM_CASES)
def test_seam_mode_one_seam_edge_per_pipe_face(name, kind, mode):
    res = seamed(name, kind, mode)
    out = faces_of(res.shape)
    for f in _pipe_entries(res.report):
        if not f["seams"]:
            continue
        assert len(f["output_faces"]) == 1
        assert seam_edge_count(out[f["output_faces"][0]]) == len(f["seams"])


@pytest.mark.parametrize("name,kind", _ids([(n, "split") for n in ALL]))
def test_split_halves_share_one_region(name, kind):
    """The pieces of one source face are one region (the merged pipe surface); pieces
    of different source faces are not."""
    res = seamed(name, kind, "split")
    source = _info(name, kind)["source"]
    faces = res.report["faces"]
    assert all("region" in f for f in faces), "the report names no regions"
    region_of_source = {}
    for j, i in enumerate(source):
        region_of_source.setdefault(i, set()).add(faces[j]["region"])
    assert all(len(r) == 1 for r in region_of_source.values()), region_of_source
    regions = [next(iter(r)) for r in region_of_source.values()]
    assert len(set(regions)) == len(regions)


_CONNECTED = [(n, k, m) for n, m in (("line_arc_line_sweep", "split"),
                                     ("line_arc_line_sweep", "seam"), ("fused_bend", "split"))
              for k in KINDS] + [("fused_bend", "both", "split"), ("fused_bend", "both", "seam")]


@pytest.mark.parametrize("name,kind,mode", _ids(_CONNECTED))
def test_connected_seams_meet_on_shared_loops(name, kind, mode):
    """Straight - elbow - straight: the seams meet at one point on each of the 2 shared
    loops, wherever the native seams (or cuts) of the faces are."""
    from scipy.spatial import cKDTree

    res = seamed(name, kind, mode)
    ends = np.array([p for f in _pipe_entries(res.report) for poly in f["seams"]
                     for p in (poly[0], poly[-1])])
    assert len(ends) == 6
    d, _ = cKDTree(ends).query(ends, k=2)
    assert int((d[:, 1] <= 1e-6 * tolerance(original(name).shape)).sum()) == 4


@pytest.mark.parametrize("name,kind,mode", _ids([("hollow_pipe", k, m) for k in KINDS
                                                 for m in MODES]))
def test_hollow_inner_and_outer_seams_opposite(name, kind, mode):
    """As in test_groups: the inner and outer seams of the hollow pipe at one angle."""
    from cad_fixtures.pipes import circumferential_angle

    fx, res = original(name), seamed(name, kind, mode)
    axis = fx.axis_paths[0]
    angles = {}
    for f in _pipe_entries(res.report):
        if f["seams"]:
            pts = np.vstack(f["seams"])
            r = np.linalg.norm(pts[:, :2], axis=1).mean()
            angles.setdefault("outer" if r > 4.5 else "inner", []).append(
                circumferential_angle(pts, axis))
    outer, inner = (np.concatenate(angles[k]) for k in ("outer", "inner"))
    ref = outer[0]
    wrap = lambda a: np.degrees((a - ref + np.pi) % (2 * np.pi) - np.pi)  # noqa: E731
    assert np.ptp(wrap(outer)) <= 2.0 and np.ptp(wrap(inner)) <= 2.0
    assert abs(np.median(wrap(outer)) - np.median(wrap(inner))) <= 1.0
