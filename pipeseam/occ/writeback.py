"""Write solved seams back into a B-rep as real edges.

Two output modes (see issue 4):

``split``
    Each seamed face is cut along its seam(s) into patches with four sides (loop, seam,
    loop, seam). A periodic face with one seam gets a second cut, the seam moved by half
    a period and bent to end at the points half-way round each loop, so the native seam
    disappears and the face becomes two patches of similar size.
``seam``
    Each seamed face keeps one seam edge, the solved one, used twice in its wire
    (FORWARD and REVERSED, its two pcurves one period apart), replacing the native seam.

In both modes the loop edges are split at the seam end points and replaced in the
neighbouring faces too, so the shape stays connected; split points of connected faces
closer than the tolerance are merged, and a loop made of arcs of one circle (fused
primitives) is merged into one edge once its extra vertices carry nothing. Inner loops
(holes) are carried into the patch they lie in; a seam crossing a hole, given as
portions loop -> hole -> loop, runs round part of the hole. A face whose write-back
fails is kept unchanged (with a note) and the others are still seamed; OCCT errors are
never raised to the caller.

Modules: ``_faceplan`` (loops, snapping), ``_cutfit`` (fitting the seam pcurve), ``_cuts``
(a face's cuts: split points and pcurves), ``_extracut`` (where split mode's extra cut runs),
``_topology`` (split points, pieces, rebuilding faces and containers), ``_patches`` (the
new faces), ``_merge`` (merging arcs), ``_pcurve`` (curves on surfaces), ``_area``
(accurate areas).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from OCP.BRep import BRep_Builder
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepGProp import BRepGProp
from OCP.gp import gp_Pnt
from OCP.GProp import GProp_GProps
from OCP.Standard import Standard_Failure
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_FORWARD
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS, TopoDS_Edge, TopoDS_Face, TopoDS_Shape, TopoDS_Vertex
from OCP.TopTools import TopTools_IndexedMapOfShape

from ._area import face_area, remembered
from ._cutfit import fit_cut
from ._cuts import _fit_cuts, _register_cuts
from ._faceplan import (
    WriteBackError,
    analyse_face,
    cut_deviation,
    loop_uv,
    orient_and_snap,
    seam_chains,
    snap_to_loop,
)
from ._merge import merge_loops
from ._patches import Plan, build_face
from ._pcurve import edge_from_pcurve
from ._topology import (
    Registry,
    ShapeMaps,
    make_pieces,
    rebuild_face_edges,
    rebuild_shape,
)
from ._validity import culprits, free_edge_count, valid_after_repair

__all__ = [
    "FaceWriteResult",
    "WriteResult",
    "WriteBackError",
    "default_tolerance",
    "seam_edge",
    "write_seams",
]

MODES = ("split", "seam")


@dataclass
class FaceWriteResult:
    """Outcome of the write-back for one input face.

    Attributes
    ----------
    index : int
        The face's index in the input shape (``TopExp.MapShapes_s`` order).
    ok : bool
        False if a seam was asked for and could not be written (face kept unchanged).
    output_faces : list of int
        Indices of the output shape's faces that came from this face.
    seam_edges : list of TopoDS_Edge
        The solved seams as edges of the output shape.
    note : str
        Why the face failed or was kept unchanged.
    deviation : float
        Largest distance of the polyline points to the seam edges.
    """

    index: int
    ok: bool
    output_faces: list[int] = field(default_factory=list)
    seam_edges: list[TopoDS_Edge] = field(default_factory=list)
    note: str = ""
    deviation: float = 0.0


@dataclass
class WriteResult:
    """The shape with seams and one :class:`FaceWriteResult` per input face."""

    shape: TopoDS_Shape
    faces: list[FaceWriteResult]
    valid: bool


def _index_map(shape: TopoDS_Shape, kind) -> TopTools_IndexedMapOfShape:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, kind, m)
    return m


def _area(face: TopoDS_Shape) -> float:
    """A face's area for the write-back's 1e-4 guard (BRepGProp, adaptive to 1e-6: its
    plain Gauss rule is off by more than 1e-4 on cylinders with holes)."""
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props, 1e-6)
    return props.Mass()


def _area_change(areas: dict, memo: dict, idx: int, face: TopoDS_Shape,
                 new: list, area_check=None) -> tuple[float, float]:
    """Input face ``idx``'s area and its replacement's, for the 1e-4 guard: adaptive
    BRepGProp first; where that sees a change beyond the guard, the accurate
    ``_area.face_area`` (BRepGProp's adaptive estimate can be off by more than 1e-4 on
    B-spline faces).  Input areas are kept over all attempts (``areas``), the new
    faces' by their fingerprint (``memo``); with ``area_check`` (which measures them
    anyway, to 1e-9) its measures."""
    if area_check is not None:
        a0, a1 = area_check.fast(idx, new)
    else:
        if idx not in areas:
            areas[idx] = _area(face)
        a0 = areas[idx]
        a1 = sum(remembered(memo.setdefault("area", {}), _area, f) for f in new)
    if abs(a1 - a0) <= 1e-4 * max(abs(a0), 1e-30):
        return a0, a1
    key = ("accurate", idx)
    if key not in areas:
        areas[key] = face_area(face)
    return areas[key], sum(remembered(memo.setdefault("area", {}), face_area, f) for f in new)


def default_tolerance(shape: TopoDS_Shape) -> float:
    """Default seam tolerance: 1e-3 of the largest solid's bounding-box diagonal
    (:func:`pipeseam.occ.tessellate.part_size`: parts spread over a plant model keep a
    tolerance of their own size)."""
    from .tessellate import part_size

    size = part_size(shape)
    return 1e-3 * size if size > 0 else 1e-3


def _plan_faces(shape, faces, seams, mode, tol, excluded, notes):
    plans = {}
    for idx, polys in seams.items():
        if idx in excluded or not polys:
            continue
        try:
            if not 0 <= idx < faces.Extent():
                raise WriteBackError(f"no face {idx} in the shape")
            info = analyse_face(TopoDS.Face_s(faces.FindKey(idx + 1)))
            plan = Plan(idx, info, [])
            plan.orientation = faces.FindKey(idx + 1).Orientation()
            for poly in polys:
                p, ea, eb = orient_and_snap(info, poly, tol)
                plan.polylines.append(p)
                plan.ends.append((ea, eb))
            plan.chains = seam_chains(plan.ends)
            if mode == "seam" and len(plan.chains) != 1:
                raise WriteBackError(f"seam mode takes one seam per face, got {len(plan.chains)}")
            plans[idx] = plan
        except _errors() as exc:
            notes[idx] = _why(exc)
    return plans


def _edge_point(edge: TopoDS_Edge, t: float) -> np.ndarray:
    p = BRepAdaptor_Curve(edge).Value(t)
    return np.array([p.X(), p.Y(), p.Z()])


def _errors():
    # OCCT raises Standard_Failure (or RuntimeError subclasses); anything else going wrong
    # while rebuilding one face must not abort the others either.
    return (WriteBackError, Standard_Failure, Exception)


def _why(exc: BaseException) -> str:
    text = str(exc)
    return text if isinstance(exc, WriteBackError) and text else f"{type(exc).__name__}: {text}"


def _area_failure(area_check, idx: int, new: list, what: str = "its area") -> None:
    """Raise when ``area_check`` (an ``_area.AreaCheck`` or None) finds that replacing
    face ``idx`` by ``new`` changes the model's area by more than its share."""
    d = area_check.face_change(idx, new) if area_check is not None else 0.0
    if d:
        raise WriteBackError(f"{what} changed by {d:.3g} "
                             f"({d / max(abs(area_check.total), 1e-300):.2g} of the model's)")


