"""The FreeCAD addon in real FreeCAD 0.20 (Debian's ``freecad-python3``).

Each test runs a script in ``freecadcmd`` or in the FreeCAD GUI (offscreen) in a
subprocess with a timeout; the script writes its findings as JSON.  Skipped only where
FreeCAD is not installed, and a failure instead when the environment variable ``CI`` is
set (CI installs FreeCAD).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "freecad_workbench"))
from PipeSeams.launch import ADDON_DIR, freecad_binaries, run_freecad  # noqa: E402

BINS = freecad_binaries()

# Prepended to every script: collect results in OUT, never let an exception escape
# (freecadcmd would print it and run the file a second time).
PRELUDE = """
import json, os, sys, traceback
OUT = {}
def finish(gui=False):
    with open(os.environ["RESULT"], "w") as fh:
        json.dump(OUT, fh, default=str)
    if gui:
        sys.stdout.flush()
        os._exit(0)
"""


def _require(name: str) -> None:
    if BINS[name] is None:
        msg = f"FreeCAD is not installed ({name} not found; apt-get install freecad-python3)"
        if os.environ.get("CI"):
            pytest.fail(msg + "; CI must install it (.ci/run)")
        pytest.skip(msg)


def _run(body: str, tmp_path: Path, *, gui: bool = False, home: Path | None = None,
         env: dict | None = None, timeout: float = 120) -> tuple[dict, subprocess.CompletedProcess]:
    _require("freecad" if gui else "freecadcmd")
    script = tmp_path / ("gui_case.py" if gui else "cmd_case.py")
    wrapped = "try:\n" + textwrap.indent(textwrap.dedent(body), "    ") + (
        "\nexcept Exception:\n    OUT['error'] = traceback.format_exc()\n"
        f"finish(gui={gui})\n")
    script.write_text(PRELUDE + wrapped)
    result = tmp_path / "result.json"
    full_env = {"RESULT": str(result), **(env or {})}
    proc = run_freecad(script, home or tmp_path / "home", gui=gui, env=full_env, timeout=timeout)
    assert result.is_file(), f"no result from FreeCAD:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    out = json.loads(result.read_text())
    assert "error" not in out, out["error"]
    return out, proc


def test_headless_document_object_recompute_report(tmp_path):
    out, proc = _run("""
        import FreeCAD, Part
        from PipeSeams import feature, samples, pipeseams_core as core
        OUT["status"] = core.import_status()
        doc = FreeCAD.newDocument("T")
        src = doc.addObject("Part::Feature", "PipeRun")
        src.Shape = samples.pipe_run()
        doc.recompute()
        f = feature.make_seams_feature(doc, src)
        OUT["created"] = dict(type=f.TypeId, pipe=f.PipeFaces, seamed=f.SeamedFaces,
                              faces=len(f.Shape.Faces), valid=f.Shape.isValid(),
                              src_hidden=not src.Visibility, report=f.Report,
                              methods=[e["method"] for e in json.loads(f.ReportData)["faces"]])
        # parametric: a new source shape is seamed again on recompute
        src.Shape = samples.pipe_run(radius=4.0, length=25.0)
        doc.recompute()
        OUT["recomputed"] = dict(volume=f.Shape.Volume, src_volume=src.Shape.Volume,
                                 seamed=f.SeamedFaces,
                                 faces=len(f.Shape.Faces), valid=f.Shape.isValid())
        f.Mode = "seam"
        doc.recompute()
        OUT["seam_mode"] = dict(faces=len(f.Shape.Faces), seamed=f.SeamedFaces)
        f.Groups = False
        doc.recompute()
        OUT["no_groups"] = dict(seamed=f.SeamedFaces, valid=f.Shape.isValid())
        # saved and reopened: the proxy comes back and recomputes
        path = os.path.join(os.environ["TMPDIR_CASE"], "seams.FCStd")
        doc.saveAs(path)
        name = f.Name
        FreeCAD.closeDocument(doc.Name)
        doc = FreeCAD.openDocument(path)
        g = doc.getObject(name)
        src = doc.getObject("PipeRun")
        g.touch()
        doc.recompute()
        OUT["reopened"] = dict(proxy=type(g.Proxy).__name__, seamed=g.SeamedFaces)
        # only selected faces: the tube's outer wall
        tube = doc.addObject("Part::Feature", "Tube")
        tube.Shape = samples.hollow_tube()
        doc.recompute()
        t = feature.make_seams_feature(doc, tube, ["Face1"])
        OUT["faces_only"] = dict(seamed=[e["index"] for e in json.loads(t.ReportData)["faces"]
                                         if e["seams"]], report=t.Report)
        # bad input: reported, document unchanged
        box = doc.addObject("Part::Box", "Box")
        doc.recompute()
        names = sorted(o.Name for o in doc.Objects)
        errors = []
        for call in (lambda: feature.make_seams_feature(doc, box),
                     lambda: feature.make_seams_feature(doc, src, options=core.SeamOptions(mode="bogus")),
                     lambda: core.seam_part_shape(Part.Shape())):
            try:
                call()
                errors.append(None)
            except core.PipeSeamsError as exc:
                errors.append(str(exc))
        OUT["bad"] = dict(errors=errors, unchanged=names == sorted(o.Name for o in doc.Objects),
                          box_visible=box.Visibility)
        OUT["selection"] = [[o.Name, s] for o, s in core.selection_targets(
            [(box, []), (src, ["Edge1"]), (tube, ["Face2", "Face9"])], curved=True)]
        from PipeSeams.axis_overlay import axis_field_overlay
        ov = axis_field_overlay(src.Shape)
        OUT["overlay"] = dict(segments=len(ov.segments), seams=len(ov.seams), faces=ov.faces,
                              edges=len(ov.to_shape().Edges))
    """, tmp_path, env={"TMPDIR_CASE": str(tmp_path)})
    st = out["status"]
    assert st["ok"] and st["pipeseam"] and st["OCP"], st
    assert st["numpy"].startswith("/usr/lib/python3/"), "FreeCAD's own (Debian) numpy comes first"
    c = out["created"]
    assert c["type"] == "Part::FeaturePython" and c["valid"] and c["src_hidden"]
    assert (c["pipe"], c["seamed"], c["faces"]) == (3, 3, 8)  # 3 pipe faces split in two
    assert c["methods"][:3] == ["continuous"] * 3
    assert "3 pipe face(s) found, 3 seamed" in c["report"] and "Face4: near_planar, skipped" in c["report"]
    assert "3 pipe face(s) found" in proc.stdout  # printed to the Report view / console
    r = out["recomputed"]
    assert r["valid"] and r["seamed"] == 3 and r["faces"] == 8
    length = 2 * 25.0 + np.pi / 2 * 20.0
    assert abs(r["volume"] - np.pi * 4.0**2 * length) < 1e-3 * r["volume"]  # the new source
    assert abs(r["volume"] - r["src_volume"]) < 1e-6 * r["volume"]
    assert out["seam_mode"] == {"faces": 5, "seamed": 3}
    assert out["no_groups"] == {"seamed": 3, "valid": True}
    assert out["reopened"] == {"proxy": "PipeSeamsFeature", "seamed": 3}
    assert out["faces_only"]["seamed"] == [0] and "Face4" not in out["faces_only"]["report"]
    errs = out["bad"]["errors"]
    assert all(errs), errs
    assert "no face of Box could be seamed" in errs[0] and "mode must be one of" in errs[1]
    assert "no faces" in errs[2]
    assert out["bad"]["unchanged"] and out["bad"]["box_visible"]
    assert out["selection"] == [["PipeRun", []]]  # box: planar; tube: Face2 is an annulus
    ov = out["overlay"]
    assert ov["faces"] == [0, 1, 2] and ov["seams"] == 3 and ov["segments"] > 300
    assert ov["edges"] > ov["segments"]


def test_missing_pipeseam_is_reported_clearly(tmp_path):
    """An addon copy outside the checkout, with no site configured: a clear message."""
    home = tmp_path / "home"
    mod = home / ".local" / "share" / "FreeCAD" / "Mod"
    mod.mkdir(parents=True)
    shutil.copytree(ADDON_DIR, mod / "PipeSeams", ignore=shutil.ignore_patterns("__pycache__"))
    out, _ = _run("""
        import FreeCAD, Part
        from PipeSeams import pipeseams_core as core
        try:
            core.seam_part_shape(Part.makeCylinder(1, 2))
            OUT["message"] = None
        except core.PipeSeamsError as exc:
            OUT["message"] = str(exc)
    """, tmp_path, home=home, env={"PIPESEAM_SITE": str(tmp_path / "nowhere")})
    msg = out["message"]
    assert msg and "pipeseam or OCP cannot be imported" in msg and "PIPESEAM_SITE" in msg


def test_gui_commands_offscreen(tmp_path):
    out, proc = _run("""
        import FreeCAD, FreeCADGui as Gui
        OUT["listed"] = "PipeSeamsWorkbench" in Gui.listWorkbenches()
        Gui.activateWorkbench("PipeSeamsWorkbench")
        OUT["active"] = Gui.activeWorkbench().MenuText
        from PipeSeams import gui, samples
        doc = FreeCAD.newDocument("G")
        objs = samples.add_assembly(doc)
        box = doc.addObject("Part::Box", "Box")
        doc.recompute()
        add, axis = gui.AddSeamsCommand(), gui.ShowAxisFieldCommand()
        Gui.Selection.clearSelection()
        OUT["inactive_empty"] = [add.IsActive(), axis.IsActive()]
        Gui.Selection.addSelection(box)
        OUT["box"] = [add.IsActive(), axis.IsActive()]
        # bad input through the command: reported, nothing added
        n = len(doc.Objects)
        Gui.runCommand("PipeSeams_AddSeams")
        gui.LAST_PANEL.accept()
        OUT["box_unchanged"] = len(doc.Objects) == n and box.Visibility
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(objs[0])
        Gui.runCommand("PipeSeams_AddSeams")
        OUT["panel"] = bool(Gui.Control.activeDialog())
        gui.LAST_PANEL.mode.setCurrentIndex(1)  # "seam"
        gui.LAST_PANEL.accept()
        made = [o for o in doc.Objects if o.TypeId == "Part::FeaturePython"]
        OUT["made"] = [[o.Name, o.Mode, o.SeamedFaces, len(o.Shape.Faces),
                        o.ViewObject.Proxy.__class__.__name__] for o in made]
        OUT["src_visible"] = objs[0].ViewObject.Visibility
        OUT["dialog_closed"] = not Gui.Control.activeDialog()
        # double-click editing: the panel edits the feature's options and recomputes
        Gui.ActiveDocument.setEdit(made[0].Name)
        gui.LAST_PANEL.method.setCurrentIndex(gui.METHODS.index("edge"))
        gui.LAST_PANEL.accept()
        OUT["edited"] = [made[0].Method, sorted({e["method"] for e in json.loads(
            made[0].ReportData)["faces"] if e["seams"] and e["role"] == "pipe"})]
        # Hex mesh: registered, in the toolbar; a box is refused, the seamed run meshed
        from PySide import QtGui
        OUT["registered"] = [c in Gui.listCommands() for c in gui.COMMANDS]
        bars = [b for b in Gui.getMainWindow().findChildren(QtGui.QToolBar)
                if b.windowTitle() == "Pipe Seams"]
        OUT["toolbar"] = [a.text() for b in bars for a in b.actions()]
        hexcmd = gui.HexMeshCommand()
        Gui.Selection.clearSelection()
        OUT["hex_inactive_empty"] = hexcmd.IsActive()
        Gui.Selection.addSelection(box)
        n = len(doc.Objects)
        Gui.runCommand("PipeSeams_HexMesh")
        OUT["hex_box_unchanged"] = len(doc.Objects) == n and not gui.LAST_HEX_MESHES
        gui.params().SetFloat("HexMeshSize", 1.5)
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(made[0])
        OUT["hex_active"] = hexcmd.IsActive()
        Gui.runCommand("PipeSeams_HexMesh")
        OUT["hex"] = [[m.TypeId, m.Source.Name, m.Size, m.HexShare, m.FemMesh.HexaCount,
                       m.FemMesh.VolumeCount, m.FemMesh.NodeCount,
                       json.loads(m.ReportData)["nodes"]] for m in gui.LAST_HEX_MESHES]
        OUT["hex_in_doc"] = [o.Name for o in doc.Objects if o.TypeId == "Fem::FemMeshObject"]
        OUT["hex_view"] = [m.ViewObject is not None for m in gui.LAST_HEX_MESHES]
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(objs[1], ["Face1", "Face4"])
        OUT["axis_active"] = axis.IsActive()
        Gui.runCommand("PipeSeams_ShowAxisField")
        sg = Gui.ActiveDocument.ActiveView.getSceneGraph()
        OUT["overlay"] = [sg.getChild(i).getName() for i in range(sg.getNumChildren())].count(
            gui.OVERLAY_NAME)
        OUT["objects_after_overlay"] = len(doc.Objects)
        Gui.runCommand("PipeSeams_ClearAxisField")
        OUT["cleared"] = [sg.getChild(i).getName() for i in range(sg.getNumChildren())].count(
            gui.OVERLAY_NAME)
    """, tmp_path, gui=True)
    assert out["listed"] and out["active"] == "Pipe Seams"
    assert out["inactive_empty"] == [False, False]
    assert out["box"] == [True, False]  # a box has faces, but no curved one
    assert out["box_unchanged"]
    assert out["panel"] and out["dialog_closed"]
    assert out["made"] == [["PipeSeams", "seam", 3, 5, "ViewProviderPipeSeams"]]
    assert out["src_visible"] is False
    assert out["edited"][0] == "edge" and out["edited"][1] and set(out["edited"][1]) <= {
        "edge", "dijkstra"}
    assert all(out["registered"]) and "Hex mesh" in out["toolbar"]
    assert out["hex_inactive_empty"] is False and out["hex_box_unchanged"] and out["hex_active"]
    assert len(out["hex"]) == 1 and out["hex_in_doc"] == ["HexMesh"] and all(out["hex_view"])
    typ, src, size, share, hexa, volumes, nodes, rep_nodes = out["hex"][0]
    assert (typ, src, size, share) == ("Fem::FemMeshObject", "PipeSeams", 1.5, 1.0)
    assert hexa == volumes > 1000 and nodes == rep_nodes  # the solid run: an O-grid rod
    assert "Pipe Seams: Box: no hexahedra" in proc.stdout + proc.stderr
    assert out["axis_active"] and out["overlay"] == 1 and out["cleared"] == 0
    assert out["objects_after_overlay"] == 6  # the overlay is not a document object
    assert "no face of Box could be seamed" in proc.stdout + proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr


# Volume of each hexahedron of FEM's mesh (six pyramids to the centre, node order as
# FEM/SMESH keeps it), computed in FreeCAD from FemMesh.Nodes and getElementNodes.
_FEM_HEX_VOLUMES = """
import numpy as np
def fem_hex_volumes(fem):
    ids = sorted(fem.Nodes)
    row = {n: i for i, n in enumerate(ids)}
    x = np.array([tuple(fem.Nodes[n]) for n in ids])
    h = np.array([[row[n] for n in fem.getElementNodes(e)] for e in fem.Volumes])
    p = x[h]
    ctr = p.mean(axis=1)
    vol = np.zeros(len(p))
    for f in ((0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)):
        a, b, c, d = (p[:, v] for v in f)
        fc = 0.25 * (a + b + c + d)
        for u, w in ((a, b), (b, c), (c, d), (d, a)):
            vol += np.einsum("ej,ej->e", np.cross(w - fc, u - fc), ctr - fc) / 6.0
    return vol, x
