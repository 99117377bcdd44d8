"""pipeseam: axially aligned seams on triangulated pipe faces.

The core works on plain ``(V, F)`` arrays (numpy/scipy only)::

    import pipeseam
    seam = pipeseam.solve_seam(V, F)
    seam.polylines[0]   # (k, 3) points from one boundary loop to the other
"""

from __future__ import annotations

from pipeseam.errors import MeshError, MissingDependencyError, PipeseamError, SeamError

__all__ = ["MeshError", "MissingDependencyError", "PipeseamError", "SeamError"]
__version__ = "0.1.0"
