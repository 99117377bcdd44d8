"""Independent groups solved in a process pool (``jobs``): the same result as one process."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("OCP")

from cad_fixtures import pipes  # noqa: E402
from pipeseam.occ import faces_of  # noqa: E402
from pipeseam.occ._pool import pool  # noqa: E402
from pipeseam.occ.pipeline import run_pipeline  # noqa: E402
from tests._brep_checks import is_valid  # noqa: E402


def _report(res) -> str:
    return json.dumps(res.report, sort_keys=True, default=str)


@pytest.mark.parametrize("name", ["pipe_rack", "elbows_in_planes"])
def test_two_jobs_give_the_same_report_and_shape(name):
    fx = pipes.pipe_rack(3) if name == "pipe_rack" else pipes.GROUP_FIXTURES[name]()
    one = run_pipeline(fx.shape, jobs=1)
    two = run_pipeline(fx.shape, jobs=2)
    assert _report(one) == _report(two)
    assert one.report["valid"] and is_valid(two.shape)
    assert len(faces_of(one.shape)) == len(faces_of(two.shape))
    seamed = [f for f in two.report["faces"] if f["seams"]]
    assert len(seamed) >= (9 if name == "pipe_rack" else 3)


def _square(ctx, x):
    return ctx + x * x


def _pid(ctx, _):
    import os

    return ctx, os.getpid()


def test_pool_runs_tasks_in_workers_and_inline():
    import os

    for jobs in (1, 2):
        with pool(jobs, 10, tasks=3) as workers:
            futs = [workers.submit(_square, k) for k in range(3)]
            assert [f.result() for f in futs] == [10, 11, 14]
    with pool(2, "context", tasks=2) as workers:  # forked workers see the context
        ctx, pid = workers.submit(_pid, 0).result()
        assert ctx == "context" and pid != os.getpid()
    with pool(1, "context", tasks=5) as workers:  # one job: this process
        assert workers.submit(_pid, 0).result()[1] == os.getpid()
