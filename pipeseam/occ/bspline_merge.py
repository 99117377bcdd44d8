"""Pipe faces written as strips of separate B-spline surfaces: merging them into one.

STEP files of other CAD systems (SolidWorks, CATIA, ...) write a periodic B-spline tube
(a swept or lofted pipe) as two or more faces split along iso lines of the periodic
parameter, each face on its *own* B-spline surface -- a segment of the original.
``ShapeUpgrade_UnifySameDomain`` never joins faces on different B-spline surfaces, so
:func:`merge_bspline_strips` does it:

1. **Groups.**  Faces on B-spline, Bezier or rectangular-trimmed B-spline / Bezier
   surfaces without a native seam of their own are linked across the edges that two of
   them share and that lie on an iso line at a boundary of both faces' parameter
   ranges.  A group is a cycle of such links: each face is entered on one side of its
   split parameter and left on the other, and the last face leads back to the first --
   a tube closed in the split direction.

2. **One surface.**  Each piece's surface (segmented to the face's range in the split
   direction) is written in the common parameters ``(S, T)`` of the merged surface
   (``S`` along the split direction, ``T`` across it) by an affine map found from the
   shared edges' pcurves: a *shift* in ``S`` (a reversal where a piece runs the other
   way, a swap where a piece is split along v) and, across, the identity or the map
   that makes the shared edges' parameters agree.  The pieces are brought to common
   degrees (``IncreaseDegree``) and a common ``T`` knot vector (``InsertVKnots``), the
   rational weights of each piece scaled so that its first pole row is the previous
   piece's last one, and the pole grids joined (shared rows once, junction knots of
   multiplicity = degree).  When the last row is the first one again (weights
   included) the surface is closed periodic (``SetUPeriodic``), and ``RemoveUKnot``
   with a tight tolerance takes out what the junction knots no longer need.  The
   surface is exact: a piece's shared row must match its neighbour's within the
   tolerance, or the group is left alone.

3. **One face.**  Its wires are the pieces' edge uses that are not shared between
   pieces, with pcurves on the new surface (each piece's pcurve carried by the piece's
   map: translated, or mirrored / swapped); the edges between the last piece and the
   first become the face's native seam (used FORWARD and REVERSED, pcurves one period
   apart); the other shared edges disappear.  Edges are not copied: the neighbours keep
   theirs (the same ``TopoDS_Edge`` objects), each edge of the merged face gets a
   pcurve on the new surface.  ``BRepTools_ReShape`` puts the new face in place of the
   pieces.

4. **Checks.**  A group is kept merged only when the new face is valid
   (``BRepCheck_Analyzer``), its area (:func:`pipeseam.occ._area.face_area`) is the
   pieces' sum to 1e-6 relative, and the new surface matches each piece's surface
   pointwise (a grid over each piece's face, at the mapped parameters) within the
   tolerance (1e-7 of the model's bounding-box diagonal by default).  The whole result
   is checked at the end; where it is invalid while the input is valid, the groups are
   tried one at a time and the ones that break it are left alone.  Nothing is healed.

Side effect: the edges of a merged face carry one more pcurve (on the new surface);
the input shape is otherwise not modified and stays valid.  The result's
``region_of`` follows :class:`pipeseam.occ.regions.Merge`: for every input face
(``TopExp.MapShapes_s`` order) the index of the face of the new shape it is part of.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import require

require("OCP", "cad")

from OCP.Bnd import Bnd_Box  # noqa: E402
from OCP.BRep import BRep_Builder, BRep_Tool  # noqa: E402
from OCP.BRepBndLib import BRepBndLib  # noqa: E402
from OCP.BRepCheck import BRepCheck_Analyzer  # noqa: E402
from OCP.BRepTools import BRepTools, BRepTools_ReShape  # noqa: E402
from OCP.Geom import (  # noqa: E402
    Geom_BezierSurface,
    Geom_BSplineSurface,
    Geom_RectangularTrimmedSurface,
)
from OCP.Geom2d import (  # noqa: E402
    Geom2d_BezierCurve,
    Geom2d_BSplineCurve,
    Geom2d_Line,
    Geom2d_TrimmedCurve,
)
from OCP.Geom2dConvert import Geom2dConvert  # noqa: E402
from OCP.GeomConvert import GeomConvert  # noqa: E402
from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Trsf2d, gp_Vec2d  # noqa: E402
from OCP.Standard import Standard_Failure  # noqa: E402
from OCP.TColgp import TColgp_Array2OfPnt  # noqa: E402
from OCP.TColStd import (  # noqa: E402
    TColStd_Array1OfInteger,
    TColStd_Array1OfReal,
    TColStd_Array2OfReal,
)
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_FORWARD, TopAbs_REVERSED  # noqa: E402
from OCP.TopExp import TopExp  # noqa: E402
from OCP.TopLoc import TopLoc_Location  # noqa: E402
from OCP.TopoDS import TopoDS, TopoDS_Face, TopoDS_Iterator, TopoDS_Shape, TopoDS_Wire  # noqa: E402
from OCP.TopTools import (  # noqa: E402
    TopTools_IndexedDataMapOfShapeListOfShape,
    TopTools_IndexedMapOfShape,
)

from ._area import face_area  # noqa: E402

__all__ = ["StripGroup", "StripMerge", "merge_bspline_strips"]

#: Relative tolerance of the area check.
AREA_RTOL = 1e-6
#: Default geometric tolerance, relative to the model's bounding-box diagonal.
REL_TOL = 1e-7
_MIN, _MAX = 0, 1  # sides of a face in its split parameter


class _Refused(Exception):
    """A group cannot be merged exactly (the message says why)."""


@dataclass
class StripGroup:
    """One group of strip faces found by :func:`merge_bspline_strips`.

    Attributes
    ----------
    faces : list[int]
        The input faces of the group, in the order they are joined (the merged face's
        native seam lies between the last and the first).
    merged : bool
        Whether they became one face.
    face : int
        The index of the merged face in the new shape (-1 when not merged).
    periodic : bool
        Whether the merged surface is periodic (else closed but not periodic).
    removed_knots : int
        Junction knot multiplicities ``RemoveUKnot`` could take out.
    deviation : float
        Largest distance between a piece's surface and the merged surface found by the
        pointwise check.
    area : float
        The pieces' total area (:func:`~pipeseam.occ._area.face_area`).
    merged_area : float
        The merged face's area (0 when not built).
    note : str
        Why the group was left alone, when it was.
    """

    faces: list[int]
    merged: bool = False
    face: int = -1
    periodic: bool = False
    removed_knots: int = 0
    deviation: float = 0.0
    area: float = 0.0
    merged_area: float = 0.0
    note: str = ""


@dataclass
class StripMerge:
    """The outcome of :func:`merge_bspline_strips`.

    Unpacks as ``shape, region_of = merge_bspline_strips(shape)``.

    Attributes
    ----------
    shape : TopoDS_Shape
        The new shape (the input itself when nothing was merged).
    region_of : list[int]
        For every input face (``TopExp.MapShapes_s`` order, 0-based), the index of the
        face of ``shape`` it is part of.
    members : list[list[int]]
        For every face of ``shape``, the input faces it consists of.
    groups : list[StripGroup]
        Every group found, merged or not.
    tolerance : float
        The geometric tolerance used.
    """

    shape: TopoDS_Shape
    region_of: list[int]
    members: list[list[int]] = field(default_factory=list)
    groups: list[StripGroup] = field(default_factory=list)
    tolerance: float = 0.0

    @property
    def merged(self) -> bool:
        """Whether any two input faces became one."""
        return any(len(m) > 1 for m in self.members)

    def __iter__(self):
        return iter((self.shape, self.region_of))


# ----------------------------------------------------------------------------- helpers
def _face_map(shape) -> TopTools_IndexedMapOfShape:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, m)
    return m


def _diagonal(shape) -> float:
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, False)
    if box.IsVoid():
        return 1.0
    x0, y0, z0, x1, y1, z1 = box.Get()
    return max(1e-9, math.dist((x0, y0, z0), (x1, y1, z1)))


def _valid(shape) -> bool:
    return bool(BRepCheck_Analyzer(shape).IsValid())


def _reversed(o):
    return TopAbs_REVERSED if o == TopAbs_FORWARD else TopAbs_FORWARD


def _bspline_of(face) -> Geom_BSplineSurface | None:
    """A B-spline copy of the face's surface (location applied), segmented to the
    rectangle of a trimmed surface; None for other surface kinds."""
    surf = BRep_Tool.Surface_s(face)  # with the face's location applied
    bounds = None
    if isinstance(surf, Geom_RectangularTrimmedSurface):
        bounds = surf.Bounds()
        surf = surf.BasisSurface()
    if isinstance(surf, Geom_BezierSurface):
        surf = GeomConvert.SurfaceToBSplineSurface_s(surf)
    elif isinstance(surf, Geom_BSplineSurface):
        surf = surf.Copy()
    else:
        return None
    if bounds is not None:
        u0, u1, v0, v1 = surf.Bounds()
        if (bounds[0] > u0 or bounds[1] < u1 or bounds[2] > v0 or bounds[3] < v1
                or surf.IsUPeriodic() or surf.IsVPeriodic()):
            surf.Segment(*bounds)
    return surf


def _edge_uses(face) -> list:
    """``(oriented edge, pcurve, first, last)`` for every edge use in the wires of a
    FORWARD copy of ``face`` (orientations relative to the face's surface)."""
    f = TopoDS.Face_s(face.Oriented(TopAbs_FORWARD))
    out = []
    wires = TopoDS_Iterator(f)
    while wires.More():
        it = TopoDS_Iterator(wires.Value())
        while it.More():
            e = TopoDS.Edge_s(it.Value())
            first, last = BRep_Tool.Range_s(e, f)
            c = BRep_Tool.CurveOnSurface_s(e, f, 0.0, 0.0)
            if c is None:
                raise _Refused("an edge has no pcurve on its face")
            out.append((e, c, first, last))
            it.Next()
        wires.Next()
    return out


def _has_seam(uses) -> bool:
    seen: list = []
    for e, *_ in uses:
        if BRep_Tool.Degenerated_s(e):
            continue
        if any(o.IsSame(e) for o in seen):
            return True
        seen.append(e)
    return False


def _samples(curve, first: float, last: float, n: int = 9) -> np.ndarray:
    out = []
    for t in np.linspace(first, last, n):
        p = curve.Value(float(t))
        out.append((p.X(), p.Y()))
    return np.array(out)


# ----------------------------------------------------------------------------- arrays
@dataclass
class _Grid:
    """A B-spline surface as arrays, ``poles[i, j]`` with ``i`` along u (S)."""

    poles: np.ndarray  # (nu, nv, 3)
    weights: np.ndarray  # (nu, nv)
    uknots: np.ndarray
    umults: np.ndarray
    vknots: np.ndarray
    vmults: np.ndarray
    udeg: int
    vdeg: int

    @classmethod
    def of(cls, s: Geom_BSplineSurface) -> _Grid:
        nu, nv = s.NbUPoles(), s.NbVPoles()
        poles = np.empty((nu, nv, 3))
        weights = np.empty((nu, nv))
        for i in range(nu):
            for j in range(nv):
                p = s.Pole(i + 1, j + 1)
                poles[i, j] = (p.X(), p.Y(), p.Z())
                weights[i, j] = s.Weight(i + 1, j + 1)
        uk = np.array([s.UKnot(i) for i in range(1, s.NbUKnots() + 1)])
        um = np.array([s.UMultiplicity(i) for i in range(1, s.NbUKnots() + 1)])
        vk = np.array([s.VKnot(i) for i in range(1, s.NbVKnots() + 1)])
        vm = np.array([s.VMultiplicity(i) for i in range(1, s.NbVKnots() + 1)])
        return cls(poles, weights, uk, um, vk, vm, s.UDegree(), s.VDegree())

    def transposed(self) -> _Grid:
        return _Grid(self.poles.transpose(1, 0, 2).copy(), self.weights.T.copy(),
                     self.vknots, self.vmults, self.uknots, self.umults, self.vdeg, self.udeg)

    def surface(self, uperiodic: bool = False) -> Geom_BSplineSurface:
        nu, nv = self.weights.shape
        poles = TColgp_Array2OfPnt(1, nu, 1, nv)
        weights = TColStd_Array2OfReal(1, nu, 1, nv)
        for i in range(nu):
            for j in range(nv):
                poles.SetValue(i + 1, j + 1, gp_Pnt(*map(float, self.poles[i, j])))
                weights.SetValue(i + 1, j + 1, float(self.weights[i, j]))
        return Geom_BSplineSurface(poles, weights, _reals(self.uknots), _reals(self.vknots),
                                   _ints(self.umults), _ints(self.vmults), self.udeg,
                                   self.vdeg, uperiodic, False)


def _reals(values) -> TColStd_Array1OfReal:
    a = TColStd_Array1OfReal(1, len(values))
    for i, x in enumerate(values):
        a.SetValue(i + 1, float(x))
    return a


def _ints(values) -> TColStd_Array1OfInteger:
    a = TColStd_Array1OfInteger(1, len(values))
    for i, x in enumerate(values):
        a.SetValue(i + 1, int(x))
    return a


# ----------------------------------------------------------------------------- pieces
@dataclass
class _Side:
    """The edges of face ``face`` on side ``side`` of its parameter ``d``, shared with
    face ``other`` (on that face's side ``oside`` of its parameter ``od``)."""

    edges: list
    other: int
    od: int
    oside: int
    value: float  # the iso value on this face


@dataclass
class _Piece:
    index: int
    face: TopoDS_Face  # as in the input's face map
    d: int  # the split parameter of this face (0: u, 1: v)
    sigma: float  # +1: S grows with the face's parameter d, -1: it runs the other way
    entry: list  # edges shared with the previous piece
    exit: list  # edges shared with the next piece
    surf: Geom_BSplineSurface | None = None
    lo: float = 0.0  # the face's range in d
    hi: float = 0.0
    m: np.ndarray = field(default_factory=lambda: np.eye(2))  # (u, v) -> (S, T)
    off: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def to_st(self, uv: np.ndarray) -> np.ndarray:
        return uv @ self.m.T + self.off

    @property
    def det(self) -> float:
        return float(np.linalg.det(self.m))


def _iso_side(curve, first: float, last: float, bounds, ptol) -> tuple[int, int, float] | None:
    """``(d, side, value)`` when the pcurve is an iso line of parameter ``d`` at the
    face's lower (side 0) or upper (side 1) bound of ``d``; else None."""
    uv = _samples(curve, first, last)
    for d in (0, 1):
        lo, hi = bounds[2 * d], bounds[2 * d + 1]
        if np.ptp(uv[:, d]) > ptol[d] or np.ptp(uv[:, 1 - d]) <= ptol[1 - d]:
            continue
        x = float(np.mean(uv[:, d]))
        if abs(x - lo) <= ptol[d]:
            return d, _MIN, x
        if abs(x - hi) <= ptol[d]:
            return d, _MAX, x
    return None


def _find_sides(faces: TopTools_IndexedMapOfShape, shape, cand: dict[int, list]) -> dict:
    """``{(face, d, side): _Side}`` for the candidate faces' shared iso boundary edges.
    Sides whose edges lead to different faces or sides are left out."""
    ef = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, ef)
    iso: dict[int, list] = {}  # face -> [(edge, d, side, value)]
    for i, uses in cand.items():
        f = TopoDS.Face_s(faces.FindKey(i + 1).Oriented(TopAbs_FORWARD))
        bounds = BRepTools.UVBounds_s(f)
        ptol = [1e-7 * max(1.0, abs(bounds[1] - bounds[0])),
                1e-7 * max(1.0, abs(bounds[3] - bounds[2]))]
        seen: list = []
        out = []
        for e, c, first, last in uses:
            if BRep_Tool.Degenerated_s(e) or any(o.IsSame(e) for o in seen):
                continue
            seen.append(e)
            res = _iso_side(c, first, last, bounds, ptol)
            if res is not None:
                out.append((e, *res))
        iso[i] = out
    sides: dict = {}
    bad: set = set()
    for i, out in iso.items():
        for e, d, side, value in out:
            if not ef.Contains(e):
                continue
            owners = [faces.FindIndex(f) - 1 for f in ef.FindFromKey(e)]
            others = {j for j in owners if j != i}
            if len(set(owners)) != 2 or len(others) != 1:
                continue
            j = others.pop()
            match = [(od, oside) for o, od, oside, _ in iso.get(j, []) if o.IsSame(e)]
            if len(match) != 1:
                continue
            od, oside = match[0]
            key = (i, d, side)
            s = sides.get(key)
            if s is None:
                sides[key] = _Side([e], j, od, oside, value)
            elif (s.other, s.od, s.oside) != (j, od, oside):
                bad.add(key)
            else:
                s.edges.append(e)
    for key in bad:
        sides.pop(key, None)
    return sides


