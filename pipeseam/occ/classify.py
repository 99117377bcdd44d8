"""Recognising pipe faces (paper section 3.1; the details are ours).

A face is a **pipe** when it is not flat, has at least two boundary loops, and
its two end loops encircle the surface: either the face is periodic (it had a
native seam joining the end loops) or, judged from the mesh alone, each end
loop is a closed curve around its own centre and the surface normals along
the loop sweep a full turn about the loop's axis (a tube test that also covers
B-spline sweeps and lofts).  With more than two loops (holes), the loops
touched by the native seam, else the two with the largest perimeter, are the
ends.  A face is **near_planar** when it is an OCCT plane, or its vertices lie
within ``flat_tol`` (relative to the face's size) of their best-fit plane, or
all its normals are within ``flat_angle_deg`` of that plane's normal.
Everything else is **other**.  All tolerances are relative (to the face's
size or angles), none is tuned to one model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .tessellate import FaceMesh, LoopInfo

__all__ = ["FaceRole", "classify_face", "classify_faces", "vertex_normals"]

Role = Literal["pipe", "near_planar", "other"]


@dataclass
class FaceRole:
    """The role of one face and the evidence behind it.

    Attributes
    ----------
    role : {"pipe", "near_planar", "other"}
        What the face is.
    evidence : dict
        JSON-friendly measurements (surface type, loop count, Euler
        characteristic, periodicity, end loops, normal turns, flatness, ...).
    note : str
        One line saying why.
    end_loops : tuple[int, int] or None
        Indices into ``FaceMesh.loops`` of the two pipe ends (pipes only).
    """

    role: Role
    evidence: dict = field(default_factory=dict)
    note: str = ""
    end_loops: tuple[int, int] | None = None


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals.

    Parameters
    ----------
    vertices : np.ndarray
        ``(n, 3)`` positions.
    faces : np.ndarray
        ``(m, 3)`` triangles.

    Returns
    -------
    np.ndarray
        ``(n, 3)`` unit normals (zero for unused vertices).
    """
    v = vertices[faces]
    fn = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    vn = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(vn, faces[:, k], fn)
    norm = np.linalg.norm(vn, axis=1, keepdims=True)
    return np.divide(vn, norm, out=np.zeros_like(vn), where=norm > 0)


