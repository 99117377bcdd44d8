"""The B-rep side of connected pipe faces (paper section 8): faces to groups and back.

:mod:`pipeseam.groups` works on plain data; this module builds that data from the face
meshes (loop keys: the loops' shared node ids), lists the seed candidates of a group,
seams near-planar annuli straight across (8.4) and makes the closing face of a ring end
exactly where the ring started (:func:`close_on`); :func:`solve_groups` runs the groups
through the pipeline's per-face solver.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Hashable
from concurrent import futures
from dataclasses import dataclass, field

import numpy as np

from ..errors import require
from ..groups import Group, GroupFace, SeedCandidate, choose_seed, seam_order, split_groups
from ._pool import pool
from .classify import FaceRole
from .tessellate import FaceMesh

require("OCP", "cad")

from OCP.BRep import BRep_Tool  # noqa: E402
from OCP.BRepAdaptor import BRepAdaptor_Surface  # noqa: E402
from OCP.gp import gp_Pnt  # noqa: E402
from OCP.ShapeAnalysis import ShapeAnalysis_Surface  # noqa: E402

__all__ = [
    "close_on",
    "group_faces",
    "loop_keys",
    "planar_seam",
    "seed_candidates",
    "snap_ends",
    "solve_groups",
]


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


#: The refined mesh of face ``i`` numbers its new nodes from ``first id + i * ID_STRIDE``:
#: the same ids whichever process solves the face, in whatever order.
ID_STRIDE = 1 << 26


@dataclass
class _Context:
    """What every solve reads (the workers of a pool see it as it was when forked)."""

    fms: list
    roles: list
    method: str
    first_id: int
    entries: list
    gfs: list
    by_id: dict
    keep_refined: bool


@dataclass
class _Outcome:
    """What solving one group (or one face on its own) gives."""

    seams: dict = field(default_factory=dict)
    entries: dict = field(default_factory=dict)  # face -> its report entry, updated
    existing: list = field(default_factory=list)  # seam points it left on loops
    refined: dict = field(default_factory=dict)  # face -> (mesh without .face, evidence)
    seed: np.ndarray | None = None
    t_refine: float = 0.0
    t_solve: float = 0.0
    pipes: int = 0


class _Solver:
    """Solves faces one after the other, each seeded where its neighbour's seam ended."""

    def __init__(self, ctx: _Context, existing: list):
        self.ctx, self.out = ctx, _Outcome()
        self.points: dict[frozenset, np.ndarray] = {}  # loop -> where the seams meet it
        self.existing = existing

    def entry(self, i: int) -> dict:
        if i not in self.out.entries:
            self.out.entries[i] = copy.deepcopy(self.ctx.entries[i])
        return self.out.entries[i]

    def solve(self, i, start_key=None, end_key=None, closing=False):
        from ..errors import MeshError, SeamError
        from . import pipeline
        from .refine import RefineError

        ctx, out = self.ctx, self.out
        points = self.points
        fm, entry, role = ctx.fms[i], self.entry(i), ctx.roles[i]
        keys = loop_keys(fm)
        t1 = time.perf_counter()
        try:
            if role.role != "pipe":  # a near-planar annulus: straight across (8.4)
                end = keys.index(end_key)
                poly = planar_seam(fm, end, points[start_key], points.get(end_key))
                out.seams[i] = [poly]
                points.setdefault(end_key, poly[-1])
                entry["method"] = "straight"
                entry["evidence"]["mesh"] = {"seam": "straight to the opposite loop (8.4)"}
                return
            ends = role.end_loops or (0, 1)
            ekeys = [keys[e] for e in ends]
            seed = None
            if start_key in points:
                seed = (ekeys.index(start_key), points[start_key])
            target = points.get(end_key) if closing and seed is not None else None
            args = (fm, role, ctx.method, ctx.first_id + i * ID_STRIDE, seed)
            refined: dict = {}
            kw = {"refined": refined} if ctx.keep_refined else {}
            if target is not None:
                kw["target"] = target
            polys, used, ev, first = pipeline._solve_face(*args, **kw)
            for k, (mesh, kept) in refined.items():  # without its OCCT face: picklable
                out.refined[k] = (dataclasses.replace(mesh, face=None), kept)
            polys = snap_ends(fm, polys, 0.05 * _loop_spacing(fm))
            if target is not None:  # exactly where the ring began
                polys[-1][-1] = target
            for p in (polys[0][0], polys[-1][-1]):
                k = int(np.argmin([_loop_distance(fm, ends[q], p) for q in (0, 1)]))
                points.setdefault(ekeys[k], p)
            for poly in polys:  # portions: their ends on the holes' loops
                for p in (poly[0], poly[-1]):
                    d = [_loop_distance(fm, q, p) for q in range(len(keys))]
                    self.existing.append((keys[int(np.argmin(d))], p))
                    out.existing.append((keys[int(np.argmin(d))], p))
        except (MeshError, SeamError, RefineError, ValueError) as exc:
            entry["note"] = f"seam not solved: {exc}"
            out.t_solve += time.perf_counter() - t1
            return
        finally:
            if role.role == "pipe":
                out.pipes += 1
        t_ref = ev.pop("_t_refine")
        out.t_refine += t_ref
        out.t_solve += time.perf_counter() - t1 - t_ref
        entry["method"] = used
        entry["evidence"]["mesh"] = ev
        out.seams[i] = polys