def _fitted_plans(shape, maps: ShapeMaps, seams, mode, tol, excluded, notes, no_merge,
                  iso_extra, memo):
    """An attempt's plans with their cuts fitted: ``(plans, registry, edges, alias,
    removed seam edges, {face: why its fit failed})``."""
    plans = _plan_faces(shape, maps.faces, seams, mode, tol, excluded, notes)
    for idx in notes:
        excluded.add(idx)
    failed: dict[int, str] = {}
    removed = {maps.edges.FindIndex(e) for p in plans.values() for e in (p.info.seam_edges or [])}
    edges = _index_map(shape, TopAbs_EDGE)  # the input's edges, then merged loop edges
    alias = merge_loops(plans, maps, edges, removed, no_merge)  # input edge -> merged edge
    if alias:  # loops changed: snap the seam ends again
        for plan in plans.values():
            plan.ends = [
                (
                    snap_to_loop(plan.info, p[0], only=ea[0])[:3],
                    snap_to_loop(plan.info, p[-1], only=eb[0])[:3],
                )
                for p, (ea, eb) in zip(plan.polylines, plan.ends, strict=True)
            ]
    reg = Registry(edges, maps.vertices, tol)
    _register_cuts(plans, reg, mode, tol)
    for plan in plans.values():
        try:
            _fit_cuts(plan, reg, tol, plan.index in iso_extra, memo)
        except _errors() as exc:
            failed[plan.index] = f"seam fit failed: {_why(exc)}"
    return plans, reg, edges, alias, removed, failed


