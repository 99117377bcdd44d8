"""Pipe regions made of strips on different surfaces.

Some CAD systems write a tube as several faces on *different* surfaces: a B-spline
tube as strips, a duct of obround section as four cylinders.  No merging can make
them one face.  :func:`find_strip_regions` recognises such a *strip region*: faces
that are not pipes on their own, joined along shared edges across which the surface
is tangent-continuous, whose union is an annulus between two loops that passes the
tube test of :mod:`pipeseam.occ.classify`.

The strips' shared edges that run from one loop to the other (*split edges*) are
then measured against the axis field solved on the union (:func:`measure_split_edges`):
a split edge whose circumferential drift, over the local radius, stays within the
spread tolerance is a theta-isoline already, so the region is seamed by it as it is
(each strip is a four-sided patch between two split edges).  Regions whose split
edges are not axial are reported, not cut.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import MeshError, SeamError
from .classify import FaceRole, classify_face, vertex_normals
from .tessellate import FaceMesh, LoopInfo

__all__ = ["StripRegion", "find_strip_regions", "measure_split_edges"]

#: Largest angle, in degrees, between the two faces' normals along a shared edge for
#: the surface to count as tangent-continuous there.
KINK_DEG = 2.0
#: Largest theta spread, in degrees, of a split edge that counts as a theta-isoline.
SPREAD_DEG = 2.0


@dataclass
class StripRegion:
    """A pipe made of several faces on different surfaces.

    Attributes
    ----------
    faces : list[int]
        The faces (indices into the face meshes).
    mesh : FaceMesh
        Their union: one welded annulus, its loops those of the union.
    split_edges : dict[int, np.ndarray]
        B-rep edges shared by two of the faces and running from one loop of the union
        to the other, with their nodes (indices into ``mesh.vertices``) in order.
    role : FaceRole
        The tube test on the union.
    evidence : dict
        Measurements (filled in by :func:`measure_split_edges`).
    """

    faces: list[int]
    mesh: FaceMesh
    split_edges: dict[int, np.ndarray]
    role: FaceRole
    evidence: dict = field(default_factory=dict)


def _normals_at(fm: FaceMesh, nodes: np.ndarray) -> np.ndarray:
    """Exact unit surface normals of the face at mesh nodes (from their ``uv``)."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.gp import gp_Pnt, gp_Vec

    ad = BRepAdaptor_Surface(fm.face)
    out = np.empty((len(nodes), 3))
    for k, n in enumerate(nodes):
        p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
        ad.D1(float(fm.uv[n, 0]), float(fm.uv[n, 1]), p, du, dv)
        c = du.Crossed(dv)
        out[k] = (c.X(), c.Y(), c.Z())
    out /= np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-300)
    return -out if fm.reversed else out


def _edge_nodes(fm: FaceMesh) -> dict[int, np.ndarray]:
    """B-rep edge -> its nodes (local indices) along the face's loops."""
    out = {}
    for lp in fm.loops:
        for e, nodes in zip(lp.edges, lp.edge_nodes, strict=True):
            if e >= 0:
                out[e] = np.asarray(nodes)
    return out


def _kink_deg(a: FaceMesh, b: FaceMesh, na: np.ndarray, nb: np.ndarray) -> float:
    """Largest angle between the two faces' normals at the shared edge's nodes."""
    ga = {int(g): i for i, g in enumerate(a.node_global[na])}
    pairs = [(ga[int(g)], j) for j, g in enumerate(b.node_global[nb]) if int(g) in ga]
    if not pairs:
        return 180.0
    ia, ib = (np.array(x) for x in zip(*pairs, strict=True))
    c = np.einsum("ij,ij->i", _normals_at(a, na[ia]), _normals_at(b, nb[ib]))
    return float(np.degrees(np.arccos(np.clip(c.min(), -1.0, 1.0))))


