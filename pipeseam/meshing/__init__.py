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
hex
    Hexahedra of the pipe-like solids on the structured wall quads (``volume=True``,
    ``pipeseam mesh --volume``): layered hollow pipes, O-grid rods, tetrahedra elsewhere.
_hexgrid
    Its numpy part: cylinder grids of rings from the quads, layered and O-grid hexahedra,
    the O-grid template, hexahedron volumes and corner Jacobians.

Importing this package does not import gmsh or OCP; :func:`mesh` does on first use.
"""

from __future__ import annotations

from pipeseam.meshing.driver import FORMATS, MeshResult, SurfaceMesh, mesh, mesh_file, summary_line

__all__ = ["FORMATS", "MeshResult", "SurfaceMesh", "mesh", "mesh_file", "summary_line"]
