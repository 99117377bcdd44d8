"""Fuzzer: seeded random pipe models through the whole pipeline (issue 13, item 1).

Run from the repository root::

    python benchmarks/fuzz.py [--n 1000] [--seed S] [--jobs N] [--mode split|seam]
                              [--json out.json] [--verbose]

Models ``S, S + 1, ..., S + n - 1`` of :func:`cad_fixtures.fuzz.fuzz_model` (sweeps along
random splines and helices, circular and elliptic sections, lofted tubes of varying
radius, cones and reducers, fillets to plates, random holes, fused bends, hollow pipes,
native seams rotated to random angles, closed faces split in two) are seamed with
:func:`pipeseam.occ.pipeline.run_pipeline` and checked by
:func:`cad_fixtures.fuzz.check_model`.  One line is printed per failing model (its seed
and reasons) as the models finish, then:

* the share of models seamed (every pipe face recognised and seamed) and of pipe faces;
* the share valid after a STEP round trip (``write_checked(...).ok`` and the re-read
  file valid by ``BRepCheck_Analyzer``);
* the worst relative area error, input vs output, and the worst theta spread of a seam
  measured about the known axis path, each with its seed;
* the failures grouped by reason, with their seeds.

``--jobs N`` runs the models in a process pool (``concurrent.futures``) of ``N`` workers
(default 1); the results do not depend on it.  The exit status is 0 when every model
meets the issue's targets (:data:`cad_fixtures.fuzz.TARGETS`), else 1.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cad_fixtures.fuzz import FuzzOutcome, run_seed  # noqa: E402

#: Seeds listed per reason in the summary.
MAX_SEEDS_SHOWN = 20


def _quiet(verbose: bool) -> None:
    """Worker set-up: pipeseam's fall-back warnings off unless ``verbose``."""
    if not verbose:
        logging.getLogger("pipeseam").setLevel(logging.ERROR)
        import warnings

        warnings.simplefilter("ignore")


def _run(seed: int, mode: str, verbose: bool) -> FuzzOutcome:
    _quiet(verbose)
    return run_seed(seed, mode)


def _died(seed: int, exc: BaseException) -> FuzzOutcome:
    o = FuzzOutcome(seed)
    o.failures.append(("worker died", f"{type(exc).__name__}: {exc}"[:200]))
    return o


def _alone(seed: int, mode: str, verbose: bool) -> FuzzOutcome:
    """``seed`` in a pool of its own: a crash of its worker is its outcome."""
    with ProcessPoolExecutor(max_workers=1) as pool:
        try:
            return pool.submit(_run, seed, mode, verbose).result()
        except BrokenProcessPool as exc:
            return _died(seed, exc)


def _pooled(seeds: list[int], jobs: int, mode: str, verbose: bool, record) -> None:
    """Run ``seeds`` in a pool of ``jobs`` workers, ``record`` each outcome.

    A worker that dies (a crash in OCCT) breaks the whole pool: the seeds that did not
    finish are then run again, the first ``jobs`` of them (those that were running) each
    in a pool of its own, so that the crash is pinned on its seed, the rest in a new
    pool.
    """
    pending = list(seeds)
    while pending:
        finished: set[int] = set()
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {pool.submit(_run, s, mode, verbose): s for s in pending}
            try:
                for fut in as_completed(futures):
                    o = fut.result()
                    finished.add(futures[fut])
                    record(o)
            except BrokenProcessPool:
                pass
        pending = [s for s in pending if s not in finished]
        for s in pending[:jobs]:
            record(_alone(s, mode, verbose))
        pending = pending[jobs:]


def failure_line(o: FuzzOutcome) -> str:
    """One line for a failing model: seed, kind, variant and its reasons."""
    what = f"{o.kind}{'@' + o.foreign if o.foreign else ''}"
    reasons = "; ".join(f"{r}: {d}" for r, d in o.failures)
    return f"FAIL seed {o.seed} [{what}] {reasons}"


def _share(k: int, n: int) -> str:
    return f"{k}/{n} ({100.0 * k / n:.1f} %)" if n else "0/0"


def _seeds(seeds: list[int]) -> str:
    shown = ", ".join(map(str, seeds[:MAX_SEEDS_SHOWN]))
    return shown + (f", ... ({len(seeds)} in all)" if len(seeds) > MAX_SEEDS_SHOWN else "")


