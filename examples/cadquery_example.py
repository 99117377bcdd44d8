"""CadQuery: ``Workplane.pipeSeams()`` after ``import pipeseam.cadquery``.

Run from the repository root: ``python examples/cadquery_example.py``.
"""

from __future__ import annotations

import cadquery as cq

import pipeseam.cadquery  # noqa: F401  (registers Workplane.pipeSeams)

# a tube with an elbow: sweep an annulus along line - arc - line
path = cq.Workplane("XZ").polyline([(0, 0), (0, 20)]).radiusArc((10, 30), 10).lineTo(35, 30)
tube = (cq.Workplane("XY").circle(3).circle(2.4).sweep(path, transition="round"))

seamed = tube.pipeSeams(mode="split")
report = seamed.pipeseam_report
pipes = [f for f in report["faces"] if f["role"] == "pipe"]
print(f"{len(report['faces'])} faces, {len(pipes)} pipe faces, "
      f"{sum(bool(f['seams']) for f in pipes)} seamed; valid: {seamed.val().isValid()}")
print("faces before/after:", len(tube.val().Faces()), len(seamed.val().Faces()))
assert seamed.val().isValid()  # unseamable faces are kept unchanged, with a note
