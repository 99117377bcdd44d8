"""Hexahedral meshes of pipe solids (``pipeseam mesh --volume``, ``mesh(volume=True)``).

The hexahedra are built directly on the conforming structured quad mesh of the pipe
walls that the surface meshing made (:mod:`pipeseam.meshing.driver`), inside the same
gmsh session:

* a *pipe-like solid* is one whose pipe faces are all transfinite patches forming one
  or two tube walls (topological cylinder grids, :func:`~._hexgrid.cylinder_rings`),
  and whose other faces are planar end caps bounded by the walls' end loops;
* a *hollow pipe* (two walls): every outer wall node is projected onto the inner wall
  (gmsh ``getClosestPoint`` on the inner patches, on the inner end loop's curves for
  the end rings), and the segment between is cut into ``layers`` elements: one
  hexahedron per wall quad and layer;
* a *rod* (one wall): per ring of wall nodes an O-grid (:class:`~._hexgrid.OGrid`: a
  central block and four around it; any even count around), swept along the rings;
* the walls' nodes are the surface mesh's own, and the nodes made on an end ring are
  keyed by the wall nodes they come from, so solids of a run that share an end face
  share its nodes (conforming across the joint);
* every other solid gets gmsh's tetrahedra (pyramids on its quadrangular faces),
  conforming with the hex solids: an end cap shared with a tetrahedral solid gets the
  hexahedra's end faces as its surface mesh before gmsh meshes the volume (a hollow
  pipe's end ring then ends on the inner end loop's own nodes), and the faces shared
  with pipe walls are the walls' quads; with ``only_hex`` they are left out.

Each solid is one gmsh volume entity and one physical group ``solid<tag>`` (an element
set per solid in ``.inp``); the quality is gmsh's ``minSJ`` (scaled Jacobian).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeseam import _options
from pipeseam.meshing import quality as mq
from pipeseam.meshing._hexgrid import (
    GridError,
    OGrid,
    cylinder_rings,
    hex_volumes,
    layered_hexes,
    map_template,
    quad_components,
)

__all__ = ["VolumeMesh", "build_volumes", "check_layers"]

#: gmsh element types of volume elements and their names.
ELEMENT_NAMES = {4: "tetrahedra", 5: "hexahedra", 6: "prisms", 7: "pyramids"}
_HEX = 5


def check_layers(value) -> int | None:
    """``layers`` as a positive integer (None stays None), else :class:`OptionError`."""
    if value is None:
        return None
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    return _options.count("layers", value)


@dataclass
class VolumeMesh:
    """The volume mesh of :func:`pipeseam.mesh` with ``volume=True``.

    Attributes
    ----------
    nodes : (n, 3) float
        Every node of the model after the volume meshing (surface and volume nodes).
    node_tags : (n,) int
        Their gmsh tags.
    elements : dict
        gmsh element type -> ``(e, k)`` rows of :attr:`nodes`.
    solid_of : dict
        gmsh element type -> ``(e,)`` gmsh volume tag of each element.
    quality : dict
        gmsh element type -> ``(e,)`` gmsh ``minSJ``.
    report : dict
        ``report["volume"]`` of the mesh report.
    """

    nodes: np.ndarray
    node_tags: np.ndarray
    elements: dict = field(default_factory=dict)
    solid_of: dict = field(default_factory=dict)
    quality: dict = field(default_factory=dict)
    report: dict = field(default_factory=dict)

    @property
    def hexahedra(self) -> np.ndarray:
        return self.elements.get(_HEX, np.zeros((0, 8), dtype=np.int64))


@dataclass
class _Solid:
    tag: int
    surfaces: list[int]
    kind: str = ""
    reason: str = ""
    walls: list[np.ndarray] = field(default_factory=list)       # ring grids (tags)
    wall_surfaces: list[list[int]] = field(default_factory=list)
    caps: list[int] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)
    hexes: np.ndarray | None = None                              # provisional ids
    snap: set = field(default_factory=set)                       # ends shared with tets
    end_faces: dict = field(default_factory=dict)                # end -> (f, 4) ids
    end_caps: dict = field(default_factory=dict)                 # end -> cap surfaces


class _Nodes:
    """Node ids while building: gmsh tags of existing nodes (>= 0) and new nodes as
    ``-1 - index`` until they get tags; new nodes keyed so that solids share them."""

    def __init__(self, pos_of_tag):
        self.pos_of_tag = pos_of_tag
        self.new_xyz: list[np.ndarray] = []
        self.new_solid: list[int] = []
        self.keys: dict = {}
        self.count = 0

    def add(self, keys: list, xyz: np.ndarray, solid: int) -> np.ndarray:
        ids = np.empty(len(keys), dtype=np.int64)
        fresh_rows = []
        for r, k in enumerate(keys):
            got = self.keys.get(k)
            if got is None:
                got = -1 - self.count
                self.keys[k] = got
                self.count += 1
                fresh_rows.append(r)
            ids[r] = got
        if fresh_rows:
            self.new_xyz.append(np.asarray(xyz)[fresh_rows])
            self.new_solid.extend([solid] * len(fresh_rows))
        return ids

    def xyz(self, ids: np.ndarray) -> np.ndarray:
        ids = np.asarray(ids)
        out = np.empty(ids.shape + (3,))
        old = ids >= 0
        out[old] = self.pos_of_tag(ids[old])
        if (~old).any():
            new = np.vstack(self.new_xyz)
            out[~old] = new[-1 - ids[~old]]
        return out


def _surface_nodes(s) -> np.ndarray:
    parts = [s.quads.ravel(), s.triangles.ravel()]
    return np.unique(np.concatenate(parts)) if any(len(p) for p in parts) else np.zeros(0, int)


def _boundary_nodes(elems: list[np.ndarray]) -> set[int]:
    """Nodes on edges used by one element only (elements: rows of node ids)."""
    e = []
    for el in elems:
        if len(el):
            e.append(np.sort(np.stack([el, np.roll(el, -1, axis=1)], axis=2).reshape(-1, 2),
                             axis=1))
    if not e:
        return set()
    u, c = np.unique(np.vstack(e), axis=0, return_counts=True)
    return set(u[c == 1].ravel().tolist())


def _plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c)
    return c, vt[2]


def _classify(gmsh, v: int, surf: dict, tag_of_row: np.ndarray, xyz_of_tag, size: float
              ) -> _Solid:
    bnd = sorted({abs(t) for _, t in gmsh.model.getBoundary([(3, v)], combined=False,
                                                            oriented=False)})
    sol = _Solid(v, bnd)
    walls = [t for t in bnd if t in surf and surf[t].role == "pipe"]
    if not walls:
        sol.reason = "no pipe faces"
        return sol
    loose = [t for t in walls if not surf[t].structured or len(surf[t].triangles)]
    if loose:
        sol.reason = (f"pipe surface(s) {loose} not meshed as structured quad patches "
                      "(no seams or meshed again unstructured)")
        return sol
    wq = [tag_of_row[surf[t].quads] for t in walls]
    owner = np.concatenate([np.full(len(q), t) for q, t in zip(wq, walls, strict=True)])
    allq = np.vstack(wq)
    comps = quad_components(allq)
    if len(comps) not in (1, 2):
        sol.reason = f"{len(comps)} separate pipe walls (a pipe has one, a hollow pipe two)"
        return sol
    try:
        grids = [cylinder_rings(allq[c]) for c in comps]
    except GridError as exc:
        sol.reason = f"the wall mesh is not a structured cylinder grid: {exc}"
        return sol
    sol.walls = grids
    sol.wall_surfaces = [sorted(set(owner[c].tolist())) for c in comps]
    caps = [t for t in bnd if t not in walls]
    sol.caps = caps
    ends = [set(g[e].tolist()) for g in grids for e in (0, -1)]
    end_nodes = set().union(*ends)
    cap_elems = [tag_of_row[surf[t].quads] for t in caps if t in surf] + \
        [tag_of_row[surf[t].triangles] for t in caps if t in surf]
    if len(caps) < 2 or _boundary_nodes(cap_elems) != end_nodes:
        sol.reason = "faces other than the pipe walls and their end caps"
        return sol
    # every cap planar: all its nodes near the plane of the end ring(s) it touches
    for t in caps:
        nodes_t = tag_of_row[_surface_nodes(surf[t])]
        rings = [g[e] for g in grids for e in (0, -1) if set(g[e].tolist()) & set(nodes_t.tolist())]
        if not rings:
            sol.reason = f"end face {t} touches no end of the walls"
            return sol
        pts = xyz_of_tag(np.concatenate(rings))
        c, n = _plane(pts)
        diam = float(np.ptp(pts, axis=0).max())
        dev = np.abs((xyz_of_tag(nodes_t) - c) @ n).max()
        if dev > 1e-3 * diam + 1e-9:
            sol.reason = f"end face {t} is not planar (off its plane by {dev:.3g})"
            return sol
    n_around = [g.shape[1] for g in grids]
    if len(grids) == 2:  # the outer wall's grid is swept onto the inner wall (any counts)
        sol.kind = "hollow pipe"
    else:
        if n_around[0] < 8 or n_around[0] % 2:
            sol.reason = (f"{n_around[0]} elements around the rod: its O-grid needs an even "
                          "number, at least 8")
            return sol
        sol.kind = "rod"
    return sol


def _radius(xyz: np.ndarray) -> float:
    return float(np.linalg.norm(xyz - xyz.mean(axis=0), axis=1).mean())


def _inner_feet(gmsh, points: np.ndarray, inner_tags: np.ndarray, inner_xyz: np.ndarray,
                node_surfaces: dict[int, list[int]], dim: int,
                candidates: list[int] | None = None) -> np.ndarray:
    """Closest points of ``points`` on the inner wall: on the surfaces (dim 2) around
    each point's nearest inner node, or on the curves ``candidates`` (dim 1)."""
    from scipy.spatial import cKDTree

    best = np.full(len(points), np.inf)
    feet = np.zeros_like(points)
    if dim == 2:
        _, nn = cKDTree(inner_xyz).query(points)
        by_surf: dict[int, list[int]] = {}
        for r, k in enumerate(nn.tolist()):
            for s in node_surfaces.get(int(inner_tags[k]), ()):
                by_surf.setdefault(s, []).append(r)
        groups = [(s, np.array(rows)) for s, rows in by_surf.items()]
    else:
        groups = [(c, np.arange(len(points))) for c in candidates or []]
    for ent, rows in groups:
        got, _ = gmsh.model.getClosestPoint(dim, ent, points[rows].ravel().tolist())
        got = np.asarray(got, dtype=float).reshape(-1, 3)
        d = np.linalg.norm(got - points[rows], axis=1)
        better = d < best[rows]
        best[rows[better]] = d[better]
        feet[rows[better]] = got[better]
    missing = ~np.isfinite(best)
    if missing.any():  # no candidate: the nearest inner node
        _, nn = cKDTree(inner_xyz).query(points[missing])
        feet[missing] = inner_xyz[nn]
    return feet


