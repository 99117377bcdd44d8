"""Seeded random pipe models for the fuzzer (``benchmarks/fuzz.py``, ``tests/test_fuzz.py``).

:func:`fuzz_model` turns a seed into a small B-rep model with its known axis paths, like
the generators of :mod:`cad_fixtures.pipes` return.  The seed picks one of :data:`KINDS`
and every dimension of it:

* ``spline_sweep`` -- a circle (sometimes an annulus: a hollow pipe) swept along a random
  3-D or planar spline (a random walk of 3-5 points, bends kept wider than 2.5 radii,
  no part of the pipe near another);
* ``helix_sweep`` -- a circle swept along 0.5-1.5 turns of a random helix, Frenet or
  corrected-Frenet frame, left or right handed;
* ``ellipse_sweep`` -- an ellipse (semi-axes ratio 0.5-0.9) along a random spline, carried
  by a rotation-minimising frame (the frame the theta spread is measured in);
* ``varying_radius`` -- a circle swept along a random spline and scaled along it by
  a law interpolating 3-5 random radii (``BRepOffsetAPI_MakePipeShell.SetLaw``): the
  circles stay centred on the known path (a loft through circles would not: its centre
  line strays from the spline through the circles' centres);
* ``reducer`` -- cylinder - cone - cylinder fused, or a single cone frustum;
* ``plate_fillet`` -- a pipe (solid or hollow) standing on a plate, joined by a fillet;
* ``holes`` -- a straight tube (solid or hollow) with 1-3 random radial holes, blind
  or through;
* ``fused_bend`` -- cylinder, torus section (30-150 degrees) and cylinder built
  separately, each turned about its own axis by a random angle, and fused (sometimes a
  second bend in another plane);
* ``hollow_elbow`` -- an annulus swept along line - arc (random angle) - line.

Every model is then scaled (0.5-3), turned and moved at random, and in about half the
models the closed faces are made foreign-style (:mod:`cad_fixtures.foreign`): native
seams rotated to random angles (``"rotated"``), every closed face split in two
(``"split"``), or both (``"both"``).

:func:`check_model` runs the pipeline on a model and measures what the fuzzer reports:
every pipe face seamed, the output valid, valid after a STEP round trip
(:func:`pipeseam.occ.roundtrip.write_checked`, the file re-read and checked with
``BRepCheck_Analyzer``), the relative area error and the worst theta spread of the
seams about the known axis paths (the measure of the tests,
``cad_fixtures.pipes.angle_spread_deg``).
"""

from __future__ import annotations

import math
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .pipes import Fixture, _sample

__all__ = [
    "FOREIGN_WEIGHTS",
    "KINDS",
    "TARGETS",
    "FuzzError",
    "FuzzOutcome",
    "area_error",
    "check_model",
    "fuzz_model",
    "plan",
    "run_seed",
]

#: Model kinds and how often the seed picks each.
KINDS: dict[str, float] = {
    "spline_sweep": 0.15,
    "helix_sweep": 0.08,
    "ellipse_sweep": 0.08,
    "varying_radius": 0.10,
    "reducer": 0.10,
    "plate_fillet": 0.10,
    "holes": 0.13,
    "fused_bend": 0.16,
    "hollow_elbow": 0.10,
}

#: Foreign-style variants (:func:`cad_fixtures.foreign.foreign_shape`) and how often.
FOREIGN_WEIGHTS: dict[str | None, float] = {None: 0.45, "rotated": 0.2, "split": 0.25,
                                            "both": 0.1}

#: The issue's targets for one model: relative area error, theta spread (degrees).
TARGETS = {"area": 1e-6, "spread_deg": 3.0}

#: Attempts at drawing a model's dimensions before giving up (a draw is redone when the
#: path bends too tightly, the pipe comes near itself or OCCT builds an invalid solid).
MAX_DRAWS = 12


class FuzzError(RuntimeError):
    """The generator could not build a valid model for a seed."""


class _Redraw(Exception):
    """This draw of dimensions does not give a good model: draw again."""


# ----------------------------------------------------------------------------- helpers
def _cq():
    import cadquery as cq

    return cq


def _v(p):
    return _cq().Vector(*map(float, p))


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _perpendicular(rng, d) -> np.ndarray:
    """A random unit vector orthogonal to ``d``."""
    while True:
        a = rng.normal(size=3)
        a -= (a @ d) * d
        if np.linalg.norm(a) > 1e-3:
            return _unit(a)


def _rotate(v, axis, angle) -> np.ndarray:
    """``v`` turned by ``angle`` (radians) about the unit ``axis`` (Rodrigues)."""
    v, k = np.asarray(v, float), _unit(axis)
    return (v * math.cos(angle) + np.cross(k, v) * math.sin(angle)
            + k * (k @ v) * (1 - math.cos(angle)))


def _is_valid(shape) -> bool:
    from OCP.BRepCheck import BRepCheck_Analyzer

    return bool(BRepCheck_Analyzer(shape).IsValid())


def _faces(shape) -> list:
    from pipeseam.occ import faces_of

    return faces_of(shape)


