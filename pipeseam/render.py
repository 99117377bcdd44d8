"""Pictures of seamed models and their meshes (PNG, offscreen).

Rendered with matplotlib's 3-D axes on the Agg backend: it needs no display, no
OpenGL and no window system (it works on a bare CI machine or over ssh), and
matplotlib is already part of the stack (the ``cad`` extra brings it: CadQuery needs
VTK, which needs matplotlib), so no extra viewer (pyvista) has to be installed and
VTK's offscreen OpenGL, which needs a GPU or OSMesa build, is avoided.
The price is matplotlib's painter's algorithm (polygons sorted by depth, no depth
buffer), which is fine for the convex-ish piping models shown here.

Colours: pipe faces blue, other faces grey, seams thick red, axis strokes dark.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pipeseam.errors import require

__all__ = ["ROLE_COLOURS", "render_mesh", "render_seams"]

#: Face colour per role.
ROLE_COLOURS = {"pipe": "#6fa8dc", "near_planar": "#c9c9c9", "other": "#e0c99a"}
SEAM_COLOUR = "#d62728"
EDGE_COLOUR = "#1f2a44"


def _figure(size: tuple[int, int], dpi: int = 100):
    mpl = require("matplotlib", "cad")
    mpl.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    ax = fig.add_axes((0.0, 0.0, 1.0, 0.94 if size[1] > 200 else 1.0), projection="3d")
    ax.set_axis_off()
    ax.computed_zorder = False  # surfaces first (depth-sorted among themselves), lines on top
    return plt, fig, ax


def _frame(ax, points: np.ndarray, elev: float, azim: float) -> None:
    lo, hi = points.min(axis=0), points.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1), zoom=1.25)
    ax.view_init(elev=elev, azim=azim)


def _shade(colours: list[str], normals: np.ndarray, elev: float, azim: float) -> np.ndarray:
    from matplotlib.colors import to_rgb

    e, a = np.radians(elev), np.radians(azim)
    light = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    n = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    k = 0.45 + 0.55 * np.abs(n @ light)
    rgb = np.array([to_rgb(c) for c in colours])
    return np.c_[np.clip(rgb * k[:, None], 0, 1), np.ones(len(rgb))]


def _save(plt, fig, path: str | Path, title: str | None) -> Path:
    if title:
        fig.suptitle(title, fontsize=12, y=0.985)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=fig.dpi)
    plt.close(fig)
    return path


def render_seams(shape: Any, report: dict, path: str | Path, *, size: tuple[int, int] = (1000, 800),
                 axis_field: bool = False, title: str | None = None, elev: float = 28.0,
                 azim: float = -58.0) -> Path:
    """Picture of a model with its pipe faces coloured and its seams drawn thick.

    Parameters
    ----------
    shape : TopoDS_Shape or CadQuery/build123d shape
        The model the report's face indices refer to (the input of the seaming).
    report : dict
        The report of :func:`pipeseam.add_seams` (roles and seam polylines per face).
    path : str or Path
        The PNG to write.
    size : (int, int)
        Width and height in pixels.
    axis_field : bool
        Also draw the axis field (from the core solve) as short strokes on pipe faces.
    title : str, optional
    elev, azim : float
        View direction in degrees.

    Returns
    -------
    Path
    """
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    from pipeseam.occ.io import to_topods
    from pipeseam.occ.refine import DEFAULT_ANGULAR_DEFLECTION
    from pipeseam.occ.tessellate import tessellate

    shape = to_topods(shape)
    fms = tessellate(shape, None, DEFAULT_ANGULAR_DEFLECTION)
    from pipeseam.occ.tessellate import model_size

    scale = model_size(shape)
    roles = {f["index"]: f["role"] for f in report["faces"]}
    polys, colours, normals, pts = [], [], [], []
    strokes = []
    for fm in fms:
        if not len(fm.faces):
            continue
        tri = _subdivide(fm.vertices[fm.faces], 0.04 * scale)
        polys.extend(tri)
        colours += [ROLE_COLOURS.get(roles.get(fm.index, "other"), ROLE_COLOURS["other"])] * len(tri)
        normals.append(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))
        pts.append(fm.vertices)
        if axis_field and roles.get(fm.index) == "pipe" and len(fm.loops) == 2:
            strokes += _axis_strokes(fm.vertices, fm.faces, 0.012 * scale)
    plt, fig, ax = _figure(size)
    P = np.vstack(pts)
    ax.add_collection3d(Poly3DCollection(polys, facecolors=_shade(colours, np.vstack(normals),
                                                                  elev, azim),
                                         edgecolors="none", linewidths=0, zorder=1))
    if strokes:
        ax.add_collection3d(Line3DCollection(strokes, colors=EDGE_COLOUR, linewidths=0.7,
                                             zorder=2))
    seams = [np.asarray(p, dtype=float) for f in report["faces"] for p in f.get("seams", [])]
    if seams:
        ax.add_collection3d(Line3DCollection(seams, colors=SEAM_COLOUR, linewidths=3.0,
                                             zorder=3))
    _frame(ax, P, elev, azim)
    return _save(plt, fig, path, title)


def _subdivide(tri: np.ndarray, max_edge: float, rounds: int = 4) -> np.ndarray:
    """Split triangles (m, 3, 3) 1-to-4 until no edge is longer than ``max_edge``: small
    polygons make matplotlib's depth sorting (per polygon) close to right."""
    for _ in range(rounds):
        e = np.linalg.norm(tri - np.roll(tri, -1, axis=1), axis=2).max(axis=1)
        big = e > max_edge
        if not big.any():
            break
        t = tri[big]
        m = 0.5 * (t + np.roll(t, -1, axis=1))  # midpoints of edges 01, 12, 20
        a, b, c = t[:, 0], t[:, 1], t[:, 2]
        m01, m12, m20 = m[:, 0], m[:, 1], m[:, 2]
        new = np.concatenate([np.stack(x, axis=1) for x in
                              ((a, m01, m20), (m01, b, m12), (m20, m12, c), (m01, m12, m20))])
        tri = np.concatenate([tri[~big], new])
    return tri


