"""Files that re-read as written: write a shape, read the file back, compare, heal.

OCCT's STEP writer and reader do not give back the shape in memory in every case.
Two kinds of failure were seen on real models:

* The writer splits a vertex shared by two wires of a face (a hole touching the
  outer boundary; STEP forbids loops sharing a vertex) into coincident copies, and
  the reader then finds the wires intersecting (``BRepCheck_IntersectingWires``):
  the file re-reads *invalid* although the shape in memory was valid.
* On models with large edge tolerances the reader rebuilds pcurves, and face
  areas change (up to a few 1e-6 of the total, much more on single small faces).

:func:`write_checked` writes the file (atomically), reads it back with the same
reader a user gets (:func:`pipeseam.occ.io.read_shape`), compares validity, face
count, total area and each face's area with the shape in memory, and when they
differ tries the heals below one after another, each measured by writing and
re-reading again; the best file is kept and the outcome reported in a
:class:`RoundTrip`.

Heals, in this order (only those that apply):

``merge-shared-vertex-wires``
    Faces whose wires share a vertex get those wires joined into one wire
    through the shared vertex (same edges, same area); the writer has then
    nothing to split.
``shapefix-read``
    ``ShapeFix_Shape`` on the re-read shape, and that healed shape written.
``shapefix-faces``
    ``ShapeFix_Face`` (with its ``ShapeFix_Wire``) on the faces that re-read invalid,
    before writing.
``shapefix-shape``
    ``ShapeFix_Shape`` on the whole shape before writing.
``precision-greatest`` / ``precision-least`` / ``no-pcurves``
    STEP writer settings: ``write.precision.mode`` Greatest/Least (the uncertainty
    the reader's healing works with), ``write.surfacecurve.mode`` 0.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..errors import require
from .errors import BRepError
from .io import _kind, faces_of, read_shape, to_topods, write_shape

require("OCP", "cad")

from OCP.BRep import BRep_Builder, BRep_Tool  # noqa: E402
from OCP.BRepAdaptor import BRepAdaptor_Surface  # noqa: E402
from OCP.BRepCheck import BRepCheck_Analyzer, BRepCheck_NoError  # noqa: E402
from OCP.BRepGProp import BRepGProp  # noqa: E402
from OCP.BRepTools import BRepTools_ReShape, BRepTools_WireExplorer  # noqa: E402
from OCP.GProp import GProp_GProps  # noqa: E402
from OCP.ShapeFix import ShapeFix_Face, ShapeFix_Shape  # noqa: E402
from OCP.TopAbs import (  # noqa: E402
    TopAbs_EDGE,
    TopAbs_FACE,
    TopAbs_FORWARD,
    TopAbs_VERTEX,
    TopAbs_WIRE,
)
from OCP.TopExp import TopExp, TopExp_Explorer  # noqa: E402
from OCP.TopoDS import TopoDS, TopoDS_Face, TopoDS_Shape, TopoDS_Wire  # noqa: E402

from ._area import face_area  # noqa: E402

__all__ = ["AREA_REL", "RoundTrip", "check_file", "write_checked"]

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

#: STEP writer settings tried for area changes (name -> Interface_Static values).
_STEP_VARIANTS: dict[str, dict[str, int]] = {
    "precision-greatest": {"write.precision.mode": 1},
    "precision-least": {"write.precision.mode": -1},
    "no-pcurves": {"write.surfacecurve.mode": 0, "write.precision.mode": 1},
}


@dataclass
class RoundTrip:
    """How a written file re-reads, compared with the shape in memory.

    Attributes
    ----------
    path : str
        The file written.
    valid : bool
        The re-read file passes ``BRepCheck_Analyzer``.
    faces_written, faces_read : int
        Faces of the shape in memory (the reference) and of the re-read file.
    area_in, area_read : float
        Total areas of the reference and of the re-read file (BRepGProp; faces whose
        representation changed measured accurately on both sides, so that the
        difference is what the round trip changed).
    healed : list of str
        The heals applied to the file written (empty: written as given); see the
        module docstring.
    invalid_faces : list of int
        Faces of the re-read file that fail ``BRepCheck_Analyzer``.
    note : str
        One line on the outcome ("" when the file re-reads as the shape in memory).
    valid_in : bool
        The reference itself passes ``BRepCheck_Analyzer``.
    face_checks : dict
        ``{face index: [failed BRepCheck statuses]}`` of the invalid faces.
    area_changes : list of dict
        Faces (same index on both sides) whose area changed by more than 1e-6 of
        their own area: ``face``, ``area_in``, ``area_read``, ``change`` (relative),
        ``band`` (perimeter x largest edge tolerance: how far the face's area is
        defined), ``within_tolerance`` (``|change| <= band``), ``moved`` (how far its
        centre of mass moved), ``measure`` ("accurate" or "BRepGProp").
    attempts : list of dict
        Every file written and re-read, the plain write first: ``healed``, ``valid``,
        ``faces_read``, ``area_change`` (relative), ``invalid_faces``, ``changed_faces``
        (beyond tolerance), ``area_changes`` (how many, within tolerance too), ``error``.
    seconds : float
        Time spent.
    """

    path: str
    valid: bool
    faces_written: int
    faces_read: int
    area_in: float
    area_read: float
    healed: list[str] = field(default_factory=list)
    invalid_faces: list[int] = field(default_factory=list)
    note: str = ""
    valid_in: bool = True
    face_checks: dict[int, list[str]] = field(default_factory=dict)
    area_changes: list[dict] = field(default_factory=list)
    attempts: list[dict] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def area_change(self) -> float:
        """``(area_read - area_in) / area_in``."""
        return (self.area_read - self.area_in) / max(abs(self.area_in), 1e-300)

    @property
    def same_area(self) -> bool:
        """The total area is kept to :data:`AREA_REL`."""
        return abs(self.area_change) <= AREA_REL

    @property
    def changed_faces(self) -> list[int]:
        """Faces whose area changed by more than their tolerance band."""
        return [c["face"] for c in self.area_changes if not c["within_tolerance"]]

    @property
    def ok(self) -> bool:
        """The file re-reads valid, with the same faces and areas as the shape in memory."""
        return (self.valid and self.faces_read == self.faces_written and self.same_area
                and not self.changed_faces)

    def to_dict(self) -> dict:
        """A JSON-ready dict (``face_checks`` keys as strings), with ``ok`` and ``area_change``."""
        d = asdict(self)
        d["face_checks"] = {str(k): v for k, v in self.face_checks.items()}
        d["ok"] = self.ok
        d["area_change"] = self.area_change
        return d


# --------------------------------------------------------------------------- measures


def _screen(face: TopoDS_Face) -> float:
    """Plain BRepGProp (fixed Gauss order): fast, and the same for identical faces.

    Only a fingerprint: on faces bounded by B-spline pcurves it can be far off, even
    negative.
    """
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props)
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


class _Reference:
    """The shape in memory, measured once for all attempts."""

    def __init__(self, shape: TopoDS_Shape):
        self.shape = shape
        self.faces = faces_of(shape)
        self.screen = [_screen(f) for f in self.faces]
        self.valid = bool(BRepCheck_Analyzer(shape).IsValid())
        self._measured: dict[tuple[int, str], float] = {}
        # plain BRepGProp only tells identical faces (it can be far off, even negative, on
        # faces bounded by B-spline pcurves): the areas themselves are adaptive ones
        props = [_adaptive(f) for f in self.faces]
        self.areas = [a for a, _ in props]
        self.centres = [c for _, c in props]
        for i, a in enumerate(self.areas):
            self._measured[i, _GPROP] = a
        self._band: dict[int, float] = {}

    def measure(self, i: int, how: str) -> float:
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
    """Fill ``out`` with how ``back`` (the re-read file) compares with ``ref``."""
    analyzer = BRepCheck_Analyzer(back)
    out.valid = bool(analyzer.IsValid())
    out.checks = {} if out.valid else _failed_checks(back, analyzer)
    faces = faces_of(back)
    out.faces_read = len(faces)
    if len(faces) != len(ref.faces):  # no face by face comparison: the totals
        from .pipeline import _same_area

        _, out.area_in, out.area_read = _same_area(ref.shape, back, AREA_REL)
        out.changes = []
        return
    same = 0.0  # faces the round trip kept (the same plain BRepGProp value on both sides)
    pairs: dict[int, list] = {}  # changed faces: [area in, area read, measure, band, moved]
    for i, face in enumerate(faces):
        a, b = ref.screen[i], _screen(face)
        if abs(b - a) <= _UNCHANGED_REL * max(abs(a), 1e-300):
            same += ref.areas[i]
        else:
            area, centre = _adaptive(faces[i])
            pairs[i] = [ref.areas[i], area, _GPROP, max(ref.band(i), _band(faces[i])),
                        math.dist(ref.centres[i], centre)]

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


# --------------------------------------------------------------------------- heals


def _wires(face: TopoDS_Face) -> list[TopoDS_Wire]:
    out = []
    exp = TopExp_Explorer(face, TopAbs_WIRE)
    while exp.More():
        out.append(TopoDS.Wire_s(exp.Current()))
        exp.Next()
    return out


def _ordered_edges(wire: TopoDS_Wire, face: TopoDS_Face) -> list:
    out = []
    exp = BRepTools_WireExplorer(wire, face)
    while exp.More():
        out.append(exp.Current())
        exp.Next()
    return out


def _uv(edge, face: TopoDS_Face, end: bool):
    first, last = BRep_Tool.Range_s(edge, face)
    c2d = BRep_Tool.CurveOnSurface_s(edge, face, first, last)
    if c2d is None:
        return None
    reversed_ = edge.Orientation() != TopAbs_FORWARD
    return c2d.Value(first if end == reversed_ else last)


def _vertex_keys(wire: TopoDS_Wire) -> set:
    keys = set()
    exp = TopExp_Explorer(wire, TopAbs_VERTEX)
    while exp.More():
        keys.add(hash(exp.Current()))  # OCP hashes as IsSame: TShape and location
        exp.Next()
    return keys


def _shares_vertex(face: TopoDS_Face) -> bool:
    """Two wires of the face use the same vertex."""
    wires = _wires(face)
    if len(wires) < 2:
        return False
    seen: set = set()
    for w in wires:
        keys = _vertex_keys(w)
        if keys & seen:
            return True
        seen |= keys
    return False


def _splice(a: list, b: list, face: TopoDS_Face) -> list | None:
    """Edges of wire ``a`` with wire ``b`` inserted where they share a vertex, or None.

    Of the places where an edge of ``a`` ends in a vertex that an edge of ``b``
    starts from, the one where the pcurves meet in (u, v) is taken (a seam vertex
    is on both sides of the parameter domain).
    """
    best = None
    tol = 0.0
    for k, e in enumerate(a):
        v = TopExp.LastVertex_s(e, True)
        p = _uv(e, face, end=True)
        if p is None:
            return None
        for m, f in enumerate(b):
            if not TopExp.FirstVertex_s(f, True).IsSame(v):
                continue
            q = _uv(f, face, end=False)
            if q is None:
                return None
            d = p.Distance(q)
            if best is None or d < best[0]:
                best = (d, k, m)
                tol = BRep_Tool.Tolerance_s(v)
    if best is None:
        return None
    surf = BRepAdaptor_Surface(face)
    u0, u1, v0, v1 = surf.FirstUParameter(), surf.LastUParameter(), surf.FirstVParameter(), \
        surf.LastVParameter()
    span = max(abs(u1 - u0), abs(v1 - v0), 1.0) if all(map(math.isfinite, (u0, u1, v0, v1))) \
        else 1.0
    # the pcurves meet within the vertex's tolerance (in u, v), not across the seam
    if best[0] > max(10 * max(surf.UResolution(tol), surf.VResolution(tol)), 1e-7 * span):
        return None
    _, k, m = best
    return a[: k + 1] + b[m:] + b[:m] + a[k + 1:]


def _merge_shared_vertex_wires(face: TopoDS_Face) -> TopoDS_Face | None:
    """The face with its wires that share a vertex joined into one wire, or None."""
    fwd = TopoDS.Face_s(face.Oriented(TopAbs_FORWARD))
    wires = _wires(fwd)
    edges = [_ordered_edges(w, fwd) for w in wires]
    keys = [_vertex_keys(w) for w in wires]
    joined = False
    while True:
        pair = next(((i, j) for i in range(len(edges)) for j in range(len(edges))
                     if i != j and keys[i] & keys[j]), None)
        if pair is None:
            break
        i, j = pair
        seq = _splice(edges[i], edges[j], fwd)
        if seq is None:
            seq = _splice(edges[j], edges[i], fwd)
            i, j = j, i
        if seq is None:
            return None
        edges[i], keys[i] = seq, keys[i] | keys[j]
        del edges[j], keys[j]
        joined = True
    if not joined:
        return None
    builder = BRep_Builder()
    new = TopoDS.Face_s(fwd.EmptyCopied())
    for seq in edges:
        wire = TopoDS_Wire()
        builder.MakeWire(wire)
        for e in seq:
            builder.Add(wire, e)
        wire.Closed(True)
        builder.Add(new, wire)
    if not BRepCheck_Analyzer(new).IsValid():
        return None
    return TopoDS.Face_s(new.Oriented(face.Orientation()))


def _replace_faces(shape: TopoDS_Shape, new: dict[int, TopoDS_Face]) -> TopoDS_Shape:
    faces = faces_of(shape)
    reshape = BRepTools_ReShape()
    for i, f in new.items():
        reshape.Replace(faces[i], f)
    return reshape.Apply(shape)


def _heal_shared_vertices(shape: TopoDS_Shape) -> tuple[TopoDS_Shape, str] | None:
    new = {}
    for i, face in enumerate(faces_of(shape)):
        if _shares_vertex(face):
            merged = _merge_shared_vertex_wires(face)
            if merged is not None:
                new[i] = merged
    if not new:
        return None
    return _replace_faces(shape, new), f"merge-shared-vertex-wires (faces {sorted(new)})"


def _shapefix(shape: TopoDS_Shape) -> TopoDS_Shape:
    fix = ShapeFix_Shape(shape)
    fix.Perform()
    return fix.Shape()


def _heal_faces(shape: TopoDS_Shape, indices: list[int]) -> tuple[TopoDS_Shape, str] | None:
    faces = faces_of(shape)
    new = {}
    for i in indices:
        if i >= len(faces):
            continue
        fix = ShapeFix_Face(faces[i])
        fix.Perform()
        face = fix.Face()
        if not face.IsSame(faces[i]):
            new[i] = TopoDS.Face_s(face)
    if not new:
        return None
    return _replace_faces(shape, new), f"shapefix-faces (faces {sorted(new)})"


# --------------------------------------------------------------------------- writing


def _tmp_path(path: Path) -> Path:
    fd, name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix,
                                dir=path.parent if str(path.parent) else ".")
    os.close(fd)
    return Path(name)


def _attempt(ref: _Reference, shape: TopoDS_Shape, path: Path, healed: list[str],
             step_options: dict | None = None) -> _Outcome:
    out = _Outcome(tmp=_tmp_path(path), healed=healed, shape=shape, options=step_options)
    try:
        write_shape(shape, out.tmp, step_options=step_options)
        out.back = read_shape(out.tmp)
        _compare(ref, out.back, out)
    except Exception as exc:  # a heal that fails is recorded, not raised
        msg = " ".join(str(exc).replace(str(out.tmp), str(path)).split())
        out.error = msg or type(exc).__name__
    return out


def _file_mode(path: Path) -> int:
    if path.exists():
        return path.stat().st_mode & 0o7777
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _note(res: RoundTrip) -> str:
    """One line: what is wrong with the file, what was healed, what changed within tolerance."""
    problems = []
    if not res.valid:
        faces = ", ".join(f"{i} ({'/'.join(c)})" for i, c in sorted(res.face_checks.items()))
        problems.append(f"the file re-reads invalid: faces {faces}" if faces else
                        "the file re-reads invalid (no single face fails: shell or solid level)")
    if res.faces_read != res.faces_written:
        problems.append(f"the file re-reads with {res.faces_read} faces, "
                        f"{res.faces_written} were written")
    if not res.same_area:
        problems.append(f"the total area changed by {res.area_change:+.2e} relative")
    if res.changed_faces:
        worst = max((c for c in res.area_changes if not c["within_tolerance"]),
                    key=lambda c: abs(c["change"]))
        problems.append(f"{len(res.changed_faces)} face area(s) changed beyond their "
                        f"tolerance (face {worst['face']}: {worst['change']:+.2e})")
    head = [] if res.valid_in else ["the shape in memory is not valid (BRepCheck)"]
    if res.healed:
        head.append(f"healed ({', '.join(res.healed)})")
    if problems:
        tried = len(res.attempts) - 1
        return "; ".join(head + problems) + (f" ({tried} heal(s) tried)" if tried else "")
    parts = ["; ".join(head) + ": the file re-reads valid, with the faces and areas of the "
             "shape in memory"] if head else []
    if res.area_changes:
        worst = max(res.area_changes, key=lambda c: abs(c["change"]))
        parts.append(f"{len(res.area_changes)} face area(s) changed within their edge "
                     f"tolerance (face {worst['face']}: {worst['change']:+.2e})")
    return "; ".join(parts)


def _result(path: Path, ref: _Reference, best: _Outcome, attempts: list[_Outcome],
            t0: float) -> RoundTrip:
    res = RoundTrip(
        path=str(path), valid=best.valid, faces_written=len(ref.faces),
        faces_read=best.faces_read, area_in=float(best.area_in),
        area_read=float(best.area_read), healed=list(best.healed),
        invalid_faces=sorted(best.checks), valid_in=ref.valid, face_checks=dict(best.checks),
        area_changes=best.changes, attempts=[a.record() for a in attempts],
    )
    res.note = _note(res)
    res.seconds = time.perf_counter() - t0
    return res


def write_checked(shape: Any, path: str | os.PathLike, reference: Any = None, *,
                  heal: bool = True) -> RoundTrip:
    """Write ``shape`` to ``path``, re-read the file and compare; heal when they differ.

    Parameters
    ----------
    shape : TopoDS_Shape or a CadQuery/build123d object
        What to write.
    path : str or path-like
        ``.step``/``.stp`` or ``.brep``/``.brp``.  Written atomically: a temporary file
        in the same folder, renamed over ``path`` once checked.
    reference : shape, optional
        What the re-read file must match (default ``shape``).
    heal : bool
        Try the heals of the module docstring when the plain write does not re-read
        as ``reference``; the best file is kept.

    Returns
    -------
    RoundTrip
        How the file written re-reads (``.ok``), what was healed, face by face what
        differs.

    Raises
    ------
    BRepError
        Unknown extension, missing folder, or the file cannot be written or re-read;
        the message names the file.
    """
    t0 = time.perf_counter()
    path = Path(path)
    _kind(path)
    shape = to_topods(shape)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise BRepError(f"{path}: the directory {parent} does not exist")
    ref = _Reference(to_topods(reference) if reference is not None else shape)
    attempts: list[_Outcome] = []
    try:
        try:
            plain = _attempt(ref, shape, path, [])
        except OSError as exc:
            raise BRepError(f"{path}: cannot write here ({exc.strerror})") from exc
        attempts.append(plain)
        if plain.error:
            raise BRepError(plain.error if plain.error.startswith(str(path))
                            else f"{path}: {plain.error}")
        best = plain
        if heal and (not plain.ok(ref) or plain.changes):
            best = _heal(ref, shape, path, plain, attempts)
        mode = _file_mode(path)
        os.chmod(best.tmp, mode)
        os.replace(best.tmp, path)
        best.tmp = None
    finally:
        for a in attempts:
            if a.tmp is not None:
                with contextlib.suppress(OSError):
                    a.tmp.unlink()
    return _result(path, ref, best, attempts, t0)


def _heal(ref: _Reference, shape: TopoDS_Shape, path: Path, plain: _Outcome,
          attempts: list[_Outcome]) -> _Outcome:
    """Try the heals in order from the plain write on; the best outcome."""
    best = plain

    def consider(label: str, make: Callable[[], tuple[TopoDS_Shape, str] | None],
                 base: _Outcome, options: dict | None = None) -> bool:
        """Write and re-read what ``make`` gives (None: the heal does not apply)."""
        nonlocal best
        try:
            made = make()
        except Exception as exc:  # noqa: BLE001 - OCCT's Standard_Failure and friends
            attempts.append(_Outcome(tmp=None, healed=[*base.healed, label],
                                     error=" ".join(str(exc).split()) or type(exc).__name__))
            return False
        if made is None:
            return False
        new_shape, name = made
        out = _attempt(ref, new_shape, path, [*base.healed, name], options)
        attempts.append(out)
        if out.score(ref) > best.score(ref):
            best = out
        return best.ok(ref)

    step = _kind(path) == "step"
    if plain.ok(ref):  # only faces changed within their tolerance: one writer setting
        if step and plain.changes:
            name = next(iter(_STEP_VARIANTS))
            consider(name, lambda: (shape, name), plain, _STEP_VARIANTS[name])
        return best
    # 1. topology: the file re-reads invalid or with other faces
    if not plain.valid or plain.faces_read != len(ref.faces):
        if consider("merge-shared-vertex-wires", lambda: _heal_shared_vertices(shape), plain):
            return best
        if plain.back is not None:
            def from_read():
                healed = _shapefix(plain.back)
                return (healed, "shapefix-read") if BRepCheck_Analyzer(healed).IsValid() \
                    else None

            if consider("shapefix-read", from_read, plain):
                return best
        if plain.checks and plain.faces_read == len(ref.faces):
            if consider("shapefix-faces", lambda: _heal_faces(shape, sorted(plain.checks)),
                        plain):
                return best
        if consider("shapefix-shape", lambda: (_shapefix(shape), "shapefix-shape"), plain):
            return best
    # 2. areas: writer settings, on top of the best file so far
    if step and best.options is None:
        base = best
        for name, options in _STEP_VARIANTS.items():
            if consider(name, lambda name=name: (base.shape, name), base, options):
                return best
    return best


def check_file(path: str | os.PathLike, reference: Any) -> RoundTrip:
    """Read ``path`` and compare it with ``reference``, as :func:`write_checked` does.

    For a file written elsewhere (or copied); nothing is written or healed.
    """
    t0 = time.perf_counter()
    path = Path(path)
    ref = _Reference(to_topods(reference))
    out = _Outcome(tmp=None, healed=[])
    out.back = read_shape(path)
    _compare(ref, out.back, out)
    return _result(path, ref, out, [out], t0)
