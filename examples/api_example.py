"""pipeseam.add_seams on a plain OCP shape read from a file, and the report.

Run from the repository root: ``python examples/api_example.py``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import pipeseam  # noqa: E402
from cad_fixtures import line_arc_line_sweep  # noqa: E402
from pipeseam.occ import read_shape, write_shape  # noqa: E402

with tempfile.TemporaryDirectory() as tmp:
    # a pipe swept along line - quarter arc - line: three connected pipe faces
    path = write_shape(line_arc_line_sweep().shape, Path(tmp) / "pipe.step")
    shape = read_shape(path)  # an OCP TopoDS_Shape

    result = pipeseam.add_seams(shape, mode="split", method="continuous")
    print("valid:", result.valid)
    for face in result.report["faces"]:
        n = len(face["seams"][0]) if face["seams"] else 0
        print(f"face {face['index']}: {face['role']:<11} -> output faces {face['output_faces']}"
              f"  {face['note']}" + (f" ({n} seam points)" if n else ""))
    write_shape(result.shape, Path(tmp) / "pipe_seamed.step")
    assert result.valid  # faces that could not be seamed are kept unchanged, with a note
