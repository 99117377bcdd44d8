"""Building the new faces of a seamed face: its patches (split) or seam face (seam).

Each new face is a copy of the face's surface bounded by one wire chained in the
parameter plane from the cuts (solved seams, extra cuts) and the pieces of the loops,
every element shifted by whole periods so that the chain is continuous; inner loops
are carried into the patch that contains them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.TopAbs import TopAbs_FORWARD, TopAbs_VERTEX
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Edge, TopoDS_Face, TopoDS_Wire

from ._faceplan import FaceInfo, WriteBackError, nearest_shift
from ._pcurve import edge_from_pcurve, settle_tolerance, translated, uv_of
from ._topology import Registry, add_piece_pcurves, oriented_pieces

__all__ = ["Cut", "Plan", "build_face"]


@dataclass
class Cut:
    """A curve from loop ``a`` to loop ``b`` of a face: a solved seam or an extra cut."""

    curve: object  # Geom2d curve, native parameters of the face, loop a -> loop b
    length: float
    keys: tuple  # point keys at loop a and loop b
    solved: bool
    points: np.ndarray | None = None
    edge: TopoDS_Edge | None = None
    vertices: tuple = ()
    loops: tuple = (0, 1)  # the loops it starts and ends on (2, 3, ...: inner loops)
    parts: list = field(default_factory=list)  # a seam through holes: its portions
    holes: list = field(default_factory=list)  # the inner loop between parts k and k + 1

    def pieces(self) -> list:
        """The cuts with an edge: the portions of a seam through holes, else itself."""
        return self.parts or [self]


@dataclass
class Plan:
    """What will be written into one face."""

    index: int
    info: FaceInfo
    polylines: list[np.ndarray]
    ends: list[tuple] = field(default_factory=list)  # per polyline: 2 x (loop, pos, t)
    chains: list = field(default_factory=list)  # per seam: [(polyline, reversed), ...]
    cuts: list[Cut] = field(default_factory=list)
    orientation: object = TopAbs_FORWARD


def _expanded_loop(loop, reg, pieces):
    out = []
    for e in loop:
        out.extend(oriented_pieces(pieces[reg.edges.FindIndex(e)], e))
    return out


def _segment(expanded: list[TopoDS_Edge], start, end) -> list[TopoDS_Edge]:
    n = len(expanded)
    i0 = next(
        (i for i, e in enumerate(expanded) if TopExp.FirstVertex_s(e, True).IsSame(start)), None
    )
    if i0 is None:
        raise WriteBackError("cut end vertex not found on its loop")
    out = []
    for k in range(n):
        e = expanded[(i0 + k) % n]
        out.append(e)
        if TopExp.LastVertex_s(e, True).IsSame(end):
            return out
    raise WriteBackError("loop does not reach the next cut")


def _loop_position(expanded: list[TopoDS_Edge], vertex) -> int:
    for i, e in enumerate(expanded):
        if TopExp.FirstVertex_s(e, True).IsSame(vertex):
            return i
    raise WriteBackError("cut end vertex not found on its loop")


def _cut_elements(cut: Cut, rev: bool, exp_holes) -> list[tuple]:
    """Wire elements of a cut, in order; a seam through holes goes round part of each."""
    if not cut.parts:
        return [(cut, rev)]
    parts = cut.parts
    if not rev:
        out = [(parts[0], False)]
        for k, h in enumerate(cut.holes):
            seg = _segment(exp_holes[h], parts[k].vertices[1], parts[k + 1].vertices[0])
            out += [(e, False) for e in seg] + [(parts[k + 1], False)]
        return out
    out = [(parts[-1], True)]
    for k in reversed(range(len(cut.holes))):
        seg = _segment(exp_holes[cut.holes[k]], parts[k + 1].vertices[0], parts[k].vertices[1])
        out += [(e, False) for e in seg] + [(parts[k], True)]
    return out


def _gap3d(info: FaceInfo, a: np.ndarray, b: np.ndarray) -> float:
    """3-D distance between two points of the face's parameter plane."""
    pa = info.surf.Value(float(a[0]), float(a[1]))
    return float(pa.Distance(info.surf.Value(float(b[0]), float(b[1]))))


