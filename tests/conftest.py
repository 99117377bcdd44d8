import numpy as np
import pytest

from pipeseam.analytic import make_pipe
from pipeseam.mesh_topology import validate_mesh


@pytest.fixture(scope="session")
def pipe_cache():
    """make_pipe with memoisation: pipes are deterministic given their arguments."""
    cache = {}

    def get(kind, n_around=48, grid="jitter", seed=1):
        key = (kind, n_around, grid, seed)
        if key not in cache:
            cache[key] = make_pipe(kind, n_around, grid=grid, seed=seed)
        return cache[key]

    return get


def axis_errors_deg(pipe, axis):
    """(n,) angle in degrees between an axis field and the pipe's true dx/ds (sign-free)."""
    c = np.abs((axis * pipe.axis_dir).sum(1))
    return np.degrees(np.arccos(np.clip(c, 0, 1)))


def topo_of(pipe):
    return validate_mesh(pipe.vertices, pipe.faces)[2]


#: The slowest tests (``pytest --durations``: the cylinder block's 822 faces meshed, 6
#: min; the pneumatic cylinder, 4 min; the racor's thread at the default size, 3 min;
#: each of the others 40-90 s), run first, slowest first: ``make test``'s ``-n 2 --dist
#: loadgroup --no-loadscope-reorder`` hands work out in collection order, so that the two
#: workers end together instead of one of them meshing the block alone at the end.
SLOW_FIRST = ("test_slivers_are_meshed_and_the_block_conforms", "fcl_pneumatic_cyl_ptr32_25",
              "default_size_all_quads_and_no_worse_than_gmsh_alone[fcl_racor_fitting]",
              "fcl_racor_fitting", "occt_ec_exhaust", "fcl_dn15_fig130", "trimesh_featuretype",
              "test_all_hexahedra_with_quality_and_count")


def pytest_collection_modifyitems(config, items):
    def rank(item) -> int:
        if "test_mesh" not in item.nodeid and "test_hex" not in item.nodeid:
            return len(SLOW_FIRST)  # the seams of these models are quick
        return next((k for k, s in enumerate(SLOW_FIRST) if s in item.nodeid), len(SLOW_FIRST))

    items.sort(key=rank)  # stable: the rest in their order