def prefit_seams(shape: TopoDS_Shape, seams: dict[int, list[np.ndarray]], mode: str = "split",
                 tolerance: float | None = None, memo: dict | None = None) -> None:
    """Fit the cuts of some faces' seams ahead of :func:`write_seams` (which finds them in
    ``memo``): the pipeline calls it for each group as its solve comes back, while the
    other groups are still being solved.  Nothing is written; failures are left for
    :func:`write_seams` to meet and report.  The fits depend only on each seam and its
    snapped ends, so what is fitted here is what :func:`write_seams` would fit."""
    if memo is None or mode not in MODES or not seams:
        return
    try:
        tol = float(tolerance) if tolerance else memo.get("tol") or default_tolerance(shape)
        memo["tol"] = tol
        maps = memo.get("maps") or ShapeMaps(shape)
        memo["maps"] = maps
        _fitted_plans(shape, maps, seams, mode, tol, set(), {}, set(), set(), memo)
    except _errors():  # only a head start: write_seams meets the failure again
        return


def _attempt(shape, maps: ShapeMaps, seams, mode, tol, excluded, notes, areas, no_merge,
             iso_extra=frozenset(), memo=None, area_check=None):
    """One write-back pass; returns (new shape, replacements, plans) and the new failures.
    ``memo`` remembers cut fits and new faces' areas across passes; ``area_check`` (``_area.AreaCheck``) fails
    a face whose area changes by more than its share of the model's budget."""
    memo = {} if memo is None else memo
    plans, reg, edges, alias, removed, failed = _fitted_plans(
        shape, maps, seams, mode, tol, excluded, notes, no_merge, iso_extra, memo)
    if failed:
        return None, failed
    keys = [k for p in plans.values() for c in p.cuts for k in c.keys]
    used = reg.used_vertices(keys)
    loop_edges: dict[int, TopoDS_Edge] = {}
    owners: dict[int, set[int]] = {}
    for plan in plans.values():
        for loop in plan.info.loops + plan.info.holes:
            for e in loop:
                idx = edges.FindIndex(e)
                loop_edges[idx] = TopoDS.Edge_s(e.Oriented(TopAbs_FORWARD))
                owners.setdefault(idx, set()).add(plan.index)
    pieces = {}
    for idx, e in loop_edges.items():
        v1, v2 = TopExp.FirstVertex_s(e), TopExp.LastVertex_s(e)
        drop = False
        if v1.IsSame(v2):
            others = maps.vertex_edges(v1) - {idx}
            drop = maps.vertices.FindIndex(v1) not in used and others <= removed
        try:
            pieces[idx], _ = make_pieces(reg, e, drop)
        except _errors() as exc:
            for o in owners[idx]:
                failed[o] = f"splitting a loop edge failed: {_why(exc)}"
    if failed:
        return None, failed
    replace: dict[int, list[TopoDS_Face]] = {}
    for plan in plans.values():
        try:
            new = build_face(plan, reg, pieces)
            if not all(valid_after_repair(f, 0.1 * tol) for f in new):
                raise WriteBackError("the seamed face is not valid")
            a0, a1 = _area_change(areas, memo, plan.index, plan.info.face, new, area_check)
            if abs(a1 - a0) > 1e-4 * max(abs(a0), 1e-30):  # a guard; see _area.py
                raise WriteBackError(f"area changed from {a0:.9g} to {a1:.9g}")
            _area_failure(area_check, plan.index, new)
            replace[plan.index + 1] = new
        except _errors() as exc:
            failed[plan.index] = f"write-back failed: {_why(exc)}"
    originals: dict[int, list[int]] = {}  # edge index (merged too) -> input edge indices
    for idx in pieces:
        originals[idx] = [i for i, (m, _) in alias.items() if m == idx] or [idx]
    face_sets = {
        idx: set().union(*(maps.edge_faces(maps.edges.FindKey(i)) for i in orig))
        for idx, orig in originals.items()
    }
    neighbours = set().union(*face_sets.values()) if face_sets else set()
    for g in sorted(neighbours - set(plans)):
        face = TopoDS.Face_s(maps.faces.FindKey(g + 1))
        try:
            new = rebuild_face_edges(face, edges, pieces, alias)
            if not valid_after_repair(new, 0.1 * tol):
                raise WriteBackError(f"neighbouring face {g} became invalid")
            a0, a1 = _area_change(areas, memo, g, face, [new], area_check)
            if abs(a1 - a0) > 1e-4 * max(abs(a0), 1e-30):
                raise WriteBackError(f"neighbouring face {g} changed its area")
            _area_failure(area_check, g, [new], f"neighbouring face {g}'s area")
            replace[g + 1] = [new]
        except _errors() as exc:
            for idx in pieces:
                if g in face_sets[idx]:
                    for o in owners[idx]:
                        failed[o] = f"write-back failed: {_why(exc)}"
    if failed:
        return None, failed
    try:
        new_shape = rebuild_shape(shape, maps.faces, replace)
    except _errors() as exc:
        return None, {i: f"rebuilding the shape failed: {_why(exc)}" for i in plans}
    return (new_shape, replace, plans), {}