def _cycles(sides: dict, cand) -> list[list[_Piece]]:
    """Closed chains of faces: each entered on one side of its split parameter, left on
    the other, the last leading back to the first (entered on its lower side)."""
    done: set = set()
    out = []
    for i in sorted(cand):
        if i in done:
            continue
        for d in (0, 1):
            if (i, d, _MIN) not in sides or (i, d, _MAX) not in sides:
                continue
            chain = [_Piece(i, None, d, 1.0, sides[(i, d, _MIN)].edges,
                            sides[(i, d, _MAX)].edges, lo=sides[(i, d, _MIN)].value,
                            hi=sides[(i, d, _MAX)].value)]
            key = (i, d, _MAX)
            ok = False
            while len(chain) <= len(cand):
                s = sides[key]
                j, dj, entry = s.other, s.od, s.oside
                if j == i:
                    ok = dj == d and entry == _MIN
                    break
                exit_key, entry_key = (j, dj, 1 - entry), (j, dj, entry)
                if (j in done or any(p.index == j for p in chain) or exit_key not in sides
                        or entry_key not in sides or sides[entry_key].other != key[0]):
                    break
                lo, hi = sides[(j, dj, _MIN)].value, sides[(j, dj, _MAX)].value
                chain.append(_Piece(j, None, dj, 1.0 if entry == _MIN else -1.0,
                                    sides[entry_key].edges, sides[exit_key].edges,
                                    lo=lo, hi=hi))
                key = exit_key
            if ok and len(chain) >= 2:
                out.append(chain)
                done.update(p.index for p in chain)
                break
    return out


