"""The Python front end: ``pipeseam.add_seams`` on CAD shapes.

Accepts an OCP ``TopoDS_Shape``, a CadQuery ``Shape`` or ``Workplane``, or a
build123d shape, and gives the seamed shape back as the same kind of object.
OCP is imported on first use only, so ``import pipeseam`` works without it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["BRepResult", "add_seams"]


@dataclass
class BRepResult:
    """The outcome of :func:`add_seams`.

    Attributes
    ----------
    shape : object
        The seamed shape, of the same kind as the input (``TopoDS_Shape``,
        CadQuery ``Shape``/``Workplane`` or build123d shape).
    report : dict
        The report of :func:`pipeseam.occ.pipeline.add_seams_to_shape` (the JSON
        content of ``pipeseam seam --report``).
    """

    shape: Any
    report: dict

    @property
    def valid(self) -> bool:
        """The output passed ``BRepCheck_Analyzer``."""
        return bool(self.report.get("valid"))

    def seamed_faces(self) -> list[int]:
        """Indices of the input faces that got a seam."""
        return [f["index"] for f in self.report["faces"] if f["seams"]]


def add_seams(shape: Any, mode: str = "split", method: str = "continuous",
              **options: Any) -> BRepResult:
    """Put an axially aligned seam on every pipe face of a CAD shape.

    Parameters
    ----------
    shape : TopoDS_Shape, CadQuery Shape or Workplane, or build123d shape
        The model.
    mode : {"split", "seam"}
        ``split`` cuts each pipe face into four-sided patches; ``seam`` keeps one
        seam edge per pipe face, the solved one.
    method : {"continuous", "edge", "edge-paper", "dijkstra"}
        Seam method (see :func:`pipeseam.solve_seam`).
    **options
        ``linear_deflection``, ``angular_deflection``, ``faces``, ``progress``,
        ``tolerance``: see :func:`pipeseam.occ.pipeline.add_seams_to_shape`.

    Returns
    -------
    BRepResult
        ``.shape`` of the same kind as ``shape``, and ``.report``.

    Raises
    ------
    MissingDependencyError
        OCP (``pip install 'pipeseam[cad]'``) is not installed.
    pipeseam.errors.OptionError
        A numeric option is not a positive finite number (``angular_deflection``: at
        most pi), or a face index is not an index of the shape's faces.
    pipeseam.occ.BRepError
        ``shape`` is not a shape, has no faces, or the mode or method is unknown.
    """
    from . import _options
    from .errors import require

    options = _options.seam_options(options)  # before anything else: no OCP needed
    require("OCP", "cad")
    from .occ.io import faces_of, from_topods, to_topods
    from .occ.pipeline import add_seams_to_shape

    topods = to_topods(shape)
    if options.get("faces") is not None:
        options["faces"] = _options.face_indices(options["faces"], len(faces_of(topods)))
    new, report = add_seams_to_shape(topods, mode=mode, method=method, **options)
    return BRepResult(from_topods(new, shape), report)
