"""The faces that are not transfinite pipe patches (used by :mod:`pipeseam.meshing.driver`).

Planar faces, annuli, fillets that are not pipes, B-spline patches: meshed by gmsh's
unstructured quad algorithms, recombined.  Two things make them all quads and no worse
than necessary:

1. **Even boundaries.**  A recombined mesh can be all quads only if its face's boundary
   has an even number of mesh edges.  Every curve that is not fixed by the pipe patches'
   node counts gets an explicit count (``round(length / size)``), and where a face's
   total is odd, counts are raised by one along a path of such curves to another face
   with an odd total, or to a curve that bounds one face only (a T-join on a spanning
   forest of the faces); where no such curve is at hand, a whole class of opposite
   sides of the transfinite patches is raised by one.
2. **Meshed again another way.**  A face that comes out with triangles, inverted
   elements or a low minSICN is meshed again with the other algorithms of
   :data:`ALTERNATIVES` (only that face: ``Mesh.MeshOnlyVisible``; its boundary nodes
   stay where they are, so the mesh stays conforming), and keeps the best.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["ALTERNATIVES", "TRANSFINITE", "FaceScore", "even_boundary_counts", "four_sided",
           "refined_curves", "remesh_bad_faces", "rings", "score_face"]

#: gmsh element type numbers.
_TRI, _QUAD = 2, 3

#: (``Mesh.Algorithm``, ``Mesh.RecombinationAlgorithm``) tried in turn on a bad face:
#: Frontal-Delaunay for quads, Frontal-Delaunay, Delaunay, MeshAdapt; Blossom, then
#: simple recombination.
ALTERNATIVES: tuple[tuple[int, int], ...] = ((8, 1), (6, 1), (5, 1), (1, 1), (8, 0), (6, 0))

#: A face whose minSICN min is below this is meshed again another way.
GOOD_ENOUGH = 0.6


@dataclass(frozen=True, order=True)
class FaceScore:
    """How good a face's mesh is; larger is better (compared as a tuple)."""

    no_inverted: bool
    no_triangles: bool
    min_sicn: float

    @property
    def good(self) -> bool:
        return self.no_inverted and self.no_triangles and self.min_sicn >= GOOD_ENOUGH


def score_face(gmsh, s: int) -> FaceScore:
    """The score of surface ``s``'s current mesh."""
    types, etags, _ = gmsh.model.mesh.getElements(2, s)
    tags, n_tri = [], 0
    for t, et in zip(types, etags, strict=True):
        tags += list(et)
        if t == _TRI:
            n_tri += len(et)
    if not tags:
        return FaceScore(False, False, -1.0)
    q = np.asarray(gmsh.model.mesh.getElementQualities(tags, "minSICN"))
    return FaceScore(bool(q.min() > 0), n_tri == 0, float(q.min()))


def _uses(gmsh, s: int) -> dict[int, int]:
    """Curve -> how many times it bounds surface ``s`` (a seam curve: twice)."""
    out: dict[int, int] = {}
    for _, c in gmsh.model.getBoundary([(2, s)], combined=False, oriented=False):
        out[abs(c)] = out.get(abs(c), 0) + 1
    return out


def _start_count(gmsh, c: int, size: float) -> int:
    n = max(1, int(round(gmsh.model.occ.getMass(1, c) / size)))
    ends = {abs(t) for _, t in gmsh.model.getBoundary([(1, c)], oriented=False)}
    return max(n, 3) if len(ends) < 2 else n  # a closed curve: at least a triangle


def _spanning_order(adj: dict, roots: list) -> tuple[list, dict]:
    """BFS order over every node of ``adj`` and each node's (parent, curve)."""
    order, parent, seen = [], {}, set()
    for r in roots:
        if r in seen:
            continue
        seen.add(r)
        queue = deque([r])
        while queue:
            u = queue.popleft()
            order.append(u)
            for v, c in adj.get(u, ()):
                if v not in seen:
                    seen.add(v)
                    parent[v] = (u, c)
                    queue.append(v)
    return order, parent


def _parity_edges(uses: dict, counts: dict, groups: list[list[int]], sink: int) -> dict:
    """The graph of the parity fix: face -> [(face or sink, what to raise)], where what
    is a free curve (an int) or the index of a group of fixed curves (a 1-tuple)."""
    adj: dict[int, list] = {}

    def link(ss: list[int], what) -> None:
        if len(ss) in (1, 2):
            a, b = (ss + [sink])[:2]
            adj.setdefault(a, []).append((b, what))
            adj.setdefault(b, []).append((a, what))

    on: dict[int, list[int]] = {}
    for s, u in uses.items():
        for c, k in u.items():
            if c in counts and k % 2:
                on.setdefault(c, []).append(s)
    for c, ss in on.items():
        link(ss, c)
    for gi, g in enumerate(groups):
        link([s for s, u in uses.items() if sum(u.get(c, 0) for c in g) % 2], (gi,))
    return adj