# ----------------------------------------------------------------------------- surface
def _fit_t_map(prev: _Piece, piece: _Piece, edges, ptol: float) -> tuple[float, float]:
    """``(a, b)`` with ``T = a * t + b`` for ``piece``'s cross parameter ``t`` so that the
    shared ``edges`` have the same ``T`` on both pieces (checked at samples)."""
    ts, tt = [], []
    for e in edges:
        for p, out in ((prev, ts), (piece, tt)):
            f = TopoDS.Face_s(p.face.Oriented(TopAbs_FORWARD))
            first, last = BRep_Tool.Range_s(e, f)
            c = BRep_Tool.CurveOnSurface_s(e, f, 0.0, 0.0)
            out.append(_samples(c, first, last))
    st_prev = np.concatenate([prev.to_st(uv) for uv in ts])
    t_new = np.concatenate([uv[:, 1 - piece.d] for uv in tt])
    target = st_prev[:, 1]
    ptol = max(ptol, 1e-7 * float(np.ptp(target)))
    if np.ptp(t_new) <= ptol:
        raise _Refused("a shared edge is degenerate across the split direction")
    a, b = np.polyfit(t_new, target, 1)
    for ref in (1.0, -1.0):
        if abs(a - ref) <= 1e-9:
            a = ref
            b = float(np.mean(target - a * t_new))
    if abs(b) <= 1e-12 * max(1.0, np.ptp(target)):
        b = 0.0
    if np.max(np.abs(a * t_new + b - target)) > ptol:
        raise _Refused("the shared edges' parameters across the split do not match")
    return float(a), float(b)


