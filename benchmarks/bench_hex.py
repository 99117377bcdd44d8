"""Volume meshes of pipe solids: ours (hexahedra) beside gmsh alone on the same solids.

Run from the repository root::

    python benchmarks/bench_hex.py [--size H] [--models NAME ...] [--json OUT.json]
                                   [--timeout S]

Three methods per solid, at the same element size:

* **ours**: :func:`pipeseam.mesh` with ``volume=True`` (seams, structured wall quads,
  hexahedra built on them: layers through a hollow pipe's wall, O-grids in rods);
* **gmsh 3-D**: the unseamed solid, gmsh's default 3-D algorithm (tetrahedra);
* **gmsh recombine**: ``Mesh.Algorithm = 11`` (quasi-structured quads),
  ``Mesh.RecombineAll = 1`` and ``Mesh.Recombine3DAll = 1``.

Columns: elements by type (hex / tet / pyramid / prism), elements over volume / size**3,
gmsh ``minSJ`` min / mean (1 on every linear tetrahedron: gmsh's measure is the
Jacobian's variation over an element) and ``minSICN`` min / mean (shape), and seconds
(the whole run: ours includes seaming and surface meshing).  The models: the issue's
hollow elbow (:func:`cad_fixtures.pipes.hollow_elbow`, size 0.8 in the issue) and the
solid and hollow pipes of :func:`cad_fixtures.pipes.hex_pipe`.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _tables import print_table  # noqa: E402

from cad_fixtures import pipes  # noqa: E402

MODELS = ["hollow_elbow"] + [f"{k}_{v}" for k in pipes.HEX_KINDS for v in ("rod", "hollow")]
HEAD = ("model", "method", "hex", "tet", "pyr", "prism", "elements/req",
        "minSJ min / mean", "minSICN min / mean", "s")
NAMES = {5: "hex", 4: "tet", 7: "pyr", 6: "prism"}


def _shape(name: str):
    if name == "hollow_elbow":
        return pipes.hollow_elbow().shape
    kind, what = name.rsplit("_", 1)
    return pipes.hex_pipe(kind, what == "hollow").shape


def _volume(shape) -> float:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    p = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, p)
    return p.Mass()


def _stats(q) -> str:
    q = np.asarray(q)
    return "-" if not len(q) else f"{q.min():.3f} / {q.mean():.3f}"


def ours(name: str, size: float) -> dict:
    import pipeseam

    shape = _shape(name)
    t = time.perf_counter()
    res = pipeseam.mesh(shape, size=size, volume=True)
    dt = time.perf_counter() - t
    v = res.volume
    sicn = [s["min_sicn"] for s in res.report["volume"]["solids"]]
    return {"counts": {NAMES[t]: len(e) for t, e in v.elements.items()},
            "min_sj": _stats(np.concatenate(list(v.quality.values()))),
            "min_sicn": f"{min(s['min'] for s in sicn):.3f} / "
                        f"{np.mean([s['mean'] for s in sicn]):.3f}",
            "seconds": dt, "volume": _volume(shape),
            "kinds": [s["kind"] for s in res.report["volume"]["solids"]]}


def _gmsh_alone(name: str, size: float, recombine: bool, out) -> None:
    import gmsh

    from pipeseam.occ.io import write_shape

    shape = _shape(name)
    with tempfile.TemporaryDirectory() as tmp:
        brep = write_shape(shape, Path(tmp) / "m.brep")
        gmsh.initialize(["", "-noenv"], interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.logger.start()
            t = time.perf_counter()
            gmsh.model.occ.importShapes(str(brep))
            gmsh.model.occ.synchronize()
            gmsh.option.setNumber("Mesh.MeshSizeMax", size)
            gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
            if recombine:
                gmsh.option.setNumber("Mesh.Algorithm", 11)
                gmsh.option.setNumber("Mesh.RecombineAll", 1)
                gmsh.option.setNumber("Mesh.Recombine3DAll", 1)
            gmsh.model.mesh.generate(3)
            dt = time.perf_counter() - t
            counts, sj, sicn = {}, [], []
            for et in gmsh.model.mesh.getElementTypes(3):
                tags, _ = gmsh.model.mesh.getElementsByType(et)
                counts[NAMES.get(int(et), str(et))] = len(tags)
                sj.append(gmsh.model.mesh.getElementQualities(tags, "minSJ"))
                sicn.append(gmsh.model.mesh.getElementQualities(tags, "minSICN"))
            errors = [m for m in gmsh.logger.get() if m.startswith("Error")]
        finally:
            gmsh.finalize()
    got = {"counts": counts, "min_sj": _stats(np.concatenate(sj) if sj else []),
           "min_sicn": _stats(np.concatenate(sicn) if sicn else []), "seconds": dt,
           "volume": _volume(shape)}
    if not sum(counts.values()):
        got["error"] = f"no volume elements ({errors[-1][:60] if errors else 'no error'})"
    out.put(got)


def gmsh_alone(name: str, size: float, recombine: bool, timeout: float) -> dict:
    """In a child process, so that a run that takes too long can be stopped."""
    q: mp.Queue = mp.get_context("spawn").Queue()
    p = mp.get_context("spawn").Process(target=_gmsh_alone, args=(name, size, recombine, q))
    p.start()
    p.join(timeout)
    if p.is_alive():
        p.terminate()
        p.join()
        return {"error": f"stopped after {timeout:g} s"}
    return q.get() if not q.empty() else {"error": f"exit code {p.exitcode}"}


def _row(name: str, method: str, r: dict, size: float) -> tuple:
    if "error" in r:
        return (name, method, "-", "-", "-", "-", "-", "-", "-",
                f"{r.get('seconds', 0):.1f} ({r['error']})")
    c = r["counts"]
    n = sum(c.values())
    return (name, method, *(str(c.get(k, 0)) for k in ("hex", "tet", "pyr", "prism")),
            f"{n / (r['volume'] / size ** 3):.2f}", r["min_sj"], r["min_sicn"],
            f"{r['seconds']:.1f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=float, default=0.5,
                    help="element size (default 0.5; the hollow elbow at 0.8 as in the issue)")
    ap.add_argument("--models", nargs="*", default=MODELS, choices=MODELS)
    ap.add_argument("--timeout", type=float, default=120.0,
                    help="stop a gmsh-alone run after this many seconds")
    ap.add_argument("--json", help="write the measures here")
    ap.add_argument("--reuse-alone", metavar="JSON",
                    help="take the gmsh-alone rows from this earlier --json (same sizes)")
    args = ap.parse_args(argv)
    rows, out = [], {}
    old = json.loads(Path(args.reuse_alone).read_text()) if args.reuse_alone else {}
    for name in args.models:
        size = 0.8 if name == "hollow_elbow" else args.size
        prev = old.get(name) if old.get(name, {}).get("size") == size else None
        res = {"ours": ours(name, size)}
        for method, rec in (("gmsh 3-D", False), ("gmsh recombine", True)):
            res[method] = (prev[method] if prev is not None
                           else gmsh_alone(name, size, rec, args.timeout))
        out[name] = {"size": size, **res}
        for method, r in res.items():
            rows.append(_row(f"{name} ({size:g})", method, r, size))
        print(f"{name}: done", file=sys.stderr, flush=True)
    print_table(HEAD, rows)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
