"""B-rep in, seams out: the whole pipeline on one shape.

tessellate -> classify -> refine the pipe faces' meshes -> solve a seam per pipe
face -> write the seams back as edges -> check the result.  This is the code
path of the ``pipeseam seam`` command, of :func:`pipeseam.add_seams` and of the
demo.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from .._blas import one_blas_thread
from ..errors import MeshError, SeamError, require
from ._area import AreaCheck
from ._pool import background, model_jobs, pool, slices
from .classify import FaceRole, classify_faces
from .errors import BRepError
from .io import faces_of, to_topods
from .refine import DEFAULT_ANGULAR_DEFLECTION, RefineError, min_angles_deg, refine_face_mesh
from .tessellate import FaceMesh, model_size, surface_derivatives, tessellate

require("OCP", "cad")

from OCP.BRepCheck import BRepCheck_Analyzer  # noqa: E402
from OCP.BRepGProp import BRepGProp  # noqa: E402
from OCP.GProp import GProp_GProps  # noqa: E402

__all__ = ["HOLES_NOTE", "PipelineResult", "Progress", "add_seams_to_shape", "run_pipeline"]

#: Formerly the note of pipe faces with inner loops; they are seamed now (kept for imports).
HOLES_NOTE = "faces with holes are seamed in a later version"

#: ``progress(stage, done, total)``: called as the stages advance; ``stage`` is one of
#: "tessellate", "solve", "write"; during "solve" ``done`` counts the pipe faces.
Progress = Callable[[str, int, int], None]

MODES = ("split", "seam")

#: The closing face of a ring of faces must end within this fraction of the loop's
#: perimeter of where the ring started (the difference is then spread over its seam).
CLOSE_LIMIT = 0.05
METHODS = ("continuous", "edge", "edge-paper", "dijkstra")


@dataclass
class PipelineResult:
    """What :func:`run_pipeline` produced.

    Attributes
    ----------
    shape : TopoDS_Shape
        The seamed shape (the input itself when nothing was written).
    report : dict
        The JSON report (see :func:`add_seams_to_shape`).
    timings : dict
        Seconds spent in "tessellation" (incl. refinement), "solving" and "writeback".
    """

    shape: object
    report: dict
    timings: dict = field(default_factory=dict)


def _area(shape, exact: bool = True) -> float:
    """Surface area by ``BRepGProp``: adaptive to 1e-9, or (``exact=False``) its plain
    Gauss rule, fast and good to a few digits (enough for a scale)."""
    props = GProp_GProps()
    if exact:
        BRepGProp.SurfaceProperties_s(shape, props, 1e-9)
    else:
        BRepGProp.SurfaceProperties_s(shape, props)
    return props.Mass()


def _same_area(a: object, b: object, rel: float = 1e-6,
               scale: float | None = None) -> tuple[bool, float, float]:
    """Whether two shapes have the same total area to ``rel`` (of ``scale``, default
    the area of ``a``).

    ``BRepGProp`` first (fast); when it differs by less than 1e-2 relative (it drifts
    by 1e-4 on rational B-spline sweeps, up to 1e-3 on small ones: ``_compare``'s
    ``_DRIFT_REL``), the accurate Gauss-Legendre integration of the write-back's
    ``_area`` module decides.
    """
    a0, a1 = _area(a), _area(b)
    scale = max(abs(a0) if scale is None else scale, 1e-300)
    if abs(a1 - a0) <= rel * scale:
        return True, a0, a1
    if abs(a1 - a0) <= 1e-2 * scale:
        try:
            from ._area import shape_area
        except ImportError:  # pragma: no cover - the helper is part of the write-back
            return False, a0, a1
        a0, a1 = float(shape_area(a)), float(shape_area(b))
        return abs(a1 - a0) <= rel * scale, a0, a1
    return False, a0, a1


def _is_valid(shape) -> bool:
    return bool(BRepCheck_Analyzer(shape).IsValid())


def _start_vertex(fm: FaceMesh, loop: int, fraction: float = 0.25) -> int:
    """A start node on ``loop``, ``fraction`` of the loop away from its first node (which
    is where the native seam meets a one-edge loop), so the seam does not start on it."""
    nodes = fm.loops[loop].nodes
    return int(nodes[int(len(nodes) * fraction) % len(nodes)])


def _polyline_list(poly: np.ndarray) -> list[list[float]]:
    return [[float(x) for x in p] for p in np.asarray(poly, dtype=float)]


def _insert_on_loop(
    V: np.ndarray, F: np.ndarray, loop: np.ndarray, p: np.ndarray, snap: float = 0.05
) -> tuple[np.ndarray, np.ndarray, int]:
    """Make ``p`` (a point on a loop chord) a vertex of the mesh, splitting the boundary
    triangle at that chord in two; within ``snap`` (fraction of the chord) of a loop node,
    that node is used instead.  Returns the new ``(V, F)`` and the vertex index."""
    a, b = loop, np.roll(loop, -1)
    pa, d = V[a], V[b] - V[a]
    t = np.clip(np.einsum("ij,ij->i", p - pa, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    k = int(np.argmin(np.linalg.norm(pa + t[:, None] * d - p, axis=1)))
    if t[k] < snap:
        return V, F, int(a[k])
    if t[k] > 1.0 - snap:
        return V, F, int(b[k])
    ia, ib = int(a[k]), int(b[k])
    hit = np.flatnonzero((F == ia).any(axis=1) & (F == ib).any(axis=1))
    if len(hit) != 1:
        return V, F, int(a[k] if t[k] < 0.5 else b[k])
    tri = F[hit[0]].tolist()
    r = next(i for i in range(3) if {tri[i], tri[(i + 1) % 3]} == {ia, ib})
    x, y, c = tri[r], tri[(r + 1) % 3], tri[(r + 2) % 3]
    n = len(V)
    F2 = np.vstack([np.delete(F, hit[0], axis=0), [[x, n, c], [n, y, c]]])
    return np.vstack([V, p]), F2, n


def _solve_face(
    fm: FaceMesh,
    role: FaceRole,
    method: str,
    next_id: int,
    seed: tuple[int, np.ndarray] | None = None,
    fraction: float = 0.25,
    target: np.ndarray | None = None,
    refined: dict | None = None,
) -> tuple:
    """Refine and solve one pipe face.

    ``seed`` is ``(end, point)``: start the seam at ``point`` on end loop ``end`` (0 or 1
    of ``role.end_loops``), where a connected face's seam ended; else the seam starts
    ``fraction`` of the way round the first end loop.  ``target``: the seam must end
    there (the closing face of a ring, see :func:`pipeseam.occ.grouping.close_on`).
    ``refined``: refined meshes by face index, kept for the next solve of the face (a
    retry from another start refines the same mesh again otherwise).
    A face with inner loops is solved with the core's hole filling (all loops are
    passed; the polylines are then the seam's portions, loop to loop, in order from the
    start).  Returns the polylines, the method used, the evidence and the end loop the
    seam started on.
    """
    from ..seam import solve_seam

    ev: dict = {}
    mesh = fm
    t0 = time.perf_counter()
    ev["refined"] = False
    ends = role.end_loops or (0, 1)
    if len(fm.loops) > 2:
        from .refine_holes import refine_holed_face

        refiners = [lambda: refine_holed_face(fm, ends, first_id=next_id)]
    else:
        refiners = [lambda o=o: refine_face_mesh(fm, first_id=next_id, **o)
                    for o in ({}, {"band": None}, {"band": None, "relax": 0})]
    if refined is not None and fm.index in refined:
        mesh, kept = refined[fm.index]
        ev.update(kept)
        refiners = []
    for refine in refiners:
        try:  # a narrow band or relaxation can fail on short or concave faces: retry
            mesh = refine()
            ev["refined"] = True
            break
        except RefineError as exc:
            ev["refine_note"] = str(exc)
    if ev["refined"]:
        ev.pop("refine_note", None)
    if refined is not None:
        refined[fm.index] = (mesh, {k: ev[k] for k in ("refined", "refine_note") if k in ev})
    ev["_t_refine"] = time.perf_counter() - t0
    ang = min_angles_deg(mesh.vertices, mesh.faces)
    ev.update(
        {
            "vertices": int(len(mesh.vertices)),
            "triangles": int(len(mesh.faces)),
            "min_angle_deg": round(float(ang.min()), 2) if len(ang) else 0.0,
        }
    )
    V, F = mesh.vertices, mesh.faces
    if seed is not None:
        first = seed[0]
        V, F, start = _insert_on_loop(V, F, mesh.loops[ends[first]].nodes, seed[1])
        ev["start"] = "where the connected face's seam ends"
    else:
        first, start = 0, _start_vertex(mesh, ends[0], fraction)
    end_vertices = tuple(int(mesh.loops[e].nodes[0]) for e in ends) if len(mesh.loops) > 2 else None
    derivatives = surface_derivatives(mesh)
    if derivatives is not None and len(V) > len(mesh.vertices):  # the start put on a loop
        pad = np.full((len(V) - len(mesh.vertices), 3), np.nan)
        derivatives = tuple(np.vstack([d, pad]) for d in derivatives)
    seam = solve_seam(V, F, method=method, start=start, end_loops=end_vertices,
                      derivatives=derivatives)
    polys = [np.asarray(p, dtype=float) for p in seam.polylines]
    if len(polys) > 1:
        ev["portions"] = len(polys)
    if target is not None:
        from .grouping import close_on

        perim = mesh.loops[ends[1 - first]].perimeter(mesh.vertices)
        gap = float(np.linalg.norm(polys[-1][-1] - np.asarray(target, float)))
        polys[-1] = close_on(fm, polys[-1], np.asarray(target, float), CLOSE_LIMIT * perim)
        ev["closed_on_ring_start"] = {"gap": gap, "gap_fraction_of_loop": gap / perim}
    ev.update(
        {
            "init": seam.init,
            "axis_field": "parametric" if seam.parametric else "principal",
            "singularities": [int(s) for s in seam.singularities],
            "seam_warnings": list(seam.warnings),
        }
    )
    return polys, seam.method, ev, first


def _classify_task(ctx, lo: int, hi: int) -> list:
    fms, size = ctx
    return classify_faces(fms[lo:hi], size)


def _classify(fms: list, size: float, jobs: int) -> list:
    """:func:`classify_faces`, in ``jobs`` slices side by side (the same roles)."""
    n = len(fms)
    chunks = slices(n, model_jobs(jobs, n))
    with pool(jobs, (fms, size), len(chunks)) as workers:
        futs = [workers.submit(_classify_task, lo, hi) for lo, hi in chunks]
        return [r for f in futs for r in f.result()]


def _retry_task(ctx, i: int):
    """Face ``i`` solved again from another start (None when it cannot be)."""
    from .grouping import ID_STRIDE

    fms, roles, method, next_id, refined = ctx
    try:
        polys, used, ev, _ = _solve_face(fms[i], roles[i], method, next_id + i * ID_STRIDE,
                                         None, 0.625, refined=refined)
    except (MeshError, SeamError, RefineError, ValueError):
        return None
    ev.pop("_t_refine", None)
    return polys, used, ev


def _retry_failed(wr, shape, seams, roles, entries, mode, tolerance, input_valid, blamed,
                  areas, memo, workers, started):
    """Faces whose write-back failed, or whose area changed (``blamed``): solve them again
    from another start (3/8 of a turn further round the loop, not chained to a
    neighbour; :func:`_retry_task` in ``workers``, unless ``started`` has it already)
    and write all again; keep the new result if it is valid and more faces are seamed
    with their area kept.  ``seams`` is updated in place then.  Returns the write result
    kept and its area culprits."""
    from .writeback import write_seams

    failed = {fr.index: fr.note for fr in wr.faces
              if fr.index in seams and not fr.ok and roles[fr.index].role == "pipe"}
    failed.update({i: f"its area changed by {d:.3g}" for i, d in blamed.items()
                   if i in seams and roles[i].role == "pipe"})
    if not failed:
        return wr, blamed
    retry = dict(seams)
    redone = {}
    futs = {i: started[i] if i in started else workers.submit(_retry_task, i) for i in failed}
    for i, why in failed.items():  # the faces side by side
        got = futs[i].result()
        if got is None:
            continue
        polys, used, ev = got
        ev["retry"] = f"solved again from another start after: {why}"
        retry[i], redone[i] = polys, (used, ev)
    def no_better(why: str = "no better"):
        for i, (_, ev) in redone.items():
            entries[i]["evidence"].setdefault("mesh", {})["retry"] = \
                f"{ev['retry']}: {why}, the first solution kept"
        return wr, blamed

    if not redone:
        return wr, blamed
    # the faces solved again are first written on their own (few faces: cheap); only
    # when one of them now writes are all faces written again together
    alone = write_seams(shape, {i: retry[i] for i in redone}, mode=mode, tolerance=tolerance,
                        input_valid=input_valid, area_check=areas, memo=memo)
    if not any(f.ok for f in alone.faces if f.index in redone):
        return no_better("it fails on its own too")
    wr2 = write_seams(shape, retry, mode=mode, tolerance=tolerance, input_valid=input_valid,
                      area_check=areas, memo=memo)
    _, blamed2 = areas.check(faces_of(wr2.shape), wr2.faces)

    def score(w, bad) -> int:
        return sum(f.ok and f.index not in bad for f in w.faces if f.index in seams)

    if not (wr2.valid and score(wr2, blamed2) > score(wr, blamed)):
        return no_better()
    seams.update(retry)
    for i, (used, ev) in redone.items():
        entries[i]["method"] = used
        entries[i]["evidence"]["mesh"] = ev
    return wr2, blamed2


@one_blas_thread
def run_pipeline(
    shape,
    mode: str = "split",
    method: str = "continuous",
    linear_deflection: float | None = None,
    angular_deflection: float | None = None,
    faces: Iterable[int] | None = None,
    progress: Progress | None = None,
    tolerance: float | None = None,
    groups: bool = True,
    jobs: int = 1,
) -> PipelineResult:
    """:func:`add_seams_to_shape` with the time spent in each stage.

    Faces that lie on one surface (a cylinder written as two half faces) are merged
    first (:func:`pipeseam.occ.regions.merge_split_surfaces`); the report still has
    one entry per input face, each naming its ``region``.
    """
    from .regions import expand_report, merge_split_surfaces

    if mode not in MODES:
        raise BRepError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    if method not in METHODS:
        raise BRepError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    shape = to_topods(shape)
    if len(faces_of(shape)) == 0:
        raise BRepError("the shape has no faces")
    t0 = time.perf_counter()
    # the input's BRepCheck in a worker while this process measures and merges
    with background(model_jobs(jobs, len(faces_of(shape))), shape, _is_valid) as checked:
        total = _area(shape, exact=False)
        merge = merge_split_surfaces(shape, lambda a, b: _same_area(a, b, scale=total)[0],
                                     checked.result)
        input_valid = bool(checked.result())
    t_merge = time.perf_counter() - t0
    if faces is not None:
        faces = sorted({merge.region_of[int(i)] for i in faces})
    res = _run_merged(merge.shape, mode, method, linear_deflection, angular_deflection,
                      faces, progress, tolerance, groups, input_valid, total, jobs)
    res.timings = {"recognition": t_merge, **res.timings}
    unchanged = merge.merged and res.shape.IsSame(merge.shape)
    if unchanged:  # nothing was written: hand back the input itself, not the merged copy
        res.shape = shape
    res.report = expand_report(res.report, merge, unchanged)
    return res


def _run_merged(shape, mode, method, linear_deflection, angular_deflection, faces, progress,
                tolerance, groups, input_valid: bool, total: float,
                jobs: int = 1) -> PipelineResult:
    """The pipeline on a shape whose split surfaces are already merged (valid as the
    input is: ``input_valid``; ``total``: its area, roughly)."""
    from .writeback import prefit_seams, write_seams

    selected = None if faces is None else {int(i) for i in faces}
    timings: dict[str, float] = {}
    report_progress = progress or (lambda stage, done, total: None)

    t0 = time.perf_counter()
    report_progress("tessellate", 0, 1)
    ang = DEFAULT_ANGULAR_DEFLECTION if angular_deflection is None else angular_deflection
    fms = tessellate(shape, linear_deflection, ang, jobs=jobs)
    roles = _classify(fms, model_size(shape), jobs)
    report_progress("tessellate", 1, 1)
    t_tess = time.perf_counter() - t0

    entries = []
    for fm, role in zip(fms, roles, strict=True):
        entries.append(
            {
                "index": fm.index,
                "role": role.role,
                "loops": len(fm.loops),
                "method": None,
                "group": None,
                "seams": [],
                "output_faces": [fm.index],
                "note": "" if role.role == "pipe" else f"not a pipe: {role.note}",
                "evidence": dict(role.evidence),
            }
        )
    todo = [
        i for i, r in enumerate(roles) if r.role == "pipe" and (selected is None or i in selected)
    ]
    for i, r in enumerate(roles):
        if r.role == "pipe" and i not in todo:
            entries[i]["note"] = "pipe face not selected (faces=...)"
    next_id = 1 + max((int(fm.node_global.max()) for fm in fms if len(fm.node_global)), default=0)
    from .grouping import solve_groups
    from .strips import seam_strip_regions

    strip_regions, fixed = seam_strip_regions(fms, roles, entries, model_size(shape), method)
    refined: dict = {}  # refined meshes by face, for the retry below
    memo: dict = {}  # cut fits, shared by the write-backs below (one shape)
    areas = AreaCheck(faces_of(shape), total)

    def prefit(got: dict) -> None:  # while a worker solves the last groups
        mine = {i: p for i, p in got.items() if mode == "split" or roles[i].role == "pipe"}
        prefit_seams(shape, mine, mode, tolerance, memo)
        for i in mine:  # the input faces' areas, for the write-back's area check
            areas.fast(i, [])

    seams, groups_report, t_refine, t_solve, next_id = solve_groups(
        fms, roles, todo, method, next_id, groups, entries, report_progress, fixed, refined,
        jobs, prefit if jobs > 1 else None)
    written = dict(seams) if mode == "split" else {
        i: p for i, p in seams.items() if roles[i].role == "pipe"}
    timings["tessellation"] = t_tess + t_refine
    timings["solving"] = t_solve

    t2 = time.perf_counter()
    report_progress("write", 0, 1)
    out, valid, note = shape, input_valid, ""
    for i in set(seams) - set(written):
        entries[i]["note"] = "straight seam across the annulus: used to line up, not written"
    if written:
        with pool(jobs, (fms, roles, method, next_id, refined), jobs) as workers:
            started: dict = {}  # faces given up by the first write, solving again already

            def start(faces: list[int]) -> None:
                for i in faces:
                    if i in written and roles[i].role == "pipe" and i not in started:
                        started[i] = workers.submit(_retry_task, i)

            wr = write_seams(shape, written, mode=mode, tolerance=tolerance,
                             input_valid=input_valid, area_check=areas, memo=memo,
                             on_excluded=start if jobs > 1 else None)
            area_ok, blamed = areas.check(faces_of(wr.shape), wr.faces)
            # one more round for the faces whose write failed or whose area changed: solved
            # again from another start, all written at once; then what still fails is dropped
            wr, blamed = _retry_failed(wr, shape, written, roles, entries, mode, tolerance,
                                       input_valid, blamed, areas, memo, workers, started)
        seams.update(written)
        area_notes: dict[int, str] = {}
        for _ in range(2):  # faces whose area changed are kept unchanged, the rest written
            if not blamed:
                break
            for i, d in blamed.items():
                area_notes[i] = f"its area changed by {d:.3g} ({d / total:.2g} of the model's)"
                written.pop(i, None)
            wr = write_seams(shape, written, mode=mode, tolerance=tolerance,
                             input_valid=input_valid, area_check=areas, memo=memo)
            _, blamed = areas.check(faces_of(wr.shape), wr.faces)
        for fr in wr.faces:
            entry = entries[fr.index]
            if fr.index in area_notes:
                entry["note"] = f"kept unchanged: write-back failed: {area_notes[fr.index]}"
            elif fr.index in written:
                if fr.ok:
                    entry["seams"] = [_polyline_list(p) for p in seams[fr.index]]
                    entry["note"] = f"seamed ({entry['method']})"
                    entry["evidence"].setdefault("mesh", {})["seam_deviation"] = float(fr.deviation)
                else:
                    entry["note"] = f"kept unchanged: {fr.note}"
            entry["output_faces"] = list(fr.output_faces)
        out, valid = wr.shape, bool(wr.valid)
        area_ok, blamed = areas.check(faces_of(out), wr.faces)
        if not (valid and area_ok):
            why = "not valid" if not valid else \
                f"area changed (faces {sorted(blamed)} by {sum(blamed.values()):.3g})"
            note = f"the seamed shape was {why}; the input shape is returned unchanged"
            out, valid = shape, input_valid
            for entry in entries:
                entry["output_faces"] = [entry["index"]]
                if entry["seams"]:
                    entry["seams"] = []
                    entry["note"] = "kept unchanged: the combined result was rejected"
    for g in groups_report:  # name the group's faces left without a seam, and why
        g["unseamed"] = [{"face": i, "note": entries[i]["note"]} for i in g["faces"]
                         if roles[i].role == "pipe" and not entries[i]["seams"]]
    n_pipes = sum(r.role == "pipe" for r in roles)
    if n_pipes == 0:
        note = "no pipe faces: the output equals the input"
    elif not any(e["seams"] for e in entries) and not note:
        note = "no seam could be written: the output equals the input"
    report_progress("write", 1, 1)
    timings["writeback"] = time.perf_counter() - t2
    report = {
        "input": None,
        "output": None,
        "valid": bool(valid),
        "mode": mode,
        "method": method,
        "note": note,
        "groups": groups_report,
        "strip_regions": strip_regions,
        "faces": entries,
    }
    return PipelineResult(out, report, timings)


def add_seams_to_shape(
    shape,
    mode: str = "split",
    method: str = "continuous",
    linear_deflection: float | None = None,
    angular_deflection: float | None = None,
    faces: Iterable[int] | None = None,
    progress: Progress | None = None,
    tolerance: float | None = None,
    groups: bool = True,
    jobs: int = 1,
) -> tuple[object, dict]:
    """Put an axially aligned seam on every pipe face of a shape.

    Parameters
    ----------
    shape : TopoDS_Shape or CadQuery/build123d object
        The model (converted with :func:`pipeseam.occ.io.to_topods`).
    mode : {"split", "seam"}
        ``split``: each pipe face is cut into four-sided patches along its seam;
        ``seam``: each pipe face keeps one seam edge, the solved one (see
        :func:`pipeseam.occ.writeback.write_seams`).
    method : {"continuous", "edge", "edge-paper", "dijkstra"}
        The seam method of :func:`pipeseam.solve_seam`.
    linear_deflection, angular_deflection : float, optional
        BRepMesh tolerances; defaults: 1e-3 of the largest solid's size, and
        :data:`pipeseam.occ.refine.DEFAULT_ANGULAR_DEFLECTION` (about 48 nodes
        on a circular loop).
    faces : iterable of int, optional
        Only seam these faces (0-based ``TopExp.MapShapes_s`` order); default all.
    progress : callable, optional
        ``progress(stage, done, total)``, see :data:`Progress`.
    tolerance : float, optional
        Write-back tolerance (seam ends to loops); default 1e-3 of the largest solid's size.
    groups : bool
        Seam connected faces as groups (paper 8, default): the pipe faces and the
        near-planar annuli between them are split into manifold groups, each seamed from
        one seed point so that consecutive seams meet on their shared loops (a ring's
        last seam ends where its first began); annuli get a straight seam across
        (written in ``split`` mode only).  ``False``: each pipe face on its own.
    jobs : int
        Processes solving the groups (and the faces in no group) side by side; the
        result is the same for every value (see :func:`pipeseam.occ.grouping.solve_groups`).

    Returns
    -------
    new_shape : TopoDS_Shape
        The seamed shape; always valid when the input is.
    report : dict
        ``{"input", "output", "valid", "mode", "method", "note", "groups": [{"faces",
        "kind", "seed"}], "faces": [{"index", "role", "loops", "method", "group", "seams",
        "output_faces", "note", "evidence"}]}``: ``kind`` is "line" or "loop" (a ring),
        ``seed`` the seed point, ``unseamed`` the group's pipe faces left without a seam
        with their notes, ``group`` the face's position in ``groups`` or None;
        one entry per input face, ``seams`` the written polylines (model units,
        nested lists), ``note`` why a face was not seamed.  ``input``/``output``
        are filled in by the command line tool.

    Raises
    ------
    BRepError
        No faces, an unknown mode or method, or an object that is not a shape.
    """
    res = run_pipeline(
        shape, mode, method, linear_deflection, angular_deflection, faces, progress, tolerance,
        groups, jobs,
    )
    return res.shape, res.report
