"""The GUI side of *Pipe Seams*: commands, task panel, view provider, axis overlay.

Thin on purpose: the work is done by :mod:`PipeSeams.pipeseams_core` and
:mod:`PipeSeams.feature`.  No command raises into FreeCAD's console: every failure is
caught, printed with ``FreeCAD.Console.PrintError`` and leaves the document unchanged.
"""

from __future__ import annotations

from typing import Any

import FreeCAD
import FreeCADGui as Gui

from . import icon
from .axis_overlay import axis_field_overlay
from .feature import make_seams_feature
from .pipeseams_core import (
    METHODS,
    MODES,
    PipeSeamsError,
    SeamOptions,
    ensure_pipeseam,
    face_indices,
    params,
    selection_targets,
)

__all__ = ["COMMANDS", "HexMeshCommand", "SeamsTaskPanel", "ViewProviderPipeSeams",
           "clear_overlays", "overlay_nodes", "register_commands", "show_overlay"]

COMMANDS = ("PipeSeams_AddSeams", "PipeSeams_ShowAxisField", "PipeSeams_ClearAxisField",
            "PipeSeams_HexMesh")
OVERLAY_NAME = "PipeSeamsAxisField"

#: The task panel last opened (tests drive it: ``gui.LAST_PANEL.accept()``).
LAST_PANEL: SeamsTaskPanel | None = None
#: ``(view, node)`` of the overlays on screen.
_OVERLAYS: list[tuple[Any, Any]] = []


def _error(message: str) -> None:
    FreeCAD.Console.PrintError(message.rstrip("\n") + "\n")


def _selection(curved: bool = False) -> list[tuple[Any, list[str]]]:
    items = [(s.Object, list(s.SubElementNames)) for s in Gui.Selection.getSelectionEx()]
    return selection_targets(items, curved=curved)


def _saved_options() -> SeamOptions:
    p = params()
    opts = SeamOptions(mode=p.GetString("Mode", "split"), method=p.GetString("Method", "continuous"),
                       tolerance=p.GetFloat("Tolerance", 0.0), groups=p.GetBool("Groups", True))
    if opts.mode not in MODES:
        opts.mode = "split"
    if opts.method not in METHODS:
        opts.method = "continuous"
    return opts


def _save_options(opts: SeamOptions) -> None:
    p = params()
    p.SetString("Mode", opts.mode)
    p.SetString("Method", opts.method)
    p.SetFloat("Tolerance", float(opts.tolerance))
    p.SetBool("Groups", bool(opts.groups))


# --------------------------------------------------------------------------- task panel


