"""Writing solved seams back into B-rep shapes (pipeseam.occ.writeback)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("OCP")
cq = pytest.importorskip("cadquery")

from OCP.BRep import BRep_Tool  # noqa: E402
from OCP.BRepAdaptor import BRepAdaptor_Surface  # noqa: E402
from OCP.BRepCheck import BRepCheck_Analyzer  # noqa: E402
from OCP.IFSelect import IFSelect_RetDone  # noqa: E402
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Reader, STEPControl_Writer  # noqa: E402
from OCP.TopAbs import TopAbs_FACE, TopAbs_FORWARD, TopAbs_REVERSED, TopAbs_WIRE  # noqa: E402
from OCP.TopExp import TopExp, TopExp_Explorer  # noqa: E402
from OCP.TopoDS import TopoDS, TopoDS_Iterator  # noqa: E402
from OCP.TopTools import TopTools_IndexedMapOfShape  # noqa: E402

from pipeseam.occ._area import shape_area  # noqa: E402
from pipeseam.occ.writeback import seam_edge, write_seams  # noqa: E402

R = 2.0
TOL = 2e-3
RNG = np.random.default_rng(7)


def _faces(shape):
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, m)
    return [TopoDS.Face_s(m.FindKey(i + 1)) for i in range(m.Extent())]


def _area(shape) -> float:
    return shape_area(shape)


def _noisy(points: np.ndarray, radius: float = R) -> np.ndarray:
    return points + RNG.uniform(-1e-4 * radius, 1e-4 * radius, points.shape)


def _kind(face) -> str:
    return str(BRepAdaptor_Surface(face).GetType()).split("_")[-1]


def _pipe_indices(shape) -> list[int]:
    return [i for i, f in enumerate(_faces(shape)) if _kind(f) != "Plane"]


def _wire_uses(face):
    """(edge, orientation) of every edge use in the face's wires, and the wire count."""
    uses, nwires = [], 0
    exp = TopExp_Explorer(face.Oriented(face.Orientation()), TopAbs_WIRE)
    while exp.More():
        nwires += 1
        it = TopoDS_Iterator(exp.Current())
        while it.More():
            uses.append(TopoDS.Edge_s(it.Value()))
            it.Next()
        exp.Next()
    return uses, nwires


# ---------------------------------------------------------------- fixtures


def cylinder(theta0: float = 1.0, rotate_deg: float = 0.0):
    """A cylinder (axis z, height 10) and an axial polyline at angle theta0."""
    wp = cq.Workplane().cylinder(10.0, R)
    shape = wp.val()
    if rotate_deg:
        shape = shape.rotate(cq.Vector(0, 0, 0), cq.Vector(0, 0, 1), rotate_deg)
    z = np.linspace(-5.0, 5.0, 40)
    th = theta0 + 0.02 * np.sin(np.pi * (z + 5) / 10)  # a slightly drifting seam
    poly = np.c_[R * np.cos(th), R * np.sin(th), z]
    return shape.wrapped, {0: [_noisy(poly)]}


def torus_elbow(v0: float = 2.0):
    """A 90 degree elbow (torus face) made by revolving a circle; a v = v0 isoline."""
    shape = cq.Workplane("XZ").center(6.0, 0).circle(R).revolve(90, (-6.0, 0, 0), (-6.0, 1, 0))
    shape = shape.val().wrapped
    (idx,) = _pipe_indices(shape)
    tor = BRepAdaptor_Surface(_faces(shape)[idx]).Torus()
    ax = tor.Position()
    c, x, y, zd = (
        np.array([d.X(), d.Y(), d.Z()])
        for d in (ax.Location(), ax.XDirection(), ax.YDirection(), ax.Direction())
    )
    u0, u1 = (
        BRepAdaptor_Surface(_faces(shape)[idx]).FirstUParameter(),
        BRepAdaptor_Surface(_faces(shape)[idx]).LastUParameter(),
    )
    u = np.linspace(u0, u1, 40)[:, None]
    big, small = tor.MajorRadius(), tor.MinorRadius()
    poly = (
        c
        + (big + small * math.cos(v0)) * (np.cos(u) * x + np.sin(u) * y)
        + small * math.sin(v0) * zd
    )
    return shape, {idx: [_noisy(poly)]}


