"""Foreign-style variants of the fixtures: pipe faces as STEP files from other CAD systems
write them.

SolidWorks, CATIA, Inventor and others write a full cylinder, cone, torus or swept pipe
face as two (or more) faces split along axial lines, and put the native seam of a
periodic face wherever their own parametrisation starts.  Every fixture here is made by
OCCT (one periodic face per pipe, the native seam at a fixed place); this module turns
them into such models:

* :func:`split_closed` -- every closed (periodic) face cut in ``n`` pieces along iso
  lines of its periodic parameter, the first cut on its native seam
  (``ShapeUpgrade_ShapeDivideClosed``).  B-spline faces become ``n`` faces on ``n``
  separate B-spline surfaces (as in a STEP file; ``ShapeUpgrade_UnifySameDomain`` does
  not join those again), analytic faces ``n`` faces on the same cylinder, cone, torus
  or sphere (it does).
* :func:`rotate_seams` -- the native seam of every closed face moved to a random angle
  (seeded): the face is cut along the new seam line (``ShapeUpgrade_SplitSurface`` +
  ``ShapeFix_ComposeShell``, which also cuts the loop edges in the neighbours) and the
  two pieces are joined again across the old seam into one face, the new cut becoming
  its seam edge, on a copy of the surface whose parametrisation starts at the new seam
  (cylinder, cone, sphere, torus closed in u: ``gp_Ax3`` rotated about the axis;
  B-splines: a knot inserted at the new seam and made the origin; a torus elbow, closed
  in v: the face's v range moved).  Faces with holes, holes on the old or the new seam
  line, work the same way.  Last, ``ShapeUpgrade_UnifySameDomain`` (edges only) joins
  the loop edges the old seams' vertices no longer need; that changes the face order
  (``ForeignShape.source`` maps it).
* :func:`foreign_style` -- either of them, or both (seams rotated, then the faces split
  along the rotated seam and opposite it).
* :func:`foreign_fixture` / :data:`FOREIGN_FIXTURES` -- the variants of every fixture of
  :data:`cad_fixtures.FIXTURES` and :data:`cad_fixtures.EXTRA_FIXTURES` as
  :class:`~cad_fixtures.pipes.Fixture` objects with the source fixture's axis paths and
  the face bookkeeping in ``meta["foreign"]`` (which input face each face comes from,
  the seam shifts applied).

Every result is checked: valid (``BRepCheck_Analyzer``) and of the same area as its
source (relative 1e-6).  The input shape is never modified.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

__all__ = [
    "FOREIGN_FIXTURES",
    "FOREIGN_MODES",
    "ForeignError",
    "ForeignShape",
    "closed_direction",
    "cut_positions",
    "foreign_fixture",
    "foreign_shape",
    "foreign_style",
    "foreign_variants",
    "rotate_seams",
    "seam_edges",
    "split_closed",
]

#: The variants: faces split in halves, seams rotated, seams rotated and then split.
FOREIGN_MODES = ("split", "rotated", "both")

#: Seam shifts are drawn from this range of fractions of the period, so every seam moves
#: by at least 15 % of the way round (54 degrees on a circle).
SHIFT_RANGE = (0.15, 0.85)


class ForeignError(RuntimeError):
    """A variant could not be built (invalid result, area changed, unsupported face)."""


@dataclass
class ForeignShape:
    """A foreign-style shape with its bookkeeping.

    Attributes
    ----------
    shape : TopoDS_Shape
        The result.
    source : list[int]
        For every face of ``shape`` (``TopExp.MapShapes`` order), the index of the
        input face it comes from.
    shifts : dict[int, float]
        Faces of ``shape`` whose seam was moved -> the shift as a fraction of the
        period (in the face's periodic parameter, see :func:`closed_direction`).
    pieces : dict[int, int]
        Input face index -> number of faces it became.
    """

    shape: object
    source: list[int]
    shifts: dict[int, float] = field(default_factory=dict)
    pieces: dict[int, int] = field(default_factory=dict)


# ----------------------------------------------------------------------------- helpers
def _occ():
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.BRepCheck import BRepCheck_Analyzer

    return BRep_Builder, BRep_Tool, BRepCheck_Analyzer


def _faces(shape) -> list:
    from pipeseam.occ import faces_of

    return faces_of(shape)


def _copy(shape):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy

    return BRepBuilderAPI_Copy(shape, True, False).Shape()


def _valid(shape) -> bool:
    return bool(_occ()[2](shape).IsValid())


def _check(src, out, what: str) -> None:
    from pipeseam.occ.pipeline import _same_area

    if not _valid(out):
        raise ForeignError(f"{what}: the result is not valid (BRepCheck_Analyzer)")
    ok, a0, a1 = _same_area(src, out, 1e-6)
    if not ok:
        raise ForeignError(f"{what}: the area changed from {a0:.9g} to {a1:.9g}")


def _index_of(faces: list, face) -> int:
    for k, f in enumerate(faces):
        if f.IsSame(face):
            return k
    raise ForeignError("a face of the result was not found in the shape")


def closed_direction(face) -> int | None:
    """0 (u) or 1 (v): the parameter in which ``face`` is closed, i.e. has a native seam
    (an edge used twice, with two pcurves a period apart); None if it has none.

    Raises
    ------
    ForeignError
        The face is closed in both directions (a full torus): not supported.
    """
    from OCP.BRepAdaptor import BRepAdaptor_Curve2d

    _, BRep_Tool, _ = _occ()
    dirs = set()
    for e in seam_edges(face):
        fwd = BRepAdaptor_Curve2d(_edge(e, _fwd()), face)
        rev = BRepAdaptor_Curve2d(_edge(e, _rev()), face)
        t = 0.5 * (fwd.FirstParameter() + fwd.LastParameter())
        a, b = fwd.Value(t), rev.Value(t)
        dirs.add(0 if abs(a.X() - b.X()) > abs(a.Y() - b.Y()) else 1)
    if len(dirs) > 1:
        raise ForeignError("face closed in both u and v (a full torus): not supported")
    return dirs.pop() if dirs else None


def _edge(e, orientation):
    from OCP.TopoDS import TopoDS

    return TopoDS.Edge_s(e.Oriented(orientation))


def _fwd():
    from OCP.TopAbs import TopAbs_FORWARD

    return TopAbs_FORWARD


def _rev():
    from OCP.TopAbs import TopAbs_REVERSED

    return TopAbs_REVERSED


def _real_edges(face) -> list:
    """The edges of ``face`` as met in its wires (a seam twice), degenerated ones left out."""
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    _, BRep_Tool, _ = _occ()
    out = []
    ex = TopExp_Explorer(face, TopAbs_EDGE)
    while ex.More():
        e = TopoDS.Edge_s(ex.Current())
        ex.Next()
        if not BRep_Tool.Degenerated_s(e):
            out.append(e)
    return out


def seam_edges(face) -> list:
    """The edges used twice (FORWARD and REVERSED) in the wires of ``face``: its native
    seam, one edge per portion when a hole cuts the seam line; without duplicates.  (An
    edge with two pcurves on a surface shared by two faces is not a seam of either.)"""
    edges: list = []
    uses: list[set] = []
    for e in _real_edges(face):
        k = next((k for k, o in enumerate(edges) if o.IsSame(e)), None)
        if k is None:
            edges.append(e)
            uses.append(set())
            k = len(edges) - 1
        uses[k].add(e.Orientation())
    return [e for e, o in zip(edges, uses, strict=True) if {_fwd(), _rev()} <= o]


def _diagonal(shape) -> float:
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box)
    x0, y0, z0, x1, y1, z1 = box.Get()
    return max(1e-3, math.dist((x0, y0, z0), (x1, y1, z1)))


def _period_range(face, direction: int) -> tuple[float, float]:
    from OCP.BRepTools import BRepTools

    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    return (u0, u1) if direction == 0 else (v0, v1)


# ----------------------------------------------------------------------------- split
def _split_closed(shape, n: int = 2) -> ForeignShape:
    from OCP.BRepLib import BRepLib
    from OCP.ShapeUpgrade import ShapeUpgrade_ShapeDivideClosed

    if n < 2:
        raise ValueError(f"n must be at least 2, got {n}")
    src = _copy(shape)
    div = ShapeUpgrade_ShapeDivideClosed(src)
    div.SetNbSplitPoints(n - 1)
    div.Perform()
    out = div.Result()
    # an edge shared by two split faces is cut by the first and reused by the second,
    # whose pcurve then has an outdated range: recompute SameParameter / SameRange
    BRepLib.SameParameter_s(out, 1e-7, True)
    ctx = div.GetContext()
    in_faces, out_faces = _faces(src), _faces(out)
    source = [-1] * len(out_faces)
    pieces = {}
    for i, f in enumerate(in_faces):
        new = _faces(ctx.Apply(f)) if ctx.IsRecorded(f) else [f]
        pieces[i] = len(new)
        for g in new:
            source[_index_of(out_faces, g)] = i
    if -1 in source:
        raise ForeignError("split: a face of the result has no source face")
    for i, f in enumerate(in_faces):
        if closed_direction(f) is not None and pieces[i] != n:
            raise ForeignError(f"split: closed face {i} became {pieces[i]} faces, not {n}")
    _check(shape, out, "split")
    return ForeignShape(out, source, {}, pieces)


def split_closed(shape, n: int = 2):
    """Every closed (periodic) face of ``shape`` split in ``n`` pieces along iso lines of
    its periodic parameter, evenly from its native seam (``ShapeUpgrade_ShapeDivideClosed``
    with ``n - 1`` split points); other faces unchanged.

    Returns the new shape (valid, same area; the input is not modified).  Raises
    :class:`ForeignError` when the result is not.
    """
    return _split_closed(shape, n).shape


# ----------------------------------------------------------------------------- rotate
_SEG_TOL = 1e-9


def _split_face_at(face, direction: int, value: float, ctx):
    """Cut ``face`` along the iso line ``direction = value`` (ShapeFix_ComposeShell on a
    surface grid split at ``value``); the edges it cuts are recorded in ``ctx`` (so the
    neighbours get the pieces).  Returns the result (a shell or compound of faces)."""
    from OCP.ShapeAnalysis import ShapeAnalysis
    from OCP.ShapeFix import ShapeFix_ComposeShell
    from OCP.ShapeUpgrade import ShapeUpgrade_SplitSurface
    from OCP.TColStd import TColStd_HSequenceOfReal
    from OCP.TopLoc import TopLoc_Location

    _, BRep_Tool, _ = _occ()
    loc = TopLoc_Location()
    surf = BRep_Tool.Surface_s(face, loc)
    uf, ul, vf, vl = ShapeAnalysis.GetFaceUVBounds_s(face)
    split = ShapeUpgrade_SplitSurface()
    split.Init(surf, uf, ul, vf, vl)
    seq = TColStd_HSequenceOfReal()
    seq.Append(float(value))
    (split.SetUSplitValues if direction == 0 else split.SetVSplitValues)(seq)
    split.Perform(True)
    comp = ShapeFix_ComposeShell()
    comp.Init(split.ResSurfaces(), loc, face, 1e-7)
    comp.SetContext(ctx)
    comp.Perform()
    res = comp.Result()
    ctx.Replace(face, res)
    return res


def _max_dist(s_new, s_old, shift: float, direction: int, p0: float, period: float,
              q_range: tuple[float, float]) -> float:
    """Largest distance between ``s_new(p - shift)`` and ``s_old(p)`` over a grid of the
    face's parameter box (``p`` in the periodic direction, ``q`` the other)."""
    d = 0.0
    for p in np.linspace(p0, p0 + period, 7):
        for q in np.linspace(*q_range, 5):
            a = s_old.Value(p, q) if direction == 0 else s_old.Value(q, p)
            b = s_new.Value(p - shift, q) if direction == 0 else s_new.Value(q, p - shift)
            d = max(d, a.Distance(b))
    return d


def _rebased_surface(surf, direction: int, start: float, p_lo: float, period: float,
                     q_range: tuple[float, float], tol: float):
    """A copy of ``surf`` whose periodic parametrisation starts at ``start`` where that is
    possible, and the parameter shift ``s`` with ``new(p - s) == old(p)``.

    A trimmed surface is replaced by its basis surface first.  Elementary surfaces
    (cylinder, cone, sphere, torus) closed in u: ``gp_Ax3`` rotated
    about the axis (``s = start``, the face's range becomes ``[0, period]``).  B-spline
    surfaces: made periodic if closed only, a knot inserted at ``start`` and made the
    origin (``s = 0``, the range ``[start, start + period]``).  Others (a torus closed in
    v, surfaces of revolution): a plain copy (``s = 0``).  ``p_lo``: the start of the
    face's periodic range, ``q_range`` its other range (where the copy is compared).
    """
    from OCP.Geom import Geom_BSplineSurface, Geom_ElementarySurface, Geom_RectangularTrimmedSurface
    from OCP.gp import gp_Ax1

    basis = surf
    while isinstance(basis, Geom_RectangularTrimmedSurface):  # sweeps trim their surfaces
        basis = basis.BasisSurface()
    new = basis.Copy()
    if isinstance(new, Geom_ElementarySurface) and direction == 0:
        for sign in (1.0, -1.0):
            cand = basis.Copy()
            ax = cand.Position()
            ax.Rotate(gp_Ax1(ax.Location(), ax.Direction()), sign * start)
            cand.SetPosition(ax)
            if _max_dist(cand, surf, start, 0, p_lo, period, q_range) <= tol:
                return cand, start
        return new, 0.0
    if isinstance(new, Geom_BSplineSurface):
        periodic = new.IsUPeriodic() if direction == 0 else new.IsVPeriodic()
        try:
            if not periodic:
                (new.SetUPeriodic if direction == 0 else new.SetVPeriodic)()
            if direction == 0:
                new.InsertUKnot(start, 1, _SEG_TOL, True)
                knots = [new.UKnot(k) for k in range(1, new.NbUKnots() + 1)]
            else:
                new.InsertVKnot(start, 1, _SEG_TOL, True)
                knots = [new.VKnot(k) for k in range(1, new.NbVKnots() + 1)]
            k = 1 + int(np.argmin(np.abs(np.asarray(knots) - start)))
            (new.SetUOrigin if direction == 0 else new.SetVOrigin)(k)
        except Exception as exc:  # noqa: BLE001 - OCCT raises Standard_Failure subclasses
            raise ForeignError(f"B-spline surface: cannot move its origin ({exc})") from exc
        if _max_dist(new, surf, 0.0, direction, p_lo, period, q_range) > tol:
            raise ForeignError("B-spline surface: the re-based copy is not the same surface")
        return new, 0.0
    return new, 0.0


def _edge_uses(face) -> list:
    """``(oriented edge, pcurve, first, last)`` for every edge use in the wires of a
    FORWARD-oriented copy of ``face``."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve2d
    from OCP.TopoDS import TopoDS_Iterator

    _, BRep_Tool, _ = _occ()
    out = []
    from OCP.TopoDS import TopoDS

    f = TopoDS.Face_s(face.Oriented(_fwd()))
    wires = TopoDS_Iterator(f)
    while wires.More():
        it = TopoDS_Iterator(wires.Value())
        while it.More():
            e = TopoDS.Edge_s(it.Value())
            c2 = BRepAdaptor_Curve2d(e, f)
            curve = BRep_Tool.CurveOnSurface_s(e, f, 0.0, 0.0)
            out.append((e, curve, c2.FirstParameter(), c2.LastParameter()))
            it.Next()
        wires.Next()
    return out


def _chain(uses: list, tol: float) -> list[list]:
    """Order edge uses (``(edge, curve, first, last)`` with the final pcurves) into closed
    wires, as the B-spline strip merge does (``pipeseam.occ.bspline_merge._chain``: each
    use followed by one starting at its end vertex, the nearest in UV); ``tol``: the
    largest UV gap."""
    from pipeseam.occ.bspline_merge import _chain as chain
    from pipeseam.occ.bspline_merge import _Refused

    try:
        return chain(uses, tol)
    except _Refused as exc:
        raise ForeignError(f"rotate: {exc}") from exc


def _rotate_face(shape, index: int, fraction: float) -> tuple[object, float]:
    """``shape`` with the native seam of its face ``index`` moved by ``fraction`` of the
    period; the face keeps its position in the face list.  Returns the new shape and the
    shift actually applied (fraction of the period)."""
    from OCP.BRepLib import BRepLib
    from OCP.gp import gp_Vec2d
    from OCP.ShapeBuild import ShapeBuild_ReShape
    from OCP.TopLoc import TopLoc_Location

    BRep_Builder, BRep_Tool, _ = _occ()
    face = _faces(shape)[index]
    direction = closed_direction(face)
    if direction is None:
        return shape, 0.0
    p0, p1 = _period_range(face, direction)
    period = p1 - p0
    q = p0 + fraction * period
    other = _period_range(face, 1 - direction)

    ctx = ShapeBuild_ReShape()
    res = _split_face_at(face, direction, q, ctx)
    split_shape = ctx.Apply(shape)
    BRepLib.SameParameter_s(split_shape, 1e-7, True)  # the cut edges' pcurve ranges
    all_faces = _faces(split_shape)
    cut = _faces(ctx.Apply(res))
    pieces = [g for g in all_faces if any(g.IsSame(f) for f in cut)]  # as in the shape
    if len(pieces) != 2:
        raise ForeignError(f"rotate: face {index} was cut in {len(pieces)} pieces, not 2")
    ptol = 1e-6 * period

    def near(x, y):  # x == y modulo the period
        return abs((x - y + 0.5 * period) % period - 0.5 * period) <= ptol

    # a: the piece before the new seam line (p in [p0, q]), b: after it ([q, p0 + T]);
    # ComposeShell may give either piece a period away: each is moved so that b starts
    # at q and a ends at q + T (the merged face covers [q, q + T])
    ranges = [_period_range(f, direction) for f in pieces]
    ia = [k for k in (0, 1) if near(ranges[k][1], q) and near(ranges[k][0], p0)]
    if len(ia) != 1 or not near(ranges[1 - ia[0]][0], q):
        raise ForeignError(f"rotate: face {index}: unexpected pieces {ranges}")
    a, b = pieces[ia[0]], pieces[1 - ia[0]]
    move_a = period * round((q + period - ranges[ia[0]][1]) / period)
    move_b = period * round((q - ranges[1 - ia[0]][0]) / period)

    loc = TopLoc_Location()
    surf = BRep_Tool.Surface_s(face, loc)
    new_surf, s = _rebased_surface(surf, direction, q, p0, period, other,
                                   1e-7 * _diagonal(face))

    uses_a, uses_b = _edge_uses(a), _edge_uses(b)
    shared = [e for e, *_ in uses_a if any(e.IsSame(o) for o, *_ in uses_b)]

    def coord(curve, first, last):
        p = curve.Value(0.5 * (first + last))
        return p.X() if direction == 0 else p.Y()

    def shifted(curve, by):
        vec = gp_Vec2d(by, 0.0) if direction == 0 else gp_Vec2d(0.0, by)
        return curve.Translated(vec)

    final = []  # (oriented edge, pcurve on new_surf, first, last)
    seams: list[dict] = []  # the new seam's edges: {"edge", FORWARD: pcurve, REVERSED: ..}
    for piece_uses, extra in ((uses_a, move_a - s), (uses_b, move_b - s)):
        for e, c, f, l in piece_uses:
            is_shared = any(e.IsSame(o) for o in shared)
            x = coord(c, f, l)
            if is_shared and near(x, p0):
                continue  # the old seam: the two pieces are joined across it
            if is_shared and not near(x, q):
                raise ForeignError(f"rotate: face {index}: an edge shared by the pieces "
                                   f"lies neither on the old nor on the new seam")
            nc = shifted(c, extra)
            final.append((e, nc, f, l))
            if is_shared:
                d = next((d for d in seams if d["edge"].IsSame(e)), None)
                if d is None:
                    d = {"edge": e}
                    seams.append(d)
                d[e.Orientation()] = nc

    builder = BRep_Builder()
    for e, nc, _f, _l in final:
        if any(d["edge"].IsSame(e) for d in seams):
            continue
        builder.UpdateEdge(e, nc, new_surf, loc, BRep_Tool.Tolerance_s(e))
    for d in seams:
        e = d["edge"]
        if _fwd() not in d or _rev() not in d:
            raise ForeignError(f"rotate: face {index}: a new seam edge is used once")
        builder.UpdateEdge(_edge(e, _fwd()), d[_fwd()], d[_rev()], new_surf, loc,
                           BRep_Tool.Tolerance_s(e))

    from pipeseam.occ.bspline_merge import face_of_wires

    merged = face_of_wires(builder, new_surf, loc, BRep_Tool.Tolerance_s(face),
                           _chain(final, 1e3 * ptol))
    merged.Orientation(a.Orientation())
    if not _valid(merged):
        raise ForeignError(f"rotate: face {index}: the re-joined face is not valid")

    ctx2 = ShapeBuild_ReShape()
    ctx2.Replace(a, merged)
    ctx2.Remove(b)
    out = ctx2.Apply(split_shape)
    if len(_faces(out)) != len(_faces(shape)):
        raise ForeignError(f"rotate: face {index}: the face count changed")
    if not _faces(out)[index].IsSame(merged):
        raise ForeignError(f"rotate: face {index}: the re-joined face moved in the face list")
    return out, fraction


def _merge_loop_edges(shape) -> tuple[object, list[int]] | None:
    """Join edges cut only by an old seam's vertex (``ShapeUpgrade_UnifySameDomain``
    with the faces left alone).  Returns the shape and, for each of its faces, the index
    of the face of ``shape`` it comes from (the face order changes); None when that
    fails."""
    from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain

    usd = ShapeUpgrade_UnifySameDomain(shape, True, False, False)
    usd.Build()
    out = usd.Shape()
    before, after = _faces(shape), _faces(out)
    if len(before) != len(after) or not _valid(out):
        return None
    hist = usd.History()
    source = [-1] * len(after)
    for i, f in enumerate(before):
        if hist.IsRemoved(f):
            return None
        images = list(hist.Modified(f)) or [f]
        if len(images) != 1:
            return None
        j = _index_of(after, images[0])
        source[j] = i
    if -1 in source:
        return None
    return out, source


def _rotate_seams(shape, seed: int = 0, shifts: dict | None = None) -> ForeignShape:
    rng = np.random.default_rng(seed)
    given = dict(shifts or {})
    for i, x in given.items():
        if min(x % 1.0, 1.0 - x % 1.0) < 0.01:
            raise ForeignError(f"rotate: face {i}: a shift within 1 % of the period of the "
                               "native seam is not supported (the cut would be a sliver)")
    out = _copy(shape)
    n = len(_faces(out))
    shifts = {}
    for i in range(n):
        frac = float(rng.uniform(*SHIFT_RANGE))
        frac = float(given.get(i, frac)) % 1.0
        if closed_direction(_faces(out)[i]) is None:
            continue
        out, shifts[i] = _rotate_face(out, i, frac)
    source = list(range(n))
    merged = _merge_loop_edges(out)
    if merged is not None:
        out, source = merged
        shifts = {j: shifts[i] for j, i in enumerate(source) if i in shifts}
    _check(shape, out, "rotate")
    return ForeignShape(out, source, shifts, {i: 1 for i in range(n)})


def rotate_seams(shape, seed: int = 0, shifts: dict[int, float] | None = None):
    """The native seam of every closed (periodic) face of ``shape`` moved to a random
    place (``numpy.random.default_rng(seed)``, a shift of 15-85 % of the period;
    ``shifts``: ``{face index: fraction of the period}`` instead, for chosen faces).

    Each closed face is cut along the iso line of the new seam and the two pieces are
    joined again across the old seam into one face on a re-based copy of its surface
    (see :func:`_rebased_surface`); then edges left cut by the old seams' vertices are
    joined.  The faces keep their order.  Returns the new shape (valid, same area; the
    input is not modified); raises :class:`ForeignError` when that fails.
    """
    return _rotate_seams(shape, seed, shifts).shape


# ----------------------------------------------------------------------------- both
def foreign_shape(shape, seed: int = 0, mode: str = "split", n: int = 2) -> ForeignShape:
    """:func:`foreign_style` with the bookkeeping (:class:`ForeignShape`)."""
    if mode == "split":
        return _split_closed(shape, n)
    if mode == "rotated":
        return _rotate_seams(shape, seed)
    if mode == "both":
        rot = _rotate_seams(shape, seed)
        spl = _split_closed(rot.shape, n)
        # the split halves are cut opposite the rotated seam (between its pcurves): the
        # shifts stay those of the rotated faces
        shifts = {j: rot.shifts[i] for j, i in enumerate(spl.source) if i in rot.shifts}
        source = [rot.source[i] for i in spl.source]  # -> the input's faces
        pieces = {rot.source[i]: k for i, k in spl.pieces.items()}
        _check(shape, spl.shape, "both")
        return ForeignShape(spl.shape, source, shifts, pieces)
    raise ValueError(f"mode must be one of {', '.join(FOREIGN_MODES)}, got {mode!r}")


def foreign_style(shape, seed: int = 0, mode: str = "split"):
    """A foreign-style copy of ``shape``.

    ``mode``: ``"split"`` -- :func:`split_closed` (halves); ``"rotated"`` --
    :func:`rotate_seams`; ``"both"`` -- seams rotated, then every closed face split in
    halves (along the rotated seam and opposite it).
    """
    return foreign_shape(shape, seed, mode).shape


# ----------------------------------------------------------------------------- fixtures
def _registry(groups: bool = True) -> dict[str, Callable]:
    from .pipes import EXTRA_FIXTURES, FIXTURES, GROUP_FIXTURES

    return {**FIXTURES, **EXTRA_FIXTURES, **(GROUP_FIXTURES if groups else {})}


def foreign_fixture(name: str, mode: str = "split", seed: int = 0, n: int = 2,
                    base=None):
    """The foreign-style variant of fixture ``name`` (of ``FIXTURES``, ``EXTRA_FIXTURES``
    or ``GROUP_FIXTURES``) as a :class:`~cad_fixtures.pipes.Fixture`.

    Same axis paths, radius and planar-face count as the source; ``expected_pipes``
    counts every piece of a source pipe face (a source face is taken as a pipe face when
    it is closed, which holds for every registered fixture: see ``meta["foreign"]``);
    ``meta["foreign"]`` holds ``mode``, ``seed``, ``source`` (face -> source face),
    ``shifts`` (face -> seam shift, fraction of the period), ``pieces`` (source face ->
    number of faces) and ``closed`` (the source faces that are closed).
    ``base``: the source fixture when already built.
    """
    fx = base if base is not None else _registry()[name]()
    res = foreign_shape(fx.shape, seed, mode, n)
    closed = [i for i, f in enumerate(_faces(fx.shape)) if closed_direction(f) is not None]
    extra = sum(res.pieces[i] - 1 for i in closed)
    meta = dict(fx.meta)
    meta["foreign"] = {"mode": mode, "seed": seed, "n": n, "source": list(res.source),
                       "shifts": dict(res.shifts), "pieces": dict(res.pieces),
                       "closed": closed, "base": name}
    return replace(fx, name=f"{name}@{mode}", shape=res.shape,
                   notes=f"{fx.notes} [foreign style: {mode}, seed {seed}]",
                   expected_pipes=fx.expected_pipes + extra, meta=meta)


def foreign_variants(name: str, modes=("split", "rotated"), seed: int = 0) -> dict:
    """``{mode: Fixture}``: the variants of fixture ``name`` (the source built once)."""
    base = _registry()[name]()
    return {m: foreign_fixture(name, m, seed, base=base) for m in modes}


def _make(name: str, mode: str) -> Callable:
    def build():
        return foreign_fixture(name, mode)

    build.__name__ = f"{name}@{mode}"
    return build


#: ``"<fixture>@<mode>"`` -> generator of the variant, for every fixture of ``FIXTURES``
#: and ``EXTRA_FIXTURES`` and every mode of :data:`FOREIGN_MODES` (seed 0).
FOREIGN_FIXTURES: dict[str, Callable] = {
    f"{name}@{mode}": _make(name, mode) for name in _registry(groups=False)
    for mode in FOREIGN_MODES
}


def cut_positions(original_face, face, direction: int | None = None) -> list[float]:
    """Where the axial lines of ``face`` lie -- its native seam and the lines it was cut
    along -- as fractions of the period from the native seam of ``original_face`` (the
    face it comes from), each in ``[0, 1)``, sorted, without duplicates.

    An edge of ``face`` is such a line when, located on the original face's surface
    (``ShapeAnalysis_Surface.ValueOfUV``), its periodic parameter is constant.  A face
    of :func:`rotate_seams` gives ``[shift]``, a half of :func:`split_closed`
    ``[0, 0.5]``, a half of ``foreign_style(mode="both")`` ``[shift, shift + 0.5]``.
    """
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.ShapeAnalysis import ShapeAnalysis_Surface

    _, BRep_Tool, _ = _occ()
    direction = closed_direction(original_face) if direction is None else direction
    if direction is None:
        raise ForeignError("the original face has no native seam")
    p0, p1 = _period_range(original_face, direction)
    period = p1 - p0
    sas = ShapeAnalysis_Surface(BRep_Tool.Surface_s(original_face))
    inv = original_face.Location().Transformation().Inverted()

    def params(edge, k=7):
        c = BRepAdaptor_Curve(edge)
        out = []
        for t in np.linspace(c.FirstParameter(), c.LastParameter(), k):
            uv = sas.ValueOfUV(c.Value(float(t)).Transformed(inv), 1e-7)
            out.append((uv.X(), uv.Y()))
        return np.array(out)

    (native,) = {round(float(params(e, 3)[1, direction]), 9)
                 for e in seam_edges(original_face)[:1]}
    found: list[float] = []
    for e in _real_edges(face):
        uv = params(e)
        p = (uv[:, direction] - native) / period
        p = (p - p[0] + 0.5) % 1.0 - 0.5 + p[0]  # unwrapped about the first sample
        if np.ptp(p) > 1e-6 or np.ptp(uv[:, 1 - direction]) <= 1e-9:
            continue  # not an axial line (a loop, a hole's boundary)
        x = float(np.median(p) % 1.0)
        x = 0.0 if x > 1.0 - 1e-9 else x
        if not any(min(abs(x - y), 1.0 - abs(x - y)) <= 1e-6 for y in found):
            found.append(x)
    return sorted(found)