class SeamsTaskPanel:
    """Options of *Add pipe seams* (mode, method, tessellation tolerance, groups).

    With ``targets`` it creates one feature per ``(object, face names)``; with
    ``feature`` it edits that feature's options and recomputes it.
    """

    def __init__(self, targets: list[tuple[Any, list[str]]] | None = None,
                 feature: Any = None) -> None:
        from PySide import QtGui

        self.targets, self.feature, self.created = list(targets or []), feature, []
        opts = _saved_options()
        if feature is not None:
            from .feature import options_of

            opts = options_of(feature)
        self.form = QtGui.QWidget()
        self.form.setWindowTitle("Pipe seams")
        lay = QtGui.QFormLayout(self.form)
        self.mode = QtGui.QComboBox()
        self.mode.addItems(list(MODES))
        self.mode.setCurrentIndex(MODES.index(opts.mode))
        self.mode.setToolTip("split: pipe faces cut into 4-sided patches (for transfinite "
                             "meshing); seam: each pipe face keeps one seam edge")
        self.method = QtGui.QComboBox()
        self.method.addItems(list(METHODS))
        self.method.setCurrentIndex(METHODS.index(opts.method))
        self.tolerance = QtGui.QDoubleSpinBox()
        self.tolerance.setDecimals(4)
        self.tolerance.setRange(0.0, 1e6)
        self.tolerance.setSpecialValueText("automatic")
        self.tolerance.setValue(opts.tolerance)
        self.tolerance.setToolTip("Tessellation chordal tolerance in model units "
                                  "(automatic: 1/1000 of the model size)")
        self.groups = QtGui.QCheckBox("Line up seams of connected pipe faces")
        self.groups.setChecked(opts.groups)
        what = (f"Seams on: {', '.join(_describe(o, f) for o, f in self.targets)}"
                if self.targets else f"Editing {feature.Label}" if feature else "")
        lay.addRow(QtGui.QLabel(what))
        lay.addRow("Mode", self.mode)
        lay.addRow("Method", self.method)
        lay.addRow("Tessellation tolerance", self.tolerance)
        lay.addRow("Groups", self.groups)

    def options(self) -> SeamOptions:
        """The options as set in the panel."""
        return SeamOptions(mode=self.mode.currentText(), method=self.method.currentText(),
                           tolerance=float(self.tolerance.value()),
                           groups=bool(self.groups.isChecked()))

    def getStandardButtons(self) -> int:
        from PySide import QtGui

        return int(QtGui.QDialogButtonBox.Ok | QtGui.QDialogButtonBox.Cancel)

    def accept(self) -> bool:
        """Create (or update) the feature(s); failures are reported, never raised."""
        opts = self.options()
        try:
            opts.check()
            _save_options(opts)
            if self.feature is not None:
                self._update(opts)
            else:
                self._create(opts)
        except Exception as exc:  # noqa: BLE001 - never into the console as a traceback
            _error(f"Pipe Seams: {exc}")
        self._close()
        return True

    def _create(self, opts: SeamOptions) -> None:
        for obj, faces in self.targets:
            try:
                self.created.append(make_seams_feature(obj.Document, obj, faces, opts))
            except PipeSeamsError as exc:
                _error(f"Pipe Seams: {obj.Label}: {exc}; the document is unchanged")
        if self.created:
            doc = self.created[0].Document
            doc.recompute()
            Gui.Selection.clearSelection()

    def _update(self, opts: SeamOptions) -> None:
        f = self.feature
        f.Mode, f.Method = opts.mode, opts.method
        f.Tolerance, f.Groups = float(opts.tolerance), bool(opts.groups)
        f.Document.recompute()

    def reject(self) -> bool:
        self._close()
        return True

    def _close(self) -> None:
        Gui.Control.closeDialog()
        if self.feature is not None and Gui.ActiveDocument is not None:
            Gui.ActiveDocument.resetEdit()


def _describe(obj: Any, faces: list[str]) -> str:
    return f"{obj.Label} ({', '.join(faces)})" if faces else obj.Label


# --------------------------------------------------------------------------- view provider


class ViewProviderPipeSeams:
    """View provider: icon, the source as child, double-click edits the options."""

    def __init__(self, vobj: Any) -> None:
        vobj.Proxy = self
        try:
            vobj.LineWidth = 2.0
        except Exception:  # noqa: BLE001 - cosmetic
            pass

    def attach(self, vobj: Any) -> None:
        self.Object = vobj.Object

    def getIcon(self) -> str:
        return icon("PipeSeams")

    def claimChildren(self) -> list:
        src = getattr(self.Object, "Source", None)
        return [src[0]] if src else []

    def setEdit(self, vobj: Any, mode: int = 0) -> bool:
        if mode != 0:
            return False
        global LAST_PANEL
        LAST_PANEL = SeamsTaskPanel(feature=vobj.Object)
        Gui.Control.showDialog(LAST_PANEL)
        return True

    def unsetEdit(self, vobj: Any, mode: int = 0) -> bool:
        Gui.Control.closeDialog()
        return True

    def doubleClicked(self, vobj: Any) -> bool:
        Gui.ActiveDocument.setEdit(vobj.Object.Name)
        return True

    def onDelete(self, vobj: Any, subelements: Any) -> bool:
        """Show the source again when the seams are deleted."""
        src = getattr(vobj.Object, "Source", None)
        if src:
            src[0].Visibility = True
        return True

    def __getstate__(self) -> None:
        return None

    def __setstate__(self, state: Any) -> None:
        return None

    dumps, loads = __getstate__, __setstate__


