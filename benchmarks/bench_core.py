"""Benchmark of the core solver on bent pipes, stage by stage, beside libigl's curvature.

Run: ``python benchmarks/bench_core.py [--sizes 25000 100000 400000] [--kind torus]``.
The machine may be shared: each stage's fastest of ``--repeat`` runs is shown.
Prints one table row per mesh size: seconds per stage of ``solve_seam`` (curvature,
cross-field and smoothing, axis field, seam for each method) and ``igl.principal_curvature``
on the same mesh in the same run, plus microseconds per vertex.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pipeseam._blas import one_blas_thread
from pipeseam.analytic import bent_pipe
from pipeseam.axis_field import axis_field
from pipeseam.cross_field import CrossField, FrameField
from pipeseam.curvature import principal_curvature
from pipeseam.mesh_topology import validate_mesh
from pipeseam.seam import continuous_seam, snapped_edge_seam, solve_seam
from pipeseam.seam_paths import default_start, edge_only_seam
from pipeseam.smoothing import polish_cross_field, smooth_cross_field


def _t(f, *a, **k):
    t = time.perf_counter()
    out = f(*a, **k)
    return out, time.perf_counter() - t


@one_blas_thread
def stages(V, F) -> dict[str, float]:
    """Seconds per stage; the sum of a method's stages is its whole solve.

    Run with one BLAS thread, as ``solve_seam`` runs (:mod:`pipeseam._blas`), so that the
    stage rows measure what the entry point does.
    """
    (V, F, topo), t_val = _t(validate_mesh, V, F)
    loops = topo.loops
    curv, t_curv = _t(principal_curvature, V, F, topo)

    def cross():
        fr = FrameField.build(topo, curv.normals)
        cf = CrossField(fr, fr.angle_of(curv.d1))
        res = smooth_cross_field(cf, 5)
        return polish_cross_field(res.field, cf.phi, curv.anisotropy * topo.degree, iterations=5)

    cf, t_cross = _t(cross)
    af, t_axis = _t(axis_field, cf, loops)
    start = default_start(topo, loops[0])
    _, t_edge_paper = _t(edge_only_seam, topo, af.axis, start, loops[1])
    _, t_cont = _t(continuous_seam, topo, af.axis, loops, start)
    _, t_edge = _t(snapped_edge_seam, topo, af.axis, loops, start)
    common = t_val + t_curv + t_cross + t_axis
    return {
        "validate": t_val,
        "curvature": t_curv,
        "cross+smooth": t_cross,
        "axis": t_axis,
        "seam edge-paper": t_edge_paper,
        "seam continuous": t_cont,
        "seam edge": t_edge,
        "total edge-paper": common + t_edge_paper,
        "total continuous": common + t_cont,
        "total edge": common + t_edge,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[25000, 100000, 400000])
    ap.add_argument("--kind", default="torus", choices=["torus", "rmf_3d"])
    ap.add_argument("--repeat", type=int, default=2, help="runs per size; the fastest of each stage is shown")
    args = ap.parse_args()
    try:
        import igl
    except ImportError:  # benchmark-only dependency
        igl = None
        print("libigl not installed (pip install libigl): its column is left empty")
    rows = []
    for n in args.sizes:
        p = bent_pipe(n, kind=args.kind)
        V, F = p.vertices, p.faces
        runs = []
        for _ in range(max(1, args.repeat)):
            st = stages(V, F)
            # the public entry point end to end, for reference
            _, st["solve_seam()"] = _t(solve_seam, V, F)
            if igl is not None:
                _, st["igl curvature"] = _t(igl.principal_curvature, V, F.astype(np.int64))
            runs.append(st)
        st = {k: min(r[k] for r in runs) for k in runs[0]}
        rows.append((len(V), st))
    keys = list(rows[0][1])
    print(f"\nbent pipe ({args.kind}), jittered triangulation; seconds")
    print(f"{'stage':18s}" + "".join(f"{n:>12,d}" for n, _ in rows))
    for k in keys:
        print(f"{k:18s}" + "".join(f"{st.get(k, float('nan')):12.3f}" for _, st in rows))
    print(f"{'us/vertex cont.':18s}" + "".join(f"{1e6 * st['total continuous'] / n:12.2f}" for n, st in rows))
    print(f"{'us/vertex edge':18s}" + "".join(f"{1e6 * st['total edge-paper'] / n:12.2f}" for n, st in rows))
    if len(rows) > 1:
        g = lambda k: (rows[-1][1][k] / rows[-1][0]) / (rows[0][1][k] / rows[0][0])  # noqa: E731
        print(f"time per vertex growth {rows[0][0]:,} -> {rows[-1][0]:,}: continuous {g('total continuous'):.2f}x, "
              f"edge-paper {g('total edge-paper'):.2f}x")


if __name__ == "__main__":
    main()
