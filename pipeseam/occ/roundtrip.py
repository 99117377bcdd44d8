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

This module writes, re-reads and picks the best file; the measures and the comparison
with the shape in memory are in ``_compare``, the heals that change the shape in
``_heal``.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .._options import _file_mode
from ..errors import require
from ._pool import model_jobs, pool
from .errors import BRepError
from .io import _kind, faces_of, read_shape, to_topods, write_shape

require("OCP", "cad")

from OCP.BRepCheck import BRepCheck_Analyzer  # noqa: E402
from OCP.TopoDS import TopoDS_Shape  # noqa: E402

from ._compare import AREA_REL, _compare, _Outcome, _Reference  # noqa: E402
from ._heal import _heal_faces, _heal_shared_vertices, _shapefix  # noqa: E402

__all__ = ["AREA_REL", "RoundTrip", "check_file", "write_checked"]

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
    except BaseException:  # an interrupt: the caller never sees this temporary
        with contextlib.suppress(OSError):
            out.tmp.unlink()
        raise
    return out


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
                  heal: bool = True, valid: bool | None = None, jobs: int = 1) -> RoundTrip:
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
    valid : bool, optional
        Whether ``reference`` passes ``BRepCheck_Analyzer``, when the caller knows it
        already (the pipeline's report says so); checked here otherwise.
    jobs : int
        With 2 or more, a forked worker measures ``reference`` while the file is
        written and re-read (the result is the same).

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
    ref_shape = to_topods(reference) if reference is not None else shape
    ref_faces = faces_of(ref_shape)
    # a worker measures the shape in memory while this process writes and re-reads
    jobs = model_jobs(jobs, len(ref_faces))
    with pool(min(int(jobs), 2), ref_faces, 2) as workers:
        ref = _Reference(ref_shape, valid, None if jobs <= 1 else workers, ref_faces)
        return _write_checked(ref, shape, path, heal, t0)


def _write_checked(ref: _Reference, shape: TopoDS_Shape, path: Path, heal: bool,
                   t0: float) -> RoundTrip:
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
        if heal and not plain.ok(ref):  # faces changed within their tolerance only: ok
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
