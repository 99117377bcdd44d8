"""The B-rep side of connected pipe faces (paper section 8): faces to groups and back.

:mod:`pipeseam.groups` works on plain data; this module builds that data from the face
meshes (loop keys: the loops' shared node ids), lists the seed candidates of a group,
seams near-planar annuli straight across (8.4) and makes the closing face of a ring end
exactly where the ring started (:func:`close_on`).
"""

from __future__ import annotations

from collections.abc import Hashable

import numpy as np

from ..errors import require
from ..groups import Group, GroupFace, SeedCandidate
from .classify import FaceRole
from .tessellate import FaceMesh

require("OCP", "cad")

from OCP.BRep import BRep_Tool  # noqa: E402
from OCP.BRepAdaptor import BRepAdaptor_Surface  # noqa: E402
from OCP.gp import gp_Pnt  # noqa: E402
from OCP.ShapeAnalysis import ShapeAnalysis_Surface  # noqa: E402

__all__ = ["close_on", "group_faces", "loop_keys", "planar_seam", "seed_candidates", "snap_ends"]


def loop_keys(fm: FaceMesh) -> list[frozenset]:
    """Model-wide key of each loop of the face: the set of its nodes' global ids."""
    return [frozenset(fm.node_global[lp.nodes].tolist()) for lp in fm.loops]


def group_faces(fms: list[FaceMesh], roles: list[FaceRole],
                pipes: list[int]) -> tuple[list[GroupFace], list[frozenset]]:
    """The pipe faces ``pipes`` and every near-planar 2-loop face as :class:`GroupFace`,
    and the loop keys of all other faces (one per use, for the non-manifold rule)."""
    out, others = [], []
    for i, (fm, role) in enumerate(zip(fms, roles, strict=True)):
        if i in pipes and len(fm.loops) >= 2:
            out.append(GroupFace(i, loop_keys(fm), tuple(role.end_loops or (0, 1))))
        elif role.role == "near_planar" and len(fm.loops) == 2:
            out.append(GroupFace(i, loop_keys(fm), (0, 1), needs_seam=False))
        else:
            others.extend(loop_keys(fm))
    return out, others


