"""Measuring a written file against the shape in memory, for :mod:`.roundtrip`.

Holds the face measures (BRepGProp to 1e-3 as a fingerprint, adaptive BRepGProp, the
accurate ``_area.face_area``, each face's tolerance band), the failed BRepCheck statuses
of a shape's faces, :class:`_Reference` (the shape in memory, measured once),
:class:`_Outcome` (one file written and re-read, how it scores) and :func:`_compare`
(how a re-read shape compares with the reference, face by face).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from OCP.BRep import BRep_Tool
from OCP.BRepCheck import BRepCheck_Analyzer, BRepCheck_NoError
from OCP.BRepGProp import BRepGProp
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_VERTEX, TopAbs_WIRE
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Face, TopoDS_Shape

from ._area import face_area
from ._pool import pool, slices
from .io import faces_of

#: Total area of the re-read file must match the shape in memory to this (relative).
AREA_REL = 1e-6
#: A face whose BRepGProp area differs by less than this (relative) is taken as unchanged
#: (the text of a STEP file rounds coordinates; this is far below any real change).
_UNCHANGED_REL = 1e-9
#: BRepGProp (fixed Gauss order) drifts up to ~1e-3 on small rational B-spline faces and on
#: faces bounded by B-spline pcurves: a face changed by less than this is measured
#: accurately (``_area.face_area``) before it counts.
_DRIFT_REL = 1e-2
#: Gauss-Legendre segments of the accurate area (16 agrees with 48 to ~1e-12).
_SEGMENTS = 16


def _screen(face: TopoDS_Face) -> float:
    """A fingerprint, the same for identical faces, and the area to 1e-3 (adaptive
    BRepGProp, as fast as its plain rule, which can be far off, even negative, on faces
    bounded by B-spline pcurves): the unchanged faces' share of a total."""
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props, 1e-3)
    return props.Mass()


def _band(face: TopoDS_Face) -> float:
    """Perimeter x largest edge tolerance: the area's uncertainty from the boundary."""
    props = GProp_GProps()
    BRepGProp.LinearProperties_s(face, props)
    tol = 0.0
    exp = TopExp_Explorer(face, TopAbs_EDGE)
    while exp.More():
        tol = max(tol, BRep_Tool.Tolerance_s(TopoDS.Edge_s(exp.Current())))
        exp.Next()
    return props.Mass() * tol


def _adaptive(face: TopoDS_Face) -> tuple[float, tuple[float, float, float]]:
    """Area and centre of mass by adaptive BRepGProp (to 1e-9, but for its drift)."""
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props, 1e-9)
    c = props.CentreOfMass()
    return props.Mass(), (c.X(), c.Y(), c.Z())


def _accurate(face: TopoDS_Face) -> float:
    """``_area.face_area``: adaptive BRepGProp on analytic surfaces, Gauss-Legendre else."""
    return float(face_area(face, _SEGMENTS))


#: Ever better (and slower) face areas, tried in this order where BRepGProp's drift matters.
_MEASURES: dict[str, Callable[[TopoDS_Face], float]] = {
    "BRepGProp": lambda face: _adaptive(face)[0],
    "accurate": _accurate,
}
_GPROP = "BRepGProp"


def _failed_checks(shape: TopoDS_Shape, analyzer: BRepCheck_Analyzer) -> dict[int, list[str]]:
    """``{face index: sorted failed statuses}`` of ``shape``'s faces (and their sub-shapes)."""
    out: dict[int, list[str]] = {}
    for i, face in enumerate(faces_of(shape)):
        names: set[str] = set()
        for kind in (TopAbs_FACE, TopAbs_WIRE, TopAbs_EDGE, TopAbs_VERTEX):
            exp = TopExp_Explorer(face, kind)
            while exp.More():
                res = analyzer.Result(exp.Current())
                if res is not None:
                    names.update(s.name for s in res.Status())
                    res.InitContextIterator()
                    while res.MoreShapeInContext():
                        names.update(s.name for s in res.StatusOnShape())
                        res.NextShapeInContext()
                exp.Next()
        names.discard(BRepCheck_NoError.name)
        if names:
            out[i] = sorted(n.removeprefix("BRepCheck_") for n in names)
    return out


