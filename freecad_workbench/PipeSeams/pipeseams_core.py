"""pipeseam inside FreeCAD, without the GUI: finding pipeseam, passing shapes, running.

Everything here runs under ``freecadcmd``; the GUI module (:mod:`PipeSeams.gui`) only
adds the task panel, the commands and the Coin overlay on top.

How FreeCAD's interpreter finds pipeseam and OCP
------------------------------------------------
FreeCAD 0.20 carries its own OCCT (7.6) and Debian's numpy/scipy; pipeseam's OCCT
adapter needs OCP (the ``cadquery-ocp`` wheel, OCCT 7.9).  :func:`ensure_pipeseam`
first tries a plain ``import pipeseam, OCP``.  When that fails it *appends* (never
prepends) site directories to ``sys.path``, so numpy, scipy, matplotlib, pyparsing, ...
keep coming from FreeCAD's own Python (Debian's) and only what is missing there, OCP
and pipeseam, comes from the added directory.  Putting a pip-installed numpy 2 first
breaks Debian's matplotlib inside FreeCAD; pipeseam's core runs on Debian's numpy 1.24
and scipy 1.10.  The directories are, in this order:

1. ``$PIPESEAM_SITE`` (``os.pathsep``-separated), e.g. a virtual environment's
   ``lib/python3.11/site-packages``;
2. the preference ``SitePackages`` in ``User parameter:BaseApp/Preferences/Mod/PipeSeams``
   (same format);
3. the ``.venv`` of the checkout the addon lives in, when ``Mod/PipeSeams`` is a symlink
   to ``freecad_workbench/`` of a pipeseam checkout (what ``make test`` builds), and the
   checkout itself.

``.pth`` files of an added directory are processed (an editable ``pip install -e`` of
pipeseam works), except setuptools' ``distutils-precedence.pth``.

Shapes cross between FreeCAD's OCCT and OCP as files or text, never as pointers: to
pipeseam as a STEP export read by pipeseam's own reader by default (so the seams are
exactly those of ``pipeseam seam`` on that export: STEP import reorders the edges of a
face's wire and the seam's start follows that order), or as BREP text (preference
``Transfer`` = ``brep``); back to FreeCAD always as BREP text
(``BRepTools.Write_s`` on a byte stream, ``Part.Shape.importBrepFromString``).  Only OCP
is imported, never CadQuery (Debian's pyparsing, first on FreeCAD's path, breaks
CadQuery).
"""

from __future__ import annotations

import importlib
import inspect
import io
import os
import re
import site
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import FreeCAD
import Part

__all__ = [
    "METHODS",
    "MODES",
    "PARAM_GROUP",
    "PipeSeamsError",
    "SITE_ENV",
    "SeamOptions",
    "SeamRun",
    "ensure_pipeseam",
    "face_indices",
    "format_report",
    "has_curved_face",
    "import_status",
    "is_shape_object",
    "occ_to_part",
    "part_to_occ",
    "part_to_occ_as_step",
    "seam_part_shape",
    "selection_targets",
]

SITE_ENV = "PIPESEAM_SITE"
PARAM_GROUP = "User parameter:BaseApp/Preferences/Mod/PipeSeams"
MODES = ("split", "seam")
METHODS = ("continuous", "edge", "edge-paper", "dijkstra")
_SKIP_PTH = {"distutils-precedence.pth"}
_FACE_NAME = re.compile(r"^Face(\d+)$")


class PipeSeamsError(Exception):
    """A problem to report to the user in one line (bad selection, missing pipeseam, ...)."""


# --------------------------------------------------------------------------- imports

_STATE: dict[str, Any] = {"ok": False, "error": None, "added": []}


def params():
    """The addon's preference group (``FreeCAD.ParamGet``)."""
    return FreeCAD.ParamGet(PARAM_GROUP)


