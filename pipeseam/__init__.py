"""pipeseam: axially aligned seams on triangulated pipe faces.

The core works on plain ``(V, F)`` arrays (numpy/scipy only)::

    import pipeseam
    seam = pipeseam.solve_seam(V, F)
    seam.polylines[0]   # (k, 3) points from one boundary loop to the other
"""

from __future__ import annotations

from pipeseam.errors import MeshError, MissingDependencyError, PipeseamError, SeamError
from pipeseam.flatten import flatten  # the function, not the module, is pipeseam.flatten
from pipeseam.mesh_topology import MeshTopology, validate_mesh
from pipeseam.seam import Seam, estimate_axis_field, solve_seam

__all__ = [
    "BRepResult",
    "MeshError",
    "MeshTopology",
    "MissingDependencyError",
    "PipeseamError",
    "Seam",
    "SeamError",
    "add_seams",
    "estimate_axis_field",
    "flatten",
    "mesh",
    "solve_seam",
    "validate_mesh",
]
__version__ = "0.1.0"


def __getattr__(name: str):
    """``add_seams``, ``BRepResult`` and ``mesh`` load the B-rep front end (OCP, gmsh) on
    first use."""
    if name in ("add_seams", "BRepResult"):
        from pipeseam import api

        return getattr(api, name)
    if name == "mesh":  # gmsh and OCP on first use
        from pipeseam.meshing import mesh

        return mesh
    raise AttributeError(f"module 'pipeseam' has no attribute {name!r}")