def _screens_task(faces: list, lo: int = 0, hi: int | None = None) -> list[float]:
    """:func:`_screen` of ``faces[lo:hi]`` (a pool task: ``faces`` is its context)."""
    return [_screen(f) for f in faces[lo:hi]]


def _adaptive_task(faces: list, indices: list[int]) -> list:
    """:func:`_adaptive` of the faces ``indices`` (a pool task)."""
    return [_adaptive(faces[i]) for i in indices]


class _Reference:
    """The shape in memory, measured once for all attempts.

    With ``workers`` (a :func:`._pool.pool` whose context is this shape's faces), its
    screens are measured there while the file is written and read, and the changed
    faces' adaptive areas beside those of the re-read faces (see :func:`_compare`).
    """

    def __init__(self, shape: TopoDS_Shape, valid: bool | None = None, workers=None,
                 faces: list | None = None):
        self.shape = shape
        self.faces = faces_of(shape) if faces is None else faces
        self.workers = workers
        self._screen_job = None if workers is None else workers.submit(_screens_task)
        self._screen: list[float] | None = None
        self.valid = bool(BRepCheck_Analyzer(shape).IsValid()) if valid is None else valid
        self._measured: dict[tuple[int, str], float] = {}
        self._centres: dict[int, tuple[float, float, float]] = {}
        self._band: dict[int, float] = {}

    @property
    def screen(self) -> list[float]:
        if self._screen is None:
            job, self._screen_job = self._screen_job, None
            self._screen = job.result() if job is not None else _screens_task(self.faces)
        return self._screen

    def adaptive(self, i: int) -> tuple[float, tuple[float, float, float]]:
        """Face ``i``'s adaptive area and centre (measured when a face changed)."""
        if i not in self._centres:
            self._measured[i, _GPROP], self._centres[i] = _adaptive(self.faces[i])
        return self._measured[i, _GPROP], self._centres[i]

    def adaptive_later(self, indices: list[int]):
        """Start measuring faces ``indices`` (in a worker when there is one); call the
        returned function to wait for them."""
        todo = [i for i in indices if i not in self._centres]
        job = self.workers.submit(_adaptive_task, todo) if self.workers is not None and todo else None

        def done() -> None:
            if job is not None:
                for i, (a, c) in zip(todo, job.result(), strict=True):
                    self._measured[i, _GPROP], self._centres[i] = a, c
        return done

    def measure(self, i: int, how: str) -> float:
        if how == _GPROP:
            return self.adaptive(i)[0]
        if (i, how) not in self._measured:
            self._measured[i, how] = _MEASURES[how](self.faces[i])
        return self._measured[i, how]

    def band(self, i: int) -> float:
        if i not in self._band:
            self._band[i] = _band(self.faces[i])
        return self._band[i]


@dataclass
class _Outcome:
    """One file written and re-read."""

    tmp: Path | None
    healed: list[str]
    shape: TopoDS_Shape | None = None  # the shape written
    back: TopoDS_Shape | None = None  # the shape re-read
    valid: bool = False
    faces_read: int = 0
    area_in: float = 0.0
    area_read: float = math.nan
    checks: dict[int, list[str]] = field(default_factory=dict)
    changes: list[dict] = field(default_factory=list)
    error: str = ""
    options: dict | None = None  # STEP writer settings used

    def area_rel(self) -> float:
        return (self.area_read - self.area_in) / max(abs(self.area_in), 1e-300)

    def changed(self) -> list[int]:
        return [c["face"] for c in self.changes if not c["within_tolerance"]]

    def ok(self, ref: _Reference) -> bool:
        return (not self.error and self.valid and self.faces_read == len(ref.faces)
                and abs(self.area_rel()) <= AREA_REL and not self.changed())

    def score(self, ref: _Reference) -> tuple:
        """Larger is better; plain writes win ties (they are tried first)."""
        if self.error:
            return (-1,)
        rel = self.area_rel()
        return (int(self.valid), int(self.faces_read == len(ref.faces)),
                int(abs(rel) <= AREA_REL), -len(self.changed()), -len(self.checks),
                -len(self.changes), -abs(rel) if math.isfinite(rel) else -math.inf)

    def record(self) -> dict:
        rel = self.area_rel()
        return {"healed": list(self.healed), "valid": self.valid, "faces_read": self.faces_read,
                "area_change": rel if math.isfinite(rel) else None,
                "invalid_faces": sorted(self.checks), "changed_faces": self.changed(),
                "area_changes": len(self.changes), "error": self.error}