def _axis_strokes(V: np.ndarray, F: np.ndarray, length: float,
                  n_max: int = 250) -> list[np.ndarray]:
    from pipeseam.errors import PipeseamError
    from pipeseam.mesh_topology import validate_mesh
    from pipeseam.seam import estimate_axis_field

    try:
        V, F, topo = validate_mesh(V, F)
        fr = estimate_axis_field(topo, list(topo.loops))
    except (PipeseamError, ValueError):
        return []
    if fr.axis is None:
        return []
    area = topo.face_areas
    rng = np.random.default_rng(0)  # strokes at random points, spread evenly by area
    k = n_max
    idx = rng.choice(len(F), size=k, replace=True, p=area / area.sum())
    ax = fr.axis.axis[F[idx]]  # (k, 3, 3), 2-RoSy: align the signs to the first corner
    sign = np.where(np.einsum("kij,kj->ki", ax, ax[:, 0]) < 0, -1.0, 1.0)
    a = (ax * sign[..., None]).sum(axis=1)
    a /= np.maximum(np.linalg.norm(a, axis=1, keepdims=True), 1e-300)
    w = rng.dirichlet(np.ones(3), size=k)
    c = np.einsum("ki,kij->kj", w, V[F[idx]])
    return list(np.stack([c - 0.5 * length * a, c + 0.5 * length * a], axis=1))


def render_mesh(result: Any, path: str | Path, *, size: tuple[int, int] = (1000, 800),
                title: str | None = None, elev: float = 28.0, azim: float = -58.0) -> Path:
    """Picture of a mesh from :func:`pipeseam.meshing.mesh`: elements coloured by the role
    of their face, element edges drawn.

    Parameters
    ----------
    result : MeshResult
    path : str or Path
        The PNG to write.
    size : (int, int)
        Width and height in pixels.
    title : str, optional
    elev, azim : float
        View direction in degrees.

    Returns
    -------
    Path
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    X = result.nodes
    polys, colours, normals = [], [], []
    for s in result.surfaces:
        c = ROLE_COLOURS.get(s.role, ROLE_COLOURS["other"])
        for el in (s.quads, s.triangles):
            if len(el):
                P = X[el]
                polys.extend(P)
                colours += [c] * len(P)
                normals.append(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]))
    plt, fig, ax = _figure(size)
    if polys:
        lw = 0.25 if len(polys) > 4000 else 0.4
        ax.add_collection3d(Poly3DCollection(
            polys, facecolors=_shade(colours, np.vstack(normals), elev, azim),
            edgecolors=EDGE_COLOUR, linewidths=lw))
    _frame(ax, X, elev, azim)
    return _save(plt, fig, path, title)
