"""A STEP file of about 100 MB through ``pipeseam seam``: time and peak memory.

Run from the repository root::

    python benchmarks/bench_big_step.py [--mb 100] [--kind dense|many] [--keep DIR]

``dense``: open tubes, each one face on a B-spline surface with a dense control net
(96 x 128 poles, periodic around), along wavy paths with a varying radius: about 1 MB
of STEP per face, so 100 MB is about 100 pipe faces.  ``many``: copies of the
``pipe_rack`` fixture (one U-shaped pipe of 5 pipe faces each) in a 3-D grid: a
plant-like model with many small faces (about 17 kB of STEP per U pipe, so 100 MB is
about 6,000 of them, 30,000 pipe faces: half an hour and more on 2 cores; ``--mb`` tries
a part of it).

The model is generated and written once (timed), then ``pipeseam.cli.seam_file`` (the
CLI's code path: read, seam, write with the re-read check, report) runs in a child
process, which reports its stage timings and its peak resident memory (``ru_maxrss``).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CHILD = """
import json, resource, sys, time
sys.path.insert(0, {root!r})
t0 = time.perf_counter()
from pipeseam.cli import seam_file
report, timings = seam_file(sys.argv[1], sys.argv[2], sys.argv[3])
faces = report["faces"]
print(json.dumps(dict(
    timings=timings, wall=time.perf_counter() - t0,
    peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    faces=len(faces), pipes=sum(f["role"] == "pipe" for f in faces),
    seamed=sum(bool(f["seams"]) for f in faces), valid=report["valid"],
    roundtrip_ok=report["roundtrip"]["ok"])))
"""


def _dense_tube(k: int, nu: int = 96, nv: int = 128):
    """One open tube face on a periodic-around B-spline surface (``nu`` x ``nv`` poles)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.Geom import Geom_BSplineSurface
    from OCP.gp import gp_Pnt
    from OCP.TColgp import TColgp_Array2OfPnt
    from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal

    deg = 3
    x0, y0 = 30.0 * (k % 10), 30.0 * (k // 10)
    poles = TColgp_Array2OfPnt(1, nu, 1, nv)
    for j in range(nv):
        t = j / (nv - 1)
        cx = x0 + 4.0 * math.sin(2 * math.pi * t + k)
        cy = y0 + 3.0 * math.sin(3 * math.pi * t)
        r = 5.0 * (1.0 + 0.15 * math.sin(4 * math.pi * t + 0.3 * k))
        for i in range(nu):
            a = 2 * math.pi * i / nu
            poles.SetValue(i + 1, j + 1, gp_Pnt(cx + r * math.cos(a), cy + r * math.sin(a),
                                                 100.0 * t))
    uk, um = TColStd_Array1OfReal(1, nu + 1), TColStd_Array1OfInteger(1, nu + 1)
    for i in range(nu + 1):
        uk.SetValue(i + 1, float(i))
        um.SetValue(i + 1, 1)
    nk = nv - deg + 1
    vk, vm = TColStd_Array1OfReal(1, nk), TColStd_Array1OfInteger(1, nk)
    for i in range(nk):
        vk.SetValue(i + 1, i / (nk - 1))
        vm.SetValue(i + 1, deg + 1 if i in (0, nk - 1) else 1)
    surf = Geom_BSplineSurface(poles, uk, vk, um, vm, deg, deg, True, False)
    return BRepBuilderAPI_MakeFace(surf, 1e-7).Face()


def _rack(k: int):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from OCP.gp import gp_Trsf, gp_Vec

    t = gp_Trsf()  # a compact 3-D grid: the model size (and the default tolerances
    # relative to it) grows as the cube root of the count (a line of 40 pipes, 8000 long,
    # gets a write-back tolerance of 8 against pipes of radius 2, and nothing is seamed)
    t.SetTranslation(gp_Vec(40.0 * (k % 8), 8.0 * ((k // 8) % 8), 35.0 * (k // 64)))
    return BRepBuilderAPI_Transform(_RACK[0], t, True).Shape()  # copies: no shared geometry


_RACK: list = []


def build(kind: str, mb: float, path: Path) -> dict:
    """Write a model of about ``mb`` MB to ``path`` (estimated from a small sample)."""
    from pipeseam.occ import write_shape
    from pipeseam.occ.io import make_compound

    make = _dense_tube if kind == "dense" else _rack
    if kind == "many" and not _RACK:
        from cad_fixtures import pipe_rack

        _RACK.append(pipe_rack(1).shape)
    t0 = time.perf_counter()
    sample = path.with_name("sample" + path.suffix)
    write_shape(make_compound([make(k) for k in range(4)]), sample)
    per = (sample.stat().st_size - 1500) / 4  # bytes per part (header aside)
    sample.unlink()
    n = max(1, round(mb * 1e6 / per))
    write_shape(make_compound([make(k) for k in range(n)]), path)
    return {"parts": n, "mb": path.stat().st_size / 1e6, "build_s": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mb", type=float, default=100.0, help="target size (default 100)")
    ap.add_argument("--kind", choices=("dense", "many"), default="dense")
    ap.add_argument("--keep", type=Path, help="write the files here (kept)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="pipeseam_big_") as tmp:
        d = args.keep or Path(tmp)
        d.mkdir(parents=True, exist_ok=True)
        src = d / f"big_{args.kind}.step"
        made = build(args.kind, args.mb, src)
        print(f"{src.name}: {made['mb']:.1f} MB, {made['parts']} parts, "
              f"generated and written in {made['build_s']:.1f} s", flush=True)
        child = subprocess.run([sys.executable, "-c", CHILD.format(root=str(ROOT)), str(src),
                                str(d / "out.step"), str(d / "report.json")],
                               capture_output=True, text=True)
        if child.returncode != 0:
            print(child.stderr[-3000:])
            sys.exit(child.returncode)
        r = json.loads(child.stdout.strip().splitlines()[-1])
        t = r["timings"]
        print(f"faces {r['faces']}, pipe faces {r['pipes']}, seamed {r['seamed']}, "
              f"valid {r['valid']}, re-reads as written {r['roundtrip_ok']}")
        print("seconds: " + ", ".join(f"{k} {v:.1f}" for k, v in t.items()))
        print(f"whole child process {r['wall']:.1f} s, peak memory {r['peak_rss_mb']:.0f} MB; "
              f"output {(d / 'out.step').stat().st_size / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