def _compare(ref: _Reference, back: TopoDS_Shape, out: _Outcome) -> None:
    """Fill ``out`` with how ``back`` (the re-read file) compares with ``ref``.

    When ``ref`` has workers, the re-read faces are measured in two more forked
    workers while this process checks ``back``'s validity.
    """
    faces = faces_of(back)
    if ref.workers is None or len(faces) != len(ref.faces):
        _compare_in(ref, back, faces, out, None)
        return
    with pool(2, faces, 2) as workers:
        _compare_in(ref, back, faces, out, workers)


def _compare_in(ref: _Reference, back: TopoDS_Shape, faces: list, out: _Outcome,
                workers) -> None:
    jobs = [] if workers is None else [workers.submit(_screens_task, lo, hi)
                                       for lo, hi in slices(len(faces), 2)]
    analyzer = BRepCheck_Analyzer(back)
    out.valid = bool(analyzer.IsValid())
    out.checks = {} if out.valid else _failed_checks(back, analyzer)
    out.faces_read = len(faces)
    if len(faces) != len(ref.faces):  # no face by face comparison: the totals
        from .pipeline import _same_area

        _, out.area_in, out.area_read = _same_area(ref.shape, back, AREA_REL)
        out.changes = []
        return
    same = 0.0  # faces the round trip kept (the same plain BRepGProp value on both sides)
    pairs: dict[int, list] = {}  # changed faces: [area in, area read, measure, band, moved]
    back_screen = [x for j in jobs for x in j.result()] if jobs else _screens_task(faces)
    changed = []
    for i, (a, b) in enumerate(zip(ref.screen, back_screen, strict=True)):
        if abs(b - a) <= _UNCHANGED_REL * max(abs(a), 1e-300):
            same += a
        else:
            changed.append(i)
    wait = ref.adaptive_later(changed)  # the reference's side in a worker, if any
    if workers is not None and len(changed) > 1:
        parts = [changed[lo:hi] for lo, hi in slices(len(changed), 2)]
        got = [workers.submit(_adaptive_task, part) for part in parts]
        read = {i: r for part, j in zip(parts, got, strict=True)
                for i, r in zip(part, j.result(), strict=True)}
    else:
        read = {i: _adaptive(faces[i]) for i in changed}
    wait()
    for i in changed:
        area, centre = read[i]
        a_ref, c_ref = ref.adaptive(i)
        pairs[i] = [a_ref, area, _GPROP, max(ref.band(i), _band(faces[i])),
                    math.dist(c_ref, centre)]

    def refine(i: int, force: bool = False) -> None:
        """Measure face ``i`` better while BRepGProp's drift could decide the outcome."""
        p = pairs[i]
        order = list(_MEASURES)
        for measure in order[order.index(p[2]) + 1 if p[2] in order else 0:]:
            d, scale = abs(p[1] - p[0]), max(abs(p[0]), 1e-300)
            # the slow accurate area only where the change is beyond the tolerance band
            # and could be BRepGProp's drift (or where the total needs it)
            if d > _DRIFT_REL * scale or (not force and d <= max(p[3], 1e-6 * scale)):
                return
            p[0], p[1], p[2] = ref.measure(i, measure), _MEASURES[measure](faces[i]), measure

    for i in pairs:
        refine(i)
    total = same + sum(p[0] for p in pairs.values())
    delta = sum(p[1] - p[0] for p in pairs.values())
    if abs(delta) > AREA_REL * max(abs(total), 1e-300):  # the total decides: measure all
        for i in pairs:
            refine(i, force=True)
        total = same + sum(p[0] for p in pairs.values())
        delta = sum(p[1] - p[0] for p in pairs.values())
    changes = []
    for i, (x0, x1, measure, band, moved) in sorted(pairs.items()):
        if abs(x1 - x0) > 1e-6 * max(abs(x0), 1e-300):
            changes.append({"face": i, "area_in": x0, "area_read": x1,
                            "change": (x1 - x0) / max(abs(x0), 1e-300), "band": band,
                            "within_tolerance": bool(abs(x1 - x0) <= band),
                            "moved": moved, "measure": measure})
    out.area_in, out.area_read, out.changes = total, total + delta, changes
