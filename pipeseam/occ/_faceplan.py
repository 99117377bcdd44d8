"""Per-face analysis for the seam write-back: loops, native seam, seam ends on the loops.

A seamed face is described by its two *loops* (the boundary chains a seam runs
between, each as oriented edges in the order of the face's own wire, so that both
are traversed with the face on their left) and, for a periodic face, the period
vector of its native seam. A *cut* is a curve from loop ``a`` to loop ``b`` in the
face's parameter plane: the solved seam, or the extra cut of ``split`` mode; the cuts'
pcurves are fitted in ``_cutfit``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.BRepTools import BRepTools_WireExplorer
from OCP.GCPnts import GCPnts_AbscissaPoint
from OCP.Geom import Geom_BSplineSurface, Geom_RectangularTrimmedSurface, Geom_Surface
from OCP.GeomAPI import GeomAPI_ProjectPointOnCurve
from OCP.gp import gp_Pnt
from OCP.TopAbs import TopAbs_FORWARD, TopAbs_REVERSED, TopAbs_WIRE
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS, TopoDS_Edge, TopoDS_Face

from pipeseam.errors import PipeseamError

from ._pcurve import edge_deviation, uv_of

__all__ = [
    "WriteBackError",
    "FaceInfo",
    "analyse_face",
    "snap_to_loop",
    "loop_point_at",
    "orient_and_snap",
    "seam_chains",
]


class WriteBackError(PipeseamError):
    """A seam could not be written back into a face (the face is kept unchanged)."""


@dataclass
class FaceInfo:
    """What the write-back needs to know about one face.

    Attributes
    ----------
    face : TopoDS_Face
        The face, FORWARD.
    surf, loc : Geom_Surface, TopLoc_Location
        Its surface and the surface's location (as stored in the face).
    gsurf : Geom_Surface
        The located surface (global coordinates), for projection.
    loops : list of list of TopoDS_Edge
        The two loops, oriented edges in wire order.
    seam : TopoDS_Edge or None
        The native seam edge (periodic faces).
    period : ndarray (2,)
        Shift of the native seam's second use relative to its first; zero if none.
    holes : list of list of TopoDS_Edge
        Further (inner) wires of a periodic face, carried over to the patch they lie in.
    """

    face: TopoDS_Face
    surf: Geom_Surface
    loc: TopLoc_Location
    gsurf: Geom_Surface
    loops: list[list[TopoDS_Edge]]
    seam: TopoDS_Edge | None
    period: np.ndarray = field(default_factory=lambda: np.zeros(2))
    holes: list[list[TopoDS_Edge]] = field(default_factory=list)
    seam_edges: list[TopoDS_Edge] = field(default_factory=list)

    @property
    def periodic(self) -> bool:
        """Whether the face closes on itself through a native seam."""
        return self.seam is not None

    def periods(self) -> tuple[float | None, float | None]:
        """Period of u and of v where the face closes, else ``None``."""
        return tuple(abs(float(x)) if abs(x) > 1e-9 else None for x in self.period)


def _wire_edges(wire, face: TopoDS_Face) -> list[TopoDS_Edge]:
    out = []
    exp = BRepTools_WireExplorer(TopoDS.Wire_s(wire), face)
    while exp.More():
        out.append(TopoDS.Edge_s(exp.Current()))
        exp.Next()
    return out


def analyse_face(face: TopoDS_Face) -> FaceInfo:
    """Find the two loops of a face and its native seam.

    Raises
    ------
    WriteBackError
        If the face is not an annulus (one wire with a native seam, or two wires).
    """
    face = TopoDS.Face_s(face.Oriented(TopAbs_FORWARD))
    loc = TopLoc_Location()
    surf = BRep_Tool.Surface_s(face, loc)
    gsurf = BRep_Tool.Surface_s(face)
    wires = []
    exp = TopExp_Explorer(face, TopAbs_WIRE)
    while exp.More():
        wires.append(_wire_edges(exp.Current(), face))
        exp.Next()

    def repeated(edges):
        return [
            i
            for i, e in enumerate(edges)
            if any(j != i and edges[j].IsSame(e) for j in range(len(edges)))
        ]

    with_seam = [w for w in wires if repeated(w)]
    if len(with_seam) == 1:
        edges = with_seam[0]
        holes = [w for w in wires if w is not edges]
        seam_pos = repeated(edges)
        if len(seam_pos) == 2:
            i, j = seam_pos
            seam = edges[i]
            chain = [TopoDS.Edge_s(seam)]
            loops = [edges[i + 1 : j], edges[j + 1 :] + edges[:i]]
            if not loops[0] or not loops[1]:
                raise WriteBackError("face has an empty loop")
        else:
            seam, chain, loops, split_holes = _seam_chain(edges, seam_pos)
            holes = split_holes + holes
        f, l_ = BRep_Tool.Range_s(seam)
        tm = 0.5 * (f + l_)
        c1 = BRep_Tool.CurveOnSurface_s(seam, face, f, l_)
        c2 = BRep_Tool.CurveOnSurface_s(TopoDS.Edge_s(seam.Reversed()), face, f, l_)
        period = uv_of(c1, tm) - uv_of(c2, tm)
        k = int(np.argmax(np.abs(period)))
        if not (surf.IsUPeriodic() if k == 0 else surf.IsVPeriodic()):
            surf, gsurf = _periodic(surf, k), _periodic(gsurf, k)
        per = surf.UPeriod() if k == 0 else surf.VPeriod()
        if abs(abs(period[k]) - per) > 1e-6 * max(1.0, per):
            raise WriteBackError("native seam's pcurves are not one period apart")
        period = np.zeros(2)
        period[k] = per
        info = FaceInfo(face, surf, loc, gsurf, loops, TopoDS.Edge_s(seam), period, holes)
        info.seam_edges = chain
        return info
    if len(wires) == 2 and not with_seam:
        return FaceInfo(face, surf, loc, gsurf, wires, None)
    raise WriteBackError(
        f"face has {len(wires)} wires and no single native seam; "
        "only periodic faces may have inner loops"
    )


def _seam_chain(edges: list[TopoDS_Edge], seam_pos: list[int]):
    """A native seam made of several edges (split by holes it runs through).

    Each seam edge is used twice (FORWARD and REVERSED). The wire's other edges form
    runs between seam uses: a closed run is an end loop, open runs are arcs of holes
    the seam passes through, chained into hole loops.

    Returns ``(seam, chain, loops, holes)``.
    """
    n = len(edges)
    rep = set(seam_pos)
    chain: list[TopoDS_Edge] = []
    for i in seam_pos:
        if not any(c.IsSame(edges[i]) for c in chain):
            uses = [edges[j].Orientation() for j in seam_pos if edges[j].IsSame(edges[i])]
            if sorted(int(o) for o in uses) != sorted([int(TopAbs_FORWARD), int(TopAbs_REVERSED)]):
                raise WriteBackError(
                    f"face has a wire with {len(seam_pos)} repeated edges; not a pipe annulus"
                )
            chain.append(TopoDS.Edge_s(edges[i]))
    start = next(k for k in range(n) if k in rep and (k + 1) % n not in rep)
    # runs of non-seam edges, each with the seam uses before and after it
    runs: list[tuple[list[TopoDS_Edge], int, int]] = []
    cur: list[TopoDS_Edge] = []
    before = start
    for s in range(1, n + 1):
        k = (start + s) % n
        if k in rep:
            if cur:
                runs.append((cur, before, k))
            cur, before = [], k
        else:
            cur.append(edges[k])
    if cur:
        runs.append((cur, before, start))

    def ends(run):
        return TopExp.FirstVertex_s(run[0], True), TopExp.LastVertex_s(run[-1], True)

    def closed(run):
        return ends(run)[0].IsSame(ends(run)[1])

    # an end loop lies between the two uses of one seam edge (up the seam, round, back);
    # a closed run between two different seam edges is a hole touching the seam at a vertex
    loops = [r for r, a, b in runs if closed(r) and edges[a].IsSame(edges[b])]
    touching = [r for r, a, b in runs if closed(r) and not edges[a].IsSame(edges[b])]
    arcs = [r for r, _, _ in runs if not closed(r)]
    if len(loops) != 2:
        raise WriteBackError(
            f"face has a wire with {len(seam_pos)} repeated edges; not a pipe annulus"
        )
    holes = list(touching)
    while arcs:
        hole = arcs.pop(0)
        while not ends(hole)[1].IsSame(ends(hole)[0]):
            nxt = next((a for a in arcs if ends(a)[0].IsSame(ends(hole)[1])), None)
            if nxt is None:
                raise WriteBackError("the native seam's hole arcs do not close")
            arcs.remove(nxt)
            hole = hole + nxt
        holes.append(hole)
    return chain[0], chain, loops, holes


def _periodic(surf: Geom_Surface, k: int) -> Geom_Surface:
    """A periodic copy of a surface that is closed but not periodic in direction ``k``.

    Only B-spline surfaces can be made periodic (same parametrisation in the range).
    """
    if isinstance(surf, Geom_RectangularTrimmedSurface):
        basis = surf.BasisSurface()
        if basis.IsUPeriodic() if k == 0 else basis.IsVPeriodic():
            return basis  # same parameters, no trimming
        surf = basis
    if not isinstance(surf, Geom_BSplineSurface):
        raise WriteBackError(
            f"{type(surf).__name__} is closed but not periodic; cannot cut across its seam"
        )
    copy = surf.Copy()
    try:
        copy.SetUPeriodic() if k == 0 else copy.SetVPeriodic()
    except Exception as exc:  # noqa: BLE001 - OCCT: not closed enough to be periodic
        raise WriteBackError(f"cannot make the closed surface periodic: {exc}") from exc
    return copy


def snap_to_loop(
    info: FaceInfo, point: np.ndarray, only: int | None = None
) -> tuple[int, int, float, float]:
    """Closest point of a loop (of loop ``only`` if given) to ``point``.

    Loops are numbered 0 and 1 (the two ends) and 2, 3, ... (the inner loops).

    Returns
    -------
    (loop, position, t, distance)
        Loop number, position of the edge in the loop, parameter on that edge, distance.
    """
    gp = gp_Pnt(*map(float, point))
    best = (-1, -1, 0.0, np.inf)
    for li, loop in enumerate(info.loops + info.holes):
        if only is not None and li != only:
            continue
        for pi, edge in enumerate(loop):
            f, l_ = BRep_Tool.Range_s(edge)
            adaptor = BRepAdaptor_Curve(edge)
            for t in (f, l_):
                d = adaptor.Value(t).Distance(gp)
                if d < best[3]:
                    best = (li, pi, t, d)
            eloc = TopLoc_Location()
            curve = BRep_Tool.Curve_s(edge, eloc, f, l_)
            if curve is None:
                continue
            local = gp.Transformed(eloc.Transformation().Inverted())
            proj = GeomAPI_ProjectPointOnCurve(local, curve, f, l_)
            if proj.NbPoints() > 0 and proj.LowerDistance() < best[3]:
                t = proj.LowerDistanceParameter()
                if not f <= t <= l_ and curve.IsPeriodic():
                    t = f + (t - f) % curve.Period()
                if f - 1e-9 <= t <= l_ + 1e-9:
                    best = (li, pi, min(max(t, f), l_), proj.LowerDistance())
    return best


def _length(edge: TopoDS_Edge, a: float, b: float) -> float:
    return GCPnts_AbscissaPoint.Length_s(BRepAdaptor_Curve(edge), a, b)


def loop_point_at(loop: list[TopoDS_Edge], pos: int, t: float, fraction: float):
    """Point ``fraction`` of the loop's length further along it from ``(pos, t)``.

    Returns
    -------
    (position, t)
        Position of the edge in the loop and parameter on that edge.
    """
    lengths, offsets = [], []
    for edge in loop:
        f, l_ = BRep_Tool.Range_s(edge)
        lengths.append(_length(edge, f, l_))
    total = sum(lengths)
    for i, edge in enumerate(loop):
        f, l_ = BRep_Tool.Range_s(edge)
        offsets.append(sum(lengths[:i]))
    f, l_ = BRep_Tool.Range_s(loop[pos])
    fwd = loop[pos].Orientation() == TopAbs_FORWARD
    s0 = offsets[pos] + (_length(loop[pos], f, t) if fwd else _length(loop[pos], t, l_))
    target = (s0 + fraction * total) % total
    for i, edge in enumerate(loop):
        if target <= offsets[i] + lengths[i] + 1e-12 or i == len(loop) - 1:
            d = min(max(target - offsets[i], 0.0), lengths[i])
            f, l_ = BRep_Tool.Range_s(edge)
            adaptor = BRepAdaptor_Curve(edge)
            if edge.Orientation() == TopAbs_FORWARD:
                return i, GCPnts_AbscissaPoint(adaptor, d, f).Parameter()
            return i, GCPnts_AbscissaPoint(adaptor, -d, l_).Parameter()
    raise WriteBackError("empty loop")  # pragma: no cover


def loop_uv(info: FaceInfo, edge: TopoDS_Edge, t: float, near: np.ndarray) -> np.ndarray:
    """UV of parameter ``t`` of a loop edge on the face, shifted by periods nearest ``near``."""
    f, l_ = BRep_Tool.Range_s(edge, info.face)
    uv = uv_of(BRep_Tool.CurveOnSurface_s(edge, info.face, f, l_), t)
    return uv + nearest_shift(info, near - uv)


def nearest_shift(info: FaceInfo, delta: np.ndarray) -> np.ndarray:
    """Whole-period shift closest to ``delta`` (zero for a non-periodic face)."""
    shift = np.zeros(2)
    for k, per in enumerate(info.periods()):
        if per:
            shift[k] = per * np.round(delta[k] / per)
    return shift


def first_last(edge: TopoDS_Edge):
    """First and last vertex of an edge in its own (FORWARD) sense."""
    e = TopoDS.Edge_s(edge.Oriented(TopAbs_FORWARD))
    return TopExp.FirstVertex_s(e), TopExp.LastVertex_s(e)


def is_reversed(edge: TopoDS_Edge) -> bool:
    """Whether an oriented edge is REVERSED."""
    return edge.Orientation() == TopAbs_REVERSED


def cut_deviation(edge: TopoDS_Edge, points: np.ndarray) -> float:
    """Largest distance of the polyline points to the seam edge."""
    return edge_deviation(edge, points)


def orient_and_snap(info: FaceInfo, poly: np.ndarray, tol: float):
    """Snap a polyline's ends to the loops: ``(poly, (loop, pos, t), (loop, pos, t))``.

    Oriented to start on loop 0 or end on loop 1 where it touches them.
    """
    poly = np.asarray(poly, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 3 or len(poly) < 2:
        raise WriteBackError("a seam polyline must be an (n >= 2, 3) array")
    s0, s1 = snap_to_loop(info, poly[0]), snap_to_loop(info, poly[-1])
    if s0[0] == s1[0]:
        raise WriteBackError("seam polyline starts and ends on the same loop")
    limit = max(20 * tol, 1e-6)
    if max(s0[3], s1[3]) > limit:
        raise WriteBackError(
            f"seam end is {max(s0[3], s1[3]):.3g} from the loop (limit {limit:.3g})"
        )
    if s1[0] == 0 or s0[0] == 1:
        poly, s0, s1 = poly[::-1], s1, s0
    return poly, s0[:3], s1[:3]


def seam_chains(ends: list[tuple]) -> list[list[tuple[int, bool]]]:
    """Group portions into seams from loop 0 to loop 1 through inner loops.

    Returns per seam ``[(portion, reversed), ...]``.
    """
    unused = set(range(len(ends)))
    chains = []
    for start in [i for i, (a, _) in enumerate(ends) if a[0] == 0]:
        chain, cur, rev = [], start, False
        unused.discard(start)
        while True:
            chain.append((cur, rev))
            a, b = ends[cur]
            end = a if rev else b
            if end[0] == 1:
                break
            if end[0] == 0:
                raise WriteBackError("a seam portion returns to the loop it started from")
            nxt = [(i, ends[i][1][0] == end[0]) for i in sorted(unused)]
            nxt = [(i, r) for i, r in nxt if r or ends[i][0][0] == end[0]]
            if not nxt:
                raise WriteBackError("a seam portion ends on an inner loop that nothing leaves")
            cur, rev = nxt[0]
            unused.discard(cur)
        chains.append(chain)
    if unused:
        raise WriteBackError("seam portions that do not connect the two end loops")
    return chains