def _min_bend_radius(path: np.ndarray) -> float:
    """Smallest radius of the circles through three consecutive points of ``path``."""
    a, b, c = path[:-2], path[1:-1], path[2:]
    ab, bc, ca = (np.linalg.norm(x, axis=1) for x in (b - a, c - b, a - c))
    area2 = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    with np.errstate(divide="ignore"):
        r = ab * bc * ca / np.maximum(2.0 * area2, 1e-300)
    return float(r.min())


def _self_clearance(path: np.ndarray, skip: float) -> float:
    """Smallest distance between points of ``path`` more than ``skip`` apart along it."""
    from scipy.spatial.distance import cdist

    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    d = cdist(path, path)
    far = np.abs(s[:, None] - s[None, :]) > skip
    return float(d[far].min()) if far.any() else math.inf


def _check_path(path: np.ndarray, radius: float) -> None:
    """Redraw unless ``path`` bends wider than 2.5 radii and keeps 3 radii from itself."""
    if _min_bend_radius(path) < 2.5 * radius:
        raise _Redraw("bend too tight")
    if _self_clearance(path, 4.0 * math.pi * radius) < 3.0 * radius:
        raise _Redraw("the pipe comes near itself")


def _random_walk(rng, n: int, step: float, turn_deg: float, planar: bool) -> np.ndarray:
    """``n`` points from the origin, first along +z, each step turning by up to
    ``turn_deg`` (about +y only when ``planar``)."""
    d = np.array([0.0, 0.0, 1.0])
    pts = [np.zeros(3)]
    for k in range(n - 1):
        if k:
            axis = np.array([0.0, 1.0, 0.0]) if planar else _perpendicular(rng, d)
            sign = rng.choice((-1.0, 1.0)) if planar else 1.0
            d = _unit(_rotate(d, axis, sign * math.radians(turn_deg) * rng.uniform(0.3, 1.0)))
        pts.append(pts[-1] + d * step * rng.uniform(0.8, 1.2))
    return np.array(pts)


def _spline_edge(points):
    cq = _cq()
    return cq.Edge.makeSpline([_v(p) for p in points])


def _circle(radius: float, centre, normal, xdir=None):
    cq = _cq()
    if xdir is None:
        return cq.Wire.makeCircle(radius, _v(centre), _v(normal))
    plane = cq.Plane(origin=_v(centre), xDir=_v(xdir), normal=_v(normal))
    return cq.Workplane(plane).circle(radius).val()


def _sweep(profile, path, inner=(), frenet: bool = False):
    cq = _cq()
    return cq.Solid.sweep(profile, list(inner), path, makeSolid=True, isFrenet=frenet)


def _sweep_untwisted(profile, path):
    """``profile`` swept along ``path`` by a rotation-minimising frame
    (``BRepOffsetAPI_MakePipeShell.SetDiscreteMode``: ``GeomFill_DiscreteTrihedron``).

    For a section that is not a circle the frame shows in the shape: CadQuery's default
    (corrected Frenet) turns the section about the path where the path's curvature
    nearly vanishes, e.g. by 8 degrees within the first radius of a spline
    (seed 635), and no line on such a duct keeps its angle about the path's
    rotation-minimising frame, the frame the theta spread is measured in.
    """
    from OCP.BRepOffsetAPI import BRepOffsetAPI_MakePipeShell

    ps = BRepOffsetAPI_MakePipeShell(path.wrapped)
    ps.SetDiscreteMode()
    ps.Add(profile.wrapped, False, False)
    ps.Build()
    if not ps.IsDone() or not ps.MakeSolid():
        raise _Redraw("the untwisted sweep failed")
    return _cq().Solid(ps.Shape())


def _turned(solid, origin, direction, degrees: float):
    """``solid`` turned about the axis through ``origin`` along ``direction``."""
    o = np.asarray(origin, float)
    return solid.rotate(_v(o), _v(o + np.asarray(direction, float)), float(degrees))


def _line(a, b, n: int = 30) -> np.ndarray:
    return np.linspace(np.asarray(a, float), np.asarray(b, float), n)


# ----------------------------------------------------------------------------- kinds
def _spline_sweep(rng) -> tuple:
    cq = _cq()
    r = rng.uniform(1.5, 3.0)
    planar = rng.random() < 0.3
    hollow = rng.random() < 0.3
    pts = _random_walk(rng, int(rng.integers(3, 6)), rng.uniform(5.0, 8.0) * r,
                       rng.uniform(25.0, 60.0), planar)
    edge = _spline_edge(pts)
    axis = _sample([edge], 200)
    _check_path(axis, r)
    path = cq.Wire.assembleEdges([edge])
    t0 = path.tangentAt(0.0)
    ri = rng.uniform(0.6, 0.85) * r
    inner = [cq.Wire.makeCircle(ri, path.startPoint(), t0)] if hollow else []
    solid = _sweep(cq.Wire.makeCircle(r, path.startPoint(), t0), path, inner)
    params = {"radius": r, "points": pts.round(4).tolist(), "planar": planar,
              "inner_radius": ri if hollow else None}
    what = f"{'hollow ' if hollow else ''}circle swept along a {'planar' if planar else '3-D'} " \
           f"spline of {len(pts)} points"
    return solid, [axis], r, params, what


