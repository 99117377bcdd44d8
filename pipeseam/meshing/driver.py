"""Structured quad meshes of seamed models through gmsh (``pipeseam mesh``).

The model is seamed in split mode (every pipe face cut into four-sided patches),
written as BREP and read by gmsh (gmsh bundles its own OCCT: shapes are exchanged by
file only, never by pointer).  Every pipe patch is meshed transfinite and recombined:
a structured quad grid.  Node counts are solved globally so that the mesh is
conforming: the curves that must carry the same number of nodes (opposite sides of
each patch) form equivalence classes, and each class gets ``round(longest / size)``
elements.  The other faces (:mod:`pipeseam.meshing._free_faces`): four-sided ones with
corners of 40-140 degrees (half annuli, rectangles) are transfinite too, their sides in
the same count classes; the rest get gmsh's Frontal-Delaunay for quads with Blossom
recombination, every curve's count chosen so that each face has an even number of
boundary edges (all quads possible); a face that still has triangles, inverted elements
or minSICN below 0.6 is meshed again with other algorithms and keeps the best (so is a
pipe patch with inverted elements or minSICN below :data:`POOR_PATCH`, which keeps an
unstructured mesh, its triangles filled to quads, only where it is clearly better).
The report also says what each face's geometry allows: its sharpest corner and the
minSICN bound that sets (:mod:`pipeseam.meshing._corners`).

``structured=False`` is the anchor: gmsh alone on the unseamed model, quasi-structured
quads (``Mesh.Algorithm = 11``, ``Mesh.RecombineAll = 1``).
"""

from __future__ import annotations

import math
import numbers
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from pipeseam import _options
from pipeseam.errors import PipeseamError, require
from pipeseam.meshing import quality as mq
from pipeseam.meshing._blocks import block_sides, grade_spokes
from pipeseam.meshing._free_faces import (
    ALTERNATIVES,
    APEX_ALGORITHM,
    curve_uses,
    even_boundary_counts,
    four_sided,
    gap_sizes,
    has_apex,
    refined_curves,
    remesh_bad_faces,
    rings,
    score_face,
)
from pipeseam.meshing._patch_sides import (
    curve_points,
    line_spans,
    patch_sides,
    raisable_classes,
    solve_counts,
    union_find,
)

__all__ = ["DEFAULT_MIN_AROUND", "FORMATS", "MeshResult", "SurfaceMesh", "check_min_around", "mesh",
           "mesh_file", "summary_line"]

#: Output formats (by extension) that gmsh writes.
FORMATS = (".msh", ".vtk", ".inp", ".unv", ".bdf", ".mesh")

#: A pipe patch whose transfinite mesh has inverted elements or a minSICN below this
#: (a torus elbow almost as tight as its tube: the elements along its inner side are
#: squeezed to nothing) is meshed again unstructured too, and keeps the better mesh.
POOR_PATCH = 0.3
#: ... and keeps the unstructured mesh only if its minSICN is at least this much higher.
PATCH_MARGIN = 0.1
#: Pipe patches whose minSICN is below this (a tee's saddle loop skews its transfinite
#: grid) have their interior nodes near the worst quads smoothed, the elements kept:
#: still structured, no irregular node (DN15's tee branch: 0.26 -> 0.29).
SMOOTH_PATCH_BELOW = 0.5

#: A pipe patch may be one element long (a band shorter than the size, e.g. a flange's
#: rim) when its grid lines along are alike to within this: its loops are parallel.
#: Where they are not (a bore through a tube's wall, its ends saddles), one element
#: along would be a warped quad, and ``min_elements`` holds.
PARALLEL_LOOPS = 0.1
#: ... and its loop pieces plane: their points' spread off their best plane at most
#: this fraction of their spread in it (the singular values of the centred points).
PLANE_LOOPS = 1e-3

#: Fewest elements around a seamed pipe face unless asked otherwise (``min_around``).
DEFAULT_MIN_AROUND = 8

#: gmsh element type numbers.
_TRI, _QUAD = 2, 3


@dataclass
class SurfaceMesh:
    """The mesh of one gmsh surface (one face of the seamed model).

    Attributes
    ----------
    tag : int
        gmsh surface tag.
    input_face : int
        Index of the input face it comes from (``TopExp.MapShapes_s`` order), -1 if unknown.
    role : str
        The input face's role ("pipe", "near_planar", "other").
    structured : bool
        Meshed transfinite (a pipe patch).
    quads : (q, 4) int
        Quadrilaterals, rows of :attr:`MeshResult.nodes`.
    triangles : (t, 3) int
    quality : (q + t,) float
        gmsh ``minSICN`` per element, quads first.
    """

    tag: int
    input_face: int
    role: str
    structured: bool
    quads: np.ndarray
    triangles: np.ndarray
    quality: np.ndarray
    param: dict = field(default_factory=dict, repr=False)


@dataclass
class MeshResult:
    """What :func:`mesh` produced.

    Attributes
    ----------
    nodes : (n, 3) float
        Node coordinates.
    surfaces : list of SurfaceMesh
    report : dict
        The mesh report (the JSON of ``pipeseam mesh --report``): ``size``,
        ``elements``, ``requested_elements``, ``conforming``, ``overall``, ``pipe`` and
        per input face ``faces``; see :func:`mesh`.
    shape : object
        The seamed shape that was meshed (OCP ``TopoDS_Shape``).
    seam_report : dict or None
        The report of :func:`pipeseam.add_seams` (None for ``structured=False``).
    output : Path or None
        The mesh file written.
    """

    nodes: np.ndarray
    surfaces: list[SurfaceMesh]
    report: dict
    shape: Any = None
    seam_report: dict | None = None
    output: Path | None = None
    curves: dict = field(default_factory=dict)
    volume: Any = None  # hex.VolumeMesh with volume=True


def _face_props(shape) -> tuple[np.ndarray, np.ndarray]:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    from pipeseam.occ import faces_of

    cents, areas = [], []
    for f in faces_of(shape):
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, props, 1e-7)
        c = props.CentreOfMass()
        cents.append((c.X(), c.Y(), c.Z()))
        areas.append(props.Mass())
    return np.array(cents, dtype=float).reshape(-1, 3), np.array(areas, dtype=float)


def _match_surfaces(gmsh, cents: np.ndarray, areas: np.ndarray, scale: float) -> dict[int, int]:
    """gmsh surface tag -> index of the shape's face (by centre of mass and area)."""
    from scipy.optimize import linear_sum_assignment

    tags = [t for _, t in gmsh.model.getEntities(2)]
    gc = np.array([gmsh.model.occ.getCenterOfMass(2, t) for t in tags]).reshape(-1, 3)
    ga = np.array([gmsh.model.occ.getMass(2, t) for t in tags])
    cost = (np.linalg.norm(gc[:, None] - cents[None], axis=2) / scale
            + np.abs(ga[:, None] - areas[None]) / np.maximum(areas[None], 1e-300))
    rows, cols = linear_sum_assignment(cost)
    return {tags[r]: int(c) for r, c in zip(rows, cols, strict=True)}