def site_candidates() -> list[str]:
    """Directories :func:`ensure_pipeseam` may append to ``sys.path``, in order."""
    out: list[str] = []
    for text in (os.environ.get(SITE_ENV, ""), params().GetString("SitePackages", "")):
        out += [p for p in text.split(os.pathsep) if p.strip()]
    checkout = Path(__file__).resolve().parents[2]
    ver = f"python{sys.version_info[0]}.{sys.version_info[1]}"
    venv = checkout / ".venv" / "lib" / ver / "site-packages"
    if venv.is_dir():
        out.append(str(venv))
    if (checkout / "pipeseam" / "__init__.py").is_file():
        out.append(str(checkout))
    return out


def _add_site(path: str) -> bool:
    """Append ``path`` (and what its ``.pth`` files name) to ``sys.path``."""
    p = str(Path(path).expanduser())
    if not os.path.isdir(p) or p in sys.path:
        return False
    sys.path.append(p)
    for pth in sorted(Path(p).glob("*.pth")):
        if pth.name not in _SKIP_PTH:
            try:
                site.addpackage(p, pth.name, None)
            except Exception:  # noqa: BLE001 - a broken .pth must not stop FreeCAD
                pass
    _STATE["added"].append(p)
    return True


def _try_import() -> str | None:
    """Import pipeseam's B-rep layer; the error text, or None on success."""
    try:
        import numpy
        import scipy

        if tuple(int(x) for x in numpy.__version__.split(".")[:2]) < (1, 24):
            return f"numpy {numpy.__version__} is too old (pipeseam needs >= 1.24)"
        if tuple(int(x) for x in scipy.__version__.split(".")[:2]) < (1, 10):
            return f"scipy {scipy.__version__} is too old (pipeseam needs >= 1.10)"
        importlib.import_module("OCP.TopoDS")
        importlib.import_module("pipeseam")
        importlib.import_module("pipeseam.occ.pipeline")
    except Exception as exc:  # noqa: BLE001 - any failure is reported, not raised
        return f"{type(exc).__name__}: {exc}"
    return None


def ensure_pipeseam() -> None:
    """Make ``pipeseam`` and ``OCP`` importable in FreeCAD's interpreter.

    Raises
    ------
    PipeSeamsError
        With what failed and how to fix it (install pipeseam with OCP, set
        ``PIPESEAM_SITE`` or the ``SitePackages`` preference).
    """
    if _STATE["ok"]:
        return
    err = _try_import()
    if err is not None:
        for cand in site_candidates():
            if _add_site(cand):
                err = _try_import()
                if err is None:
                    break
    if err is not None:
        _STATE["error"] = err
        raise PipeSeamsError(
            "Pipe Seams: pipeseam or OCP cannot be imported in FreeCAD's Python "
            f"({sys.executable}, Python {sys.version.split()[0]}): {err}. Install pipeseam "
            "with its 'cad' extra in a Python 3.11 environment (python3.11 -m venv VENV; "
            "VENV/bin/pip install 'pipeseam[cad]') and set the environment variable "
            f"{SITE_ENV} (or the preference SitePackages in {PARAM_GROUP}) to "
            "VENV/lib/python3.11/site-packages."
        )
    _STATE["ok"], _STATE["error"] = True, None


def import_status() -> dict:
    """``{"ok", "error", "added", "pipeseam", "OCP", "numpy"}``: where things came from."""
    try:
        ensure_pipeseam()
    except PipeSeamsError:
        pass
    out = {k: (list(v) if isinstance(v, list) else v) for k, v in _STATE.items()}
    for name in ("pipeseam", "OCP", "numpy", "scipy"):
        mod = sys.modules.get(name)
        out[name] = getattr(mod, "__file__", None) if mod else None
    return out


# --------------------------------------------------------------------------- shapes


