"""Seam and axis-field quality on the analytic pipes: the numbers behind the README table.

Run: ``python benchmarks/quality_core.py [--n-around 48] [--grids jitter sheared]``.
For each pipe kind and triangulation: axis-field error against dx/ds (median, 95th
percentile, degrees), and for each method the circumferential-angle spread along the seam
and the mean angle between seam segments and dx/ds (degrees).
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

import pipeseam
from pipeseam.analytic import KINDS, make_pipe

METHODS = ("continuous", "edge", "edge-paper", "dijkstra")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-around", type=int, nargs="+", default=[48, 16])
    ap.add_argument("--grids", nargs="+", default=["jitter", "sheared", "regular"])
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    for na in args.n_around:
        for grid in args.grids:
            print(f"\n{na} around, {grid} grid: axis error (deg) | theta spread / mean segment angle (deg)")
            print(f"{'kind':12s} {'med':>5s} {'p95':>5s} | " + " | ".join(f"{m:>15s}" for m in METHODS))
            summary = {m: [] for m in METHODS}
            angles = []
            for kind in KINDS:
                p = make_pipe(kind, na, grid=grid, seed=args.seed)
                row = f"{kind:12s} "
                for m in METHODS:
                    s = pipeseam.solve_seam(p.vertices, p.faces, method=m)
                    if m == "continuous":
                        err = np.degrees(np.arccos(np.clip(np.abs((s.axis * p.axis_dir).sum(1)), 0, 1)))
                        row += f"{np.median(err):5.2f} {np.percentile(err, 95):5.2f} |"
                        angles.append(p.mean_axis_angle(s.polylines[0]))
                    spr = p.theta_spread(s.polylines[0])
                    summary[m].append(spr)
                    row += f" {spr:6.2f} / {p.mean_axis_angle(s.polylines[0]):5.2f} |"
                print(row)
            print("spread median / worst: " + ", ".join(
                f"{m} {np.median(v):.2f} / {np.max(v):.2f}" for m, v in summary.items()))
            print(f"continuous mean segment angle: median {np.median(angles):.2f}")


if __name__ == "__main__":
    main()
