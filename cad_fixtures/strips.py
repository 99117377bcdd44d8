"""Tubes written as strips on different surfaces, as other CAD systems write them.

:func:`obround_duct` extrudes a closed section made of four circular arcs: two small
ones and two large ones, tangent where they meet (like the collector of OCCT's own
``ec_exhaust`` STEP file), so the duct wall is four cylinder faces on four different
surfaces that no merging can join.  With ``kinked=True`` the large arcs are replaced
by arcs that meet the small ones at an angle: four faces that form a tube-like ring but
are not tangent-continuous across their shared edges.
"""

from __future__ import annotations

import math

import numpy as np

from .pipes import Fixture

__all__ = ["obround_duct"]


def obround_duct(kinked: bool = False, length: float = 6.0, r: float = 1.0,
                 half_gap: float = 1.2) -> Fixture:
    """A duct along x whose wall is four cylinder faces, one per arc of its section.

    The section (in the y-z plane) has small arcs of radius ``r`` centred at
    ``(0, +-half_gap)`` and large arcs joining them on both sides; tangent when
    ``kinked`` is False (the large arcs' centres lie on the line of the small ones'),
    meeting at an angle otherwise.  The exact seams of the duct are the lines along x.
    """
    import cadquery as cq

    c = half_gap
    if kinked:  # large arcs through the small arcs' ends at +-45 degrees: a kink there
        a = math.radians(45.0)
    else:  # tangent: the arcs meet where the big radius R passes through a small centre
        a = math.radians(60.0)
    ends = [(r * math.cos(a), c + r * math.sin(a)), (-r * math.cos(a), c + r * math.sin(a))]
    p1, p2 = ends
    q1, q2 = (p2[0], -p2[1]), (p1[0], -p1[1])
    if kinked:
        mid_r, mid_l = (1.6 * r, 0.0), (-1.6 * r, 0.0)
    else:
        # tangent at the joint: the large circle's centre lies on the line through the
        # small centre (0, c) and the joint, on the symmetry line v = 0: (c cot a, 0),
        # radius r + c / sin a
        x0, big = c / math.tan(a), r + c / math.sin(a)
        mid_r, mid_l = (big - x0, 0.0), (x0 - big, 0.0)
    wire = (cq.Workplane("YZ")
            .moveTo(*p1)
            .threePointArc((0.0, c + r), p2)
            .threePointArc(mid_l, q1)
            .threePointArc((0.0, -c - r), q2)
            .threePointArc(mid_r, p1)
            .close())
    solid = wire.extrude(length)
    shape = solid.val().wrapped
    path = np.array([[0.0, 0.0, 0.0], [length, 0.0, 0.0]])
    return Fixture(
        name="obround_duct_kinked" if kinked else "obround_duct",
        shape=shape,
        axis_path=path,
        radius=r,
        notes="duct of four cylinder strips on different surfaces"
              + (", with kinks between them" if kinked else ", tangent-continuous"),
        expected_pipes=0 if kinked else 4,
        expected_planar=2,
        meta={"kinked": kinked, "length": length, "half_gap": half_gap},
    )
