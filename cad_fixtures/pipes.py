"""Generators of real B-rep pipe models built with CadQuery.

Each generator returns a :class:`Fixture` with the OCP shape and the known
axis path of its pipes, so tests can measure seams against the true geometry.
All models are in millimetres-like units of order 10-100 and build in well
under two seconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Fixture",
    "FIXTURES",
    "EXTRA_FIXTURES",
    "all_fixtures",
    "rmf_sweep_circle_planar_spline",
    "rmf_sweep_circle_3d_spline",
    "rmf_sweep_ellipse",
    "frenet_helix_sweep",
    "line_arc_line_sweep",
    "fused_bend",
    "pipe_on_plate_fillet",
    "tube_with_radial_hole",
    "hollow_pipe",
    "demo_assembly",
    "lofted_tube",
    "sphere_zone",
    "rotation_minimizing_frames",
    "circumferential_angle",
    "pipe_rack",
    "elbows_in_planes",
    "torus_ring",
    "tube_with_side_hole",
    "hollow_elbow",
    "reducer_run",
    "tube_with_many_holes",
    "GROUP_FIXTURES",
    "BENCH_FIXTURES",
]


@dataclass
class Fixture:
    """A B-rep test model with its known pipe axes.

    Attributes
    ----------
    name : str
        The generator's name.
    shape : TopoDS_Shape
        The model (OCP shape).
    axis_path : np.ndarray or list[np.ndarray]
        ``(k, 3)`` points of the known axis polyline, or a list of them when
        the model has several pipes.
    radius : float
        Pipe radius (for an ellipse the semi-major axis; see ``notes``).
    notes : str
        What the model contains and what is special about it.
    expected_pipes : int
        Number of faces that should be recognised as pipes.
    expected_planar : int
        Number of planar faces (never pipes).
    meta : dict
        Extra parameters (bend radius, semi-axes, ...).
    """

    name: str
    shape: object
    axis_path: np.ndarray | list[np.ndarray]
    radius: float
    notes: str
    expected_pipes: int = 0
    expected_planar: int = 0
    meta: dict = field(default_factory=dict)

    @property
    def axis_paths(self) -> list[np.ndarray]:
        """``axis_path`` as a list of ``(k, 3)`` polylines."""
        return self.axis_path if isinstance(self.axis_path, list) else [self.axis_path]


def _cq():
    import cadquery as cq

    return cq


def _sample(edges, n_per_edge: int = 64) -> np.ndarray:
    """``(k, 3)`` points along a sequence of CadQuery edges (by arc length)."""
    pts = []
    for i, e in enumerate(edges):
        ts = np.linspace(0.0, 1.0, n_per_edge)
        if i > 0:
            ts = ts[1:]
        pts.extend(e.positions(ts))
    return np.array([[p.x, p.y, p.z] for p in pts])


def _up_over_down(pts):
    """Line up, quarter arc, line across, quarter arc, line down through the 6 points ``pts``."""
    cq = _cq()
    edges = [
        cq.Edge.makeLine(pts[0], pts[1]),
        cq.Edge.makeTangentArc(pts[1], cq.Vector(0, 0, 1), pts[2]),
        cq.Edge.makeLine(pts[2], pts[3]),
        cq.Edge.makeTangentArc(pts[3], cq.Vector(1, 0, 0), pts[4]),
        cq.Edge.makeLine(pts[4], pts[5]),
    ]
    return edges, cq.Wire.assembleEdges(edges)


def _sweep(profile, path, *, frenet: bool = False, inner=None):
    cq = _cq()
    return cq.Solid.sweep(profile, inner or [], path, makeSolid=True, isFrenet=frenet)


def _circle_at_start(path, radius: float):
    cq = _cq()
    p0, t0 = path.startPoint(), path.tangentAt(0.0)
    return cq.Wire.makeCircle(radius, p0, t0)


def _spline_sweep(name: str, points, radius: float, notes: str) -> Fixture:
    cq = _cq()
    edge = cq.Edge.makeSpline([cq.Vector(*p) for p in points])
    path = cq.Wire.assembleEdges([edge])
    solid = _sweep(_circle_at_start(path, radius), path)
    return Fixture(name, solid.wrapped, _sample([edge], 200), radius, notes,
                   expected_pipes=1, expected_planar=2)


def rmf_sweep_circle_planar_spline() -> Fixture:
    """A circle swept along a planar (XZ) spline, corrected-Frenet (rotation-minimising) frame."""
    pts = [(0, 0, 0), (10, 0, 15), (30, 0, 20), (45, 0, 35), (50, 0, 55)]
    return _spline_sweep("rmf_sweep_circle_planar_spline", pts, 3.0,
                         "one B-spline pipe face and two planar end caps; planar axis")


def rmf_sweep_circle_3d_spline() -> Fixture:
    """A circle swept along a non-planar spline, corrected-Frenet frame."""
    pts = [(0, 0, 0), (15, 5, 10), (25, 20, 15), (30, 35, 30), (20, 45, 45)]
    return _spline_sweep("rmf_sweep_circle_3d_spline", pts, 3.0,
                         "one B-spline pipe face and two planar end caps; 3-D axis (torsion)")


def rmf_sweep_ellipse() -> Fixture:
    """An ellipse (semi-axes 4 and 2) swept along a planar spline, corrected-Frenet frame."""
    cq = _cq()
    pts = [(0, 0, 0), (0, 15, 10), (0, 30, 12), (0, 45, 25)]
    edge = cq.Edge.makeSpline([cq.Vector(*p) for p in pts])
    path = cq.Wire.assembleEdges([edge])
    t0 = path.tangentAt(0.0)
    xdir = t0.cross(cq.Vector(1, 0, 0)).normalized()
    ell = cq.Wire.makeEllipse(4.0, 2.0, path.startPoint(), t0, xdir)
    solid = _sweep(ell, path)
    return Fixture("rmf_sweep_ellipse", solid.wrapped, _sample([edge], 200), 4.0,
                   "elliptic cross-section, semi-axes 4 and 2 (radius = semi-major)",
                   expected_pipes=1, expected_planar=2, meta={"semi_axes": (4.0, 2.0)})


def frenet_helix_sweep() -> Fixture:
    """A circle swept along 1.5 turns of a helix with ``isFrenet=True``.

    Its native seam spirals by about 112 degrees relative to a
    rotation-minimising frame of the helix (the Frenet frame turns by the
    torsion integral, ``2 pi b / sqrt(a^2 + b^2)`` per turn, helix radius
    ``a`` and pitch ``2 pi b``).
    """
    cq = _cq()
    helix_r, pitch, height, radius = 15.0, 20.0, 30.0, 2.5
    path = cq.Wire.makeHelix(pitch, height, helix_r)
    solid = _sweep(_circle_at_start(path, radius), path, frenet=True)
    t = np.linspace(0.0, 2 * math.pi * height / pitch, 400)
    axis = np.c_[helix_r * np.cos(t), helix_r * np.sin(t), pitch * t / (2 * math.pi)]
    return Fixture("frenet_helix_sweep", solid.wrapped, axis, radius,
                   "Frenet sweep along a helix (radius 15, pitch 20, 1.5 turns); the native "
                   "seam spirals ~112 degrees", expected_pipes=1, expected_planar=2,
                   meta={"helix_radius": helix_r, "pitch": pitch, "height": height})


def _line_arc_line_edges(l1: float, bend: float, l2: float):
    cq = _cq()
    e1 = cq.Edge.makeLine(cq.Vector(0, 0, 0), cq.Vector(0, 0, l1))
    e2 = cq.Edge.makeTangentArc(cq.Vector(0, 0, l1), cq.Vector(0, 0, 1),
                                cq.Vector(bend, 0, l1 + bend))
    e3 = cq.Edge.makeLine(cq.Vector(bend, 0, l1 + bend), cq.Vector(bend + l2, 0, l1 + bend))
    return [e1, e2, e3]


def line_arc_line_sweep() -> Fixture:
    """One sweep of a circle along line (20) - quarter arc (R 10) - line (25).

    Three connected pipe faces (straight, elbow, straight) sharing two loops.
    """
    cq = _cq()
    edges = _line_arc_line_edges(20.0, 10.0, 25.0)
    path = cq.Wire.assembleEdges(edges)
    solid = _sweep(_circle_at_start(path, 3.0), path)
    return Fixture("line_arc_line_sweep", solid.wrapped, _sample(edges, 80), 3.0,
                   "3 connected pipe faces from one sweep, 2 planar caps",
                   expected_pipes=3, expected_planar=2, meta={"bend_radius": 10.0})


def fused_bend() -> Fixture:
    """Cylinder + 90-degree torus section + cylinder, built separately and fused.

    Each primitive is rotated about its own axis first so that the native
    seams sit at unrelated angles (37, 71 and 140 degrees).
    """
    cq = _cq()
    r, bend, l1, l2 = 3.0, 12.0, 20.0, 25.0
    c1 = cq.Solid.makeCylinder(r, l1, cq.Vector(0, 0, -l1), cq.Vector(0, 0, 1))
    c1 = c1.rotate(cq.Vector(0, 0, 0), cq.Vector(0, 0, 1), 37.0)
    prof = cq.Wire.makeCircle(r, cq.Vector(0, 0, 0), cq.Vector(0, 0, 1))
    prof = prof.rotate(cq.Vector(0, 0, 0), cq.Vector(0, 0, 1), 71.0)
    elbow = cq.Solid.revolve(prof, [], 90.0, cq.Vector(bend, 0, 0), cq.Vector(bend, 1, 0))
    c2 = cq.Solid.makeCylinder(r, l2, cq.Vector(bend, 0, bend), cq.Vector(1, 0, 0))
    c2 = c2.rotate(cq.Vector(bend, 0, bend), cq.Vector(bend + 1, 0, bend), 140.0)
    fused = c1.fuse(elbow).fuse(c2).clean()
    t = np.linspace(0, math.pi / 2, 60)
    arc = np.c_[bend - bend * np.cos(t), np.zeros_like(t), bend * np.sin(t)]
    axis = np.vstack([
        np.c_[np.zeros(30), np.zeros(30), np.linspace(-l1, 0, 30)][:-1],
        arc,
        np.c_[np.linspace(bend, bend + l2, 30), np.zeros(30), np.full(30, bend)][1:],
    ])
    return Fixture("fused_bend", fused.wrapped, axis, r,
                   "3 separately built primitives fused; native seams at unrelated angles",
                   expected_pipes=3, expected_planar=2, meta={"bend_radius": bend})


def pipe_on_plate_fillet() -> Fixture:
    """A cylinder (r 5, h 20) standing on a 40 x 40 x 4 plate, joined by a fillet (r 2)."""
    cq = _cq()
    wp = (cq.Workplane("XY").box(40, 40, 4).faces(">Z").workplane()
          .circle(5.0).extrude(20.0))
    wp = wp.edges(cq.selectors.BoxSelector((-6, -6, 1.5), (6, 6, 2.5))).fillet(2.0)
    axis = np.c_[np.zeros(20), np.zeros(20), np.linspace(2.0, 22.0, 20)]
    return Fixture("pipe_on_plate_fillet", wp.val().wrapped, axis, 5.0,
                   "cylinder + toroidal fillet ring (both pipes) on a box plate "
                   "(6 planar faces, the top one an annulus) and a planar top cap",
                   expected_pipes=2, expected_planar=7, meta={"fillet_radius": 2.0})


def _drilled_tube(name: str, direction: tuple[float, float, float], notes: str) -> Fixture:
    """A tube (r 5 / 4, length 30 along z) with a hole (r 1.5) drilled at z = 15 along ``direction``."""
    cq = _cq()
    tube = cq.Workplane("XY").circle(5.0).circle(4.0).extrude(30.0)
    drill = cq.Solid.makeCylinder(1.5, 10.0, cq.Vector(0, 0, 15.0), cq.Vector(*direction))
    shape = tube.val().cut(drill)
    axis = np.c_[np.zeros(20), np.zeros(20), np.linspace(0, 30, 20)]
    return Fixture(name, shape.wrapped, axis, 5.0, notes,
                   expected_pipes=3, expected_planar=2, meta={"inner_radius": 4.0})


def tube_with_radial_hole() -> Fixture:
    """A tube (r 5 / 4, length 30 along z) with a radial hole (r 1.5) through one wall."""
    return _drilled_tube("tube_with_radial_hole", (1, 0, 0),
                         "outer cylinder with 3 loops (2 ends + hole), inner cylinder, the hole's "
                         "bore (a short pipe), 2 annular end faces")


def hollow_pipe() -> Fixture:
    """A straight hollow pipe: outer r 5, inner r 4, length 30 along z."""
    cq = _cq()
    wp = cq.Workplane("XY").circle(5.0).circle(4.0).extrude(30.0)
    axis = np.c_[np.zeros(20), np.zeros(20), np.linspace(0, 30, 20)]
    return Fixture("hollow_pipe", wp.val().wrapped, axis, 5.0,
                   "outer and inner cylinder faces, 2 planar annular ends",
                   expected_pipes=2, expected_planar=2, meta={"inner_radius": 4.0})


def demo_assembly() -> Fixture:
    """A small piping assembly (a compound of two solids).

    1. A flange plate (40 x 40 x 4, four bolt holes) with a pipe (r 3) fused
       on it, running up, through an elbow, across, through a second elbow
       and down (one sweep: 5 connected pipe faces); the bolt-hole bores are
       short cylindrical pipe faces too.
    2. A separate hollow pipe (r 3 / 2.4) with one elbow (an annulus swept
       along line-arc-line: 3 outer + 3 inner pipe faces, 2 annular caps).
    """
    cq = _cq()
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    r, bend = 3.0, 8.0
    pts = [cq.Vector(0, 0, 2), cq.Vector(0, 0, 20), cq.Vector(bend, 0, 20 + bend),
           cq.Vector(40 - bend, 0, 20 + bend), cq.Vector(40, 0, 20), cq.Vector(40, 0, 5)]
    edges, path = _up_over_down(pts)
    pipe1 = _sweep(_circle_at_start(path, r), path)
    plate = (cq.Workplane("XY").box(40, 40, 4).faces(">Z").workplane()
             .rect(28, 28, forConstruction=True).vertices().hole(4.0)).val()
    part1 = plate.fuse(pipe1).clean()

    off = cq.Vector(0, 30, 0)
    edges2 = [e.translate(off) for e in _line_arc_line_edges(15.0, 10.0, 20.0)]
    path2 = cq.Wire.assembleEdges(edges2)
    outer = _circle_at_start(path2, r)
    inner = _circle_at_start(path2, 0.8 * r)
    part2 = _sweep(outer, path2, inner=[inner])

    comp = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(comp)
    builder.Add(comp, part1.wrapped)
    builder.Add(comp, part2.wrapped)
    return Fixture("demo_assembly", comp, [_sample(edges, 40), _sample(edges2, 40)], r,
                   "flange plate with a 5-face pipe (2 elbows) fused on it, plus a separate "
                   "hollow elbow pipe",
                   expected_pipes=4 + 5 + 6, expected_planar=6 + 1 + 2,
                   meta={"bend_radius": bend})


def lofted_tube() -> Fixture:
    """A B-spline tube lofted through four circles of varying radius along a bent axis."""
    cq = _cq()
    centres = [(0, 0, 0), (2, 0, 10), (6, 0, 20), (12, 0, 28)]
    radii = [3.0, 3.5, 3.0, 2.5]
    normals = [(0, 0, 1), (0.15, 0, 1), (0.45, 0, 1), (0.8, 0, 0.6)]
    # circles in planes with a common x direction, so the loft gives one periodic face
    wires = [cq.Workplane(cq.Plane(origin=c, xDir=(0, 1, 0), normal=n)).circle(rr).val()
             for c, rr, n in zip(centres, radii, normals, strict=True)]
    solid = cq.Solid.makeLoft(wires)
    edge = cq.Edge.makeSpline([cq.Vector(*c) for c in centres])
    return Fixture("lofted_tube", solid.wrapped, _sample([edge], 100), 3.0,
                   "lofted B-spline tube (radius 2.5-3.5), two planar caps",
                   expected_pipes=1, expected_planar=2)


def sphere_zone() -> Fixture:
    """A sphere (r 10) cut by two parallel planes: a spherical zone between two loops."""
    cq = _cq()
    ball = cq.Workplane("XY").sphere(10.0)
    slab = cq.Workplane("XY").box(30, 30, 12)
    shape = ball.intersect(slab).val()
    axis = np.c_[np.zeros(10), np.zeros(10), np.linspace(-6, 6, 10)]
    return Fixture("sphere_zone", shape.wrapped, axis, 10.0,
                   "umbilical pipe face (sphere zone, 2 loops) and two planar discs",
                   expected_pipes=1, expected_planar=2)


def pipe_rack(n_pipes: int = 10) -> Fixture:
    """A compound of ``n_pipes`` parallel U-shaped pipes, 5 pipe faces each (benchmarks).

    Each pipe (r 2) runs up, through an elbow (R 6), across, through a second
    elbow and down; ``n_pipes=10`` gives the 50-pipe-face benchmark model.
    """
    cq = _cq()
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    r, bend = 2.0, 6.0
    comp = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(comp)
    axes = []
    for k in range(n_pipes):
        y, h, w = 8.0 * k, 20.0 + 2.0 * k, 30.0 + 3.0 * (k % 3)
        pts = [cq.Vector(0, y, 0), cq.Vector(0, y, h), cq.Vector(bend, y, h + bend),
               cq.Vector(w - bend, y, h + bend), cq.Vector(w, y, h), cq.Vector(w, y, 0)]
        edges, path = _up_over_down(pts)
        builder.Add(comp, _sweep(_circle_at_start(path, r), path).wrapped)
        axes.append(_sample(edges, 30))
    return Fixture(f"pipe_rack_{5 * n_pipes}", comp, axes, r,
                   f"{n_pipes} separate U-shaped pipes, {5 * n_pipes} pipe faces",
                   expected_pipes=5 * n_pipes, expected_planar=2 * n_pipes,
                   meta={"bend_radius": bend})


def elbows_in_planes() -> Fixture:
    """One sweep (r 2.5) along line - elbow - line - elbow - line - elbow - line, the three
    elbows (R 8) turning in three different planes (7 connected pipe faces)."""
    cq = _cq()
    r, R = 2.5, 8.0
    p = [np.array(x, float) for x in ((0, 0, 0), (0, 0, 15))]
    d = [np.array((0, 0, 1.0))]
    turns = [np.array((1.0, 0, 0)), np.array((0, 1.0, 0)), np.array((0, 0, 1.0))]
    edges = [cq.Edge.makeLine(cq.Vector(*p[0]), cq.Vector(*p[1]))]
    cur, dirn = p[1], d[0]
    for new_dir in turns:
        end = cur + R * dirn + R * new_dir
        edges.append(cq.Edge.makeTangentArc(cq.Vector(*cur), cq.Vector(*dirn), cq.Vector(*end)))
        nxt = end + 12.0 * new_dir
        edges.append(cq.Edge.makeLine(cq.Vector(*end), cq.Vector(*nxt)))
        cur, dirn = nxt, new_dir
    path = cq.Wire.assembleEdges(edges)
    solid = _sweep(_circle_at_start(path, r), path)
    return Fixture("elbows_in_planes", solid.wrapped, _sample(edges, 60), r,
                   "7 connected pipe faces (4 straight, 3 elbows in the XZ, XY and YZ planes), "
                   "2 planar caps", expected_pipes=7, expected_planar=2, meta={"bend_radius": R})


def torus_ring() -> Fixture:
    """A full torus (R 12, r 3) split by two planes through its axis into four faces: a
    closed ring of pipe faces (every loop joins two of them)."""
    cq = _cq()
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
    from OCP.TopTools import TopTools_ListOfShape

    R, r = 12.0, 3.0
    torus = cq.Solid.makeTorus(R, r)
    tools = TopTools_ListOfShape()
    for normal in ((1, 0, 0), (0, 1, 0)):
        tools.Append(cq.Face.makePlane(60, 60, (0, 0, 0), normal).wrapped)
    args = TopTools_ListOfShape()
    args.Append(torus.Faces()[0].wrapped)  # the surface only: a shell of 4 faces, no discs
    sp = BRepAlgoAPI_Splitter()
    sp.SetArguments(args)
    sp.SetTools(tools)
    sp.Build()
    t = np.linspace(0.0, 2 * math.pi, 241)
    axis = np.c_[R * np.cos(t), R * np.sin(t), np.zeros_like(t)]
    return Fixture("torus_ring", sp.Shape(), axis, r,
                   "a torus split into 4 quarter faces: a ring of pipe faces (a 'loop' group)",
                   expected_pipes=4, expected_planar=0, meta={"bend_radius": R})


def tube_with_side_hole() -> Fixture:
    """The tube of :func:`tube_with_radial_hole` with the hole drilled along +y, a quarter
    turn away from the native seams (which run at +x: :func:`tube_with_radial_hole` is
    drilled exactly where they run)."""
    return _drilled_tube("tube_with_side_hole", (0, 1, 0),
                         "outer and inner cylinders with a hole each (3 loops), the hole's bore, "
                         "2 annular end faces; the hole is away from the native seams")


def hollow_elbow() -> Fixture:
    """A hollow pipe (r 5 / 4) swept along line (15) - quarter arc (R 12) - line (15):
    3 outer and 3 inner pipe faces and 2 annular end faces (paper Fig. 15)."""
    cq = _cq()
    edges = _line_arc_line_edges(15.0, 12.0, 15.0)
    path = cq.Wire.assembleEdges(edges)
    solid = _sweep(_circle_at_start(path, 5.0), path, inner=[_circle_at_start(path, 4.0)])
    return Fixture("hollow_elbow", solid.wrapped, _sample(edges, 80), 5.0,
                   "hollow elbow: 3 outer + 3 inner pipe faces, 2 annular caps",
                   expected_pipes=6, expected_planar=2, meta={"inner_radius": 4.0,
                                                              "bend_radius": 12.0})


def reducer_run() -> Fixture:
    """Cylinder (r 4, 15 long) - cone reducer (r 4 to 2.5, 10 long) - cylinder (r 2.5, 15),
    fused, along z."""
    cq = _cq()
    c1 = cq.Solid.makeCylinder(4.0, 15.0, cq.Vector(0, 0, 0), cq.Vector(0, 0, 1))
    cone = cq.Solid.makeCone(4.0, 2.5, 10.0, cq.Vector(0, 0, 15), cq.Vector(0, 0, 1))
    c2 = cq.Solid.makeCylinder(2.5, 15.0, cq.Vector(0, 0, 25), cq.Vector(0, 0, 1))
    shape = c1.fuse(cone).fuse(c2).clean()
    axis = np.c_[np.zeros(41), np.zeros(41), np.linspace(0, 40, 41)]
    return Fixture("reducer_run", shape.wrapped, axis, 4.0,
                   "cylinder - cone - cylinder (3 pipe faces), 2 planar caps",
                   expected_pipes=3, expected_planar=2)


def tube_with_many_holes(n: int = 30) -> Fixture:
    """A cylindrical face (r 5, length 66, no caps) with ``n`` round holes (r 1.6) in three
    rows of ``n // 3``, away from its native seam: one pipe face with ``n`` inner loops."""
    cq = _cq()
    face = cq.Solid.makeCylinder(5.0, 66.0).Faces()
    side = next(f for f in face if f.geomType() == "CYLINDER")
    shape = side
    rows = 3
    for k in range(n):
        a = math.radians(60.0 + 120.0 * (k % rows))
        z = 4.5 + 6.0 * (k // rows)
        d = cq.Vector(math.cos(a), math.sin(a), 0)
        shape = shape.cut(cq.Solid.makeCylinder(1.6, 4.0, cq.Vector(0, 0, z) + d * 3.0, d))
    axis = np.c_[np.zeros(40), np.zeros(40), np.linspace(0, 66, 40)]
    return Fixture("tube_with_many_holes", shape.wrapped, axis, 5.0,
                   f"one cylindrical face with {n} holes (no end caps)", expected_pipes=1,
                   expected_planar=0)

def rotation_minimizing_frames(path: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotation-minimising frames along a polyline (double reflection, Wang et al. 2008).

    Parameters
    ----------
    path : np.ndarray
        ``(k, 3)`` axis points, ``k >= 2``.

    Returns
    -------
    tangents, normals, binormals : np.ndarray
        Each ``(k, 3)`` unit vectors; the first normal is an arbitrary
        vector orthogonal to the first tangent.
    """
    path = np.asarray(path, dtype=float)
    seg = np.diff(path, axis=0)
    t = np.empty_like(path)
    t[0], t[-1] = seg[0], seg[-1]
    t[1:-1] = seg[:-1] / np.linalg.norm(seg[:-1], axis=1, keepdims=True) + \
        seg[1:] / np.linalg.norm(seg[1:], axis=1, keepdims=True)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    r = np.empty_like(path)
    helper = np.eye(3)[int(np.argmin(np.abs(t[0])))]
    r[0] = np.cross(t[0], helper)
    r[0] /= np.linalg.norm(r[0])
    for i in range(len(path) - 1):
        v1 = path[i + 1] - path[i]
        c1 = v1 @ v1
        rl = r[i] - (2.0 / c1) * (v1 @ r[i]) * v1
        tl = t[i] - (2.0 / c1) * (v1 @ t[i]) * v1
        v2 = t[i + 1] - tl
        c2 = v2 @ v2
        r[i + 1] = rl - (2.0 / c2) * (v2 @ rl) * v2 if c2 > 1e-30 else rl
        r[i + 1] -= (r[i + 1] @ t[i + 1]) * t[i + 1]
        r[i + 1] /= np.linalg.norm(r[i + 1])
    return t, r, np.cross(t, r)


def circumferential_angle(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Angle (radians) of each point about the axis, in the axis' rotation-minimising frame.

    Each point is assigned to the nearest axis sample (fine paths give
    accurate angles); a seam that follows the axis direction exactly has a
    constant angle.

    Parameters
    ----------
    points : np.ndarray
        ``(n, 3)`` points on the pipe surface.
    path : np.ndarray
        ``(k, 3)`` axis polyline.

    Returns
    -------
    np.ndarray
        ``(n,)`` angles in ``(-pi, pi]``.
    """
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=float)
    t, r, b = rotation_minimizing_frames(path)
    _, idx = cKDTree(path).query(points)
    d = points - path[idx]
    d -= np.einsum("ij,ij->i", d, t[idx])[:, None] * t[idx]
    return np.arctan2(np.einsum("ij,ij->i", d, b[idx]), np.einsum("ij,ij->i", d, r[idx]))


FIXTURES: dict[str, Callable[[], Fixture]] = {
    f.__name__: f
    for f in (
        rmf_sweep_circle_planar_spline,
        rmf_sweep_circle_3d_spline,
        rmf_sweep_ellipse,
        frenet_helix_sweep,
        line_arc_line_sweep,
        fused_bend,
        pipe_on_plate_fillet,
        tube_with_radial_hole,
        hollow_pipe,
        demo_assembly,
    )
}

EXTRA_FIXTURES: dict[str, Callable[[], Fixture]] = {
    f.__name__: f for f in (lofted_tube, sphere_zone)
}


BENCH_FIXTURES: dict[str, Callable[[], Fixture]] = {"pipe_rack_50": pipe_rack}

#: Models of connected pipe faces and faces with holes (issue 5); ``tube_with_radial_hole``
#: is drilled exactly where its native seams run.
GROUP_FIXTURES: dict[str, Callable[[], Fixture]] = {
    f.__name__: f
    for f in (
        fused_bend,
        elbows_in_planes,
        torus_ring,
        pipe_on_plate_fillet,
        tube_with_radial_hole,
        tube_with_side_hole,
        hollow_elbow,
        reducer_run,
    )
}


def all_fixtures(extra: bool = True) -> list[Fixture]:
    """Build every fixture (and the extra ones), in registry order."""
    gens = list(FIXTURES.values()) + (list(EXTRA_FIXTURES.values()) if extra else [])
    return [g() for g in gens]


# ------------------------------------------------------------ the tests' spread measure
def _unwrapped_spread(angles: np.ndarray, period: float = 2 * np.pi) -> float:
    a = np.asarray(angles, dtype=float)
    d = (a - a[0] + 0.5 * period) % period - 0.5 * period
    return float(np.degrees(d.max() - d.min()) * (2 * np.pi / period))


#: Surface types whose own parameter is the circumferential angle (names of GeomAbs
#: values; see :func:`angle_spread_deg`).
ANALYTIC_NAMES = ("GeomAbs_Cylinder", "GeomAbs_Cone", "GeomAbs_Sphere", "GeomAbs_Torus")


def _analytic() -> tuple:
    from OCP.GeomAbs import GeomAbs_SurfaceType

    return tuple(getattr(GeomAbs_SurfaceType, n) for n in ANALYTIC_NAMES)


def _circumferential_parameter(face) -> int:
    """0 (u) or 1 (v): the parameter the face's loops run along, i.e. the one whose range
    on the face is a full period (a torus elbow: v; a torus fillet ring: u)."""
    from OCP.BRepTools import BRepTools

    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    return 0 if abs((u1 - u0) - 2 * np.pi) < abs((v1 - v0) - 2 * np.pi) else 1


def angle_spread_deg(face, polyline: np.ndarray, axis_paths: list[np.ndarray]) -> float:
    """Spread (max - min, degrees) of the circumferential angle along a seam polyline.

    Analytic faces: the face's own surface parameter (``ShapeAnalysis_Surface.ValueOfUV``);
    others: :func:`circumferential_angle` about the nearest known axis path.
    The seam's end points are left out (they are snapped onto the loops).
    """
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.gp import gp_Pnt
    from OCP.ShapeAnalysis import ShapeAnalysis_Surface
    from scipy.spatial import cKDTree

    pts = np.asarray(polyline, dtype=float)
    kind = BRepAdaptor_Surface(face).GetType()
    if kind in _analytic():
        sas = ShapeAnalysis_Surface(BRep_Tool.Surface_s(face))
        loc = face.Location().Transformation().Inverted()
        uv = []
        for p in pts:
            q = gp_Pnt(*map(float, p)).Transformed(loc)
            r = sas.ValueOfUV(q, 1e-7)
            uv.append((r.X(), r.Y()))
        return _unwrapped_spread(np.array(uv)[:, _circumferential_parameter(face)])
    best = min(axis_paths, key=lambda a: float(cKDTree(a).query(pts)[0].mean()))
    return _unwrapped_spread(circumferential_angle(pts, best))


# ------------------------------------------------ solid and hollow pipes (issue 12: hex)
#: The pipe kinds of :func:`hex_pipe`: the rod's radius, the hollow version's outer and
#: inner radii.
HEX_KINDS: dict[str, tuple[float, float, float]] = {
    "straight": (3.0, 4.0, 3.0),
    "elbow": (3.0, 4.0, 3.0),
    "line_arc_line": (3.0, 4.0, 3.0),
    "spline_3d": (3.0, 4.0, 3.0),
    "frenet_helix": (3.0, 3.5, 2.5),
    "fused_bend": (3.0, 4.0, 3.0),
}


def _tube(r: float, ri: float | None, length: float, base, direction):
    cq = _cq()
    c = cq.Solid.makeCylinder(r, length, base, direction)
    if ri is not None:
        c = c.cut(cq.Solid.makeCylinder(ri, length, base, direction))
    return c


def hex_pipe(kind: str, hollow: bool = False) -> Fixture:
    """A solid rod (``hollow=False``) or a hollow pipe of one of :data:`HEX_KINDS`.

    straight: along z, 20 long; elbow: a quarter arc (R 10) alone; line_arc_line: line
    (12) - quarter arc (R 10) - line (12), one sweep; spline_3d: the path of
    :func:`rmf_sweep_circle_3d_spline` scaled by 0.6; frenet_helix: :func:`frenet_helix_sweep`
    but one turn (pitch 20, radius 12); fused_bend: cylinder - torus section - cylinder
    built apart and fused (as :func:`fused_bend`, shorter).  The hollow versions have the
    inner radius of :data:`HEX_KINDS` and planar annular ends.
    """
    cq = _cq()
    rod, r_out, r_in = HEX_KINDS[kind]
    r, ri = (r_out, r_in) if hollow else (rod, None)
    name = f"{kind}_{'hollow' if hollow else 'rod'}"

    def sweep(path, frenet=False):
        inner = [_circle_at_start(path, ri)] if ri is not None else None
        return _sweep(_circle_at_start(path, r), path, frenet=frenet, inner=inner)

    if kind == "straight":
        shape = _tube(r, ri, 20.0, cq.Vector(0, 0, 0), cq.Vector(0, 0, 1))
        axis = np.c_[np.zeros(20), np.zeros(20), np.linspace(0, 20, 20)]
    elif kind == "elbow":
        e = cq.Edge.makeTangentArc(cq.Vector(0, 0, 0), cq.Vector(0, 0, 1), cq.Vector(10, 0, 10))
        shape, axis = sweep(cq.Wire.assembleEdges([e])), _sample([e], 60)
    elif kind == "line_arc_line":
        edges = _line_arc_line_edges(12.0, 10.0, 12.0)
        shape, axis = sweep(cq.Wire.assembleEdges(edges)), _sample(edges, 60)
    elif kind == "spline_3d":
        pts = [(0, 0, 0), (15, 5, 10), (25, 20, 15), (30, 35, 30), (20, 45, 45)]
        e = cq.Edge.makeSpline([cq.Vector(*(0.6 * np.array(p))) for p in pts])
        shape, axis = sweep(cq.Wire.assembleEdges([e])), _sample([e], 200)
    elif kind == "frenet_helix":
        path = cq.Wire.makeHelix(20.0, 20.0, 12.0)
        shape = sweep(path, frenet=True)
        t = np.linspace(0.0, 2 * math.pi, 300)
        axis = np.c_[12.0 * np.cos(t), 12.0 * np.sin(t), 20.0 * t / (2 * math.pi)]
    elif kind == "fused_bend":
        bend, l1, l2 = 10.0, 12.0, 12.0
        c1 = _tube(r, ri, l1, cq.Vector(0, 0, -l1), cq.Vector(0, 0, 1))
        c1 = c1.rotate(cq.Vector(0, 0, 0), cq.Vector(0, 0, 1), 37.0)
        prof = [cq.Wire.makeCircle(rr, cq.Vector(0, 0, 0), cq.Vector(0, 0, 1))
                .rotate(cq.Vector(0, 0, 0), cq.Vector(0, 0, 1), 71.0)
                for rr in ([r, ri] if ri is not None else [r])]
        elbow = cq.Solid.revolve(prof[0], prof[1:], 90.0, cq.Vector(bend, 0, 0),
                                 cq.Vector(bend, 1, 0))
        c2 = _tube(r, ri, l2, cq.Vector(bend, 0, bend), cq.Vector(1, 0, 0))
        c2 = c2.rotate(cq.Vector(bend, 0, bend), cq.Vector(bend + 1, 0, bend), 140.0)
        shape = c1.fuse(elbow).fuse(c2).clean()
        t = np.linspace(0, math.pi / 2, 60)
        axis = np.vstack([np.c_[np.zeros(20), np.zeros(20), np.linspace(-l1, 0, 20)][:-1],
                          np.c_[bend - bend * np.cos(t), np.zeros_like(t), bend * np.sin(t)],
                          np.c_[np.linspace(bend, bend + l2, 20), np.zeros(20),
                                np.full(20, bend)][1:]])
    else:  # pragma: no cover - HEX_KINDS are the keys
        raise KeyError(kind)
    shape = getattr(shape, "wrapped", shape)
    return Fixture(name, shape, axis, r,
                   f"{'hollow pipe' if hollow else 'solid rod'} ({kind}), r {r:g}"
                   + (f" / {ri:g}" if hollow else ""),
                   meta={"inner_radius": ri, "kind": kind, "hollow": hollow})