def part_to_occ(shape: Part.Shape) -> Any:
    """FreeCAD ``Part.Shape`` -> OCP ``TopoDS_Shape`` (through BREP text)."""
    ensure_pipeseam()
    from OCP.BRep import BRep_Builder
    from OCP.BRepTools import BRepTools
    from OCP.TopoDS import TopoDS_Shape

    out = TopoDS_Shape()
    BRepTools.Read_s(out, io.BytesIO(shape.exportBrepToString().encode()), BRep_Builder())
    if out.IsNull():
        raise PipeSeamsError("the shape could not be passed to OCP (empty BREP)")
    return out


def _centroids_occ(shape: Any) -> list[tuple[float, float, float, float]]:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    from pipeseam.occ import faces_of

    out = []
    for f in faces_of(shape):
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, props)
        c = props.CentreOfMass()
        out.append((c.X(), c.Y(), c.Z(), props.Mass()))
    return out


def part_to_occ_as_step(shape: Part.Shape) -> tuple[Any, str]:
    """FreeCAD ``Part.Shape`` -> OCP shape the way ``pipeseam seam`` sees its STEP export.

    The shape is exported to STEP by FreeCAD and read back with pipeseam's own reader
    (``pipeseam.occ.read_shape``).  STEP import orders the edges of a face's wire
    differently from FreeCAD's in-memory shape, and the seam's start depends on that
    order; going through STEP makes the feature's seams the CLI's seams on the same
    model.  When the face order or the faces themselves do not survive the round trip
    (checked by centroid and area), the BREP transfer is used instead.

    Returns
    -------
    shape : TopoDS_Shape
    route : {"step", "brep"}
    """
    ensure_pipeseam()
    import tempfile

    from pipeseam.occ import read_shape
    from pipeseam.occ.io import quiet_native_output

    ref = [(f.CenterOfMass.x, f.CenterOfMass.y, f.CenterOfMass.z, f.Area) for f in shape.Faces]
    size = max(shape.BoundBox.DiagonalLength, 1e-12)
    try:
        with tempfile.TemporaryDirectory(prefix="pipeseams_") as tmp:
            path = os.path.join(tmp, "shape.step")
            with quiet_native_output():
                shape.exportStep(path)
            occ = read_shape(path)
        got = _centroids_occ(occ)
    except Exception:  # noqa: BLE001 - any failure: the direct route
        return part_to_occ(shape), "brep"
    same = len(got) == len(ref) and all(
        max(abs(a[k] - b[k]) for k in range(3)) <= 1e-6 * size
        and abs(a[3] - b[3]) <= 1e-6 * max(abs(a[3]), size * size * 1e-6)
        for a, b in zip(ref, got, strict=True))
    return (occ, "step") if same else (part_to_occ(shape), "brep")


def occ_to_part(shape: Any) -> Part.Shape:
    """OCP ``TopoDS_Shape`` -> FreeCAD ``Part.Shape`` (BREP text, format version 1)."""
    from OCP.BRepTools import BRepTools
    from OCP.TopTools import TopTools_FormatVersion

    buf = io.BytesIO()
    BRepTools.Write_s(shape, buf, False, False,
                      TopTools_FormatVersion.TopTools_FormatVersion_VERSION_1)
    out = Part.Shape()
    out.importBrepFromString(buf.getvalue().decode(), False)
    return out


def is_shape_object(obj: Any) -> bool:
    """``obj`` is a document object with a non-empty shape that has faces."""
    try:
        shape = obj.Shape
        return (not shape.isNull()) and len(shape.Faces) > 0
    except Exception:  # noqa: BLE001 - any object may be selected
        return False


def has_curved_face(shape: Part.Shape, faces: list[int] | None = None) -> bool:
    """Whether any (selected) face is not planar: a cheap test for pipe candidates."""
    try:
        fs = shape.Faces
        picked = fs if faces is None else [fs[i] for i in faces if 0 <= i < len(fs)]
        return any(not isinstance(f.Surface, Part.Plane) for f in picked)
    except Exception:  # noqa: BLE001
        return False