def _group_task(ctx: _Context, group: Group, existing: list) -> _Outcome:
    """Seam one group from its seed (``existing``: the seam points already on its loops)."""
    solver = _Solver(ctx, list(existing))
    cands = seed_candidates(group, ctx.by_id, ctx.fms, existing)
    seed = cands[choose_seed(cands)]
    solver.points.setdefault(seed.loop, seed.point)
    solver.out.seed = seed.point
    for step in seam_order(ctx.gfs, group, seed.loop):
        if step.start not in solver.points:  # the face before failed: a fresh start here
            if ctx.roles[step.face].role != "pipe":
                solver.entry(step.face)["note"] = "no seam point on either loop (a neighbour failed)"
                continue
        solver.solve(step.face, step.start, step.end, step.closing)
    return solver.out


def _face_task(ctx: _Context, i: int) -> _Outcome:
    """Seam a face that is in no group."""
    solver = _Solver(ctx, [])
    solver.solve(i)
    return solver.out


def solve_groups(fms, roles, todo, method, next_id, use_groups, entries, report_progress,
                 fixed=(), refined=None, jobs=1, on_seams=None):
    """Seam the pipe faces ``todo``: group by group (paper 8) or each on its own.

    Each pipe face is solved by :func:`pipeseam.occ.pipeline._solve_face` (looked up on
    the module at call time), seeded where its neighbour's seam ended; near-planar
    annuli by :func:`planar_seam`. Returns ``(seams, groups_report, t_refine, t_solve,
    next_id)``; ``entries`` get each face's method, evidence, group and (on failure)
    note.  ``fixed``: ``(loop key, point)`` seam points already there (a strip region's
    split edges), preferred as seeds.  ``refined``: a dict that keeps each face's refined
    mesh (see ``_solve_face``).

    ``jobs``: processes for the groups and the faces on their own (:mod:`._pool`).  A
    group waits only for the groups before it that left seam points on its loops; each
    face numbers its new nodes by its index (:data:`ID_STRIDE`); so the result is the
    same for every ``jobs``.  With ``jobs > 1`` the refinement and solving times returned
    are the wall-clock time of the solves, split in the proportion of their summed times.
    ``on_seams``: called with each group's (or face's) seams once they are back, while
    fewer tasks than ``jobs`` are left running (a core is free; the pipeline fits their
    write-back cuts then).
    """
    gfs, others = group_faces(fms, roles, todo) if use_groups else ([], [])
    by_id = {g.index: g for g in gfs}
    groups = split_groups(gfs, others) if use_groups else []
    in_group = {i for g in groups for i in g.faces}
    solo = [i for i in todo if i not in in_group]
    active = [g for g in groups if any(by_id[i].needs_seam for i in g.faces)]
    # refined meshes come back from worker processes only when they are cheap to ship:
    # in this process (a retry in a worker refines again, to the same mesh)
    ctx = _Context(fms, roles, method, next_id, entries, gfs, by_id,
                   refined is not None and jobs <= 1)
    # a group reads the seam points on its free and internal loops; it leaves some on
    # any loop of its faces: it waits for the groups before it that write what it reads
    reads = [set(g.free) | set(g.internal) for g in active]
    writes = [{k for i in g.faces for k in by_id[i].loops} for g in active]
    deps = [{j for j in range(k) if writes[j] & reads[k]} for k in range(len(active))]
    outcomes: dict[tuple[str, int], _Outcome] = {}
    done = 0
    report_progress("solve", 0, len(todo))
    t_wall = time.perf_counter()
    with pool(jobs, ctx, len(active) + len(solo)) as workers:
        running: dict = {}

        def seen_before(k: int) -> list:
            """``fixed`` and the seam points of the groups before ``k``, in their order,
            on group ``k``'s loops (what a serial run would have when it gets there)."""
            pts = list(fixed)
            for j in range(k):
                pts.extend(outcomes["group", j].existing if j in deps[k] else [])
            return [(key, p) for key, p in pts if key in reads[k]]

        def submit_ready():
            for k in range(len(active)):
                key = ("group", k)
                if key not in outcomes and key not in running.values() and \
                        all(("group", j) in outcomes for j in deps[k]):
                    running[workers.submit(_group_task, active[k], seen_before(k))] = key

        pending: list[dict] = []  # seams not yet handed to on_seams
        submit_ready()
        for i in solo:
            running[workers.submit(_face_task, i)] = ("face", i)
        while running:
            fut = next(iter(futures.as_completed(list(running))))
            key = running.pop(fut)
            outcomes[key] = fut.result()
            done += outcomes[key].pipes
            report_progress("solve", done, len(todo))
            submit_ready()
            if on_seams is not None and outcomes[key].seams:
                pending.append(outcomes[key].seams)
            # a core of its own for the callback: only while fewer tasks run than
            # workers (the tail of the solve), one group at a time, until one is done
            while pending and running and len(running) < jobs and \
                    not any(f.done() for f in running):
                on_seams(pending.pop(0))
    t_wall = time.perf_counter() - t_wall
    seams: dict[int, list[np.ndarray]] = {}
    report: list[dict] = []
    t_refine = t_solve = 0.0
    order = [("group", k) for k in range(len(active))] + [("face", i) for i in solo]
    for key in order:
        out = outcomes[key]
        seams.update(out.seams)
        for i, entry in out.entries.items():
            entries[i].clear()
            entries[i].update(entry)
        for i, (mesh, kept) in out.refined.items():
            refined[i] = (dataclasses.replace(mesh, face=fms[i].face), kept)
        t_refine += out.t_refine
        t_solve += out.t_solve
        if key[0] == "group":
            g = active[key[1]]
            report.append({"faces": list(g.faces), "kind": g.kind,
                           "seed": [float(x) for x in out.seed]})
            for i in g.faces:
                entries[i]["group"] = len(report) - 1
        else:
            entries[key[1]]["group"] = None
    report_progress("solve", len(todo), len(todo))
    if jobs > 1 and t_refine + t_solve > 0:  # side by side: the wall-clock time, split
        k = t_wall / (t_refine + t_solve)  # in the proportion of the summed times
        t_refine, t_solve = k * t_refine, k * t_solve
    return seams, report, t_refine, t_solve, next_id + ID_STRIDE * len(fms)


def _loop_spacing(fm: FaceMesh) -> float:
    """Mean edge length of the face's loops."""
    p = [fm.vertices[lp.nodes] for lp in fm.loops]
    return float(np.mean(np.concatenate([np.linalg.norm(np.roll(q, -1, 0) - q, axis=1) for q in p])))


def _loop_distance(fm: FaceMesh, loop: int, p: np.ndarray) -> float:
    """Distance from ``p`` to the nodes of loop ``loop`` of ``fm``."""
    return float(np.linalg.norm(fm.vertices[fm.loops[loop].nodes] - p, axis=1).min())
