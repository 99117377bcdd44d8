"""Quad meshes of the fixtures and the real models: gmsh alone against gmsh with our seams.

Run from the repository root::

    python benchmarks/bench_mesh.py [--set fixtures|real|foreign|all] [--size-factor F]
                                    [--fixtures NAME ...] [--models NAME ...] [--json OUT.json]

Both methods mesh at the same element size:

* **gmsh alone**: the unseamed model, quasi-structured quads (``Mesh.Algorithm = 11``,
  ``Mesh.RecombineAll = 1``);
* **ours**: :func:`pipeseam.mesh`, split-mode seams, transfinite recombined pipe patches
  with globally solved node counts, gmsh quads elsewhere.

Fixtures (``cad_fixtures.FIXTURES``, size 1/40 of the model size times
``--size-factor``), pipe faces only: the share of quads, minSICN min / mean, the share of
interior nodes whose valence is not 4, the mean angle of axial element edges to the axis,
elements over requested (area / size**2), and whether the mesh is conforming.

Real models (``tests/data/real/*.step``, size 1/60 of the bounding-box diagonal times
``--size-factor``), over the curved faces (every face not classified near-planar) and
over all faces: the share of quads, minSICN min / mean, inverted elements (minSICN < 0),
the share of irregular interior nodes (valence not 4, counted face by face), duplicate
nodes (nodes at the position of another node: cracks between faces or solids), and
the number of faces whose minSICN min is below gmsh alone's on the same face, and the
corner bound (the sine of the model's sharpest face corner under 90 degrees, measured at
the element size: what no conforming quad mesh can much exceed).

Foreign-style variants (``cad_fixtures.foreign``: each fixture with its pipe faces split
in halves, and with its native seams turned; the fixture's default size): the same
whole-model measures as the real models.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _tables import print_table  # noqa: E402

from cad_fixtures import FIXTURES  # noqa: E402
from pipeseam.meshing import mesh  # noqa: E402
from pipeseam.meshing.quality import irregular_interior  # noqa: E402

REAL = ROOT / "tests" / "data" / "real"
REAL_MODELS = sorted(p.stem for p in REAL.glob("*.step"))

HEAD = ("fixture", "method", "quads %", "minSICN min", "mean", "irregular %",
        "axis deg", "elements/req", "conf", "s")
REAL_HEAD = ("model", "method", "faces", "curved: quads %", "minSICN min / mean",
             "irregular %", "all: quads %", "minSICN min / mean", "inverted", "irregular %",
             "duplicate nodes", "faces below gmsh", "corner bound", "s")


def _row(name: str, method: str, rep: dict, seconds: float) -> tuple:
    p = rep["pipe"]
    q = p["min_sicn"]
    ang = "-" if p["axis_angle_deg"] is None else f"{p['axis_angle_deg']:.2f}"
    return (name, method, f"{100 * (p['quad_share'] or 0):.1f}",
            "-" if q["min"] is None else f"{q['min']:.3f}",
            "-" if q["mean"] is None else f"{q['mean']:.3f}",
            f"{100 * p['irregular_share']:.2f}", ang,
            f"{rep['elements'] / max(rep['requested_elements'], 1):.2f}",
            "yes" if rep["conforming"] else "NO", f"{seconds:.1f}")


def bench(name: str, factor: float) -> tuple[list[tuple], dict]:
    shape = FIXTURES[name]().shape
    t0 = time.perf_counter()
    ours = mesh(shape, size=None)
    t1 = time.perf_counter()
    size = ours.report["size"] * factor
    if factor != 1.0:
        ours = mesh(shape, size=size)
        t1 = time.perf_counter()
    alone = mesh(shape, size=size, structured=False, seam_report=ours.seam_report)
    t2 = time.perf_counter()
    return [_row(name, "gmsh alone", alone.report, t2 - t1),
            _row(name, "ours", ours.report, t1 - t0)], {"gmsh_alone": alone.report,
                                                        "ours": ours.report}


def duplicate_nodes(res, tol: float) -> int:
    """Used nodes that sit within ``tol`` of another node, beyond one per spot."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    used = np.unique(np.concatenate([np.ravel(s.quads) for s in res.surfaces]
                                    + [np.ravel(s.triangles) for s in res.surfaces]))
    pairs = cKDTree(res.nodes[used]).query_pairs(tol, output_type="ndarray")
    if not len(pairs):
        return 0
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                   shape=(len(used), len(used)))
    n_spots, _ = connected_components(g, directed=False)
    return len(used) - n_spots


def measure(res, curved_only: bool) -> dict:
    """Quads, minSICN, inverted elements and irregular nodes over a set of faces."""
    surfs = [s for s in res.surfaces if not curved_only or s.role != "near_planar"]
    nq = sum(len(s.quads) for s in surfs)
    nt = sum(len(s.triangles) for s in surfs)
    q = np.concatenate([s.quality for s in surfs]) if surfs else np.zeros(0)
    irr = inn = 0
    by_face: dict[int, list] = {}
    for s in surfs:
        by_face.setdefault(s.input_face, []).append(s)
    for ss in by_face.values():
        a, b = irregular_interior(np.vstack([s.quads for s in ss]),
                                  np.vstack([s.triangles for s in ss]))
        irr, inn = irr + a, inn + b
    return {"quads": 100.0 * nq / max(nq + nt, 1), "min": float(q.min()) if len(q) else None,
            "mean": float(q.mean()) if len(q) else None, "inverted": int(np.sum(q < 0)),
            "irregular": 100.0 * irr / max(inn, 1)}


