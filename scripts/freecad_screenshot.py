"""Make ``docs/freecad.png``: FreeCAD showing a seamed pipe assembly.

Run with any Python 3 (it starts FreeCAD's GUI under ``xvfb-run`` itself)::

    .venv/bin/python scripts/freecad_screenshot.py [OUTPUT.png]

Inside FreeCAD it builds the sample assembly (pipe run, hollow tube, reducer), puts a
*Pipe Seams* feature (mode ``split``) on each part, colours the seamed patches, shows the
axis field of the pipe run, and saves a grab of the main window.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _launch(out: Path) -> int:
    sys.path.insert(0, str(ROOT / "freecad_workbench"))
    from PipeSeams.launch import run_freecad

    with tempfile.TemporaryDirectory(prefix="pipeseams_shot_") as home:
        res = run_freecad(Path(__file__).resolve(), home, gui=True, xvfb=True, timeout=240,
                          env={"PIPESEAMS_SHOT": str(out.resolve())})
    if res.returncode != 0 or not out.is_file():
        print(res.stdout[-3000:], res.stderr[-3000:], file=sys.stderr)
        return 1
    print(f"wrote {out}")
    return 0


def _colour_patches(obj) -> None:
    """Alternate two blues over the faces cut from pipe faces; planar faces grey."""
    import json

    report = json.loads(obj.ReportData)
    colours = [(0.75, 0.75, 0.75, 0.0)] * len(obj.Shape.Faces)
    for entry in report.get("faces", []):
        if entry["seams"]:
            for k, i in enumerate(entry["output_faces"]):
                if i < len(colours):
                    colours[i] = (0.35, 0.6, 0.9, 0.0) if k % 2 == 0 else (0.2, 0.4, 0.75, 0.0)
    obj.ViewObject.DiffuseColor = colours
    obj.ViewObject.LineColor = (0.05, 0.05, 0.05)
    obj.ViewObject.LineWidth = 2.5


def shoot(path: str) -> None:
    """Build, seam, draw and grab (inside FreeCAD's GUI)."""
    import FreeCAD
    import FreeCADGui as Gui
    from PipeSeams import feature, gui, samples
    from PipeSeams.axis_overlay import axis_field_overlay
    from PySide import QtCore, QtGui

    mw = Gui.getMainWindow()
    mw.resize(1400, 900)
    mw.showMaximized()
    Gui.activateWorkbench("PipeSeamsWorkbench")
    doc = FreeCAD.newDocument("PipeAssembly")
    seamed = [feature.make_seams_feature(doc, obj) for obj in samples.add_assembly(doc)]
    doc.recompute()
    for obj in seamed:
        _colour_patches(obj)
    gui.show_overlay(axis_field_overlay(seamed[0].Source[0].Shape, max_segments=500))
    for dock in mw.findChildren(QtGui.QDockWidget):
        if dock.objectName() == "Python console":
            dock.hide()
        elif dock.objectName() in ("Report view", "Combo View"):
            dock.show()
    view = Gui.ActiveDocument.ActiveView
    view.viewIsometric()
    Gui.SendMsgToActiveView("ViewFit")
    Gui.Selection.clearSelection()
    for _ in range(20):
        Gui.updateGui()
    # QWidget.grab() does not capture the OpenGL 3D view: render it offscreen and paint
    # it where the view widget is.
    shot = mw.grab()
    widget = mw.findChild(QtGui.QMdiArea).activeSubWindow().widget()
    origin = widget.mapTo(mw, QtCore.QPoint(0, 0))
    with tempfile.TemporaryDirectory() as tmp:
        img = os.path.join(tmp, "view.png")
        view.saveImage(img, widget.width(), widget.height(), "Current")
        painter = QtGui.QPainter(shot)
        painter.drawImage(origin, QtGui.QImage(img))
        painter.end()
    shot.save(path)


if "FreeCAD" in sys.modules:  # inside FreeCAD
    import FreeCAD

    if FreeCAD.GuiUp and os.environ.get("PIPESEAMS_SHOT"):
        try:
            shoot(os.environ["PIPESEAMS_SHOT"])
        except Exception:  # noqa: BLE001 - report and leave with an error status
            import traceback

            traceback.print_exc()
            sys.stdout.flush()
            os._exit(1)
        sys.stdout.flush()
        os._exit(0)
elif __name__ == "__main__":
    sys.exit(_launch(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "freecad.png"))
