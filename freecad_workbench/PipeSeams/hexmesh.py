"""*Hex mesh*: pipeseam's hexahedral volume mesh of a shape, as a FEM mesh object.

No GUI code here (runs under ``freecadcmd``).  The shape (a *Pipe Seams* feature's or
any Part object's) goes to pipeseam the way the seam feature sends it
(:func:`PipeSeams.pipeseams_core.part_to_occ_as_step`); ``pipeseam.mesh(shape,
size=..., volume=True)`` seams it in split mode and builds hexahedra on the pipe-like
solids (tetrahedra on the others) with gmsh, which writes an I-DEAS universal file
(``.unv``); FEM's own reader (``Fem.read``) reads it into a ``FemMesh``, and a
``Fem::FemMeshObject`` named *HexMesh* gets it.  The mesh report (hexahedron share,
element and node counts, scaled Jacobian) is kept on the object (``HexReport``,
``ReportData``) and printed to the Report view.  Abaqus ``.inp`` works too
(``fmt="inp"``, FEM's ``feminout.importInpMesh``).
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from typing import Any

import FreeCAD
import Part

from .pipeseams_core import PipeSeamsError, ensure_pipeseam, is_shape_object, part_to_occ_as_step

__all__ = ["FORMATS", "HexMeshRun", "format_hex_report", "hex_mesh_shape", "make_hex_mesh"]

#: Mesh files FreeCAD's FEM reads back here, and how.
FORMATS = ("unv", "inp")
GROUP = "Hex mesh"


@dataclass
class HexMeshRun:
    """The outcome of :func:`hex_mesh_shape`.

    Attributes
    ----------
    fem_mesh : Fem.FemMesh
        The volume mesh as FEM reads it (nodes used by the volume elements only).
    report : dict
        pipeseam's mesh report (``report["volume"]``: per solid and overall kind,
        element counts, ``hex_share``, ``min_sj``).
    nodes : int
        Nodes of the volume elements, as pipeseam made them.
    size : float
        The element size used (pipeseam's default when none was given).
    transfer : {"step", "brep"}
        How the shape reached pipeseam.
    """

    fem_mesh: Any
    report: dict
    nodes: int
    size: float
    transfer: str = "step"

    @property
    def volume_report(self) -> dict:
        return self.report.get("volume") or {}


def _check_size(size: Any) -> float | None:
    """``None`` or 0: automatic; else a positive finite number (pipeseam's check)."""
    if size is None or (isinstance(size, int | float) and size == 0):
        return None
    ensure_pipeseam()
    from pipeseam import _options
    from pipeseam.errors import OptionError

    try:
        return float(_options.positive("size", size))
    except OptionError as exc:
        raise PipeSeamsError(f"{exc} (0 = automatic)") from None


def _read_fem(path: str, fmt: str) -> Any:
    if fmt == "unv":
        import Fem

        return Fem.read(path)
    from feminout import importInpMesh

    return importInpMesh.read(path)


def hex_mesh_shape(shape: Part.Shape, size: float | None = None, layers: int | None = None,
                   fmt: str = "unv") -> HexMeshRun:
    """Mesh a FreeCAD shape's solids with pipeseam (hexahedra on the pipe-like ones).

    Parameters
    ----------
    shape : Part.Shape
        With at least one solid.
    size : float, optional
        Element size in model units; None or 0: pipeseam's default (1/40 of the
        bounding-box diagonal).
    layers : int, optional
        Elements through a hollow pipe's wall (default from the size, at least 2).
    fmt : {"unv", "inp"}
        The file gmsh writes and FEM reads.

    Raises
    ------
    PipeSeamsError
        pipeseam/OCP/gmsh missing, no solid, bad options, pipeseam rejected the shape,
        FEM could not read the mesh, or no hexahedron was made.
    """
    if fmt not in FORMATS:
        raise PipeSeamsError(f"format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    if shape is None or shape.isNull() or not shape.Solids:
        raise PipeSeamsError("the shape has no solid to mesh")
    size = _check_size(size)
    ensure_pipeseam()
    import numpy as np

    import pipeseam
    from pipeseam.errors import PipeseamError

    if layers is not None:
        from pipeseam.meshing.hex import check_layers

        try:
            layers = check_layers(layers)
        except PipeseamError as exc:
            raise PipeSeamsError(str(exc)) from None
    occ, route = part_to_occ_as_step(shape)
    with tempfile.TemporaryDirectory(prefix="pipeseams_hex_") as tmp:
        path = os.path.join(tmp, f"mesh.{fmt}")
        try:
            res = pipeseam.mesh(occ, size=size, volume=True, layers=layers, output=path)
        except PipeseamError as exc:
            raise PipeSeamsError(f"pipeseam could not mesh the shape: {exc}") from exc
        except Exception as exc:  # noqa: BLE001 - gmsh's own failures: one line, no traceback
            raise PipeSeamsError(f"pipeseam could not mesh the shape: "
                                 f"{type(exc).__name__}: {exc}") from exc
        try:
            fem = _read_fem(path, fmt)
        except Exception as exc:  # noqa: BLE001 - FEM's reader: reported in one line
            raise PipeSeamsError(f"FEM could not read the mesh ({fmt}): {exc}") from exc
    vol = res.volume
    used = set()
    for conn in vol.elements.values():
        used.update(np.unique(conn).tolist())
    run = HexMeshRun(fem, res.report, len(used), float(res.report["size"]), route)
    overall = run.volume_report.get("overall", {})
    if not overall.get("hexahedra"):
        kinds = "; ".join(f"solid {e['volume']}: {e['kind']}"
                          for e in run.volume_report.get("solids", []))
        raise PipeSeamsError(f"no hexahedra: no pipe-like solid ({kinds or 'no solid'})")
    if fem.VolumeCount != overall.get("elements"):
        raise PipeSeamsError(f"FEM read {fem.VolumeCount} volume elements of "
                             f"{overall.get('elements')}")
    return run


def format_hex_report(run: HexMeshRun, label: str = "") -> str:
    """The Report-view text: element counts, hexahedron share, quality, per solid."""
    vol = run.volume_report
    o = vol["overall"]
    q = o["min_sj"]
    share = 100 * (o["hex_share"] or 0.0)
    head = (f"Pipe Seams hex mesh{': ' + label if label else ''}: {o['elements']} volume "
            f"elements ({o.get('hexahedra', 0)} hexahedra, {share:.1f}%), {run.nodes} nodes, "
            f"size {run.size:.4g}; minSJ min {q['min']:.2f} mean {q['mean']:.2f}")
    lines = [head]
    for e in vol["solids"]:
        lines.append(f"  solid {e['volume']}: {e['kind']}, {e['elements']} elements, "
                     f"{100 * (e['hex_share'] or 0.0):.0f}% hexahedra")
    lines += [f"  note: {n}" for n in vol.get("notes", [])]
    return "\n".join(lines) + "\n"


def _summary(run: HexMeshRun) -> dict:
    vol = run.volume_report
    return {"size": run.size, "nodes": run.nodes, "transfer": run.transfer,
            "overall": vol.get("overall"), "solids": vol.get("solids"),
            "notes": vol.get("notes", []), "layers": vol.get("layers")}


def make_hex_mesh(doc: Any, source: Any, size: float | None = None, layers: int | None = None,
                  fmt: str = "unv", name: str = "HexMesh") -> tuple[Any, dict]:
    """Mesh ``source`` (a *Pipe Seams* feature or any object with solids) and add a
    ``Fem::FemMeshObject`` with the mesh to ``doc``.

    The object also gets ``Source`` (link), ``Size`` (the size used), ``HexShare``,
    ``HexReport`` (the Report-view text) and ``ReportData`` (the summary as JSON).  On
    any failure the document is left as it was and :class:`PipeSeamsError` says why.

    Returns
    -------
    obj : App.DocumentObject
        The new ``Fem::FemMeshObject``.
    report : dict
        ``size``, ``nodes``, ``overall`` (element counts, ``hex_share``, ``min_sj``),
        ``solids``, ``notes``, ``layers``, ``transfer``.
    """
    if not is_shape_object(source):
        raise PipeSeamsError(f"{getattr(source, 'Label', source)!r} has no shape to mesh")
    run = hex_mesh_shape(source.Shape, size, layers, fmt)
    summary = _summary(run)
    text = format_hex_report(run, source.Label)
    doc.openTransaction("Hex mesh")
    obj = None
    try:
        obj = doc.addObject("Fem::FemMeshObject", name)
        obj.Label = f"{source.Label} (hex mesh)"
        obj.FemMesh = run.fem_mesh
        obj.addProperty("App::PropertyLink", "Source", GROUP, "The meshed object")
        obj.addProperty("App::PropertyFloat", "Size", GROUP, "Element size used")
        obj.addProperty("App::PropertyFloat", "HexShare", GROUP, "Share of hexahedra")
        obj.addProperty("App::PropertyString", "HexReport", GROUP, "pipeseam's mesh report")
        obj.addProperty("App::PropertyString", "ReportData", GROUP, "The report as JSON")
        obj.Source, obj.Size = source, run.size
        obj.HexShare = float(summary["overall"]["hex_share"] or 0.0)
        obj.HexReport, obj.ReportData = text, json.dumps(summary)
        for prop in ("Size", "HexShare", "HexReport"):
            obj.setEditorMode(prop, 1)
        obj.setEditorMode("ReportData", 2)
        doc.recompute()
        doc.commitTransaction()
    except Exception as exc:
        label = getattr(obj, "Name", None)
        doc.abortTransaction()
        if label and doc.getObject(label) is not None:
            doc.removeObject(label)
        raise PipeSeamsError(f"the FEM mesh object could not be made: {exc}") from exc
    FreeCAD.Console.PrintMessage(text)
    return obj, summary
