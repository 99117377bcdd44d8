"""The faces that are not transfinite pipe patches (used by :mod:`pipeseam.meshing.driver`).

Planar faces, annuli, fillets that are not pipes, B-spline patches: meshed by gmsh's
unstructured quad algorithms, recombined.  These steps make them all quads and no worse
than necessary:

1. **Even boundaries.**  A recombined mesh can be all quads only if its face's boundary
   has an even number of mesh edges.  Every curve that is not fixed by the pipe patches'
   node counts gets an explicit count (``round(length / size)``), and where a face's
   total is odd, counts are raised by one along a path of such curves to another face
   with an odd total, or to a curve that bounds one face only (a T-join on a spanning
   forest of the faces); where no such curve is at hand, a whole class of opposite
   sides of the transfinite patches is raised by one; what is left odd (raises that
   flip three faces or more) is solved exactly over GF(2).
2. **Meshed again another way.**  A face that comes out with triangles, inverted
   elements or a low minSICN is meshed again with the other algorithms of
   :data:`ALTERNATIVES` (only that face: ``Mesh.MeshOnlyVisible``; its boundary nodes
   stay where they are, so the mesh stays conforming), and keeps the best.
3. **Triangles made quads.**  Where every algorithm leaves triangles (an even number on
   a face with an even boundary), they are paired by short paths across the elements
   and the elements on the paths split (:func:`quads_only`,
   :mod:`pipeseam.meshing._all_quads`), the part changed smoothed; kept where nothing
   is inverted and minSICN keeps at least half its value, or stays above the model's
   worst element.
4. **Mended and smoothed.**  Last (:func:`improve_faces`), on each face below
   :data:`IMPROVE_BELOW`: a quad below :data:`REPAIR_BELOW` and a neighbour are filled
   in again another way where that is better (:func:`repaired`: e.g. the quads that
   recombination leaves with three edges on a boundary, none of whose nodes can move),
   then the interior nodes near the worst quads are smoothed (:func:`smoothed`:
   Laplacian passes, then node-by-node steps, the least quality as the measure); the
   nodes on curves stay, and the new mesh is kept only if gmsh's minSICN of the face
   grows.  What this cannot lift is geometric: corners of a few degrees, curves much
   shorter than the size next to long ones, sliver faces.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from pipeseam.meshing.quality import _corner_quality, gmsh_order, quad_quality

__all__ = ["surface_uv", "gap_sizes", "ALTERNATIVES", "APEX_ALGORITHM", "has_apex", "quads_only", "TRANSFINITE", "FaceScore", "curve_uses", "even_boundary_counts",
           "face_quads", "four_sided", "gmsh_order", "quad_quality", "refined_curves", "remesh_bad_faces", "rings", "score_face",
           "curve_end_at", "improve_faces", "repaired", "smoothed"]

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


def curve_uses(gmsh, s: int) -> dict[int, int]:
    """Curve -> how many times it bounds surface ``s`` (a seam curve: twice)."""
    out: dict[int, int] = {}
    for _, c in gmsh.model.getBoundary([(2, s)], combined=False, oriented=False):
        out[abs(c)] = out.get(abs(c), 0) + 1
    return out


#: A curve shorter than this times the element size is degenerate (a cone's apex, a
#: sphere's pole): gmsh puts no mesh edge on it, so it counts for no face's parity.
DEGENERATE = 1e-9


#: gmsh's Frontal-Delaunay for quads (``Mesh.Algorithm`` 8) with recombination crashes the
#: process (a segmentation fault, gmsh 4.15) on a cone face with its apex; such faces (a
#: degenerate curve in their boundary) are meshed with Frontal-Delaunay (6) and Blossom
#: only (gmsh's other algorithms and simple recombination re-mesh the face's curves there,
#: dropping its neighbours' meshes).
APEX_ALGORITHM = 6


def degenerate(gmsh, c: int, size: float) -> bool:
    """Whether curve ``c`` is degenerate (:data:`DEGENERATE`)."""
    return gmsh.model.occ.getMass(1, c) <= DEGENERATE * size


def has_apex(gmsh, s: int, size: float) -> bool:
    """Whether surface ``s`` has a degenerate curve (a cone's apex, a pole) in its
    boundary."""
    return any(degenerate(gmsh, c, size) for c in curve_uses(gmsh, s))


def _start_count(gmsh, c: int, size: float) -> int:
    n = max(1, int(round(gmsh.model.occ.getMass(1, c) / size)))
    ends = {abs(t) for _, t in gmsh.model.getBoundary([(1, c)], oriented=False)}
    return max(n, 3) if len(ends) < 2 else n  # a closed curve: at least a triangle


#: A free face's curve that comes within a gap ``g`` of another curve of the face (one
#: it does not touch) gets elements about ``g`` long, at least the size divided by
#: this: a quad across a gap far narrower than its length is flat (a hole near a
#: plate's edge, elements five times longer than the web: minSICN 0.18).
MAX_REFINE = 4

#: Points sampled on a curve per element of the size, to measure the gaps.
_GAP_SAMPLES = 8


def _curve_points(gmsh, c: int, size: float) -> np.ndarray:
    """Points along curve ``c``, about ``size / _GAP_SAMPLES`` apart (by parameter)."""
    from pipeseam.meshing._patch_sides import curve_points

    n = int(min(2000, max(5, math.ceil(_GAP_SAMPLES * gmsh.model.occ.getMass(1, c) / size)
                                + 1)))
    return curve_points(gmsh, c, n)[1]


def gap_sizes(gmsh, uses: dict[int, dict[int, int]], size: float) -> dict[int, float]:
    """Curve -> the element length it is given (below ``size``) where it comes within
    less than ``size`` of another curve of a planar face of ``uses`` (surface -> its
    curves) that shares no end point with it: the gap, not below ``size /``
    :data:`MAX_REFINE`.  Curved faces are left out: finer curves on the racor's thin
    thread flanks left 5.5 % of its elements triangles (0.5 % without), and made gmsh
    crash on the pneumatic cylinder's cone patches."""
    from scipy.spatial import cKDTree

    uses = {s: u for s, u in uses.items() if gmsh.model.getType(2, s) == "Plane"}
    curves = sorted({c for u in uses.values() for c in u if not degenerate(gmsh, c, size)})
    pts = {c: _curve_points(gmsh, c, size) for c in curves}
    ends = {c: {abs(t) for _, t in gmsh.model.getBoundary([(1, c)], oriented=False)}
            for c in curves}
    out: dict[int, float] = {}
    for u in uses.values():
        cs = [c for c in u if c in pts]
        for c in cs:
            others = [o for o in cs if o != c and not ends[o] & ends[c]]
            if not others:
                continue
            d, _ = cKDTree(np.vstack([pts[o] for o in others])).query(pts[c])
            g = max(float(d.min()), size / MAX_REFINE)
            if g < size:
                out[c] = min(out.get(c, size), g)
    return out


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
                         groups: list[list[int]] | None = None,
                         local: dict[int, float] | None = None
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
    local : dict, optional
        Curve -> its element size where it runs near another curve of its face
        (:func:`gap_sizes` of ``faces``, computed when not given).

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
    uses = {s: {c: k for c, k in curve_uses(gmsh, s).items()
                if not degenerate(gmsh, c, size)}  # a cone's apex has no mesh edge
            for s in faces}
    counts: dict[int, int] = {}
    if local is None:
        local = gap_sizes(gmsh, uses, size)
    for u in uses.values():
        for c in u:
            if c not in fixed and c not in counts:
                counts[c] = _start_count(gmsh, c, local.get(c, size))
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
    if any(parity.values()):  # what the forest cannot pair: moves that flip 3+ faces
        for what in _parity_solution(uses, counts, groups, parity):
            if isinstance(what, tuple):
                for c in groups[what[0]]:
                    raised[c] = raised.get(c, fixed[c]) + 1
            else:
                counts[what] += 1
            for s, u in uses.items():
                parity[s] ^= _flips(u, what, groups)
    return counts, raised, sorted(s for s, v in parity.items() if v)


def _flips(u: dict[int, int], what, groups: list[list[int]]) -> int:
    """1 when raising ``what`` (a free curve, or a 1-tuple: a group's index) changes the
    parity of the face whose curve uses are ``u``."""
    if isinstance(what, tuple):
        return sum(u.get(c, 0) for c in groups[what[0]]) % 2
    return u.get(what, 0) % 2


def _parity_solution(uses: dict, counts: dict, groups: list[list[int]], parity: dict
                     ) -> list:
    """Raises (free curves, 1-tuples of group indices) that together flip exactly the
    odd faces of ``parity``: Gaussian elimination over GF(2) on the faces each raise
    flips, free curves first, then the groups from the smallest; [] when there is none."""
    odd_on: dict[int, int] = {}  # curve -> the faces (bits) that use it an odd number of times
    for i, u in enumerate(uses.values()):
        for c, k in u.items():
            if k % 2:
                odd_on[c] = odd_on.get(c, 0) | 1 << i
    index = {s: i for i, s in enumerate(uses)}
    moves = [c for c in counts] + [(gi,) for gi in sorted(range(len(groups)),
                                                          key=lambda g: len(groups[g]))]
    pivots: dict[int, tuple[int, int]] = {}  # lowest bit -> (faces flipped, moves used)
    for m, what in enumerate(moves):
        vec = 0
        for c in (groups[what[0]] if isinstance(what, tuple) else [what]):
            vec ^= odd_on.get(c, 0)
        used = 1 << m
        while vec:
            low = vec & -vec
            if low not in pivots:
                pivots[low] = (vec, used)
                break
            pv, pu = pivots[low]
            vec, used = vec ^ pv, used ^ pu
    target = sum(1 << index[s] for s, v in parity.items() if v)
    chosen = 0
    while target:
        low = target & -target
        if low not in pivots:
            return []
        pv, pu = pivots[low]
        target, chosen = target ^ pv, chosen ^ pu
    return [what for m, what in enumerate(moves) if chosen >> m & 1]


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


def _model_scale(gmsh) -> float:
    bb = np.asarray(gmsh.model.getBoundingBox(-1, -1), dtype=float)
    return float(np.linalg.norm(bb[3:] - bb[:3]))


def _configure(gmsh, s: int, config: tuple[int, int], quads: dict, apex: bool) -> None:
    """Set surface ``s`` up to be meshed with ``config`` (an ``apex`` face always with
    :data:`APEX_ALGORITHM`)."""
    gmsh.model.mesh.removeConstraints([(2, s)])
    gmsh.model.mesh.setRecombine(2, s)
    if config == TRANSFINITE:
        gmsh.model.mesh.setTransfiniteSurface(s, "Left", quads[s].corners)
    else:
        gmsh.model.mesh.setAlgorithm(2, s, APEX_ALGORITHM if apex else config[0])


def _apply(gmsh, faces: list[int], config: tuple[int, int], quads: dict) -> None:
    """Mesh ``faces`` again with ``config`` (:data:`TRANSFINITE`: with their corners in
    ``quads``; a face with an apex only with :data:`APEX_ALGORITHM`)."""
    scale = _model_scale(gmsh)
    for s in faces:
        _configure(gmsh, s, config, quads, has_apex(gmsh, s, scale))
    if config != TRANSFINITE:
        gmsh.option.setNumber("Mesh.RecombinationAlgorithm", config[1])
    _mesh_only(gmsh, faces)


def _curve_counts(gmsh, curves) -> dict[int, int]:
    """Curve -> its number of mesh elements."""
    out = {}
    for c in curves:
        types, etags, _ = gmsh.model.mesh.getElements(1, c)
        out[c] = len(etags[0]) if len(types) else 0
    return out


def _restore(gmsh, curves: list[int], faces: list[int], config: dict, quads: dict) -> None:
    """Mesh again the ``curves`` that gmsh re-meshed while meshing ``faces`` again (it
    refines a curve where it cannot recover a face's boundary, whatever its transfinite
    count, and then drops the mesh of the curve's other faces): the curves and every
    face on them cleared and meshed again, ``faces`` with their ``config``.  Where gmsh
    cannot, faces stay without a mesh, and :func:`pipeseam.meshing.mesh` falls back to
    gmsh's quasi-structured algorithm for the model."""
    scale = _model_scale(gmsh)
    on = {int(t) for c in curves for t in gmsh.model.getAdjacencies(1, c)[0]}
    for s in faces:
        _configure(gmsh, s, config[s], quads, has_apex(gmsh, s, scale))
    if faces and config[faces[0]] != TRANSFINITE:
        gmsh.option.setNumber("Mesh.RecombinationAlgorithm", config[faces[0]][1])
    redo = sorted(on | set(faces))
    gmsh.model.mesh.clear([(2, s) for s in redo] + [(1, c) for c in curves])
    ends = gmsh.model.getBoundary([(1, c) for c in curves], combined=False, oriented=False)
    gmsh.model.setVisibility(gmsh.model.getEntities(), 0)
    gmsh.model.setVisibility([(2, s) for s in redo] + [(1, c) for c in curves]
                             + [(0, abs(p)) for _, p in ends], 1)
    gmsh.option.setNumber("Mesh.MeshOnlyVisible", 1)
    try:
        gmsh.model.mesh.generate(2)
    except Exception:  # noqa: S110 - gmsh raises plain Exceptions; the faces it leaves
        pass           # without a mesh make pipeseam.mesh mesh the model like gmsh alone
    finally:
        gmsh.option.setNumber("Mesh.MeshOnlyVisible", 0)
        gmsh.model.setVisibility(gmsh.model.getEntities(), 1)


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


def _try_keeping_curves(gmsh, faces: list[int], config: tuple[int, int], quads: dict,
                        curves: list[int], back: dict) -> bool:
    """:func:`_try`; where gmsh re-meshed some of ``curves`` doing so, those curves and
    their faces are meshed again (``faces`` with their configurations ``back``,
    :func:`_restore`) and the answer is False."""
    was = _curve_counts(gmsh, curves)
    if not _try(gmsh, faces, config, quads):
        return False
    now = _curve_counts(gmsh, curves)
    changed = [c for c in curves if now[c] != was[c]]
    if changed:  # gmsh re-meshed curves: that config is not kept for these faces
        _restore(gmsh, changed, faces, back, quads)
        return False
    return True


def remesh_bad_faces(gmsh, faces: list[int], quads: dict | None = None,
                     first: tuple[int, int] = ALTERNATIVES[0],
                     blossom_only: set[int] | frozenset = frozenset(),
                     frontal_only: set[int] | frozenset = frozenset(),
                     fill: set[int] | frozenset = frozenset()) -> dict[int, dict]:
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
    blossom_only : set, optional
        Surfaces tried with Blossom recombination only (gmsh 4.15 crashed the process
        with Frontal-Delaunay for quads and simple recombination on a cone patch of the
        pneumatic cylinder).
    frontal_only : set, optional
        Surfaces tried like an apex face, with :data:`APEX_ALGORITHM` and Blossom only
        (Frontal-Delaunay for quads crashed gmsh on those cone patches with Blossom too).
    fill : set, optional
        Surfaces whose meshes with triangles are scored after the all-quad fill
        (:func:`quads_only`), and keep it: the poor pipe patches, whose unstructured
        meshes are weighed against a transfinite one that has no triangle (the PVC
        elbow's tight bend at the default size: 0.48 with triangles, 0.12 transfinite).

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
    scale = _model_scale(gmsh)
    apex = {s for s in bad if has_apex(gmsh, s, scale) or s in frontal_only}
    curves = sorted({c for s in bad for c in curve_uses(gmsh, s)})
    for config in ALTERNATIVES:
        todo = [s for s in bad if not best[s][0].good
                and (config != first or s in quads)
                and (s not in apex or config == (APEX_ALGORITHM, first[1]))
                and (s not in blossom_only or config[1] == 1)]
        if not todo:
            continue
        for s in todo:
            tried[s] += 1
        if not _try_keeping_curves(gmsh, todo, config, quads, curves,
                                   {s: best[s][1] for s in todo}):
            continue
        for s in todo:
            sc = score_face(gmsh, s)
            if s in fill and not sc.no_triangles:
                _quads_only_face(gmsh, s, None)
                sc = score_face(gmsh, s)
            if sc > best[s][0]:
                best[s] = (sc, config)
    groups: dict[tuple[int, int], list[int]] = {}
    for s in bad:
        groups.setdefault(best[s][1], []).append(s)
    for config, ss in groups.items():
        if not _try(gmsh, ss, config, quads):  # pragma: no cover - worked a moment ago
            _try(gmsh, ss, first, quads)
        for s in ss:  # the fill again, as it was scored
            if s in fill and config != TRANSFINITE:
                _quads_only_face(gmsh, s, None)
    gmsh.option.setNumber("Mesh.RecombinationAlgorithm", first[1])
    return {s: {"algorithm": best[s][1][0], "recombination": best[s][1][1],
                "tried": tried[s]} for s in bad}


def curve_end_at(gmsh, c: int, xp: np.ndarray) -> tuple[float, float]:
    """Curve ``c``'s parameter at its end nearest the point ``xp``, and at its other end."""
    (t0,), (t1,) = gmsh.model.getParametrizationBounds(1, c)
    x0, x1 = (np.asarray(gmsh.model.getValue(1, c, [t])) for t in (t0, t1))
    return (t0, t1) if np.linalg.norm(x0 - xp) <= np.linalg.norm(x1 - xp) else (t1, t0)


def _corner_angle(gmsh, p: int, curves: list[int]) -> float | None:
    """Angle in degrees at point ``p`` between the two of ``curves`` that end there."""
    xp = np.asarray(gmsh.model.getValue(0, p, []))
    dirs = []
    for c in curves:
        ends = [abs(t) for _, t in gmsh.model.getBoundary([(1, c)], oriented=False)]
        if p not in ends:
            continue
        t_here, t_there = curve_end_at(gmsh, c, xp)
        d = np.asarray(gmsh.model.getDerivative(1, c, [t_here]))
        dirs.append(d if t_here < t_there else -d)
    if len(dirs) != 2 or min(np.linalg.norm(d) for d in dirs) == 0:
        return None
    a, b = (d / np.linalg.norm(d) for d in dirs)
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


#: A planar two-loop face is a ring (:func:`rings`) only if its longer loop is at most
#: this many times as long as the shorter (else equal counts would make the elements on
#: one loop this many times as long as on the other: a plate with a small hole).
RING_RATIO = 2.0


def rings(gmsh, faces: list[int], max_curves: int = 8) -> dict:
    """The planar faces of ``faces`` with two loops of at most ``max_curves`` curves each
    that share no curve and are of similar length (:data:`RING_RATIO`): unseamed annuli
    between two pipe ends, a nut's face between its hexagon and a circle;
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
            la, lb = (sum(gmsh.model.occ.getMass(1, c) for c in loop) for loop in (a, b))
            if max(la, lb) <= RING_RATIO * min(la, lb):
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


#: Laplacian passes and node-by-node passes of :func:`smoothed`.
LAPLACE_PASSES, CLIMB_PASSES = 60, 20

#: The worst quads of a face that :func:`smoothed` works around, at most.
WORST_QUADS = 40


#: The eight directions of a step of :func:`_climb` in a tangent plane (e1, e2).
_DIRS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]],
                 dtype=float)


#: :data:`_DIRS` after a step of none (the node where it is).
_STAY_DIRS = np.vstack([np.zeros((1, 2)), _DIRS])


def _tangents(nrm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors orthogonal to ``nrm`` and to each other (cross products in
    Python floats: ``np.cross`` on one vector costs more than the arithmetic)."""
    nx, ny, nz = (float(v) for v in nrm / np.linalg.norm(nrm))
    e = (0.0, nz, -ny)  # nrm x (1, 0, 0)
    if e[1] * e[1] + e[2] * e[2] < 0.25:
        e = (-nz, 0.0, nx)  # nrm x (0, 1, 0)
    e1 = np.array(e) / math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    a, b, c = e1
    return e1, np.array([ny * c - nz * b, nz * a - nx * c, nx * b - ny * a])


def _climb(x: np.ndarray, quads: np.ndarray, normal: np.ndarray, free: np.ndarray,
           passes: int, project=None) -> np.ndarray:
    """Node by node, move each free node of the worst quads a small step (one of eight
    directions in the plane) where the least quality of its quads is largest, while
    that is better."""
    x = x.copy()
    at: dict[int, list[int]] = {}
    for k, q in enumerate(quads):
        for n in q:
            at.setdefault(int(n), []).append(k)
    nq = normal if normal.ndim == 2 else np.broadcast_to(normal, (len(quads), 3))
    local: dict[int, tuple] = {}
    for _ in range(passes):
        moved = False
        pq = quad_quality(x, quads, nq)
        low = np.zeros(len(x), dtype=bool)
        worst = np.argsort(pq)[:WORST_QUADS]
        low[quads[worst[pq[worst] < pq.min() + 0.1]].ravel()] = True
        for n in np.flatnonzero(free & low):
            n = int(n)
            if n not in local:  # what does not move: the node's quads, their normals,
                # the node's corners in them and its directions
                qs, ns = quads[at[n]], nq[at[n]]
                e1, e2 = _tangents(ns.mean(0))
                local[n] = (qs, ns, qs == n, _STAY_DIRS[:, :1] * e1 + _STAY_DIRS[:, 1:] * e2)
            qs, ns, mine, dirs = local[n]
            p = x[qs]
            h = float(np.min(np.linalg.norm(p[~mine] - x[n], axis=1)))
            cand = x[n] + 0.05 * h * dirs
            trial = np.broadcast_to(p, (len(cand),) + p.shape).copy()
            trial[:, mine] = cand[:, None, :]
            qc = _corner_quality(trial, ns[None]).min(axis=1)
            here = float(qc[0])  # the first candidate: the node where it is
            k = 1 + int(np.argmax(qc[1:]))
            if qc[k] <= here + 1e-9:
                continue
            old = x[n].copy()
            x[n] = cand[k] if project is None else project(int(n), cand[k])
            if project is not None and float(_corner_quality(x[qs], ns).min()) <= here + 1e-9:
                x[n] = old  # the step in the tangent plane, put back on the surface
                continue
            moved = True
        if not moved:
            break
    return x


def smoothed(x: np.ndarray, quads: np.ndarray, normal: np.ndarray, free: np.ndarray,
             laplace: int = LAPLACE_PASSES, climb: int = CLIMB_PASSES, project=None
             ) -> tuple[np.ndarray, float, float]:
    """Nodes ``x`` of the quads ``quads`` (rows of ``x``) moved for a better least
    quality (:func:`quad_quality`): Laplacian passes of the ``free`` nodes (the best
    pass kept), then node-by-node steps.  ``project(row, point)`` puts a moved node back
    on its surface.  Returns the nodes, the least quality before and after."""
    edges = np.unique(np.sort(np.vstack([quads[:, [k, (k + 1) % 4]] for k in range(4)]),
                              axis=1), axis=0)
    deg = np.bincount(edges.ravel(), minlength=len(x)).astype(float)
    free = free & (deg > 0)
    start = best_q = float(quad_quality(x, quads, normal).min())
    best, y = x, x
    rows = np.flatnonzero(free)
    for _ in range(laplace):
        acc = np.zeros_like(y)
        np.add.at(acc, edges[:, 0], y[edges[:, 1]])
        np.add.at(acc, edges[:, 1], y[edges[:, 0]])
        y = y.copy()
        y[rows] = acc[rows] / deg[rows, None]
        if project is not None and hasattr(project, "many"):
            y[rows] = project.many(rows, y[rows])
        elif project is not None:
            for r in rows:
                y[r] = project(int(r), y[r])
        q = float(quad_quality(y, quads, normal).min())
        if q > best_q:
            best_q, best = q, y
    best = _climb(best, quads, normal, free, climb, project)
    return best, start, float(quad_quality(best, quads, normal).min())


#: Quads below this (:func:`quad_quality`) are candidates for :func:`repaired`.
REPAIR_BELOW = 0.35


def _hexagon(q: np.ndarray, i: int, r: np.ndarray) -> list[int] | None:
    """The six nodes around quads ``q`` and ``r`` sharing ``q``'s edge ``i``, in
    ``q``'s orientation, starting at the end of that edge."""
    a, b = int(q[i]), int(q[(i + 1) % 4])
    k = next((k for k in range(4) if r[k] == b and r[(k + 1) % 4] == a), None)
    if k is None:
        return None
    return [b, int(q[(i + 2) % 4]), int(q[(i + 3) % 4]), a, int(r[(k + 2) % 4]),
            int(r[(k + 3) % 4])]


def _hexagon_splits(h: list[int], c: int) -> list[list[list[int]]]:
    """The other ways to fill hexagon ``h`` with quads: two by its other two long
    diagonals, three around a new node ``c`` (two ways)."""
    out = [[[h[j % 6], h[(j + 1) % 6], h[(j + 2) % 6], h[(j + 3) % 6]],
            [h[(j + 3) % 6], h[(j + 4) % 6], h[(j + 5) % 6], h[j % 6]]] for j in (1, 2)]
    for j in (0, 1):
        out.append([[c, h[(j + 2 * k) % 6], h[(j + 2 * k + 1) % 6], h[(j + 2 * k + 2) % 6]]
                    for k in range(3)])
    return out


def repaired(x: np.ndarray, quads: np.ndarray, normal, project=None, rounds: int = 50,
             fixed_edges: set | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Quads ``quads`` (rows of ``x``) with the worst ones filled in again: a quad below
    :data:`REPAIR_BELOW` and a neighbour across one of its edges make a hexagon, which
    is split the best other way (by another diagonal, or into three quads round a new
    node at its centre) when that lifts the least quality of the two.  This mends the
    quads that recombination leaves with three edges on a face's boundary (then no
    node of theirs can move).  ``normal(points)`` gives the surface normal near points;
    ``fixed_edges`` (sorted row pairs) are never crossed (the face's curves, e.g. the
    seam of a periodic face, whose two sides share nodes).  Returns the nodes (new ones
    appended) and the quads."""
    x, quads = x.copy(), [list(map(int, q)) for q in quads]
    fixed_edges = fixed_edges or set()
    tried: set[frozenset] = set()
    nq = np.array(normal(x[np.asarray(quads)].mean(1)), dtype=float)
    for _ in range(rounds):
        qa = np.asarray(quads)
        qq = quad_quality(x, qa, nq)
        if qq.min() >= REPAIR_BELOW:
            break
        edge_of: dict[tuple[int, int], int] = {}
        for k, q in enumerate(quads):
            for i in range(4):
                edge_of[(q[i], q[(i + 1) % 4])] = k
        done = False
        for k in np.argsort(qq):
            if qq[k] >= REPAIR_BELOW:
                break
            q = qa[k]
            best = None
            for i in range(4):
                kr = edge_of.get((int(q[(i + 1) % 4]), int(q[i])))
                key = frozenset((k, kr, *q, *qa[kr])) if kr is not None else None
                if kr is None or key in tried \
                        or tuple(sorted((int(q[i]), int(q[(i + 1) % 4])))) in fixed_edges:
                    continue
                h = _hexagon(q, i, qa[kr])
                if h is None or len(set(h)) != 6:
                    continue
                now = min(qq[k], qq[kr])
                centre = x[h].mean(0)
                if project is not None:
                    centre = project(centre)
                xc = np.vstack([x, centre])
                n_h = nq[k] + nq[kr]
                n_h = n_h / max(float(np.linalg.norm(n_h)), 1e-300)
                for split in _hexagon_splits(h, len(x)):
                    got = float(quad_quality(xc, np.asarray(split), n_h).min())
                    if got > now + 0.02 and (best is None or got > best[0]):
                        best = (got, k, kr, split, centre, n_h)
                tried.add(key)
            if best is not None:
                _, k1, k2, split, centre, n_h = best
                if any(len(x) in sq for sq in split):
                    x = np.vstack([x, centre])
                keep = [j for j in range(len(quads)) if j not in (k1, k2)]
                quads = [quads[j] for j in keep] + split
                nq = np.vstack([nq[keep], np.broadcast_to(n_h, (len(split), 3))])
                tried = set()
                done = True
                break
        if not done:
            break
    return x, np.asarray(quads, dtype=np.int64)


#: The nodes :func:`improve_faces` moves: within this many rings of the quads less than
#: :data:`NEAR_WORST` above the face's worst (of its :data:`WORST_QUADS` worst).
RINGS, NEAR_WORST = 3, 0.2

#: Faces whose minSICN is at least this are left as they are by :func:`improve_faces`.
IMPROVE_BELOW = 0.8


def _near_worst(quads: np.ndarray, q: np.ndarray, n: int) -> np.ndarray:
    """Rows within :data:`RINGS` rings of quads of quality less than :data:`NEAR_WORST`
    above the least (of the :data:`WORST_QUADS` worst)."""
    near = np.zeros(n, dtype=bool)
    worst = np.argsort(q)[:WORST_QUADS]
    near[quads[worst[q[worst] < q.min() + NEAR_WORST]].ravel()] = True
    for _ in range(RINGS):
        near[quads[near[quads].any(axis=1)].ravel()] = True
    return near


def face_quads(gmsh, surfaces: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The quads of ``surfaces`` as rows into their nodes: the node tags, ``(q, 4)`` rows
    and ``(n, 3)`` coordinates; None when a surface has other elements than quads."""
    qs = []
    for s in surfaces:
        types, _, enodes = gmsh.model.mesh.getElements(2, s)
        if list(types) != [_QUAD]:
            return None
        qs.append(np.asarray(enodes[0], dtype=np.int64).reshape(-1, 4))
    tags, qi = np.unique(np.vstack(qs), return_inverse=True)
    x = np.array([gmsh.model.mesh.getNode(int(n))[0] for n in tags], dtype=float)
    return tags, qi.reshape(-1, 4), x.reshape(-1, 3)


def improve_faces(gmsh, faces: list[int], curved: bool = True, mend: bool = True
                  ) -> dict[int, tuple[float, float]]:
    """Mend and smooth the meshes of ``faces`` (all quads): :func:`repaired` (not with
    ``mend`` False: the elements stay as they are, e.g. a structured patch's), then
    :func:`smoothed` (the interior nodes move, the nodes on the face's curves stay, so
    the mesh stays conforming and the other faces are untouched); the new mesh is kept
    only where gmsh's minSICN of the face grows and nothing is inverted.  Planar faces
    are done in their plane, curved ones with every node put back on the surface.
    Returns surface -> (minSICN before, after) for the faces changed."""
    out = {}
    for s in faces:
        types, etags, enodes = gmsh.model.mesh.getElements(2, s)
        if list(types) != [_QUAD]:
            continue
        before = score_face(gmsh, s)
        if not before.no_inverted or before.min_sicn >= IMPROVE_BELOW:
            continue
        if gmsh.model.getType(2, s) != "Plane" and not curved:
            continue
        inner = gmsh.model.mesh.getNodes(2, s, returnParametricCoord=True)
        tags, qi, x0 = face_quads(gmsh, [s])
        h = float(np.median(np.linalg.norm(x0[qi] - x0[np.roll(qi, 1, axis=1)], axis=2)))
        normal, project, planar = _face_frame(gmsh, s, x0, h)
        on_curves = _curve_edges(gmsh, s, {int(n): i for i, n in enumerate(tags)})
        x1, q1 = repaired(x0, qi, normal, project, fixed_edges=on_curves) if mend else (x0, qi)
        interior = np.r_[np.isin(tags, np.asarray(inner[0], dtype=np.int64)),
                         np.ones(len(x1) - len(x0), dtype=bool)]
        free = interior & _near_worst(q1, quad_quality(x1, q1, normal(x1[q1].mean(1))),
                                      len(x1))
        nq = normal(x1[q1].mean(1))
        x2, _, after_q = smoothed(x1, q1, nq if not planar else nq[0], free,
                                  project=None if planar else _tracking(project, x1))
        start_q = float(quad_quality(x0, qi, normal(x0[qi].mean(1))).min())
        if after_q <= start_q + 1e-6:
            continue
        _write_face(gmsh, s, tags, x2, q1, interior, list(map(int, etags[0])), nq)
        after = score_face(gmsh, s)
        if after.min_sicn > before.min_sicn and after.no_inverted and after.no_triangles:
            out[s] = (before.min_sicn, after.min_sicn)
            continue
        _put_back(gmsh, s, inner, types, etags, enodes)
    return out


def _put_back(gmsh, s: int, inner, types, etags, enodes) -> None:
    """Surface ``s``'s mesh as it was: its own nodes ``inner`` (``getNodes`` with
    parametric coordinates) and its elements (``getElements``)."""
    gmsh.model.mesh.clear([(2, s)])
    gmsh.model.mesh.addNodes(2, s, list(inner[0]), list(inner[1]), list(inner[2]))
    for t, et, en in zip(types, etags, enodes, strict=True):
        gmsh.model.mesh.addElementsByType(s, int(t), list(et), list(en))


def surface_uv(gmsh, s: int, points, within: float) -> np.ndarray:
    """Parameters (n, 2) on surface ``s`` of ``points`` (n, 3) on it or near it: gmsh's
    closest point's, where that lies within ``within`` of the point, else gmsh's
    ``getParametrization`` (in a meshed model that one is slow by far on OCC cones,
    tori and planes, and can be tens of units off: measured on the pneumatic cylinder)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if not len(pts):
        return np.zeros((0, 2))
    q, uv = gmsh.model.getClosestPoint(2, s, pts.ravel().tolist())
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    far = np.linalg.norm(np.asarray(q, dtype=float).reshape(-1, 3) - pts, axis=1) > within
    if far.any():  # a far critical point of the search (a cone's other side)
        uv[far] = np.asarray(gmsh.model.getParametrization(2, s, pts[far].ravel().tolist()),
                             dtype=float).reshape(-1, 2)
    return uv


def _face_frame(gmsh, s: int, x0: np.ndarray, h: float):
    """``normal(points)`` and ``project(point, near=None)`` of surface ``s`` (a plane: one
    normal, no projection), and whether it is planar.  gmsh's closest-point search can
    end at a far critical point (on a cylinder, the antipode of a point just outside
    it); ``project`` takes its answer only where it is no farther than ``near`` (a point
    of the surface, so the closest point is at most that far), else returns ``near``;
    without ``near``, where it is within ``h`` / 4, else keeps the point."""
    planar = gmsh.model.getType(2, s) == "Plane"

    def normal(points):
        uv = surface_uv(gmsh, s, points, 0.25 * h)
        return np.asarray(gmsh.model.getNormal(s, uv.ravel().tolist())).reshape(-1, 3)

    def project(p, near=None):
        p = np.asarray(p, dtype=float)
        q = np.asarray(gmsh.model.getClosestPoint(2, s, list(map(float, p)))[0])
        d = float(np.linalg.norm(q - p))
        if near is None:
            return q if d <= 0.25 * h else p
        return q if d <= 1.001 * float(np.linalg.norm(p - near)) + 1e-9 * h else near

    project.surface = (gmsh, s)
    if planar:
        n0 = normal(x0.mean(0)[None])[0]

        def normal(points, n0=n0):  # noqa: F811 - one normal for a plane
            return np.broadcast_to(n0, (len(points), 3))

        return normal, None, True
    return normal, project, False


def _tracking(project, x: np.ndarray):
    """``project(row, point)`` for :func:`smoothed`: each row's last position on the
    surface (from ``x``) is the ``near`` of :func:`_face_frame`'s ``project``.  Where
    ``project`` knows its surface's parametrisation (``project.surface``), a moved node
    is put back by Gauss-Newton steps from its last parameters (:data:`NEWTON_STEPS`
    evaluations of the surface, no closest-point search: that search is most of the
    smoothing's time on a B-spline face), with the search where a step fails; the
    ``many(rows, points)`` attribute does a whole pass in one evaluation per step."""
    last = np.array(x, dtype=float)

    def along(r: int, p: np.ndarray) -> np.ndarray:
        q = project(p, last[r])
        last[r] = q
        return q

    surface = getattr(project, "surface", None)
    if surface is None:
        return along
    gmsh, s = surface
    on, uv = gmsh.model.getClosestPoint(2, s, last.ravel().tolist())
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)  # (gmsh's getParametrization is
    # slower by far on OCC faces)
    lo, hi = (np.asarray(b, dtype=float) for b in gmsh.model.getParametrizationBounds(2, s))
    tol = NEWTON_TOL * max(float(np.ptp(last, axis=0).max()) if len(last) else 0.0, 1e-300)

    def many(rows: np.ndarray, pts: np.ndarray) -> np.ndarray:
        rows = np.asarray(rows, dtype=np.int64)
        pts = np.asarray(pts, dtype=float).reshape(-1, 3)
        w = uv[rows].copy()
        q = None
        for _ in range(NEWTON_STEPS):
            flat = w.ravel().tolist()
            q = np.asarray(gmsh.model.getValue(2, s, flat), dtype=float).reshape(-1, 3)
            d = np.asarray(gmsh.model.getDerivative(2, s, flat), dtype=float).reshape(-1, 2, 3)
            g = np.einsum("nij,nkj->nik", d, d)  # J^T J per node
            rhs = np.einsum("nij,nj->ni", d, pts - q)
            det = g[:, 0, 0] * g[:, 1, 1] - g[:, 0, 1] * g[:, 1, 0]
            ok = np.abs(det) > 1e-12 * np.maximum(g[:, 0, 0] * g[:, 1, 1], 1e-300)
            step = np.zeros_like(w)
            step[ok, 0] = (g[ok, 1, 1] * rhs[ok, 0] - g[ok, 0, 1] * rhs[ok, 1]) / det[ok]
            step[ok, 1] = (g[ok, 0, 0] * rhs[ok, 1] - g[ok, 1, 0] * rhs[ok, 0]) / det[ok]
            w = np.clip(w + step, lo, hi)
        q = np.asarray(gmsh.model.getValue(2, s, w.ravel().tolist()), dtype=float).reshape(-1, 3)
        moved = np.linalg.norm(pts - last[rows], axis=1)
        off = np.linalg.norm(q - pts, axis=1)
        bad = ~np.isfinite(off) | (off > 1.001 * moved + tol)
        ks = np.flatnonzero(bad)  # the step did not land near: the search, in one call
        if len(ks):
            cq, cuv = gmsh.model.getClosestPoint(2, s, pts[ks].ravel().tolist())
            cq = np.asarray(cq, dtype=float).reshape(-1, 3)
            cuv = np.asarray(cuv, dtype=float).reshape(-1, 2)
            near = np.linalg.norm(cq - pts[ks], axis=1) <= 1.001 * moved[ks] + tol
            q[ks], w[ks] = cq, cuv
            far = ks[~near]  # a far critical point (_face_frame): stay
            q[far], w[far] = last[rows[far]], uv[rows[far]]
        last[rows], uv[rows] = q, w
        return q

    def along_newton(r: int, p: np.ndarray) -> np.ndarray:
        return many(np.array([r]), np.asarray(p, dtype=float)[None])[0]

    along_newton.many = many
    return along_newton


#: Gauss-Newton steps of :func:`_tracking` from a node's last parameters, and how far
#: (times the nodes' extent) its point may lie off the moved point beyond the move
#: itself (a node that barely moved lands within rounding of where it was).
NEWTON_STEPS, NEWTON_TOL = 2, 1e-7


def _curve_edges(gmsh, s: int, row: dict[int, int]) -> set[tuple[int, int]]:
    """The mesh edges of surface ``s``'s curves as sorted row pairs."""
    out = set()
    for _, c in gmsh.model.getBoundary([(2, s)], combined=False, oriented=False):
        ct, _, cn = gmsh.model.mesh.getElements(1, abs(c))
        for e in np.asarray(cn[0] if len(ct) else [], dtype=np.int64).reshape(-1, 2):
            if int(e[0]) in row and int(e[1]) in row:
                out.add(tuple(sorted((row[int(e[0])], row[int(e[1])]))))
    return out


def _write_face(gmsh, s: int, tags: np.ndarray, x: np.ndarray, quads: np.ndarray,
                interior: np.ndarray, etags: list[int], normals: np.ndarray) -> None:
    """Replace surface ``s``'s mesh by ``quads`` (rows of ``x``; the first ``len(tags)``
    rows are the nodes ``tags``, the rest new), each written in the node order gmsh
    rates best (:func:`gmsh_order`; ``normals``: the surface's, one per quad or one for
    all); the ``interior`` rows are the surface's own nodes, written with their
    parametric coordinates."""
    quads = gmsh_order(x, quads, normals)
    new_tags = np.r_[tags, gmsh.model.mesh.getMaxNodeTag() + 1
                     + np.arange(len(x) - len(tags))].astype(np.int64)
    rows = np.flatnonzero(interior)
    edges = np.linalg.norm(x[quads] - x[np.roll(quads, 1, axis=1)], axis=2)
    par = surface_uv(gmsh, s, x[rows], 0.25 * float(np.median(edges)) if edges.size else 0.0
                     ).ravel().tolist()
    e_tags = list(etags)
    top = gmsh.model.mesh.getMaxElementTag()
    e_tags += list(range(top + 1, top + 1 + max(0, len(quads) - len(e_tags))))
    gmsh.model.mesh.clear([(2, s)])
    gmsh.model.mesh.addNodes(2, s, new_tags[rows].tolist(), x[rows].ravel().tolist(), list(par))
    gmsh.model.mesh.addElementsByType(s, _QUAD, e_tags[:len(quads)],
                                      new_tags[quads].ravel().tolist())


#: :func:`quads_only` smooths this many of a face's best-rated all-quad splits and
#: keeps the best smoothed one.
CANDIDATES = 3


def quads_only(gmsh, faces: list[int], floor: float | None = None,
               configs: dict[int, tuple[int, int]] | None = None) -> dict[int, dict]:
    """The triangles that gmsh's recombination left on ``faces`` made quads
    (:func:`pipeseam.meshing._all_quads.all_quads`: paired by short paths, the elements
    on the paths split), then the changed part smoothed (:func:`smoothed`; nodes on the
    faces' curves stay, so the mesh stays conforming).  The new mesh is kept where it has
    no inverted element and its minSICN is at least :data:`KEEP_OF_BEFORE` of the old
    one's, or at least ``floor`` (the worst element elsewhere in the model: a face all
    quads then leaves the model's worst element as it was).  With ``configs`` (surface
    -> the :data:`ALTERNATIVES` entry it is meshed with), a face where that fails is
    meshed with the other alternatives in turn and tried again (another mesh's
    triangles may pair where these do not), the first that works kept; else it is
    meshed with its own configuration again.  Returns surface -> ``{"triangles",
    "min_sicn_before", "min_sicn_after", "kept"}`` (and ``"why"`` where not kept,
    ``"algorithm"`` and ``"recombination"`` where another mesh was made all quads) for
    the faces that had triangles."""
    out: dict[int, dict] = {}
    failed = []
    for s in faces:
        entry = _quads_only_face(gmsh, s, floor)
        if entry is None:
            continue
        out[s] = entry
        if not entry["kept"] and configs is not None and s in configs:
            failed.append(s)
    if failed:
        _other_meshes(gmsh, failed, out, configs, floor)
    return out


def _other_meshes(gmsh, failed: list[int], out: dict[int, dict],
                  configs: dict[int, tuple[int, int]], floor: float | None) -> None:
    """:func:`quads_only`'s second chance: the ``failed`` faces meshed with each other
    alternative (all of them at once: a single face's meshing costs about as much as
    many), the all-quad fill tried on each, the faces it works on left so; the rest
    meshed with their own configuration again at the end."""
    scale = _model_scale(gmsh)
    apex = {s for s in failed if has_apex(gmsh, s, scale)}
    curves = sorted({c for s in failed for c in curve_uses(gmsh, s)})
    left = list(failed)
    done: list[int] = []
    for config in ALTERNATIVES:
        todo = [s for s in left if config != configs[s]
                and (s not in apex or config == (APEX_ALGORITHM, configs[s][1]))]
        if not todo:
            continue
        if not _try_keeping_curves(gmsh, todo, config, {}, curves,
                                   {s: configs[s] for s in todo}):
            continue
        for s in todo:
            again = _quads_only_face(gmsh, s, floor, out[s]["min_sicn_before"], 1)
            if again is not None and again["kept"]:
                out[s].update(again, triangles=out[s]["triangles"], algorithm=config[0],
                              recombination=config[1])
                out[s].pop("why", None)
                left.remove(s)
                done.append(s)
    groups: dict[tuple[int, int], list[int]] = {}
    for s in left:
        groups.setdefault(configs[s], []).append(s)
    for config, ss in groups.items():
        _try(gmsh, ss, config, {})
    gmsh.option.setNumber("Mesh.RecombinationAlgorithm", ALTERNATIVES[0][1])
    for s in done:  # a neighbour's restore can have meshed one of them again
        if not score_face(gmsh, s).no_triangles:  # pragma: no cover - rare
            out[s].update(kept=False, why="meshed again after its all-quad fill")


def _quads_only_face(gmsh, s: int, floor: float | None, reference: float | None = None,
                     candidates: int = CANDIDATES) -> dict | None:
    """:func:`quads_only` on surface ``s`` as it is meshed now (None: no triangles, or
    elements not ours); ``reference``: the minSICN that the 0.5 rule refers to (the
    face's first mesh), if not this mesh's; ``candidates``: how many splits are
    smoothed."""
    from pipeseam.meshing._all_quads import all_quads

    types, etags, enodes = gmsh.model.mesh.getElements(2, s)
    if _TRI not in list(types):
        return None
    before = score_face(gmsh, s)
    ref = before.min_sicn if reference is None else reference
    elems = [np.asarray(en, dtype=np.int64).reshape(-1, 3 if t == _TRI else 4)
             for t, en in zip(types, enodes, strict=True) if t in (_TRI, _QUAD)]
    if sum(len(e) for e in elems) != sum(len(e) for e in etags):
        return None  # other element types: not ours to change
    inner, inner_x, inner_p = gmsh.model.mesh.getNodes(2, s, returnParametricCoord=True)
    tags = np.unique(np.concatenate([e.ravel() for e in elems]))
    x0 = np.array([gmsh.model.mesh.getNode(int(n))[0] for n in tags],
                  dtype=float).reshape(-1, 3)
    row = {int(n): i for i, n in enumerate(tags)}
    rows = [np.searchsorted(tags, e) for e in elems]
    elements = [list(map(int, r)) for rr in rows for r in rr]
    n_tri = sum(len(e) for e in elements if len(e) == 3)
    entry = {"triangles": int(n_tri // 3), "min_sicn_before": before.min_sicn,
             "min_sicn_after": before.min_sicn, "kept": False}
    h = float(np.median([np.linalg.norm(x0[e[0]] - x0[e[1]]) for e in elements]))
    normal, project, planar = _face_frame(gmsh, s, x0, h)
    fixed = _curve_edges(gmsh, s, row)
    n_nodes, n0 = normal(x0), len(x0)

    def quad_normals(q, n_nodes=n_nodes, n0=n0):
        old = q < n0  # every quad keeps a node of the old mesh
        return (n_nodes[np.where(old, q, 0)] * old[..., None]).sum(1)

    def score(y, q):
        return quad_quality(y, q, quad_normals(q)).min()

    got = all_quads(x0, elements, fixed, score, keep=candidates)
    if candidates == 1 and got is not None:
        got = [got]
    if not got:
        entry["why"] = "the triangles cannot be paired"
        return entry
    inner_rows = np.isin(tags, np.asarray(inner, dtype=np.int64))
    x2, q2, interior = max((_finished(x1, q1, changed, inner_rows, fixed, normal, project,
                                      planar) for x1, q1, changed in got),
                           key=lambda t: score(t[0], t[1]))
    _write_face(gmsh, s, tags, x2, q2, interior, list(map(int, np.concatenate(etags))),
                quad_normals(q2))
    after = score_face(gmsh, s)
    need = max(0.0, min(KEEP_OF_BEFORE * ref, ref if floor is None else floor))
    if after.no_inverted and after.no_triangles and (
            after.min_sicn >= need or _corner_limited(gmsh, s, h)):
        entry.update(min_sicn_after=after.min_sicn, kept=True)
        return entry
    entry["why"] = (f"all quads: minSICN {after.min_sicn:.3f}"
                    + ("" if after.no_inverted else ", inverted elements"))
    _put_back(gmsh, s, (inner, inner_x, inner_p), types, etags, enodes)
    return entry


def _finished(x1: np.ndarray, q1: np.ndarray, changed: np.ndarray, inner_rows: np.ndarray,
              fixed: set, normal, project, planar: bool):
    """An all-quad split of a face (:func:`~pipeseam.meshing._all_quads.all_quads`)
    put on the surface, smoothed and mended; returns the nodes, the quads and the mask of
    the interior nodes (the old face's inner nodes and every new one)."""
    x1 = x1.copy()
    if project is not None:
        for r in range(len(inner_rows), len(x1)):
            x1[r] = project(x1[r])
    interior = np.r_[inner_rows, np.ones(len(x1) - len(inner_rows), dtype=bool)]
    x2 = _smooth_near(x1, q1, changed, interior, normal, project, planar)
    x2, q2 = repaired(x2, q1, normal, project, fixed_edges=fixed)
    interior = np.r_[interior, np.ones(len(x2) - len(interior), dtype=bool)]
    if len(q2) != len(q1) or np.any(q2 != q1):  # mended: smoothed again
        x2 = _smooth_near(x2, q2, np.r_[changed, np.ones(len(x2) - len(x1), dtype=bool)],
                          interior, normal, project, planar)
    return x2, q2, interior


def _smooth_near(x: np.ndarray, quads: np.ndarray, seed: np.ndarray, movable: np.ndarray,
                 normal, project, planar: bool) -> np.ndarray:
    """:func:`smoothed` on the ``movable`` nodes among the ``seed`` nodes and those
    within :data:`RINGS` rings of them, measured on the quads they touch only (the least
    quality elsewhere does not change); with and without Laplacian passes (they can
    fold a thin band), the better kept."""
    free = seed.copy()
    for _ in range(RINGS):
        free[quads[free[quads].any(axis=1)].ravel()] = True
    free &= movable
    near = quads[free[quads].any(axis=1)]
    if not len(near):
        return x
    nq = normal(x[near].mean(1))
    tries = [smoothed(x, near, nq if not planar else nq[0], free, laplace=lap,
                      project=None if planar else _tracking(project, x))
             for lap in (LAPLACE_PASSES, 0)]
    return max(tries, key=lambda t: t[2])[0]


#: :func:`quads_only` keeps a face's new all-quad mesh when its minSICN is at least this
#: fraction of the old mesh's (triangles included).
KEEP_OF_BEFORE = 0.5

#: ... or, on a face with a corner whose bound (:mod:`pipeseam.meshing._corners`: the
#: sine of its angle) is below this, when nothing is inverted: no mesh of that face
#: rates much above nothing, and quads only, nothing inverted come first (the racor's
#: thread flank, a lens between two helices meeting at 2 degrees: 26 triangles at
#: minSICN 0.045, or all quads at 0.013 with :data:`~pipeseam.meshing._all_quads.PUSH`
#: alone; gmsh alone -0.07).
CORNER_LIMITED = 0.1


def _corner_limited(gmsh, s: int, h: float) -> bool:
    """Whether surface ``s`` has a corner bounding its minSICN below
    :data:`CORNER_LIMITED` (corners probed ``h`` along its curves)."""
    from pipeseam.meshing._corners import corner_bound

    return corner_bound(gmsh, s, h)[1] < CORNER_LIMITED