# --------------------------------------------------------------------------- overlay


def _line_node(coin: Any, polylines: list, rgb: tuple, width: float) -> Any:
    sep = coin.SoSeparator()
    col = coin.SoBaseColor()
    col.rgb = rgb
    style = coin.SoDrawStyle()
    style.lineWidth = width
    pts = [p for line in polylines for p in line]
    coords = coin.SoCoordinate3()
    coords.point.setValues(0, len(pts), pts)
    lines = coin.SoLineSet()
    lines.numVertices.setValues(0, len(polylines), [len(line) for line in polylines])
    for child in (col, style, coords, lines):
        sep.addChild(child)
    return sep


def show_overlay(overlay: Any, view: Any = None) -> Any:
    """Draw an :class:`AxisOverlay` in the 3D view (not in the document); the node."""
    from pivy import coin

    view = view or Gui.ActiveDocument.ActiveView
    root = coin.SoSeparator()
    root.setName(OVERLAY_NAME)
    light = coin.SoLightModel()
    light.model = coin.SoLightModel.BASE_COLOR
    root.addChild(light)
    if overlay.segments:
        root.addChild(_line_node(coin, [list(s) for s in overlay.segments], (0.1, 0.3, 0.9), 1.5))
    if overlay.seams:
        root.addChild(_line_node(coin, overlay.seams, (0.85, 0.1, 0.1), 4.0))
    view.getSceneGraph().addChild(root)
    _OVERLAYS.append((view, root))
    return root


def overlay_nodes() -> list:
    """The overlay nodes on screen."""
    return [node for _, node in _OVERLAYS]


def clear_overlays() -> int:
    """Remove every overlay; how many there were."""
    n = 0
    while _OVERLAYS:
        view, node = _OVERLAYS.pop()
        try:
            view.getSceneGraph().removeChild(node)
            n += 1
        except Exception:  # noqa: BLE001 - the view may be closed already
            pass
    return n


# --------------------------------------------------------------------------- commands


class AddSeamsCommand:
    """*Add pipe seams*: a parametric seamed copy of each selected object (or faces)."""

    def GetResources(self) -> dict:
        return {"Pixmap": icon("PipeSeams_AddSeams"), "MenuText": "Add pipe seams",
                "ToolTip": "Seam the pipe faces of the selected objects (or only the selected "
                           "faces): a parametric copy with axially aligned seams"}

    def IsActive(self) -> bool:
        try:
            return FreeCAD.ActiveDocument is not None and bool(_selection())
        except Exception:  # noqa: BLE001
            return False

    def Activated(self) -> None:
        global LAST_PANEL
        try:
            targets = _selection()
            if not targets:
                raise PipeSeamsError("select objects with faces, or faces, first")
            ensure_pipeseam()
            if Gui.Control.activeDialog():
                raise PipeSeamsError("close the open task dialog first")
            LAST_PANEL = SeamsTaskPanel(targets)
            Gui.Control.showDialog(LAST_PANEL)
        except Exception as exc:  # noqa: BLE001 - never into the console as a traceback
            _error(f"{exc}" if str(exc).startswith("Pipe Seams") else f"Pipe Seams: {exc}")