def _degrees(fm: FaceMesh) -> np.ndarray:
    e = np.unique(np.sort(fm.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    return np.bincount(e.ravel(), minlength=len(fm.vertices))


def seed_candidates(
    group: Group,
    gfaces: dict[int, GroupFace],
    fms: list[FaceMesh],
    existing: list[tuple[Hashable, np.ndarray]],
    fraction: float = 0.25,
) -> list[SeedCandidate]:
    """Seed candidates of a group, in preference order for ties.

    Existing seam points (left on the group's loops by groups seamed before) come first,
    then the nodes of the free loops (a line is seamed from one end), then of the
    internal loops; each loop's nodes are listed from ``fraction`` of the way round.
    ``on_seam``: an existing seam point or the end of a native seam edge; ``frozen``: a
    B-rep vertex; ``edges``: mesh edges at the node in the face's BRepMesh mesh.
    """
    loops = [k for k in group.free + group.internal]
    out = [SeedCandidate(k, np.asarray(p, float), on_seam=True, frozen=True, edges=1 << 20)
           for k, p in existing if k in loops]
    for key in loops:
        i = next(i for i in group.faces if key in gfaces[i].loops)
        fm = fms[i]
        if not gfaces[i].needs_seam and any(key in gfaces[j].loops and gfaces[j].needs_seam
                                            for j in group.faces):
            i = next(j for j in group.faces if key in gfaces[j].loops and gfaces[j].needs_seam)
            fm = fms[i]
        lp = fm.loops[gfaces[i].loops.index(key)]
        seam_ends = {int(s[k]) for s in fm.seam_nodes for k in (0, -1)}
        verts = {int(r[0]) for r in lp.edge_nodes} | {int(r[-1]) for r in lp.edge_nodes}
        deg = _degrees(fm)
        nodes = np.roll(lp.nodes, -int(len(lp.nodes) * fraction))
        for n in nodes.tolist():
            out.append(SeedCandidate(key, fm.vertices[n], n in seam_ends, n in verts, int(deg[n])))
    return out


def _nearest_on_edges(fm: FaceMesh, start: np.ndarray, away: float) -> np.ndarray | None:
    """The point of the face's boundary edges (their true curves; native seam edges left
    out) nearest to ``start`` among the edges farther than ``away`` from it."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    v = BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, start))).Vertex()
    best, where = np.inf, None
    ex = TopExp_Explorer(fm.face, TopAbs_EDGE)
    while ex.More():
        edge = TopoDS.Edge_s(ex.Current())
        ex.Next()
        if BRep_Tool.IsClosed_s(edge, fm.face) or BRep_Tool.Degenerated_s(edge):
            continue
        dist = BRepExtrema_DistShapeShape(v, edge)
        if not dist.IsDone() or dist.NbSolution() == 0:
            continue
        d = dist.Value()
        if away < d < best:
            q = dist.PointOnShape2(1)
            best, where = d, np.array([q.X(), q.Y(), q.Z()])
    return where


def snap_ends(fm: FaceMesh, polys: list[np.ndarray], limit: float) -> list[np.ndarray]:
    """The polylines with each end moved onto the nearest boundary edge of the face (the
    true curve, not the chord of its mesh polygon) when that is within ``limit``."""
    out = []
    for poly in polys:
        poly = np.array(poly, dtype=float)
        for k in (0, -1):
            q = _nearest_on_edges(fm, poly[k], -1.0)
            if q is not None and np.linalg.norm(q - poly[k]) <= limit:
                poly[k] = q
        out.append(poly)
    return out


def planar_seam(fm: FaceMesh, end_loop: int, start: np.ndarray, target: np.ndarray | None,
                n: int = 8) -> np.ndarray:
    """Seam of a near-planar annulus (8.4): straight from ``start`` to ``target`` (the
    opposite loop's seam point), else to the nearest point of loop ``end_loop`` (on its
    B-rep edges, so radially across a ring of concentric circles exactly)."""
    start = np.asarray(start, float)
    if target is None:
        p = fm.vertices[fm.loops[end_loop].nodes]
        a, d = p, np.roll(p, -1, axis=0) - p
        t = np.clip(np.einsum("ij,ij->i", start - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1)
        q = a + t[:, None] * d
        target = q[int(np.argmin(np.linalg.norm(q - start, axis=1)))]
        exact = _nearest_on_edges(fm, start, 0.5 * float(np.linalg.norm(target - start)))
        if exact is not None and np.linalg.norm(exact - target) < 0.5 * np.linalg.norm(d, axis=1).max():
            target = exact
    s = np.linspace(0.0, 1.0, n)[:, None]
    return (1.0 - s) * start + s * np.asarray(target, float)


def close_on(fm: FaceMesh, poly: np.ndarray, target: np.ndarray, limit: float) -> np.ndarray:
    """Make a seam end exactly at ``target`` (the closing face of a ring).

    The difference between the seam's end and ``target`` in the face's ``(u, v)``
    parameters is spread over the seam in proportion to arc length, and the points are
    evaluated on the surface again: the seam bends smoothly by that amount and stays on
    the face. ``ValueError`` if the end is farther than ``limit`` (model units) from
    ``target`` (the traced seam missed the ring's start).
    """
    poly = np.asarray(poly, dtype=float)
    gap = float(np.linalg.norm(poly[-1] - target))
    if gap > limit:
        raise ValueError(f"the ring's last seam ends {gap:.3g} from where the first began (limit {limit:.3g})")
    if gap == 0.0:
        return poly
    surf = BRep_Tool.Surface_s(fm.face)
    sas = ShapeAnalysis_Surface(surf)
    pts = [gp_Pnt(*map(float, p)) for p in np.vstack([poly, target])]  # the surface is located
    uv = [sas.ValueOfUV(pts[0], 1e-9)]
    for q in pts[1:]:
        uv.append(sas.NextValueOfUV(uv[-1], q, 1e-9))
    uv = np.array([(w.X(), w.Y()) for w in uv])
    ad = BRepAdaptor_Surface(fm.face)
    for k, per in enumerate((ad.IsUPeriodic() and ad.UPeriod(), ad.IsVPeriodic() and ad.VPeriod())):
        if per:
            uv[-1, k] -= np.round((uv[-1, k] - uv[-2, k]) / per) * per
    delta = uv[-1] - uv[-2]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))]
    w = s / s[-1] if s[-1] > 0 else np.linspace(0, 1, len(s))
    uv2 = uv[:-1] + w[:, None] * delta
    out = []
    for u, v in uv2:
        q = surf.Value(float(u), float(v))
        out.append((q.X(), q.Y(), q.Z()))
    out = np.array(out)
    out[0], out[-1] = poly[0], target
    return out