def _end_curves(gmsh, caps: list[int], inner_surfaces: list[int]) -> list[int]:
    def curves(ts):
        return {abs(c) for _, c in gmsh.model.getBoundary([(2, t) for t in ts], combined=False,
                                                          oriented=False)}
    return sorted(curves(caps) & curves(inner_surfaces))


def _build_hollow(gmsh, sol: _Solid, nodes: _Nodes, surf: dict, tag_of_row, size: float,
                  layers: int | None, done_rings: dict) -> None:
    radii = [_radius(nodes.xyz(g[len(g) // 2])) for g in sol.walls]
    o, i_ = (0, 1) if radii[0] >= radii[1] else (1, 0)
    outer = sol.walls[o]
    start = _known_start(outer, done_rings)
    if start is not None:
        outer = cylinder_rings(_wall_quads(sol, o, surf, tag_of_row), start)
    inner_grid = sol.walls[i_]
    inner_tags = np.unique(inner_grid)
    inner_xyz = nodes.xyz(inner_tags)
    node_surfaces: dict[int, list[int]] = {}
    for t in sol.wall_surfaces[i_]:
        for n in tag_of_row[_surface_nodes(surf[t])].tolist():
            node_surfaces.setdefault(n, []).append(t)
    p = nodes.xyz(outer)                                     # (J, N, 3)
    nj, ni, _ = p.shape
    q = np.empty_like(p)
    snapped: dict = {}
    if nj > 2:
        q[1:-1] = _inner_feet(gmsh, p[1:-1].reshape(-1, 3), inner_tags, inner_xyz,
                              node_surfaces, 2).reshape(nj - 2, ni, 3)
    for e in (0, -1):
        # the inner end loop at this end: the one whose nodes are nearest the ring
        loops = [inner_grid[0], inner_grid[-1]]
        cen = p[e].mean(axis=0)
        loop = min(loops, key=lambda lp: np.linalg.norm(nodes.xyz(lp).mean(axis=0) - cen))
        caps = [t for t in sol.caps
                if set(tag_of_row[_surface_nodes(surf[t])].tolist()) & set(loop.tolist())]
        sol.end_caps[e] = caps
        if e in sol.snap:  # the inner loop's own nodes: the cap's mesh is shared
            snapped[e] = _aligned(p[e], loop, nodes.xyz(loop))
            q[e] = nodes.xyz(snapped[e])
            continue
        curves = _end_curves(gmsh, caps, sol.wall_surfaces[i_])
        q[e] = _inner_feet(gmsh, p[e], loop, nodes.xyz(loop), {}, 1, curves)
    thick = np.linalg.norm(q - p, axis=2)
    tmin, tmean = float(thick.min()), float(thick.mean())
    sol.info.update(thickness={"min": round(tmin, 6), "mean": round(tmean, 6),
                               "max": round(float(thick.max()), 6)})
    if tmin < 0.05 * tmean or tmin < 1e-6 * size:
        sol.kind, sol.reason = "", (f"the wall thickness goes down to {tmin:.3g} "
                                    f"(mean {tmean:.3g}): no layers fit")
        return
    n_layers = layers if layers is not None else max(2, int(round(tmean / size)))
    if tmin < size:
        sol.notes.append(f"solid {sol.tag}: the wall ({tmin:.3g} thick at the thinnest) is "
                         f"thinner than the size {size:g}: {n_layers} layers")
    grid = np.empty((nj, ni, n_layers + 1), dtype=np.int64)
    grid[:, :, 0] = outer
    rows = np.ones(nj, dtype=bool)
    for e, tags in snapped.items():
        grid[e, :, n_layers] = tags
    for k in range(1, n_layers + 1):
        if k == n_layers:  # the snapped ends' inner nodes are the inner loop's own
            for e in snapped:
                rows[e] = False
        xyz = (p + (q - p) * (k / n_layers))[rows]
        keys = [("layer", int(t), k, n_layers) for t in outer[rows].ravel().tolist()]
        grid[rows, :, k] = nodes.add(keys, xyz.reshape(-1, 3), sol.tag).reshape(-1, ni)
    sol.hexes = layered_hexes(grid)
    for e in (0, -1):
        g = grid[e]
        g1 = np.roll(g, -1, axis=0)
        sol.end_faces[e] = np.stack([g[:, :-1], g1[:, :-1], g1[:, 1:], g[:, 1:]],
                                    axis=2).reshape(-1, 4)
    sol.info.update(layers=n_layers, around=ni, along=nj - 1)
    for e in (0, -1):
        done_rings[frozenset(outer[e].tolist())] = outer[e].tolist()


def _aligned(ring_xyz: np.ndarray, loop: np.ndarray, loop_xyz: np.ndarray) -> np.ndarray:
    """The nodes of ``loop`` matched one to one with the ring's points: the cyclic shift
    and direction nearest them (the same count around, as the ring rule gives)."""
    n = len(ring_xyz)
    if len(loop) != n:
        raise GridError(f"the inner end loop has {len(loop)} nodes, the outer {n}: "
                        "its end face cannot be shared node for node")
    best = None
    for order in (np.arange(n), np.arange(n)[::-1]):
        for s in range(n):
            idx = np.roll(order, -s)
            d = float(np.linalg.norm(loop_xyz[idx] - ring_xyz, axis=1).sum())
            if best is None or d < best[0]:
                best = (d, idx)
    return np.asarray(loop)[best[1]]


def _wall_quads(sol: _Solid, w: int, surf: dict, tag_of_row) -> np.ndarray:
    return np.vstack([tag_of_row[surf[t].quads] for t in sol.wall_surfaces[w]])


def _known_start(grid: np.ndarray, done_rings: dict) -> list[int] | None:
    for e in (0, -1):
        got = done_rings.get(frozenset(grid[e].tolist()))
        if got is not None:
            return got
    return None


def _build_rod(gmsh, sol: _Solid, nodes: _Nodes, surf: dict, tag_of_row, size: float,
               done_rings: dict) -> None:
    wall = sol.walls[0]
    start = _known_start(wall, done_rings)
    if start is not None:
        wall = cylinder_rings(_wall_quads(sol, 0, surf, tag_of_row), start)
    nj, ni = wall.shape
    og = OGrid.for_ring(ni, max(1, int(round(ni / 48))))
    x = map_template(og, nodes.xyz(wall))
    q = og.quads()
    ids = np.empty((nj, og.n_nodes), dtype=np.int64)
    ring_pos = og.ring_nodes
    others = np.setdiff1d(np.arange(og.n_nodes), ring_pos)
    for j in range(nj):
        ids[j, ring_pos] = wall[j]
        key0 = (int(wall[j, 0]), int(wall[j, 1]))
        keys = [("ogrid", key0, og.m1, og.m2, og.layers, int(d)) for d in others]
        ids[j, others] = nodes.add(keys, x[j, others], sol.tag)
    sol.hexes = np.hstack([ids[:-1][:, q].reshape(-1, 4), ids[1:][:, q].reshape(-1, 4)])
    for e in (0, -1):
        sol.end_faces[e] = ids[e][q]
        ring = set(wall[e].tolist())
        sol.end_caps[e] = [t for t in sol.caps
                           if set(tag_of_row[_surface_nodes(surf[t])].tolist()) & ring]
    sol.info.update(around=ni, along=nj - 1, ogrid={"central": [og.m1, og.m2],
                                                   "layers": og.layers})
    for e in (0, -1):
        done_rings[frozenset(wall[e].tolist())] = wall[e].tolist()


def _order(sols: list[_Solid]) -> list[_Solid]:
    """Hex solids in breadth-first order over shared end rings (a run's solids one after
    the other, so each takes its ring order from the one before)."""
    key = {s.tag: {frozenset(g[e].tolist()) for g in s.walls for e in (0, -1)} for s in sols}
    left, out = list(sols), []
    while left:
        queue = [left.pop(0)]
        while queue:
            s = queue.pop(0)
            out.append(s)
            nb = [t for t in left if key[t.tag] & key[s.tag]]
            for t in nb:
                left.remove(t)
            queue.extend(nb)
    return out


def _solid_summary(types: dict[int, int], q: np.ndarray) -> dict:
    """Element counts by type, the hexahedron share and gmsh ``minSJ`` statistics (1 for
    every linear tetrahedron: gmsh's measure is the Jacobian's variation over the
    element, see also ``min_sicn`` per solid)."""
    n = sum(types.values())
    return {"elements": n, **{ELEMENT_NAMES.get(t, str(t)): c for t, c in sorted(types.items())},
            "hex_share": round(types.get(_HEX, 0) / n, 4) if n else None,
            "min_sj": mq.quality_stats(q)}


def build_volumes(gmsh, nodes: np.ndarray, node_tags: np.ndarray, surfaces: list, size: float,
                  *, layers: int | None = None, only_hex: bool = False) -> VolumeMesh:
    """Mesh the solids of the gmsh model (its surfaces already meshed): hexahedra on the
    pipe-like ones, tetrahedra on the others (none with ``only_hex``); see the module.

    ``nodes``/``node_tags``: the surface mesh's nodes and their gmsh tags; ``surfaces``:
    the :class:`~pipeseam.meshing.driver.SurfaceMesh` list (rows of ``nodes``).
    """
    tag_of_row = np.asarray(node_tags, dtype=np.int64)
    row_of_tag = np.full(int(tag_of_row.max()) + 1 if len(tag_of_row) else 1, -1, np.int64)
    row_of_tag[tag_of_row] = np.arange(len(tag_of_row))

    def xyz_of_tag(t):
        return nodes[row_of_tag[np.asarray(t, dtype=np.int64)]]

    surf = {s.tag: s for s in surfaces}
    vols = [t for _, t in gmsh.model.getEntities(3)]
    cad_volume = {v: float(gmsh.model.occ.getMass(3, v)) for v in vols}
    sols = [_classify(gmsh, v, surf, tag_of_row, xyz_of_tag, size) for v in vols]
    store = _Nodes(xyz_of_tag)
    done_rings: dict = {}
    notes: list[str] = []
    tet_surfaces = set() if only_hex else {t for s in sols if not s.kind for t in s.surfaces}
    for sol in sols:
        if sol.kind == "hollow pipe" and set(sol.caps) & tet_surfaces:
            sol.snap = {e for e in (0, -1) if _end_touches(sol, e, surf, tag_of_row,
                                                          tet_surfaces)}
    for sol in _order([s for s in sols if s.kind]):
        try:
            if sol.kind == "hollow pipe":
                _build_hollow(gmsh, sol, store, surf, tag_of_row, size, layers, done_rings)
            else:
                _build_rod(gmsh, sol, store, surf, tag_of_row, size, done_rings)
        except GridError as exc:
            sol.kind, sol.reason = "", str(exc)
        notes.extend(sol.notes)
    hex_sols = [s for s in sols if s.kind and s.hexes is not None]
    for s in hex_sols:  # orientation and validity with the provisional ids
        x = store.xyz(s.hexes.ravel()).reshape(-1, 3)
        local = np.arange(len(x)).reshape(-1, 8)
        s.hexes = s.hexes[np.arange(len(s.hexes))[:, None],
                          _orientation_perm(x, local)]
    tet_sols = [s for s in sols if not (s.kind and s.hexes is not None)]
    hex_tags = {s.tag for s in hex_sols}
    # the gmsh model: the hex solids leave the CAD volumes; the others are meshed by gmsh
    if hex_sols:
        gmsh.model.removeEntities([(3, s.tag) for s in hex_sols], recursive=False)
    tet_error = None
    tet_surfaces = set() if only_hex else {t for s in tet_sols for t in s.surfaces}
    cap_tags = _share_caps(gmsh, hex_sols, store, tet_surfaces)
    if tet_sols and only_hex:
        gmsh.model.removeEntities([(3, s.tag) for s in tet_sols], recursive=False)
    elif tet_sols:
        gmsh.option.setNumber("Mesh.Renumber", 0)  # keep the tags the hexahedra refer to
        gmsh.option.setNumber("Mesh.MeshOnlyEmpty", 1)  # the surfaces as they are
        try:
            gmsh.model.mesh.generate(3)
        except Exception as exc:  # gmsh's own failure on a solid: reported
            tet_error = " ".join(str(exc).split())
    base = int(gmsh.model.mesh.getMaxNodeTag()) + 1
    new_xyz = np.vstack(store.new_xyz) if store.new_xyz else np.zeros((0, 3))
    new_solid = np.asarray(store.new_solid, dtype=np.int64)
    tag_of_new = base + np.arange(len(new_xyz))
    for p, t in cap_tags.items():  # the nodes already in the shared end faces' meshes
        tag_of_new[p] = t
    etag = int(gmsh.model.mesh.getMaxElementTag()) + 1
    for s in hex_sols:
        gmsh.model.addDiscreteEntity(3, s.tag, s.surfaces)
        mine = np.flatnonzero(new_solid == s.tag)
        mine = mine[tag_of_new[mine] >= base]
        if len(mine):
            gmsh.model.mesh.addNodes(3, s.tag, tag_of_new[mine].tolist(),
                                     new_xyz[mine].ravel().tolist())
        h = s.hexes.copy()
        h[h < 0] = tag_of_new[-1 - h[h < 0]]
        tags = np.arange(etag, etag + len(h))
        etag += len(h)
        gmsh.model.mesh.addElementsByType(s.tag, _HEX, tags.tolist(), h.ravel().tolist())
    for s in sols:
        if s.tag in hex_tags or not only_hex:
            gmsh.model.addPhysicalGroup(3, [s.tag], name=f"solid{s.tag}")
    return _collect(gmsh, sols, hex_tags, cad_volume, only_hex, tet_error, notes, size, layers)


def _end_touches(sol: _Solid, e: int, surf: dict, tag_of_row, tet_surfaces: set) -> bool:
    """Whether end ``e`` (0 or -1) of the solid's walls bounds a cap shared with a
    tetrahedral solid."""
    ring = set().union(*(set(g[e].tolist()) for g in sol.walls))
    return any(set(tag_of_row[_surface_nodes(surf[t])].tolist()) & ring
               for t in sol.caps if t in tet_surfaces)


def _share_caps(gmsh, hex_sols: list[_Solid], store: _Nodes, tet_surfaces: set) -> dict:
    """Give the end caps that hex solids share with tetrahedral ones the hexahedra's end
    faces as their surface mesh (so gmsh's tetrahedra meet them through pyramids):
    the cap's own mesh is cleared, the new nodes on it get tags now (before the
    tetrahedra's); returns provisional index -> tag of those nodes."""
    out: dict[int, int] = {}
    nxt = int(gmsh.model.mesh.getMaxNodeTag()) + 1
    etag = int(gmsh.model.mesh.getMaxElementTag()) + 1
    for s in hex_sols:
        for e, faces in s.end_faces.items():
            caps = [t for t in s.end_caps.get(e, []) if t in tet_surfaces]
            if not caps:
                continue
            if len(caps) == len(s.end_caps[e]) == 1:
                owner = np.full(len(faces), caps[0])
            else:  # a cap split in faces: each quad to the face holding its centre
                ctr = store.xyz(faces).mean(axis=1)
                owner = np.zeros(len(faces), dtype=np.int64)
                for t in s.end_caps[e]:
                    inside = [gmsh.model.isInside(2, t, c.tolist()) > 0 for c in ctr]
                    owner[np.asarray(inside) & (owner == 0)] = t
                if (owner == 0).any():
                    s.notes.append(f"solid {s.tag}: an end face shared with a tetrahedral "
                                   "solid could not take the hexahedra's faces")
                    continue
            for t in set(owner.tolist()) & tet_surfaces:  # (clear() would make gmsh
                gmsh.model.mesh.removeElements(2, t)        # mesh all surfaces again)
            for t in sorted(set(owner.tolist())):
                if t not in tet_surfaces:
                    continue
                f = faces[owner == t]
                new = sorted({int(i) for i in f.ravel() if i < 0 and -1 - i not in out})
                tags = list(range(nxt, nxt + len(new)))
                nxt += len(new)
                out.update({-1 - i: tg for i, tg in zip(new, tags, strict=True)})
                if new:
                    gmsh.model.mesh.addNodes(2, t, tags, store.xyz(np.array(new)).ravel().tolist())
                conn = np.where(f < 0, 0, f)
                neg = f < 0
                conn[neg] = [out[-1 - i] for i in f[neg].tolist()]
                gmsh.model.mesh.addElementsByType(t, 3, list(range(etag, etag + len(f))),
                                                  conn.ravel().tolist())
                etag += len(f)
            s.info["shared_end_faces"] = sorted(set(s.info.get("shared_end_faces", []))
                                                | set(owner.tolist()))
    return out


def _orientation_perm(x: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Per element the column order that orients it positively (the faces swapped where
    its volume is negative)."""
    neg = hex_volumes(x, local) < 0
    perm = np.tile(np.arange(8), (len(local), 1))
    perm[neg] = [4, 5, 6, 7, 0, 1, 2, 3]
    return perm


def _collect(gmsh, sols: list[_Solid], hex_tags: set[int], cad_volume: dict, only_hex: bool,
             tet_error: str | None, notes: list[str], size: float, layers) -> VolumeMesh:
    ntags, coords, _ = gmsh.model.mesh.getNodes()
    ntags = np.asarray(ntags, dtype=np.int64)
    xyz = np.asarray(coords, dtype=float).reshape(-1, 3)
    row = np.full(int(ntags.max()) + 1, -1, dtype=np.int64)
    row[ntags] = np.arange(len(ntags))
    elements: dict[int, list] = {}
    solid_of: dict[int, list] = {}
    quality: dict[int, list] = {}
    entries = []
    for s in sols:
        present = gmsh.model.getEntities(3)
        types, etags, enodes = ((gmsh.model.mesh.getElements(3, s.tag))
                                if (3, s.tag) in present else ([], [], []))
        counts, qs, qi = {}, [], []
        for t, et, en in zip(types, etags, enodes, strict=True):
            t = int(t)
            k = gmsh.model.mesh.getElementProperties(t)[3]
            conn = row[np.asarray(en, dtype=np.int64)].reshape(-1, k)
            q = np.asarray(gmsh.model.mesh.getElementQualities(list(et), "minSJ"))
            qi.append(np.asarray(gmsh.model.mesh.getElementQualities(list(et), "minSICN")))
            elements.setdefault(t, []).append(conn)
            solid_of.setdefault(t, []).append(np.full(len(conn), s.tag))
            quality.setdefault(t, []).append(q)
            counts[t] = len(conn)
            qs.append(q)
        q_all = np.concatenate(qs) if qs else np.zeros(0)
        if s.tag in hex_tags:
            kind = s.kind
        elif only_hex:
            kind = f"skipped (only_hex): {s.reason}"
        elif tet_error is not None:
            kind = f"not meshed: {tet_error} ({s.reason})"
        else:
            kind = f"tetrahedra: {s.reason}"
        e = {"volume": s.tag, "kind": kind, "hex": s.tag in hex_tags,
             "cad_volume": round(cad_volume[s.tag], 9), **_solid_summary(counts, q_all),
             "min_sicn": mq.quality_stats(np.concatenate(qi) if qi else np.zeros(0))}
        if s.tag in hex_tags:
            h = row[np.asarray(gmsh.model.mesh.getElements(3, s.tag)[2][0],
                               dtype=np.int64)].reshape(-1, 8)
            vol = hex_volumes(xyz, h)
            e["mesh_volume"] = round(float(vol.sum()), 9)
            e["inverted"] = int((vol <= 0).sum())
            e.update(s.info)
        entries.append(e)
    elements = {t: np.vstack(v) for t, v in elements.items()}
    solid_of = {t: np.concatenate(v) for t, v in solid_of.items()}
    quality = {t: np.concatenate(v) for t, v in quality.items()}
    types = {t: len(v) for t, v in elements.items()}
    q_all = np.concatenate(list(quality.values())) if quality else np.zeros(0)
    hex_q = quality.get(_HEX, np.zeros(0))
    shared = sorted({t for s in sols for t in s.info.get("shared_end_faces", [])})
    tets_near_caps = [v for v in _tets_on_caps(sols, hex_tags, only_hex)
                      if not set(shared) >= (set(next(s for s in sols if s.tag == v).surfaces)
                                             & {t for s in sols if s.tag in hex_tags
                                                for t in s.caps})]
    if shared:
        notes.append(f"end face(s) {shared} shared by hex and tetrahedral solids carry the "
                     "hexahedra's faces: conforming there (pyramids)")
    if tets_near_caps:
        notes.append(f"solid(s) {tets_near_caps} (tetrahedra) share an end face with a hex "
                     "solid that could not take the hexahedra's faces: not conforming there")
    walls = {t for s in sols if s.tag in hex_tags for w in s.wall_surfaces for t in w}
    touching = [s.tag for s in sols if s.tag not in hex_tags and walls & set(s.surfaces)]
    if touching and not only_hex:
        notes.append(f"solid(s) {touching} (tetrahedra) share pipe walls with hex solids: "
                     "conforming there (pyramids on the wall quadrangles)")
    report = {"solids": entries, "overall": _solid_summary(types, q_all),
              "hex": {"solids": sorted(hex_tags), **_solid_summary(
                  {_HEX: len(hex_q)} if len(hex_q) else {}, hex_q)},
              "other_solids": [e["volume"] for e in entries if not e["hex"]],
              "only_hex": only_hex, "layers": layers, "size": size,
              "requested_elements": int(round(sum(cad_volume.values()) / size ** 3)),
              "notes": notes}
    return VolumeMesh(xyz, ntags, elements, solid_of, quality, report)


def _tets_on_caps(sols: list[_Solid], hex_tags: set[int], only_hex: bool) -> list[int]:
    if only_hex:
        return []
    caps = {t for s in sols if s.tag in hex_tags for t in s.caps}
    return [s.tag for s in sols if s.tag not in hex_tags and caps & set(s.surfaces)]


def volume_line(vol: dict) -> str:
    """One line of ``pipeseam mesh --volume``'s summary: the volume mesh overall."""
    o, hx = vol["overall"], vol["hex"]
    q = o["min_sj"]
    share = f"{100 * o['hex_share']:.0f}%" if o["hex_share"] is not None else "-"
    qs = (f", minSJ min {q['min']:.2f} mean {q['mean']:.2f}" if q["min"] is not None else "")
    return (f"pipeseam: volume: {o['elements']} elements, {share} hexahedra{qs}; "
            f"{len(hx['solids'])} of {len(vol['solids'])} solid(s) hex")