def _path_points(wire: cq.Wire, theta: float, n: int = 40):
    """Points a(s) + r (cos theta N + sin theta B) of a tube around a path in the XZ plane."""
    b = np.array([0.0, 1.0, 0.0])
    pts = []
    for s in np.linspace(0.0, 1.0, n):
        a = np.array(wire.positionAt(s).toTuple())
        t = np.array(wire.tangentAt(s).toTuple())
        nrm = np.cross(b, t)
        nrm /= np.linalg.norm(nrm)
        pts.append(a + R * (math.cos(theta) * nrm + math.sin(theta) * b))
    return np.array(pts)


def spline_sweep(theta: float = 0.5):
    """A circle swept along a planar spline (B-spline pipe face)."""
    path = cq.Workplane("XZ").spline([(0, 0), (2, 6), (5, 12)], tangents=[(0, 1), (0, 1)])
    wire = cq.Wire.assembleEdges([path.val()])
    shape = cq.Workplane("XY").circle(R).sweep(cq.Workplane().add(wire)).val().wrapped
    (idx,) = _pipe_indices(shape)
    return shape, {idx: [_noisy(_path_points(wire, theta))]}


def line_arc_line(theta: float = 0.8):
    """A circle swept along line, arc, line: three connected pipe faces."""
    e1 = cq.Edge.makeLine(cq.Vector(0, 0, 0), cq.Vector(0, 0, 10))
    e2 = cq.Edge.makeThreePointArc(
        cq.Vector(0, 0, 10),
        cq.Vector(8 - 8 * math.cos(math.pi / 4), 0, 10 + 8 * math.sin(math.pi / 4)),
        cq.Vector(8, 0, 18),
    )
    e3 = cq.Edge.makeLine(cq.Vector(8, 0, 18), cq.Vector(18, 0, 18))
    wire = cq.Wire.assembleEdges([e1, e2, e3])
    shape = cq.Workplane("XY").circle(R).sweep(cq.Workplane().add(wire), transition="round")
    shape = shape.val().wrapped
    seams = {}
    for idx in _pipe_indices(shape):
        face = _faces(shape)[idx]
        best = None
        for edge in (e1, e2, e3):
            w = cq.Wire.assembleEdges([edge])
            pts = _path_points(w, theta)
            d = cq.Face(face).distance(cq.Vertex.makeVertex(*pts[20]))
            if best is None or d < best[0]:
                best = (d, pts)
        seams[idx] = [_noisy(best[1])]
    return shape, seams


FIXTURES = {
    "cylinder": cylinder,
    "cylinder_rotated": lambda: cylinder(theta0=2.5, rotate_deg=137.0),
    "cylinder_at_native_seam": lambda: cylinder(theta0=0.0),
    "torus": torus_elbow,
    "spline_sweep": spline_sweep,
    "line_arc_line": line_arc_line,
}


# ---------------------------------------------------------------- checks


def _check_common(shape, seams, res):
    assert res.valid
    assert BRepCheck_Analyzer(res.shape).IsValid()
    a0, a1 = _area(shape), _area(res.shape)
    assert abs(a1 - a0) <= 1e-6 * a0
    out = _faces(res.shape)
    assert len(res.faces) == len(_faces(shape))
    seen = []
    for fr in res.faces:
        assert fr.ok, fr.note
        assert fr.output_faces
        seen += fr.output_faces
    assert sorted(seen) == list(range(len(out)))
    for idx, polys in seams.items():
        fr = res.faces[idx]
        assert len(fr.seam_edges) == len(polys)
        assert fr.deviation <= TOL
        for edge in fr.seam_edges:
            # the seam edge is an edge of the output faces of this input face
            assert any(any(u.IsSame(edge) for u in _wire_uses(out[k])[0]) for k in fr.output_faces)
    return out


