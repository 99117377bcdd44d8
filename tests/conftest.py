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
