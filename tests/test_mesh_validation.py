"""Every rejection of validate_mesh / solve_seam, with the message checked."""

import numpy as np
import pytest

import pipeseam
from pipeseam import MeshError, validate_mesh
from pipeseam.analytic import make_pipe


@pytest.fixture(scope="module")
def tube():
    p = make_pipe("cylinder", 16, grid="regular")
    return p.vertices.copy(), p.faces.copy()


def test_valid_annulus_passes_and_any_int_dtype(tube):
    V, F = tube
    for dt in (np.int16, np.int32, np.uint32, np.int64):
        V2, F2, topo = validate_mesh(V, F.astype(dt))
        assert F2.dtype == np.int64 and len(topo.loops) == 2


def test_error_is_a_value_error():
    assert issubclass(MeshError, ValueError)


@pytest.mark.parametrize(
    "vshape,fshape,msg",
    [((10, 2), (4, 3), r"vertices must have shape \(n, 3\)"), ((10, 3), (4, 4), r"faces must have shape \(m, 3\)")],
)
def test_wrong_shapes(vshape, fshape, msg):
    with pytest.raises(MeshError, match=msg):
        validate_mesh(np.zeros(vshape), np.zeros(fshape, int))


def test_wrong_dtypes(tube):
    V, F = tube
    with pytest.raises(MeshError, match="integer dtype"):
        validate_mesh(V, F.astype(float))
    with pytest.raises(MeshError, match="real numbers"):
        validate_mesh(V.astype(str), F)
    with pytest.raises(MeshError, match="cannot be read as an array"):
        validate_mesh([[0, 0, 0], [1, 0]], F)


def test_index_out_of_range(tube):
    V, F = tube
    F = F.copy()
    F[7, 1] = len(V) + 3
    with pytest.raises(MeshError, match=r"out of range .*face 7"):
        validate_mesh(V, F)
    F[7, 1] = -1
    with pytest.raises(MeshError, match="out of range"):
        validate_mesh(V, F)


def test_nan_and_inf(tube):
    V, F = tube
    for bad in (np.nan, np.inf):
        W = V.copy()
        W[5, 2] = bad
        with pytest.raises(MeshError, match=r"NaN or infinite.*vertex 5"):
            validate_mesh(W, F)


def test_degenerate_triangles(tube):
    V, F = tube
    W = V.copy()
    a, b, c = F[3]
    W[c] = 0.5 * (W[a] + W[b])  # collinear corners
    with pytest.raises(MeshError, match="zero-area"):
        validate_mesh(W, F)
    G = F.copy()
    G[3, 2] = G[3, 0]
    with pytest.raises(MeshError, match="repeat a vertex.*face 3"):
        validate_mesh(V, G)


def test_unused_vertex(tube):
    V, F = tube
    with pytest.raises(MeshError, match="not used by any triangle.*vertex 0"):
        validate_mesh(np.vstack([[9.0, 9, 9], V]), F + 1)


def test_non_manifold_edge(tube):
    V, F = tube
    a, b = F[0, 0], F[0, 1]
    W = np.vstack([V, [[5.0, 5, 5]], [[6.0, 5, 5]]])
    n = len(V)
    G = np.vstack([F, [[b, a, n]], [[a, b, n + 1]]])
    with pytest.raises(MeshError, match="non-manifold edges"):
        validate_mesh(W, G)


def test_inconsistent_orientation(tube):
    V, F = tube
    G = F.copy()
    G[10] = G[10, ::-1]
    with pytest.raises(MeshError, match="not consistently oriented"):
        validate_mesh(V, G)


def test_non_manifold_vertex(tube):
    V, F = tube
    # a second triangle fan glued to the tube at one boundary vertex only
    v = int(pipeseam.MeshTopology(V, F).loops[0][0])
    n = len(V)
    W = np.vstack([V, V[v] + [[0.3, 0.3, -0.5], [0.6, 0.1, -0.4]]])
    G = np.vstack([F, [[v, n, n + 1]]])
    with pytest.raises(MeshError, match=rf"non-manifold vertices.*vertex {v}"):
        validate_mesh(W, G)


def test_two_components(tube):
    V, F = tube
    W = np.vstack([V, V + [10.0, 0, 0]])
    G = np.vstack([F, F + len(V)])
    with pytest.raises(MeshError, match="2 connected components"):
        validate_mesh(W, G)


def test_loop_counts():
    # a disc (1 loop): a fan
    t = np.linspace(0, 2 * np.pi, 9)[:-1]
    V = np.c_[np.cos(t), np.sin(t), np.zeros(8)]
    V = np.vstack([[0, 0, 0], V])
    F = np.array([[0, 1 + k, 1 + (k + 1) % 8] for k in range(8)])
    with pytest.raises(MeshError, match="found 1 boundary loops"):
        validate_mesh(V, F)
    # a closed surface (0 loops): octahedron
    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    with pytest.raises(MeshError, match="found 0 boundary loops"):
        validate_mesh(V, F)


def test_three_loops(tube):
    V, F = tube
    # punch a hole: remove two adjacent interior triangles
    topo = pipeseam.MeshTopology(V, F)
    # two triangles sharing an edge, far from the boundary (no corner on it or next to it)
    near = topo.boundary_vertex_mask | (topo.adjacency @ topo.boundary_vertex_mask > 0)
    far = ~near[F].any(1)
    ef = topo.edge_faces
    both = np.flatnonzero((ef[:, 1] >= 0) & far[ef[:, 0]] & far[np.maximum(ef[:, 1], 0)])
    f0, f1 = ef[both[len(both) // 2]]
    G = np.delete(F, [f0, f1], axis=0)
    with pytest.raises(MeshError, match="found 3 boundary loops"):
        validate_mesh(V, G)
    with pytest.raises(MeshError, match="found 3 boundary loops"):
        pipeseam.solve_seam(V, G, holes=False)


def test_solve_seam_rejects_bad_start_and_method(tube):
    V, F = tube
    topo = pipeseam.MeshTopology(V, F)
    inner = int(np.flatnonzero(~topo.boundary_vertex_mask)[0])
    with pytest.raises(MeshError, match=f"start vertex {inner} is not on a boundary loop"):
        pipeseam.solve_seam(V, F, start=inner)
    with pytest.raises(ValueError, match="method must be one of"):
        pipeseam.solve_seam(V, F, method="magic")
    with pytest.raises(ValueError, match="init must be one of"):
        pipeseam.solve_seam(V, F, init="magic")


def test_handle_is_rejected():
    """A torus with two holes has two loops but is not an annulus."""
    na, nb = 12, 16
    i, j = np.meshgrid(np.arange(na), np.arange(nb), indexing="ij")
    u, v = 2 * np.pi * i / na, 2 * np.pi * j / nb
    V = np.stack([(3 + np.cos(v)) * np.cos(u), (3 + np.cos(v)) * np.sin(u), np.sin(v)], -1).reshape(-1, 3)
    idx = lambda a, b: (a % na) * nb + (b % nb)  # noqa: E731
    F = []
    for a in range(na):
        for b in range(nb):
            F += [[idx(a, b), idx(a + 1, b), idx(a + 1, b + 1)], [idx(a, b), idx(a + 1, b + 1), idx(a, b + 1)]]
    F = np.delete(np.array(F), [0, 2 * (na // 2) * nb + nb], axis=0)  # two holes far apart
    with pytest.raises(MeshError, match=r"1 handle"):
        validate_mesh(V, F)