@pytest.mark.parametrize("name", sorted(FIXTURES))
def test_split_mode(name, tmp_path):
    shape, seams = FIXTURES[name]()
    res = write_seams(shape, seams, mode="split", tolerance=TOL)
    out = _check_common(shape, seams, res)
    for idx in seams:
        fr = res.faces[idx]
        assert len(fr.output_faces) == 2
        for k in fr.output_faces:
            uses, nwires = _wire_uses(out[k])
            assert nwires == 1 and len(uses) == 4, (name, k, len(uses))
    _check_step(res.shape, tmp_path)


@pytest.mark.parametrize("name", sorted(FIXTURES))
def test_seam_mode(name, tmp_path):
    shape, seams = FIXTURES[name]()
    res = write_seams(shape, seams, mode="seam", tolerance=TOL)
    out = _check_common(shape, seams, res)
    for idx in seams:
        fr = res.faces[idx]
        assert len(fr.output_faces) == 1
        uses, nwires = _wire_uses(out[fr.output_faces[0]])
        assert nwires == 1
        (seam,) = fr.seam_edges
        twice = [u for u in uses if u.IsSame(seam)]
        assert len(twice) == 2
        assert {u.Orientation() for u in twice} == {TopAbs_FORWARD, TopAbs_REVERSED}
        others = [u for u in uses if not u.IsSame(seam)]
        repeated = [u for u in others if sum(o.IsSame(u) for o in others) > 1]
        assert not repeated  # the native seam is gone
        assert len(others) == 2  # each loop split at exactly one point (the seam end)
        ends = {TopExp.FirstVertex_s(seam), TopExp.LastVertex_s(seam)}
        for loop in others:
            v1, v2 = TopExp.FirstVertex_s(loop), TopExp.LastVertex_s(loop)
            assert v1.IsSame(v2)
            assert any(v1.IsSame(v) for v in ends)
    _check_step(res.shape, tmp_path)


def _check_step(shape, tmp_path):
    path = str(tmp_path / "out.step")
    writer = STEPControl_Writer()
    writer.Transfer(shape, STEPControl_AsIs)
    assert writer.Write(path) == IFSelect_RetDone
    reader = STEPControl_Reader()
    assert reader.ReadFile(path) == IFSelect_RetDone
    reader.TransferRoots()
    back = reader.OneShape()
    assert len(_faces(back)) == len(_faces(shape))
    assert BRepCheck_Analyzer(back).IsValid()


def test_box_without_seams():
    box = cq.Workplane().box(1, 2, 3).val().wrapped
    res = write_seams(box, {}, mode="split")
    assert res.valid and res.shape.IsSame(box)
    assert [f.output_faces for f in res.faces] == [[i] for i in range(6)]
    assert all(f.ok for f in res.faces)


def test_bad_face_kept_others_seamed():
    shape, seams = line_arc_line()
    pipes = sorted(seams)
    seams[pipes[1]] = [np.array([[100.0, 0, 0], [101.0, 0, 0]])]  # nowhere near the face
    seams[0 if 0 not in pipes else max(pipes) + 1] = [np.zeros((3, 3))]  # a planar cap
    res = write_seams(shape, seams, mode="split", tolerance=TOL)
    assert res.valid
    assert not res.faces[pipes[1]].ok and res.faces[pipes[1]].note
    assert len(res.faces[pipes[1]].output_faces) == 1
    assert res.faces[pipes[0]].ok and len(res.faces[pipes[0]].output_faces) == 2
    assert abs(_area(res.shape) - _area(shape)) <= 1e-6 * _area(shape)


