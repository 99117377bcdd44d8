"""build123d: ``pipeseam.build123d.add_seams(part)``.

Run from the repository root: ``python examples/build123d_example.py``.
"""

from __future__ import annotations

import build123d as bd

from pipeseam.build123d import add_seams

# a pipe with a 90-degree bend on a plate
with bd.BuildPart() as pipe:
    with bd.BuildLine() as path:
        bd.Line((0, 0, 0), (0, 0, 20))
        bd.JernArc((0, 0, 20), (0, 0, 1), radius=8, arc_size=90)
    with bd.BuildSketch(bd.Plane.XY):
        bd.Circle(3)
    bd.sweep(path=path.wires()[0])

seamed = add_seams(pipe.part, mode="seam")
report = seamed.pipeseam_report
pipes = [f for f in report["faces"] if f["role"] == "pipe"]
print(f"{type(seamed).__name__}: {len(seamed.faces())} faces, {len(pipes)} pipe faces, "
      f"valid: {seamed.is_valid}")
for f in pipes:
    print(f"  face {f['index']}: {f['note']}")
assert seamed.is_valid  # unseamable faces are kept unchanged, with a note
