"""FreeCAD addon *Pipe Seams*: axially aligned seams on pipe faces, from FreeCAD.

``pipeseams_core`` (finding pipeseam and OCP, passing shapes, running, reporting),
``feature`` (the parametric document object), ``axis_overlay`` (the overlay's geometry),
``hexmesh`` (pipeseam's hexahedral mesh as a ``Fem::FemMeshObject``) and ``samples``
(small pipe models) need no GUI; ``gui`` holds the commands, the task
panel, the view provider and the Coin overlay; ``launch`` starts FreeCAD from plain
Python (tests, examples).
"""

import os

__version__ = "0.1.0"

#: Folder of the addon's SVG icons.
ICON_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        "Resources", "icons")


def icon(name: str) -> str:
    """Absolute path of the icon ``name`` (without ``.svg``)."""
    return os.path.join(ICON_DIR, name + ".svg")
