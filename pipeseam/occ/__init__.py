"""OCCT (OCP) adapter: reading, tessellating and classifying B-rep faces.

This subpackage is the only part of pipeseam that imports OCP; importing it
without OCP installed raises :class:`pipeseam.errors.MissingDependencyError`.
"""

from __future__ import annotations

from .classify import FaceRole, classify_face, classify_faces
from .errors import BRepError
from .io import faces_of, from_topods, read_shape, to_topods, write_shape
from .pipeline import add_seams_to_shape
from .refine import RefineError, refine_face_mesh
from .tessellate import FaceMesh, LoopInfo, model_size, tessellate

__all__ = [
    "BRepError",
    "FaceMesh",
    "FaceRole",
    "LoopInfo",
    "RefineError",
    "add_seams_to_shape",
    "classify_face",
    "classify_faces",
    "faces_of",
    "from_topods",
    "model_size",
    "read_shape",
    "refine_face_mesh",
    "tessellate",
    "to_topods",
    "write_shape",
]
