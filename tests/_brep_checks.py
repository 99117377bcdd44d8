"""Shared helpers for the B-rep pipeline and CLI tests: cached runs and geometric checks."""

from __future__ import annotations

import functools

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FORWARD, TopAbs_REVERSED, TopAbs_WIRE
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Iterator
from scipy.spatial import cKDTree

from cad_fixtures import EXTRA_FIXTURES, FIXTURES
from cad_fixtures.pipes import (  # noqa: F401 - re-exported for the tests
    _analytic,
    _circumferential_parameter,
    _unwrapped_spread,
    angle_spread_deg,
    circumferential_angle,
)
from pipeseam.occ import faces_of
from pipeseam.occ.pipeline import _same_area
from pipeseam.occ.tessellate import model_size

ALL = {**FIXTURES, **EXTRA_FIXTURES}

#: (fixture, mode) pairs whose write-back is not working yet -> the missing piece; the
#: cases are marked xfail.  Empty: every fixture is written back in both modes.
XFAIL: dict[tuple[str, str], str] = {}


def fixture_mode_cases() -> list:
    """``pytest.param(name, mode)`` for every fixture in both modes, XFAIL cases marked."""
    import pytest

    out = []
    for name in ALL:
        for mode in ("split", "seam"):
            marks = [pytest.mark.xfail(reason=XFAIL[(name, mode)], strict=False)] \
                if (name, mode) in XFAIL else []
            out.append(pytest.param(name, mode, marks=marks, id=f"{name}-{mode}"))
    return out


@functools.lru_cache(maxsize=None)
def fixture(name: str):
    return ALL[name]()


@functools.lru_cache(maxsize=None)
def seamed(name: str, mode: str):
    """``pipeseam.add_seams`` on a fixture (cached per fixture and mode)."""
    import pipeseam

    return pipeseam.add_seams(fixture(name).shape, mode=mode)


def is_valid(shape) -> bool:
    return bool(BRepCheck_Analyzer(shape).IsValid())


def same_area(a, b) -> bool:
    return _same_area(a, b, 1e-6)[0]


def tolerance(shape) -> float:
    return 1e-3 * model_size(shape)


def edge_samples(face, n: int = 400) -> list[np.ndarray]:
    """Points along every edge of ``face`` (one array per edge)."""
    out = []
    ex = TopExp_Explorer(face, TopAbs_EDGE)
    while ex.More():
        e = TopoDS.Edge_s(ex.Current())
        ex.Next()
        if BRep_Tool.Degenerated_s(e):
            continue
        c = BRepAdaptor_Curve(e)
        t = np.linspace(c.FirstParameter(), c.LastParameter(), n)
        out.append(np.array([[p.X(), p.Y(), p.Z()] for p in map(c.Value, t)]))
    return out


def seam_distance(out_shape, output_faces: list[int], polyline: np.ndarray) -> float:
    """Largest distance from the polyline's points to the nearest edge of the output faces."""
    faces = faces_of(out_shape)
    pts = np.vstack([s for i in output_faces for s in edge_samples(faces[i], 2000)])
    d, _ = cKDTree(pts).query(np.asarray(polyline))
    return float(d.max())


def seam_edge_count(face) -> int:
    """Number of edges used twice (FORWARD and REVERSED) in the face's wires."""
    uses: dict[int, set] = {}
    edges = {}
    exp = TopExp_Explorer(face, TopAbs_WIRE)
    while exp.More():
        it = TopoDS_Iterator(exp.Current())
        while it.More():
            e = it.Value()
            key = None
            for k, other in edges.items():
                if other.IsSame(e):
                    key = k
            if key is None:
                key = len(edges)
                edges[key] = e
            uses.setdefault(key, set()).add(e.Orientation())
            it.Next()
        exp.Next()
    return sum(1 for o in uses.values() if {TopAbs_FORWARD, TopAbs_REVERSED} <= o)


# the spread measure lives with the fixtures' known answers (cad_fixtures.pipes)
ANALYTIC = _analytic()


def assert_seams_are_output_edges(shape_in, res, entries: list) -> None:
    """Every written seam of the pipe ``entries`` lies on edges of its output faces (within
    the write-back tolerance of ``shape_in``); at least one is checked unless no entry is
    a 2-loop face."""
    tol = tolerance(shape_in)
    checked = 0
    for f in entries:
        for poly in f["seams"]:
            assert seam_distance(res.shape, f["output_faces"], np.array(poly)) <= tol
            checked += 1
    assert checked or not any(f["loops"] == 2 for f in entries)
