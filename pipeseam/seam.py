"""``solve_seam``: the whole method on one triangulated pipe face.

curvature -> cross-field -> smoothing (or boundary initialisation) -> axis field -> seam.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from pipeseam._blas import one_blas_thread
from pipeseam.axis_field import AxisField, axis_field, parametric_axis
from pipeseam.cross_field import CrossField, FrameField
from pipeseam.curvature import Curvature, principal_curvature
from pipeseam.errors import MeshError, SeamError
from pipeseam.holes import solve_with_holes
from pipeseam.mesh_topology import MeshTopology, validate_mesh
from pipeseam.seam_insertion import insert_polyline
from pipeseam.seam_paths import default_start, edge_only_seam, guided_edge_seam, plain_dijkstra_seam
from pipeseam.smoothing import (
    boundary_aligned_field,
    harmonic_cross_field,
    polish_cross_field,
    smooth_cross_field,
)
from pipeseam.streamline import seam_level_curve
from pipeseam.tracing import face_directions, trace_streamline

__all__ = ["FieldResult", "Seam", "continuous_seam", "estimate_axis_field", "snapped_edge_seam", "solve_seam"]

log = logging.getLogger("pipeseam")

METHODS = ("continuous", "edge", "edge-paper", "dijkstra")
INITS = ("auto", "curvature", "boundary")


@dataclass
class FieldResult:
    """The axis field of a face with how it was obtained.

    Attributes
    ----------
    axis : AxisField or None (None when no singularity-free cross-field was found)
    init : "curvature" or "boundary"
    singularities : singular triangle counts before each smoothing sweep and after the last
    curvature : Curvature
    parametric : dict or None
        With surface derivatives given: whether the surface's own axial direction
        replaced the principal one (:func:`pipeseam.axis_field.parametric_axis`).
    """

    axis: AxisField | None
    init: str
    singularities: list[int]
    curvature: Curvature
    umbilical: bool
    parametric: dict | None = None


@dataclass
class Seam:
    """A solved seam.

    Attributes
    ----------
    polylines : list of (k, 3) float arrays, each running from one loop to the other
    axis : (n, 3) float unit axis direction per input vertex, or None (contingency)
    method : the method actually used: "continuous", "edge", "edge-paper" or "dijkstra"
    mesh : (vertices, faces) of the triangulation the seam lies on (the adjusted one for
        the continuous method, else the input)
    path : list of (k,) int, vertex indices into ``mesh`` along each polyline
    start : int, the start vertex (input index)
    loops : list of (k,) int, the input's boundary loops; ``loops[0]`` holds ``start``
    init : how the cross-field was initialised ("curvature" or "boundary")
    singularities : singular triangles before each smoothing sweep and after the last
    warnings : messages (also logged), e.g. that the contingency was used
    parametric : the axis field is the CAD surface's own axial direction
        (``derivatives`` given and consistent with the principal field), not the
        principal one
    """

    polylines: list[np.ndarray]
    axis: np.ndarray | None
    method: str
    mesh: tuple[np.ndarray, np.ndarray]
    path: list[np.ndarray]
    start: int
    loops: list[np.ndarray]
    init: str = "curvature"
    singularities: list[int] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    parametric: bool = False

    def to_trimesh(self):
        """The seam's triangulation as a ``trimesh.Trimesh`` (for export: ``.export("face.ply")``).

        The seam's vertex indices are kept in ``mesh.metadata["seam_paths"]``.
        """
        import trimesh

        V, F = self.mesh
        tm = trimesh.Trimesh(vertices=V, faces=F, process=False)
        tm.metadata["seam_paths"] = [p.tolist() for p in self.path]
        return tm


@one_blas_thread
def estimate_axis_field(
    topo: MeshTopology,
    loops: list[np.ndarray],
    init: str = "auto",
    *,
    max_sweeps: int = 5,
    polish: int = 5,
    umbilic_threshold: float = 0.2,
    derivatives: tuple[np.ndarray, np.ndarray] | None = None,
) -> FieldResult:
    """Axis field of a 2-loop face (paper 4-6): curvature, cross-field, smoothing, splitting.

    Parameters
    ----------
    init : "auto" | "curvature" | "boundary"
        "auto" uses the boundary-aligned initialisation (Alg. 2) on umbilical faces, where
        the median curvature anisotropy ``|k1 - k2| / (|k1| + |k2|)`` is below
        ``umbilic_threshold``, and also when the curvature field cannot be made singularity-free.
    max_sweeps : int, smoothing sweeps allowed to remove singularities (paper: 5)
    polish : int, extra data-weighted smoothing iterations that average out estimation noise
    derivatives : ((n, 3), (n, 3)) float, optional
        A CAD surface's dS/du and dS/dv at the vertices (NaN rows where unknown): where
        its parameter lines are the pipe's sections and their orthogonal trajectories
        (the axial direction from them within a few degrees of the principal one), that
        direction is the axis field (:func:`pipeseam.axis_field.parametric_axis`).
    """
    if init not in INITS:
        raise ValueError(f"init must be one of {INITS}, got {init!r}")
    curv = principal_curvature(topo.V, topo.F, topo)
    frames = FrameField.build(topo, curv.normals)
    aniso = curv.anisotropy
    umbilical = bool(np.median(aniso) < umbilic_threshold)
    order = ["boundary"] if init == "boundary" else ["curvature"]
    if init == "auto":
        order = ["boundary", "curvature"] if umbilical else ["curvature", "boundary"]
    hist: list[int] = []
    for how in order:
        if how == "curvature":
            cf = CrossField(frames, frames.angle_of(curv.d1))
            data, weight = cf.phi, aniso * topo.degree
        else:
            cf = harmonic_cross_field(boundary_aligned_field(frames, loops), topo.boundary_vertex_mask)
            data, weight = cf.phi, np.zeros(topo.n_vertices)
        res = smooth_cross_field(cf, max_sweeps)
        hist = res.singularities
        if not res.singularity_free:
            continue
        field_ = res.field
        if polish and how == "curvature":
            pol = polish_cross_field(field_, data, weight, iterations=polish)
            if pol.count_singularities() == 0:
                field_ = pol
        af = axis_field(field_, loops)
        if af.consistent:
            info = None
            if derivatives is not None:
                af, info = parametric_axis(af, frames, derivatives)
            return FieldResult(af, how, hist, curv, umbilical, info)
    return FieldResult(None, order[-1], hist, curv, umbilical)


def _check_derivatives(derivatives, n: int) -> tuple[np.ndarray, np.ndarray] | None:
    """``derivatives`` as two ``(n, 3)`` float arrays (NaN allowed), or MeshError."""
    if derivatives is None:
        return None
    try:
        du, dv = (np.asarray(d, dtype=float) for d in derivatives)
    except (TypeError, ValueError):
        raise MeshError("derivatives must be a pair (dS/du, dS/dv) of (n, 3) float arrays") from None
    for name, d in (("dS/du", du), ("dS/dv", dv)):
        if d.shape != (n, 3):
            raise MeshError(f"derivatives: {name} has shape {d.shape}, the mesh has {n} vertices: expected ({n}, 3)")
        if np.isinf(d).any():
            raise MeshError(f"derivatives: {name} has infinite values (use NaN rows where unknown)")
    return du, dv


def _median_aspect(topo: MeshTopology) -> float:
    """Median over triangles of longest edge / its altitude (about 1.15 for equilateral)."""
    return float(np.median(topo.longest_side_sq / (2.0 * topo.face_areas)))


def _streamline_curve(topo: MeshTopology, axis, loops, start: int, anisotropy: float, weight, use_trace=True):
    """The seam curve: a face-by-face trace guides a band solve of the streamline function."""
    fdir = face_directions(topo, axis)
    try:
        sl = trace_streamline(topo, fdir, start, loops[1])
        guide = np.unique(topo.F[sl.faces])
        sl = sl.snapped(topo)
    except SeamError:
        sl = None
        guide = edge_only_seam(topo, axis, start, loops[1], weight)
    circ, curve, kind = seam_level_curve(topo, axis, loops, start, guide, anisotropy, trace=sl if use_trace else None)
    # the band's sides force a loop-to-loop curve even for a field that does not run from
    # loop to loop: accept the curve only if it follows the field
    seg = np.diff(curve.points, axis=0)
    length = np.linalg.norm(seg, axis=1)
    keep = length > 0
    fd = fdir[curve.faces[keep]]
    cos2 = ((seg[keep] * fd).sum(1) / length[keep]) ** 2
    mis = float(np.sum((1 - cos2) * length[keep]) / max(length[keep].sum(), 1e-300))
    if mis > 0.25:
        raise SeamError(
            f"the seam curve does not follow the axis field (mean misalignment {mis:.2f}, "
            "sin^2 of the angle): the face is probably not a pipe"
        )
    return circ, curve, kind


SNAP = 0.1


def _point_polyline_distance(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """(k,) distance of each point P (k, 3) from the polyline Q (q, 3), in chunks."""
    a, b = Q[:-1], Q[1:]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(1), 1e-300)
    out = np.empty(len(P))
    for s in range(0, len(P), 256):
        p = P[s : s + 256, None, :]
        t = np.clip(((p - a) * ab).sum(2) / L2, 0.0, 1.0)
        d = p - (a + t[..., None] * ab)
        out[s : s + 256] = np.sqrt((d * d).sum(2).min(1))
    return out


def _hausdorff(A: np.ndarray, B: np.ndarray) -> float:
    """Symmetric Hausdorff distance between two polylines' vertices and the other polyline."""
    if len(A) < 2 or len(B) < 2:
        return np.inf
    return float(max(_point_polyline_distance(A, B).max(), _point_polyline_distance(B, A).max()))