def face_indices(subnames: list[str] | tuple[str, ...]) -> list[int] | None:
    """0-based face indices of ``FaceN`` sub-element names; None when none is a face."""
    idx = sorted({int(m.group(1)) - 1 for s in subnames if (m := _FACE_NAME.match(s))})
    return idx or None


def selection_targets(items: list[tuple[Any, list[str]]], curved: bool = False
                      ) -> list[tuple[Any, list[str]]]:
    """The usable ``(object, face names)`` pairs of a selection.

    ``items`` are ``(object, sub-element names)`` (``Gui.Selection.getSelectionEx()``
    gives ``sel.Object, sel.SubElementNames``).  Objects without faces are dropped;
    sub-elements that are not faces are ignored (the whole object is then taken);
    face names out of range are dropped.  With ``curved``, only targets with a
    non-planar face are kept.
    """
    out: list[tuple[Any, list[str]]] = []
    seen: set[str] = set()
    for obj, subs in items:
        if not is_shape_object(obj) or obj.Name in seen:
            continue
        idx = face_indices(list(subs or []))
        n = len(obj.Shape.Faces)
        if idx is not None:
            idx = [i for i in idx if i < n]
            if not idx:
                continue
        if curved and not has_curved_face(obj.Shape, idx):
            continue
        seen.add(obj.Name)
        out.append((obj, [f"Face{i + 1}" for i in idx] if idx else []))
    return out


# --------------------------------------------------------------------------- running


@dataclass
class SeamOptions:
    """Options of one run (the task panel's fields).

    Attributes
    ----------
    mode : {"split", "seam"}
    method : {"continuous", "edge", "edge-paper", "dijkstra"}
    tolerance : float
        Tessellation chordal tolerance (linear deflection) in model units; 0: automatic
        (1e-3 of the model size).
    groups : bool
        Seams of connected pipe faces line up (pipeseam's groups); off: each face alone.
    """

    mode: str = "split"
    method: str = "continuous"
    tolerance: float = 0.0
    groups: bool = True

    def check(self) -> None:
        """Raise :class:`PipeSeamsError` on an unknown mode/method or a bad tolerance.

        The tolerance is checked by pipeseam's own option check (``pipeseam._options``,
        as in ``pipeseam seam`` and ``pipeseam.add_seams``): a positive finite number,
        or 0 for automatic.
        """
        if self.mode not in MODES:
            raise PipeSeamsError(f"mode must be one of {', '.join(MODES)}, not {self.mode!r}")
        if self.method not in METHODS:
            raise PipeSeamsError(
                f"method must be one of {', '.join(METHODS)}, not {self.method!r}")
        if isinstance(self.tolerance, int | float) and self.tolerance == 0:
            return  # automatic
        ensure_pipeseam()
        from pipeseam import _options
        from pipeseam.errors import OptionError

        try:
            _options.positive("tessellation tolerance", self.tolerance)
        except OptionError as exc:
            raise PipeSeamsError(f"{exc} (0 = automatic)") from None


@dataclass
class SeamRun:
    """The outcome of :func:`seam_part_shape`.

    Attributes
    ----------
    shape : Part.Shape
        The seamed shape (FreeCAD's kernel).
    report : dict
        pipeseam's report (see ``pipeseam.occ.pipeline.add_seams_to_shape``).
    pipe_faces, seamed_faces : int
        Pipe faces found (among the selected faces) and faces that got a seam.
    notes : list of str
        Remarks about the options (e.g. an option this pipeseam version lacks).
    transfer : {"step", "brep"}
        How the shape reached pipeseam.
    """

    shape: Part.Shape
    report: dict
    pipe_faces: int = 0
    seamed_faces: int = 0
    notes: list[str] = field(default_factory=list)
    transfer: str = "brep"