def _helix_sweep(rng) -> tuple:
    cq = _cq()
    r = rng.uniform(1.0, 2.5)
    helix_r = rng.uniform(3.0, 6.0) * r
    pitch = rng.uniform(3.0, 8.0) * r
    turns = rng.uniform(0.5, 1.5)
    left = bool(rng.random() < 0.3)
    frenet = bool(rng.random() < 0.5)
    path = cq.Wire.makeHelix(pitch, pitch * turns, helix_r, lefthand=left)
    solid = _sweep(cq.Wire.makeCircle(r, path.startPoint(), path.tangentAt(0.0)), path,
                   frenet=frenet)
    t = np.linspace(0.0, 2 * math.pi * turns, 300)
    s = -1.0 if left else 1.0
    axis = np.c_[helix_r * np.cos(t), s * helix_r * np.sin(t), pitch * t / (2 * math.pi)]
    start = np.array([path.startPoint().x, path.startPoint().y, path.startPoint().z])
    if np.linalg.norm(axis[0] - start) > 1e-6 * helix_r:
        raise FuzzError("the helix does not start where its sampled axis does")
    params = {"radius": r, "helix_radius": helix_r, "pitch": pitch, "turns": turns,
              "lefthand": left, "frenet": frenet}
    what = f"circle swept along {turns:.2f} turns of a {'left' if left else 'right'}-handed " \
           f"helix ({'Frenet' if frenet else 'corrected Frenet'})"
    return solid, [axis], r, params, what


def _ellipse_sweep(rng) -> tuple:
    cq = _cq()
    a = rng.uniform(1.5, 3.0)
    b = rng.uniform(0.5, 0.9) * a
    pts = _random_walk(rng, int(rng.integers(3, 5)), rng.uniform(5.0, 8.0) * a,
                       rng.uniform(20.0, 45.0), rng.random() < 0.4)
    edge = _spline_edge(pts)
    axis = _sample([edge], 200)
    _check_path(axis, a)
    path = cq.Wire.assembleEdges([edge])
    t0 = np.array([path.tangentAt(0.0).x, path.tangentAt(0.0).y, path.tangentAt(0.0).z])
    xdir = _perpendicular(rng, _unit(t0))
    ell = cq.Wire.makeEllipse(a, b, path.startPoint(), _v(t0), _v(xdir))
    solid = _sweep_untwisted(ell, path)
    params = {"semi_axes": (a, b), "points": pts.round(4).tolist()}
    return solid, [axis], a, params, f"ellipse ({a:.2f} x {b:.2f}) swept along a spline"