def _normalised(piece: _Piece, s_start: float, a: float, b: float, t_range) -> _Grid:
    """The piece's surface as a grid in (S, T); sets ``piece.m`` / ``piece.off``."""
    g = _Grid.of(piece.surf)
    if piece.d == 1:
        g = g.transposed()
    c_entry = piece.lo if piece.sigma > 0 else piece.hi
    if piece.sigma < 0:
        g.poles, g.weights = g.poles[::-1].copy(), g.weights[::-1].copy()
        g.uknots, g.umults = g.uknots[::-1].copy(), g.umults[::-1].copy()
    g.uknots = piece.sigma * (g.uknots - c_entry) + s_start
    g.uknots[0] = s_start
    if a < 0:
        g.poles, g.weights = g.poles[:, ::-1].copy(), g.weights[:, ::-1].copy()
        g.vknots, g.vmults = g.vknots[::-1].copy(), g.vmults[::-1].copy()
    if a != 1.0 or b != 0.0:
        g.vknots = a * g.vknots + b
    if t_range is not None:
        if (abs(g.vknots[0] - t_range[0]) > 1e-9 * max(1.0, abs(t_range[1] - t_range[0]))
                or abs(g.vknots[-1] - t_range[1]) > 1e-9 * max(1.0, abs(t_range[1] - t_range[0]))):
            raise _Refused("the pieces' surfaces have different ranges across the split")
        g.vknots[0], g.vknots[-1] = t_range
    if piece.d == 0:
        piece.m = np.array([[piece.sigma, 0.0], [0.0, a]])
    else:
        piece.m = np.array([[0.0, piece.sigma], [a, 0.0]])
    piece.off = np.array([s_start - piece.sigma * c_entry, b])
    return g


