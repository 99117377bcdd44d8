"""Meshing seamed models with gmsh (``pipeseam mesh``, :func:`pipeseam.mesh`).

Modules
-------
driver
    The gmsh session: seams the model (split mode), sets up the transfinite pipe
    patches, meshes, measures and writes (:func:`mesh`, :func:`mesh_file`).
_patch_sides
    The four sides of the pipe patches and the global node-count solver.
_structured
    Node placement on the transfinite pipe patches after gmsh's meshing.
quality
    Measures of a quad mesh (numpy only): element quality, irregular nodes, axis
    alignment, edge use.

Importing this package does not import gmsh or OCP; :func:`mesh` does on first use.
"""

from __future__ import annotations

from pipeseam.meshing.driver import FORMATS, MeshResult, SurfaceMesh, mesh, mesh_file, summary_line

__all__ = ["FORMATS", "MeshResult", "SurfaceMesh", "mesh", "mesh_file", "summary_line"]