def _breakers(faces: list[int], valid_with) -> set[int]:
    """The faces whose seams make the shape invalid, by bisection: ``valid_with(subset)``
    tells whether the shape is valid with ``subset`` seamed.  Groups found valid are
    kept seamed while the rest is searched; a single face that is not is a breaker."""
    good: set[int] = set()
    bad: set[int] = set()
    queue = [faces]
    while queue:
        group = queue.pop()
        if valid_with(good | set(group)):
            good |= set(group)
        elif len(group) == 1:
            bad |= set(group)
        else:
            mid = len(group) // 2
            queue += [group[mid:], group[:mid]]  # the first half is tried first
    return bad


def write_seams(
    shape: TopoDS_Shape,
    seams: dict[int, list[np.ndarray]],
    mode: str = "split",
    tolerance: float | None = None,
    input_valid: bool | None = None,
    area_check=None,
    memo: dict | None = None,
    on_excluded=None,
) -> WriteResult:
    """Write solved seams into a shape as edges.

    Parameters
    ----------
    shape : TopoDS_Shape
        The input shape (not modified).
    seams : dict
        ``{face_index: [polyline, ...]}``, face indices in ``TopExp.MapShapes_s`` order,
        each polyline an ``(n, 3)`` array running on the face from one of its two loops to
        the other (at tessellation accuracy).
    mode : {"split", "seam"}
        ``split`` cuts each seamed face into four-sided patches, ``seam`` keeps one face
        whose wire uses the seam edge twice.
    tolerance : float, optional
        How far the polylines may be from the surface and their ends from the loops;
        split points closer than this are merged. Default 1e-3 of the model size.
    input_valid : bool, optional
        Whether ``shape`` passes ``BRepCheck_Analyzer`` (checked here when not given).
    area_check : pipeseam.occ._area.AreaCheck, optional
        The model's area budget: a face whose write-back changes the area by more than
        its share fails like a face that cannot be built (default: only the 1e-4
        relative guard of each face).
    memo : dict, optional
        Cut fits and areas remembered across calls on the same ``shape`` (a retry that changes
        some seams fits only those again); default: across this call's attempts only.
    on_excluded : callable, optional
        Called with the indices of faces as soon as they are given up (kept unchanged)
        in this call, while the others are still being written: the pipeline starts
        solving them again from another start meanwhile.

    Returns
    -------
    WriteResult
        The new shape, one :class:`FaceWriteResult` per input face, and its validity.
    """
    if mode not in MODES:
        raise WriteBackError(f"mode must be one of {MODES}, got {mode!r}")
    try:
        tol = float(tolerance) if tolerance else default_tolerance(shape)
        maps = memo.get("maps") if memo is not None else None
        maps = maps if maps is not None else ShapeMaps(shape)
    except _errors() as exc:
        raise WriteBackError(f"not a usable shape: {_why(exc)}") from exc
    n_faces = maps.faces.Extent()
    notes: dict[int, str] = {}
    excluded: set[int] = set()
    built = None
    if input_valid is None:
        input_valid = bool(BRepCheck_Analyzer(shape).IsValid())
    valid = input_valid
    areas: dict[int, float] = {}  # input face areas, measured once over all attempts
    no_merge: set[int] = set()  # faces whose loops' arcs are not merged into one edge
    iso_extra: set[int] = set()  # faces whose extra cut ends on the isoline crossings
    free_before: list[int] = []  # counted once, when a combined shape is first invalid
    memo = {} if memo is None else memo  # cut fits and areas, the same in every attempt

    def valid_with(subset: set[int], planned: set[int]) -> bool:
        """Whether the shape is valid with only ``subset`` of the ``planned`` faces seamed
        (faces that fail on their own on the way are noted and left out)."""
        while True:
            trial, bad = _attempt(shape, maps, seams, mode, tol, excluded | (planned - subset),
                                  notes, areas, no_merge, iso_extra, memo, area_check)
            if trial is None:
                notes.update(bad)
                excluded.update(bad)
                subset = subset - set(bad)
                continue
            return not trial[1] or bool(BRepCheck_Analyzer(trial[0]).IsValid())

    told: set[int] = set()

    def tell() -> None:
        if on_excluded is not None and excluded - told:
            new = sorted(excluded - told)
            told.update(new)
            on_excluded(new)

    for _ in range(3 * len(seams) + 4):
        tell()
        try:
            built, failed = _attempt(shape, maps, seams, mode, tol, excluded, notes, areas,
                                     no_merge, iso_extra, memo, area_check)
        except _errors() as exc:  # a bug or an OCCT failure outside a face: keep them all
            built, failed = None, {i: f"write-back failed: {_why(exc)}" for i in seams if seams[i]}
            notes.update(failed)
            break
        if built is None:
            again = {i for i, why in failed.items() if mode == "split" and i not in iso_extra
                     and why.startswith(("write-back failed", "seam fit failed"))}
            if again:  # once more with the extra cut on the isoline crossings
                iso_extra |= again
                continue
            notes.update(failed)
            excluded |= set(failed)
            continue
        valid = bool(BRepCheck_Analyzer(built[0]).IsValid()) if built[1] else input_valid
        if not input_valid or valid:
            break
        planned = set(built[2])
        if not free_before:
            free_before.append(free_edge_count(shape))
        blamed = culprits(built[0], built[1], maps, planned, free_before[0])
        if blamed - no_merge:  # first try again with their loops' arcs left unmerged
            no_merge |= blamed
            continue
        if blamed:
            for idx in blamed:
                notes[idx] = ("write-back made the shape invalid around this face (a free or "
                              "unshared edge); face kept unchanged")
            excluded |= blamed
            continue
        if len(planned) == 1:  # a single face, and nothing else to blame: it is the cause
            idx = planned.pop()
            notes[idx] = "write-back made the shape invalid; face kept unchanged"
            excluded.add(idx)
            continue
        # nothing local to blame: bisect for the faces whose seams break the shape
        for idx in _breakers(sorted(planned), lambda sub, p=planned: valid_with(sub, p)):
            notes[idx] = ("write-back made the shape invalid (found by bisection); face kept "
                          "unchanged")
            excluded.add(idx)
    else:
        built = None
    if built is None:
        for i in seams:
            if seams[i] and i not in notes:
                notes[i] = "write-back failed: no consistent result"
    new_shape, replace, plans = built if built is not None else (shape, {}, {})
    if built is None:
        valid = input_valid
    if not valid and replace and input_valid:  # pragma: no cover - the loop ran out
        for idx in plans:
            notes[idx] = "write-back made the shape invalid; face kept unchanged"
        new_shape, replace, plans = shape, {}, {}
        valid = True
    out_faces = _index_map(new_shape, TopAbs_FACE)
    results = []
    for i in range(n_faces):
        new = replace.get(i + 1, [maps.faces.FindKey(i + 1)])
        res = FaceWriteResult(i, i not in notes, [out_faces.FindIndex(f) - 1 for f in new])
        res.note = notes.get(i, "" if i in seams and seams[i] else "no seam")
        if i in plans:
            parts = [p for c in plans[i].cuts if c.solved for p in c.pieces()]
            res.seam_edges = [p.edge for p in parts]
            try:
                res.deviation = max(cut_deviation(p.edge, p.points) for p in parts)
            except _errors():
                res.deviation = float("nan")
        results.append(res)
    return WriteResult(new_shape, results, valid)