def _law_sweep(profile, path, radii):
    """``profile`` swept along ``path`` (corrected Frenet) and scaled along it by the
    interpolating law through ``radii`` (scale factors at even steps of the path's
    parameter): circles stay centred on the path, in its normal planes."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.BRepOffsetAPI import BRepOffsetAPI_MakePipeShell
    from OCP.gp import gp_Pnt2d
    from OCP.Law import Law_Interpol
    from OCP.TColgp import TColgp_Array1OfPnt2d

    edge = path.Edges()[0].wrapped
    c = BRepAdaptor_Curve(edge)
    t0, t1 = c.FirstParameter(), c.LastParameter()
    arr = TColgp_Array1OfPnt2d(1, len(radii))
    for k, x in enumerate(radii):
        arr.SetValue(k + 1, gp_Pnt2d(t0 + (t1 - t0) * k / (len(radii) - 1), float(x)))
    law = Law_Interpol()
    law.Set(arr, False)
    ps = BRepOffsetAPI_MakePipeShell(path.wrapped)
    ps.SetMode(False)  # corrected Frenet
    ps.SetLaw(profile.wrapped, law, False, False)
    ps.Build()
    if not ps.IsDone() or not ps.MakeSolid():
        raise _Redraw("the law sweep failed")
    return ps.Shape()


def _varying_radius(rng) -> tuple:
    cq = _cq()
    r = rng.uniform(1.5, 3.0)
    n = int(rng.integers(3, 6))
    scale = rng.uniform(0.7, 1.3, size=n)
    pts = _random_walk(rng, int(rng.integers(3, 6)), rng.uniform(5.0, 8.0) * r,
                       rng.uniform(20.0, 50.0), rng.random() < 0.3)
    edge = _spline_edge(pts)
    axis = _sample([edge], 200)
    _check_path(axis, 1.1 * r * scale.max())
    path = cq.Wire.assembleEdges([edge])
    solid = _law_sweep(cq.Wire.makeCircle(r, path.startPoint(), path.tangentAt(0.0)), path,
                       scale)
    radii = r * scale
    params = {"radius": r, "radii": radii.round(4).tolist(), "points": pts.round(4).tolist()}
    return solid, [axis], 1.1 * float(radii.max()), params, \
        f"circle swept along a spline, radius {radii.min():.2f}-{radii.max():.2f} " \
        f"interpolated at {n} steps"


def _reducer(rng) -> tuple:
    cq = _cq()
    r1 = rng.uniform(1.5, 4.0)
    r2 = r1 * rng.uniform(0.4, 0.85)
    if rng.random() < 0.3:  # widening reducers too
        r1, r2 = r2, r1
    lc = rng.uniform(1.0, 4.0) * max(r1, r2)
    angles = rng.uniform(0.0, 360.0, size=3)
    z = np.array([0.0, 0.0, 1.0])
    if rng.random() < 0.3:  # a single frustum
        cone = _turned(cq.Solid.makeCone(r1, r2, lc), (0, 0, 0), z, angles[0])
        axis = _line((0, 0, 0), (0, 0, lc), 40)
        params = {"radii": (r1, r2), "length": lc, "seam_deg": angles[:1].tolist()}
        return cone, [axis], max(r1, r2), params, "cone frustum"
    l1, l2 = rng.uniform(2.0, 5.0) * r1, rng.uniform(2.0, 5.0) * r2
    c1 = _turned(cq.Solid.makeCylinder(r1, l1), (0, 0, 0), z, angles[0])
    cone = _turned(cq.Solid.makeCone(r1, r2, lc, _v((0, 0, l1))), (0, 0, l1), z, angles[1])
    c2 = _turned(cq.Solid.makeCylinder(r2, l2, _v((0, 0, l1 + lc))), (0, 0, l1 + lc), z,
                 angles[2])
    shape = c1.fuse(cone).fuse(c2).clean()
    axis = _line((0, 0, 0), (0, 0, l1 + lc + l2), 60)
    params = {"radii": (r1, r2), "lengths": (l1, lc, l2), "seam_deg": angles.tolist()}
    return shape, [axis], max(r1, r2), params, "cylinder - cone - cylinder fused"


def _plate_fillet(rng) -> tuple:
    cq = _cq()
    r = rng.uniform(2.0, 5.0)
    hollow = rng.random() < 0.4
    ri = rng.uniform(0.5, 0.8) * r
    t = rng.uniform(0.4, 1.0) * r
    w = rng.uniform(3.0, 5.0) * r
    h = rng.uniform(2.0, 5.0) * r
    rf = rng.uniform(0.15, 0.5) * r
    wp = cq.Workplane("XY").box(w, w, t).faces(">Z").workplane().circle(r)
    if hollow:
        wp = wp.circle(ri)
    wp = wp.extrude(h)
    e = r + 0.1 * r
    wp = wp.edges(cq.selectors.BoxSelector((-e, -e, t / 2 - 0.1 * t),
                                           (e, e, t / 2 + 0.1 * t))).fillet(rf)
    shape = wp.val()
    axis = _line((0, 0, t / 2), (0, 0, t / 2 + h), 30)
    params = {"radius": r, "inner_radius": ri if hollow else None, "plate": (w, t),
              "height": h, "fillet": rf}
    return shape, [axis], r, params, \
        f"{'hollow ' if hollow else ''}pipe on a plate with a fillet (r {rf:.2f})"


def _holes(rng) -> tuple:
    cq = _cq()
    r = rng.uniform(2.0, 5.0)
    hollow = rng.random() < 0.6
    ri = rng.uniform(0.6, 0.85) * r
    length = rng.uniform(4.0, 8.0) * r
    k = int(rng.integers(1, 4))
    rh = rng.uniform(0.15, 0.35) * r
    margin = 2.5 * rh
    zs = np.sort(rng.uniform(margin, length - margin, size=k))
    if k > 1 and np.diff(zs).min() < 3.0 * rh:
        raise _Redraw("holes too close")
    wp = cq.Workplane("XY").circle(r)
    if hollow:
        wp = wp.circle(ri)
    shape = wp.extrude(length).val()
    holes, axes = [], [_line((0, 0, 0), (0, 0, length), 40)]
    for z in zs:
        a = rng.uniform(0.0, 2 * math.pi)
        d = np.array([math.cos(a), math.sin(a), 0.0])
        through = bool(rng.random() < 0.3)
        start = np.array([0.0, 0.0, z]) - (1.5 * r * d if through else 0.0)
        drill = cq.Solid.makeCylinder(rh, (3.0 if through else 1.5) * r, _v(start), _v(d))
        shape = shape.cut(drill)
        holes.append({"z": float(z), "angle_deg": math.degrees(a), "through": through})
        axes.append(_line(start, start + (3.0 if through else 1.5) * r * d, 20))
    params = {"radius": r, "inner_radius": ri if hollow else None, "length": length,
              "hole_radius": rh, "holes": holes}
    return shape, axes, r, params, f"{'hollow' if hollow else 'solid'} tube with {k} radial hole(s)"


def _bend(rng, r: float, start, tangent, normal, angle: float, bend_r: float, seam: float):
    """A torus section: the circle of radius ``r`` at ``start`` (normal ``tangent``) turned
    by ``angle`` about the axis ``bend_r`` away along ``normal``; the solid, the end point,
    the end tangent and the sampled arc."""
    cq = _cq()
    start, tangent, normal = (np.asarray(x, float) for x in (start, tangent, normal))
    centre = start + bend_r * normal
    rot_axis = _unit(np.cross(tangent, normal))
    prof = _turned(cq.Wire.makeCircle(r, _v(start), _v(tangent)), start, tangent, seam)
    solid = cq.Solid.revolve(prof, [], math.degrees(angle), _v(centre), _v(centre + rot_axis))
    ts = np.linspace(0.0, angle, max(20, int(60 * angle / math.pi)))
    arc = np.array([centre + _rotate(start - centre, rot_axis, x) for x in ts])
    end = arc[-1]
    end_t = _unit(_rotate(tangent, rot_axis, angle))
    if np.linalg.norm(arc[1] - arc[0] - (ts[1] * bend_r) * tangent) > 0.05 * ts[1] * bend_r:
        raise FuzzError("the torus section does not turn the way its sampled axis does")
    return solid, end, end_t, arc


def _fused_bend(rng) -> tuple:
    cq = _cq()
    r = rng.uniform(1.5, 3.5)
    two = rng.random() < 0.3
    p, d = np.zeros(3), np.array([0.0, 0.0, 1.0])
    l0 = rng.uniform(2.0, 5.0) * r
    solid = _turned(cq.Solid.makeCylinder(r, l0, _v(p - l0 * d), _v(d)), p, d,
                    rng.uniform(0, 360))
    parts = [_line(p - l0 * d, p, 30)]
    params = {"radius": r, "lengths": [l0], "bends": []}
    normal = np.array([1.0, 0.0, 0.0])
    for k in range(2 if two else 1):
        angle = math.radians(rng.uniform(30.0, 150.0))
        bend_r = rng.uniform(2.5, 5.0) * r
        if k:
            normal = _unit(_rotate(normal, d, rng.uniform(math.pi / 4, 3 * math.pi / 4)))
        elbow, end, end_t, arc = _bend(rng, r, p, d, normal, angle, bend_r,
                                       rng.uniform(0, 360))
        ln = rng.uniform(2.0, 5.0) * r
        cyl = _turned(cq.Solid.makeCylinder(r, ln, _v(end), _v(end_t)), end, end_t,
                      rng.uniform(0, 360))
        solid = solid.fuse(elbow).fuse(cyl)
        parts += [arc, _line(end, end + ln * end_t, 30)]
        params["bends"].append({"angle_deg": math.degrees(angle), "bend_radius": bend_r})
        params["lengths"].append(ln)
        p, d = end + ln * end_t, end_t
        normal = _unit(np.cross(np.cross(d, normal), d))  # keep it orthogonal to d
    solid = solid.clean()
    axis = np.vstack([parts[0]] + [x[1:] for x in parts[1:]])
    _check_path(axis[::2], r)
    return solid, [axis], r, params, \
        f"cylinder - {'two bends' if two else 'bend'} - cylinder built separately and fused"


def _hollow_elbow(rng) -> tuple:
    cq = _cq()
    r = rng.uniform(2.0, 5.0)
    ri = rng.uniform(0.6, 0.9) * r
    l1, l2 = rng.uniform(1.5, 4.0) * r, rng.uniform(1.5, 4.0) * r
    bend_r = rng.uniform(2.0, 4.0) * r
    angle = math.radians(rng.uniform(30.0, 150.0))
    p1 = np.array([0.0, 0.0, l1])
    centre = p1 + np.array([bend_r, 0.0, 0.0])
    rot_axis = np.array([0.0, 1.0, 0.0])  # +z turns towards +x
    end = centre + _rotate(p1 - centre, rot_axis, angle)
    end_t = _unit(_rotate(np.array([0.0, 0.0, 1.0]), rot_axis, angle))
    edges = [cq.Edge.makeLine(_v((0, 0, 0)), _v(p1)),
             cq.Edge.makeTangentArc(_v(p1), _v((0, 0, 1)), _v(end)),
             cq.Edge.makeLine(_v(end), _v(end + l2 * end_t))]
    path = cq.Wire.assembleEdges(edges)
    outer = cq.Wire.makeCircle(r, _v((0, 0, 0)), _v((0, 0, 1)))
    inner = cq.Wire.makeCircle(ri, _v((0, 0, 0)), _v((0, 0, 1)))
    solid = _sweep(outer, path, [inner])
    axis = _sample(edges, 60)
    params = {"radius": r, "inner_radius": ri, "lengths": (l1, l2), "bend_radius": bend_r,
              "angle_deg": math.degrees(angle)}
    return solid, [axis], r, params, \
        f"hollow elbow ({math.degrees(angle):.0f} degrees) swept along line - arc - line"


_BUILDERS = {
    "spline_sweep": _spline_sweep,
    "helix_sweep": _helix_sweep,
    "ellipse_sweep": _ellipse_sweep,
    "varying_radius": _varying_radius,
    "reducer": _reducer,
    "plate_fillet": _plate_fillet,
    "holes": _holes,
    "fused_bend": _fused_bend,
    "hollow_elbow": _hollow_elbow,
}


# ----------------------------------------------------------------------------- placing
def _random_rotation(rng) -> np.ndarray:
    q = _unit(rng.normal(size=4))
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _place(shape, axes: list[np.ndarray], scale: float, rot: np.ndarray, move: np.ndarray):
    """``shape`` and its axis paths scaled about the origin, turned by ``rot`` and moved
    by ``move`` (the geometry itself, no scaled location)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from OCP.gp import gp_Trsf

    trsf = gp_Trsf()
    trsf.SetValues(*(scale * rot[0]), move[0], *(scale * rot[1]), move[1],
                   *(scale * rot[2]), move[2])
    out = BRepBuilderAPI_Transform(shape, trsf, True).Shape()
    return out, [scale * a @ rot.T + move for a in axes]