def _vertex_tolerance(info: FaceInfo) -> float:
    """The largest vertex tolerance of the input face: how far apart consecutive pcurves
    of a valid face may end (CAD systems other than OCCT leave such gaps)."""
    exp = TopExp_Explorer(info.face, TopAbs_VERTEX)
    tol = 1e-7
    while exp.More():
        tol = max(tol, BRep_Tool.Tolerance_s(TopoDS.Vertex_s(exp.Current())))
        exp.Next()
    return tol


def _walk(info: FaceInfo, elements, native_pc, shift0: np.ndarray) -> list[tuple]:
    """Chain wire elements in the parameter plane, shifting each by whole periods.

    Returns ``(item, rev, curve, piece, start_uv, end_uv)`` per element, the curve
    translated into place; raises if the chain is broken or does not close.
    """
    out, prev_end = [], None
    for item, rev in elements:
        if isinstance(item, Cut):
            c, piece = item.curve, None
            a, b = uv_of(c, c.FirstParameter()), uv_of(c, c.LastParameter())
            s_uv, e_uv = (b, a) if rev else (a, b)
        else:
            piece, c = next(pc for pc in native_pc if pc[0].edge.IsSame(item))
            a, b = uv_of(c, piece.a), uv_of(c, piece.b)
            s_uv, e_uv = (a, b) if item.Orientation() == TopAbs_FORWARD else (b, a)
        shift = shift0 if prev_end is None else nearest_shift(info, prev_end - s_uv)
        if prev_end is not None and np.linalg.norm(prev_end - s_uv - shift) > 1e-6 and \
                _gap3d(info, prev_end, s_uv + shift) > _vertex_tolerance(info):
            raise WriteBackError("the new wire does not connect in the parameter plane")
        prev_end = e_uv + shift
        out.append((item, rev, translated(c, shift), piece, s_uv + shift, e_uv + shift))
    if np.linalg.norm(out[-1][5] - out[0][4]) > 1e-6:
        raise WriteBackError("the new wire does not close in the parameter plane")
    return out


def _into_range(info: FaceInfo, chain) -> np.ndarray:
    """The whole-period shift that puts the chain's start along the period (its lowest
    parameter there) into the surface's own range ``[first, first + period)``.

    A chain walked from a seam on the surface's upper bound lies a period or more beyond
    that range; OCCT then evaluates a pcurve end that falls on a knot of a periodic
    B-spline surface on the wrong span (``Adaptor3d_CurveOnSurface``, used by
    ``BRepCheck``: metres off where the point is exact), and the face is found invalid.
    """
    shift = np.zeros(2)
    bounds = info.surf.Bounds()
    for k, per in enumerate(info.periods()):
        if not per:
            continue
        lo = bounds[2 * k]
        low = min(min(s[k], e[k]) for *_, s, e in chain)
        shift[k] = -per * np.floor((low - lo) / per + 1e-9)
    return shift


def _polygon(chain) -> np.ndarray:
    pts = []
    for item, rev, c, piece, _, _ in chain:
        a, b = (c.FirstParameter(), c.LastParameter()) if piece is None else (piece.a, piece.b)
        ts = np.linspace(a, b, 17)
        if rev or (piece is not None and item.Orientation() != TopAbs_FORWARD):
            ts = ts[::-1]
        pts += [uv_of(c, t) for t in ts[:-1]]
    return np.array(pts)