"""


def test_hex_mesh_fem_object_headless(tmp_path):
    """*Hex mesh* without the GUI: a seamed hollow elbow becomes a Fem::FemMeshObject
    of hexahedra only, read back by FEM (.unv and .inp) with pipeseam's counts."""
    pytest.importorskip("OCP")
    from cad_fixtures.pipes import hex_pipe
    from pipeseam.occ.io import write_shape

    fx = hex_pipe("elbow", True)  # r 4 / 3, quarter arc R 10
    write_shape(fx.shape, tmp_path / "elbow.brep")
    out, proc = _run(_FEM_HEX_VOLUMES + textwrap.dedent("""
        import FreeCAD, Part
        from PipeSeams import feature, hexmesh, pipeseams_core as core
        tmp = os.environ["TMPDIR_CASE"]
        doc = FreeCAD.newDocument("H")
        src = doc.addObject("Part::Feature", "Elbow")
        src.Shape = Part.read(os.path.join(tmp, "elbow.brep"))
        doc.recompute()
        seams = feature.make_seams_feature(doc, src)
        obj, rep = hexmesh.make_hex_mesh(doc, seams, size=0.8)
        fem = obj.FemMesh
        vol, x = fem_hex_volumes(fem)
        bb = seams.Shape.BoundBox
        OUT["unv"] = dict(type=obj.TypeId, fem=obj.isDerivedFrom("Fem::FemMeshObject"),
                          hexa=fem.HexaCount, volumes=fem.VolumeCount, tetra=fem.TetraCount,
                          pyramids=fem.PyramidCount, prisms=fem.PrismCount, nodes=fem.NodeCount,
                          report=rep, text=obj.HexReport, share=obj.HexShare, size=obj.Size,
                          source=obj.Source.Name, positive=int((vol > 0).sum()),
                          negative=int((vol < 0).sum()), mesh_volume=float(abs(vol.sum())),
                          solid_volume=seams.Shape.Volume,
                          lo=x.min(axis=0).tolist(), hi=x.max(axis=0).tolist(),
                          bb=[bb.XMin, bb.YMin, bb.ZMin, bb.XMax, bb.YMax, bb.ZMax],
                          outside=sum(seams.Shape.distToShape(Part.Vertex(*p))[0] > 1e-6
                                      and not seams.Shape.isInside(FreeCAD.Vector(*p), 1e-6, True)
                                      for p in x[::7]))
        inp, rep2 = hexmesh.make_hex_mesh(doc, src, size=0.8, fmt="inp", name="HexMeshInp")
        OUT["inp"] = dict(hexa=inp.FemMesh.HexaCount, volumes=inp.FemMesh.VolumeCount,
                          nodes=inp.FemMesh.NodeCount, report_nodes=rep2["nodes"])
        path = os.path.join(tmp, "hex.FCStd")
        doc.saveAs(path)
        name = obj.Name
        FreeCAD.closeDocument(doc.Name)
        doc = FreeCAD.openDocument(path)
        again = doc.getObject(name)
        OUT["reopened"] = [again.FemMesh.HexaCount, again.FemMesh.NodeCount,
                           json.loads(again.ReportData)["nodes"]]
        box = doc.addObject("Part::Box", "Box")
        doc.recompute()
        names = sorted(o.Name for o in doc.Objects)
        errors = []
        for call in (lambda: hexmesh.make_hex_mesh(doc, box),
                     lambda: hexmesh.make_hex_mesh(doc, again.Source, size=-1.0),
                     lambda: hexmesh.make_hex_mesh(doc, again.Source, layers=0),
                     lambda: hexmesh.hex_mesh_shape(Part.makeCircle(2.0))):
            try:
                call()
                errors.append(None)
            except core.PipeSeamsError as exc:
                errors.append(str(exc))
        OUT["bad"] = dict(errors=errors, unchanged=names == sorted(o.Name for o in doc.Objects))
    """), tmp_path, env={"TMPDIR_CASE": str(tmp_path)})
    u = out["unv"]
    assert u["type"] == "Fem::FemMeshObject" and u["fem"] and u["source"] == "PipeSeams"
    # hexahedra only, all oriented alike (none inverted or folded), pipeseam's counts
    assert u["hexa"] == u["volumes"] == u["report"]["overall"]["hexahedra"] > 500
    assert u["tetra"] == u["pyramids"] == u["prisms"] == 0
    assert sorted([u["positive"], u["negative"]]) == [0, u["hexa"]]
    assert u["nodes"] == u["report"]["nodes"]
    assert u["share"] == u["report"]["overall"]["hex_share"] == 1.0 and u["size"] == 0.8
    assert u["report"]["overall"]["min_sj"]["min"] >= 0.7
    assert "100.0%" in u["text"] and "hollow pipe" in u["text"]
    # the mesh fills the solid: volume within the facets' chord error, nodes inside it
    assert abs(u["mesh_volume"] - u["solid_volume"]) < 0.03 * u["solid_volume"]
    solid_mesh_volume = u["report"]["solids"][0]["mesh_volume"]
    assert abs(u["mesh_volume"] - solid_mesh_volume) < 1e-6 * solid_mesh_volume
    # the elbow: r 4 around a quarter arc R 10 from the origin (along z) to (10, 0, 10)
    assert np.allclose(u["lo"], [-4, -4, 0], atol=0.05) and np.allclose(u["hi"], [10, 4, 14], atol=0.05)
    assert all(a >= b - 1e-6 for a, b in zip(u["lo"], u["bb"][:3], strict=True))
    assert all(a <= b + 1e-6 for a, b in zip(u["hi"], u["bb"][3:], strict=True))
    assert u["outside"] == 0
    # .inp through FEM's Abaqus reader: the same mesh (the unseamed source, seamed by pipeseam)
    i = out["inp"]
    assert i["hexa"] == i["volumes"] == u["hexa"] and i["nodes"] == i["report_nodes"] == u["nodes"]
    assert out["reopened"] == [u["hexa"], u["nodes"], u["nodes"]]
    errs = out["bad"]["errors"]
    assert all(errs), errs
    assert "no hexahedra" in errs[0] and "size must be positive" in errs[1]
    assert "layers" in errs[2] and "no solid" in errs[3]
    assert out["bad"]["unchanged"]
    assert "hex mesh: Elbow (seams)" in proc.stdout and "Traceback" not in proc.stdout + proc.stderr


