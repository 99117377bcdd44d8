"""``pipeseam mesh``: structured quads on the seamed fixtures through gmsh; report, formats, PNG."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

pytest.importorskip("OCP")
pytest.importorskip("cadquery")
pytest.importorskip("gmsh")

from scipy.spatial import cKDTree  # noqa: E402

from pipeseam.cli import main  # noqa: E402
from pipeseam.meshing import mesh  # noqa: E402
from pipeseam.meshing.quality import edge_use_counts, element_edges  # noqa: E402
from pipeseam.occ import write_shape  # noqa: E402
from pipeseam.occ.tessellate import model_size  # noqa: E402
from tests._brep_checks import fixture  # noqa: E402

#: Fixtures that add_seams seams completely (sweeps along 3-D curves, a Frenet sweep,
#: line-arc-line runs, a fused bend, a fillet ring, a hollow pipe).
CASES = ["line_arc_line_sweep", "fused_bend", "rmf_sweep_circle_3d_spline",
         "frenet_helix_sweep", "hollow_pipe", "pipe_on_plate_fillet"]


@functools.lru_cache(maxsize=None)
def meshed(name: str):
    return mesh(fixture(name).shape)


@pytest.mark.parametrize("name", CASES)
def test_pipe_faces_get_structured_quads(name):
    res = meshed(name)
    rep = res.report
    pipes = [f for f in rep["faces"] if f["role"] == "pipe"]
    assert len(pipes) == fixture(name).expected_pipes
    assert rep["transfinite_patches"] == 2 * len(pipes)
    for f in pipes:
        assert f["structured"] and f["quad_share"] == 1.0, f
        if f["loops"] == 2:
            assert f["irregular_interior"] == 0, f
        assert f["min_sicn"]["min"] >= 0.85, f
        assert f["min_sicn"]["mean"] >= 0.95, f
        assert f["axis_angle_deg"] is not None and f["axis_angle_deg"] <= 5.0, f
    p = rep["pipe"]
    assert p["quad_share"] == 1.0 and p["irregular_share"] == 0.0
    assert p["min_sicn"]["min"] >= 0.85 and p["min_sicn"]["mean"] >= 0.95
    assert p["axis_angle_deg"] <= 5.0


@pytest.mark.parametrize("name", CASES)
def test_mesh_is_conforming(name):
    res = meshed(name)
    assert res.report["conforming"] and res.report["nonconforming_edges"] == 0
    # closed solids: every element edge is shared by exactly two elements of the model
    edges = np.vstack([element_edges(s.quads, s.triangles) for s in res.surfaces])
    _, counts = edge_use_counts(edges)
    assert np.all(counts == 2), np.bincount(counts)
    # and no two nodes sit on the same spot (a duplicated node would be a crack)
    used = np.unique(edges)
    tol = 1e-7 * model_size(res.shape)
    pairs = cKDTree(res.nodes[used]).query_pairs(tol)
    assert not pairs
    # every curve's mesh edges are element edges of each face it bounds
    surf_edges = {s.tag: set(map(tuple, element_edges(s.quads, s.triangles).tolist()))
                  for s in res.surfaces}
    all_edges = set().union(*surf_edges.values())
    for e in res.curves.values():
        assert set(map(tuple, np.sort(e, axis=1).tolist())) <= all_edges


def test_requested_size_is_respected():
    res = meshed("hollow_pipe")
    rep = res.report
    assert 0.8 <= rep["elements"] / rep["requested_elements"] <= 1.25
    coarse = mesh(fixture("hollow_pipe").shape, size=2.0 * rep["size"])
    assert coarse.report["elements"] < 0.4 * rep["elements"]


@pytest.mark.parametrize("volume", [False, True])
def test_model_without_pipe_faces_is_meshed_and_says_so(volume):
    """A box: no pipe face, so no seam and no pipe patch; every face is still meshed
    (all quads, four-sided faces transfinite) and the report says why nothing is
    structured; with ``volume`` the solid is tetrahedra, with the reason."""
    import cadquery as cq

    box = cq.Workplane().box(10.0, 20.0, 30.0).val()
    res = mesh(box, size=3.0, volume=volume)
    rep = res.report
    assert rep["pipe"]["faces"] == 0 and rep["transfinite_patches"] == 0
    assert rep["overall"]["quad_share"] == 1.0 and rep["overall"]["min_sicn"]["min"] > 0.9
    assert any(n.startswith("no pipe faces") for n in rep["notes"])
    assert len(rep["faces"]) == 6 and rep["conforming"]
    if volume:
        (solid,) = rep["volume"]["solids"]
        assert not solid["hex"] and solid["kind"] == "tetrahedra: no pipe faces"
        assert solid["tetrahedra"] > 0


def test_faces_gmsh_does_not_read_back_are_named(monkeypatch):
    """A face that gmsh drops when it reads the seamed model is a clear error naming it
    (the mesh would silently miss it); a file gmsh cannot read at all too."""
    import cadquery as cq
    import gmsh

    from pipeseam import PipeseamError

    box = cq.Workplane().box(10.0, 20.0, 30.0).val()
    real = gmsh.model.occ.importShapes

    def drop_one(path, *a, **k):
        out = real(path, *a, **k)
        gmsh.model.occ.remove([(3, 1)])  # a surface of a volume cannot go alone
        gmsh.model.occ.remove([(2, 3)])
        return out

    monkeypatch.setattr(gmsh.model.occ, "importShapes", drop_one)
    with pytest.raises(PipeseamError, match=r"read 5 of the seamed model's 6 faces.*not read: face"):
        mesh(box, size=3.0)

    def unreadable(path, *a, **k):
        raise Exception(f"Could not read file '{path}'")

    monkeypatch.setattr(gmsh.model.occ, "importShapes", unreadable)
    with pytest.raises(PipeseamError, match="gmsh could not read the seamed model back"):
        mesh(box, size=3.0)


def test_gmsh_alone_anchor_runs():
    seam_report = meshed("hollow_pipe").seam_report
    res = mesh(fixture("hollow_pipe").shape, structured=False, seam_report=seam_report)
    rep = res.report
    assert not rep["structured"] and rep["transfinite_patches"] == 0
    assert rep["pipe"]["faces"] == 2 and rep["pipe"]["quad_share"] > 0.9
    assert rep["conforming"]


@pytest.fixture(scope="module")
def hollow_step(tmp_path_factory):
    return write_shape(fixture("hollow_pipe").shape,
                       tmp_path_factory.mktemp("mesh") / "hollow.step")


@pytest.mark.parametrize("ext", [".msh", ".vtk", ".inp"])
def test_cli_writes_mesh_formats(ext, hollow_step, tmp_path, capsys):
    out, rep = tmp_path / f"m{ext}", tmp_path / "r.json"
    assert main(["mesh", str(hollow_step), "-o", str(out), "--report", str(rep),
                 "--size", "1.5"]) == 0
    err = capsys.readouterr().err
    assert "100% quads" in err and "conforming: True" in err
    text = out.read_text(errors="replace")
    head = {".msh": "$MeshFormat", ".vtk": "# vtk DataFile", ".inp": "*Heading"}[ext]
    assert text.startswith(head) or head in text[:200]
    report = json.loads(rep.read_text())
    assert report["output"] == str(out) and report["size"] == 1.5
    assert report["pipe"]["quad_share"] == 1.0 and report["seams"]["valid"]


def test_cli_png_has_the_requested_size(hollow_step, tmp_path):
    import matplotlib.image as mpimg

    png = tmp_path / "m.png"
    assert main(["mesh", str(hollow_step), "-o", str(tmp_path / "m.msh"), "--png", str(png),
                 "--quiet"]) == 0
    img = mpimg.imread(png)
    assert img.shape[:2] == (800, 1000)
    assert png.stat().st_size > 10_000 and float(img[..., :3].std()) > 0.02


def test_render_seams_picture(tmp_path):
    import matplotlib.image as mpimg

    import pipeseam
    from pipeseam.render import render_seams

    shape = fixture("line_arc_line_sweep").shape
    res = pipeseam.add_seams(shape)
    path = render_seams(shape, res.report, tmp_path / "s.png", size=(400, 300),
                        axis_field=True, title="seams")
    assert mpimg.imread(path).shape[:2] == (300, 400)


def test_cli_mesh_bad_input(tmp_path, capsys):
    assert main(["mesh", str(tmp_path / "missing.step"), "-o", str(tmp_path / "o.msh")]) == 2
    assert "pipeseam: error:" in capsys.readouterr().err
    src = write_shape(fixture("hollow_pipe").shape, tmp_path / "h.brep")
    assert main(["mesh", str(src), "-o", str(tmp_path / "o.xyz")]) == 2
    assert "unknown mesh format" in capsys.readouterr().err


def _measured_around(res, index: int) -> int:
    """Elements around input face ``index``: its elements' boundary edges (the two loops;
    the cuts between its patches are interior) over two."""
    ss = [s for s in res.surfaces if s.input_face == index]
    _, counts = edge_use_counts(np.vstack([element_edges(s.quads, s.triangles) for s in ss]))
    return int(np.count_nonzero(counts == 1)) // 2


def test_coarse_size_gets_min_around():
    shape = fixture("hollow_pipe").shape
    coarse = 10.0 * meshed("hollow_pipe").report["size"]
    loose = mesh(shape, size=coarse, min_around=1)
    pipes = [f["index"] for f in loose.report["faces"] if f["role"] == "pipe"]
    assert len(pipes) == 2 and all(_measured_around(loose, i) < 8 for i in pipes)
    assert loose.report["raised_around"] == [] and loose.report["notes"] == []
    res = mesh(shape, size=coarse)  # default min_around=8
    rep = res.report
    assert rep["min_around"] == 8
    for i in pipes:
        assert _measured_around(res, i) >= 8
        f = next(f for f in rep["faces"] if f["index"] == i)
        assert f["elements_around"] == _measured_around(res, i)
    raised = {r["index"]: r for r in rep["raised_around"]}
    assert set(raised) == set(pipes)
    assert all(r["from"] == _measured_around(loose, i) and r["to"] >= 8
               for i, r in raised.items())
    assert len(rep["notes"]) == 1 and "fewer than 8" in rep["notes"][0]
    # more elements around, and along too: the patches keep their shape
    p = rep["pipe"]
    assert p["quad_share"] == 1.0 and p["min_sicn"]["min"] >= 0.85 and rep["conforming"]


@pytest.mark.parametrize("bad", [0, -3, float("nan"), float("inf"), 2.5, "8", True])
def test_min_around_bad_values(bad):
    from pipeseam.errors import PipeseamError

    with pytest.raises(PipeseamError, match="min_around must be a positive integer"):
        mesh(fixture("hollow_pipe").shape, min_around=bad)


def test_cli_min_around(hollow_step, tmp_path, capsys):
    out, rep = tmp_path / "m.msh", tmp_path / "r.json"
    assert main(["mesh", str(hollow_step), "-o", str(out), "--min-around", "nan"]) == 2
    assert "pipeseam: error: min_around must be a positive integer" in capsys.readouterr().err
    assert not out.exists()
    assert main(["mesh", str(hollow_step), "-o", str(out), "--report", str(rep),
                 "--size", "8", "--min-around", "12"]) == 0
    assert "note: the size gives" in capsys.readouterr().err
    report = json.loads(rep.read_text())
    assert report["min_around"] == 12
    assert [f["elements_around"] >= 12 for f in report["faces"] if f["role"] == "pipe"] \
        == [True, True]