def _inside(poly: np.ndarray, p: np.ndarray) -> bool:
    x, y = poly[:, 0], poly[:, 1]
    x2, y2 = np.roll(x, -1), np.roll(y, -1)
    cross = (y > p[1]) != (y2 > p[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = x + (p[1] - y) * (x2 - x) / (y2 - y)
    return bool(np.count_nonzero(cross & (p[0] < xs)) % 2)


def _add_wire(builder, face, surf, info: FaceInfo, chain, seam_uses) -> None:
    wire = TopoDS_Wire()
    builder.MakeWire(wire)
    for item, rev, c_here, piece, _, _ in chain:
        if isinstance(item, Cut):
            if item.edge is None:
                v1, v2 = item.vertices
                item.edge = edge_from_pcurve(
                    c_here,
                    surf,
                    info.loc,
                    v1,
                    v2,
                    c_here.FirstParameter(),
                    c_here.LastParameter(),
                    1e-7,
                )
            seam_uses.setdefault(id(item), []).append((surf, c_here, rev))
            builder.Add(wire, item.edge.Reversed() if rev else item.edge)
        else:
            builder.UpdateEdge(item, c_here, surf, info.loc, BRep_Tool.Tolerance_s(item))
            builder.Range(TopoDS.Edge_s(item), piece.a, piece.b)
            builder.Add(wire, item)
    wire.Closed(True)
    builder.Add(face, wire)


def build_face(plan: Plan, reg: Registry, pieces) -> list[TopoDS_Face]:
    info = plan.info
    builder = BRep_Builder()
    face_tol = BRep_Tool.Tolerance_s(info.face)
    exp = [_expanded_loop(loop, reg, pieces) for loop in info.loops]
    verts = [(reg.vertex(c.keys[0]), reg.vertex(c.keys[1])) for c in plan.cuts]
    for cut, v in zip(plan.cuts, verts, strict=True):
        cut.vertices = v
        for part in cut.parts:
            part.vertices = (reg.vertex(part.keys[0]), reg.vertex(part.keys[1]))
    exp_holes = [_expanded_loop(hole, reg, pieces) for hole in info.holes]
    consumed = {h for cut in plan.cuts for h in cut.holes}
    order = sorted(range(len(plan.cuts)), key=lambda i: _loop_position(exp[0], verts[i][0]))
    start = order.index(0)
    order = order[start:] + order[:start]  # the solved seam first
    native_pc = []
    for loop in info.loops + info.holes:
        for e in loop:
            idx = reg.edges.FindIndex(e)
            native_pc += list(
                zip(pieces[idx], add_piece_pcurves(pieces[idx], e, info.face), strict=True)
            )
    out, chains, nk = [], [], len(order)
    seam_uses: dict[int, list] = {}
    for n, i in enumerate(order):
        j = order[(n + 1) % nk]
        elements = _cut_elements(plan.cuts[i], True, exp_holes)
        k = len(elements)
        elements += [(e, False) for e in _segment(exp[0], verts[i][0], verts[j][0])]
        elements += _cut_elements(plan.cuts[j], False, exp_holes)
        elements += [(e, False) for e in _segment(exp[1], verts[j][1], verts[i][1])]
        chain = _walk(info, elements, native_pc, np.zeros(2))
        into = _into_range(info, chain)
        if into.any():
            chain = _walk(info, elements, native_pc, into)
        # start the wire with a loop piece: BRepCheck rejects a planar keyhole wire
        # that starts with the seam used REVERSED
        chains.append(chain[k:] + chain[:k])
    polygons = [_polygon(ch) for ch in chains]
    holes_of: list[list] = [[] for _ in chains]
    for h, hole in enumerate(info.holes):
        if h in consumed:
            continue
        elements = [(e, False) for e in _expanded_loop(hole, reg, pieces)]
        probe = _walk(info, elements, native_pc, np.zeros(2))
        p0 = probe[0][4]
        for k, poly in enumerate(polygons):
            shift = next(
                (m * info.period for m in (0, -1, 1, -2, 2) if _inside(poly, p0 + m * info.period)),
                None,
            )
            if shift is not None:
                holes_of[k].append(_walk(info, elements, native_pc, shift))
                break
        else:
            raise WriteBackError("an inner loop lies on a seam (the seam crosses a hole)")
    for chain, holes in zip(chains, holes_of, strict=True):
        surf = info.surf.Copy()
        face = TopoDS_Face()
        builder.MakeFace(face, surf, info.loc, face_tol)
        for ch in [chain, *holes]:
            _add_wire(builder, face, surf, info, ch, seam_uses)
        out.append(face)
    for cut in [p for c in plan.cuts for p in c.pieces()]:
        by_surf: dict[int, list] = {}
        for surf, c, rev in seam_uses.get(id(cut), []):
            by_surf.setdefault(id(surf), []).append((surf, c, rev))
        for items in by_surf.values():
            surf = items[0][0]
            if len(items) == 1:
                builder.UpdateEdge(cut.edge, items[0][1], surf, info.loc, 1e-7)
            else:
                fwd = next(c for _, c, r in items if not r)
                rev = next(c for _, c, r in items if r)
                if rev is fwd:  # a non-periodic face: one pcurve, the edge used twice
                    builder.UpdateEdge(cut.edge, fwd, surf, info.loc, 1e-7)
                else:
                    builder.UpdateEdge(cut.edge, fwd, rev, surf, info.loc, 1e-7)
        builder.Range(cut.edge, cut.curve.FirstParameter(), cut.curve.LastParameter())
        settle_tolerance(cut.edge, 1e-7)
    return [TopoDS.Face_s(f.Oriented(plan.orientation)) for f in out]
