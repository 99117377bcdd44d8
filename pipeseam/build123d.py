"""build123d front end: ``pipeseam.build123d.add_seams(part)``."""

from __future__ import annotations

from typing import Any

from .errors import require

require("build123d", "cad")

__all__ = ["add_seams"]


def add_seams(part: Any, **options: Any) -> Any:
    """Seam every pipe face of a build123d shape.

    Parameters
    ----------
    part : build123d Shape (Part, Solid, Compound, ...) or a builder
        The model.
    **options
        ``mode``, ``method`` and the options of :func:`pipeseam.add_seams`.

    Returns
    -------
    build123d Shape
        The seamed shape (a ``Part`` for a ``Part``); its ``.pipeseam_report``
        attribute holds the report.
    """
    from .api import add_seams as _add_seams

    res = _add_seams(part, **options)
    res.shape.pipeseam_report = res.report
    return res.shape
