"""Errors of the OCCT adapter."""

from __future__ import annotations

from ..errors import PipeseamError

__all__ = ["BRepError"]


class BRepError(PipeseamError):
    """The CAD input (a file or a shape) is not usable: missing, empty, corrupt, no faces."""
