"""Tessellation of B-rep faces with their true loop topology.

Each face is meshed by ``BRepMesh_IncrementalMesh``; the node lists of its
edges come from ``BRep_Tool.PolygonOnTriangulation_s``.  The native periodic
seam of a face (an edge that occurs in the face's wire both FORWARD and
REVERSED) is welded away, so a pipe face becomes a 2-loop annulus, and the
nodes of degenerated edges (cone apexes, sphere poles) are merged into one.
The loops are then read off the welded mesh's boundary and labelled with the
B-rep edges they consist of.  Nodes on shared edges and vertices get the same
model-wide id (``node_global``) in every face that uses them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import require
from ._pool import model_jobs, pool, slices
from .errors import BRepError
from .io import faces_of, to_topods

require("OCP", "cad")

from OCP.Bnd import Bnd_Box  # noqa: E402
from OCP.BRep import BRep_Tool  # noqa: E402
from OCP.BRepAdaptor import BRepAdaptor_Surface  # noqa: E402
from OCP.BRepBndLib import BRepBndLib  # noqa: E402
from OCP.BRepMesh import BRepMesh_IncrementalMesh  # noqa: E402
from OCP.GeomAbs import GeomAbs_SurfaceType  # noqa: E402
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FORWARD, TopAbs_REVERSED, TopAbs_VERTEX  # noqa: E402
from OCP.TopExp import TopExp, TopExp_Explorer  # noqa: E402
from OCP.TopLoc import TopLoc_Location  # noqa: E402
from OCP.TopoDS import TopoDS, TopoDS_Face, TopoDS_Shape  # noqa: E402
from OCP.TopTools import TopTools_IndexedMapOfShape  # noqa: E402

__all__ = [
    "DEFAULT_RELATIVE_DEFLECTION",
    "LoopInfo",
    "FaceMesh",
    "model_size",
    "tessellate",
    "surface_type_name",
]

#: Default linear deflection, relative to the model's bounding-box diagonal.
DEFAULT_RELATIVE_DEFLECTION = 1e-3

_SURFACE_NAMES = {
    GeomAbs_SurfaceType.GeomAbs_Plane: "plane",
    GeomAbs_SurfaceType.GeomAbs_Cylinder: "cylinder",
    GeomAbs_SurfaceType.GeomAbs_Cone: "cone",
    GeomAbs_SurfaceType.GeomAbs_Sphere: "sphere",
    GeomAbs_SurfaceType.GeomAbs_Torus: "torus",
    GeomAbs_SurfaceType.GeomAbs_BezierSurface: "bspline",
    GeomAbs_SurfaceType.GeomAbs_BSplineSurface: "bspline",
    GeomAbs_SurfaceType.GeomAbs_SurfaceOfRevolution: "revolution",
    GeomAbs_SurfaceType.GeomAbs_SurfaceOfExtrusion: "extrusion",
    GeomAbs_SurfaceType.GeomAbs_OffsetSurface: "offset",
}


@dataclass
class LoopInfo:
    """One boundary loop of a welded face mesh.

    Attributes
    ----------
    nodes : np.ndarray
        ``(k,)`` int, the loop's welded vertex indices as a closed cycle (the
        first node is not repeated), oriented as the face's boundary (the face
        lies to the left when looking along the outward normal).
    edges : list[int]
        Indices of the B-rep edges (``TopExp.MapShapes_s(shape, TopAbs_EDGE)``
        order, 0-based) forming the loop, in loop order; ``-1`` marks a run of
        boundary edges that lies on no B-rep edge polygon (should not happen).
    edge_nodes : list[np.ndarray]
        Welded node indices along each of those edges, in loop order; runs
        share their end nodes (``edge_nodes[i][-1] == edge_nodes[i+1][0]``).
    """

    nodes: np.ndarray
    edges: list[int]
    edge_nodes: list[np.ndarray]

    def perimeter(self, vertices: np.ndarray) -> float:
        """Length of the closed loop on ``vertices`` ``(n, 3)``."""
        p = vertices[self.nodes]
        return float(np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1).sum())


@dataclass
class FaceMesh:
    """The welded triangulation of one B-rep face.

    Attributes
    ----------
    index : int
        Face index (``TopExp.MapShapes_s(shape, TopAbs_FACE)`` order, 0-based).
    face : TopoDS_Face
        The face itself.
    surface_type : str
        ``"plane"``, ``"cylinder"``, ``"cone"``, ``"sphere"``, ``"torus"``,
        ``"bspline"``, ``"revolution"``, ``"extrusion"``, ``"offset"`` or ``"other"``.
    vertices : np.ndarray
        ``(n, 3)`` float64, welded vertex positions (model coordinates).
    faces : np.ndarray
        ``(m, 3)`` int64, triangles wound along the face's outward normal
        (REVERSED faces flipped).
    uv : np.ndarray
        ``(n, 2)`` surface parameters; for welded seam nodes those of the
        FORWARD use of the seam edge.
    loops : list[LoopInfo]
        The boundary loops of the welded mesh.
    native_seam_edges : list[int]
        B-rep edges used twice (FORWARD and REVERSED) in the face's wires.
    node_global : np.ndarray
        ``(n,)`` int64, model-wide node ids: equal for nodes on the same B-rep
        vertex, or at the same position of the same B-rep edge's polygon, in
        every face; unique for interior nodes.
    seam_nodes : list[np.ndarray]
        Welded node indices along each native seam edge (same order as
        ``native_seam_edges``), in the edge's parameter order.
    reversed : bool
        The face is REVERSED in the shape (its triangles were flipped).
    error : str or None
        Why the face has an empty mesh (triangulation failed), else ``None``.
    warnings : list[str]
        Oddities that did not prevent a mesh (unmatched seam, non-manifold edges).
    """

    index: int
    face: TopoDS_Face
    surface_type: str
    vertices: np.ndarray
    faces: np.ndarray
    uv: np.ndarray
    loops: list[LoopInfo]
    native_seam_edges: list[int]
    node_global: np.ndarray
    seam_nodes: list[np.ndarray] = field(default_factory=list)
    reversed: bool = False
    error: str | None = None
    warnings: list[str] = field(default_factory=list)

    @property
    def is_empty(self) -> bool:
        """No triangles (see :attr:`error`)."""
        return len(self.faces) == 0

    def n_edges(self) -> int:
        """Number of distinct (undirected) mesh edges."""
        if self.is_empty:
            return 0
        e = np.sort(self.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        return len(np.unique(e[:, 0] * (int(e.max(initial=0)) + 1) + e[:, 1]))

    def euler_characteristic(self) -> int:
        """``V - E + F`` of the welded mesh (0 for an annulus, 1 for a disk)."""
        return len(self.vertices) - self.n_edges() + len(self.faces)


#: Surface types whose parameter lines may not be lines of curvature of a pipe (sweeps
#: with a varying radius along a bend): their derivatives go to the core's axis field.
PARAMETRIC_TYPES = ("bspline", "offset", "other")


def surface_derivatives(fm: FaceMesh) -> tuple[np.ndarray, np.ndarray] | None:
    """dS/du and dS/dv of ``fm``'s surface at its vertices' ``uv`` (for the core's
    :func:`pipeseam.axis_field.parametric_axis`); None for the surface types whose
    parameter lines are lines of curvature anyway (planes, cylinders, cones, spheres,
    tori, revolutions, extrusions), or when the ``uv`` do not give back the vertices
    (within a tenth of the mean loop spacing: not the face's own parameters)."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.gp import gp_Pnt, gp_Vec

    if fm.surface_type not in PARAMETRIC_TYPES or fm.uv is None \
            or len(fm.uv) != len(fm.vertices) or not len(fm.vertices):
        return None
    surf = BRepAdaptor_Surface(fm.face)
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
    n = len(fm.uv)
    out = np.empty((n, 9))
    for i, (u, v) in enumerate(fm.uv.tolist()):
        surf.D1(u, v, p, du, dv)
        out[i] = (p.X(), p.Y(), p.Z(), du.X(), du.Y(), du.Z(), dv.X(), dv.Y(), dv.Z())
    F = fm.faces
    edge = np.linalg.norm(fm.vertices[F[:, 0]] - fm.vertices[F[:, 1]], axis=1)
    if float(np.linalg.norm(out[:, :3] - fm.vertices, axis=1).max()) > 0.1 * float(edge.mean()):
        return None
    return out[:, 3:6], out[:, 6:9]


def surface_type_name(face: TopoDS_Face) -> str:
    """The surface type of ``face`` as a short name (see :class:`FaceMesh`)."""
    return _SURFACE_NAMES.get(BRepAdaptor_Surface(face).GetType(), "other")


def model_size(shape: TopoDS_Shape) -> float:
    """Bounding-box diagonal of ``shape`` (0.0 for a void box), from its geometry, not
    from a triangulation it may carry (so it does not depend on earlier meshing)."""
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, False)  # geometry only: the same with or without a mesh
    if box.IsVoid():
        return 0.0
    xmin, ymin, zmin, xmax, ymax, zmax = box.Get()
    return float(np.linalg.norm([xmax - xmin, ymax - ymin, zmax - zmin]))