def continuous_seam(
    topo: MeshTopology, axis: np.ndarray, loops, start: int, anisotropy: float = 100.0, weight=None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous seam (7.2) inserted into the mesh: ``(V2, F2, path)``; raises SeamError.

    Where the triangulation already has edges along the seam (within ``SNAP`` of a mean edge
    length everywhere: the paper's tolerance-based vertex snapping), that edge path is the
    seam and the mesh is returned unchanged.
    """
    circ, curve, kind = _streamline_curve(topo, axis, loops, start, anisotropy, weight)
    edge_path = guided_edge_seam(topo, circ.offset_from(circ.theta[start]), start, loops[1], axis)
    tol = SNAP * topo.mean_edge_length
    if _hausdorff(topo.V[edge_path], curve.points) <= tol:
        return topo.V, topo.F, edge_path
    try:
        return insert_polyline(topo, curve.nodes, curve.t, curve.faces)
    except SeamError:
        if kind != "trace":
            raise
    _, curve, _ = _streamline_curve(topo, axis, loops, start, anisotropy, weight, use_trace=False)
    return insert_polyline(topo, curve.nodes, curve.t, curve.faces)


def snapped_edge_seam(
    topo: MeshTopology, axis: np.ndarray, loops, start: int, anisotropy: float = 100.0, weight=None
) -> np.ndarray:
    """Edge-only seam hugging the continuous seam's streamline function; raises SeamError."""
    circ, _, _ = _streamline_curve(topo, axis, loops, start, anisotropy, weight)
    return guided_edge_seam(topo, circ.offset_from(circ.theta[start]), start, loops[1], axis)


@one_blas_thread
def solve_seam(
    vertices,
    faces,
    method: str = "continuous",
    start: int | None = None,
    *,
    init: str = "auto",
    weight: float | None = None,
    anisotropy: float = 100.0,
    max_sweeps: int = 5,
    holes: bool = True,
    end_loops: tuple[int, int] | None = None,
    derivatives: tuple[np.ndarray, np.ndarray] | None = None,
) -> Seam:
    """Solve an axially aligned seam on a triangulated pipe face (2 loops, or more with holes).

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int, any integer dtype, consistently oriented
    method : "continuous" | "edge" | "edge-paper" | "dijkstra"
        "continuous" (default): the axis-field streamline across triangles, taken as a level
        curve of a globally solved circumferential function, then inserted into the
        triangulation (``seam.mesh`` is the adjusted mesh); "edge": the mesh-edge path that
        hugs that same curve (the mesh is unchanged); "edge-paper": the paper's
        misalignment-biased Dijkstra (7.1, Eqs. 11-12) exactly; "dijkstra": plain shortest
        path, the contingency (7.3), also used automatically when no singularity-free
        cross-field is found or the streamline cannot reach the other loop.
    start : int, optional
        Start vertex, on one of the two loops; default: the vertex with the most edges on
        the loop holding the lowest vertex index (the paper's preference).
    init : "auto" | "curvature" | "boundary", cross-field initialisation
    weight : float, optional, ``r`` of Eq. 11 in model units (default 4 mean edge lengths),
        for "edge-paper"
    anisotropy : float, weight ``K`` of the along-axis derivative in the circumferential
        function ("continuous" and "edge")
    max_sweeps : int, smoothing sweeps allowed to make the cross-field singularity-free (paper: 5)
    holes : bool
        Accept faces with more than 2 loops (paper 3.4, :mod:`pipeseam.holes`): the two
        pipe ends are the loops of largest perimeter (near-ties: the pair farthest apart),
        the other loops are filled with smooth patches, the filled face is solved and the
        fill removed again. ``start`` must then lie on an end loop. The seam is returned as
        its portions outside the holes (``polylines`` and ``path`` may hold several, each
        starting and ending on a loop), ``mesh`` is the (adjusted) triangulation without
        the fill, the input's vertices keeping their indices, and ``loops`` lists the two
        end loops first, then the holes. ``False``: such faces raise MeshError.
    end_loops : (int, int), optional
        With holes: a vertex on each of the pipe's two end loops, when the caller knows
        them (a B-rep face's native seam joins its ends); default: the rule above.
    derivatives : ((n, 3), (n, 3)) float, optional
        The CAD surface's dS/du and dS/dv at the vertices, when the mesh comes from one
        (:func:`estimate_axis_field`): where its parameter lines are the pipe's sections
        and their orthogonal trajectories, the seam follows those (exact on sweeps whose
        radius varies along a bend, where the principal lines drift a few degrees).

    Returns
    -------
    Seam

    Raises
    ------
    MeshError
        The mesh is not a valid annulus or (with ``holes``) annulus with holes (see
        :func:`validate_mesh`), or ``start`` is not a boundary vertex of an end loop.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    V, F, topo = validate_mesh(vertices, faces, max_loops=None if holes else 2)
    derivatives = _check_derivatives(derivatives, len(V))
    if len(topo.loops) > 2:
        kw = dict(init=init, weight=weight, anisotropy=anisotropy, max_sweeps=max_sweeps,
                  derivatives=derivatives)
        return solve_with_holes(solve_seam, V, F, topo, method, start, end_loops=end_loops, **kw)
    loops = list(topo.loops)
    if start is None:
        start = default_start(topo, loops[0])
    else:
        start = int(start)
        where = [k for k, lp in enumerate(loops) if np.any(lp == start)]
        if not where:
            raise MeshError(f"start vertex {start} is not on a boundary loop of the face")
        if where[0] == 1:
            loops = loops[::-1]
    warnings: list[str] = []
    aspect = _median_aspect(topo)
    if aspect > 4.0:
        msg = (
            f"triangles are elongated (median aspect ratio {aspect:.1f}): the 1-ring curvature fit "
            "needs roughly isotropic triangles; refine the mesh for an accurate seam"
        )
        log.warning(msg)
        warnings.append(msg)
    fr = (estimate_axis_field(topo, loops, init, max_sweeps=max_sweeps, derivatives=derivatives)
          if method != "dijkstra" else None)
    axis = fr.axis.axis if fr is not None and fr.axis is not None else None
    used = method
    if method != "dijkstra" and axis is None:
        msg = (
            "no singularity-free cross-field could be found "
            f"(singular triangles per sweep: {fr.singularities}); used the plain Dijkstra contingency"
        )
        log.warning(msg)
        warnings.append(msg)
        used = "dijkstra"
    mesh = (V, np.asarray(faces, dtype=np.int64))  # the input's triangles, in the input's order
    if used in ("continuous", "edge"):
        try:
            if used == "continuous":
                V2, F2, path = continuous_seam(topo, axis, loops, start, anisotropy, weight)
                mesh = (V2, F2)
            else:
                path = snapped_edge_seam(topo, axis, loops, start, anisotropy, weight)
        except SeamError as exc:
            msg = f"the {used} seam failed ({exc}); used the plain Dijkstra contingency"
            log.warning(msg)
            warnings.append(msg)
            used = "dijkstra"
    if used == "dijkstra":
        path = plain_dijkstra_seam(topo, start, loops[1])
    elif used == "edge-paper":
        path = edge_only_seam(topo, axis, start, loops[1], weight)
    return Seam(
        polylines=[mesh[0][path]],
        axis=axis,
        method=used,
        mesh=mesh,
        path=[path],
        start=start,
        loops=loops,
        init=fr.init if fr is not None else "none",
        singularities=fr.singularities if fr is not None else [],
        warnings=warnings,
        parametric=bool(fr is not None and fr.parametric and fr.parametric["applied"]),
    )
