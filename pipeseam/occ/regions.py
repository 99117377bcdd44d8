"""Pipe surfaces written as several faces: merging them into one face per surface.

Most CAD systems other than OCCT (SolidWorks, CATIA, Inventor, NX) write a full
cylinder, cone, torus or revolved surface as two or more faces split along axial
lines.  None of those half faces is a pipe face on its own (one wire, four edges),
so they are merged first: :func:`merge_split_surfaces` runs
``ShapeUpgrade_UnifySameDomain`` on the shape, which joins faces that lie on the
same surface (the geometry stays exact) and records in its history which input
face went into which merged face.  Edges between two planar faces are kept, so
planar faces the user split stay as they are.  The pipeline then seams the
merged shape, and the report gives every input face its *region* (the merged face
it belongs to).

:func:`spans_full_period` is the test the real-model benchmark uses for "a pipe
surface": a non-planar face whose parameter range covers a full period in exactly
one direction.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..errors import require

require("OCP", "cad")

from OCP.BRep import BRep_Tool  # noqa: E402
from OCP.BRepAdaptor import BRepAdaptor_Surface  # noqa: E402
from OCP.BRepCheck import BRepCheck_Analyzer  # noqa: E402
from OCP.BRepTools import BRepTools  # noqa: E402
from OCP.GeomAbs import GeomAbs_SurfaceType  # noqa: E402
from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain  # noqa: E402
from OCP.Standard import Standard_Failure  # noqa: E402
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE  # noqa: E402
from OCP.TopExp import TopExp, TopExp_Explorer  # noqa: E402
from OCP.TopoDS import TopoDS, TopoDS_Shape  # noqa: E402
from OCP.TopTools import (  # noqa: E402
    TopTools_IndexedMapOfShape,
    TopTools_MapOfShape,
)

from .io import make_compound  # noqa: E402

__all__ = ["Merge", "PIPE_SURFACE_TYPES", "expand_report", "merge_same_surface",
           "merge_split_surfaces", "pipe_surfaces", "spans_full_period"]

_T = GeomAbs_SurfaceType
#: Surface kinds a pipe surface can have (a plane cannot; a sphere zone between two
#: parallels can, a whole sphere or a cap cannot: see :func:`spans_full_period`).
PIPE_SURFACE_TYPES = {
    _T.GeomAbs_Cylinder: "cylinder",
    _T.GeomAbs_Cone: "cone",
    _T.GeomAbs_Torus: "torus",
    _T.GeomAbs_Sphere: "sphere",
    _T.GeomAbs_SurfaceOfRevolution: "revolution",
    _T.GeomAbs_BSplineSurface: "bspline",
    _T.GeomAbs_BezierSurface: "bspline",
    _T.GeomAbs_SurfaceOfExtrusion: "extrusion",
    _T.GeomAbs_OffsetSurface: "offset",
}


@dataclass
class Merge:
    """The outcome of :func:`merge_split_surfaces`.

    Attributes
    ----------
    shape : TopoDS_Shape
        The merged shape (the input itself when nothing was merged).
    region_of : list[int]
        For every input face (``TopExp.MapShapes_s`` order, 0-based), the index of
        the face of ``shape`` it is part of.
    members : list[list[int]]
        For every face of ``shape``, the input faces it consists of.
    note : str
        Why nothing was merged, when merging was refused.
    """

    shape: TopoDS_Shape
    region_of: list[int]
    members: list[list[int]] = field(default_factory=list)
    note: str = ""

    @property
    def merged(self) -> bool:
        """Whether any two input faces became one."""
        return any(len(m) > 1 for m in self.members)


def _face_map(shape: TopoDS_Shape) -> TopTools_IndexedMapOfShape:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, m)
    return m


def _identity(shape: TopoDS_Shape, n: int, note: str = "") -> Merge:
    return Merge(shape, list(range(n)), [[i] for i in range(n)], note)


def _is_plane(face) -> bool:
    return BRepAdaptor_Surface(TopoDS.Face_s(face)).GetType() == _T.GeomAbs_Plane


def _planar_edges(faces: TopTools_IndexedMapOfShape) -> TopTools_MapOfShape:
    """Edges whose faces are all planar: kept, so planar faces are never merged."""
    planar, curved = TopTools_IndexedMapOfShape(), TopTools_IndexedMapOfShape()
    for i in range(1, faces.Extent() + 1):  # the edges of planar and of other faces
        face = faces.FindKey(i)
        TopExp.MapShapes_s(face, TopAbs_EDGE, planar if _is_plane(face) else curved)
    keep = TopTools_MapOfShape()
    for i in range(1, planar.Extent() + 1):
        if not curved.Contains(planar.FindKey(i)):
            keep.Add(planar.FindKey(i))
    return keep


def _add_shared_edges(keep: TopTools_MapOfShape, faces: list) -> None:
    """Add to ``keep`` the edges that two of ``faces`` share."""
    seen = TopTools_IndexedMapOfShape()
    for f in faces:
        fe = TopTools_IndexedMapOfShape()
        TopExp.MapShapes_s(f, TopAbs_EDGE, fe)
        for j in range(1, fe.Extent() + 1):
            e = fe.FindKey(j)
            if seen.Contains(e):
                keep.Add(e)
            else:
                seen.Add(e)


def merge_split_surfaces(shape: TopoDS_Shape, area_check=None,
                         input_valid: bool | Callable[[], bool] | None = None) -> Merge:
    """Merge the faces of ``shape`` that lie on one non-planar surface, then the B-spline
    strips that are exact segments of one periodic surface
    (:func:`pipeseam.occ.bspline_merge.merge_bspline_strips`: each half of a swept tube
    on its own B-spline surface, as other CAD systems write them).

    Parameters and result: as :func:`merge_same_surface`; ``input_valid`` may also be a
    function that tells it (asked only when a merge needs it).
    """
    from .bspline_merge import merge_bspline_strips

    m = merge_same_surface(shape, area_check, input_valid)
    try:
        b = merge_bspline_strips(m.shape, input_valid=None if m.merged else input_valid)
    except Exception:  # noqa: BLE001 - an OCCT failure there must not lose the model
        return m
    if all(len(x) <= 1 for x in b.members):
        return m
    region_of = [b.region_of[k] for k in m.region_of]
    members: list[list[int]] = [[] for _ in b.members]
    for i, k in enumerate(region_of):
        members[k].append(i)
    return Merge(b.shape, region_of, members, m.note)


def merge_same_surface(shape: TopoDS_Shape, area_check=None,
                       input_valid: bool | Callable[[], bool] | None = None) -> Merge:
    """Merge the faces of ``shape`` that lie on one non-planar surface.

    Parameters
    ----------
    shape : TopoDS_Shape
        The model.
    area_check : callable, optional
        ``area_check(a, b) -> bool``: whether two shapes have the same area, called
        with the merged input faces and the faces they became; the merge is refused
        (the input returned) when it is False, or when the merged shape is invalid
        while the input is valid.
    input_valid : bool or callable, optional
        Whether ``shape`` passes ``BRepCheck_Analyzer`` (or a function that tells it;
        checked here when not given).

    Returns
    -------
    Merge
    """
    before = _face_map(shape)
    n = before.Extent()
    if n < 2:
        return _identity(shape, n)
    keep = _planar_edges(before)
    for _ in range(2):  # the second pass keeps apart what did not become a pipe surface
        try:
            usd = ShapeUpgrade_UnifySameDomain(shape, True, True, False)
            usd.SetSafeInputMode(True)
            usd.KeepShapes(keep)
            usd.Build()
            merged = usd.Shape()
            hist = usd.History()
        except Standard_Failure as exc:  # pragma: no cover - OCCT refused the shape
            return _identity(shape, n, f"merging faces on one surface failed: {exc}")
        after = _face_map(merged)
        if after.Extent() == n:
            return _identity(shape, n)
        region_of = []
        for i in range(1, n + 1):
            f = before.FindKey(i)
            mods = list(hist.Modified(f)) if hist.IsSupportedType_s(f) else []
            k = after.FindIndex(mods[0] if mods else f)
            if k == 0:
                return _identity(shape, n, f"merging faces on one surface lost face {i - 1}")
            region_of.append(k - 1)
        members: list[list[int]] = [[] for _ in range(after.Extent())]
        for i, k in enumerate(region_of):
            members[k].append(i)
        # a merge is kept only where it makes a pipe surface (two half cylinders); quarter
        # tori that would close into a whole torus, or fillet strips, stay as they are
        undo = [m for k, m in enumerate(members)
                if len(m) > 1 and not spans_full_period(after.FindKey(k + 1))]
        if not undo:
            break
        for m in undo:
            _add_shared_edges(keep, [before.FindKey(i + 1) for i in m])
    if input_valid is None:
        input_valid = bool(BRepCheck_Analyzer(shape).IsValid())
    elif callable(input_valid):
        input_valid = bool(input_valid())
    if input_valid and not BRepCheck_Analyzer(merged).IsValid():
        return _identity(shape, n, "merging faces on one surface gave an invalid shape")
    joined = [k for k, m in enumerate(members) if len(m) > 1]
    old_faces = make_compound([before.FindKey(i + 1) for k in joined for i in members[k]])
    new_faces = make_compound([after.FindKey(k + 1) for k in joined])
    if area_check is not None and not area_check(old_faces, new_faces):
        return _identity(shape, n, "merging faces on one surface changed the area")
    return Merge(merged, region_of, members)


def _boundary_loops(face) -> int:
    """Closed chains of the face's boundary edges, leaving out native seams (edges used
    twice) and degenerated edges (cone apexes): components of the vertex-edge graph."""
    edges = []
    exp = TopExp_Explorer(face, TopAbs_EDGE)
    while exp.More():
        edges.append(TopoDS.Edge_s(exp.Current()))
        exp.Next()
    verts = TopTools_IndexedMapOfShape()
    parent: list[int] = []

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    used = set()
    for e in edges:
        if BRep_Tool.Degenerated_s(e) or sum(o.IsSame(e) for o in edges) > 1:
            continue
        ends = []
        for v in (TopExp.FirstVertex_s(e), TopExp.LastVertex_s(e)):
            k = verts.Add(v) - 1
            while len(parent) <= k:
                parent.append(len(parent))
            ends.append(k)
        used.update(ends)
        parent[find(ends[0])] = find(ends[1])
    return len({find(k) for k in used})


def spans_full_period(face) -> bool:
    """Whether a face is a pipe surface by its parameters: a pipe-capable surface kind
    whose face covers a full period (or the closed range) in exactly one direction and
    whose boundary, native seams left out, has at least two loops (a cone closing to its
    apex is a disc, a thread's helical band has one loop: neither is a tube)."""
    face = TopoDS.Face_s(face)
    ad = BRepAdaptor_Surface(face)
    if ad.GetType() not in PIPE_SURFACE_TYPES:
        return False
    if _boundary_loops(face) < 2:
        return False
    umin, umax, vmin, vmax = BRepTools.UVBounds_s(face)
    full = []
    for closed, periodic, period, lo, hi, span in (
        (ad.IsUClosed(), ad.IsUPeriodic(), ad.UPeriod, ad.FirstUParameter(),
         ad.LastUParameter(), umax - umin),
        (ad.IsVClosed(), ad.IsVPeriodic(), ad.VPeriod, ad.FirstVParameter(),
         ad.LastVParameter(), vmax - vmin),
    ):
        if periodic:
            whole = period()
        elif closed:
            whole = hi - lo
        else:
            full.append(False)
            continue
        full.append(span >= whole * (1 - 1e-6))
    return sum(full) == 1


def expand_report(report: dict, merge: Merge, input_returned: bool = False) -> dict:
    """The pipeline's report on the merged shape, given back per *input* face.

    Every input face gets the entry of the merged face it is part of, with its own
    ``index``, its ``region`` (the merged face's index) and, for a merged surface,
    ``region_faces`` (the input faces of that surface).  Groups list input faces.
    ``input_returned``: the output is the unmerged input, so each face is its own
    output face.
    """
    import copy

    entries = report["faces"]
    faces = []
    for i, k in enumerate(merge.region_of):
        e = copy.deepcopy(entries[k])
        e["index"], e["region"] = i, k
        if len(merge.members[k]) > 1:
            e["region_faces"] = list(merge.members[k])
        if input_returned:  # each input face is its own output face
            e["output_faces"] = [i]
        faces.append(e)
    for g in report.get("groups", []):
        g["faces"] = sorted(j for k in g["faces"] for j in merge.members[k])
        g["unseamed"] = [{**u, "face": j} for u in g.get("unseamed", [])
                         for j in merge.members[u["face"]]]
    report["faces"] = faces
    report["regions"] = [{"region": k, "faces": m, "role": entries[k]["role"]}
                         for k, m in enumerate(merge.members) if len(m) > 1]
    if merge.note:
        report["regions_note"] = merge.note
    return report


def pipe_surfaces(shape: TopoDS_Shape) -> list[list[int]]:
    """The pipe surfaces a person sees in ``shape``, as lists of input face indices.

    The measure of the real-model benchmark, independent of the pipeline's own
    recognition: faces on one surface merged by a plain
    ``ShapeUpgrade_UnifySameDomain``, then those merged faces that pass
    :func:`spans_full_period`.
    """
    before = _face_map(shape)
    usd = ShapeUpgrade_UnifySameDomain(shape, True, True, False)
    usd.SetSafeInputMode(True)
    usd.Build()
    hist, after = usd.History(), _face_map(usd.Shape())
    groups: dict[int, list[int]] = {}
    for i in range(1, before.Extent() + 1):
        f = before.FindKey(i)
        mods = list(hist.Modified(f)) if hist.IsSupportedType_s(f) else []
        k = after.FindIndex(mods[0] if mods else f)
        groups.setdefault(k, []).append(i - 1)
    return [m for k, m in sorted(groups.items()) if k and spans_full_period(after.FindKey(k))]