def _union(fms: list[FaceMesh], members: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Welded union of face meshes by their model-wide node ids: ``V, F, node_global``."""
    gid = np.concatenate([fms[k].node_global for k in members])
    uniq, first, inv = np.unique(gid, return_index=True, return_inverse=True)
    V = np.concatenate([fms[k].vertices for k in members])[first]
    off, F = 0, []
    for k in members:
        F.append(inv[fms[k].faces + off])
        off += len(fms[k].vertices)
    return V, np.concatenate(F), uniq


def find_strip_regions(fms: list[FaceMesh], roles: list[FaceRole], model_size: float,
                       notes: dict[int, str] | None = None) -> list[StripRegion]:
    """Strip regions among the faces that are neither pipes nor near-planar.

    Parameters
    ----------
    fms, roles : the face meshes and their roles
    model_size : the model's bounding-box diagonal (for the tube test)
    notes : dict, optional
        Filled with ``{face: note}`` for faces of a tube-like union that were left
        out because an edge to their neighbour is not tangent-continuous.

    Returns
    -------
    list of StripRegion
    """
    cand = {k for k, r in enumerate(roles) if r.role == "other" and not fms[k].is_empty}
    enodes = {k: _edge_nodes(fms[k]) for k in cand}
    by_edge: dict[int, list[int]] = {}
    for k in sorted(cand):
        for e in enodes[k]:
            by_edge.setdefault(e, []).append(k)
    parent = {k: k for k in cand}

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    kinks: dict[int, list[tuple[int, int, float]]] = {}
    for e, ks in by_edge.items():
        if len(ks) != 2:
            continue
        a, b = ks
        kink = _kink_deg(fms[a], fms[b], enodes[a][e], enodes[b][e])
        if kink <= KINK_DEG:
            parent[find(a)] = find(b)
        else:
            kinks.setdefault(a, []).append((b, e, kink))
            kinks.setdefault(b, []).append((a, e, kink))
    comps: dict[int, list[int]] = {}
    for k in sorted(cand):
        comps.setdefault(find(k), []).append(k)
    regions = []
    for members in comps.values():
        tube = _tube(fms, members, model_size) if len(members) >= 2 else None
        if tube is None:
            continue
        mesh, topo, role = tube
        pos = {int(g): i for i, g in enumerate(mesh.node_global)}
        loop_of = {int(n): li for li, lp in enumerate(topo.loops) for n in lp}
        splits = {}
        for e, ks in by_edge.items():
            if len(ks) == 2 and ks[0] in members and ks[1] in members:
                k = ks[0]
                nodes = np.array([pos[int(g)] for g in fms[k].node_global[enodes[k][e]]])
                ends = {loop_of.get(int(nodes[0])), loop_of.get(int(nodes[-1]))}
                if ends == {0, 1}:
                    splits[e] = nodes
        regions.append(StripRegion(members, mesh, splits, role))
    if notes is not None and kinks:  # faces that would form a tube but for kinks: say so
        for a in list(parent):
            parent[a] = a
        for ks in by_edge.values():
            if len(ks) == 2:
                parent[find(ks[0])] = find(ks[1])
        whole: dict[int, list[int]] = {}
        for k in sorted(cand):
            whole.setdefault(find(k), []).append(k)
        in_region = {k for r in regions for k in r.faces}
        for members in whole.values():
            bent = [(k, o, e, d) for k in members for o, e, d in kinks.get(k, [])]
            if not bent or set(members) <= in_region or _tube(fms, members, model_size) is None:
                continue
            worst = max(d for *_, d in bent)
            for k in set(members) - in_region:
                notes[k] = (f"not a pipe: one of the faces {members} that together form a tube, "
                            f"but they meet at kinks (up to {worst:.1f} deg, edges "
                            f"{sorted({e for _, _, e, _ in bent})}): not tangent-continuous, "
                            "so each is treated as a separate face")
    return regions


def _tube(fms: list[FaceMesh], members: list[int], model_size: float):
    """``(mesh, topology, role)`` of the faces' union when it is a 2-loop annulus that
    passes the tube test, else None."""
    from ..mesh_topology import validate_mesh

    V, F, gid = _union(fms, members)
    try:
        _, _, topo = validate_mesh(V, F, max_loops=None)
    except MeshError:
        return None
    if len(topo.loops) != 2:
        return None
    mesh = FaceMesh(index=-1, face=None, surface_type="strips", vertices=V, faces=F,
                    uv=np.zeros((len(V), 2)), native_seam_edges=[], node_global=gid,
                    loops=[LoopInfo(np.asarray(lp), [], []) for lp in topo.loops])
    role = classify_face(mesh, model_size)
    return (mesh, topo, role) if role.role == "pipe" else None


def measure_split_edges(region: StripRegion, method: str = "continuous") -> dict[int, float]:
    """Theta spread, in degrees, of each split edge, measured with the axis field solved
    on the union: the circumferential drift accumulated along the edge (its segments'
    components along ``normal x axis``), its range over the local radius (loop perimeter
    over 2 pi).  Raises SeamError when no axis field can be solved on the union."""
    from ..seam import solve_seam

    V, F = region.mesh.vertices, region.mesh.faces
    seam = solve_seam(V, F, method=method)
    if seam.axis is None:
        raise SeamError("no axis field on the strips' union (contingency seam)")
    normals = vertex_normals(V, F)
    radius = np.mean([lp.perimeter(V) for lp in region.mesh.loops]) / (2 * math.pi)
    out = {}
    for e, nodes in region.split_edges.items():
        seg = V[nodes[1:]] - V[nodes[:-1]]
        mid_axis = seam.axis[nodes[1:]] + seam.axis[nodes[:-1]] * np.sign(
            np.einsum("ij,ij->i", seam.axis[nodes[1:]], seam.axis[nodes[:-1]]))[:, None]
        circ = np.cross(normals[nodes[1:]] + normals[nodes[:-1]], mid_axis)
        circ /= np.maximum(np.linalg.norm(circ, axis=1, keepdims=True), 1e-300)
        drift = np.r_[0.0, np.cumsum(np.einsum("ij,ij->i", seg, circ))]
        out[e] = float(np.degrees((drift.max() - drift.min()) / max(radius, 1e-300)))
    region.evidence["split_edge_spread_deg"] = {str(e): round(s, 3) for e, s in out.items()}
    region.evidence["axis_method"] = seam.method
    return out


def seam_strip_regions(fms: list[FaceMesh], roles: list[FaceRole], entries: list[dict],
                       model_size: float, method: str = "continuous"
                       ) -> tuple[list[dict], list[tuple[frozenset, np.ndarray]]]:
    """Recognise the strip regions and report them in the pipeline's ``entries``.

    Each face of a region becomes a ``"pipe"`` entry with ``strip_region`` set. Where
    every split edge is a theta-isoline (spread <= :data:`SPREAD_DEG`), the region is
    seamed by them as it is: each face's ``seams`` are its axial split edges (nothing is
    written; every strip is already a patch between two of them).  Otherwise its faces
    get a note saying why they are not seamed.

    Returns
    -------
    regions : list of dict
        The report's ``strip_regions``: ``faces``, ``split_edges`` ({edge: spread in
        degrees}), ``seamed``, ``note``.
    seeds : list of (loop key, point)
        Where an axial split edge meets each of the region's loops, so that connected
        pipe faces start their seams there (aligned across the shared loops).
    """
    from ..errors import MeshError as _MeshError

    notes: dict[int, str] = {}
    regions = find_strip_regions(fms, roles, model_size, notes)
    for k, note in notes.items():
        entries[k]["note"] = note
    out, seeds = [], []
    for q, r in enumerate(regions):
        spreads: dict[int, float] = {}
        why = ""
        if not r.split_edges:
            why = "no edge between its strips runs from one loop to the other"
        else:
            try:
                spreads = measure_split_edges(r, "continuous" if method == "dijkstra" else method)
            except (SeamError, _MeshError, ValueError) as exc:
                why = f"the axis field could not be solved on the strips' union ({exc})"
        worst = max(spreads.values(), default=math.inf)
        seamed = not why and worst <= SPREAD_DEG
        if not why and not seamed:
            why = (f"its split edges are up to {worst:.2g} deg off a theta-isoline (limit "
                   f"{SPREAD_DEG:g}); seams across strips on different surfaces are not "
                   "written: merge the strips into one surface in the CAD system")
        desc = f"one of {len(r.faces)} strips of a pipe on different surfaces (faces {r.faces})"
        V = r.mesh.vertices
        for k in r.faces:
            e = entries[k]
            e["role"], e["strip_region"] = "pipe", q
            e["evidence"]["strip_region"] = {"faces": r.faces, **r.role.evidence, **r.evidence}
            mine = _edge_nodes(fms[k])
            own = [V[n] for s, n in r.split_edges.items() if s in mine]
            if seamed:
                e["seams"] = [[[float(x) for x in p] for p in poly] for poly in own]
                e["method"] = "split edges"
                e["note"] = (f"seamed by its split edges, already theta-isolines (spread "
                             f"<= {worst:.2g} deg): {desc}")
            else:
                e["note"] = f"kept unchanged: {desc}; {why}"
        out.append({"faces": r.faces, "seamed": seamed, "note": why,
                    "split_edges": {str(s): round(v, 3) for s, v in spreads.items()}})
        if seamed:
            best = min(spreads, key=spreads.get)
            nodes = r.split_edges[best]
            keys = [frozenset(r.mesh.node_global[lp.nodes].tolist()) for lp in r.mesh.loops]
            loop_of = {int(n): li for li, lp in enumerate(r.mesh.loops) for n in lp.nodes}
            for n in (int(nodes[0]), int(nodes[-1])):
                seeds.append((keys[loop_of[n]], V[n].copy()))
    return out, seeds