def seam_edge(face: TopoDS_Face, polyline: np.ndarray, tol: float) -> TopoDS_Edge:
    """A seam edge on ``face``'s surface through a polyline, its ends on the face's loops.

    Parameters
    ----------
    face : TopoDS_Face
        A face with two loops.
    polyline : (n, 3) ndarray
        Points on the face, from one loop to the other.
    tol : float
        Allowed distance of the edge from the polyline.

    Returns
    -------
    TopoDS_Edge
        A new edge with a pcurve on the face's surface and a 3-D curve, starting exactly
        on one loop and ending exactly on the other (new vertices).
    """
    try:
        info = analyse_face(face)
        poly, ea, eb = orient_and_snap(info, polyline, tol)
        ends = []
        loops = info.loops + info.holes
        for lid, pos, t in (ea, eb):
            edge = loops[lid][pos]
            p = _edge_point(edge, t)
            ends.append((loop_uv(info, edge, t, np.zeros(2)), p))
        curve, length, _ = fit_cut(info, poly, ends[0][0], ends[1][0], ends[0][1], ends[1][1], tol)
        verts = []
        for _, p in ends:
            v = TopoDS_Vertex()
            BRep_Builder().MakeVertex(v, gp_Pnt(*map(float, p)), 1e-7)
            verts.append(v)
        return edge_from_pcurve(
            curve, info.surf, info.loc, verts[0], verts[1], curve.FirstParameter(), length, 1e-7
        )
    except (Standard_Failure, RuntimeError) as exc:
        raise WriteBackError(f"seam edge failed: {exc}") from exc
