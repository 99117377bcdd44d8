"""Batch runs: many files into one folder, here, in local processes, or on a Dask cluster."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("OCP")

from cad_fixtures import pipes  # noqa: E402
from pipeseam.batch import plan, run_batch  # noqa: E402
from pipeseam.errors import OptionError, PathError  # noqa: E402
from pipeseam.occ import read_shape, write_shape  # noqa: E402
from pipeseam.occ.roundtrip import check_file  # noqa: E402

#: cheap fixtures, each written several times under other names: 20 files
MODELS = ["hollow_pipe", "reducer_run", "sphere_zone", "fused_bend"]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> list[Path]:
    folder = tmp_path_factory.mktemp("batch in")
    shapes = {m: getattr(pipes, m)().shape for m in MODELS}
    return [write_shape(shapes[MODELS[k % len(MODELS)]], folder / f"m{k:02d} {MODELS[k % 4]}.step")
            for k in range(20)]


def _clean(report: dict) -> dict:
    """A report without what depends on where and when it ran (paths, seconds)."""
    out = json.loads(json.dumps(report))
    out["input"], out["output"] = Path(out["input"]).name, Path(out["output"]).name
    out["roundtrip"].pop("seconds", None)
    out["roundtrip"]["path"] = Path(out["roundtrip"]["path"]).name
    return out


def _reports(folder: Path) -> dict[str, dict]:
    return {p.name: _clean(json.loads(p.read_text())) for p in sorted(folder.glob("m*.json"))}


@pytest.fixture(scope="module")
def local(inputs, tmp_path_factory):
    out = tmp_path_factory.mktemp("batch local")
    return out, run_batch("seam", inputs, out, jobs=2)


def test_local_batch_writes_every_file_and_a_summary(inputs, local):
    out, summary = local
    assert summary["ok"] and not summary["failed"] and len(summary["files"]) == 20
    assert [r["input"] for r in summary["files"]] == [str(p) for p in inputs]
    assert json.loads((out / "summary.json").read_text())["files"] == summary["files"]
    for src, row in zip(inputs, summary["files"], strict=True):
        assert Path(row["output"]) == out / src.name and Path(row["report"]).exists()
        assert row["seamed"] == row["pipe_faces"] > 0
        rt = check_file(row["output"], read_shape(row["output"]))  # re-reads valid
        assert rt.valid
    names = sorted(p.name for p in out.iterdir())
    assert len(names) == 41 and "summary.json" in names  # 20 models, 20 reports, summary


def test_one_process_gives_the_same_reports(inputs, local, tmp_path):
    run_batch("seam", inputs[:4], tmp_path, jobs=1)
    ref = _reports(local[0])
    assert _reports(tmp_path) == {k: ref[k] for k in _reports(tmp_path)}


def test_dask_local_cluster_gives_the_same_reports(inputs, local, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        summary = run_batch("seam", inputs, tmp_path, scheduler=client)
    assert summary["ok"] and summary["where"].startswith("dask")
    assert _reports(tmp_path) == _reports(local[0])


def test_a_bad_file_is_recorded_and_the_others_go_on(inputs, tmp_path):
    bad = tmp_path / "broken.step"
    bad.write_text("ISO-10303-21;\nnot a step file\n")
    out = tmp_path / "out"
    summary = run_batch("seam", [inputs[0], bad], out)
    assert not summary["ok"] and summary["failed"] == [str(bad)]
    good, broken = summary["files"]
    assert good["ok"] and broken["error"] and "broken.step" in broken["error"]
    assert not (out / "broken.step").exists()


def test_batch_refuses_clashing_names_and_bad_options(inputs, tmp_path):
    with pytest.raises(PathError, match="would both write"):
        plan("seam", [inputs[0], inputs[0]], tmp_path)
    with pytest.raises(PathError, match="overwrite the input"):
        plan("seam", [inputs[0]], inputs[0].parent)
    with pytest.raises(OptionError):
        run_batch("seam", [inputs[0]], tmp_path, jobs=0)
    with pytest.raises(OptionError):
        run_batch("seam", [inputs[0]], tmp_path, options={"tolerance": -1.0})


def test_cli_batch(inputs, tmp_path):
    import subprocess
    import sys

    bad = tmp_path / "broken.step"
    bad.write_text("not a step file\n")
    out = tmp_path / "out dir"
    cmd = [sys.executable, "-m", "pipeseam.cli", "seam", str(inputs[0]), str(inputs[1]),
           "-o", f"{out}/", "--jobs", "1", "-q"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [inputs[0].name, inputs[1].name, f"{inputs[0].stem}.json", f"{inputs[1].stem}.json",
         "summary.json"])
    done = subprocess.run(cmd[:5] + [str(bad)] + cmd[5:], capture_output=True, text=True)
    assert done.returncode == 1 and "broken.step: FAILED" in done.stderr
    assert "Traceback" not in done.stderr
    done = subprocess.run(cmd + ["--report", str(tmp_path / "r.json")], capture_output=True,
                          text=True)
    assert done.returncode == 2 and "--report names one file" in done.stderr
