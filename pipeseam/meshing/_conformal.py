"""Assemblies made conformal before meshing (used by :mod:`pipeseam.meshing.driver`).

Solids that share or touch faces are given common faces with OCCT's general fuse
(``BOPAlgo_Builder``, the "fragment" of gmsh, in its shifted-glue mode): a face that two
solids share, or the part of it where they touch, becomes one face bounding both, so
that it carries one mesh.  Solids that are truly apart are left as they are, and so is
an assembly whose fuse fails, is invalid or changes the number of solids.  The result is seamed and meshed in
place of the input.
"""

from __future__ import annotations

from typing import Any

__all__ = ["count_solids", "make_conformal"]


def count_solids(shape) -> int:
    """Number of solids in ``shape``."""
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer

    n, ex = 0, TopExp_Explorer(shape, TopAbs_SOLID)
    while ex.More():
        n += 1
        ex.Next()
    return n


def _solids(shape) -> list:
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer

    out, ex = [], TopExp_Explorer(shape, TopAbs_SOLID)
    while ex.More():
        out.append(ex.Current())
        ex.Next()
    return out


def _valid(shape) -> bool:
    from OCP.BRepCheck import BRepCheck_Analyzer

    return bool(BRepCheck_Analyzer(shape).IsValid())


def _face_count(shape) -> int:
    from pipeseam.occ import faces_of

    return len(faces_of(shape))


def _fuse(solids: list, fuzzy: float, glue: bool):
    """The general fuse of ``solids`` (None if it fails or is invalid).

    ``glue``: OCCT's "shifted glue" mode, for solids that only share (whole or partly
    coinciding) faces and edges: the coinciding parts are joined, and faces are not
    intersected elsewhere, so slight overlaps of the input (a flange a hair inside a
    wall) do not turn into slivers.
    """
    from OCP.BOPAlgo import BOPAlgo_Builder, BOPAlgo_GlueEnum

    builder = BOPAlgo_Builder()
    for s in solids:
        builder.AddArgument(s)
    builder.SetRunParallel(False)
    builder.SetNonDestructive(True)
    if glue:
        builder.SetGlue(BOPAlgo_GlueEnum.BOPAlgo_GlueShift)
    if fuzzy > 0:
        builder.SetFuzzyValue(fuzzy)
    builder.Perform()
    if builder.HasErrors():
        return None
    out = builder.Shape()
    return out if _valid(out) and count_solids(out) == len(solids) else None


def make_conformal(shape, fuzzy: float = 0.0) -> tuple[Any, dict]:
    """``shape`` with the solids that share or touch faces joined by common faces.

    Parameters
    ----------
    shape : TopoDS_Shape
    fuzzy : float
        Extra tolerance of the intersection (model units): faces closer than this count
        as touching.

    Returns
    -------
    shape : TopoDS_Shape
        The conformal compound, or ``shape`` itself when it has fewer than two solids,
        when the fuse fails or its result is not valid.
    info : dict
        ``{"solids", "faces_before", "faces_after", "applied", "note"}``.
    """
    solids = _solids(shape)
    info = {"solids": len(solids), "faces_before": _face_count(shape), "applied": False}
    info["faces_after"], info["note"] = info["faces_before"], "fewer than two solids"
    if len(solids) < 2:
        return shape, info
    out = _fuse(solids, fuzzy, glue=True)
    if out is None:
        info["note"] = "the general fuse failed: the solids are meshed as they are"
        return shape, info
    info.update(applied=True, faces_after=_face_count(out), solids_after=count_solids(out))
    shared = info["faces_before"] - info["faces_after"]
    info["note"] = (f"solids made conformal (general fuse): {info['faces_before']} faces "
                    f"-> {info['faces_after']}" + (f", {shared} shared" if shared > 0 else ""))
    return out, info