def _at_least_four(gmsh, uses: dict, counts: dict[int, int], fixed: dict[int, int]) -> None:
    """Raise ``counts`` so that every face has at least four mesh edges round it: a
    sliver bounded by two short curves (a lens where a small fillet meets a cone) would
    get one element on each, a two-sided boundary that gmsh leaves unmeshed (a hole in
    the mesh).  The curve with the longest elements is raised first."""
    for u in uses.values():
        free = [c for c in u if c in counts]
        while free and sum(k * counts.get(c, fixed.get(c, 0)) for c, k in u.items()) < 4:
            c = max(free, key=lambda c: gmsh.model.occ.getMass(1, c) / counts[c])
            counts[c] += 1


def even_boundary_counts(gmsh, faces: list[int], fixed: dict[int, int], size: float,
                         groups: list[list[int]] | None = None
                         ) -> tuple[dict[int, int], dict[int, int], list[int]]:
    """Element counts for the curves of ``faces`` not in ``fixed``, such that every face
    has an even number of boundary edges where the curves allow it.

    Parameters
    ----------
    gmsh : module
    faces : list of int
        The surfaces meshed unstructured.
    fixed : dict
        Curve -> element count already set (the pipe patches' curves).
    size : float
        Target element size.
    groups : list of list of int, optional
        Groups of fixed curves that may be raised by one together (a class of opposite
        sides of transfinite patches); used where no free curve can fix a face.

    Returns
    -------
    counts : dict
        Curve -> element count, for the free curves.
    raised : dict
        Curve -> new element count, for the fixed curves of the groups raised.
    odd : list of int
        The faces left with an odd number of boundary edges.
    """
    groups = groups or []
    uses = {s: _uses(gmsh, s) for s in faces}
    counts: dict[int, int] = {}
    for u in uses.values():
        for c in u:
            if c not in fixed and c not in counts:
                counts[c] = _start_count(gmsh, c, size)
    _at_least_four(gmsh, uses, counts, fixed)
    every = {**counts, **fixed}
    parity = {s: sum(k * every.get(c, 0) for c, k in u.items()) % 2 for s, u in uses.items()}
    sink = -1
    adj = _parity_edges(uses, counts, groups, sink)
    order, parent = _spanning_order(adj, [sink] + list(faces))
    raised: dict[int, int] = {}
    for u in reversed(order):
        if u == sink or not parity.get(u) or u not in parent:
            continue
        p, what = parent[u]
        if isinstance(what, tuple):
            for c in groups[what[0]]:
                raised[c] = raised.get(c, fixed[c]) + 1
        else:
            counts[what] += 1
        parity[u] = 0
        if p != sink:
            parity[p] ^= 1
    return counts, raised, sorted(s for s, v in parity.items() if v)


def refined_curves(gmsh, assigned: dict[int, int]) -> dict[int, int]:
    """Curves whose mesh has another number of elements than ``assigned``: gmsh refines
    a curve when a face's boundary cannot be recovered (one element on a curved edge),
    whatever its transfinite count.  Curve -> the number it has."""
    out = {}
    for c, n in assigned.items():
        types, etags, _ = gmsh.model.mesh.getElements(1, c)
        got = len(etags[0]) if len(types) else 0
        if got and got != n:
            out[c] = got
    return out


def _mesh_only(gmsh, faces: list[int]) -> None:
    """Mesh again only ``faces`` (their curves' meshes are kept)."""
    gmsh.model.setVisibility(gmsh.model.getEntities(), 0)
    gmsh.model.setVisibility([(2, s) for s in faces], 1)
    gmsh.option.setNumber("Mesh.MeshOnlyVisible", 1)
    try:
        gmsh.model.mesh.generate(2)
    finally:
        gmsh.option.setNumber("Mesh.MeshOnlyVisible", 0)
        gmsh.model.setVisibility(gmsh.model.getEntities(), 1)


#: The configuration of a four-sided face meshed transfinite.
TRANSFINITE = (0, 0)


def _apply(gmsh, faces: list[int], config: tuple[int, int], quads: dict) -> None:
    """Mesh ``faces`` again with ``config`` (:data:`TRANSFINITE`: with their corners in
    ``quads``)."""
    for s in faces:
        gmsh.model.mesh.removeConstraints([(2, s)])
        gmsh.model.mesh.setRecombine(2, s)
        if config == TRANSFINITE:
            gmsh.model.mesh.setTransfiniteSurface(s, "Left", quads[s].corners)
        else:
            gmsh.model.mesh.setAlgorithm(2, s, config[0])
    if config != TRANSFINITE:
        gmsh.option.setNumber("Mesh.RecombinationAlgorithm", config[1])
    _mesh_only(gmsh, faces)


def _try(gmsh, faces: list[int], config: tuple[int, int], quads: dict) -> bool:
    """:func:`_apply`, False when gmsh refuses (e.g. full-quad recombination on a periodic
    surface); the faces are then meshed one by one."""
    try:
        _apply(gmsh, faces, config, quads)
        return True
    except Exception:  # gmsh raises plain Exceptions
        if len(faces) == 1:
            return False
    ok = [_try(gmsh, [s], config, quads) for s in faces]
    return all(ok)


