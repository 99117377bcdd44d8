"""Corner angles of the meshed faces, and the quality bound they set.

A face's corner of interior angle ``theta`` below 90 degrees lies in one quad of any
mesh that conforms to the face, and that quad's corner there has the angle ``theta``;
gmsh's minSICN of a quad is at most the sine of each of its corner angles (a rhombus
of angle ``theta`` has exactly ``sin(theta)``).  So no conforming quad mesh of the face
has a minSICN above ``sin(theta)``: a cusp (two curves meeting tangentially, as where
a fillet runs out or a thread ends) bounds it by almost nothing, whatever the
algorithm or size.  The report gives the bound per face and for the model, so that a
low minSICN can be told apart from a meshing defect.

The interior angle is measured with chords one element size along the two curves from
the corner (half the curve where it is shorter): for straight sides that is the corner's
angle, at a cusp between curved sides the angle an element there sees, so that the
bound is an estimate at the mesh's size rather than a strict one.  Whether the face lies
between the chords (a sharp corner) or around them (a reflex one, no bound) is decided by
asking gmsh whether the point between the chords' ends is on the face.
"""

from __future__ import annotations

import numpy as np

from pipeseam.meshing._free_faces import curve_end_at, curve_uses, degenerate

__all__ = ["corner_bound"]


def _probe(gmsh, c: int, p: np.ndarray, dist: float) -> np.ndarray | None:
    """A point about ``dist`` along curve ``c`` from its end at ``p`` (at most half
    way along it)."""
    length = gmsh.model.occ.getMass(1, c)
    if not length > 0:
        return None
    t_here, t_there = curve_end_at(gmsh, c, p)
    t = t_here + min(dist / length, 0.5) * (t_there - t_here)
    return np.asarray(gmsh.model.getValue(1, c, [t]))


def corner_bound(gmsh, s: int, size: float) -> tuple[float, float]:
    """The smallest interior corner angle of surface ``s`` (degrees; 180 where it has
    no corner) and the minSICN bound it sets (``sin`` of it below 90 degrees, else 1),
    over its curves (:func:`~pipeseam.meshing._free_faces.curve_uses`) but the
    degenerate ones (a cone's apex)."""
    curves = {c: k for c, k in curve_uses(gmsh, s).items() if not degenerate(gmsh, c, size)}
    ends: dict[int, list[int]] = {}
    for c, k in curves.items():
        for _, p in gmsh.model.getBoundary([(1, c)], oriented=False):
            ends.setdefault(abs(p), []).extend([c] * k)
    least = 180.0
    for p, cs in ends.items():
        if len(cs) != 2 or cs[0] == cs[1]:  # a seam's end, a closed curve's vertex
            continue
        xp = np.asarray(gmsh.model.getValue(0, p, []))
        a, b = (_probe(gmsh, c, xp, size) for c in cs)
        if a is None or b is None:
            continue
        da, db = a - xp, b - xp
        na, nb = np.linalg.norm(da), np.linalg.norm(db)
        if not (na > 0 and nb > 0):
            continue
        angle = float(np.degrees(np.arccos(np.clip(da @ db / (na * nb), -1.0, 1.0))))
        if angle < 90.0 and not gmsh.model.isInside(2, s, (0.5 * (a + b)).tolist()):
            angle = 360.0 - angle  # the face lies around the chords: a reflex corner
        least = min(least, angle)
    bound = float(np.sin(np.radians(least))) if least < 90.0 else 1.0
    return least, bound