def test_seam_edge_follows_polyline():
    shape, seams = cylinder(theta0=0.7)
    face = _faces(shape)[0]
    (poly,) = seams[0]
    edge = seam_edge(face, poly, TOL)
    from pipeseam.occ._pcurve import edge_deviation

    assert edge_deviation(edge, poly) <= TOL
    f, l_ = BRep_Tool.Range_s(edge)
    assert BRep_Tool.CurveOnSurface_s(edge, face, f, l_) is not None


def test_gmsh_transfinite_quads(tmp_path):
    gmsh = pytest.importorskip("gmsh")
    from OCP.BRepTools import BRepTools

    shape, seams = line_arc_line()
    res = write_seams(shape, seams, mode="split", tolerance=TOL)
    assert res.valid
    path = str(tmp_path / "split.brep")
    BRepTools.Write_s(res.shape, path)
    patches = {k for i in seams for k in res.faces[i].output_faces}
    gmsh.initialize(["", "-noenv"])
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.importShapes(path)
        gmsh.model.occ.synchronize()
        surfaces = [t for _, t in gmsh.model.getEntities(2)]
        assert len(surfaces) == len(_faces(res.shape))
        pipe_tags = [s for s in surfaces if len(gmsh.model.getBoundary([(2, s)])) == 4]
        assert len(pipe_tags) == len(patches)
        # opposite sides need equal node counts: union the linked curves
        group: dict[int, int] = {}

        def find(c):
            while group.setdefault(c, c) != c:
                c = group[c]
            return c

        def ends(c):
            return {abs(t) for _, t in gmsh.model.getBoundary([(1, c)], oriented=False)}

        for s in pipe_tags:
            curves = [abs(t) for _, t in gmsh.model.getBoundary([(2, s)], oriented=False)]
            for a in curves:  # opposite sides share no corner
                for b in curves:
                    if a < b and not ends(a) & ends(b):
                        group[find(a)] = find(b)
        counts: dict[int, int] = {}
        for c in list(group):
            n = max(4, int(round(gmsh.model.occ.getMass(1, c) / 0.6)) + 1)
            counts[find(c)] = max(counts.get(find(c), 0), n)
        for c in list(group):
            gmsh.model.mesh.setTransfiniteCurve(c, counts[find(c)])
        for s in pipe_tags:
            gmsh.model.mesh.setTransfiniteSurface(s)
            gmsh.model.mesh.setRecombine(2, s)
        gmsh.model.mesh.generate(2)
        for s in pipe_tags:
            types, tags, _ = gmsh.model.mesh.getElements(2, s)
            names = [gmsh.model.mesh.getElementProperties(t)[0] for t in types]
            assert len(types) == 1 and names[0].startswith("Quadrilateral"), names
            q = gmsh.model.mesh.getElementQualities(list(tags[0]), "minSICN")
            assert min(q) > 0.2
    finally:
        gmsh.finalize()


def _tube_polyline(radius: float, theta: float, z0: float, z1: float) -> np.ndarray:
    z = np.linspace(z0, z1, 40)
    return _noisy(np.c_[radius * np.cos(theta + 0 * z), radius * np.sin(theta + 0 * z), z])


def _cylinder_faces(shape, radius=None):
    out = []
    for i, f in enumerate(_faces(shape)):
        a = BRepAdaptor_Surface(f)
        if _kind(f) == "Cylinder" and (
            radius is None or abs(a.Cylinder().Radius() - radius) < 1e-9
        ):
            out.append(i)
    return out


@pytest.mark.parametrize("mode", ["split", "seam"])
def test_located_shape(mode):
    shape, seams = cylinder(1.0)
    loc = cq.Location(cq.Vector(1, 2, 3), cq.Vector(1, 0, 0), 30)
    moved = cq.Shape.cast(shape).moved(loc).wrapped
    trsf = loc.wrapped.Transformation()
    from OCP.gp import gp_Pnt

    def tr(p):
        q = gp_Pnt(*map(float, p)).Transformed(trsf)
        return (q.X(), q.Y(), q.Z())

    seams = {0: [np.array([tr(p) for p in seams[0][0]])]}
    res = write_seams(moved, seams, mode=mode, tolerance=TOL)
    _check_common(moved, seams, res)


