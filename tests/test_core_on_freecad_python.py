"""The core runs on FreeCAD's interpreter (Debian's python3 with numpy 1.24 / scipy 1.10)."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SYSTEM_PY = "/usr/bin/python3"

CODE = """
import numpy, scipy, warnings
warnings.simplefilter("ignore")
import pipeseam
from pipeseam.analytic import make_pipe
print("versions", numpy.__version__, scipy.__version__)
for kind in ("torus", "sphere_zone"):
    p = make_pipe(kind, 32)
    for method in ("continuous", "edge", "edge-paper", "dijkstra"):
        s = pipeseam.solve_seam(p.vertices, p.faces, method=method)
        assert s.method == method, (kind, method, s.warnings)
    assert p.theta_spread(pipeseam.solve_seam(p.vertices, p.faces).polylines[0]) < 2.0
print("ok")
"""


def _has_stack() -> bool:
    if not shutil.which(SYSTEM_PY):
        return False
    r = subprocess.run([SYSTEM_PY, "-c", "import numpy, scipy"], capture_output=True)
    return r.returncode == 0


@pytest.mark.skipif(not _has_stack() and not os.environ.get("CI"),
                    reason="no system python3 with numpy and scipy (FreeCAD's interpreter) here")
def test_core_runs_on_system_python():
    env = {"PATH": os.environ.get("PATH", ""), "PYTHONPATH": str(ROOT), "HOME": os.environ.get("HOME", "/tmp")}
    r = subprocess.run([SYSTEM_PY, "-c", CODE], capture_output=True, text=True, env=env, timeout=300, cwd="/")
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stdout + r.stderr
    major_minor = tuple(int(x) for x in r.stdout.split()[1].split(".")[:2])
    assert major_minor >= (1, 24)