def _pipeline_options(options: SeamOptions, faces: list[int] | None) -> tuple[dict, list[str]]:
    from pipeseam.occ import pipeline

    accepted = inspect.signature(pipeline.add_seams_to_shape).parameters
    kw: dict[str, Any] = {"mode": options.mode, "method": options.method}
    notes = []
    if options.tolerance > 0:
        kw["linear_deflection"] = float(options.tolerance)
    if faces is not None:
        kw["faces"] = list(faces)
    if "groups" in accepted:
        kw["groups"] = bool(options.groups)
    elif not options.groups:
        notes.append("this pipeseam version has no groups switch: connected seams are "
                     "always chained")
    return kw, notes


def seam_part_shape(shape: Part.Shape, options: SeamOptions | None = None,
                    faces: list[int] | None = None, transfer: str | None = None) -> SeamRun:
    """Run pipeseam on a FreeCAD shape.

    Parameters
    ----------
    shape : Part.Shape
        The model (its placement included).
    options : SeamOptions, optional
    faces : list of int, optional
        0-based indices of the only faces to seam (``Face3`` is 2); default all.
    transfer : {"step", "brep"}, optional
        How the shape reaches pipeseam: ``"step"`` (default; preference ``Transfer``)
        as pipeseam reads a STEP export, so the seams equal ``pipeseam seam`` on that
        export (:func:`part_to_occ_as_step`); ``"brep"``: BREP text, slightly faster.

    Returns
    -------
    SeamRun

    Raises
    ------
    PipeSeamsError
        pipeseam/OCP missing, an empty shape, bad options, or pipeseam rejected the input.
    """
    options = options or SeamOptions()
    options.check()
    if shape is None or shape.isNull() or not shape.Faces:
        raise PipeSeamsError("the shape has no faces")
    ensure_pipeseam()
    from pipeseam.errors import PipeseamError
    from pipeseam.occ import pipeline

    transfer = transfer or params().GetString("Transfer", "step") or "step"
    kw, notes = _pipeline_options(options, faces)
    if transfer == "step":
        occ, route = part_to_occ_as_step(shape)
        if route != "step":
            notes.append("the STEP transfer changed the faces: the shape went as BREP")
        transfer = route
    elif transfer == "brep":
        occ = part_to_occ(shape)
    else:
        raise PipeSeamsError(f"transfer must be 'step' or 'brep', not {transfer!r}")
    try:
        new, report = pipeline.add_seams_to_shape(occ, **kw)
    except PipeseamError as exc:
        raise PipeSeamsError(f"pipeseam rejected the shape: {exc}") from exc
    entries = report["faces"]
    chosen = [e for e in entries if faces is None or e["index"] in faces]
    run = SeamRun(occ_to_part(new), report,
                  pipe_faces=sum(e["role"] == "pipe" for e in chosen),
                  seamed_faces=sum(bool(e["seams"]) for e in entries), notes=notes,
                  transfer=transfer)
    return run


def format_report(run: SeamRun, label: str = "", faces: list[int] | None = None) -> str:
    """The Report-view text: pipe faces found, method per face, faces skipped and why."""
    rep = run.report
    head = (f"Pipe Seams{': ' + label if label else ''}: {run.pipe_faces} pipe face(s) found, "
            f"{run.seamed_faces} seamed (mode {rep.get('mode')}, method {rep.get('method')}); "
            f"output {'valid' if rep.get('valid') else 'NOT valid'}, "
            f"{len(run.shape.Faces)} faces")
    lines = [head]
    for e in rep["faces"]:
        if faces is not None and e["index"] not in faces:
            continue
        name = f"Face{e['index'] + 1}"
        if e["seams"]:
            lines.append(f"  {name}: {e['role']}, seamed, method {e['method']}, "
                         f"{len(e['seams'])} seam polyline(s)")
        else:
            lines.append(f"  {name}: {e['role']}, skipped: {e['note'] or 'no seam'}")
    if rep.get("note"):
        lines.append(f"  note: {rep['note']}")
    lines += [f"  note: {n}" for n in run.notes]
    return "\n".join(lines) + "\n"
