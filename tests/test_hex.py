"""Hexahedral meshes of pipe solids (issue 12): ``pipeseam.mesh(volume=True)`` and
``pipeseam mesh --volume``.

Every solid and hollow pipe kind of :func:`cad_fixtures.pipes.hex_pipe` is meshed once
(size 0.5: 2 elements through the 1-thick walls, 38-44 around) and checked against its
own CAD geometry (volume and area by OCCT): all hexahedra, gmsh minSJ, conforming,
element count against volume / size**3, positive volumes, the .inp read back.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

pytest.importorskip("gmsh")
pytest.importorskip("OCP")

from cad_fixtures import pipes  # noqa: E402
from pipeseam.errors import OptionError  # noqa: E402
from pipeseam.meshing._hexgrid import hex_corner_sj, hex_volumes  # noqa: E402

SIZE = 0.5
CASES = [(k, h) for k in pipes.HEX_KINDS for h in (False, True)]
_CACHE: dict = {}


def _props(shape) -> tuple[float, float]:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    v, a = GProp_GProps(), GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, v)
    BRepGProp.SurfaceProperties_s(shape, a)
    return v.Mass(), a.Mass()


def _meshed(kind: str, hollow: bool, tmp_path_factory):
    key = (kind, hollow)
    if key not in _CACHE:
        import pipeseam

        fx = pipes.hex_pipe(kind, hollow)
        out = tmp_path_factory.mktemp("hex") / f"{fx.name}.inp"
        res = pipeseam.mesh(fx.shape, size=SIZE, volume=True, output=out)
        _CACHE[key] = (fx, res, out, *_props(fx.shape))
    return _CACHE[key]


@pytest.fixture(params=CASES, ids=[f"{k}_{'hollow' if h else 'rod'}" for k, h in CASES])
def case(request, tmp_path_factory):
    return _meshed(*request.param, tmp_path_factory)


def _faces(hexes: np.ndarray) -> np.ndarray:
    return hexes[:, [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6],
                     [3, 0, 4, 7]]].reshape(-1, 4)


def test_all_hexahedra_with_quality_and_count(case):
    fx, res, _, volume, _ = case
    vol = res.report["volume"]
    assert len(vol["solids"]) == 1
    s = vol["solids"][0]
    assert s["hex"] and s["kind"] == ("hollow pipe" if fx.meta["hollow"] else "rod")
    assert s["hex_share"] == 1.0 and vol["overall"]["hex_share"] == 1.0
    assert set(res.volume.elements) == {5}
    q = res.volume.quality[5]  # gmsh minSJ per element, as gmsh computed it
    assert q.min() >= 0.7 and q.mean() >= 0.9
    assert s["min_sj"]["min"] == pytest.approx(q.min(), abs=1e-4)
    n = len(res.volume.hexahedra)
    assert n == s["elements"]
    expected = volume / SIZE ** 3
    assert expected / 1.3 <= n <= 1.3 * expected, (n, expected)
    if fx.meta["hollow"]:
        assert s["layers"] >= 2
        assert n == s["around"] * s["along"] * s["layers"]


def test_conforming_and_closed(case):
    """No two nodes at one place; every inner face between exactly two hexahedra; the
    faces used once are the model's boundary: their area is the CAD area (a gap or a
    non-conforming joint inside would add faces there)."""
    fx, res, _, _, area = case
    x, h = res.volume.nodes, res.volume.hexahedra
    used = np.unique(h)
    key = np.round(x[used] / (1e-4 * SIZE)).astype(np.int64)
    assert len(np.unique(key, axis=0)) == len(used)
    _, c = np.unique(np.sort(_faces(h), axis=1), axis=0, return_counts=True)
    assert c.max() <= 2
    faces = _faces(h)
    _, inv = np.unique(np.sort(faces, axis=1), axis=0, return_inverse=True)
    p = x[faces[c[inv.ravel()] == 1]]  # the faces used once, in their cyclic order
    quad_area = 0.5 * (np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
                       + np.linalg.norm(np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]), axis=1))
    n_around = res.report["volume"]["solids"][0]["around"]
    tol = 2 * (math.pi / n_around) ** 2 + 0.01  # chords of the circles, curvature along
    assert quad_area.sum() == pytest.approx(area, rel=tol)


def test_positive_volumes_fill_the_solid(case):
    fx, res, _, volume, _ = case
    x, h = res.volume.nodes, res.volume.hexahedra
    v = hex_volumes(x, h)
    assert (v > 0).all()
    assert (hex_corner_sj(x, h) > 0).all()
    n_around = res.report["volume"]["solids"][0]["around"]
    lost = 1 - math.sin(2 * math.pi / n_around) * n_around / (2 * math.pi)  # inscribed polygon
    assert v.sum() == pytest.approx(volume * (1 - lost), rel=0.005 + lost)
    assert v.sum() < volume * (1 + 1e-3)  # nodes on the surfaces: never bulging out


def _read_inp(path) -> tuple[int, dict[str, int], dict[str, int]]:
    """Nodes, elements per Abaqus type, elements per element set of an .inp file."""
    nodes, types, sets, mode, cur = 0, {}, {}, None, None
    for line in open(path, encoding="ascii"):
        line = line.strip()
        if not line or line.startswith("**"):
            continue
        if line.startswith("*"):
            head = line.upper()
            mode, cur = None, None
            if head.startswith("*NODE"):
                mode = "node"
            elif head.startswith("*ELEMENT"):
                mode, cur = "elem", re.search(r"TYPE=(\w+)", head).group(1)
            elif head.startswith("*ELSET"):
                mode, cur = "set", re.search(r"ELSET=(\w+)", head).group(1)
                sets[cur] = 0
            continue
        vals = [v for v in line.split(",") if v.strip()]
        if mode == "node":
            nodes += 1
        elif mode == "elem":
            types[cur] = types.get(cur, 0) + 1
        elif mode == "set":
            sets[cur] += len(vals)
    return nodes, types, sets


def test_inp_reads_back(case):
    fx, res, out, _, _ = case
    nodes, types, sets = _read_inp(out)
    n = len(res.volume.hexahedra)
    assert types == {"C3D8": n}
    tag = res.report["volume"]["solids"][0]["volume"]
    assert sets == {f"SOLID{tag}": n}
    assert nodes == len(np.unique(res.volume.hexahedra))


def test_inp_reads_back_with_meshio(case):
    """An independent reader (meshio's Abaqus reader) sees the same hexahedra, nodes and
    element set, and the same volume."""
    meshio = pytest.importorskip("meshio")
    _, res, out, _, _ = case
    m = meshio.read(out, file_format="abaqus")
    assert [b.type for b in m.cells] == ["hexahedron"]
    hexa = m.cells[0].data
    assert len(hexa) == len(res.volume.hexahedra)
    assert len(m.points) == len(np.unique(res.volume.hexahedra))
    tag = res.report["volume"]["solids"][0]["volume"]
    sets = {k.upper(): sum(len(c) for c in v) for k, v in m.cell_sets.items()}
    assert sets[f"SOLID{tag}"] == len(hexa)  # the solid's set (gmsh adds one per block)
    theirs = hex_volumes(m.points, hexa)  # positive and of pipeseam's own total volume
    mine = hex_volumes(res.volume.nodes, res.volume.hexahedra)
    assert (theirs > 0).all() and theirs.sum() == pytest.approx(mine.sum(), rel=1e-6)


def test_msh_reads_back_with_gmsh(tmp_path):
    import gmsh

    import pipeseam

    fx = pipes.hex_pipe("elbow", hollow=True)
    out = tmp_path / "elbow.msh"
    res = pipeseam.mesh(fx.shape, size=1.0, volume=True, output=out)
    gmsh.initialize(["", "-noenv"], interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(out))
        types = {int(t): len(gmsh.model.mesh.getElementsByType(t)[0])
                 for t in gmsh.model.mesh.getElementTypes()}
        groups = gmsh.model.getPhysicalGroups(3)
    finally:
        gmsh.finalize()
    assert types == {5: len(res.volume.hexahedra)}
    assert len(groups) == 1


def test_layers_option_and_thin_wall():
    import pipeseam

    fx = pipes.hex_pipe("straight", hollow=True)
    res = pipeseam.mesh(fx.shape, size=1.0, volume=True, layers=3)
    s = res.report["volume"]["solids"][0]
    assert s["layers"] == 3 and s["elements"] == s["around"] * s["along"] * 3
    t = fx.meta["inner_radius"], pipes.HEX_KINDS["straight"][1]
    wall = t[1] - t[0]
    thin = pipeseam.mesh(fx.shape, size=1.5 * wall, volume=True)
    s = thin.report["volume"]["solids"][0]
    assert s["layers"] == 2 and s["hex_share"] == 1.0
    assert any("thinner than the size" in n for n in thin.report["notes"])
    assert s["thickness"]["min"] == pytest.approx(wall, rel=1e-3)


@pytest.mark.parametrize("bad", [0, -1, float("nan"), 2.5, True, "3"])
def test_bad_layers_rejected(bad):
    import pipeseam

    fx = pipes.hex_pipe("straight", hollow=True)
    with pytest.raises(OptionError, match="layers"):
        pipeseam.mesh(fx.shape, size=1.0, volume=True, layers=bad)


def _write(shape, path):
    from pipeseam.occ.io import write_shape

    write_shape(shape, path)
    return str(path)


@pytest.mark.parametrize("bad", ["0", "-1", "NaN", "2.5"])
def test_cli_bad_layers(tmp_path, capsys, bad):
    from pipeseam.cli import main

    src = _write(pipes.hex_pipe("straight", hollow=True).shape, tmp_path / "p.brep")
    with pytest.raises(SystemExit) as exc:
        main(["mesh", src, "-o", str(tmp_path / "p.inp"), "--volume", "--layers", bad])
    assert exc.value.code == 2
    assert "--layers" in capsys.readouterr().err
    assert not (tmp_path / "p.inp").exists()


def _pipe_and_box():
    import cadquery as cq
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    comp = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(comp)
    b.Add(comp, pipes.hex_pipe("straight", hollow=True).shape)
    b.Add(comp, cq.Solid.makeBox(6, 6, 6, cq.Vector(10, 0, 0)).wrapped)
    return comp


def test_cli_volume_with_a_box(tmp_path, capsys):
    """A hollow pipe and a box: the pipe is hexahedra, the box tetrahedra (and pyramids
    on its quadrangles), reported with the reason; with --only-hex the box is left out."""
    from pipeseam.cli import main

    src = _write(_pipe_and_box(), tmp_path / "mix.brep")
    rep = tmp_path / "mix.json"
    assert main(["mesh", src, "-o", str(tmp_path / "mix.inp"), "--volume", "--size", "1",
                 "--report", str(rep)]) == 0
    assert "hexahedra" in capsys.readouterr().err
    vol = json.loads(rep.read_text())["volume"]
    kinds = sorted(s["kind"] for s in vol["solids"])
    assert kinds[0] == "hollow pipe" and kinds[1].startswith("tetrahedra: no pipe faces")
    box = next(s for s in vol["solids"] if not s["hex"])
    assert box["cad_volume"] == pytest.approx(216.0, rel=1e-6)
    assert box["tetrahedra"] > 0 and box["hex_share"] == 0.0
    assert 0 < vol["overall"]["hex_share"] < 1
    _, types, sets = _read_inp(tmp_path / "mix.inp")
    assert {"C3D8", "C3D4"} <= set(types) and len(sets) == 2

    assert main(["mesh", src, "-o", str(tmp_path / "only.msh"), "--volume", "--size", "1",
                 "--only-hex", "--report", str(rep)]) == 0
    vol = json.loads(rep.read_text())["volume"]
    box = next(s for s in vol["solids"] if not s["hex"])
    assert box["kind"].startswith("skipped") and box["elements"] == 0
    assert vol["overall"]["hex_share"] == 1.0


@pytest.mark.parametrize("hollow", [True, False], ids=["hollow", "rod"])
def test_two_solids_end_to_end_share_the_joint(hollow):
    """Two pipe solids touching end to end (made conformal: one common end face): the
    hexahedra of both share the joint's nodes, so the faces there are inner faces."""
    import cadquery as cq
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    import pipeseam

    comp = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(comp)
    for z0 in (0.0, 10.0):
        w = cq.Workplane("XY").workplane(offset=z0).circle(4.0)
        b.Add(comp, (w.circle(3.0) if hollow else w).extrude(10.0).val().wrapped)
    res = pipeseam.mesh(comp, size=1.0, volume=True)
    vol = res.report["volume"]
    assert [s["hex"] for s in vol["solids"]] == [True, True]
    x, h = res.volume.nodes, res.volume.hexahedra
    used = np.unique(h)
    assert len(np.unique(np.round(x[used] / 1e-4).astype(np.int64), axis=0)) == len(used)
    _, c = np.unique(np.sort(_faces(h), axis=1), axis=0, return_counts=True)
    assert c.max() == 2
    # faces used once: the outer boundary only (none at z = 10, the joint)
    f = _faces(h)
    _, inv = np.unique(np.sort(f, axis=1), axis=0, return_inverse=True)
    once = f[c[inv.ravel()] == 1]
    z = x[once][:, :, 2]
    assert len(once) and not (np.abs(z - 10.0) < 1e-6).all(axis=1).any()


def test_wall_thickness_going_to_zero_is_not_layered():
    """An eccentric tube: outer r 4, inner r 3 moved by ``off``.  At 0.5 the wall is 0.5
    to 1.5 thick: hexahedra; at 0.97 it goes down to 0.03: no layers, tetrahedra, and the
    report says why."""
    import cadquery as cq

    import pipeseam

    for off, hexed in ((0.5, True), (0.97, False)):
        outer = cq.Workplane("XY").circle(4.0).extrude(10.0).val()
        tube = outer.cut(cq.Workplane("XY").center(off, 0).circle(3.0).extrude(10.0).val())
        s = pipeseam.mesh(tube, size=0.5, volume=True).report["volume"]["solids"][0]
        assert s["hex"] is hexed
        if hexed:
            assert s["thickness"]["min"] == pytest.approx(1.0 - off, rel=0.02)
            assert s["thickness"]["max"] == pytest.approx(1.0 + off, rel=0.02)
            assert s["min_sj"]["min"] >= 0.7
        else:
            assert "thickness goes down to" in s["kind"] and s["tetrahedra"] > 0


@pytest.mark.parametrize("hollow", [True, False], ids=["hollow", "rod"])
def test_tetrahedra_meet_the_hexahedra_at_a_shared_end_face(hollow):
    """A pipe standing on a plate (its end face shared, the plate holed like the bore):
    the plate is tetrahedra whose pyramids sit on the hexahedra's end faces, every one of
    them (conforming through the cap), and no two nodes at one place."""
    import cadquery as cq
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    import pipeseam

    comp = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(comp)
    w = cq.Workplane("XY").circle(4.0)
    b.Add(comp, (w.circle(3.0) if hollow else w).extrude(12.0).val().wrapped)
    plate = cq.Workplane("XY").workplane(offset=12.0).rect(14, 14)
    b.Add(comp, (plate.circle(3.0) if hollow else plate).extrude(3.0).val().wrapped)
    res = pipeseam.mesh(comp, size=0.8, volume=True)
    vol = res.report["volume"]
    pipe, other = vol["solids"]
    assert pipe["hex"] and not other["hex"] and other["pyramids"] > 0
    assert pipe["min_sj"]["min"] >= 0.7
    assert any("conforming there (pyramids)" in n for n in vol["notes"])
    x = res.volume.nodes
    el = res.volume.elements
    used = np.unique(np.concatenate([e.ravel() for e in el.values()]))
    assert len(np.unique(np.round(x[used] / 1e-4).astype(np.int64), axis=0)) == len(used)
    faces = _faces(el[5])
    on_cap = faces[(np.abs(x[faces][:, :, 2] - 12.0) < 1e-6).all(axis=1)]
    bases = {tuple(sorted(p[:4])) for p in el[7].tolist()}
    assert len(on_cap) == pipe["around"] * (pipe.get("layers") or 0) or not hollow
    assert len(on_cap) > 0 and all(tuple(sorted(f)) in bases for f in on_cap.tolist())