def remesh_bad_faces(gmsh, faces: list[int], quads: dict | None = None,
                     first: tuple[int, int] = ALTERNATIVES[0]) -> dict[int, dict]:
    """Mesh again, with the :data:`ALTERNATIVES`, the faces whose mesh is not good.

    Parameters
    ----------
    gmsh : module
        With the model meshed: the faces of ``quads`` transfinite, the others of
        ``faces`` with configuration ``first``.
    faces : list of int
        The surfaces that are not pipe patches.
    quads : dict, optional
        Surface -> its four sides (:class:`~pipeseam.meshing._patch_sides.PatchSides`),
        for the faces meshed transfinite.

    Returns
    -------
    dict
        Surface -> ``{"algorithm", "recombination", "tried"}`` for the faces meshed
        again (the configuration kept, 0 and 0 for transfinite, and how many were
        tried).
    """
    quads = quads or {}
    best = {s: (score_face(gmsh, s), TRANSFINITE if s in quads else first) for s in faces}
    bad = [s for s, (sc, _) in best.items() if not sc.good]
    tried = {s: 1 for s in bad}
    for config in ALTERNATIVES:
        todo = [s for s in bad if not best[s][0].good
                and (config != first or s in quads)]
        if not todo:
            continue
        for s in todo:
            tried[s] += 1
        if not _try(gmsh, todo, config, quads):
            continue
        for s in todo:
            sc = score_face(gmsh, s)
            if sc > best[s][0]:
                best[s] = (sc, config)
    groups: dict[tuple[int, int], list[int]] = {}
    for s in bad:
        groups.setdefault(best[s][1], []).append(s)
    for config, ss in groups.items():
        if not _try(gmsh, ss, config, quads):  # pragma: no cover - worked a moment ago
            _try(gmsh, ss, first, quads)
    gmsh.option.setNumber("Mesh.RecombinationAlgorithm", first[1])
    return {s: {"algorithm": best[s][1][0], "recombination": best[s][1][1],
                "tried": tried[s]} for s in bad}


def _corner_angle(gmsh, p: int, curves: list[int]) -> float | None:
    """Angle in degrees at point ``p`` between the two of ``curves`` that end there."""
    xp = np.asarray(gmsh.model.getValue(0, p, []))
    dirs = []
    for c in curves:
        ends = [abs(t) for _, t in gmsh.model.getBoundary([(1, c)], oriented=False)]
        if p not in ends:
            continue
        (t0,), (t1,) = gmsh.model.getParametrizationBounds(1, c)
        x0, x1 = (np.asarray(gmsh.model.getValue(1, c, [t])) for t in (t0, t1))
        at_start = np.linalg.norm(x0 - xp) <= np.linalg.norm(x1 - xp)
        d = np.asarray(gmsh.model.getDerivative(1, c, [t0 if at_start else t1]))
        dirs.append(d if at_start else -d)
    if len(dirs) != 2 or min(np.linalg.norm(d) for d in dirs) == 0:
        return None
    a, b = (d / np.linalg.norm(d) for d in dirs)
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def rings(gmsh, faces: list[int], max_curves: int = 2) -> dict:
    """The planar faces of ``faces`` with two loops of at most ``max_curves`` curves each
    that share no curve (unseamed annuli between two pipe ends):
    surface -> :class:`~pipeseam.meshing._patch_sides.PatchSides` with the loops as
    sides 1 and 3 and sides 0 and 2 empty, so that the count solver gives both loops
    the same number of elements (a ring of quads fits between them)."""
    from pipeseam.meshing._patch_sides import PatchSides

    out = {}
    for s in faces:
        if gmsh.model.getType(2, s) != "Plane":
            continue
        _, loops = gmsh.model.occ.getCurveLoops(s)
        if len(loops) != 2:
            continue
        a, b = ([abs(int(c)) for c in loop] for loop in loops)
        if 0 < len(a) <= max_curves and 0 < len(b) <= max_curves and not set(a) & set(b) \
                and len(set(a)) == len(a) and len(set(b)) == len(b):
            out[s] = PatchSides(s, [[], a, [], b], [])
    return out


def four_sided(gmsh, faces: list[int], cuts: set[int], lo: float = 40.0, hi: float = 140.0
               ) -> dict:
    """The faces of ``faces`` with four sides meeting at corners of ``lo``-``hi`` degrees.

    Returns
    -------
    dict
        Surface -> :class:`~pipeseam.meshing._patch_sides.PatchSides`.
    """
    from pipeseam.meshing._patch_sides import patch_sides

    out = {}
    for s in faces:
        ps = patch_sides(gmsh, s, cuts)
        if ps is None or any(not side for side in ps.sides):
            continue
        curves = [c for side in ps.sides for c in side]
        angles = [_corner_angle(gmsh, p, curves) for p in ps.corners]
        if all(a is not None and lo <= a <= hi for a in angles):
            out[s] = ps
    return out