def _all_read(face_of: dict[int, int], n_faces: int, inp: list[int]) -> None:
    """PipeseamError naming the faces gmsh did not read back (none may be left out)."""
    missing = sorted(set(range(n_faces)) - set(face_of.values()))
    if missing:
        names = ", ".join(f"{k} (input face {inp[k]})" if inp[k] >= 0 else str(k)
                          for k in missing[:10])
        raise PipeseamError(
            f"gmsh read {n_faces - len(missing)} of the seamed model's {n_faces} faces back; "
            f"not read: face {names}{' ...' if len(missing) > 10 else ''} (the face would "
            "be missing from the mesh)")


def _roles(seam_report: dict, n_out: int, structured: bool) -> tuple[list, list, list]:
    """Per output face: input face index, role, and whether it is a pipe patch."""
    inp, role, patch = [-1] * n_out, ["other"] * n_out, [False] * n_out
    for f in seam_report["faces"]:
        outs = f["output_faces"] if structured else [f["index"]]
        for k in outs:
            inp[k], role[k] = f["index"], f["role"]
            patch[k] = structured and f["role"] == "pipe" and bool(f["seams"])
    return inp, role, patch


def _cuts(gmsh, patches: list[int], face_of_patch: dict[int, int]) -> set[int]:
    """Curves between two patches of the same input face (the cuts of split mode)."""
    pset, out = set(patches), set()
    for t in patches:
        for _, c in gmsh.model.getBoundary([(2, t)], oriented=False):
            up = [int(u) for u in gmsh.model.getAdjacencies(1, abs(c))[0]]
            if len(up) == 2 and all(u in pset for u in up) and \
                    face_of_patch[up[0]] == face_of_patch[up[1]]:
                out.add(abs(c))
    return out


def _default_size(shape) -> float:
    from pipeseam.occ.tessellate import model_size

    return model_size(shape) / 40.0


