"""OCCT (OCP) adapter: reading, tessellating and classifying B-rep faces, writing seams back.

This subpackage is the only part of pipeseam that imports OCP; importing it
without OCP installed raises :class:`pipeseam.errors.MissingDependencyError`.
"""

from __future__ import annotations

from ..errors import require

require("OCP", "cad")  # before any module below imports OCP: a clear error naming the extra

from ._area import face_area, shape_area
from .classify import FaceRole, classify_face, classify_faces
from .errors import BRepError
from .io import faces_of, from_topods, read_shape, to_topods, write_shape
from .pipeline import add_seams_to_shape
from .refine import RefineError, refine_face_mesh
from .roundtrip import RoundTrip, check_file, write_checked
from .tessellate import FaceMesh, LoopInfo, model_size, tessellate
from .writeback import (
    FaceWriteResult,
    WriteBackError,
    WriteResult,
    default_tolerance,
    seam_edge,
    write_seams,
)

__all__ = [
    "BRepError",
    "FaceMesh",
    "FaceWriteResult",
    "WriteBackError",
    "WriteResult",
    "default_tolerance",
    "face_area",
    "seam_edge",
    "shape_area",
    "write_seams",
    "FaceRole",
    "LoopInfo",
    "RefineError",
    "RoundTrip",
    "add_seams_to_shape",
    "classify_face",
    "classify_faces",
    "faces_of",
    "from_topods",
    "model_size",
    "read_shape",
    "refine_face_mesh",
    "check_file",
    "write_checked",
    "tessellate",
    "to_topods",
    "write_shape",
]