def part_size(shape: TopoDS_Shape) -> float:
    """The largest bounding-box diagonal among the shape's solids (its shells when it has
    no solids, the whole shape when it has neither).

    The scale of the default tolerances: in a plant model whose parts lie far apart,
    the model's own diagonal can exceed a pipe's radius many times; a part's does not.
    For one solid it is :func:`model_size`.
    """
    from OCP.TopAbs import TopAbs_SHELL, TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer

    for kind in (TopAbs_SOLID, TopAbs_SHELL):
        sizes = []
        exp = TopExp_Explorer(shape, kind)
        while exp.More():
            sizes.append(model_size(exp.Current()))
            exp.Next()
        if sizes:
            return max(sizes)
    return model_size(shape)


def _empty(index: int, face: TopoDS_Face, stype: str, reason: str) -> FaceMesh:
    return FaceMesh(
        index=index,
        face=face,
        surface_type=stype,
        vertices=np.zeros((0, 3)),
        faces=np.zeros((0, 3), dtype=np.int64),
        uv=np.zeros((0, 2)),
        loops=[],
        native_seam_edges=[],
        node_global=np.zeros(0, dtype=np.int64),
        reversed=face.Orientation() == TopAbs_REVERSED,
        error=reason,
    )


def _poly_nodes(edge, tri, loc) -> np.ndarray | None:
    poly = BRep_Tool.PolygonOnTriangulation_s(edge, tri, loc)
    if poly is None:
        return None
    return np.array([poly.Node(k) for k in range(1, poly.NbNodes() + 1)], dtype=np.int64) - 1


