"""The extra cut of ``split`` mode: where it leaves the seam and where it ends.

A periodic face with one seam gets a second cut, the seam moved by an offset (a fraction
of the period; half a period unless that crosses a hole: :func:`_extra_offset`, from
:func:`_hole_fractions`), ending on each loop at the point that fraction of the loop's
length further round (:func:`_extra_cut_keys`) or where the loop crosses the moved
seam's isoline (:func:`_loop_point_at_u`). :func:`_key_on_loop` finds a registered
split point on a loop.
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS, TopoDS_Edge

from ._faceplan import WriteBackError, loop_point_at, loop_uv
from ._patches import Plan
from ._pcurve import uv_of
from ._topology import Registry


def _hole_fractions(info, base) -> list[tuple[float, float]]:
    """Per inner loop, the range of offsets (fractions of the period, from the seam
    ``base``) that a copy of the seam moved by that offset would cross."""
    k = int(np.argmax(np.abs(info.period)))
    per = float(info.period[k])
    ts = np.linspace(base.FirstParameter(), base.LastParameter(), 101)
    buv = np.array([uv_of(base, t) for t in ts])
    order = np.argsort(buv[:, 1 - k])
    bv, bu = buv[order, 1 - k], buv[order, k]
    out = []
    for hole in info.holes:
        pts = []
        for e in hole:
            f, l_ = BRep_Tool.Range_s(e, info.face)
            for t in np.linspace(f, l_, 33):
                pts.append(loop_uv(info, e, t, np.zeros(2)))
        pts = np.array(pts)
        d = (pts[:, k] - np.interp(pts[:, 1 - k], bv, bu)) / per
        d = d - np.floor(d[0])
        d = d - np.round(d - d[0])  # unwrap around the first point
        out.append((float(d.min()), float(d.max())))
    return out


def _extra_offset(info, base, holes_done) -> float:
    """Offset (fraction of the period) of the extra cut: 0.5 unless that crosses a hole,
    else the candidate farthest from every hole (and from the seam itself)."""
    if not info.holes:
        return 0.5
    ranges = [r for h, r in enumerate(_hole_fractions(info, base)) if h not in holes_done]

    def clearance(f):
        c = min(f, 1.0 - f)
        for lo, hi in ranges:
            for m in (-2, -1, 0, 1, 2):
                a, b = lo + m, hi + m
                c = min(c, 0.0 if a <= f <= b else min(abs(f - a), abs(f - b)))
        return c

    cands = np.linspace(0.05, 0.95, 181)
    scores = np.array([clearance(f) for f in cands])
    if clearance(0.5) >= 0.25 * scores.max() and clearance(0.5) > 0:
        return 0.5
    return float(cands[int(np.argmax(scores - 1e-3 * np.abs(cands - 0.5)))])


def _extra_cut_keys(plan: Plan, reg: Registry, frac: float) -> tuple:
    info = plan.info
    base = plan.cuts[0]
    k = int(np.argmax(np.abs(info.period)))
    keys = []
    for side in (0, 1):
        loop = info.loops[side]
        pos, t = _key_on_loop(reg, loop, base.keys[side])
        end = base.curve.FirstParameter() if side == 0 else base.curve.LastParameter()
        target = uv_of(base.curve, end) + frac * info.period
        best = None
        for f in sorted({frac, 1.0 - frac}):
            opos, ot = loop_point_at(loop, pos, t, f)
            uv = loop_uv(info, loop[opos], ot, target)
            d = abs(uv[k] - target[k])
            if best is None or d < best[0]:
                best = (d, opos, ot)
        keys.append(reg.add(loop[best[1]], best[2]))
    return tuple(keys)


def _key_on_loop(reg: Registry, loop: list[TopoDS_Edge], key: tuple) -> tuple[int, float]:
    for pos, edge in enumerate(loop):
        if key[0] == "e" and reg.edges.FindIndex(edge) == key[1]:
            return pos, reg.param(key, edge)
    if key[0] == "v":
        v = reg.vertices.FindKey(key[1])
        for pos, edge in enumerate(loop):
            first, last = TopExp.FirstVertex_s(edge, True), TopExp.LastVertex_s(edge, True)
            if first.IsSame(v) or last.IsSame(v):
                return pos, reg.param(key, TopoDS.Edge_s(edge))
    raise WriteBackError("split point is not on the face's loop")


def _loop_point_at_u(info, loop: list[TopoDS_Edge], target: np.ndarray, k: int
                     ) -> tuple[int, float] | None:
    """Where the loop crosses the isoline through ``target`` (parameter ``k`` fixed):
    ``(edge position, edge parameter)`` of the crossing nearest ``target``."""
    best = None
    per = abs(float(info.period[k]))
    for pos, edge in enumerate(loop):
        f, l_ = BRep_Tool.Range_s(edge, info.face)
        ts = np.linspace(f, l_, 65)
        uv = np.array([loop_uv(info, edge, t, target) for t in ts])
        d = uv[:, k] - target[k]
        # each sample is shifted by whole periods next to the target, so d jumps from
        # +period/2 to -period/2 half a period away: a change of sign there is no crossing
        real = np.abs(np.diff(d)) < 0.5 * per if per else np.ones(len(d) - 1, bool)
        for i in np.flatnonzero((np.sign(d[:-1]) * np.sign(d[1:]) <= 0) & real):
            w = d[i] / (d[i] - d[i + 1]) if d[i] != d[i + 1] else 0.0
            t = ts[i] + w * (ts[i + 1] - ts[i])
            other = uv[i, 1 - k] + w * (uv[i + 1, 1 - k] - uv[i, 1 - k])
            gap = abs(other - target[1 - k])
            if best is None or gap < best[0]:
                best = (gap, pos, float(t))
    return None if best is None else best[1:]