def _surface_points(face, n: int = 7) -> np.ndarray:
    """``(n * n, 3)`` points of the surface of ``face`` over its parameter box."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepTools import BRepTools

    s = BRepAdaptor_Surface(face)
    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    pts = [s.Value(float(u), float(v)) for u in np.linspace(u0, u1, n)
           for v in np.linspace(v0, v1, n)]
    return np.array([[p.X(), p.Y(), p.Z()] for p in pts])


def _check_axes(shape, closed: list[int], axes: list[np.ndarray], reach: float) -> None:
    """Raise :class:`FuzzError` unless every closed face lies within ``reach`` of the
    known axis paths (a check of the generator: the paths are where the pipes are)."""
    from scipy.spatial import cKDTree

    tree = cKDTree(np.vstack(axes))
    faces = _faces(shape)
    for i in closed:
        d = float(tree.query(_surface_points(faces[i]))[0].max())
        if d > reach:
            raise FuzzError(f"face {i} lies {d:.3g} from the known axis paths "
                            f"(more than {reach:.3g})")


def _closed_faces(shape) -> list[int]:
    from .foreign import closed_direction

    return [i for i, f in enumerate(_faces(shape)) if closed_direction(f) is not None]


def _pick(rng, weights: dict):
    keys = list(weights)
    p = np.array([weights[k] for k in keys], float)
    return keys[int(rng.choice(len(keys), p=p / p.sum()))]


def _rng(seed: int):
    return np.random.default_rng([int(seed), 0x5EA1])


def _plan(rng, kind: str | None = None) -> tuple[str, str | None]:
    kind = _pick(rng, KINDS) if kind is None else kind
    if kind not in _BUILDERS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    return kind, _pick(rng, FOREIGN_WEIGHTS)


def plan(seed: int) -> tuple[str, str | None]:
    """The kind and the foreign-style variant :func:`fuzz_model` picks for ``seed``
    (without building it; the variant is left out when it cannot be made)."""
    return _plan(_rng(seed))


def fuzz_model(seed: int, kind: str | None = None, foreign: str | None | bool = True
               ) -> Fixture:
    """A random pipe model for ``seed`` (deterministic).

    Parameters
    ----------
    seed : int
        Seeds ``numpy.random.default_rng``; picks the kind, every dimension, the
        placement and the foreign-style variant.
    kind : str, optional
        One of :data:`KINDS` instead of the seed's pick (the dimensions still come from
        the seed).
    foreign : str, None or bool
        ``True`` (default): the seed picks the variant (:data:`FOREIGN_WEIGHTS`);
        ``False`` or ``None``: none; a mode of :data:`cad_fixtures.foreign.FOREIGN_MODES`:
        that one.

    Returns
    -------
    Fixture
        ``name`` ``"fuzz_<seed>"``, the shape, the sampled axis paths, the radius, a
        one-line description in ``notes``, ``expected_pipes`` (the faces that come from
        closed faces: every one a pipe face), ``expected_planar`` and in ``meta``:
        ``seed``, ``kind``, ``params`` (the dimensions drawn), ``scale``, ``foreign``
        (the variant or None), ``base_shape`` (the model before the variant),
        ``source`` (face -> face of ``base_shape`` it comes from), ``pipe_faces``
        (faces from closed faces of ``base_shape``), ``draws`` (dimension draws made),
        ``foreign_error`` (why a variant could not be made; the model is then left
        without it).

    Raises
    ------
    FuzzError
        No valid model after :data:`MAX_DRAWS` draws.
    """
    from .foreign import ForeignError, foreign_shape

    rng = _rng(seed)
    kind, variant = _plan(rng, kind)
    if foreign is not True:
        variant = foreign or None
    scale = float(np.exp(rng.uniform(math.log(0.5), math.log(3.0))))
    rot, move = _random_rotation(rng), rng.uniform(-50.0, 50.0, size=3)
    why, draws = "", 0
    while draws < MAX_DRAWS:
        draws += 1
        try:
            solid, axes, radius, params, what = _BUILDERS[kind](rng)
        except _Redraw as exc:
            why = str(exc)
            continue
        shape = getattr(solid, "wrapped", solid)
        if _is_valid(shape):
            break
        why = "OCCT built an invalid solid"
    else:
        raise FuzzError(f"seed {seed} ({kind}): no valid model in {MAX_DRAWS} draws ({why})")
    base, axes = _place(shape, axes, scale, rot, move)
    if not _is_valid(base):
        raise FuzzError(f"seed {seed} ({kind}): the placed model is not valid")
    closed = _closed_faces(base)
    _check_axes(base, closed, axes, 1.6 * radius * scale)
    n_base = len(_faces(base))
    out, source, foreign_error = base, list(range(n_base)), ""
    if variant is not None:
        try:
            res = foreign_shape(base, int(seed), variant)
            out, source = res.shape, list(res.source)
        except ForeignError as exc:
            foreign_error, variant = str(exc), None
    pipe_faces = [j for j, i in enumerate(source) if i in closed]
    planar = _planar_count(out)
    notes = f"{what}, scale {scale:.2f}" + (f" [foreign style: {variant}]" if variant else "")
    meta = {"seed": int(seed), "kind": kind, "params": params, "scale": scale,
            "foreign": variant, "base_shape": base, "source": source,
            "pipe_faces": pipe_faces, "draws": draws, "foreign_error": foreign_error}
    return Fixture(f"fuzz_{seed}", out, axes if len(axes) > 1 else axes[0], radius * scale,
                   notes, expected_pipes=len(pipe_faces), expected_planar=planar, meta=meta)


def _planar_count(shape) -> int:
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Plane

    return sum(BRepAdaptor_Surface(f).GetType() == GeomAbs_Plane for f in _faces(shape))


# ----------------------------------------------------------------------------- checking
@dataclass
class FuzzOutcome:
    """What :func:`check_model` measured on one model.

    Attributes
    ----------
    seed : int
        The model's seed.
    kind, foreign, notes : str
        The model's kind, foreign-style variant ("" for none) and description.
    built : bool
        The generator made a model (else ``failures`` says why).
    seamed : bool
        Every pipe face (every face from a closed face of the model) is recognised as a
        pipe and has a seam.
    pipe_faces, seamed_faces : int
        How many there are and how many are seamed.
    valid : bool
        The pipeline's output passes ``BRepCheck_Analyzer``.
    roundtrip_ok : bool
        ``write_checked(...).ok`` on a STEP file and the re-read file is valid.
    area_error : float
        ``|A_out - A_in| / A_in`` (:func:`area_error`: accurate integration where
        ``BRepGProp`` sees a change); NaN when not measured.  A failure when above
        1e-6 or when :func:`pipeseam.occ.pipeline._same_area` says the area changed.
    spread_deg : float
        Worst theta spread of a seam (degrees, ``cad_fixtures.pipes.angle_spread_deg``
        on the face of the model before the foreign-style variant); 0 without seams.
    failures : list of tuple
        ``(reason, detail)``: what misses a target; ``reason`` is short, for grouping.
    seconds : float
        Time to build and check the model.
    """

    seed: int
    kind: str = ""
    foreign: str = ""
    notes: str = ""
    built: bool = False
    seamed: bool = False
    pipe_faces: int = 0
    seamed_faces: int = 0
    valid: bool = False
    roundtrip_ok: bool = False
    area_error: float = math.nan
    spread_deg: float = 0.0
    failures: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        """No failure."""
        return not self.failures


def _region(entry) -> int:
    return entry.get("region", entry["index"])


def seam_spreads(fx: Fixture, report: dict) -> dict[int, float]:
    """``{input face: worst theta spread (degrees)}`` of the seams in ``report``.

    Each seam is measured on the face of ``meta["base_shape"]`` its face comes from (the
    whole closed face: a split half is measured on the surface it was cut from) with
    ``cad_fixtures.pipes.angle_spread_deg``, the measure of the pipeline tests.
    """
    from cad_fixtures.pipes import angle_spread_deg

    base = _faces(fx.meta.get("base_shape", fx.shape))
    source = fx.meta.get("source", list(range(len(base))))
    out: dict[int, float] = {}
    seen = set()
    for f in report["faces"]:
        if f["role"] != "pipe" or _region(f) in seen:
            continue
        seen.add(_region(f))
        for poly in f["seams"]:
            s = angle_spread_deg(base[source[f["index"]]], np.asarray(poly, float),
                                 fx.axis_paths)
            out[f["index"]] = max(out.get(f["index"], 0.0), s)
    return out


def area_error(a, b) -> tuple[float, float, float]:
    """Relative area change from ``a`` to ``b`` and the two areas.

    ``BRepGProp`` first; when it sees a change above 1e-9 relative, both areas are
    measured again accurately (:func:`pipeseam.occ._area.shape_area`): ``BRepGProp``
    alone drifts by up to ~1e-6 on B-spline sweeps even where nothing changed.
    """
    from pipeseam.occ._area import shape_area
    from pipeseam.occ.pipeline import _area

    a0, a1 = _area(a), _area(b)
    if abs(a1 - a0) > 1e-9 * abs(a0):
        a0, a1 = float(shape_area(a)), float(shape_area(b))
    return abs(a1 - a0) / max(abs(a0), 1e-300), a0, a1


def check_model(fx: Fixture, mode: str = "split", workdir: str | Path | None = None,
                out: FuzzOutcome | None = None) -> FuzzOutcome:
    """Seam ``fx`` with :func:`pipeseam.occ.pipeline.run_pipeline` and measure the result.

    Parameters
    ----------
    fx : Fixture
        A model of :func:`fuzz_model` (``meta`` gives its pipe faces and source faces).
    mode : str
        ``"split"`` or ``"seam"``.
    workdir : str or Path, optional
        Where the STEP file of the round trip is written (default: a temporary folder).
    out : FuzzOutcome, optional
        Filled in and returned (default: a new one).

    Returns
    -------
    FuzzOutcome
        The measures and the failures (reasons against :data:`TARGETS`).
    """
    from OCP.BRepCheck import BRepCheck_Analyzer

    from pipeseam.occ import read_shape
    from pipeseam.occ.pipeline import _same_area, run_pipeline
    from pipeseam.occ.roundtrip import write_checked

    o = out if out is not None else FuzzOutcome(int(fx.meta.get("seed", -1)))
    o.kind, o.foreign, o.notes = fx.meta.get("kind", fx.name), fx.meta.get("foreign") or "", \
        fx.notes
    fail = o.failures.append
    try:
        res = run_pipeline(fx.shape, mode=mode)
    except Exception as exc:  # noqa: BLE001 - every failure is a finding of the fuzzer
        fail(("pipeline raised", f"{type(exc).__name__}: {exc}".splitlines()[0][:200]))
        return o
    faces = res.report["faces"]
    pipes = fx.meta.get("pipe_faces", [])
    o.pipe_faces = len(pipes)
    missing = []
    for j in pipes:
        f = faces[j]
        if f["role"] != "pipe":
            missing.append((j, f"role {f['role']}", f.get("note", "")))
        elif not f["seams"]:
            missing.append((j, f"{f['loops']} loops", f.get("note", "")))
    o.seamed_faces = len(pipes) - len(missing)
    o.seamed = not missing
    for j, what, note in missing:
        reason = "pipe face not recognised" if what.startswith("role") else "pipe face unseamed"
        fail((reason, f"face {j} ({what}): {note}"[:200]))
    o.valid = bool(BRepCheck_Analyzer(res.shape).IsValid())
    if not o.valid:
        fail(("output invalid", "BRepCheck_Analyzer fails on the seamed shape"))
    ok, a0, a1 = _same_area(fx.shape, res.shape, TARGETS["area"])
    o.area_error, a0, a1 = area_error(fx.shape, res.shape)
    if not ok or o.area_error > TARGETS["area"]:
        fail(("area changed", f"relative {o.area_error:.2e} ({a0:.9g} -> {a1:.9g})"))
    try:
        with tempfile.TemporaryDirectory(dir=workdir) as tmp:
            path = Path(tmp) / f"{fx.name}.step"
            rt = write_checked(res.shape, path)
            reread_valid = bool(BRepCheck_Analyzer(read_shape(path)).IsValid())
        o.roundtrip_ok = bool(rt.ok) and reread_valid
        if not o.roundtrip_ok:
            fail(("STEP round trip", f"ok {rt.ok}, re-read valid {reread_valid}: "
                  f"{rt.note}"[:200]))
    except Exception as exc:  # noqa: BLE001
        fail(("STEP round trip raised", f"{type(exc).__name__}: {exc}".splitlines()[0][:200]))
    spreads = seam_spreads(fx, res.report)
    o.spread_deg = max(spreads.values(), default=0.0)
    if o.spread_deg > TARGETS["spread_deg"]:
        worst = max(spreads, key=spreads.get)
        fail(("theta spread", f"{o.spread_deg:.2f} deg on face {worst} "
              f"({faces[worst]['evidence'].get('surface_type', '?')})"))
    return o


def run_seed(seed: int, mode: str = "split", workdir: str | Path | None = None) -> FuzzOutcome:
    """Build the model of ``seed`` and check it; never raises (a generator failure is a
    failure ``"generator"``, an unexpected error ``"fuzzer raised"``)."""
    t0 = time.perf_counter()
    o = FuzzOutcome(int(seed))
    try:
        fx = fuzz_model(seed)
        o.built = True
        check_model(fx, mode, workdir, out=o)
    except FuzzError as exc:
        o.failures.append(("generator", str(exc)[:200]))
    except Exception as exc:  # noqa: BLE001
        where = traceback.extract_tb(exc.__traceback__)[-1]
        o.failures.append(("fuzzer raised", f"{type(exc).__name__}: {exc} "
                           f"({Path(where.filename).name}:{where.lineno})"[:200]))
    o.seconds = time.perf_counter() - t0
    return o