def faces_below(ours: dict, alone: dict, margin: float = 0.01) -> list[int]:
    """Input faces whose minSICN min with ours is below gmsh alone's (beyond ``margin``)."""
    ref = {f["index"]: f["min_sicn"]["min"] for f in alone["faces"]}
    return [f["index"] for f in ours["faces"]
            if f["min_sicn"]["min"] is not None and ref.get(f["index"]) is not None
            and f["min_sicn"]["min"] < ref[f["index"]] - margin]


def _fmt(m: dict) -> tuple[str, str, str]:
    mm = "-" if m["min"] is None else f"{m['min']:.2f} / {m['mean']:.2f}"
    return f"{m['quads']:.1f}", mm, f"{m['irregular']:.1f}"


def _measured(res, diag: float, seconds: float) -> dict:
    return {"curved": measure(res, True), "all": measure(res, False),
            "duplicate_nodes": duplicate_nodes(res, 1e-6 * diag), "report": res.report,
            "seconds": seconds}


def _real_row(name: str, method: str, m: dict, below: list[int] | None) -> tuple:
    cur, al = m["curved"], m["all"]
    return (name, method, str(len(m["report"]["faces"])), *_fmt(cur), f"{al['quads']:.1f}",
            _fmt(al)[1], str(al["inverted"]), f"{al['irregular']:.1f}",
            str(m["duplicate_nodes"]), "-" if below is None else str(len(below)),
            _bound(m["report"]), f"{m['seconds']:.1f}")


def _bound(report: dict) -> str:
    """The model's minSICN bound from its sharpest corners (``report["overall"]
    ["sicn_bound"]``, pipeseam.meshing._corners), "-" where not measured."""
    b = report.get("overall", {}).get("sicn_bound")
    return "-" if b is None else f"{b:.2f}"


def bench_real(name: str, factor: float, alone: dict | None = None
               ) -> tuple[list[tuple], dict]:
    """Ours and gmsh alone on one real model; ``alone``: gmsh alone's measures from an
    earlier ``--json`` (gmsh alone is the slow part), else measured here."""
    from pipeseam.occ.io import read_shape
    from pipeseam.occ.tessellate import model_size

    shape = read_shape(REAL / f"{name}.step")
    return bench_model(name, shape, model_size(shape) / 60.0 * factor, alone)


def bench_model(name: str, shape, size: float | None, alone: dict | None = None
                ) -> tuple[list[tuple], dict]:
    """:func:`bench_real` on ``shape`` at ``size`` (None: the default size)."""
    from pipeseam.occ.tessellate import model_size

    diag = model_size(shape)
    t0 = time.perf_counter()
    res = mesh(shape, size=size)
    ours = _measured(res, diag, time.perf_counter() - t0)
    size = res.report["size"]
    if alone is None:
        t1 = time.perf_counter()
        same_faces = len(res.seam_report["faces"]) == len(alone_faces(shape))
        ref = mesh(shape, size=size, structured=False,
                   seam_report=res.seam_report if same_faces else None)
        alone = _measured(ref, diag, time.perf_counter() - t1)
    below = faces_below(ours["report"], alone["report"])
    rows = [_real_row(name, "gmsh alone", alone, None), _real_row(name, "ours", ours, below)]
    return rows, {"size": size, "faces_below_gmsh": below, "gmsh alone": alone, "ours": ours}


def bench_foreign(name: str, kind: str, factor: float) -> tuple[list[tuple], dict]:
    """A fixture's foreign-style variant (``cad_fixtures.foreign``: pipe faces split in
    halves, or native seams turned), whole model, at the fixture's default size."""
    from cad_fixtures import foreign

    shape = foreign.foreign_fixture(name, kind, seed=0, base=FIXTURES[name]()).shape
    size = None
    if factor != 1.0:
        size = mesh(shape).report["size"] * factor
    return bench_model(f"{name}@{kind}", shape, size)


def alone_faces(shape) -> list:
    from pipeseam.occ import faces_of

    return faces_of(shape)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", choices=("fixtures", "real", "foreign", "all"), default="all",
                    help="foreign: the fixtures' foreign-style variants, whole models")
    ap.add_argument("--size-factor", type=float, default=1.0,
                    help="element size relative to the default (fixtures: 1/40 of the "
                         "model size, real models: 1/60 of the bounding-box diagonal)")
    ap.add_argument("--fixtures", nargs="*", default=list(FIXTURES), choices=list(FIXTURES))
    ap.add_argument("--models", nargs="*", default=REAL_MODELS, choices=REAL_MODELS)
    ap.add_argument("--json", help="write both reports per fixture and model here")
    ap.add_argument("--reuse-alone", metavar="JSON",
                    help="real models: take gmsh alone's measures from an earlier --json")
    args = ap.parse_args(argv)
    reports: dict = {}
    if args.set in ("fixtures", "all"):
        rows = []
        for name in args.fixtures:
            r, reports[name] = bench(name, args.size_factor)
            rows += r
            print(f"  {name}: done", file=sys.stderr, flush=True)
        print_table(HEAD, rows)
    if args.set in ("foreign", "all"):
        rows = []
        for name in args.fixtures:
            for kind in ("split", "rotated"):
                r, reports[f"{name}@{kind}"] = bench_foreign(name, kind, args.size_factor)
                rows += r
            print(f"  {name}: done", file=sys.stderr, flush=True)
        print()
        print_table(REAL_HEAD, rows)
    if args.set in ("real", "all"):
        rows = []
        old = json.loads(Path(args.reuse_alone).read_text()) if args.reuse_alone else {}
        for name in args.models:
            prev = old.get(name, {}).get("gmsh alone")
            r, reports[name] = bench_real(name, args.size_factor, prev)
            rows += r
            print(f"  {name}: done", file=sys.stderr, flush=True)
        if args.set == "all":
            print()
        print_table(REAL_HEAD, rows)
    if args.json:
        Path(args.json).write_text(json.dumps(reports, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