def _union_knots(grids: list[_Grid], tol: float) -> tuple[list[float], list[int]]:
    pairs = sorted((float(k), int(m)) for g in grids for k, m in zip(g.vknots, g.vmults, strict=True))
    knots: list[float] = []
    mults: list[int] = []
    for k, m in pairs:
        if knots and abs(k - knots[-1]) <= tol:
            mults[-1] = max(mults[-1], m)
        else:
            knots.append(k)
            mults.append(m)
    return knots, mults


def _joined_surface(pieces: list[_Piece], tol: float, ptol: float) -> tuple:
    """The merged surface from the pieces (their maps set).  Returns
    ``(surface, period, periodic, removed_knots)``."""
    s_start = 0.0
    grids: list[_Grid] = []
    t_range = None
    for k, p in enumerate(pieces):
        a, b = (1.0, 0.0) if k == 0 else _fit_t_map(pieces[k - 1], p, p.entry, ptol)
        if k == 0:
            s_start = p.lo  # the first piece keeps its parameters
        g = _normalised(p, s_start, a, b, t_range)
        if k == 0:
            t_range = (float(g.vknots[0]), float(g.vknots[-1]))
        s_start = float(g.uknots[-1])
        grids.append(g)
    # the closure: the first piece's entry edges, seen from the last piece
    a, b = _fit_t_map(pieces[-1], pieces[0], pieces[0].entry, ptol)
    if a != 1.0 or abs(b) > max(ptol, 1e-7 * (t_range[1] - t_range[0])):
        raise _Refused("the last piece does not lead back to the first one's parameters")

    udeg = max(g.udeg for g in grids)
    vdeg = max(g.vdeg for g in grids)
    surfs = []
    for g in grids:
        s = g.surface()
        s.IncreaseDegree(udeg, vdeg)
        surfs.append(s)
    grids = [_Grid.of(s) for s in surfs]
    ktol = 1e-9 * max(1.0, t_range[1] - t_range[0])
    knots, mults = _union_knots(grids, ktol)
    inner = [(k, m) for k, m in zip(knots, mults, strict=True) if t_range[0] + ktol < k < t_range[1] - ktol]
    if inner:
        for s in surfs:
            s.InsertVKnots(_reals([k for k, _ in inner]), _ints([m for _, m in inner]),
                           ktol, False)
        grids = [_Grid.of(s) for s in surfs]
    nv = grids[0].poles.shape[1]
    if any(g.poles.shape[1] != nv or len(g.vknots) != len(knots) for g in grids):
        raise _Refused("the pieces' knot vectors across the split could not be made equal")

    # join: weights of each piece scaled to continue the previous one
    poles = [grids[0].poles]
    weights = [grids[0].weights]
    uknots = list(grids[0].uknots)
    umults = list(grids[0].umults)
    last_p, last_w = grids[0].poles[-1], grids[0].weights[-1]
    for g in grids[1:]:
        first_p, first_w = g.poles[0], g.weights[0]
        if np.max(np.linalg.norm(first_p - last_p, axis=1)) > tol:
            raise _Refused("two pieces' surfaces do not join exactly along their edges")
        ratio = first_w / last_w
        lam = float(np.mean(ratio))
        if np.max(np.abs(ratio / lam - 1.0)) > 1e-9:
            raise _Refused("two pieces' weights do not join (not one rational surface)")
        w = g.weights / lam
        poles.append(g.poles[1:])
        weights.append(w[1:])
        umults[-1] = udeg  # the junction
        uknots.extend(g.uknots[1:])
        umults.extend(g.umults[1:])
        last_p, last_w = g.poles[-1], w[-1]
    P = np.concatenate(poles)
    W = np.concatenate(weights)
    if np.max(np.linalg.norm(P[-1] - P[0], axis=1)) > tol:
        raise _Refused("the pieces do not close into a tube")
    closure = W[-1] / W[0]
    periodic = bool(np.max(np.abs(closure - 1.0)) <= 1e-9)
    if periodic:
        P[-1], W[-1] = P[0], W[0]
    joined = _Grid(P, W, np.array(uknots), np.array(umults), grids[0].vknots,
                   grids[0].vmults, udeg, vdeg)
    surf = joined.surface()
    if periodic:
        surf.SetUPeriodic()
    # smoothness back where the pieces allow it: junction knots removed as far as
    # RemoveUKnot keeps the surface within a thousandth of the tolerance; the seam knot
    # of a periodic surface is kept (multiplicity 1 at least), as the surface's origin
    # at the face's native seam
    removed = 0
    knots_to_reduce = [(float(g.uknots[0]), 0) for g in grids[1:]]
    if periodic:
        knots_to_reduce.append((float(uknots[0]), 1))
    for x, lowest in knots_to_reduce:
        while True:
            idx = _knot_index(surf, x, ktol)
            if idx is None or surf.UMultiplicity(idx) <= lowest:
                break
            try:
                ok = surf.RemoveUKnot(idx, surf.UMultiplicity(idx) - 1, 1e-3 * tol)
            except Standard_Failure:
                ok = False
            if not ok:
                break
            removed += 1
    period = float(uknots[-1] - uknots[0])
    return surf, period, periodic, removed


