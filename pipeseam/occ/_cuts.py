"""A seamed face's cuts for the write-back: their split points and their pcurves.

:func:`_register_cuts` turns each face plan's seam chains into cuts (solved seams, a
seam through holes as portions) with their end points registered as split points, and
adds the extra cut of ``split`` mode; :func:`_fit_cuts` fits their pcurves, the extra
cut's from the seam's (helpers in ``_extracut``).
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Tool

from ._cutfit import fit_cut, offset_cut
from ._extracut import _extra_cut_keys, _extra_offset, _key_on_loop, _loop_point_at_u
from ._faceplan import loop_point_at, loop_uv, nearest_shift
from ._patches import Cut, Plan
from ._pcurve import fit_pcurve, uv_of
from ._topology import Registry


def _register_cuts(plans: dict[int, Plan], reg: Registry, mode: str, tol: float):
    for plan in plans.values():
        loops = plan.info.loops + plan.info.holes
        for chain in plan.chains:
            parts = []
            for i, rev in chain:
                ea, eb = plan.ends[i]
                poly = plan.polylines[i]
                if rev:
                    ea, eb, poly = eb, ea, poly[::-1]
                ka = reg.add(loops[ea[0]][ea[1]], ea[2])
                kb = reg.add(loops[eb[0]][eb[1]], eb[2])
                parts.append(Cut(None, 0.0, (ka, kb), True, poly, loops=(ea[0], eb[0])))
            if len(parts) == 1:
                plan.cuts.append(parts[0])
            else:
                keys = (parts[0].keys[0], parts[-1].keys[1])
                holes = [p.loops[1] - 2 for p in parts[:-1]]
                plan.cuts.append(Cut(None, 0.0, keys, True, None, parts=parts, holes=holes))
    if mode != "split":
        return
    for plan in plans.values():
        if len(plan.cuts) != 1:
            continue
        # the extra cut's split points are registered once the seam is fitted (its
        # offset is chosen to keep clear of the holes): see _extra_cut_keys
        plan.cuts.append(Cut(None, 0.0, None, False))


def _point(reg: Registry, key: tuple) -> np.ndarray:
    p = BRep_Tool.Pnt_s(reg.vertex(key))
    return np.array([p.X(), p.Y(), p.Z()])


def _fit_cut_memo(memo: dict | None, index: int, *args):
    """:func:`fit_cut` of face ``index``, remembered in ``memo`` (failures too) across the
    write-back's attempts on one shape, which fit the same seams again and again."""
    if memo is None:
        return fit_cut(*args)
    info, points, uva, uvb, pa, pb, tol = args
    memo = memo.setdefault("fit", {})
    key = (index, np.ascontiguousarray(points).tobytes(), uva.tobytes(), uvb.tobytes(),
           pa.tobytes(), pb.tobytes(), tol)
    if key not in memo:
        try:
            memo[key] = fit_cut(*args)
        except Exception as exc:  # noqa: BLE001 - the same failure next time
            memo[key] = exc
    if isinstance(memo[key], Exception):
        raise memo[key]
    return memo[key]


def _fit_cuts(plan: Plan, reg: Registry, tol: float, iso_extra: bool = False,
              memo: dict | None = None):
    """Fit the plan's cuts; ``iso_extra``: the extra cut of split mode ends where each
    loop crosses the seam's isoline moved by the offset (not half-way round the loop by
    length), for loops whose parameter along the period is far from uniform; ``memo``:
    see :func:`_fit_cut_memo`."""
    info = plan.info
    loops = info.loops + info.holes
    for cut in plan.cuts:
        if not cut.solved:
            continue
        for part in cut.pieces():
            la, lb = part.loops
            (pa, ta), (pb, tb) = (
                _key_on_loop(reg, loops[lid], k)
                for lid, k in zip(part.loops, part.keys, strict=True)
            )
            near = np.zeros(2)
            uva = loop_uv(info, loops[la][pa], ta, near)
            uvb = loop_uv(info, loops[lb][pb], tb, near)
            part.curve, part.length, _ = _fit_cut_memo(
                memo,
                plan.index,
                info,
                part.points,
                uva,
                uvb,
                _point(reg, part.keys[0]),
                _point(reg, part.keys[1]),
                tol,
            )
        if cut.parts:  # one curve through the portions, as the base of the extra cut
            pts: list[np.ndarray] = []
            for part in cut.parts:
                c = part.curve
                uv = np.array(
                    [uv_of(c, t) for t in np.linspace(c.FirstParameter(), c.LastParameter(), 24)]
                )
                if pts:
                    uv += nearest_shift(info, pts[-1] - uv[0])
                pts.extend(uv)
            uv = np.array(pts)
            par = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(uv, axis=0), axis=1))])
            cut.curve = fit_pcurve(uv, par, 1e-6)
    for cut in plan.cuts:
        if cut.solved:
            continue
        base = plan.cuts[0]
        frac = 0.5
        if cut.keys is None:
            if info.periodic:
                frac = _extra_offset(info, base.curve, set(base.holes))
            cut.keys = _extra_cut_keys(plan, reg, frac) if info.periodic else None
            if iso_extra and info.periodic:
                k = int(np.argmax(np.abs(info.period)))
                ends = (base.curve.FirstParameter(), base.curve.LastParameter())
                hits = [_loop_point_at_u(info, info.loops[side],
                                         uv_of(base.curve, ends[side]) + frac * info.period, k)
                        for side in (0, 1)]
                if all(hits):
                    cut.keys = tuple(reg.add(info.loops[side][h[0]], h[1])
                                     for side, h in enumerate(hits))
            if cut.keys is None:  # a non-periodic face: half-way round each loop
                keys = []
                for side in (0, 1):
                    lp = info.loops[side]
                    pos, t = _key_on_loop(reg, lp, base.keys[side])
                    opos, ot = loop_point_at(lp, pos, t, 0.5)
                    keys.append(reg.add(lp[opos], ot))
                cut.keys = tuple(keys)
        shift = frac * info.period
        s_a = uv_of(base.curve, base.curve.FirstParameter()) + shift
        s_b = uv_of(base.curve, base.curve.LastParameter()) + shift
        (pa, ta), (pb, tb) = (_key_on_loop(reg, info.loops[s], cut.keys[s]) for s in (0, 1))
        uva = loop_uv(info, info.loops[0][pa], ta, s_a)
        uvb = loop_uv(info, info.loops[1][pb], tb, s_b)
        if info.periodic:
            cut.curve = offset_cut(base.curve, shift, uva, uvb)
        else:
            cut.curve = fit_pcurve(np.array([uva, uvb]), np.array([0.0, 1.0]), 1e-9)
        cut.length = cut.curve.LastParameter()
