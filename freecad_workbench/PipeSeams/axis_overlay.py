"""The *Show axis field* overlay's geometry: axis directions and seams of pipe faces.

No GUI code: :func:`axis_field_overlay` gives plain point lists (and a ``Part`` compound
via :meth:`AxisOverlay.to_shape`); :mod:`PipeSeams.gui` draws them with Coin.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import FreeCAD
import Part

from .pipeseams_core import PipeSeamsError, ensure_pipeseam, part_to_occ

__all__ = ["AxisOverlay", "axis_field_overlay"]


@dataclass
class AxisOverlay:
    """Axis directions and seams of pipe faces, for drawing.

    Attributes
    ----------
    segments : list of ((x, y, z), (x, y, z))
        Short line segments centred on mesh vertices along the axis direction.
    seams : list of list of (x, y, z)
        Seam polylines, loop to loop.
    faces : list of int
        The pipe faces drawn (0-based).
    skipped : dict
        Face index -> why it was not drawn.
    """

    segments: list = field(default_factory=list)
    seams: list = field(default_factory=list)
    faces: list = field(default_factory=list)
    skipped: dict = field(default_factory=dict)

    def to_shape(self) -> Part.Shape:
        """A compound of line edges (axis segments) and polyline wires (seams)."""
        edges = [Part.LineSegment(FreeCAD.Vector(*a), FreeCAD.Vector(*b)).toShape()
                 for a, b in self.segments]
        wires = [Part.makePolygon([FreeCAD.Vector(*p) for p in s]) for s in self.seams
                 if len(s) >= 2]
        return Part.makeCompound(edges + wires)


def _solve_for_overlay(fm: Any, role: Any, next_id: int) -> Any:
    import numpy as np

    from pipeseam import solve_seam
    from pipeseam.occ.refine import RefineError, refine_face_mesh

    mesh = fm
    for opts in ({}, {"band": None}, {"band": None, "relax": 0}):
        try:
            mesh = refine_face_mesh(fm, first_id=next_id, **opts)
            break
        except (RefineError, ValueError):
            continue
    ends = role.end_loops or (0, 1)
    nodes = mesh.loops[ends[0]].nodes if len(mesh.loops) > ends[0] else None
    start = int(nodes[len(nodes) // 4]) if nodes is not None and len(nodes) else None
    seam = solve_seam(np.asarray(mesh.vertices), np.asarray(mesh.faces), start=start)
    return mesh, seam


def axis_field_overlay(shape: Part.Shape, faces: list[int] | None = None,
                       length: float | None = None, max_segments: int = 4000) -> AxisOverlay:
    """The axis field and seam of each pipe face of ``shape`` (or of ``faces`` only).

    Parameters
    ----------
    shape : Part.Shape
    faces : list of int, optional
        0-based faces to draw; default all pipe faces.
    length : float, optional
        Segment length in model units; default 0.8 mean mesh edge length.
    max_segments : int
        At most this many axis segments in all (vertices are thinned evenly).

    Raises
    ------
    PipeSeamsError
        pipeseam/OCP missing, no faces, or no pipe face among ``faces``.
    """
    if shape is None or shape.isNull() or not shape.Faces:
        raise PipeSeamsError("the shape has no faces")
    ensure_pipeseam()
    import numpy as np

    from pipeseam.errors import PipeseamError
    from pipeseam.occ import classify_faces, model_size, tessellate
    from pipeseam.occ.refine import DEFAULT_ANGULAR_DEFLECTION

    occ = part_to_occ(shape)
    fms = tessellate(occ, None, DEFAULT_ANGULAR_DEFLECTION)
    roles = classify_faces(fms, model_size(occ))
    out = AxisOverlay()
    wanted = range(len(fms)) if faces is None else [i for i in faces if 0 <= i < len(fms)]
    picked = []
    for i in wanted:
        if roles[i].role != "pipe":
            out.skipped[i] = f"not a pipe: {roles[i].note}"
        else:
            picked.append(i)
    if not picked:
        raise PipeSeamsError("no pipe face among the selected faces")
    next_id = 1 + max((int(fm.node_global.max()) for fm in fms if len(fm.node_global)),
                      default=0)
    solved = []
    for i in picked:
        try:
            mesh, seam = _solve_for_overlay(fms[i], roles[i], next_id)
        except (PipeseamError, ValueError, IndexError) as exc:
            out.skipped[i] = f"seam not solved: {exc}"
            continue
        next_id += len(mesh.vertices)
        solved.append((i, mesh, seam))
    if not solved:
        raise PipeSeamsError("no seam could be solved: " + "; ".join(
            f"Face{i + 1}: {why}" for i, why in out.skipped.items()))
    total = sum(len(m.vertices) for _, m, s in solved if s.axis is not None)
    stride = max(1, int(np.ceil(total / max(max_segments, 1))))
    for i, mesh, seam in solved:
        out.faces.append(i)
        out.seams += [np.asarray(p, float).tolist() for p in seam.polylines]
        if seam.axis is None:
            out.skipped[i] = "no axis field (contingency seam only)"
            continue
        V, F = np.asarray(mesh.vertices, float), np.asarray(mesh.faces)
        e = np.linalg.norm(V[F[:, [1, 2, 0]]] - V[F], axis=2)
        half = 0.5 * (length if length else 0.8 * float(e.mean()))
        A = np.asarray(seam.axis, float)
        for k in range(0, len(V), stride):
            out.segments.append(((V[k] - half * A[k]).tolist(), (V[k] + half * A[k]).tolist()))
    return out
