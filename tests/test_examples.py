"""Every example in examples/ runs (in a subprocess, with a timeout).

The FreeCAD FEM example needs ``freecadcmd``: where FreeCAD is not installed it is
skipped, by the same rule as ``tests/test_freecad.py`` (a failure instead when the
environment variable ``CI`` is set, since CI installs FreeCAD).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("OCP")
pytest.importorskip("cadquery")

from tests.test_freecad import _require as _require_freecad  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
# examples that run inside FreeCAD: the FreeCAD binary each one starts
NEEDS_FREECAD = {"freecad_fem_example": "freecadcmd"}


def _run(script: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True,
                          timeout=300, env=env, cwd=cwd)


@pytest.mark.parametrize("script", [s for s in EXAMPLES if s.name != "demo.py"],
                         ids=lambda s: s.stem)
def test_example_runs(script, tmp_path):
    if script.stem in NEEDS_FREECAD:
        _require_freecad(NEEDS_FREECAD[script.stem])
    res = _run(script, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "valid" in res.stdout


def test_demo_writes_step_and_report(tmp_path):
    res = _run(ROOT / "examples" / "demo.py", "--out", "out", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    out = tmp_path / "out"
    for name in ("demo_input.step", "demo_seamed.step", "demo_report.json"):
        assert (out / name).stat().st_size > 0
    report = json.loads((out / "demo_report.json").read_text())
    assert report["valid"] and sum(f["role"] == "pipe" for f in report["faces"]) == 15
    assert "pipe faces" in res.stdout and "seams written" in res.stdout
