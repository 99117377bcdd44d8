"""Aligned seams on connected pipe faces: native seams against ours (issue 5).

Run from the repository root::

    python benchmarks/bench_groups.py [--model fused_bend] [--mode split|seam]

For each loop shared by two pipe faces it prints the angle, about the loop's centre,
between the two faces' native seams where they meet the loop, and between the two
seams pipeseam wrote (with groups, and with ``--no-groups`` for comparison).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cad_fixtures import pipes  # noqa: E402
from pipeseam.occ.classify import classify_faces  # noqa: E402
from pipeseam.occ.grouping import loop_keys  # noqa: E402
from pipeseam.occ.pipeline import run_pipeline  # noqa: E402
from pipeseam.occ.refine import DEFAULT_ANGULAR_DEFLECTION  # noqa: E402
from pipeseam.occ.tessellate import model_size, tessellate  # noqa: E402


def _angle_about(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Angle (degrees) between ``a`` and ``b`` seen from the centre of the loop ``pts``."""
    c = pts.mean(axis=0)
    u, v = a - c, b - c
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v)), u @ v)))


def _end_on(polys, pts) -> np.ndarray | None:
    best, where = np.inf, None
    for poly in polys:
        for p in (np.asarray(poly[0]), np.asarray(poly[-1])):
            d = np.linalg.norm(pts - p, axis=1).min()
            if d < best:
                best, where = d, p
    return where


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="native vs aligned seams at shared loops")
    ap.add_argument("--model", default="fused_bend")
    ap.add_argument("--mode", choices=("split", "seam"), default="split")
    args = ap.parse_args(argv)
    shape = getattr(pipes, args.model)().shape
    fms = tessellate(shape, None, DEFAULT_ANGULAR_DEFLECTION)
    roles = classify_faces(fms, model_size(shape))
    at: dict = {}
    for fm, role in zip(fms, roles, strict=True):
        if role.role == "pipe":
            keys = loop_keys(fm)
            for e in role.end_loops or (0, 1):
                at.setdefault(keys[e], []).append((fm, e))
    shared = [u for u in at.values() if len(u) == 2]
    runs = {"groups": run_pipeline(shape, mode=args.mode),
            "no groups": run_pipeline(shape, mode=args.mode, groups=False)}
    print(f"model: {args.model}, mode: {args.mode}")
    head = f"{'faces':>8} {'loop centre':>24} {'native seams':>13} {'ours':>9} {'no groups':>10}"
    print(head)
    print("-" * len(head))
    for (fa, ea), (fb, _) in shared:
        pts = fa.vertices[fa.loops[ea].nodes]
        native = []
        for fm in (fa, fb):
            ends = [fm.vertices[s[k]] for s in fm.seam_nodes for k in (0, -1)]
            native.append(min(ends, key=lambda p: np.linalg.norm(pts - p, axis=1).min()))
        row = [_angle_about(pts, *native)]
        for rep in runs.values():
            faces = rep.report["faces"]
            pa, pb = (_end_on(faces[f.index]["seams"], pts) for f in (fa, fb))
            row.append(_angle_about(pts, pa, pb) if pa is not None and pb is not None else np.nan)
        centre = np.array2string(pts.mean(axis=0), precision=2, suppress_small=True)
        print(f"{fa.index:>3}-{fb.index:<4} {centre:>24} {row[0]:>11.2f}° {row[1]:>8.2e}° "
              f"{row[2]:>9.2f}°")
    for name, rep in runs.items():
        print(f"{name}: valid {rep.report['valid']}, groups {rep.report['groups']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
