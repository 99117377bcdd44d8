"""Small pipe models built with FreeCAD's Part module, to try the workbench on.

Used by the tests, the FEM example and the screenshot script; also handy in FreeCAD's
Python console: ``from PipeSeams import samples; Part.show(samples.pipe_run())``.
"""

from __future__ import annotations

import math

import FreeCAD
import Part

__all__ = ["add_assembly", "hollow_tube", "pipe_run", "reducer"]

V = FreeCAD.Vector


def pipe_run(bend: float = 20.0, radius: float = 5.0, length: float = 30.0,
             origin: tuple = (0.0, 0.0, 0.0)) -> Part.Shape:
    """A solid pipe: straight, 90-degree elbow, straight (a circle swept along a
    line-arc-line path).  Faces: cylinder, torus, cylinder and two end discs."""
    o = V(*origin)
    p0, p1 = o, o + V(0, 0, length)
    c = math.cos(math.pi / 4)
    pm = o + V(bend - bend * c, 0, length + bend * c)
    p2 = o + V(bend, 0, length + bend)
    p3 = p2 + V(length, 0, 0)
    path = Part.Wire([Part.LineSegment(p0, p1).toShape(), Part.Arc(p1, pm, p2).toShape(),
                      Part.LineSegment(p2, p3).toShape()])
    profile = Part.Wire([Part.makeCircle(radius, p0, V(0, 0, 1))])
    return path.makePipeShell([profile], True, False)


def hollow_tube(outer: float = 6.0, inner: float = 4.5, length: float = 40.0,
                origin: tuple = (0.0, 0.0, 0.0), direction: tuple = (0.0, 0.0, 1.0)
                ) -> Part.Shape:
    """A straight tube with a wall: outer and inner cylinder, two annular ends."""
    o, d = V(*origin), V(*direction)
    return Part.makeCylinder(outer, length, o, d).cut(Part.makeCylinder(inner, length, o, d))


def reducer(r1: float = 6.0, r2: float = 3.5, length: float = 12.0, stub: float = 10.0,
            origin: tuple = (0.0, 0.0, 0.0)) -> Part.Shape:
    """A concentric reducer: cylinder, cone, cylinder fused into one solid."""
    o = V(*origin)
    a = Part.makeCylinder(r1, stub, o, V(0, 0, 1))
    b = Part.makeCone(r1, r2, length, o + V(0, 0, stub), V(0, 0, 1))
    c = Part.makeCylinder(r2, stub, o + V(0, 0, stub + length), V(0, 0, 1))
    return a.fuse([b, c]).removeSplitter()


def add_assembly(doc) -> list:
    """A small piping assembly in ``doc`` (three ``Part::Feature`` objects); the objects."""
    objs = []
    for name, shape in (("PipeRun", pipe_run()),
                        ("Tube", hollow_tube(origin=(-30.0, 0.0, 0.0))),
                        ("Reducer", reducer(origin=(30.0, 25.0, 0.0)))):
        obj = doc.addObject("Part::Feature", name)
        obj.Shape = shape
        objs.append(obj)
    doc.recompute()
    return objs
