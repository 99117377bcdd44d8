"""Measures of a surface quad mesh: element quality, irregular nodes, alignment, conformity.

numpy only (the axis direction comes from the core's :func:`pipeseam.estimate_axis_field`);
:mod:`pipeseam.meshing.driver` feeds it the gmsh mesh and puts the numbers into its report.
"""

from __future__ import annotations

import numpy as np

from pipeseam.axis_field import parameter_axis  # noqa: F401  (re-exported: the report's axis)

__all__ = [
    "axis_alignment",
    "edge_use_counts",
    "element_edges",
    "face_axis_field",
    "gmsh_order",
    "irregular_interior",
    "node_axis_on_edges",
    "parameter_axis",
    "oriented_blocks",
    "quad_quality",
    "quality_stats",
]


def element_edges(quads: np.ndarray, triangles: np.ndarray | None = None) -> np.ndarray:
    """Undirected edges of quads and triangles, one row per element side.

    Parameters
    ----------
    quads : (q, 4) int
        Node indices, in cyclic order.
    triangles : (t, 3) int, optional

    Returns
    -------
    (4 q + 3 t, 2) int
        Each side as ``(min, max)``; an interior edge appears once per adjacent element.
    """
    parts = []
    for el in (quads, triangles):
        if el is None or len(el) == 0:
            continue
        el = np.asarray(el, dtype=np.int64)
        parts.append(np.stack([el, np.roll(el, -1, axis=1)], axis=-1).reshape(-1, 2))
    if not parts:
        return np.zeros((0, 2), dtype=np.int64)
    e = np.vstack(parts)
    return np.sort(e, axis=1)