def _knot_index(surf, x: float, tol: float) -> int | None:
    for i in range(1, surf.NbUKnots() + 1):
        if abs(surf.UKnot(i) - x) <= tol:
            return i
    return None


def _max_deviation(pieces: list[_Piece], surf, n: int = 9) -> float:
    """Largest distance between each piece's surface and ``surf`` at the mapped
    parameters, on an ``n x n`` grid over the piece's face."""
    dev = 0.0
    for p in pieces:
        orig = BRep_Tool.Surface_s(p.face)
        u0, u1, v0, v1 = BRepTools.UVBounds_s(TopoDS.Face_s(p.face.Oriented(TopAbs_FORWARD)))
        b0, b1, b2, b3 = orig.Bounds()
        u0, u1, v0, v1 = max(u0, b0), min(u1, b1), max(v0, b2), min(v1, b3)
        if p.d == 0:
            u0, u1 = p.lo, p.hi
        else:
            v0, v1 = p.lo, p.hi
        for u in np.linspace(u0, u1, n):
            for v in np.linspace(v0, v1, n):
                s, t = p.to_st(np.array([u, v]))
                dev = max(dev, orig.Value(float(u), float(v)).Distance(surf.Value(float(s), float(t))))
    return dev


# ----------------------------------------------------------------------------- face
def _map_pcurve(c, first: float, last: float, m: np.ndarray, off: np.ndarray):
    """The pcurve ``c`` carried by ``(u, v) -> m @ (u, v) + off``, same parameters."""
    if np.array_equal(m, np.eye(2)):
        return c.Translated(gp_Vec2d(float(off[0]), float(off[1])))
    if set(np.abs(m).ravel()) <= {0.0, 1.0} and abs(abs(np.linalg.det(m)) - 1.0) < 1e-12:
        t = gp_Trsf2d()
        t.SetValues(float(m[0, 0]), float(m[0, 1]), float(off[0]),
                    float(m[1, 0]), float(m[1, 1]), float(off[1]))
        return c.Transformed(t)
    # a scale across the split: exact on B-spline poles only (lines, B-splines, Beziers)
    basis = c.BasisCurve() if isinstance(c, Geom2d_TrimmedCurve) else c
    if not isinstance(basis, Geom2d_Line | Geom2d_BSplineCurve | Geom2d_BezierCurve):
        raise _Refused("a pcurve cannot be carried exactly to the merged surface")
    bs = Geom2dConvert.CurveToBSplineCurve_s(Geom2d_TrimmedCurve(c, first, last))
    for i in range(1, bs.NbPoles() + 1):
        p = bs.Pole(i)
        x, y = m @ np.array([p.X(), p.Y()]) + off
        bs.SetPole(i, gp_Pnt2d(float(x), float(y)))
    return bs


def face_of_wires(builder, surf, loc, tol: float, wires: list[list]) -> TopoDS_Face:
    """A face on ``surf`` bounded by closed wires of edge uses (``_chain``'s output)."""
    face = TopoDS_Face()
    builder.MakeFace(face, surf, loc, tol)
    for wire_uses in wires:
        w = TopoDS_Wire()
        builder.MakeWire(w)
        for e, *_ in wire_uses:
            builder.Add(w, e)
        w.Closed(True)
        builder.Add(face, w)
    return face


def _chain(uses: list, tol: float) -> list[list]:
    """Order edge uses ``(edge, pcurve, first, last)`` into closed wires: each use is
    followed by one starting at its end vertex, the nearest in UV."""
    def ends(u):
        e, c, f, l = u
        a, b = c.Value(f), c.Value(l)
        a, b = np.array([a.X(), a.Y()]), np.array([b.X(), b.Y()])
        return (a, b) if e.Orientation() == TopAbs_FORWARD else (b, a)

    uv = [ends(u) for u in uses]
    first = [TopExp.FirstVertex_s(u[0], True) for u in uses]
    last = [TopExp.LastVertex_s(u[0], True) for u in uses]
    todo = list(range(len(uses)))
    wires = []
    while todo:
        k = todo.pop(0)
        wire = [k]
        while True:
            cur = wire[-1]
            cands = [(float(np.linalg.norm(uv[j][0] - uv[cur][1])), j) for j in todo
                     if first[j].IsSame(last[cur])]
            gap = float(np.linalg.norm(uv[k][0] - uv[cur][1]))
            if last[cur].IsSame(first[k]) and (not cands or gap <= min(cands)[0]):
                if gap > tol:
                    raise _Refused("a wire of the merged face does not close in UV")
                break
            if not cands or min(cands)[0] > tol:
                raise _Refused("the merged face's edges do not close into wires")
            j = min(cands)[1]
            todo.remove(j)
            wire.append(j)
        wires.append([uses[j] for j in wire])
    return wires


