"""CadQuery plugin: ``Workplane.pipeSeams``.

Importing this module registers one method on ``cadquery.Workplane`` (the
cadquery-plugins convention: one function, attached in one place)::

    import cadquery as cq
    import pipeseam.cadquery  # noqa: F401

    seamed = cq.Workplane().circle(5).extrude(20).pipeSeams(mode="split")
"""

from __future__ import annotations

from typing import Any

from .errors import require

cq = require("cadquery", "cad")

__all__ = ["pipeSeams"]


def pipeSeams(self: Any, **options: Any) -> Any:  # noqa: N802 - CadQuery's naming
    """Seam every pipe face of the Workplane's shapes.

    Parameters
    ----------
    self : cadquery.Workplane
    **options
        ``mode``, ``method`` and the options of :func:`pipeseam.add_seams`.

    Returns
    -------
    cadquery.Workplane
        A new Workplane (on the stack after ``self``) holding the seamed shape;
        its ``.pipeseam_report`` attribute holds the report.
    """
    from .api import add_seams

    res = add_seams(self, **options)
    res.shape.pipeseam_report = res.report
    return res.shape


cq.Workplane.pipeSeams = pipeSeams
