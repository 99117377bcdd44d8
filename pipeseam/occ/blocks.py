"""Four-sided blocks on holed pipe faces: O-grids around the holes (for meshing).

A seamed pipe face with holes (more than two loops) cannot be meshed transfinite as it
is.  Here, before meshing, such a face (all the patches split mode made of it) is cut
into four-sided blocks along lines of its surface's own parameters, when those are the
pipe's axial and circumferential lines (the surface is closed round the pipe in one
parameter and the end loops wind round in it: cylinders, cones, tori, surfaces of
revolution, closed sweeps):

* around each hole a box (a rectangle in the parameter plane, 0.6 of the hole's size
  away from it, else 0.45 or 0.3 where that gives a layout), its four corners joined to
  the hole by four spokes (straight in the parameter plane): an O-grid of four blocks
  round the hole (more where a seam cut already runs into the hole: it is one more
  spoke);
* the box's sides continued as full lines: axial ones from end loop to end loop,
  circumferential ones all the way round (across the seam cuts), so that the rest of
  the face is a tensor grid of four-sided cells.

Boxes whose intervals overlap along one direction are widened to their union (they
share their lines).  No layout where a hole is small for the element size (radius
under :data:`_SMALLEST` elements), two holes would share a box, two boxes would be less
than an element apart or lopsided (holes too close together), a box would span more than
half the circumference or a line would reach an end loop (hole too large or too near an
end), a seam cut would run near an axial line or through a box to no hole, or a block
would not be four-sided; such a face is left as it is (meshed as a free face, see
:mod:`pipeseam.meshing.driver`).

The cut is made with OCCT's splitter (``BRepAlgoAPI_Splitter``) on the whole shape, so
the neighbouring faces get the new vertices on their shared edges; the result is
checked with ``BRepCheck_Analyzer``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["HoledSplit", "split_holed_faces"]

#: Box half size = hole half extent + margin * the larger half extent of the hole, with
#: the first of these margins that gives a layout.
MARGINS = (0.6, 0.45, 0.3)
#: The smallest hole radius (half its smaller extent) for an O-grid, in element sizes
#: (fuzzed drilled tubes: minSICN min >= 0.57 from 1.28 up, 0.12-0.40 at 1.12 and below).
_SMALLEST = 1.25
#: The largest ratio of a box's distances from its hole's centre to its four sides.
_LOPSIDED = 1.6
#: Around a loop: its parameter values cover all but less than this share of the period.
_AROUND_GAP = 0.25
#: A hole's box may span at most this share of the circumference.
_MAX_BOX = 0.5
#: Lines of the layout keep this many element sizes clear of end loops and seam cuts
#: (a thinner strip of cells would get flat elements).
_CLEAR = 0.75


@dataclass
class HoledSplit:
    """What :func:`split_holed_faces` did.

    Attributes
    ----------
    shape : TopoDS_Shape
        The model with the holed pipe faces cut into blocks (the input when none was).
    seam_report : dict
        The seam report with every face's ``output_faces`` renumbered to ``shape``.
    blocks : frozenset of int
        Indices (in ``shape``) of the faces that are blocks of a holed pipe face.
    spokes : tuple
        ``(centre, mid)`` per spoke of the O-grids: the centre of its hole's samples and
        the spoke's mid-point (3-D tuples), so that the mesher can find and grade them.
    report : list of dict
        Per holed input face: ``{"index", "holes", "layout", "blocks"}``, ``layout``
        "o-grid" or "free" (no block layout: meshed as a free face), with ``reason``.
    notes : list of str
    """

    shape: Any
    seam_report: dict
    blocks: frozenset = frozenset()
    spokes: tuple = ()  # ((hole centre xyz), (spoke mid-point xyz)) per spoke
    report: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    def add_to(self, result) -> None:
        """Put ``report`` (as ``"holed"``) and ``notes`` into the report of a mesh result
        (:class:`pipeseam.meshing.MeshResult`), and give the faces cut into blocks their
        number of elements round the pipe (mesh edges on the end loop with fewer)."""
        rep = result.report
        rep["holed"] = self.report
        rep.setdefault("notes", []).extend(self.notes)
        split = {h["index"] for h in self.report if h["layout"] == "o-grid"}
        for f in rep.get("faces", []):
            if f["index"] in split:
                quads = [s.quads for s in result.surfaces if s.input_face == f["index"]]
                if quads:
                    f["elements_around"] = _around(result.nodes, np.vstack(quads))


def _around(nodes: np.ndarray, quads: np.ndarray) -> int | None:
    """Mesh edges on the shorter (by edge count) of the two longest boundary loops of a
    quad mesh (a pipe face's end loops; holes are shorter)."""
    e = np.sort(np.stack([quads, np.roll(quads, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    uniq, n = np.unique(e, axis=0, return_counts=True)
    bound = uniq[n == 1]
    label = _components(bound)
    loops: dict[int, list[int]] = {}
    for k, a in enumerate(bound[:, 0].tolist()):
        loops.setdefault(int(label[a]), []).append(k)
    if len(loops) < 2:
        return None
    length = {r: float(np.linalg.norm(nodes[bound[ks, 0]] - nodes[bound[ks, 1]], axis=1).sum())
              for r, ks in loops.items()}
    two = sorted(loops, key=lambda r: -length[r])[:2]
    return min(len(loops[r]) for r in two)


def _components(pairs: np.ndarray) -> np.ndarray:
    """Connected-component label of every id up to ``pairs.max()``, ``pairs`` (k, 2)
    the links (scipy's ``connected_components`` on them)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = int(pairs.max()) + 1 if len(pairs) else 0
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)[1]


class _NoLayout(Exception):
    """No block layout for this face (the message says why)."""


# ---------------------------------------------------------------------------- topology

def _index_map(shape, kind):
    from OCP.TopExp import TopExp
    from OCP.TopTools import TopTools_IndexedMapOfShape

    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, kind, m)
    return m


def _sub(shape, kind) -> list:
    from OCP.TopExp import TopExp_Explorer

    out, ex = [], TopExp_Explorer(shape, kind)
    while ex.More():
        out.append(ex.Current())
        ex.Next()
    return out


def _vertices(edge, vmap) -> tuple[int, int]:
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS, TopoDS_Vertex

    a, b = TopoDS_Vertex(), TopoDS_Vertex()
    TopExp.Vertices_s(TopoDS.Edge_s(edge), a, b)
    return vmap.FindIndex(a), vmap.FindIndex(b)


def _loops_and_cuts(faces: list, emap, vmap) -> tuple[list[list[int]], list[int]]:
    """The loops of the face made of the patches ``faces`` (edge indices, unordered) and
    its cuts (edges between two of its patches, or used twice by one)."""
    from OCP.TopAbs import TopAbs_EDGE

    uses: dict[int, int] = {}
    for f in faces:
        for e in _sub(f, TopAbs_EDGE):
            k = emap.FindIndex(e)
            uses[k] = uses.get(k, 0) + 1
    cuts = sorted(k for k, n in uses.items() if n > 1)
    bound = [k for k, n in uses.items() if n == 1]
    ends = np.array([_vertices(emap.FindKey(k), vmap) for k in bound], dtype=np.int64).reshape(-1, 2)
    label = _components(ends)
    loops: dict[int, list[int]] = {}
    for k, a in zip(bound, ends[:, 0].tolist(), strict=True):
        loops.setdefault(int(label[a]), []).append(k)
    return list(loops.values()), cuts


def _samples(edge, n: int = 48) -> np.ndarray:
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.TopoDS import TopoDS

    c = BRepAdaptor_Curve(TopoDS.Edge_s(edge))
    ts = np.linspace(c.FirstParameter(), c.LastParameter(), n)
    out = np.empty((n, 3))
    for i, t in enumerate(ts):
        p = c.Value(float(t))
        out[i] = (p.X(), p.Y(), p.Z())
    return out


# ---------------------------------------------------------------------------- surface

class _Surface:
    """The pipe face's surface in (c, a) = (circumferential, axial) parameters."""

    def __init__(self, surf, circ: int, period: float):
        from OCP.ShapeAnalysis import ShapeAnalysis_Surface

        self.surf, self.circ, self.period = surf, circ, period
        self.sas = ShapeAnalysis_Surface(surf)

    def uv(self, c: float, a: float) -> tuple[float, float]:
        return (c, a) if self.circ == 0 else (a, c)

    def ca(self, p: np.ndarray, tol: float) -> tuple[float, float]:
        from OCP.gp import gp_Pnt

        q = self.sas.ValueOfUV(gp_Pnt(*map(float, p)), tol)
        u, v = q.X(), q.Y()
        return (u, v) if self.circ == 0 else (v, u)

    def metric(self, c: float, a: float) -> tuple[float, float]:
        """Lengths of the derivatives along c and along a."""
        from OCP.gp import gp_Pnt, gp_Vec

        p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
        self.surf.D1(*self.uv(c, a), p, du, dv)
        lu, lv = du.Magnitude(), dv.Magnitude()
        return (lu, lv) if self.circ == 0 else (lv, lu)

    def point(self, c: float, a: float) -> np.ndarray:
        p = self.surf.Value(*self.uv(c, a))
        return np.array([p.X(), p.Y(), p.Z()])

    def iso(self, along_circ: bool, value: float):
        """The iso line through ``value`` of the other parameter: running round the pipe
        (``along_circ``, at axial ``value``) or along it (at circumferential ``value``)."""
        fix_u = (self.circ == 0) != along_circ  # along v: u is fixed
        return self.surf.UIso(value) if fix_u else self.surf.VIso(value)


def _closure(adaptor) -> tuple[float | None, float | None]:
    out = []
    for per, clo, lo, hi, period in (
            (adaptor.IsUPeriodic, adaptor.IsUClosed, adaptor.FirstUParameter,
             adaptor.LastUParameter, adaptor.UPeriod),
            (adaptor.IsVPeriodic, adaptor.IsVClosed, adaptor.FirstVParameter,
             adaptor.LastVParameter, adaptor.VPeriod)):
        if per():
            out.append(float(period()))
        elif clo() and math.isfinite(hi() - lo()):
            out.append(float(hi() - lo()))
        else:
            out.append(None)
    return out[0], out[1]


def _coverage_gap(values: np.ndarray, period: float) -> tuple[float, float]:
    """The largest gap between ``values`` on the circle of ``period`` and where it ends."""
    s = np.sort(np.mod(values, period))
    gaps = np.diff(np.r_[s, s[0] + period])
    k = int(np.argmax(gaps))
    return float(gaps[k]), float(s[(k + 1) % len(s)])


# ---------------------------------------------------------------------------- layout

@dataclass
class _Hole:
    edges: list[int]
    pts: np.ndarray  # samples, (n, 3)
    ca: np.ndarray   # (n, 2), c unwrapped round the hole
    vertices: list[int]
    centre: tuple[float, float] = (0.0, 0.0)
    centre0: tuple[float, float] = (0.0, 0.0)  # as found (centre, ca: shifted by a layout)
    ca0: np.ndarray | None = None
    half: tuple[float, float] = (0.0, 0.0)  # physical half extents (c, a)
    scale: tuple[float, float] = (1.0, 1.0)  # |dS/dc|, |dS/da| at the centre
    box: list[float] = field(default_factory=list)  # c_lo, c_hi, a_lo, a_hi


def _clusters(intervals: list[tuple[float, float]]) -> list[int]:
    """Index of the merged interval (cluster) of each interval; overlapping ones merge."""
    order = sorted(range(len(intervals)), key=lambda i: intervals[i][0])
    label = [0] * len(intervals)
    k, hi = -1, -math.inf
    for i in order:
        lo, h = intervals[i]
        if lo >= hi:
            k += 1
        label[i] = k
        hi = max(hi, h) if lo < hi else h
    return label


def _merge_1d(intervals: list[tuple[float, float]], min_gap: float
              ) -> tuple[list[int], list[list[float]]]:
    """Clusters of overlapping intervals, each widened to the union; consecutive clusters
    nearer than ``min_gap`` (less than an element between them): no layout."""
    label = _clusters(intervals)
    n = max(label) + 1 if label else 0
    spans = [[math.inf, -math.inf] for _ in range(n)]
    for (lo, hi), k in zip(intervals, label, strict=True):
        spans[k][0], spans[k][1] = min(spans[k][0], lo), max(spans[k][1], hi)
    for k in range(n - 1):
        if spans[k + 1][0] - spans[k][1] < min_gap:
            raise _NoLayout("holes too close together: less than an element between the "
                            "boxes round them")
    return label, spans


def _free_point(intervals: list[tuple[float, float]], period: float) -> float | None:
    """The middle of the largest arc of the circle of ``period`` outside all
    ``intervals`` (None when they cover it)."""
    best = None
    for _, hi in intervals:
        x = hi
        if any(1e-12 < (x - lo) % period < (h - lo) - 1e-12 for lo, h in intervals):
            continue
        gap = min(((lo - x) % period) or period for lo, _ in intervals)
        if best is None or gap > best[0]:
            best = (gap, x + 0.5 * gap)
    return None if best is None or best[0] <= 0 else best[1]


class _Face:
    """One holed pipe face (its patches) and its block layout."""

    def __init__(self, model, patches: list, emap, vmap, size: float):
        from OCP.BRep import BRep_Tool
        from OCP.GeomAdaptor import GeomAdaptor_Surface

        self.model, self.patches, self.emap, self.vmap, self.size = \
            model, patches, emap, vmap, size
        surf = BRep_Tool.Surface_s(patches[0])
        pu, pv = _closure(GeomAdaptor_Surface(surf))
        loops, self.cuts = _loops_and_cuts(patches, emap, vmap)
        self.tol = 1e-7 * max(size, 1e-9) * 1e3
        pts = [np.vstack([_samples(emap.FindKey(k)) for k in lp]) for lp in loops]
        circ = None
        for d, period in ((0, pu), (1, pv)):
            if period is None:
                continue
            s = _Surface(surf, d, period)
            cas = [np.array([s.ca(p, self.tol) for p in P]) for P in pts]
            around = [_coverage_gap(ca[:, 0], period)[0] < _AROUND_GAP * period for ca in cas]
            if any(around) and not all(around):
                circ, self.s, self.cas, self.around = d, s, cas, around
                break
        if circ is None:
            raise _NoLayout("its surface's parameter lines are not the pipe's axial and "
                            "circumferential lines")
        self.loops, self.pts, self.spokes = loops, pts, []
        self.holes = [self._hole(i) for i, a in enumerate(self.around) if not a]
        self.ends = [i for i, a in enumerate(self.around) if a]

    def _hole(self, i: int) -> _Hole:
        P, ca = self.s.period, self.cas[i].copy()
        _, start = _coverage_gap(ca[:, 0], P)
        ca[:, 0] = start + np.mod(ca[:, 0] - start, P)
        verts = sorted({v for k in self.loops[i] for v in _vertices(self.emap.FindKey(k),
                                                                       self.vmap)})
        h = _Hole(self.loops[i], self.pts[i], ca, verts)
        lo, hi = ca.min(axis=0), ca.max(axis=0)
        c0, a0 = 0.5 * (lo + hi)
        sc, sa = self.s.metric(c0, a0)
        h.centre, h.scale = (float(c0), float(a0)), (sc, sa)
        h.centre0, h.ca0 = h.centre, ca.copy()
        h.half = (0.5 * (hi[0] - lo[0]) * sc, 0.5 * (hi[1] - lo[1]) * sa)
        return h

    # ------------------------------------------------------------------ boxes
    def layout(self) -> None:
        """Boxes and lines, with the first of :data:`MARGINS` that gives a layout."""
        if not self.holes:
            raise _NoLayout("no hole found among its loops")
        if min(min(h.half) for h in self.holes) < _SMALLEST * self.size:
            raise _NoLayout(f"a hole too small for the element size (radius under "
                            f"{_SMALLEST} elements: its O-grid would have flat elements)")
        first = None
        for margin in MARGINS:
            for h in self.holes:
                h.centre, h.ca = h.centre0, h.ca0.copy()
            try:
                self._layout(margin)
                return
            except _NoLayout as exc:
                first = first or exc
        raise first

    def _layout(self, margin: float) -> None:
        P = self.s.period
        m = [margin * max(h.half) for h in self.holes]
        # circumferential: cut the circle in the middle of the largest free arc
        ivc = []
        for h, mm in zip(self.holes, m, strict=True):
            w = (h.half[0] + mm) / h.scale[0]
            ivc.append((h.centre[0] - w, h.centre[0] + w))
        if any(hi - lo > _MAX_BOX * P for lo, hi in ivc):
            raise _NoLayout("a hole too large for a box round it (its box would span more "
                            f"than {_MAX_BOX:.0%} of the circumference)")
        ref = _free_point(ivc, P)
        if ref is None:
            raise _NoLayout("the holes' boxes would go all the way round")
        mids = np.array([0.5 * (lo + hi) for lo, hi in ivc])
        shift = [ref + np.mod(c - ref, P) - c for c in mids]
        ivc = [(lo + d, hi + d) for (lo, hi), d in zip(ivc, shift, strict=True)]
        scale_c = float(np.mean([h.scale[0] for h in self.holes]))
        lab_c, span_c = _merge_1d(ivc, self.size / scale_c)
        iva = []
        for h, mm in zip(self.holes, m, strict=True):
            w = (h.half[1] + mm) / h.scale[1]
            iva.append((h.centre[1] - w, h.centre[1] + w))
        scale_a = float(np.mean([h.scale[1] for h in self.holes]))
        lab_a, span_a = _merge_1d(iva, self.size / scale_a)
        pairs = list(zip(lab_c, lab_a, strict=True))
        if len(set(pairs)) < len(pairs):
            raise _NoLayout("holes too close together (two would share a box)")
        for h, d, kc, ka in zip(self.holes, shift, lab_c, lab_a, strict=True):
            h.centre = (h.centre[0] + d, h.centre[1])
            h.ca[:, 0] += d
            h.box = [span_c[kc][0], span_c[kc][1], span_a[ka][0], span_a[ka][1]]
        for h in self.holes:  # a box widened to its neighbours' must stay round its hole
            (c0, a0), (sc, sa) = h.centre, h.scale
            sides = np.array([(c0 - h.box[0]) * sc, (h.box[1] - c0) * sc,
                              (a0 - h.box[2]) * sa, (h.box[3] - a0) * sa])
            if sides.max() > _LOPSIDED * sides.min():
                raise _NoLayout("holes too close together (a box shared along a row or "
                                "column would be lopsided round its hole)")
        self.c_lines = sorted({x for s in span_c for x in s})
        self.a_lines = sorted({x for s in span_a for x in s})
        self._check_ends()
        self._check_cuts()

    def _check_ends(self) -> None:
        """The circumferential lines must stay clear of the end loops."""
        clear = _CLEAR * self.size
        sa = float(np.mean([h.scale[1] for h in self.holes]))
        for i in self.ends:
            a = self.cas[i][:, 1]
            for x in self.a_lines:
                if (a.min() - clear / sa) < x < (a.max() + clear / sa):
                    raise _NoLayout("a hole's box reaches an end loop (hole too large or "
                                    "too near the end)")
        for h in self.holes:  # the boxes hold their holes with room
            c, a = h.ca[:, 0], h.ca[:, 1]
            if c.min() <= h.box[0] or c.max() >= h.box[1] or a.min() <= h.box[2] or \
                    a.max() >= h.box[3]:
                raise _NoLayout("a hole is not inside its box")  # pragma: no cover

    def _check_cuts(self) -> None:
        """Axial lines must not run along or across a seam cut; a cut may enter a box
        only to end on its hole."""
        P = self.s.period
        sc = float(np.mean([h.scale[0] for h in self.holes]))
        clear = _CLEAR * self.size / sc
        for k in self.cuts:
            e = self.emap.FindKey(k)
            ca = np.array([self.s.ca(p, self.tol) for p in _samples(e, 64)])
            ends = set(_vertices(e, self.vmap))
            for x in self.c_lines:
                d = np.abs(np.mod(ca[:, 0] - x + 0.5 * P, P) - 0.5 * P)
                if d.min() < clear:
                    raise _NoLayout("an axial line of the layout would meet a seam cut")
            for h in self.holes:
                c = h.box[0] + np.mod(ca[:, 0] - h.box[0], P)
                inside = (c > h.box[0]) & (c < h.box[1]) & (ca[:, 1] > h.box[2]) & \
                    (ca[:, 1] < h.box[3])
                if inside.any() and not ends & set(h.vertices):
                    raise _NoLayout("a seam cut runs through a hole's box")

    # ------------------------------------------------------------------ edges
    def tools(self) -> list:
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge

        out = []
        for x in self.a_lines:  # round the pipe, from a box corner (a vertex there anyway)
            c0 = next(h.box[0] for h in self.holes if x in h.box[2:])
            c0 = self._in_range(c0)
            out.append(BRepBuilderAPI_MakeEdge(self.s.iso(True, x), c0,
                                               c0 + self.s.period).Edge())
        for x in self.c_lines:
            out.append(self._axial(x))
        for h in self.holes:
            out.extend(self._spokes(h))
        return out

    def _in_range(self, c: float) -> float:
        """``c`` shifted by periods into the surface's range of the circumferential
        parameter."""
        from OCP.GeomAdaptor import GeomAdaptor_Surface

        ad = GeomAdaptor_Surface(self.s.surf)
        lo = ad.FirstUParameter() if self.s.circ == 0 else ad.FirstVParameter()
        return lo + (c - lo) % self.s.period

    def _axial(self, c: float):
        """The axial line at ``c`` from end loop to end loop."""
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
        from OCP.BRepExtrema import BRepExtrema_DistShapeShape

        a_all = np.concatenate([ca[:, 1] for ca in self.cas])
        lo, hi = float(a_all.min()), float(a_all.max())
        ext = 0.25 * (hi - lo)
        curve = self.s.iso(False, c)
        f, l_ = curve.FirstParameter(), curve.LastParameter()
        long = BRepBuilderAPI_MakeEdge(curve, max(f, lo - ext), min(l_, hi + ext)).Edge()
        mid = 0.5 * (self.a_lines[0] + self.a_lines[-1])
        below, above = -math.inf, math.inf
        for i in self.ends:
            for k in self.loops[i]:
                dss = BRepExtrema_DistShapeShape(long, self.emap.FindKey(k))
                if not dss.IsDone() or dss.Value() > self.tol:
                    continue
                for j in range(1, dss.NbSolution() + 1):
                    p = dss.PointOnShape1(j)
                    a = self.s.ca(np.array([p.X(), p.Y(), p.Z()]), self.tol)[1]
                    if a < mid:
                        below = max(below, a)
                    else:
                        above = min(above, a)
        if not (math.isfinite(below) and math.isfinite(above)):
            raise _NoLayout("an axial line of the layout does not reach both end loops")
        return BRepBuilderAPI_MakeEdge(curve, below, above).Edge()

    def _spokes(self, h: _Hole) -> list:
        """Edges from the box's corners to the hole (straight in the parameter plane)."""
        from OCP.BRep import BRep_Tool
        from OCP.TopoDS import TopoDS

        sc, sa = h.scale
        c0, a0 = h.centre
        rel = np.c_[(h.ca[:, 0] - c0) * sc, (h.ca[:, 1] - a0) * sa]
        ang = np.arctan2(rel[:, 1], rel[:, 0])
        verts = []
        for v in h.vertices:
            p = BRep_Tool.Pnt_s(TopoDS.Vertex_s(self.vmap.FindKey(v)))
            verts.append(np.array([p.X(), p.Y(), p.Z()]))
        perim = float(np.sum(np.linalg.norm(np.diff(h.pts, axis=0), axis=1)))
        out = []
        for cc, aa in ((h.box[0], h.box[2]), (h.box[1], h.box[2]), (h.box[1], h.box[3]),
                       (h.box[0], h.box[3])):
            t = math.atan2((aa - a0) * sa, (cc - c0) * sc)
            k = int(np.argmin(np.abs(np.angle(np.exp(1j * (ang - t))))))
            target = h.pts[k]
            near = [v for v in verts if np.linalg.norm(v - target) < 0.06 * perim]
            if near:
                target = min(near, key=lambda v: np.linalg.norm(v - target))
            ct, at = self.s.ca(target, self.tol)
            ct = cc + ((ct - cc + 0.5 * self.s.period) % self.s.period) - 0.5 * self.s.period
            out.append(self._segment((cc, aa), (ct, at)))
            self.spokes.append((tuple(h.pts.mean(axis=0)),
                                tuple(self.s.point(0.5 * (cc + ct), 0.5 * (aa + at)))))
        return out

    def _segment(self, p: tuple[float, float], q: tuple[float, float]):
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
        from OCP.BRepLib import BRepLib
        from OCP.Geom2d import Geom2d_Line
        from OCP.gp import gp_Dir2d, gp_Pnt2d

        (u0, v0), (u1, v1) = self.s.uv(*p), self.s.uv(*q)
        length = math.hypot(u1 - u0, v1 - v0)
        line = Geom2d_Line(gp_Pnt2d(u0, v0), gp_Dir2d(u1 - u0, v1 - v0))
        edge = BRepBuilderAPI_MakeEdge(line, self.s.surf, 0.0, length).Edge()
        BRepLib.BuildCurves3d_s(edge, 1e-7)
        return edge


# ---------------------------------------------------------------------------- split

def _split(model, tools: list, fuzzy: float):
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.TopTools import TopTools_ListOfShape

    args, tl = TopTools_ListOfShape(), TopTools_ListOfShape()
    args.Append(model)
    for t in tools:
        tl.Append(t)
    sp = BRepAlgoAPI_Splitter()
    sp.SetArguments(args)
    sp.SetTools(tl)
    sp.SetFuzzyValue(fuzzy)
    sp.SetRunParallel(False)
    sp.Build()
    if not sp.IsDone():
        raise _NoLayout("OCCT could not cut the face into blocks")
    out = sp.Shape()
    if not BRepCheck_Analyzer(out).IsValid():
        raise _NoLayout("the face cut into blocks is not a valid shape")
    return sp, out


#: A boundary point of a block with an angle below this (degrees) is a corner (the
#: mesher's test, :data:`pipeseam.meshing._blocks.CORNER_MAX`).
_CORNER_MAX = 155.0


def _corners(face) -> int | None:
    """Corners of a face with one wire: the vertices where its boundary turns by more
    than 180 - :data:`_CORNER_MAX` degrees (None with several wires)."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.BRepTools import BRepTools_WireExplorer
    from OCP.gp import gp_Pnt, gp_Vec
    from OCP.TopAbs import TopAbs_REVERSED, TopAbs_WIRE
    from OCP.TopoDS import TopoDS

    wires = _sub(face, TopAbs_WIRE)
    if len(wires) != 1:
        return None
    ends = []  # (tangent at start, tangent at end) along the wire, per edge
    ex = BRepTools_WireExplorer(TopoDS.Wire_s(wires[0]), TopoDS.Face_s(face))
    while ex.More():
        e = ex.Current()
        c = BRepAdaptor_Curve(e)
        t0, t1 = c.FirstParameter(), c.LastParameter()
        d = []
        for t in (t0, t1):
            p, v = gp_Pnt(), gp_Vec()
            c.D1(t, p, v)
            d.append(np.array([v.X(), v.Y(), v.Z()]))
        if e.Orientation() == TopAbs_REVERSED:
            d = [-d[1], -d[0]]
        ends.append(d)
        ex.Next()
    n = 0
    for k in range(len(ends)):
        a, b = -ends[k - 1][1], ends[k][0]  # both pointing away from the vertex
        na, nb = np.linalg.norm(a), np.linalg.norm(b)
        if na == 0 or nb == 0:
            return None
        ang = math.degrees(math.acos(max(-1.0, min(1.0, float(a @ b) / (na * nb)))))
        n += ang < _CORNER_MAX
    return n


def _images(sp, faces: list) -> list:
    out = []
    for f in faces:
        mod = sp.Modified(f)
        if mod.Size():
            out.extend(list(mod))
        elif not sp.IsDeleted(f):
            out.append(f)
    return out


def split_holed_faces(model, seam_report: dict, size: float) -> HoledSplit:
    """Cut every seamed pipe face with holes of ``model`` (a split-mode seamed shape)
    into four-sided blocks where a layout exists (see the module docstring).

    Parameters
    ----------
    model : TopoDS_Shape
    seam_report : dict
        Its seam report (per input face ``index``, ``role``, ``seams``, ``loops``,
        ``output_faces``).
    size : float
        Element size: boxes must be at least this far apart, and lines keep
        :data:`_CLEAR` of it clear of end loops and seam cuts.

    Returns
    -------
    HoledSplit
    """
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_VERTEX
    from OCP.TopoDS import TopoDS

    holed = [f for f in seam_report["faces"]
             if f["role"] == "pipe" and f.get("seams") and (f.get("loops") or 0) > 2]
    if not holed:
        return HoledSplit(model, seam_report)
    fmap = _index_map(model, TopAbs_FACE)
    groups = {f["index"]: [fmap.FindKey(k + 1) for k in f["output_faces"]]
              for f in seam_report["faces"]}
    report, notes, done, spokes = [], [], [], []
    shape = model
    seen: dict[tuple, dict] = {}  # output faces -> entry (a face listed twice: once)
    for f in holed:
        key = tuple(sorted(f["output_faces"]))
        if key in seen:
            report.append({**seen[key], "index": f["index"]})
            if seen[key]["layout"] == "o-grid":
                done.append(f["index"])
            continue
        entry = {"index": f["index"], "holes": (f.get("loops") or 0) - 2}
        seen[key] = entry
        try:
            emap, vmap = _index_map(shape, TopAbs_EDGE), _index_map(shape, TopAbs_VERTEX)
            face = _Face(shape, [TopoDS.Face_s(x) for x in groups[f["index"]]], emap, vmap,
                         size)
            entry["holes"] = len(face.holes)
            face.layout()
            sp, new = _split(shape, face.tools(), 1e-6 * size)
            bad = sum(_corners(b) != 4 for b in _images(sp, groups[f["index"]]))
            if bad:
                raise _NoLayout(f"{bad} of its blocks would not be four-sided")
            spokes.extend(face.spokes)
            for i, fs in groups.items():
                groups[i] = _images(sp, fs)
            shape = new
            entry.update(layout="o-grid", blocks=len(groups[f["index"]]))
            done.append(f["index"])
        except _NoLayout as exc:
            entry.update(layout="free", blocks=0, reason=str(exc))
            notes.append(f"holed pipe face {f['index']} meshed as a free face: no block "
                         f"layout, {exc}")
        report.append(entry)
    if shape is model:
        return HoledSplit(model, seam_report, frozenset(), (), report, notes)
    fmap = _index_map(shape, TopAbs_FACE)
    index = {i: sorted(fmap.FindIndex(x) - 1 for x in fs) for i, fs in groups.items()}
    faces = [{**f, "output_faces": index[f["index"]]} for f in seam_report["faces"]]
    blocks = frozenset(k for i in done for k in index[i])
    return HoledSplit(shape, {**seam_report, "faces": faces}, blocks, tuple(spokes), report,
                      notes)