def _merged_face(pieces: list[_Piece], surf, period: float, tol: float):
    """The new face on ``surf``; pcurves added to the pieces' edges.  Returns
    ``(face oriented as the pieces in the shell, edges given a pcurve)``."""
    junction = [e for p in pieces[1:] for e in p.entry]
    seam = list(pieces[0].entry)
    orient = set()
    final = []  # (edge oriented on the merged surface, pcurve, first, last)
    tol_face = 0.0
    for p in pieces:
        sign = 1.0 if p.det > 0 else -1.0
        o = p.face.Orientation()
        orient.add(sign * (1.0 if o == TopAbs_FORWARD else -1.0))
        tol_face = max(tol_face, BRep_Tool.Tolerance_s(p.face))
        for e, c, f, l in _edge_uses(p.face):
            if any(e.IsSame(j) for j in junction):
                continue
            nc = _map_pcurve(c, f, l, p.m, p.off)
            ne = e if sign > 0 else TopoDS.Edge_s(e.Oriented(_reversed(e.Orientation())))
            final.append((ne, nc, f, l))
    if len(orient) != 1:
        raise _Refused("the pieces are oriented inconsistently")
    face_o = TopAbs_FORWARD if orient.pop() > 0 else TopAbs_REVERSED

    builder = BRep_Builder()
    loc = TopLoc_Location()
    touched = []
    seams: list[dict] = []
    for e, nc, f, l in final:
        if any(e.IsSame(s) for s in seam):
            d = next((d for d in seams if d["edge"].IsSame(e)), None)
            if d is None:
                d = {"edge": e, "range": (f, l)}
                seams.append(d)
            if e.Orientation() in d:
                raise _Refused("a seam edge is used twice in one orientation")
            d[e.Orientation()] = nc
        elif sum(o.IsSame(e) for o, *_ in final) > 1:
            raise _Refused("an edge not between consecutive pieces is used twice")
    try:
        for e, nc, f, l in final:
            if any(e.IsSame(s) for s in seam):
                continue
            builder.UpdateEdge(e, nc, surf, loc, BRep_Tool.Tolerance_s(e))
            builder.Range(e, surf, loc, f, l)
            touched.append(e)
        for d in seams:
            if TopAbs_FORWARD not in d or TopAbs_REVERSED not in d:
                raise _Refused("a seam edge is used once")
            e = TopoDS.Edge_s(d["edge"].Oriented(TopAbs_FORWARD))
            builder.UpdateEdge(e, d[TopAbs_FORWARD], d[TopAbs_REVERSED], surf, loc,
                               BRep_Tool.Tolerance_s(e))
            builder.Range(e, surf, loc, *d["range"])
            touched.append(e)
        _, _, t0, t1 = surf.Bounds()
        face = face_of_wires(builder, surf, loc, max(tol_face, 1e-7),
                             _chain(final, 1e-6 * (abs(period) + abs(t1 - t0)) + 1e-9))
    except BaseException:
        _drop_pcurves(touched, surf)
        raise
    return TopoDS.Face_s(face.Oriented(face_o)), touched


def _drop_pcurves(edges, surf) -> None:
    builder = BRep_Builder()
    loc = TopLoc_Location()
    for e in edges:
        try:
            builder.UpdateEdge(e, None, surf, loc, BRep_Tool.Tolerance_s(e))
        except Standard_Failure:  # pragma: no cover - nothing to remove
            pass


@dataclass
class _Built:
    group: StripGroup
    pieces: list[_Piece]
    face: TopoDS_Face
    surf: Geom_BSplineSurface
    touched: list


def _build(pieces: list[_Piece], faces, tol: float) -> _Built:
    """Merge one group; raises :class:`_Refused` with the reason."""
    group = StripGroup([p.index for p in pieces])
    for p in pieces:
        p.face = TopoDS.Face_s(faces.FindKey(p.index + 1))
        surf = _bspline_of(p.face)
        if surf is None:  # pragma: no cover - candidates are B-spline faces
            raise _Refused("not a B-spline face")
        if not p.lo < p.hi:
            raise _Refused("a face's sides are not in order")
        for u in (0, 1):
            if surf.IsUPeriodic() if u == 0 else surf.IsVPeriodic():
                (surf.SetUNotPeriodic if u == 0 else surf.SetVNotPeriodic)()
        s0, s1, t0, t1 = surf.Bounds()
        a0, a1 = (s0, s1) if p.d == 0 else (t0, t1)
        ptol = 1e-9 * max(1.0, a1 - a0)
        if p.lo < a0 - 1e3 * ptol or p.hi > a1 + 1e3 * ptol:
            raise _Refused("a face reaches beyond its surface")
        if p.lo > a0 + ptol or p.hi < a1 - ptol:
            if p.d == 0:
                surf.Segment(p.lo, p.hi, t0, t1)
            else:
                surf.Segment(s0, s1, p.lo, p.hi)
        else:  # the surface's own bounds are the exact iso values
            p.lo, p.hi = a0, a1
        p.surf = surf
    span = max(max(abs(p.hi - p.lo) for p in pieces), 1.0)
    surf, period, periodic, removed = _joined_surface(pieces, tol, 1e-7 * span)
    group.periodic, group.removed_knots = periodic, removed
    dev = _max_deviation(pieces, surf)
    group.deviation = dev
    if dev > tol:
        raise _Refused(f"the merged surface deviates {dev:.3g} from a piece's (> {tol:.3g})")
    face, touched = _merged_face(pieces, surf, period, tol)
    try:
        if not _valid(face):
            raise _Refused("the merged face is not valid (BRepCheck_Analyzer)")
        a_old = sum(face_area(TopoDS.Face_s(p.face)) for p in pieces)
        a_new = face_area(face)
        group.area, group.merged_area = a_old, a_new
        if abs(a_new - a_old) > AREA_RTOL * max(abs(a_old), 1e-300):
            raise _Refused(f"the merged face's area {a_new:.9g} is not the pieces' {a_old:.9g}")
    except BaseException:
        _drop_pcurves(touched, surf)
        raise
    return _Built(group, pieces, face, surf, touched)