def summary(outcomes: list[FuzzOutcome], wall: float | None = None) -> list[str]:
    """The summary lines of a run (outcomes in seed order).

    Parameters
    ----------
    outcomes : list of FuzzOutcome
        One per model.
    wall : float, optional
        Wall-clock seconds of the run.

    Returns
    -------
    list of str
        Shares, worst measures, failures grouped by reason, times.
    """
    n = len(outcomes)
    built = [o for o in outcomes if o.built]
    lines = [f"models: {n} (built {len(built)}), failing: {sum(not o.ok for o in outcomes)}"]
    faces = sum(o.pipe_faces for o in built)
    lines.append(f"seamed: {_share(sum(o.seamed for o in outcomes), n)} models; pipe faces "
                 f"{_share(sum(o.seamed_faces for o in built), faces)}")
    lines.append("valid after a STEP round trip: "
                 f"{_share(sum(o.valid and o.roundtrip_ok for o in outcomes), n)}")
    areas = [o for o in built if not math.isnan(o.area_error)]
    if areas:
        w = max(areas, key=lambda o: o.area_error)
        lines.append(f"worst area error: {w.area_error:.2e} (seed {w.seed}, {w.kind})")
    if built:
        w = max(built, key=lambda o: o.spread_deg)
        lines.append(f"worst theta spread: {w.spread_deg:.2f} deg (seed {w.seed}, {w.kind}"
                     f"{'@' + w.foreign if w.foreign else ''})")
    groups: dict[str, list[FuzzOutcome]] = defaultdict(list)
    for o in outcomes:
        for reason in dict.fromkeys(r for r, _ in o.failures):
            groups[reason].append(o)
    lines.append("failures by reason:" + ("" if groups else " none"))
    for reason, group in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        kinds = defaultdict(int)
        for o in group:
            kinds[o.kind] += 1
        first = next(d for r, d in group[0].failures if r == reason)
        lines.append(f"  {reason}: {len(group)} models, seeds {_seeds([o.seed for o in group])}")
        lines.append(f"    kinds: {', '.join(f'{k} {v}' for k, v in sorted(kinds.items()))}")
        lines.append(f"    e.g. seed {group[0].seed}: {first}")
    if outcomes:
        slow = max(outcomes, key=lambda o: o.seconds)
        total = sum(o.seconds for o in outcomes)
        lines.append(f"time: {total:.0f} s in the models (mean {total / n:.2f} s, slowest "
                     f"seed {slow.seed}: {slow.seconds:.1f} s)"
                     + (f", {wall:.0f} s wall clock" if wall is not None else ""))
    return lines


def main(argv: list[str] | None = None) -> int:
    """Run the fuzzer; see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000, help="number of models (default 1000)")
    ap.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    ap.add_argument("--jobs", type=int, default=1,
                    help=f"worker processes (default 1; this machine has {os.cpu_count()})")
    ap.add_argument("--mode", choices=("split", "seam"), default="split")
    ap.add_argument("--json", type=Path, help="write every model's outcome here")
    ap.add_argument("--verbose", action="store_true", help="show pipeseam's warnings")
    args = ap.parse_args(argv)
    if args.n < 1 or args.jobs < 1:
        ap.error("--n and --jobs must be positive")
    seeds = range(args.seed, args.seed + args.n)
    print(f"fuzz: {args.n} models, seeds {seeds.start}-{seeds.stop - 1}, mode {args.mode}, "
          f"{args.jobs} job(s)", flush=True)
    t0 = time.perf_counter()
    outcomes: list[FuzzOutcome] = []
    done = 0

    def record(o: FuzzOutcome) -> None:
        nonlocal done
        done += 1
        outcomes.append(o)
        if not o.ok:
            print(failure_line(o), flush=True)
        if done % 50 == 0:
            print(f"... {done}/{args.n} models, {time.perf_counter() - t0:.0f} s",
                  file=sys.stderr, flush=True)

    if args.jobs == 1:
        _quiet(args.verbose)
        for s in seeds:
            record(run_seed(s, args.mode))
    else:
        _pooled(list(seeds), args.jobs, args.mode, args.verbose, record)
    wall = time.perf_counter() - t0
    outcomes.sort(key=lambda o: o.seed)
    print()
    for line in summary(outcomes, wall):
        print(line)
    if args.json:
        args.json.write_text(json.dumps([asdict(o) for o in outcomes], indent=1) + "\n")
    return 0 if all(o.ok for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