def edge_use_counts(edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct edges and how many element sides use each.

    Returns
    -------
    unique : (k, 2) int
    counts : (k,) int
        On a conforming mesh of a closed surface every count is 2; a count of 1
        inside the surface is a hanging node or a duplicated node.
    """
    if len(edges) == 0:
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.unique(edges, axis=0, return_counts=True)


def irregular_interior(quads: np.ndarray, triangles: np.ndarray | None = None
                       ) -> tuple[int, int]:
    """Interior nodes whose valence (number of incident edges) is not 4.

    The boundary is where an edge is used by one element only; every other node
    used by the elements is interior.  Triangles count as elements too (a node
    touching a triangle is irregular unless its valence happens to be 4).

    Returns
    -------
    n_irregular, n_interior : int
    """
    uniq, counts = edge_use_counts(element_edges(quads, triangles))
    if len(uniq) == 0:
        return 0, 0
    boundary = np.unique(uniq[counts == 1])
    nodes = np.unique(uniq)
    valence = np.bincount(uniq.ravel(), minlength=int(nodes.max()) + 1)[nodes]
    interior = ~np.isin(nodes, boundary)
    return int(np.count_nonzero(interior & (valence != 4))), int(np.count_nonzero(interior))


def quality_stats(q: np.ndarray) -> dict:
    """``{"min", "p5", "mean"}`` of element qualities (None when there are none)."""
    q = np.asarray(q, dtype=float)
    if len(q) == 0:
        return {"min": None, "p5": None, "mean": None}
    return {"min": round(float(q.min()), 4), "p5": round(float(np.percentile(q, 5)), 4),
            "mean": round(float(q.mean()), 4)}


def _triangulate(quads: np.ndarray, triangles: np.ndarray | None) -> np.ndarray:
    quads = np.asarray(quads, dtype=np.int64).reshape(-1, 4)
    tris = [quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]
    if triangles is not None and len(triangles):
        tris.append(np.asarray(triangles, dtype=np.int64))
    return np.vstack(tris)


def _directed(quads: np.ndarray, tris: np.ndarray) -> set:
    out: set = set()
    for el in (quads, tris):
        if len(el):
            e = np.stack([el, np.roll(el, -1, axis=1)], axis=-1).reshape(-1, 2)
            out.update(map(tuple, e.tolist()))
    return out


def oriented_blocks(blocks: list[tuple[np.ndarray, np.ndarray]]
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Join element blocks (one per patch of a face) with consistent orientation.

    A block whose elements run along a shared edge in the same direction as an
    already accepted block is reversed.

    Parameters
    ----------
    blocks : list of ((q, 4) int, (t, 3) int)

    Returns
    -------
    quads : (Q, 4) int and triangles : (T, 3) int
    """
    blocks = [(np.asarray(q, dtype=np.int64).reshape(-1, 4),
               np.asarray(t, dtype=np.int64).reshape(-1, 3)) for q, t in blocks]
    done = {0}
    seen = _directed(*blocks[0]) if blocks else set()
    while len(done) < len(blocks):
        progress = False
        for j in range(len(blocks)):
            if j in done:
                continue
            d = _directed(*blocks[j])
            rev = {(b, a) for a, b in d}
            if d & seen or rev & seen:
                if d & seen:
                    blocks[j] = (blocks[j][0][:, ::-1], blocks[j][1][:, ::-1])
                    d = rev
                seen |= d
                done.add(j)
                progress = True
        if not progress:  # disconnected blocks: take them as they are
            j = min(set(range(len(blocks))) - done)
            seen |= _directed(*blocks[j])
            done.add(j)
    if not blocks:
        return np.zeros((0, 4), np.int64), np.zeros((0, 3), np.int64)
    return np.vstack([b[0] for b in blocks]), np.vstack([b[1] for b in blocks])


def face_axis_field(nodes: np.ndarray, quads: np.ndarray,
                    triangles: np.ndarray | None = None) -> np.ndarray | None:
    """Per-node unit axis direction of a meshed 2-loop pipe face, from the core solve.

    The quads are split into triangles and :func:`pipeseam.estimate_axis_field` is run
    on that triangulation (curvature, cross-field, smoothing, axis choice).

    Parameters
    ----------
    nodes : (n, 3) float
    quads : (q, 4) int and triangles : (t, 3) int
        The face's elements (indices into ``nodes``), consistently oriented.

    Returns
    -------
    (n, 3) float or None
        Axis directions (rows of nodes the face does not use are zero); None when the
        face is not a 2-loop annulus or has no singularity-free field.
    """
    from pipeseam.errors import PipeseamError
    from pipeseam.mesh_topology import validate_mesh
    from pipeseam.seam import estimate_axis_field

    F = _triangulate(quads, triangles)
    used = np.unique(F)
    remap = np.full(len(nodes), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    try:
        _, _, topo = validate_mesh(nodes[used], remap[F])
        fr = estimate_axis_field(topo, list(topo.loops))
    except (PipeseamError, ValueError, np.linalg.LinAlgError):
        return None
    if fr.axis is None:
        return None
    out = np.zeros((len(nodes), 3))
    out[used] = fr.axis.axis
    return out


def node_axis_on_edges(edges: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Per-edge axis: the mean of the end nodes' axis vectors (signs aligned), unit."""
    a0, a1 = axis[edges[:, 0]], axis[edges[:, 1]]
    sign = np.where(np.einsum("ij,ij->i", a0, a1) < 0, -1.0, 1.0)
    mid = a0 + sign[:, None] * a1
    return mid / np.maximum(np.linalg.norm(mid, axis=1, keepdims=True), 1e-300)


def axis_alignment(nodes: np.ndarray, edges: np.ndarray, edge_axis: np.ndarray) -> dict:
    """Angles between element edges and the axis direction.

    Each edge's angle ``a`` in [0, 90] degrees to the axis line at its mid-point.
    Edges with ``a < 45`` are axial, the others circumferential.

    Parameters
    ----------
    nodes : (n, 3) float
    edges : (k, 2) int
    edge_axis : (k, 3) float, unit axis direction per edge

    Returns
    -------
    dict
        ``axial_deg``: mean ``a`` over the axial edges (0 ideal), ``circumferential_deg``:
        mean ``90 - a`` over the circumferential ones, ``axial_share``: their share.
    """
    if len(edges) == 0:
        return {"axial_deg": None, "circumferential_deg": None, "axial_share": None}
    d = nodes[edges[:, 1]] - nodes[edges[:, 0]]
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    ang = np.degrees(np.arccos(np.clip(np.abs(np.einsum("ij,ij->i", d, edge_axis)), 0.0, 1.0)))
    axial = ang < 45.0
    return {
        "axial_deg": round(float(ang[axial].mean()), 3) if axial.any() else None,
        "circumferential_deg": round(float((90.0 - ang[~axial]).mean()), 3)
        if (~axial).any() else None,
        "axial_share": round(float(axial.mean()), 4),
    }


def _rotation_quality(p: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """gmsh's minSICN of linear quads ``p`` (..., 4, 3) for each of the four node orders
    that start at a corner (..., 4: order ``r`` starts at corner ``r - 1``), made
    negative where that order's reference normal points against the surface's
    ``normal`` (broadcast to (..., 3)).

    gmsh rates a quad by its corners: at corner ``k``, with edges ``a`` and ``b``,
    ``2 |a x b| / (|a|^2 + |b|^2)``, negative where ``a x b`` points against the normal of
    the triangle of the quad's first three nodes (checked against
    ``getElementQualities`` on random twisted and non-convex quads, equal to rounding).
    A non-planar quad on a curved face is so rated by its corners in their own planes,
    not by their shadows in the surface's tangent plane, and the reference depends on
    the node order: a thin quad at a cusp whose first three nodes are almost in a line
    has a reference normal that can tilt anywhere."""
    # component by component (the smoothing calls this on a few quads at a time, where
    # numpy's per-call cost is all: half the time of np.roll, np.cross and einsum, the
    # same values to the bit)
    p = np.asarray(p, dtype=float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    ax, ay, az = x[..., _NEXT] - x, y[..., _NEXT] - y, z[..., _NEXT] - z  # corner k: edges
    bx, by, bz = x[..., _PREV] - x, y[..., _PREV] - y, z[..., _PREV] - z  # to k + 1, k - 1
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx  # a x b
    m = 2 * np.sqrt(cx * cx + cy * cy + cz * cz) / np.maximum(
        (ax * ax + ay * ay + az * az) + (bx * bx + by * by + bz * bz), 1e-300)
    agree = (cx[..., :, None] * cx[..., None, :] + cy[..., :, None] * cy[..., None, :]
             + cz[..., :, None] * cz[..., None, :]) >= 0  # corner k against reference r
    worst = np.where(agree, m[..., :, None], -m[..., :, None]).min(axis=-2)
    n = np.asarray(normal, dtype=float)
    facing = (cx * n[..., None, 0] + cy * n[..., None, 1] + cz * n[..., None, 2]) >= 0
    return np.where(facing, worst, -np.abs(worst))


#: A quad's corners' next and previous corners.
_NEXT, _PREV = np.array([1, 2, 3, 0]), np.array([3, 0, 1, 2])


def _pair_quality(p: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """For the two pairs of opposite corners of quads ``p`` (..., 4, 3), corners 1 and 3
    then 0 and 2 (..., 2): the lesser of gmsh's minSICN with either corner of the pair as
    the reference (:func:`_rotation_quality`).  A quad written from corner 0 (or 1) has
    the first corner of its pair as gmsh's reference, and the second once gmsh reverses
    the face's elements (swaps their second and fourth nodes, as it does when it finds a
    face's mesh facing against the surface): so the pair's rate holds either way (a
    sliver's one quad of the cylinder block went from 0.08 to -0.38 so)."""
    r = _rotation_quality(p, normal)
    return np.stack([np.minimum(r[..., 1], r[..., 3]), np.minimum(r[..., 0], r[..., 2])],
                    axis=-1)


def _corner_quality(p: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """gmsh's minSICN of linear quads ``p`` (..., 4, 3) written in their best node order
    (:func:`gmsh_order`), in either orientation, negative where a quad is flipped against
    the surface's ``normal`` (:func:`_pair_quality`)."""
    r = _rotation_quality(p, normal)  # the better pair, without stacking the two
    return np.maximum(np.minimum(r[..., 1], r[..., 3]), np.minimum(r[..., 0], r[..., 2]))


def quad_quality(x: np.ndarray, quads: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Each quad's gmsh minSICN in its best node order, negative also where the quad is
    flipped against the surface's ``normal`` (one vector, or one per quad);
    :func:`_corner_quality`."""
    return _corner_quality(x[quads], np.asarray(normal, dtype=float))


def gmsh_order(x: np.ndarray, quads: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """``quads`` (rows of ``x``) each turned to start at corner 0 or 1, whichever pair of
    reference corners gmsh rates it best with (:func:`_pair_quality`): the same
    elements, rated by gmsh at least as :func:`quad_quality` rates them, in this
    orientation and reversed."""
    quads = np.asarray(quads, dtype=np.int64)
    start = _pair_quality(x[quads], np.asarray(normal, dtype=float)).argmax(axis=-1)
    return np.take_along_axis(quads, (np.arange(4)[None, :] + start[:, None]) % 4, axis=1)