@pytest.mark.parametrize("mode", ["split", "seam"])
def test_hollow_pipe_inner_and_outer(mode):
    shape = cq.Workplane().circle(2).circle(1).extrude(10).val().wrapped
    seams = {}
    for i in _cylinder_faces(shape):
        radius = BRepAdaptor_Surface(_faces(shape)[i]).Cylinder().Radius()
        seams[i] = [_tube_polyline(radius, 0.3, 0.0, 10.0)]
    assert len(seams) == 2
    res = write_seams(shape, seams, mode=mode, tolerance=TOL)
    out = _check_common(shape, seams, res)
    for i in seams:
        assert len(res.faces[i].output_faces) == (2 if mode == "split" else 1)
        assert all(len(_wire_uses(out[k])[0]) == 4 for k in res.faces[i].output_faces)


@pytest.mark.parametrize("mode", ["split", "seam"])
def test_pipe_with_radial_hole(mode, tmp_path):
    shape = cq.Workplane().cylinder(10, R).cut(cq.Workplane("XZ").circle(0.5).extrude(-5))
    shape = shape.val().wrapped
    (idx,) = _cylinder_faces(shape, R)
    seams = {idx: [_tube_polyline(R, 3.5, -5.0, 5.0)]}
    res = write_seams(shape, seams, mode=mode, tolerance=TOL)
    out = _check_common(shape, seams, res)
    wires = sorted(_wire_uses(out[k])[1] for k in res.faces[idx].output_faces)
    assert wires == ([1, 2] if mode == "split" else [2])  # the hole is kept in one patch
    _check_step(res.shape, tmp_path)
    # a seam through the hole cannot be written: the face is kept, the shape stays valid
    seams = {idx: [_tube_polyline(R, math.pi / 2, -5.0, 5.0)]}
    res = write_seams(shape, seams, mode=mode, tolerance=TOL)
    assert res.valid and not res.faces[idx].ok and res.faces[idx].note
    assert res.shape.IsSame(shape) or len(_faces(res.shape)) == len(_faces(shape))


def test_two_seams_split_into_two_patches():
    shape, s1 = cylinder(1.0)
    _, s2 = cylinder(3.5)
    seams = {0: s1[0] + s2[0]}
    res = write_seams(shape, seams, mode="split", tolerance=TOL)
    out = _check_common(shape, seams, res)
    assert len(res.faces[0].output_faces) == 2
    assert all(len(_wire_uses(out[k])[0]) == 4 for k in res.faces[0].output_faces)
    res = write_seams(shape, seams, mode="seam", tolerance=TOL)
    assert res.valid and not res.faces[0].ok  # seam mode takes one seam per face


@pytest.mark.parametrize("mode", ["split", "seam"])
def test_bare_face_and_reversed_polyline(mode):
    shape, seams = cylinder(1.0)
    face = _faces(shape)[0]
    res = write_seams(face, {0: [seams[0][0][::-1]]}, mode=mode, tolerance=TOL)
    assert res.valid
    assert res.faces[0].ok and res.faces[0].deviation <= TOL
    assert abs(_area(res.shape) - _area(face)) <= 1e-6 * _area(face)


def test_connected_seams_that_do_not_meet():
    shape, seams = line_arc_line(0.8)
    _, other = line_arc_line(1.2)
    pipes = sorted(seams)
    seams[pipes[1]] = other[pipes[1]]
    for mode in ("split", "seam"):
        res = write_seams(shape, seams, mode=mode, tolerance=TOL)
        _check_common(shape, seams, res)