def _apply(shape, faces, built: list[_Built]):
    """``shape`` with each built group's pieces replaced by its face; ``region_of``,
    ``members`` and each group's face index; None when a face got lost."""
    n = faces.Extent()
    rs = BRepTools_ReShape()
    for b in built:
        first, *rest = sorted(b.pieces, key=lambda p: p.index)
        rs.Replace(first.face, b.face)
        for p in rest:
            rs.Remove(p.face)
    out = rs.Apply(shape)
    after = _face_map(out)
    region_of = [-1] * n
    for b in built:
        k = after.FindIndex(b.face) - 1
        if k < 0:
            return None
        b.group.face = k
        for p in b.pieces:
            region_of[p.index] = k
    for i in range(n):
        if region_of[i] < 0:
            k = after.FindIndex(faces.FindKey(i + 1)) - 1
            if k < 0:
                return None
            region_of[i] = k
    members: list[list[int]] = [[] for _ in range(after.Extent())]
    for i, k in enumerate(region_of):
        members[k].append(i)
    if any(not m for m in members):
        return None
    return out, region_of, members


# ----------------------------------------------------------------------------- entry
def merge_bspline_strips(shape: TopoDS_Shape, tol: float | None = None,
                         input_valid: bool | Callable[[], bool] | None = None) -> StripMerge:
    """Merge the strips of B-spline faces that together form a closed tube into one
    periodic face each (see the module docstring).

    Parameters
    ----------
    shape : TopoDS_Shape
        The model.
    tol : float, optional
        Geometric tolerance of "the surfaces join exactly": pole rows along shared
        edges and the pointwise check.  Default: 1e-7 of the model's bounding-box
        diagonal.
    input_valid : bool or callable, optional
        Whether ``shape`` passes ``BRepCheck_Analyzer`` (checked here only when the
        result does not and this is not given).

    Returns
    -------
    StripMerge
        Also unpacks as ``(shape, region_of)``.  Groups that fail a check are left as
        they were (see ``groups[k].note``).
    """
    faces = _face_map(shape)
    n = faces.Extent()
    identity = StripMerge(shape, list(range(n)), [[i] for i in range(n)], [], tol or 0.0)
    cand: dict[int, list] = {}
    for i in range(n):
        f = faces.FindKey(i + 1)
        surf = BRep_Tool.Surface_s(TopoDS.Face_s(f))
        if isinstance(surf, Geom_RectangularTrimmedSurface):
            surf = surf.BasisSurface()
        if not isinstance(surf, Geom_BSplineSurface | Geom_BezierSurface):
            continue
        try:
            uses = _edge_uses(f)
        except _Refused:
            continue
        if not _has_seam(uses):
            cand[i] = uses
    if len(cand) < 2:
        return identity
    sides = _find_sides(faces, shape, cand)
    cycles = _cycles(sides, cand)
    if not cycles:
        return identity
    if tol is None:
        tol = REL_TOL * _diagonal(shape)
    identity.tolerance = tol

    groups: list[StripGroup] = []
    built: list[_Built] = []
    for pieces in cycles:
        try:
            b = _build(pieces, faces, tol)
        except (_Refused, Standard_Failure) as exc:
            groups.append(StripGroup([p.index for p in pieces], note=str(exc) or type(exc).__name__))
            continue
        b.group.merged = True
        groups.append(b.group)
        built.append(b)
    identity.groups = groups

    def refuse(b: _Built, note: str) -> None:
        b.group.merged, b.group.face, b.group.note = False, -1, note
        _drop_pcurves(b.touched, b.surf)

    if not built:
        return identity
    res = _apply(shape, faces, built)
    if res is not None and not _valid(res[0]):
        if input_valid is None:
            input_valid = _valid(shape)
        elif callable(input_valid):
            input_valid = bool(input_valid())
        if input_valid:
            res = None
    if res is None:
        # one group at a time: keep those that leave the shape valid
        kept: list[_Built] = []
        for b in built:
            trial = _apply(shape, faces, kept + [b])
            if trial is not None and _valid(trial[0]):
                kept.append(b)
            else:
                refuse(b, "merging this group made the shape invalid")
        if not kept:
            return identity
        res = _apply(shape, faces, kept)
        built = kept
    out, region_of, members = res
    return StripMerge(out, region_of, members, groups, tol)
