"""Running FreeCAD (``freecadcmd``, or the GUI offscreen or under Xvfb) from plain Python.

Used by the tests, the FEM example and the screenshot script; needs neither FreeCAD nor
pipeseam to import.  Each run gets a private ``HOME`` in which ``Mod/PipeSeams`` links to
this addon, the Start page (Qt WebEngine, which refuses to run as root) is replaced by
the Part workbench, and ``PIPESEAM_SITE`` names the site-packages of the Python running
this module, so FreeCAD's interpreter finds pipeseam and OCP there.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

__all__ = ["ADDON_DIR", "freecad_binaries", "prepare_home", "run_freecad"]

ADDON_DIR = Path(__file__).resolve().parents[1]

_USER_CFG = """<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<FCParameters>
  <FCParamGroup Name="Root">
    <FCParamGroup Name="BaseApp">
      <FCParamGroup Name="Preferences">
        <FCParamGroup Name="General">
          <FCText Name="AutoloadModule">PartWorkbench</FCText>
        </FCParamGroup>
      </FCParamGroup>
    </FCParamGroup>
  </FCParamGroup>
</FCParameters>
"""


def freecad_binaries() -> dict[str, str | None]:
    """Paths of ``freecadcmd``, ``freecad`` and ``xvfb-run`` (None when missing)."""
    return {name: shutil.which(name) for name in ("freecadcmd", "freecad", "xvfb-run")}


def prepare_home(home: str | os.PathLike) -> Path:
    """A FreeCAD home with the addon installed (a symlink) and no Start page."""
    home = Path(home)
    mod = home / ".local" / "share" / "FreeCAD" / "Mod"
    mod.mkdir(parents=True, exist_ok=True)
    link = mod / "PipeSeams"
    if not link.exists():
        link.symlink_to(ADDON_DIR, target_is_directory=True)
    cfg = home / ".config" / "FreeCAD"
    cfg.mkdir(parents=True, exist_ok=True)
    if not (cfg / "user.cfg").exists():
        (cfg / "user.cfg").write_text(_USER_CFG)
    return home


def _site_dirs() -> list[str]:
    paths = sysconfig.get_paths()
    out = [paths["purelib"], paths["platlib"]]
    return list(dict.fromkeys(p for p in out if p and os.path.isdir(p)))


def run_freecad(script: str | os.PathLike, home: str | os.PathLike, *, gui: bool = False,
                xvfb: bool = False, env: dict | None = None, timeout: float = 120.0,
                screen: str = "1400x900x24") -> subprocess.CompletedProcess:
    """Run ``script`` in FreeCAD and wait.

    Parameters
    ----------
    script : path
        A Python file; FreeCAD imports it as a module (``__name__`` is the file's stem).
    home : path
        Directory prepared with :func:`prepare_home` (done here if needed).
    gui : bool
        Run the GUI (``freecad``) instead of ``freecadcmd``; offscreen
        (``QT_QPA_PLATFORM=offscreen``) unless ``xvfb``.  The script must end the
        process itself (``os._exit``) since the GUI keeps running.
    xvfb : bool
        Run the GUI on a virtual X screen (``xvfb-run``): what screenshots need.
    env : dict, optional
        Extra environment variables.
    timeout : float
        Seconds before the run is killed (``subprocess.TimeoutExpired``).

    Raises
    ------
    FileNotFoundError
        FreeCAD (or ``xvfb-run``) is not installed.
    """
    bins = freecad_binaries()
    exe = bins["freecad" if gui else "freecadcmd"]
    if exe is None:
        raise FileNotFoundError("FreeCAD is not installed (apt-get install freecad-python3)")
    home = prepare_home(home)
    full = dict(os.environ)
    full.update({"HOME": str(home), "PIPESEAM_SITE": os.pathsep.join(_site_dirs()),
                 "PIPESEAM_PYTHON": sys.executable, "PYTHONDONTWRITEBYTECODE": "1"})
    full.pop("PYTHONPATH", None)  # FreeCAD's own Python must not see the venv first
    if gui and not xvfb:
        full["QT_QPA_PLATFORM"] = "offscreen"
    elif gui:
        full.pop("QT_QPA_PLATFORM", None)
    full.update(env or {})
    cmd = [exe, str(script)]
    if gui and xvfb:
        if bins["xvfb-run"] is None:
            raise FileNotFoundError("xvfb-run is not installed (apt-get install xvfb)")
        cmd = [bins["xvfb-run"], "-a", "-s", f"-screen 0 {screen}"] + cmd
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=full,
                          cwd=str(home), stdin=subprocess.DEVNULL)