@pytest.mark.parametrize("mode", ["split", "seam"])
def test_planar_annulus(mode):
    """A non-periodic 2-loop face: seam used twice with one pcurve, or two patches."""
    ann = cq.Workplane().circle(2).circle(1).extrude(10).faces("<Z").val().wrapped
    x = np.linspace(1.0, 2.0, 20)
    poly = np.c_[x * math.cos(1.0), x * math.sin(1.0), 0 * x]
    res = write_seams(ann, {0: [poly]}, mode=mode, tolerance=TOL)
    assert res.valid and res.faces[0].ok, res.faces[0].note
    out = _faces(res.shape)
    assert len(res.faces[0].output_faces) == (2 if mode == "split" else 1)
    assert all(len(_wire_uses(out[k])[0]) == 4 for k in res.faces[0].output_faces)
    assert abs(_area(res.shape) - _area(ann)) <= 1e-6 * _area(ann)


def fused_bend():
    """A cylinder (native seam turned by 50 degrees) fused with a torus bend: the shared
    loop is split in two arcs at the two unrelated native seam vertices."""
    rb = 6.0
    cyl = cq.Workplane("XY").circle(R).extrude(10).rotate((0, 0, 0), (0, 0, 1), 50)
    bend = cq.Workplane("XY", origin=(0, 0, 10)).circle(R).revolve(90, (rb, 0, 0), (rb, 1, 0))
    shape = cyl.union(bend).val().wrapped
    seams = {}
    for i, f in enumerate(_faces(shape)):
        if _kind(f) == "Cylinder":
            z = np.linspace(0, 10, 40)
            seams[i] = [_noisy(np.c_[0 * z, R + 0 * z, z])]
        elif _kind(f) == "Torus":
            ph = np.linspace(0, math.pi / 2, 40)
            seams[i] = [_noisy(np.c_[rb - rb * np.cos(ph), R + 0 * ph, 10 + rb * np.sin(ph)])]
    return shape, seams


@pytest.mark.parametrize("mode", ["split", "seam"])
def test_fused_bend_loops_merged(mode, tmp_path):
    shape, seams = fused_bend()
    assert sorted(len(_wire_uses(_faces(shape)[i])[0]) for i in seams) == [5, 5]
    res = write_seams(shape, seams, mode=mode, tolerance=TOL)
    out = _check_common(shape, seams, res)
    for i in seams:  # the shared loop is split at the seam points only
        assert [len(_wire_uses(out[k])[0]) for k in res.faces[i].output_faces] == (
            [4, 4] if mode == "split" else [4]
        )
    _check_step(res.shape, tmp_path)


@pytest.mark.parametrize("mode", ["split", "seam"])
def test_seam_through_a_hole_in_portions(mode, tmp_path):
    """A seam crossing a radial hole comes as two portions: loop -> hole -> loop."""
    shape = cq.Workplane().cylinder(10, R).cut(cq.Workplane("XZ").circle(0.5).extrude(-5))
    shape = shape.val().wrapped
    (idx,) = _cylinder_faces(shape, R)
    th = math.pi / 2 + 0.1
    x = R * math.cos(th)
    zh = math.sqrt(0.25 - x * x)  # where the line theta = th meets the hole
    z1, z2 = np.linspace(-5, -zh, 30), np.linspace(zh, 5, 30)
    p1 = _noisy(np.c_[x + 0 * z1, R * math.sin(th) + 0 * z1, z1])
    p2 = _noisy(np.c_[x + 0 * z2, R * math.sin(th) + 0 * z2, z2])
    seams = {idx: [p2[::-1], p1]}  # any order and direction
    res = write_seams(shape, seams, mode=mode, tolerance=TOL)
    out = _check_common(shape, seams, res)
    wires = [_wire_uses(out[k])[1] for k in res.faces[idx].output_faces]
    assert wires == ([1, 1] if mode == "split" else [1])  # the hole joined the outer wire
    _check_step(res.shape, tmp_path)