def _hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    d = np.linalg.norm(a[:, None] - b[None], axis=2)
    return float(max(d.min(axis=1).max(), d.min(axis=0).max()))


@pytest.mark.parametrize("mode", ["split", "seam"])
def test_same_as_pipeseam_seam_on_step(tmp_path, mode):
    pytest.importorskip("OCP")
    out, _ = _run(f"""
        import FreeCAD, Part
        from PipeSeams import feature, samples, pipeseams_core as core
        doc = FreeCAD.newDocument("S")
        src = doc.addObject("Part::Feature", "Assembly")
        src.Shape = Part.makeCompound([samples.pipe_run(), samples.reducer(origin=(30, 25, 0))])
        doc.recompute()
        tmp = os.environ["TMPDIR_CASE"]
        src.Shape.exportStep(os.path.join(tmp, "model.step"))
        f = feature.make_seams_feature(doc, src, options=core.SeamOptions(mode="{mode}"))
        f.Shape.exportBrep(os.path.join(tmp, "freecad.brep"))
        OUT["report"] = json.loads(f.ReportData)
        OUT["faces"] = len(f.Shape.Faces)
    """, tmp_path, env={"TMPDIR_CASE": str(tmp_path)})
    cli = subprocess.run([sys.executable, "-m", "pipeseam.cli", "seam", str(tmp_path / "model.step"),
                          "-o", str(tmp_path / "cli.step"), "--report", str(tmp_path / "cli.json"),
                          "--mode", mode, "-q"], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert cli.returncode == 0, cli.stderr
    from pipeseam.occ import faces_of, read_shape

    ours, theirs = out["report"], json.loads((tmp_path / "cli.json").read_text())
    assert out["faces"] == len(faces_of(read_shape(tmp_path / "cli.step")))
    assert out["faces"] == len(faces_of(read_shape(tmp_path / "freecad.brep")))
    assert len(ours["faces"]) == len(theirs["faces"])
    n_seams = 0
    for a, b in zip(ours["faces"], theirs["faces"], strict=True):
        assert (a["role"], a["method"], len(a["seams"])) == (b["role"], b["method"], len(b["seams"]))
        assert a["output_faces"] == b["output_faces"]
        for sa, sb in zip(a["seams"], b["seams"], strict=True):
            assert _hausdorff(np.array(sa), np.array(sb)) < 1e-6  # model size ~ 80
            n_seams += 1
    assert n_seams >= 6


def test_fem_example_mesh_follows_seams(tmp_path):
    _require("freecadcmd")
    res = subprocess.run([sys.executable, str(ROOT / "examples" / "freecad_fem_example.py")],
                         capture_output=True, text=True, timeout=240, cwd=tmp_path)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    line = next(ln for ln in res.stdout.splitlines() if ln.startswith("FEM_RESULT "))
    r = json.loads(line[len("FEM_RESULT "):])
    assert r["valid"] and r["seamed_faces"] == r["pipe_faces"] == 3
    assert r["seam_edges"] == 3 and r["faces_after"] == r["faces_before"] + 3
    # mesh nodes on every seam edge, about one per mesh size along it
    for got, expected in zip(r["nodes_on_seam_edges"], r["expected_nodes_per_seam"], strict=True):
        assert got >= expected - 1
    # the unseamed mesh has (at most) the two end points on the straight pipes' seams
    assert r["unseamed_nodes_on_seam_curves"][0] <= 2 and r["unseamed_nodes_on_seam_curves"][2] <= 2