def _elements(gmsh, s: int, row: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    types, etags, enodes = gmsh.model.mesh.getElements(2, s)
    quads, tris, qtags, ttags = np.zeros((0, 4), int), np.zeros((0, 3), int), [], []
    for t, et, en in zip(types, etags, enodes, strict=True):
        en = row[np.asarray(en, dtype=np.int64)]
        if t == _QUAD:
            quads, qtags = en.reshape(-1, 4), list(et)
        elif t == _TRI:
            tris, ttags = en.reshape(-1, 3), list(et)
        else:  # pragma: no cover - second-order elements are not asked for
            raise PipeseamError(f"unexpected gmsh element type {t} on surface {s}")
    tags = qtags + ttags
    q = np.asarray(gmsh.model.mesh.getElementQualities(tags, "minSICN")) if tags else np.zeros(0)
    return quads, tris, q


def _conformity(gmsh, row: np.ndarray, surf_edges: dict[int, set]) -> tuple[bool, int]:
    """Whether every mesh edge of every curve is an element edge of each surface it bounds."""
    bad = 0
    for _, c in gmsh.model.getEntities(1):
        types, _, enodes = gmsh.model.mesh.getElements(1, c)
        if not len(types):
            continue
        e = np.sort(row[np.asarray(enodes[0], dtype=np.int64)].reshape(-1, 2), axis=1)
        ce = set(map(tuple, e.tolist()))
        up, _ = gmsh.model.getAdjacencies(1, c)
        for s in up:
            bad += len(ce - surf_edges.get(int(s), set()))
    return bad == 0, bad


def _summary(surfs: list[SurfaceMesh]) -> dict:
    nq = sum(len(s.quads) for s in surfs)
    nt = sum(len(s.triangles) for s in surfs)
    q = np.concatenate([s.quality for s in surfs]) if surfs else np.zeros(0)
    return {"elements": nq + nt, "quads": nq,
            "quad_share": round(nq / (nq + nt), 4) if nq + nt else None,
            "min_sicn": mq.quality_stats(q)}


#: Faces with a corner sharper than this are listed in ``report["corner_limited"]``
#: (their minSICN cannot reach 0.3: sin(17.5 degrees) = 0.30).
CORNER_NOTE_DEG = 17.5


def _corner_limits(gmsh, faces: list[dict], h: float) -> list[dict]:
    """Each face entry gets its smallest corner angle (``corner_deg``) and the minSICN
    bound it sets (``sicn_bound``, :mod:`pipeseam.meshing._corners`); returns the faces
    with corners under :data:`CORNER_NOTE_DEG`, as ``{"index", "corner_deg",
    "sicn_bound", "min_sicn"}``."""
    from pipeseam.meshing._corners import corner_bound

    out = []
    for f in faces:
        angle, bound = 180.0, 1.0
        for t in f["surfaces"]:
            a, b = corner_bound(gmsh, t, h)
            angle, bound = min(angle, a), min(bound, b)
        f["corner_deg"], f["sicn_bound"] = round(angle, 2), round(bound, 4)
        if angle < CORNER_NOTE_DEG:
            out.append({"index": f["index"], "corner_deg": f["corner_deg"],
                        "sicn_bound": f["sicn_bound"], "min_sicn": f["min_sicn"]["min"]})
    return out


def _face_entry(index: int, role: str, surfs: list[SurfaceMesh], nodes: np.ndarray,
                pipe: bool) -> dict:
    entry = {"index": index, "role": role, "surfaces": [s.tag for s in surfs],
             "structured": all(s.structured for s in surfs), **_summary(surfs)}
    if not pipe:
        return entry
    quads = np.vstack([s.quads for s in surfs])
    tris = np.vstack([s.triangles for s in surfs])
    irr, interior = mq.irregular_interior(quads, tris)
    entry.update({"interior_nodes": interior, "irregular_interior": irr,
                  "irregular_share": round(irr / interior, 5) if interior else 0.0})
    blocks = [(s.quads, s.triangles) for s in surfs]
    axis = mq.face_axis_field(nodes, *mq.oriented_blocks(blocks))
    entry["axis_angle_deg"] = entry["circumferential_angle_deg"] = None
    entry["axis_angle_core_deg"] = None
    if axis is None or not len(quads):
        return entry
    edges = np.vstack([s.param["edges"] for s in surfs])
    hint = mq.node_axis_on_edges(edges, axis)
    core = mq.axis_alignment(nodes, edges, hint)
    entry["axis_angle_core_deg"] = core["axial_deg"]
    du, dv, nn = (np.vstack([s.param[k] for s in surfs]) for k in ("du", "dv", "normal"))
    par = mq.parameter_axis(du, dv, nn, hint)
    al = mq.axis_alignment(nodes, edges, par) if par is not None else core
    entry["axis_angle_deg"] = al["axial_deg"]
    entry["circumferential_angle_deg"] = al["circumferential_deg"]
    return entry


def _parameter_directions(gmsh, s: int, nodes: np.ndarray, quads: np.ndarray) -> dict:
    """Surface derivatives and normals at the mid-points of the quads' edges."""
    edges = np.unique(mq.element_edges(quads), axis=0)
    if not len(edges):
        z = np.zeros((0, 3))
        return {"edges": edges.reshape(-1, 2), "du": z, "dv": z, "normal": z}
    from pipeseam.meshing._free_faces import surface_uv

    mid = 0.5 * (nodes[edges[:, 0]] + nodes[edges[:, 1]])
    length = np.linalg.norm(nodes[edges[:, 0]] - nodes[edges[:, 1]], axis=1)
    uv = surface_uv(gmsh, s, mid, 0.25 * float(np.median(length))).ravel().tolist()
    d = np.asarray(gmsh.model.getDerivative(2, s, uv)).reshape(-1, 6)
    n = np.asarray(gmsh.model.getNormal(s, uv)).reshape(-1, 3)
    return {"edges": edges, "du": d[:, :3], "dv": d[:, 3:], "normal": n}


def _pipe_summary(faces: list[dict], surfs: list[SurfaceMesh]) -> dict:
    pipes = [f for f in faces if f["role"] == "pipe"]
    ps = [s for s in surfs if s.role == "pipe"]
    out = _summary(ps)
    irr = sum(f.get("irregular_interior", 0) for f in pipes)
    inn = sum(f.get("interior_nodes", 0) for f in pipes)
    out["irregular_share"] = round(irr / inn, 5) if inn else 0.0
    angles = [(f["axis_angle_deg"], f["elements"]) for f in pipes
              if f.get("axis_angle_deg") is not None]
    out["axis_angle_deg"] = round(sum(a * n for a, n in angles) / sum(n for _, n in angles),
                                  3) if angles else None
    out["faces"] = len(pipes)
    return out


def mesh(shape: Any, size: float | None = None, output: str | Path | None = None, *,
         structured: bool = True, seam_report: dict | None = None,
         min_elements: int = 2, counts: str = "balanced",
         min_around: int = DEFAULT_MIN_AROUND, conformal: bool = True,
         volume: bool = False, layers: int | None = None, only_hex: bool = False,
         **seam_options: Any) -> MeshResult:
    """Seam a model (split mode) and mesh it with gmsh: structured quads on the pipe faces.

    Parameters
    ----------
    shape : TopoDS_Shape, CadQuery or build123d shape
        The model.
    size : float, optional
        Target element size in model units; default 1/40 of the bounding-box diagonal.
    output : str or Path, optional
        Write the mesh here; the format follows the extension (:data:`FORMATS`:
        ``.msh``, ``.vtk``, ``.inp`` (Abaqus/CalculiX), ...).
    structured : bool
        True: our seams and transfinite patches.  False: gmsh alone on the unseamed
        model (quasi-structured quads, ``Mesh.Algorithm = 11``, ``RecombineAll``), for
        comparison.
    seam_report : dict, optional
        With ``structured=False``: the report of :func:`pipeseam.add_seams` on the same
        shape, for the face roles (else they are classified afresh).
    min_elements : int
        Fewest elements on a side of a patch; a pipe patch's cuts (along the axis) may
        have one, where the face is shorter than the size (a flange's rim).
    counts : {"balanced", "longest"}
        Node counts of a class of curves that must match (opposite sides of patches):
        from the geometric mean of their lengths / size (default; the aspect ratios of
        the elements are spread evenly, over a fillet ring and the thinner cylinder it
        joins, and where the patches' grid lines between those curves are much shorter
        or longer, e.g. the intrados and the extrados of an elbow seamed at its side,
        the count moves towards balancing them) or from the longest / size.
    min_around : int
        Fewest elements around a seamed pipe face (default 8): where the size gives
        fewer, this many are used instead, and the report says so (``raised_around``,
        ``notes``).
    conformal : bool
        With ``structured``: solids that share or touch faces are first given common
        faces (OCCT's general fuse), so that a shared face carries one mesh; the seams,
        the report's faces and the mesh are then those of the conformal model
        (``report["conformal"]``: solids and faces before and after).
    volume : bool
        Also mesh the solids (:mod:`pipeseam.meshing.hex`): hexahedra on the pipe-like
        solids (hollow pipes: layers through the wall; rods: an O-grid), gmsh's
        tetrahedra on the others; ``report["volume"]`` per solid and overall (kind,
        element counts, ``hex_share``, ``min_sj`` {min, p5, mean}), ``result.volume``
        the elements; the output file then holds the volume elements, one physical
        group (element set) per solid.
    layers : int, optional
        With ``volume``: elements through a hollow pipe's wall (default from the size,
        at least 2).
    only_hex : bool
        With ``volume``: leave the solids that are not pipe-like unmeshed (reported).
    **seam_options
        Passed to :func:`pipeseam.add_seams` (``linear_deflection``, ``tolerance``, ...).

    Returns
    -------
    MeshResult
        ``.report``: ``size``, ``structured``, ``nodes``, ``elements``,
        ``requested_elements`` (total area / size**2), ``conforming`` (every curve's mesh
        edges are element edges of every surface it bounds) and ``nonconforming_edges``,
        ``overall`` and ``pipe`` summaries (``quad_share``, ``min_sicn`` {min, p5, mean},
        for pipes also ``irregular_share`` of interior nodes with valence != 4 and
        ``axis_angle_deg``, the mean angle of axial element edges to the axis direction:
        orthogonal, in the tangent plane, to the surface's circumferential parameter
        direction, the parameter chosen by the axis field of the core solve on the
        face's mesh (``axis_angle_core_deg``: to that field itself)), ``min_around`` and
        ``raised_around`` (the pipe faces given more elements around than the size
        gives: ``{"index", "from", "to"}``), ``notes``, and ``faces``: the same per
        input face (pipe patches also ``elements_around``).

    Raises
    ------
    MissingDependencyError
        gmsh (``pip install 'pipeseam[mesh]'``) or OCP is missing.
    PipeseamError
        An unknown output extension, a non-positive size or a bad ``min_around``.
    """
    require("OCP", "cad")
    gmsh = require("gmsh", "mesh")
    from pipeseam.occ.io import to_topods

    if output is not None and Path(output).suffix.lower() not in FORMATS:
        raise PipeseamError(f"{output}: unknown mesh format (use one of {', '.join(FORMATS)})")
    if counts not in ("balanced", "longest"):
        raise PipeseamError(f"counts must be 'balanced' or 'longest', got {counts!r}")
    size = _options.positive("size", size)  # the checks every front end shares
    min_elements = _options.count("min_elements", min_elements)
    _options.check_outputs([], [("output", output)], make_folders=("output",))
    min_around = check_min_around(min_around)
    if volume:
        from pipeseam.meshing.hex import check_layers

        layers = check_layers(layers)
    src = to_topods(shape)
    conformal_info, plain = None, None
    if structured:
        res, conformal_info, plain = _seam(src, conformal, seam_options)
        model, seam_report = to_topods(res.shape), res.report
    else:
        model = src
        if seam_report is None:
            seam_report = _classify_only(src)
    h = float(size) if size is not None else _default_size(model)
    st = _Settings(h, structured, min_elements, min_around, counts,
                   volume=bool(volume), layers=layers, only_hex=bool(only_hex))
    with _options.atomic_output(output, make_folders=True) as out_tmp:
        result = _mesh_model(gmsh, model, seam_report, st, out_tmp)
        if plain is not None and conformal_info["applied"] and not _all_good(result):
            again = _mesh_model(gmsh, to_topods(plain.shape), plain.report, st, out_tmp)
            if _all_good(again):
                conformal_info.update(applied=False, note=(
                    "the solids were not made conformal: the fused model's mesh had "
                    "triangles or inverted elements, the solids' as they are has none"))
                result, model, seam_report = again, to_topods(plain.shape), plain.report
        empty = _unmeshed(result)
        if empty and structured:  # gmsh failed on a face (and then dropped the mesh of
            # faces near it): the whole model meshed like gmsh alone instead
            result = _mesh_model(gmsh, model, seam_report, replace(st, structured=False),
                                 out_tmp)
            result.report["notes"].append(
                f"gmsh could not mesh face(s) {empty} with the structured layout; the model "
                "was meshed by gmsh's quasi-structured algorithm instead (no transfinite "
                "pipe patches)")
            result.report["fallback"] = {"unmeshed": empty, "algorithm": "quasi-structured"}
            empty = _unmeshed(result)
        if empty:
            raise PipeseamError(f"gmsh could not mesh face(s) {empty} of the model")
    if output is not None:  # written atomically: the temporary name is not the output's
        result.output, result.report["output"] = Path(output), str(output)
    result.shape = model
    result.seam_report = seam_report if structured else None
    result.report["conformal"] = conformal_info
    if conformal_info is not None and conformal_info["solids"] > 1:
        result.report["notes"].append(conformal_info["note"])
    loops = {f["index"]: f.get("loops") for f in seam_report["faces"]}
    for f in result.report["faces"]:
        f["loops"] = loops.get(f["index"])
    return result


def _unmeshed(result: MeshResult) -> list[int]:
    """The input faces with a surface that has no element."""
    return sorted({s.input_face for s in result.surfaces
                   if len(s.quads) + len(s.triangles) == 0})


def _all_good(result: MeshResult) -> bool:
    """All quads and no inverted element."""
    o = result.report["overall"]
    return o["quad_share"] == 1.0 and (o["min_sicn"]["min"] or 0.0) > 0.0


def _mesh_model(gmsh, model, seam_report: dict, st: _Settings, out_tmp) -> MeshResult:
    """One gmsh session on ``model`` (written as BREP, read by gmsh)."""
    from pipeseam.occ.io import quiet_native_output, write_shape

    holed = None
    if st.structured:  # holed pipe faces cut into four-sided blocks (pipeseam.occ.blocks)
        from pipeseam.occ.blocks import split_holed_faces

        holed = split_holed_faces(model, seam_report, st.size)
        model, seam_report, st = holed.shape, holed.seam_report, replace(
            st, blocks=holed.blocks, spokes=holed.spokes)
    cents, areas = _face_props(model)
    inp, role, patch = _roles(seam_report, len(areas), st.structured)
    with tempfile.TemporaryDirectory(prefix="pipeseam_mesh_") as tmp:
        brep = write_shape(model, Path(tmp) / "model.brep")
        with quiet_native_output():  # Ctrl-C stays a KeyboardInterrupt (temp file removed)
            gmsh.initialize(["", "-noenv"], interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            res = _mesh_in_session(gmsh, brep, cents, areas, inp, role, patch, st, out_tmp)
            return res if holed is None else holed.add_to(res) or res
        finally:
            gmsh.finalize()


def _seamed_faces(report: dict) -> int:
    return sum(1 for f in report["faces"] if f["role"] == "pipe" and f["seams"])


def _seam(src, conformal: bool, seam_options: dict) -> tuple[Any, dict | None, Any]:
    """Seam ``src`` (split mode), first made conformal when ``conformal`` and it is an
    assembly; the conformal model is kept only if it loses no seams beyond the faces it
    merged (the seaming of some fused models is weaker: then the solids are seamed and
    meshed as they are, and the report says so).  Returns the seam result, the
    conformal report (None without ``conformal``) and the seam result of the solids as
    they are when the conformal one is kept (else None)."""
    from pipeseam.api import add_seams

    if not conformal:
        return add_seams(src, mode="split", **seam_options), None, None
    from pipeseam.meshing._conformal import make_conformal
    from pipeseam.occ.tessellate import model_size

    fused, info = make_conformal(src, fuzzy=1e-7 * model_size(src))
    if not info["applied"]:
        return add_seams(src, mode="split", **seam_options), info, None
    res = add_seams(fused, mode="split", **seam_options)
    plain = add_seams(src, mode="split", **seam_options)
    merged = max(0, info["faces_before"] - info["faces_after"])
    info["seamed"], info["seamed_apart"] = _seamed_faces(res.report), _seamed_faces(plain.report)
    if info["seamed"] + merged >= info["seamed_apart"]:
        return res, info, plain
    info["applied"] = False
    info["note"] = (f"the solids were not made conformal: seamed apart {info['seamed_apart']} "
                    f"pipe faces, after the general fuse only {info['seamed']}")
    return plain, info, None


def _classify_only(shape) -> dict:
    """A seam-report-like dict of face roles, without seaming (for ``structured=False``)."""
    from pipeseam.occ.classify import classify_faces
    from pipeseam.occ.refine import DEFAULT_ANGULAR_DEFLECTION
    from pipeseam.occ.tessellate import model_size, tessellate

    fms = tessellate(shape, None, DEFAULT_ANGULAR_DEFLECTION)
    roles = classify_faces(fms, model_size(shape))
    return {"faces": [{"index": fm.index, "role": r.role, "seams": [], "loops": len(fm.loops),
                       "output_faces": [fm.index]} for fm, r in zip(fms, roles, strict=True)]}


@dataclass
class _Settings:
    """What :func:`mesh` asks of the gmsh session."""

    size: float
    structured: bool
    min_elements: int = 2
    min_around: int = DEFAULT_MIN_AROUND
    rule: str = "balanced"
    relocate: bool = True
    remesh: bool = True
    volume: bool = False
    layers: int | None = None
    only_hex: bool = False
    blocks: frozenset = frozenset()  # faces that are blocks of holed pipe faces
    spokes: tuple = ()  # their O-grids' spokes (pipeseam.occ.blocks.HoledSplit)


def _around(sides: dict, counts: dict[int, int], inp_of: dict[int, int]) -> dict[int, int]:
    """Input face -> elements around it (the loop sides of its patches, summed)."""
    out: dict[int, int] = {}
    for t, ps in sides.items():
        out[inp_of[t]] = out.get(inp_of[t], 0) + sum(counts[c] for c in ps.sides[1])
    return out


def _local_sizes(sides: dict, lengths: dict, inp_of: dict[int, int], before: dict[int, int],
                 st: _Settings) -> dict[int, float]:
    """Curve -> element size on the pipe faces with fewer than ``st.min_around`` elements
    around: their longer loop over ``st.min_around``, so that the elements keep their
    shape along the pipe too."""
    loop: dict[int, list[float]] = {}
    for t, ps in sides.items():
        acc = loop.setdefault(inp_of[t], [0.0, 0.0])
        for k in (0, 1):
            acc[k] += sum(lengths[c] for c in ps.sides[1 + 2 * k])
    out: dict[int, float] = {}
    for t, ps in sides.items():
        i = inp_of[t]
        if before[i] < st.min_around:
            h = min(st.size, max(loop[i]) / st.min_around)
            for side in ps.sides:
                for c in side:
                    out[c] = min(out.get(c, h), h)
    return out


def _solve_with_quads(sides: dict, quads: dict, lengths: dict, inp_of: dict[int, int],
                      st: _Settings, ring: dict | None = None,
                      gaps: dict[int, float] | None = None,
                      spans: dict[int, list[float]] | None = None,
                      fewest: dict[int, tuple[int, int]] | None = None,
                      pipe_gaps: dict[int, float] | None = None
                      ) -> tuple[dict[int, int], list[dict], dict]:
    """:func:`_solve_patch_counts` with the four-sided other faces ``quads`` made
    transfinite too and the unseamed annuli ``ring`` given equal loops, else (no
    solution) without them; also the quads kept.  ``gaps``: curve -> a smaller element
    size where it runs near another curve of a face (:func:`gap_sizes`)."""
    extra = {**(ring or {}), **quads}
    if extra:
        counts, raised = _solve_patch_counts(sides, lengths, inp_of, st, extra, gaps, spans,
                                             fewest, pipe_gaps)
        if counts:
            return counts, raised, quads
    counts, raised = _solve_patch_counts(sides, lengths, inp_of, st, None, gaps, spans,
                                         fewest, pipe_gaps)
    return counts, raised, {}


def _narrowed(gmsh, faces: list[int], gaps: dict[int, float], h: float) -> dict[int, float]:
    """Planar surface -> the least element size among its curves that ``gaps`` (the
    :func:`gap_sizes` in use) gives more elements than the size would."""
    finer = {c for c, g in gaps.items()
             if round(gmsh.model.occ.getMass(1, c) / g) > round(gmsh.model.occ.getMass(1, c) / h)}
    out: dict[int, float] = {}
    for t in faces:
        got = [gaps[c] for c in curve_uses(gmsh, t) if c in finer]
        if got and gmsh.model.getType(2, t) == "Plane":
            out[t] = min(got)
    return out


#: A pipe patch's loops take a gap's finer size (:func:`_off_pipes`) down to the size
#: over this (with :func:`_squarer`, at most this squared times its elements).
PIPE_GAP_REFINE = 2.0

#: :func:`_squarer` keeps a pipe patch's quads within this aspect ratio: gmsh's minSICN
#: of a rectangle whose sides are a and b is 2ab / (a² + b²), 0.98 at this ratio.
PIPE_GAP_ASPECT = 1.25


def _off_pipes(gaps: dict[int, float], pipes: list, quads: list) -> dict[int, float]:
    """``gaps`` without the curves whose counts reach a pipe patch through opposite sides
    of transfinite faces (a tube's end annulus, thinner than the size: finer round it, the
    pipe's quads would be long and thin instead); but see :func:`_pipe_gaps`."""
    parent, find, on_pipes = _pipe_classes(pipes, quads)
    return {c: g for c, g in gaps.items() if c not in parent or find(c) not in on_pipes}


def _pipe_classes(pipes: list, quads: list):
    """Union-find over the curves of ``pipes`` and ``quads`` linked through opposite sides
    (its parent map and find) and the roots of the classes on pipe patches."""
    parent, find = union_find()
    for p in pipes + quads:
        for a, b in ((0, 2), (1, 3)):
            for c in p.sides[a] + p.sides[b]:
                parent[find(c)] = find(p.sides[a][0])
    return parent, find, {find(c) for p in pipes for side in p.sides for c in side}


def _pipe_gaps(pipes: list, quads: list, h: float, free: dict[int, float]
               ) -> dict[int, float]:
    """Finer sizes for the classes of curves that :func:`_off_pipes` leaves out, from
    ``free``, the gaps measured on the faces meshed unstructured only (not on the rings
    and four-sided faces, whose one element across fits any gap): a class of opposite
    sides that reaches a pipe patch takes its members' least gap, but not below ``h /``
    :data:`PIPE_GAP_REFINE`, and :func:`_squarer` then keeps the patches' quads near
    square (a plate's holes near the plate's edge: their chords, as long as the size,
    faced the edge's fine elements across the web, and the quads between them came out
    at minSICN 0.29)."""
    parent, find, on_pipes = _pipe_classes(pipes, quads)
    least: dict[int, float] = {}
    for c, g in free.items():
        if c in parent and find(c) in on_pipes:
            g = max(g, h / PIPE_GAP_REFINE)
            least[find(c)] = min(least.get(find(c), g), g)
    # whole classes: the pieces of loops that face each other along a patch stay aligned
    return {c: least[find(c)] for c in list(parent) if find(c) in least}


#: Counts solved again at most so often for :func:`_squarer`.
SQUARE_ROUNDS = 4


def _squarer(sides: dict, counts: dict[int, int], before: dict[int, int],
             lengths: dict[int, float], h: float) -> dict[int, float]:
    """Finer sizes for the curves of the pipe patches whose quads ``counts`` make more
    than :data:`PIPE_GAP_ASPECT` times longer one way than the other and longer so than
    the counts ``before`` the gaps of :func:`_pipe_gaps` did (those made the other way
    finer): for the long way's sides, the element length whose count gives that aspect
    ratio, or the one before (counts are rounded: a side 1.4 times a size gets one
    element, not two)."""
    out: dict[int, float] = {}
    for ps in sides.values():
        if not all(ps.sides):
            continue
        span = [sum(lengths[c] for c in side) for side in ps.sides]

        def elements(n, ps=ps, span=span):
            return [span[k] / max(1, sum(n.get(c, 1) for c in side))
                    for k, side in enumerate(ps.sides)]

        el, el0 = elements(counts), elements(before)
        for k in (0, 1):
            across = (k + 1, (k + 3) % 4)
            fine, fine0 = min(el[j] for j in across), min(el0[j] for j in across)
            if fine >= fine0 * (1 - 1e-9):
                continue  # not made finer across
            ratio = max(PIPE_GAP_ASPECT, max(el0[k], el0[k + 2]) / fine0)
            if max(el[k], el[k + 2]) <= ratio * fine * (1 + 1e-6):
                continue
            for j in (k, k + 2):
                n = math.ceil(span[j] / (ratio * fine))
                for c in ps.sides[j]:
                    out[c] = min(out.get(c, h), 0.999 * span[j] / n)
    return out


def _solve_finer(sides: dict, quads: dict, lengths: dict, inp_of: dict[int, int],
                 st: _Settings, ring: dict, gaps: dict[int, float], spans: dict, fewest: dict,
                 pipe_gaps: dict[int, float], h: float):
    """:func:`_solve_with_quads`, then again with the finer sizes ``pipe_gaps``
    (:func:`_pipe_gaps`) made finer by :func:`_squarer` until its quads are near square
    (at most :data:`SQUARE_ROUNDS` times).  Where a curve comes out with fewer elements
    than the first time (``min_around``'s second solve, which the finer sizes can make
    needless, had raised it), it keeps its count as a size; a solution with such a curve
    is not taken.
    Returns the counts, the raised faces, the four-sided faces kept and the sizes used."""
    got = _solve_with_quads(sides, quads, lengths, inp_of, st, ring, gaps, spans, fewest)
    if not pipe_gaps or not got[0]:
        return (*got, {})
    before, pipe_gaps, first = got[0], dict(pipe_gaps), got
    for _ in range(SQUARE_ROUNDS):
        finer = _solve_with_quads(sides, quads, lengths, inp_of, st, ring, gaps, spans,
                                  fewest, pipe_gaps)
        low = {c: 0.999 * lengths[c] / n for c, n in before.items()
               if finer[0].get(c, n) < n and c in lengths}
        more = low or _squarer(sides, finer[0], before, lengths, h)
        more = {c: g for c, g in more.items() if g < pipe_gaps.get(c, h)}
        got = finer if not low else got
        if not more:
            break
        pipe_gaps.update(more)
    if got is first:
        return (*got, {})
    return (*got, pipe_gaps)


def _parallel_loops(gmsh, ps, spans: dict[int, list[float]]) -> bool:
    """Whether a pipe patch's grid lines along its cuts are alike in length
    (:data:`PARALLEL_LOOPS`) and its loop pieces plane (:data:`PLANE_LOOPS`): a band
    between two parallel plane loops, whose quads stay flat with one element along."""
    got = [spans[side[0]] for side in (ps.sides[0], ps.sides[2])
           if len(side) == 1 and side[0] in spans]
    if not got or max(g[1] for g in got) > (1 + PARALLEL_LOOPS) * min(g[0] for g in got):
        return False
    for side in (ps.sides[1], ps.sides[3]):
        X = np.vstack([curve_points(gmsh, c, 9)[1] for c in side])
        X = X - X.mean(axis=0)
        sv = np.linalg.svd(X, compute_uv=False)
        if sv[-1] > PLANE_LOOPS * sv[0]:
            return False
    return True


def _solve_patch_counts(sides: dict, lengths: dict, inp_of: dict[int, int], st: _Settings,
                        quads: dict | None = None, gaps: dict[int, float] | None = None,
                        spans: dict[int, list[float]] | None = None,
                        fewest: dict[int, tuple[int, int]] | None = None,
                        pipe_gaps: dict[int, float] | None = None
                        ) -> tuple[dict[int, int], list[dict]]:
    """Node counts of the pipe patches' curves (and of the four-sided faces ``quads``),
    at least ``st.min_around`` around each pipe face, the curves of ``gaps`` at their
    sizes there; also the faces whose count around was raised (``{"index", "from",
    "to"}``).  ``spans``: curve -> lengths of the grid lines parallel to it
    (:func:`line_spans`); ``fewest``: surface -> fewest elements on its sides 0 and 2,
    and 1 and 3 (``solve_counts(min_sides=...)``); ``pipe_gaps``: the sizes of
    :func:`_pipe_gaps` (``gaps`` are taken :func:`_off_pipes`).
    """
    args = (list(sides.values()) + list((quads or {}).values()), lengths, st.size,
            st.min_elements, st.rule)
    gaps = _off_pipes(gaps or {}, list(sides.values()), list((quads or {}).values()))
    for c, g in (pipe_gaps or {}).items():
        gaps[c] = min(gaps.get(c, g), g)
    counts = solve_counts(*args, local_size=gaps, spans=spans, min_sides=fewest) or {}
    if not counts:
        return {}, []
    before = _around(sides, counts, inp_of)
    if not before or min(before.values()) >= st.min_around:  # no pipe face, or enough
        return counts, []
    per_face = {i: sum(inp_of[t] == i for t in sides) for i in before}
    least = {t: -(-st.min_around // per_face[inp_of[t]]) for t in sides}
    local = _local_sizes(sides, lengths, inp_of, before, st)
    for c, g in gaps.items():
        local[c] = min(local.get(c, g), g)
    counts = solve_counts(*args, min_loop=least, local_size=local, spans=spans,
                          min_sides=fewest) or {}
    after = _around(sides, counts, inp_of) if counts else {}
    raised = [{"index": i, "from": n, "to": after[i]} for i, n in sorted(before.items())
              if n < st.min_around and i in after]
    return counts, raised


def _structured_unless_better(gmsh, poor: list[int], was: dict, remeshed: dict,
                              sides: dict) -> None:
    """Mesh the ``poor`` pipe patches transfinite again where the unstructured mesh
    :func:`remesh_bad_faces` gave them is not clearly better (by :data:`PATCH_MARGIN`
    in minSICN, or no longer inverted)."""
    from pipeseam.meshing._free_faces import TRANSFINITE, _try

    for t in poor:
        if remeshed.get(t, {}).get("algorithm", 0) == 0 or not was[t].no_inverted:
            continue
        if score_face(gmsh, t).min_sicn < was[t].min_sicn + PATCH_MARGIN \
                and _try(gmsh, [t], TRANSFINITE, {t: sides[t]}):
            remeshed[t].update(algorithm=0, recombination=0)


def _even_again(gmsh, faces: list[int], counts: dict, free_counts: dict, h: float,
                groups: list[list[int]], patch_curves: set[int], free_quads: dict,
                rounds: int = 2) -> list[int]:
    """Where gmsh refined curves while meshing (their counts no longer what was set: it
    does so when a face's boundary cannot be recovered), fix the parity again around
    their new counts and mesh again; a four-sided face whose sides changed is meshed
    unstructured instead (removed from ``free_quads``).  Returns the faces left odd."""
    odd: list[int] = []
    for _ in range(rounds):
        changed = refined_curves(gmsh, {**free_counts, **counts})
        if not changed or set(changed) & patch_curves:
            break
        for t in [t for t, ps in free_quads.items()
                  if any(c in changed for side in ps.sides for c in side)]:
            del free_quads[t]
            gmsh.model.mesh.removeConstraints([(2, t)])
            gmsh.model.mesh.setRecombine(2, t)
            faces = faces + [t]
        keep = [g for g in groups if not set(g) & set(changed)]
        counts.update(changed)
        free_counts, bumped, odd = even_boundary_counts(gmsh, faces, counts, h, keep)
        counts.update(bumped)
        for c, n in {**free_counts, **changed, **bumped}.items():
            gmsh.model.mesh.setTransfiniteCurve(c, n + 1)
        gmsh.model.mesh.clear()
        gmsh.model.mesh.generate(2)
    return odd


def _mesh_in_session(gmsh, brep: Path, cents, areas, inp, role, patch, st: _Settings,
                     output) -> MeshResult:
    h, structured = st.size, st.structured
    gmsh.model.add("pipeseam")
    try:
        gmsh.model.occ.importShapes(str(brep))
        gmsh.model.occ.synchronize()
    except Exception as exc:  # gmsh raises plain Exceptions
        raise PipeseamError(f"gmsh could not read the seamed model back: {exc}") from None
    scale = float(np.ptp(cents, axis=0).max()) if len(cents) > 1 else 1.0
    face_of = _match_surfaces(gmsh, cents, areas, max(scale, h))
    _all_read(face_of, len(areas), inp)
    discs: dict = {}
    if structured and not st.volume:  # disc end caps: a central block and four O-grid
        # blocks (not for volumes: a rod's cap takes its O-grid's end faces)
        from pipeseam.meshing._discs import split_discs

        face_of, discs = split_discs(gmsh, face_of, inp, patch, st, brep)
    tags = sorted(face_of)
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    patches = [t for t in tags if patch[face_of[t]]]
    raised: list[dict] = []
    around: dict[int, int] = {}
    odd: list[int] = []
    free_quads: dict = {}
    narrow: dict[int, float] = {}
    if structured:
        gmsh.option.setNumber("Mesh.Algorithm", ALTERNATIVES[0][0])
        gmsh.option.setNumber("Mesh.RecombinationAlgorithm", ALTERNATIVES[0][1])
        inp_of = {t: inp[face_of[t]] for t in tags}
        cuts = _cuts(gmsh, patches, inp_of)
        sides = {t: patch_sides(gmsh, t, cuts) for t in patches}
        sides = {t: ps for t, ps in sides.items() if ps is not None}
        sides.update(block_sides(gmsh, [t for t in patches if face_of[t] in st.blocks]))
        others = [t for t in tags if t not in sides]
        free_quads = {**four_sided(gmsh, [t for t in others if t not in discs],
                                   _cuts(gmsh, others, inp_of)), **discs}
        ring = rings(gmsh, [t for t in others if t not in free_quads])
        lengths = {c: gmsh.model.occ.getMass(1, c)
                   for ps in [*sides.values(), *free_quads.values(), *ring.values()]
                   for side in ps.sides for c in side}
        # measured apart on the faces meshed unstructured: only those reach the pipes
        unstructured = {t: curve_uses(gmsh, t) for t in others
                        if t not in ring and t not in free_quads}
        free_gaps = gap_sizes(gmsh, unstructured, h)
        gaps = gap_sizes(gmsh, {t: curve_uses(gmsh, t) for t in others
                                if t not in unstructured}, h)
        for c, g in free_gaps.items():
            gaps[c] = min(gaps.get(c, g), g)
        pipe_gaps = _pipe_gaps(list(sides.values()), [*free_quads.values(), *ring.values()], h,
                               free_gaps)
        spans = line_spans(gmsh, [*sides.values(), *free_quads.values()], lengths)
        # one element across: free four-sided faces and annuli (not the disc caps'
        # blocks) either way, pipe bands between parallel plane loops along
        fewest = {**{t: (1, 1) for t in {*ring, *free_quads} - set(discs)},
                  **{t: (1, st.min_elements) for t, ps in sides.items()
                     if face_of[t] not in st.blocks and _parallel_loops(gmsh, ps, spans)}}
        counts, raised, free_quads, pipe_gaps = _solve_finer(
            sides, free_quads, lengths, inp_of, st, ring, gaps, spans, fewest, pipe_gaps, h)
        if not counts:
            sides = {}
        patches = [t for t in patches if t in sides]
        free = [t for t in tags if t not in patches]
        groups = raisable_classes([*sides.values(), *free_quads.values()],
                                  lengths) if counts else []
        free_counts, bumped, odd = even_boundary_counts(
            gmsh, [t for t in free if t not in free_quads], counts, h, groups, gaps)
        counts.update(bumped)
        around = _around(sides, counts, inp_of)
        for c, n in {**free_counts, **counts}.items():
            gmsh.model.mesh.setTransfiniteCurve(c, n + 1)
        used = {**{c: g for c, g in gaps.items() if c in free_counts},
                **_off_pipes(gaps, list(sides.values()), [*free_quads.values(), *ring.values()]),
                **pipe_gaps}
        narrow = _narrowed(gmsh, others, used, h)
        grade_spokes(gmsh, {t: sides[t] for t in patches if face_of[t] in st.blocks}, counts,
                     st.spokes, 1e-3 * h)
        for t in patches:
            gmsh.model.mesh.setTransfiniteSurface(t, "Left", sides[t].corners)
        for t, ps in free_quads.items():
            gmsh.model.mesh.setTransfiniteSurface(t, "Left", ps.corners)
        for t in tags:
            gmsh.model.mesh.setRecombine(2, t)
            if t not in sides and t not in free_quads and has_apex(gmsh, t, h):
                gmsh.model.mesh.setAlgorithm(2, t, APEX_ALGORITHM)  # 8 crashes gmsh there
    else:
        gmsh.option.setNumber("Mesh.Algorithm", 11)  # quasi-structured quads
        gmsh.option.setNumber("Mesh.RecombineAll", 1)
        patches = []
    gmsh.model.mesh.generate(2)
    if structured:
        odd = _even_again(gmsh, [t for t in free if t not in free_quads], counts, free_counts,
                          h, groups, {c for ps in sides.values() for side in ps.sides
                                      for c in side}, free_quads)
    moved = {}
    if structured and st.relocate and patches:
        from pipeseam.meshing._structured import relocate_patches

        moved = relocate_patches(gmsh, [sides[t] for t in patches if face_of[t] not in st.blocks],
                                 inp_of, cuts, h)
    remeshed: dict[int, dict] = {}
    unstructured: list[int] = []
    narrow_faces = sorted({inp[face_of[t]] for t in narrow})
    if structured and st.remesh:
        was = {t: score_face(gmsh, t) for t in patches}
        poor = [t for t in patches if not was[t].no_inverted or was[t].min_sicn < POOR_PATCH]
        remeshed = remesh_bad_faces(gmsh, free + poor,
                                    {**free_quads, **{t: sides[t] for t in poor}},
                                    blossom_only={t for t in poor if was[t].no_inverted},
                                    frontal_only={t for t in poor if was[t].no_inverted
                                                  and gmsh.model.getType(2, t) == "Cone"},
                                    fill=set(poor))
        _structured_unless_better(gmsh, poor, was, remeshed, sides)
        unstructured = sorted({inp[face_of[t]] for t in poor
                               if remeshed.get(t, {}).get("algorithm", 0) != 0})
        patches = [t for t in patches if remeshed.get(t, {}).get("algorithm", 0) == 0]
    if discs:
        from pipeseam.meshing._discs import smooth_discs

        smooth_discs(gmsh, {t: ps for t, ps in discs.items() if t in free_quads}, face_of)
    quadded: dict[int, dict] = {}
    if structured and st.remesh and not st.volume:  # free faces all quads, mended, smoothed
        from pipeseam.meshing._free_faces import improve_faces, quads_only

        configs = {t: (remeshed[t]["algorithm"], remeshed[t]["recombination"])
                   if t in remeshed else ALTERNATIVES[0] for t in free if t not in free_quads}
        quadded = quads_only(gmsh, free, min(score_face(gmsh, t).min_sicn for t in tags),
                             {t: c for t, c in configs.items() if c[0] != 0})
        improve_faces(gmsh, free)
        improve_faces(gmsh, [t for t in patches
                             if score_face(gmsh, t).min_sicn < SMOOTH_PATCH_BELOW], mend=False)

    ntags, coords, _ = gmsh.model.mesh.getNodes()
    ntags = np.asarray(ntags, dtype=np.int64)
    row = np.full(int(ntags.max()) + 1, -1, dtype=np.int64)
    row[ntags] = np.arange(len(ntags))
    nodes = np.asarray(coords, dtype=float).reshape(-1, 3)
    surfs = []
    for t in tags:
        quads, tris, q = _elements(gmsh, t, row)
        k = face_of[t]
        surfs.append(SurfaceMesh(t, inp[k], role[k], t in patches, quads, tris, q))
        if role[k] == "pipe":
            surfs[-1].param = _parameter_directions(gmsh, t, nodes, quads)
    surf_edges = {s.tag: set(map(tuple, mq.element_edges(s.quads, s.triangles).tolist()))
                  for s in surfs}
    conforming, n_bad = _conformity(gmsh, row, surf_edges)
    volume = None
    if st.volume:  # the solids, on this surface mesh (pipeseam.meshing.hex)
        from pipeseam.meshing.hex import build_volumes

        volume = build_volumes(gmsh, nodes, ntags, surfs, h, layers=st.layers,
                               only_hex=st.only_hex)
    if output is not None:
        Path(output).parent.mkdir(parents=True, exist_ok=True)
        gmsh.write(str(output))

    by_face: dict[int, list[SurfaceMesh]] = {}
    for s in surfs:
        by_face.setdefault(s.input_face, []).append(s)
    faces = [_face_entry(i, ss[0].role, ss, nodes, ss[0].role == "pipe")
             for i, ss in sorted(by_face.items())]
    limited = _corner_limits(gmsh, faces, h)
    for f in faces:
        if f["index"] in around:
            f["elements_around"] = around[f["index"]]
    report = {"size": h, "structured": structured, "nodes": int(len(nodes)),
              **{k: v for k, v in _summary(surfs).items() if k == "elements"},
              "requested_elements": int(round(float(np.sum(areas)) / h ** 2)),
              "conforming": conforming, "nonconforming_edges": n_bad,
              "transfinite_patches": len(patches), "relocated": moved,
              "min_around": st.min_around, "raised_around": raised,
              "free_faces": {"transfinite": sorted({inp[face_of[t]] for t in free_quads}),
                             "odd_boundary": sorted({inp[face_of[t]] for t in odd}),
                             "remeshed": [{"index": inp[face_of[t]], "surface": t, **v}
                                          for t, v in sorted(remeshed.items())],
                             "triangles_removed": [
                                 {"index": inp[face_of[t]], "surface": t, **v}
                                 for t, v in sorted(quadded.items())]},
              "notes": _around_notes(raised, st.min_around),
              "overall": _summary(surfs), "pipe": _pipe_summary(faces, surfs),
              "faces": faces, "output": str(output) if output is not None else None}
    report["overall"]["sicn_bound"] = min((f["sicn_bound"] for f in faces), default=1.0)
    report["corner_limited"] = limited
    if limited:
        report["notes"].append(
            f"{len(limited)} face(s) have corners under {CORNER_NOTE_DEG:g} degrees "
            f"(the sharpest {min(f['corner_deg'] for f in limited):.1f}): no quad mesh that "
            "conforms to them has a minSICN much above the sine of that angle "
            "(report['corner_limited'], the faces' 'sicn_bound')")
    if structured and st.remesh and unstructured:
        report["notes"].append(
            f"pipe face(s) {unstructured} meshed unstructured: their transfinite patches "
            f"had inverted elements or minSICN below {POOR_PATCH}, and the unstructured mesh "
            f"is better (by {PATCH_MARGIN} at least where nothing was inverted)")
    report["free_faces"]["pipe_faces_unstructured"] = unstructured
    report["free_faces"]["narrow_gaps"] = narrow_faces
    if narrow_faces:
        least = min(narrow.values())
        report["notes"].append(
            f"planar face(s) {narrow_faces} have curves within less than the size of "
            f"another of their curves: those curves meshed finer (elements down to "
            f"{least:.3g}; the size is {h:.3g}), so that the quads across the gap are not "
            "flat (report['free_faces']['narrow_gaps'])")
    if st.structured and not any(r == "pipe" for r in role):
        report["notes"].append("no pipe faces: every face meshed as a free face (no seams, "
                               "no structured pipe patches)")
    if volume is not None:
        report["volume"] = volume.report
        report["notes"].extend(volume.report["notes"])
    curves = {}
    for _, c in gmsh.model.getEntities(1):
        _, _, en = gmsh.model.mesh.getElements(1, c)
        if len(en):
            curves[c] = row[np.asarray(en[0], dtype=np.int64)].reshape(-1, 2)
    return MeshResult(nodes, surfs, report, output=Path(output) if output else None,
                      curves=curves, volume=volume)


def _around_notes(raised: list[dict], n: int) -> list[str]:
    if not raised:
        return []
    faces = ", ".join(str(r["index"]) for r in raised)
    fewest = min(r["from"] for r in raised)
    return [f"the size gives {fewest} elements around on pipe face(s) {faces}, fewer than "
            f"{n}: {n} or more used (min_around)"]


def check_min_around(value: Any) -> int:
    """``value`` as the fewest elements around a pipe face, or :class:`PipeseamError`.

    Accepts a positive integer (or a float with an integral value, as the command line
    gives); rejects zero, negative, fractional, NaN, infinite and non-numbers.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise PipeseamError(f"min_around must be a positive integer, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 1 or not v.is_integer():
        raise PipeseamError(f"min_around must be a positive integer, got {value!r}")
    return int(v)


def mesh_file(input_path: str | Path, output_path: str | Path,
              report_path: str | Path | None = None, *, size: float | None = None,
              png: str | Path | None = None, png_size: tuple[int, int] = (1000, 800),
              min_around: int = DEFAULT_MIN_AROUND, volume: bool = False,
              layers: int | None = None, only_hex: bool = False) -> dict:
    """Read a model, seam and mesh it, write the mesh (and report, picture); the code
    path of ``pipeseam mesh``.

    Returns
    -------
    dict
        The mesh report with ``input``, ``output`` and ``seams`` (the seam report's
        per-face roles and notes) added.

    Raises
    ------
    pipeseam.occ.BRepError
        Unreadable input.
    PipeseamError
        Unknown output format, bad size; :class:`~pipeseam.errors.PathError` when an
        output would overwrite the input or its folder is missing or read-only.
    """
    import json

    from pipeseam.occ.io import read_shape

    output_path = Path(output_path)
    if output_path.suffix.lower() not in FORMATS:
        raise PipeseamError(f"{output_path}: unknown mesh format "
                            f"(use one of {', '.join(FORMATS)})")
    _options.check_outputs([input_path], [("output", output_path), ("report", report_path),
                                           ("picture", png)], make_folders=("output",))
    min_around = check_min_around(min_around)
    if volume:
        from pipeseam.meshing.hex import check_layers

        layers = check_layers(layers)
    res = mesh(read_shape(input_path), size=size, output=output_path, min_around=min_around,
               volume=volume, layers=layers, only_hex=only_hex)
    report = {"input": str(input_path), **res.report, "output": str(output_path),
              "seams": {"valid": res.seam_report["valid"], "note": res.seam_report["note"],
                        "faces": [{k: f[k] for k in ("index", "role", "method", "note",
                                                     "output_faces")}
                                  for f in res.seam_report["faces"]]}}
    if png is not None:
        from pipeseam.render import render_mesh

        with _options.atomic_output(png) as tmp_png:
            render_mesh(res, tmp_png, size=png_size, title=_title(report))
        report["png"] = str(png)
    if report_path is not None:
        _options.atomic_write_text(report_path, json.dumps(report, indent=1))
    return report


def _title(report: dict) -> str:
    p = report["pipe"]
    q = p["min_sicn"]
    if q["min"] is None:
        return f"{report['elements']} elements"
    return (f"{report['elements']} elements; pipe faces: {100 * p['quad_share']:.0f}% quads, "
            f"minSICN min {q['min']:.2f} mean {q['mean']:.2f}, "
            f"{100 * p['irregular_share']:.1f}% irregular nodes")


def summary_line(report: dict) -> str:
    """The summary ``pipeseam mesh`` prints on stderr: one line, then one per note."""
    line = f"pipeseam: {_title(report)}, conforming: {report['conforming']} -> {report['output']}"
    if report.get("volume") is not None:
        from pipeseam.meshing.hex import volume_line

        line += "\n" + volume_line(report["volume"])
    return "\n".join([line] + [f"pipeseam: note: {n}" for n in report.get("notes", [])])
