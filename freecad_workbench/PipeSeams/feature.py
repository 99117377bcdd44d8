"""The parametric *Pipe Seams* document object (``Part::FeaturePython``).

Its shape is its source's shape with seams on the pipe faces; it recomputes when the
source (or one of its own options) changes.  No GUI code here: the view provider is in
:mod:`PipeSeams.gui` and is attached only when the GUI is up.
"""

from __future__ import annotations

import json
from typing import Any

import FreeCAD

from .pipeseams_core import (
    METHODS,
    MODES,
    PipeSeamsError,
    SeamOptions,
    face_indices,
    format_report,
    is_shape_object,
    seam_part_shape,
)

__all__ = ["PipeSeamsFeature", "make_seams_feature", "options_of", "run_status"]

GROUP = "Pipe Seams"


class PipeSeamsFeature:
    """Proxy of the feature: properties, and ``execute`` that runs pipeseam."""

    def __init__(self, obj: Any) -> None:
        obj.addProperty("App::PropertyLinkSub", "Source", GROUP,
                        "The object to seam; with face names, only those faces are seamed")
        obj.addProperty("App::PropertyEnumeration", "Mode", GROUP,
                        "split: pipe faces cut into 4-sided patches; seam: one seam edge each")
        obj.Mode = list(MODES)
        obj.addProperty("App::PropertyEnumeration", "Method", GROUP, "Seam method")
        obj.Method = list(METHODS)
        obj.addProperty("App::PropertyFloat", "Tolerance", GROUP,
                        "Tessellation tolerance (linear deflection, model units); 0 = automatic")
        obj.addProperty("App::PropertyBool", "Groups", GROUP,
                        "Line up the seams of connected pipe faces")
        obj.Groups = True
        obj.addProperty("App::PropertyString", "Report", GROUP, "Outcome of the last recompute")
        obj.addProperty("App::PropertyString", "ReportData", GROUP,
                        "pipeseam's JSON report of the last recompute")
        obj.addProperty("App::PropertyInteger", "PipeFaces", GROUP, "Pipe faces found")
        obj.addProperty("App::PropertyInteger", "SeamedFaces", GROUP, "Faces that got a seam")
        for name in ("Report", "PipeFaces", "SeamedFaces"):
            obj.setEditorMode(name, 1)
        obj.setEditorMode("ReportData", 2)
        obj.Proxy = self

    def execute(self, obj: Any) -> None:
        """Seam the source's shape.  Never raises: a failure is reported and the shape
        becomes an unchanged copy of the source (``ReportData`` holds ``{"error": ...}``)."""
        src, subs = _source(obj)
        if src is None:
            self._fail(obj, "no source object", None)
            return
        faces = face_indices(subs)
        try:
            run = seam_part_shape(src.Shape, options_of(obj), faces)
        except PipeSeamsError as exc:
            self._fail(obj, str(exc), src)
            return
        except Exception as exc:  # noqa: BLE001 - never into FreeCAD's console as a traceback
            self._fail(obj, f"{type(exc).__name__}: {exc}", src)
            return
        obj.Shape = run.shape
        obj.Report = format_report(run, src.Label, faces)
        obj.ReportData = json.dumps(run.report)
        obj.PipeFaces, obj.SeamedFaces = run.pipe_faces, run.seamed_faces
        FreeCAD.Console.PrintMessage(obj.Report)

    @staticmethod
    def _fail(obj: Any, message: str, src: Any) -> None:
        if src is not None and is_shape_object(src):
            obj.Shape = src.Shape.copy()
        obj.Report = f"Pipe Seams: {message}"
        obj.ReportData = json.dumps({"error": message})
        obj.PipeFaces = obj.SeamedFaces = 0
        FreeCAD.Console.PrintError(f"Pipe Seams ({obj.Label}): {message}\n")

    def onDocumentRestored(self, obj: Any) -> None:
        """Re-attach the proxy after loading a document."""
        obj.Proxy = self

    def __getstate__(self) -> None:
        return None

    def __setstate__(self, state: Any) -> None:
        return None

    dumps, loads = __getstate__, __setstate__


def _source(obj: Any) -> tuple[Any, list[str]]:
    link = obj.Source
    if not link:
        return None, []
    src, subs = link[0], link[1]
    if isinstance(subs, str):
        subs = [subs]
    return src, [s for s in subs if s]


def options_of(obj: Any) -> SeamOptions:
    """The feature's options as :class:`SeamOptions`."""
    return SeamOptions(mode=str(obj.Mode), method=str(obj.Method),
                       tolerance=float(obj.Tolerance), groups=bool(obj.Groups))


def run_status(obj: Any) -> str | None:
    """The error of the feature's last recompute, or None when it seamed."""
    try:
        data = json.loads(obj.ReportData or "{}")
    except ValueError:
        return "no report"
    return data.get("error")


def make_seams_feature(doc: Any, source: Any, faces: list[str] | None = None,
                       options: SeamOptions | None = None, hide_source: bool = True) -> Any:
    """Add a *Pipe Seams* feature on ``source`` (optionally only its faces ``faces``).

    The feature is recomputed at once; the source is hidden.  When pipeseam fails or no
    face can be seamed, the feature is removed again, the document is left as it was
    and :class:`PipeSeamsError` says why.

    Parameters
    ----------
    doc : App.Document
    source : App.DocumentObject with a ``Shape``
    faces : list of str, optional
        Face names (``"Face3"``) to seam; default all faces.
    options : SeamOptions, optional
    hide_source : bool
        Hide the source object (nothing is deleted).

    Returns
    -------
    App.DocumentObject
        The new ``Part::FeaturePython``.

    Raises
    ------
    PipeSeamsError
    """
    options = options or SeamOptions()
    options.check()
    if not is_shape_object(source):
        raise PipeSeamsError(f"{getattr(source, 'Label', source)!r} has no faces to seam")
    doc.openTransaction("Add pipe seams")
    obj = None
    try:
        obj = doc.addObject("Part::FeaturePython", "PipeSeams")
        PipeSeamsFeature(obj)
        obj.Label = f"{source.Label} (seams)"
        obj.Source = (source, list(faces or []))
        obj.Mode, obj.Method = options.mode, options.method
        obj.Tolerance, obj.Groups = float(options.tolerance), bool(options.groups)
        if FreeCAD.GuiUp:
            from .gui import ViewProviderPipeSeams

            ViewProviderPipeSeams(obj.ViewObject)
        obj.recompute()
        obj.purgeTouched()
        err = run_status(obj)
        if err is None and obj.SeamedFaces == 0:
            err = f"no face of {source.Label} could be seamed ({obj.PipeFaces} pipe face(s))"
        if err is not None:
            raise PipeSeamsError(err)
        if hide_source:
            source.Visibility = False
        doc.commitTransaction()
        return obj
    except Exception:
        name = getattr(obj, "Name", None)
        doc.abortTransaction()
        if name and doc.getObject(name) is not None:
            doc.removeObject(name)
        raise
