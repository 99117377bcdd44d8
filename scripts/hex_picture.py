"""The picture docs/hex_elbow.png: the hexahedral mesh of a hollow elbow run, cut open.

Run from the repository root::

    python scripts/hex_picture.py [OUT.png] [--size H] [--layers N]

The issue's hollow elbow (:func:`cad_fixtures.pipes.hollow_elbow`: r 5 / 4 swept along
line - quarter arc - line) is meshed with ``pipeseam.mesh(volume=True)``; the hexahedra
whose centres lie on the near side of the bend's plane (y < 0) are left out, so the cut
shows the layers through the wall along the whole run.  Faces: pipe walls blue, end
caps grey, the cut orange.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

_FACES = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]


def once(hexes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The faces of ``hexes`` used by one of them (cyclic order) and their sorted keys."""
    f = hexes[:, _FACES].reshape(-1, 4)
    key = np.sort(f, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    keep = cnt[inv.ravel()] == 1
    return f[keep], key[keep]


def main(argv: list[str] | None = None) -> int:
    import pipeseam
    from cad_fixtures import pipes
    from pipeseam.render import EDGE_COLOUR, ROLE_COLOURS, _figure, _frame, _save, _shade

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default=str(ROOT / "docs" / "hex_elbow.png"))
    ap.add_argument("--size", type=float, default=0.6)
    ap.add_argument("--layers", type=int, default=3)
    args = ap.parse_args(argv)
    res = pipeseam.mesh(pipes.hollow_elbow().shape, size=args.size, volume=True,
                        layers=args.layers)
    x, h = res.volume.nodes, res.volume.hexahedra
    outer, outer_key = once(h)
    boundary = {tuple(k) for k in outer_key.tolist()}
    kept = h[x[h].mean(axis=1)[:, 1] >= 0.0]
    faces, keys = once(kept)
    polys = x[faces]
    normals = np.cross(polys[:, 1] - polys[:, 0], polys[:, 2] - polys[:, 0])
    on_boundary = np.array([tuple(k) in boundary for k in keys.tolist()])
    # the end caps: the planes z = z_min (start) and x = x_max (end of the run)
    tol = 1e-6 * float(np.ptp(x, axis=0).max())
    cap = on_boundary & ((np.abs(polys[:, :, 2] - x[:, 2].min()) < tol).all(axis=1)
                         | (np.abs(polys[:, :, 0] - x[:, 0].max()) < tol).all(axis=1))
    colours = np.where(~on_boundary, "#f6a04d",
                       np.where(cap, ROLE_COLOURS["near_planar"], ROLE_COLOURS["pipe"]))
    elev, azim = 18.0, -62.0
    plt, fig, ax = _figure((1100, 900))
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ax.add_collection3d(Poly3DCollection(list(polys), facecolors=_shade(list(colours), normals,
                                                                        elev, azim),
                                         edgecolors=EDGE_COLOUR, linewidths=0.3))
    _frame(ax, x[np.unique(kept)], elev, azim)
    v = res.report["volume"]["solids"][0]
    q = v["min_sj"]
    title = (f"hollow elbow run, {v['elements']} hexahedra ({v['layers']} layers, "
             f"{v['around']} around, {v['along']} along), minSJ min {q['min']:.2f} "
             f"mean {q['mean']:.2f}; cut open at the bend's plane")
    _save(plt, fig, args.out, title)
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