def _plane_fit(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centroid ``(3,)``, unit normal ``(3,)`` and an in-plane basis ``(2, 3)``."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    return c, vt[2], vt[:2]


def _turns(vectors2d: np.ndarray) -> float:
    """Total signed rotation, in turns, of a closed cycle of 2-D vectors."""
    ang = np.arctan2(vectors2d[:, 1], vectors2d[:, 0])
    d = np.diff(np.r_[ang, ang[:1]])
    d = (d + math.pi) % (2 * math.pi) - math.pi
    return float(d.sum() / (2 * math.pi))


def _loop_evidence(loop: LoopInfo, verts: np.ndarray, normals: np.ndarray,
                   min_proj: float) -> dict:
    """Winding of the loop about its centre and turning of the normals along it."""
    p = verts[loop.nodes]
    c, n, basis = _plane_fit(p)
    winding = _turns((p - c) @ basis.T)
    nproj = normals[loop.nodes] @ basis.T
    mag = np.linalg.norm(nproj, axis=1)
    ok = mag > min_proj
    valid = float(ok.mean()) if len(ok) else 0.0
    turns = _turns(nproj[ok]) if ok.sum() >= 3 else 0.0
    return {"winding": round(winding, 3), "normal_turns": round(turns, 3),
            "normal_valid_fraction": round(valid, 3), "axis": [round(float(x), 6) for x in n]}


def _n_components(n: int, faces: np.ndarray) -> int:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    return int(connected_components(g, directed=False)[0])


def classify_face(
    fm: FaceMesh,
    model_size: float,
    *,
    flat_tol: float = 1e-3,
    flat_angle_deg: float = 3.0,
    min_normal_projection: float = 0.1,
) -> FaceRole:
    """Decide whether a face is a pipe, near-planar, or other.

    Parameters
    ----------
    fm : FaceMesh
        The welded face mesh from :func:`pipeseam.occ.tessellate`.
    model_size : float
        The model's bounding-box diagonal (a floor for the flatness tolerance).
    flat_tol : float
        Flatness threshold: max distance from the best-fit plane over the
        face's bounding-box diagonal.
    flat_angle_deg : float
        Faces whose normals all lie within this angle of the plane normal are
        near-planar.
    min_normal_projection : float
        Normals whose component in a loop's plane is shorter than this (unit
        normals) do not count in the normal-turn test (they point along the
        loop's axis, e.g. where a fillet meets a plate).

    Returns
    -------
    FaceRole
    """
    ev: dict = {"surface_type": fm.surface_type, "loops": len(fm.loops)}
    if fm.error or fm.is_empty:
        return FaceRole("other", ev, f"no mesh: {fm.error or 'empty triangulation'}")
    verts, faces = fm.vertices, fm.faces
    nloops = len(fm.loops)
    chi = fm.euler_characteristic()
    ncomp = _n_components(len(verts), faces)
    size = float(np.linalg.norm(verts.max(axis=0) - verts.min(axis=0)))
    normals = vertex_normals(verts, faces)
    c, pn, _ = _plane_fit(verts)
    flatness = float(np.abs((verts - c) @ pn).max() / size) if size > 0 else 0.0
    dev = float(np.degrees(np.arccos(np.clip(np.abs(normals @ pn).min(), 0.0, 1.0))))
    ev.update({
        "euler": chi,
        "components": ncomp,
        "annulus_topology": ncomp == 1 and chi == 2 - nloops,
        "periodic": bool(fm.native_seam_edges),
        "native_seam_edges": list(fm.native_seam_edges),
        "face_size": round(size, 6),
        "flatness": round(flatness, 8),
        "normal_deviation_deg": round(dev, 3),
    })
    if fm.surface_type == "plane":
        return FaceRole("near_planar", ev, f"planar face with {nloops} loop(s)")
    abs_floor = 1e-9 * max(model_size, size)
    if flatness * size <= max(flat_tol * size, abs_floor) or dev <= flat_angle_deg:
        return FaceRole("near_planar", ev,
                        f"near-planar {fm.surface_type} face (flatness {flatness:.2g}, "
                        f"normals within {dev:.2g} deg)")
    if nloops < 2:
        what = "no boundary loop (closed surface)" if nloops == 0 else "only one loop"
        return FaceRole("other", ev, f"{what}: not a pipe")

    perims = [lp.perimeter(verts) for lp in fm.loops]
    loop_of = {}
    for li, lp in enumerate(fm.loops):
        for node in lp.nodes:
            loop_of[int(node)] = li
    # the native seam runs from one end loop to the other; a hole on it splits it into a
    # chain (end -> hole -> ... -> end): the ends are the loops it touches an odd number
    # of times, each hole on the chain is touched twice
    hits = [loop_of[int(s[k])] for s in fm.seam_nodes for k in (0, -1) if int(s[k]) in loop_of]
    touched = sorted({li for li in hits if hits.count(li) % 2 == 1})
    pool = touched if len(touched) >= 2 else list(range(nloops))
    pool = sorted(pool, key=lambda i: -perims[i])
    ends = (pool[0], pool[1])
    by_seam = len(touched) >= 2 and ends[0] in touched and ends[1] in touched
    loop_ev = [_loop_evidence(fm.loops[i], verts, normals, min_normal_projection) for i in ends]
    ev.update({
        "end_loops": list(ends),
        "end_perimeters": [round(perims[i], 6) for i in ends],
        "end_loops_from_seam": by_seam,
        "end_loop_evidence": loop_ev,
    })

    def full_turn(x: float) -> bool:
        return abs(abs(x) - 1.0) < 0.25

    winds = [full_turn(e["winding"]) for e in loop_ev]
    sweeps = [e["normal_valid_fraction"] >= 0.5 and full_turn(e["normal_turns"])
              for e in loop_ev]
    contradicts = [e["normal_valid_fraction"] >= 0.5 and not full_turn(e["normal_turns"])
                   for e in loop_ev]
    tube = all(winds) and any(sweeps) and not any(contradicts)
    encircles = [by_seam or s for s in sweeps]
    ev.update({"tube_test": tube, "encircles": encircles})
    extra = f" ({nloops - 2} inner loop(s))" if nloops > 2 else ""
    if fm.native_seam_edges and by_seam:
        return FaceRole("pipe", ev, f"periodic {fm.surface_type} face between 2 loops{extra}",
                        ends)
    if tube:
        return FaceRole("pipe", ev, f"{fm.surface_type} tube between 2 loops{extra}", ends)
    why = "end loops do not encircle the surface" if not any(sweeps) else \
        "normals along an end loop do not sweep a full turn"
    return FaceRole("other", ev, f"{nloops} loops but {why}: not a pipe")


def classify_faces(fms: list[FaceMesh], model_size: float | None = None,
                   **options) -> list[FaceRole]:
    """:func:`classify_face` for every face; ``model_size`` defaults to the
    bounding-box diagonal of all face vertices."""
    if model_size is None:
        pts = [fm.vertices for fm in fms if len(fm.vertices)]
        allp = np.vstack(pts) if pts else np.zeros((1, 3))
        model_size = float(np.linalg.norm(allp.max(axis=0) - allp.min(axis=0)))
    return [classify_face(fm, model_size, **options) for fm in fms]