class ShowAxisFieldCommand:
    """*Show axis field*: axis directions and seams of the selected pipe faces, drawn
    as a temporary overlay in the 3D view (not saved, the document is not touched)."""

    def GetResources(self) -> dict:
        return {"Pixmap": icon("PipeSeams_AxisField"), "MenuText": "Show axis field",
                "ToolTip": "Draw the axis directions (blue) and the seams (red) of the "
                           "selected pipe faces as a temporary overlay"}

    def IsActive(self) -> bool:
        try:
            return Gui.ActiveDocument is not None and bool(_selection(curved=True))
        except Exception:  # noqa: BLE001
            return False

    def Activated(self) -> None:
        try:
            targets = _selection(curved=True)
            if not targets:
                raise PipeSeamsError("select pipe faces or objects with pipe faces first")
            clear_overlays()
            for obj, faces in targets:
                try:
                    ov = axis_field_overlay(obj.Shape, face_indices(faces))
                except PipeSeamsError as exc:
                    _error(f"Pipe Seams: {obj.Label}: {exc}")
                    continue
                show_overlay(ov)
                skipped = "".join(f"; Face{i + 1} skipped: {why}" for i, why in ov.skipped.items())
                FreeCAD.Console.PrintMessage(
                    f"Pipe Seams: axis field of {obj.Label}: {len(ov.faces)} pipe face(s), "
                    f"{len(ov.segments)} directions, {len(ov.seams)} seam(s){skipped}\n")
        except Exception as exc:  # noqa: BLE001
            _error(f"{exc}" if str(exc).startswith("Pipe Seams") else f"Pipe Seams: {exc}")


class ClearAxisFieldCommand:
    """*Clear axis field*: remove the overlays."""

    def GetResources(self) -> dict:
        return {"Pixmap": icon("PipeSeams_ClearAxisField"), "MenuText": "Clear axis field",
                "ToolTip": "Remove the axis-field overlays from the 3D view"}

    def IsActive(self) -> bool:
        return bool(_OVERLAYS)

    def Activated(self) -> None:
        try:
            clear_overlays()
        except Exception as exc:  # noqa: BLE001
            _error(f"Pipe Seams: {exc}")


class HexMeshCommand:
    """*Hex mesh*: a ``Fem::FemMeshObject`` with pipeseam's hexahedral mesh of each
    selected object (a *Pipe Seams* feature or any object with solids).

    The element size is the preference ``HexMeshSize`` (0, the default: pipeseam's
    automatic size, 1/40 of the bounding-box diagonal); the layers through a hollow
    pipe's wall the preference ``HexMeshLayers`` (0: from the size)."""

    def GetResources(self) -> dict:
        return {"Pixmap": icon("PipeSeams_HexMesh"), "MenuText": "Hex mesh",
                "ToolTip": "Mesh the selected seamed object with hexahedra (pipe solids; "
                           "tetrahedra elsewhere) and add it as a FEM mesh object"}

    @staticmethod
    def targets() -> list:
        return [o for o, _ in _selection() if o.Shape.Solids]

    def IsActive(self) -> bool:
        try:
            return FreeCAD.ActiveDocument is not None and bool(self.targets())
        except Exception:  # noqa: BLE001
            return False

    def Activated(self) -> None:
        global LAST_HEX_MESHES
        LAST_HEX_MESHES = []
        try:
            from .hexmesh import make_hex_mesh

            objs = self.targets()
            if not objs:
                raise PipeSeamsError("select an object with solids (a seamed pipe) first")
            ensure_pipeseam()
            p = params()
            size, layers = p.GetFloat("HexMeshSize", 0.0), p.GetInt("HexMeshLayers", 0)
            for obj in objs:
                try:
                    made, _ = make_hex_mesh(obj.Document, obj, size=size or None,
                                            layers=layers or None)
                    LAST_HEX_MESHES.append(made)
                except PipeSeamsError as exc:
                    _error(f"Pipe Seams: {obj.Label}: {exc}; the document is unchanged")
            if LAST_HEX_MESHES:
                Gui.Selection.clearSelection()
        except Exception as exc:  # noqa: BLE001 - never into the console as a traceback
            _error(f"{exc}" if str(exc).startswith("Pipe Seams") else f"Pipe Seams: {exc}")


#: The FEM mesh objects the last *Hex mesh* made (tests read them).
LAST_HEX_MESHES: list = []


def register_commands() -> None:
    """Register the commands with FreeCAD (once)."""
    for name, cmd in zip(COMMANDS, (AddSeamsCommand(), ShowAxisFieldCommand(),
                                    ClearAxisFieldCommand(), HexMeshCommand()), strict=True):
        if name not in Gui.listCommands():
            Gui.addCommand(name, cmd)