def _resolve(remap: np.ndarray) -> np.ndarray:
    """Follow ``remap`` chains to their roots."""
    while True:
        nxt = remap[remap]
        if np.array_equal(nxt, remap):
            return remap
        remap = nxt


def _chain_loops(tris: np.ndarray, labels: dict[tuple[int, int], int]) -> tuple[list, int, int]:
    """Boundary cycles of a triangle mesh, as lists of nodes; also the number
    of non-manifold edges (used by more than two triangles) and of chains
    that did not close."""
    half = tris[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    und = np.sort(half, axis=1)
    key = und[:, 0] * (int(tris.max(initial=0)) + 1) + und[:, 1]  # 1-D: faster than rows
    _, inv, counts = np.unique(key, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    n_nonmanifold = int((counts > 2).sum())
    bnd = half[counts[inv] == 1]
    out: dict[int, list[int]] = {}
    for a, b in bnd:
        out.setdefault(int(a), []).append(int(b))
    used: set[tuple[int, int]] = set()
    cycles = []
    n_open = 0
    for a0, b0 in bnd:
        a0, b0 = int(a0), int(b0)
        if (a0, b0) in used:
            continue
        cyc = [a0]
        used.add((a0, b0))
        a, b = a0, b0
        while b != a0:
            cyc.append(b)
            cands = [c for c in out.get(b, []) if (b, c) not in used]
            if not cands:
                n_open += 1  # open chain: should not happen on a valid mesh
                break
            lab = labels.get((min(a, b), max(a, b)), -1)
            same = [c for c in cands if labels.get((min(b, c), max(b, c)), -2) == lab]
            c = (same or cands)[0]
            used.add((b, c))
            a, b = b, c
        cycles.append(cyc)
    return cycles, n_nonmanifold, n_open


def _label_loop(cyc: list[int], labels: dict, starts: dict[int, set[int]]) -> LoopInfo:
    """Split a node cycle into runs of equal B-rep edge label."""
    k = len(cyc)
    lab = [labels.get((min(cyc[i], cyc[(i + 1) % k]), max(cyc[i], cyc[(i + 1) % k])), -1)
           for i in range(k)]
    changes = [i for i in range(k) if lab[i] != lab[i - 1]]
    if changes:
        r = changes[0]
    else:  # one closed edge: start at its polygon's first node if it is on the loop
        r = next((i for i, n in enumerate(cyc) if n in starts.get(lab[0], ())), 0)
    cyc = cyc[r:] + cyc[:r]
    lab = lab[r:] + lab[:r]
    edges: list[int] = []
    edge_nodes: list[np.ndarray] = []
    i = 0
    while i < k:
        j = i
        while j + 1 < k and lab[j + 1] == lab[i]:
            j += 1
        edges.append(int(lab[i]))
        run = [cyc[m % k] for m in range(i, j + 2)]
        edge_nodes.append(np.array(run, dtype=np.int64))
        i = j + 1
    return LoopInfo(nodes=np.array(cyc, dtype=np.int64), edges=edges, edge_nodes=edge_nodes)


def _mesh_face(index, face, edge_map, vert_map) -> FaceMesh:
    """The welded mesh of one face on its own (node ids numbered within the face)."""
    fm, keys = _mesh_face_local(index, face, edge_map, vert_map)
    if not fm.is_empty:
        fm.node_global = _global_ids([keys])[0]
    return fm


#: Node key kinds (first column of :func:`_mesh_face_local`'s keys).
_ON_VERTEX, _ON_EDGE, _INTERIOR = 0, 1, 2


def _global_ids(keys: list[np.ndarray]) -> list[np.ndarray]:
    """Model-wide node ids from every face's node keys (one id per distinct key),
    numbered in order of first appearance, face by face, node by node."""
    if not keys or sum(len(k) for k in keys) == 0:
        return [np.zeros(0, dtype=np.int64) for _ in keys]
    allk = np.vstack([k.reshape(-1, 3) for k in keys]).astype(np.int64) + [0, 1, 1]
    code = (allk[:, 0] << 60) | (allk[:, 1] << 30) | allk[:, 2]
    _, first, inverse = np.unique(code, return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    ids = rank[inverse.reshape(-1)]
    return np.split(ids, np.cumsum([len(k) for k in keys])[:-1])


def _mesh_face_local(index, face, edge_map, vert_map) -> tuple[FaceMesh, list]:
    """The welded mesh of one face and its nodes' keys, without model-wide ids (so
    faces can be meshed in any order, in any process)."""
    stype = surface_type_name(face)
    loc = TopLoc_Location()
    tri = BRep_Tool.Triangulation_s(face, loc)
    if tri is None or tri.NbTriangles() == 0:
        return _empty(index, face, stype, "the face could not be triangulated by BRepMesh"), \
            np.zeros((0, 3), dtype=np.int64)
    n = tri.NbNodes()
    pts = np.array([tri.Node(i).Coord() for i in range(1, n + 1)], dtype=float).reshape(n, 3)
    if not loc.IsIdentity():  # the location's 3 x 4 matrix (scale included)
        trsf = loc.Transformation()
        m = np.array([[trsf.Value(r, c) for c in range(1, 5)] for r in range(1, 4)])
        pts = pts @ m[:, :3].T + m[:, 3]
    uv = np.zeros((n, 2))
    if tri.HasUVNodes():
        uv = np.array([tri.UVNode(i).Coord() for i in range(1, n + 1)], dtype=float).reshape(n, 2)
    tris = np.array([tri.Triangle(i + 1).Get() for i in range(tri.NbTriangles())],
                    dtype=np.int64) - 1
    rev = face.Orientation() == TopAbs_REVERSED
    if rev:
        tris = tris[:, [0, 2, 1]]
    warnings: list[str] = []

    # edge uses of the face: index -> list of (orientation, nodes, edge)
    uses: dict[int, list] = {}
    degenerate: list[np.ndarray] = []
    ex = TopExp_Explorer(face, TopAbs_EDGE)
    while ex.More():
        edge = TopoDS.Edge_s(ex.Current())
        ex.Next()
        eidx = edge_map.FindIndex(edge) - 1
        nodes = _poly_nodes(edge, tri, loc)
        if nodes is None:
            if not BRep_Tool.Degenerated_s(edge):
                warnings.append(f"edge {eidx} has no polygon on the face's triangulation")
            continue
        if BRep_Tool.Degenerated_s(edge):
            degenerate.append(nodes)
            continue
        uses.setdefault(eidx, []).append((edge.Orientation(), nodes, edge))

    remap = np.arange(n)
    seams: list[int] = []
    for eidx, lst in uses.items():
        fwd = [u for u in lst if u[0] == TopAbs_FORWARD]
        bwd = [u for u in lst if u[0] == TopAbs_REVERSED]
        if not (fwd and bwd):
            continue
        a, b = fwd[0][1], bwd[0][1]
        if len(a) != len(b):
            warnings.append(f"native seam edge {eidx}: the two uses have {len(a)} and "
                            f"{len(b)} nodes; not welded")
            continue
        gap = np.linalg.norm(pts[a] - pts[b], axis=1).max()
        tol = 1e-6 * max(1.0, float(np.abs(pts[a]).max()))
        if gap > tol:  # the two node lists should match index for index
            if np.linalg.norm(pts[a] - pts[b[::-1]], axis=1).max() <= tol:
                b = b[::-1]
            else:
                warnings.append(f"native seam edge {eidx}: the two uses do not coincide "
                                f"(gap {gap:.3g}); not welded")
                continue
        remap[b] = a
        seams.append(eidx)
    for nodes in degenerate:
        remap[nodes] = nodes[0]
    remap = _resolve(remap)

    tw = remap[tris]
    keep = (tw[:, 0] != tw[:, 1]) & (tw[:, 1] != tw[:, 2]) & (tw[:, 2] != tw[:, 0])
    tw = tw[keep]
    if len(tw) == 0:
        return _empty(index, face, stype, "the triangulation is degenerate after welding"), \
            np.zeros((0, 3), dtype=np.int64)
    used = np.unique(tw)
    new = -np.ones(n, dtype=np.int64)
    new[used] = np.arange(len(used))
    tw = new[tw]
    verts, uvw = pts[used], uv[used]

    def welded(nodes: np.ndarray) -> np.ndarray:
        return new[remap[nodes]]

    # labels of boundary mesh edges by B-rep edge; global ids
    labels: dict[tuple[int, int], int] = {}
    starts: dict[int, set[int]] = {}
    # each node's key: (_ON_VERTEX, vertex), (_ON_EDGE, edge, position), or interior
    keys = np.c_[np.full(len(used), _INTERIOR), np.full(len(used), index), np.arange(len(used))]
    for eidx, lst in uses.items():
        for orient, nodes, edge in lst:
            w = welded(nodes)
            if eidx not in seams:
                for x, y in zip(w[:-1].tolist(), w[1:].tolist(), strict=True):
                    labels[(min(x, y), max(x, y))] = eidx
                starts.setdefault(eidx, set()).add(int(w[0]))
            if eidx in seams and orient == TopAbs_REVERSED:
                continue
            ends = _edge_vertices(edge, vert_map, pts[nodes[0]], pts[nodes[-1]])
            for pos, node in enumerate(w):
                if node < 0:
                    continue
                if pos == 0 or pos == len(w) - 1:
                    keys[node] = (_ON_VERTEX, ends[0 if pos == 0 else 1], 0)
                elif keys[node, 0] != _ON_VERTEX:
                    keys[node] = (_ON_EDGE, eidx, pos)
    cycles, n_nonmanifold, n_open = _chain_loops(tw, labels)
    if n_nonmanifold:
        warnings.append(f"{n_nonmanifold} non-manifold mesh edges")
    if n_open:
        warnings.append(f"{n_open} boundary chain(s) do not close")
    loops = [_label_loop(c, labels, starts) for c in cycles]
    for lp in loops:
        if -1 in lp.edges:
            warnings.append("a boundary loop has mesh edges on no B-rep edge polygon")
    seam_nodes = [welded(next(u[1] for u in uses[e] if u[0] == TopAbs_FORWARD)) for e in seams]
    return FaceMesh(
        index=index,
        face=face,
        surface_type=stype,
        vertices=verts,
        faces=tw,
        uv=uvw,
        loops=loops,
        native_seam_edges=seams,
        node_global=np.zeros(0, dtype=np.int64),
        seam_nodes=seam_nodes,
        reversed=rev,
        warnings=warnings,
    ), keys


def _edge_vertices(edge, vert_map, p_first: np.ndarray, p_last: np.ndarray) -> tuple[int, int]:
    """Vertex indices at the first and last node of the edge's polygon."""
    e = edge.Oriented(TopAbs_FORWARD)
    v1 = TopExp.FirstVertex_s(TopoDS.Edge_s(e), False)
    v2 = TopExp.LastVertex_s(TopoDS.Edge_s(e), False)
    i1, i2 = vert_map.FindIndex(v1) - 1, vert_map.FindIndex(v2) - 1
    q1 = BRep_Tool.Pnt_s(v1)
    q1 = np.array([q1.X(), q1.Y(), q1.Z()])
    if np.linalg.norm(q1 - p_first) > np.linalg.norm(q1 - p_last):
        i1, i2 = i2, i1
    return i1, i2


def tessellate(
    shape,
    linear_deflection: float | None = None,
    angular_deflection: float = 0.3,
    jobs: int = 1,
) -> list[FaceMesh]:
    """Mesh every face of ``shape`` and return the welded face meshes.

    Parameters
    ----------
    shape : TopoDS_Shape or CadQuery/build123d object
        The model (converted with :func:`pipeseam.occ.io.to_topods`).
    linear_deflection : float, optional
        Chordal tolerance of ``BRepMesh_IncrementalMesh`` in model units.
        Default: ``DEFAULT_RELATIVE_DEFLECTION`` (1e-3) times the largest solid's
        bounding-box diagonal (:func:`part_size`).
    angular_deflection : float
        Angular tolerance in radians (0.3 gives about 21 segments per circle).
    jobs : int
        Processes that read the faces' triangulations (forked; the same result).

    Returns
    -------
    list[FaceMesh]
        One entry per face, in ``faces_of(shape)`` order; faces that could not
        be meshed have an empty mesh and ``error`` set.

    Notes
    -----
    The shape's existing triangulation is removed (``BRepTools.Clean_s``) and
    replaced (``BRepMesh`` is run with the given tolerances, in parallel); this
    changes the triangulation stored in the input's faces too.
    """
    shape = to_topods(shape)
    faces = faces_of(shape)
    if not faces:
        raise BRepError("the shape has no faces")
    size = part_size(shape)
    if linear_deflection is None:
        linear_deflection = DEFAULT_RELATIVE_DEFLECTION * (size if size > 0 else 1.0)
    if not (linear_deflection > 0 and angular_deflection > 0):
        raise BRepError("linear and angular deflection must be positive")
    from OCP.BRepTools import BRepTools

    BRepTools.Clean_s(shape)
    BRepMesh_IncrementalMesh(shape, float(linear_deflection), False, float(angular_deflection),
                             True)
    edge_map = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, edge_map)
    vert_map = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_VERTEX, vert_map)
    chunks = slices(len(faces), model_jobs(jobs, len(faces)))
    # the faces' meshes in slices side by side (forked workers: the triangulations are
    # in their memory), their model-wide node ids here, in face order
    with pool(jobs, (faces, edge_map, vert_map, len(chunks) > 1), len(chunks)) as workers:
        futs = [workers.submit(_mesh_slice, lo, hi) for lo, hi in chunks]
        local = [r for f in futs for r in f.result()]
    ids = _global_ids([keys if not fm.is_empty else keys[:0] for fm, keys in local])
    out = []
    for face, (fm, _), node_global in zip(faces, local, ids, strict=True):
        fm.face = face
        if not fm.is_empty:
            fm.node_global = node_global
        out.append(fm)
    return out


def _mesh_slice(ctx, lo: int, hi: int) -> list[tuple[FaceMesh, list]]:
    """:func:`_mesh_face_local` of faces ``lo:hi`` (a pool task; in a worker the
    OCCT face is left out of the result, the caller has it)."""
    faces, edge_map, vert_map, forked = ctx
    out = []
    for i in range(lo, hi):
        face = faces[i]
        try:
            fm, keys = _mesh_face_local(i, face, edge_map, vert_map)
        except Exception as exc:  # OCCT failures on odd faces: keep the face, say why
            fm = _empty(i, face, surface_type_name(face), f"tessellation failed: {exc}")
            keys = np.zeros((0, 3), dtype=np.int64)
        if forked:
            fm.face = None
        out.append((fm, keys))
    return out
