"""Every bad input through every front end, in one table (issue 13, item 2).

Front ends: the command line (``pipeseam seam``, ``pipeseam mesh``, run as subprocesses,
so the exit status and stderr are what a user sees), :func:`pipeseam.add_seams`,
:func:`pipeseam.mesh`, and the FreeCAD command (the *Pipe Seams* addon in
``freecadcmd``: skipped with the reason where FreeCAD is not installed, a failure when
``CI`` is set, as in ``tests/test_freecad.py``).

Expected: in Python, a :class:`pipeseam.errors.PipeseamError` (a ``ValueError``) whose
message names the option and the value; on the command line, exit status 2 and one line
``pipeseam: error: ...`` on stderr (no traceback); in FreeCAD, a ``PipeSeamsError`` and
the document unchanged.  Paths (output equal to the input, a read-only folder, a missing
or garbage input, spaces and non-ASCII characters, an interrupted run) apply to the
front ends that take paths: the command line and ``pipeseam.mesh(output=...)``.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import math
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytest.importorskip("OCP")
cq = pytest.importorskip("cadquery")

import pipeseam  # noqa: E402
from pipeseam.errors import OptionError, PathError, PipeseamError  # noqa: E402
from pipeseam.occ import write_shape  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.xdist_group("bad_input")

NAN, INF = float("nan"), float("inf")
#: The bad numbers of every numeric option: CLI text, Python value.
BAD_NUMBERS = {"-1": -1, "nan": NAN, "0": 0, "inf": INF}

#: Numeric options of each front end (the CLI's flags, the Python keyword arguments).
CLI_OPTIONS = {"seam": ["--tolerance", "--linear-deflection", "--angular-deflection"],
               "mesh": ["--size", "--min-around"]}
PY_OPTIONS = {"add_seams": ["tolerance", "linear_deflection", "angular_deflection", "jobs"],
              "mesh": ["size", "min_elements", "min_around", "tolerance", "linear_deflection",
                       "angular_deflection"]}


def _norm(text: str) -> str:
    return " ".join(text.lower().replace("_", " ").replace("-", " ").split())


def _names_value(message: str, option: str, value_text: str) -> None:
    """The message names the option and the bad value."""
    assert _norm(option) in _norm(message), message
    assert value_text.lower() in message.lower(), message


# --------------------------------------------------------------------------- helpers


def _cli(capfd, *args) -> subprocess.CompletedProcess:
    """``pipeseam ARGS`` in this process (``main``), stdout/stderr captured on the fds."""
    from pipeseam.cli import main

    capfd.readouterr()
    try:
        status = main([str(a) for a in args])
    except SystemExit as exc:  # argparse
        status = exc.code
    out, err = capfd.readouterr()
    return subprocess.CompletedProcess(args, status, out, err)


def _cli_process(*args, preexec=None, timeout: float = 120) -> subprocess.CompletedProcess:
    """``pipeseam ARGS`` as a separate process: what a user sees."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONIOENCODING="utf-8")
    return subprocess.run([sys.executable, "-m", "pipeseam.cli", *map(str, args)],
                          capture_output=True, text=True, encoding="utf-8", timeout=timeout,
                          env=env, cwd=ROOT, preexec_fn=preexec)


def _one_line_error(res: subprocess.CompletedProcess, status: int = 2) -> str:
    assert res.returncode == status, (res.returncode, res.stderr)
    assert "Traceback" not in res.stderr, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pipeseam: "), res.stderr
    return lines[0]


def _digest(path: Path) -> tuple[str, float]:
    return hashlib.sha256(path.read_bytes()).hexdigest(), path.stat().st_mtime_ns


def _no_temporaries(folder: Path) -> None:
    left = [p.name for p in folder.iterdir() if p.name.startswith(".")]
    assert not left, f"temporary files left behind: {left}"


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """Inputs: a small seamable model and the kinds of garbage users hand in."""
    d = tmp_path_factory.mktemp("bad_input")
    tube = cq.Workplane("XY").circle(1.0).circle(0.8).extrude(3.0)
    out = {"pipe": write_shape(tube, d / "pipe.step"), "folder": d}
    rnd = random.Random(13)
    (d / "garbage.step").write_bytes(bytes(rnd.randrange(256) for _ in range(4096)))
    (d / "text.step").write_text("this is not a STEP file\n")
    (d / "picture.step").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(200))
    (d / "empty.step").write_bytes(b"")
    (d / "notes.txt").write_text("hello\n")
    for name in ("garbage", "text", "picture", "empty"):
        out[name] = d / f"{name}.step"
    out["notes"] = d / "notes.txt"
    return out


@pytest.fixture(scope="module")
def tube():
    return cq.Workplane("XY").circle(1.0).circle(0.8).extrude(3.0)


# --------------------------------------------------------------------------- options

CLI_ROWS = [(cmd, opt, text) for cmd, opts in CLI_OPTIONS.items() for opt in opts
            for text in BAD_NUMBERS] + [("seam", "--angular-deflection", "4"),
                                        ("seam", "--tolerance", "abc")]


@pytest.mark.parametrize("command,option,text", CLI_ROWS,
                         ids=[f"{c}{o}={t}" for c, o, t in CLI_ROWS])
def test_cli_numeric_option(command, option, text, files, tmp_path, capfd):
    out = tmp_path / ("o.step" if command == "seam" else "o.msh")
    line = _one_line_error(_cli(capfd, command, files["pipe"], "-o", out, option, text, "-q"))
    _names_value(line, option, text)
    assert not out.exists()
    _no_temporaries(tmp_path)


PY_ROWS = [(front, opt, text) for front, opts in PY_OPTIONS.items() for opt in opts
           for text in BAD_NUMBERS]


def _call(front: str, shape, **kw):
    if front == "add_seams":
        return pipeseam.add_seams(shape, **kw)
    return pipeseam.mesh(shape, **kw)


@pytest.mark.parametrize("front,option,text", PY_ROWS,
                         ids=[f"{f}-{o}={t}" for f, o, t in PY_ROWS])
def test_python_numeric_option(front, option, text, tube):
    value = BAD_NUMBERS[text]
    t0 = time.perf_counter()
    with pytest.raises(PipeseamError) as err:
        _call(front, tube, **{option: value})
    assert isinstance(err.value, ValueError)
    if option != "min_around":  # pipeseam.meshing.check_min_around: a PipeseamError
        assert isinstance(err.value, OptionError), type(err.value)
    _names_value(str(err.value), option, text)
    assert time.perf_counter() - t0 < 5, "rejected before the work"


PY_EXTRA = [("add_seams", {"tolerance": "0.1"}, "must be a number"),
            ("add_seams", {"linear_deflection": True}, "must be a number"),
            ("add_seams", {"angular_deflection": 4.0}, "at most pi"),
            ("add_seams", {"faces": [-1]}, "at least 0"),
            ("add_seams", {"faces": [99]}, "out of range"),
            ("add_seams", {"faces": "0"}, "list of face indices"),
            ("mesh", {"size": "1"}, "must be a number"),
            ("mesh", {"min_elements": 2.5}, "must be an integer")]


@pytest.mark.parametrize("front,kw,words", PY_EXTRA,
                         ids=[f"{f}-{next(iter(k))}={next(iter(k.values()))!r}"
                              for f, k, _ in PY_EXTRA])
def test_python_option_types(front, kw, words, tube):
    with pytest.raises(OptionError, match=words):
        _call(front, tube, **kw)


REAL_ROWS = {
    "seam --tolerance nan": ["seam", "{pipe}", "-o", "{tmp}/o.step", "--tolerance", "nan"],
    "mesh --size -1": ["mesh", "{pipe}", "-o", "{tmp}/o.msh", "--size", "-1"],
    "seam garbage.step": ["seam", "{garbage}", "-o", "{tmp}/o.step"],
    "mesh -o INPUT --report INPUT": ["mesh", "{pipe}", "-o", "{tmp}/o.msh", "--report", "{pipe}"],
}


@pytest.mark.parametrize("case", list(REAL_ROWS))
def test_cli_process_one_line(case, files, tmp_path):
    """A few rows as real processes: exit 2, one line on stderr, nothing on stdout."""
    args = [a.format(pipe=files["pipe"], garbage=files["garbage"], tmp=tmp_path)
            for a in REAL_ROWS[case]]
    res = _cli_process(*args)
    _one_line_error(res)
    assert res.stdout == "" and list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- FreeCAD

FREECAD_SCRIPT = """
import math
import FreeCAD, Part
from PipeSeams import feature, samples, pipeseams_core as core
doc = FreeCAD.newDocument("Bad")
src = doc.addObject("Part::Feature", "PipeRun")
src.Shape = samples.pipe_run()
wire = doc.addObject("Part::Feature", "Wire")
wire.Shape = Part.Wire(Part.makeCircle(2.0))
doc.recompute()

def attempt(key, call):
    names = sorted(o.Name for o in doc.Objects)
    try:
        made = call()
        err = None
    except core.PipeSeamsError as exc:
        made, err = None, str(exc)
    except Exception as exc:
        made, err = None, "UNEXPECTED " + type(exc).__name__ + ": " + str(exc)
    OUT[key] = dict(error=err, unchanged=names == sorted(o.Name for o in doc.Objects),
                    src_visible=bool(src.Visibility), made=made is not None)
    return made

for text, value in (("-1", -1.0), ("nan", math.nan), ("inf", math.inf)):
    attempt("tolerance=" + text, lambda: feature.make_seams_feature(
        doc, src, options=core.SeamOptions(tolerance=value)))
    attempt("seam_part_shape tolerance=" + text, lambda: core.seam_part_shape(
        src.Shape, core.SeamOptions(tolerance=value)) and None)
attempt("no faces", lambda: feature.make_seams_feature(doc, wire))
attempt("null shape", lambda: core.seam_part_shape(Part.Shape()))
made = attempt("tolerance=0", lambda: feature.make_seams_feature(
    doc, src, options=core.SeamOptions(tolerance=0.0)))
if made is not None:  # the property set by hand: the recompute reports, the shape stays
    made.Tolerance = -1.0
    doc.recompute()
    OUT["property Tolerance=-1"] = dict(error=feature.run_status(made),
                                        faces=len(made.Shape.Faces),
                                        src_faces=len(src.Shape.Faces))
"""


@pytest.fixture(scope="module")
def freecad_results(tmp_path_factory):
    """One ``freecadcmd`` run with every FreeCAD row (FreeCAD starts once)."""
    from tests.test_freecad import _run

    tmp = tmp_path_factory.mktemp("freecad_bad")
    out, proc = _run(FREECAD_SCRIPT, tmp, timeout=180)
    assert "Traceback" not in proc.stdout + proc.stderr
    return out


FREECAD_ROWS = [f"{how}tolerance={t}" for how in ("", "seam_part_shape ")
                for t in ("-1", "nan", "inf")]


@pytest.mark.parametrize("key", FREECAD_ROWS)
def test_freecad_tolerance(key, freecad_results):
    r = freecad_results[key]
    assert r["error"] and not r["error"].startswith("UNEXPECTED"), r
    _names_value(r["error"], "tessellation tolerance", key.rsplit("=", 1)[1])
    assert r["unchanged"] and r["src_visible"] and not r["made"]


def test_freecad_zero_is_automatic_and_property_checked(freecad_results):
    r = freecad_results["tolerance=0"]
    assert r["error"] is None and r["made"], r  # 0: automatic (the task panel's default)
    p = freecad_results["property Tolerance=-1"]
    assert p["error"] and "tessellation tolerance must be positive" in p["error"], p
    assert p["faces"] == p["src_faces"]  # the feature shows the source unchanged


@pytest.mark.parametrize("key,words", [("no faces", "no faces"), ("null shape", "no faces")])
def test_freecad_garbage_shape(key, words, freecad_results):
    r = freecad_results[key]
    assert r["error"] and words in r["error"] and r["unchanged"], r


# --------------------------------------------------------------------------- paths

BAD_INPUTS = [("missing", "no such file"), ("garbage", "not a readable STEP file"),
              ("text", "not a readable STEP file"), ("picture", "not a readable STEP file"),
              ("empty", "empty"), ("notes", "unknown file type")]


@pytest.mark.parametrize("command", ["seam", "mesh"])
@pytest.mark.parametrize("kind,words", BAD_INPUTS, ids=[k for k, _ in BAD_INPUTS])
def test_cli_bad_input_file(command, kind, words, files, tmp_path, capfd):
    src = files.get(kind, files["folder"] / "missing.step")
    before = _digest(src) if src.exists() else None
    out = tmp_path / ("o.step" if command == "seam" else "o.msh")
    res = _cli(capfd, command, src, "-o", out, "--report", tmp_path / "r.json", "-q")
    line = _one_line_error(res)
    assert words in line and src.name in line, line
    assert not out.exists() and not (tmp_path / "r.json").exists()
    assert before is None or _digest(src) == before
    _no_temporaries(tmp_path)


def _same_as_input_cases(files, tmp_path):
    pipe = files["pipe"]
    link = tmp_path / "hardlink.step"
    os.link(pipe, link)
    return {
        "seam -o INPUT": ("seam", [pipe, "-o", pipe]),
        "seam -o HARDLINK": ("seam", [pipe, "-o", link]),
        "seam --report INPUT": ("seam", [pipe, "-o", tmp_path / "o.step", "--report", pipe]),
        "seam --report OUTPUT": ("seam", [pipe, "-o", tmp_path / "o.step", "--report",
                                          tmp_path / "o.step"]),
        "mesh --report INPUT": ("mesh", [pipe, "-o", tmp_path / "o.msh", "--report", pipe]),
        "mesh --png INPUT": ("mesh", [pipe, "-o", tmp_path / "o.msh", "--png", pipe]),
    }


SAME_ROWS = ["seam -o INPUT", "seam -o HARDLINK", "seam --report INPUT",
             "seam --report OUTPUT", "mesh --report INPUT", "mesh --png INPUT"]


@pytest.mark.parametrize("case", SAME_ROWS)
def test_cli_output_equal_to_input_refused(case, files, tmp_path, capfd):
    command, args = _same_as_input_cases(files, tmp_path)[case]
    before = _digest(files["pipe"])
    line = _one_line_error(_cli(capfd, command, *args, "-q"))
    assert ("would overwrite the input" in line or "are the same file" in line), line
    assert _digest(files["pipe"]) == before, "the input is untouched"
    assert not (tmp_path / "o.step").exists() and not (tmp_path / "o.msh").exists()


@pytest.mark.parametrize("args,words", [
    (["seam", "{pipe}", "-o", "{tmp}/nowhere/o.step"], "does not exist"),
    (["seam", "{pipe}", "-o", "{tmp}/o.step", "--report", "{tmp}/nowhere/r.json"],
     "does not exist"),
    # an output that is a folder makes a batch (pipeseam.batch): into the input's own
    # folder it would overwrite the input
    (["seam", "{pipe}", "-o", "{pipe_dir}"], "would overwrite the input"),
    (["seam", "{pipe}", "-o", "{pipe_dir}/"], "would overwrite the input"),
    (["seam", "{pipe}", "-o", "{tmp}/o.step/", "--report", "{tmp}/r.json"],
     "--report names one file"),
    (["mesh", "{pipe}", "-o", "{tmp}/o.msh", "--png", "{tmp}/nowhere/p.png"], "does not exist"),
], ids=["seam-output-folder-missing", "seam-report-folder-missing", "seam-batch-into-input-folder",
        "seam-batch-into-input-folder-slash", "seam-batch-with-one-report",
        "mesh-png-folder-missing"])
def test_cli_output_folder_problems(args, words, files, tmp_path, capfd):
    (tmp_path / "folder.step").mkdir()
    args = [a.format(pipe=files["pipe"], tmp=tmp_path, pipe_dir=files["pipe"].parent)
            for a in args]
    line = _one_line_error(_cli(capfd, *args, "-q"))
    assert words in line, line
    assert not (tmp_path / "o.step").exists() and not (tmp_path / "o.msh").exists()


# read-only folders: root writes anywhere unless it drops CAP_DAC_OVERRIDE (and friends)
_CAP_DAC_OVERRIDE, _CAP_DAC_READ_SEARCH, _CAP_FOWNER, _PR_CAPBSET_DROP = 1, 2, 3, 24


def _unprivileged() -> None:  # preexec_fn: the child (and what it execs) cannot bypass modes
    if os.geteuid() == 0:
        libc = ctypes.CDLL(None, use_errno=True)
        for cap in (_CAP_DAC_OVERRIDE, _CAP_DAC_READ_SEARCH, _CAP_FOWNER):
            if libc.prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
                raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


@pytest.fixture
def readonly(tmp_path) -> Path:
    ro = tmp_path / "read only"
    ro.mkdir()
    ro.chmod(0o555)
    probe = subprocess.run([sys.executable, "-c", f"open({str(ro / 'probe')!r}, 'w')"],
                           preexec_fn=_unprivileged, capture_output=True)
    if probe.returncode == 0:
        (ro / "probe").unlink()
        ro.chmod(0o755)
        pytest.skip("cannot make a read-only folder for this user (root whose "
                    "CAP_DAC_OVERRIDE cannot be dropped)")
    yield ro
    ro.chmod(0o755)


READONLY_ROWS = {
    "seam -o RO/o.step": ["seam", "{pipe}", "-o", "{ro}/o.step"],
    "seam --report RO/r.json": ["seam", "{pipe}", "-o", "{tmp}/o.step", "--report", "{ro}/r.json"],
    "mesh -o RO/o.msh": ["mesh", "{pipe}", "-o", "{ro}/o.msh"],
    "mesh --png RO/p.png": ["mesh", "{pipe}", "-o", "{tmp}/o.msh", "--png", "{ro}/p.png"],
}


@pytest.mark.parametrize("case", list(READONLY_ROWS))
def test_cli_readonly_folder(case, files, readonly, tmp_path):
    args = [a.format(pipe=files["pipe"], ro=readonly, tmp=tmp_path) for a in READONLY_ROWS[case]]
    t0 = time.perf_counter()
    line = _one_line_error(_cli_process(*args, "-q", preexec=_unprivileged))
    assert "is not writable" in line and str(readonly) in line, line
    assert list(readonly.iterdir()) == []
    assert not (tmp_path / "o.step").exists() and not (tmp_path / "o.msh").exists()
    assert time.perf_counter() - t0 < 30  # refused before the work (the run is ~3 s)


def test_python_mesh_readonly_folder(readonly):
    code = textwrap.dedent(f"""
        import json, cadquery as cq, pipeseam
        tube = cq.Workplane("XY").circle(1.0).circle(0.8).extrude(3.0)
        try:
            pipeseam.mesh(tube, output={str(readonly / "tube.msh")!r})
            print(json.dumps(None))
        except Exception as exc:
            print(json.dumps([type(exc).__name__, isinstance(exc, ValueError), str(exc)]))
    """)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, preexec_fn=_unprivileged, cwd=ROOT,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)))
    kind, is_value_error, msg = json.loads(res.stdout.strip().splitlines()[-1])
    assert kind == PathError.__name__ and is_value_error and "is not writable" in msg, msg
    assert list(readonly.iterdir()) == []


# --------------------------------------------------------------------------- names that work

ODD = "dir with spaces ä ü 管"


def test_cli_spaces_and_non_ascii(files, tmp_path, capfd):
    d = tmp_path / ODD
    d.mkdir()
    src = d / "pipe ñ.step"
    src.write_bytes(files["pipe"].read_bytes())
    before = _digest(src)
    res = _cli(capfd, "seam", src, "-o", d / "out ø.step", "--report", d / "report é.json", "-q")
    assert res.returncode == 0, res.stderr
    rep = json.loads((d / "report é.json").read_text(encoding="utf-8"))
    assert rep["input"] == str(src) and rep["valid"] and rep["roundtrip"]["ok"]
    res = _cli(capfd, "mesh", src, "-o", d / "mesh ø.msh", "--report", d / "mesh é.json",
               "--png", d / "picture ß.png", "-q")
    assert res.returncode == 0, res.stderr
    rep = json.loads((d / "mesh é.json").read_text(encoding="utf-8"))
    assert rep["output"] == str(d / "mesh ø.msh") and rep["png"] == str(d / "picture ß.png")
    assert (d / "mesh ø.msh").read_bytes().startswith(b"$MeshFormat")
    assert (d / "picture ß.png").read_bytes().startswith(b"\x89PNG")
    assert _digest(src) == before
    _no_temporaries(d)


def test_python_mesh_spaces_and_non_ascii(tube, tmp_path):
    out = tmp_path / ODD / "tube ø.vtk"  # the folder is created
    res = pipeseam.mesh(tube, output=out)
    assert res.output == out and res.report["output"] == str(out)
    assert out.read_bytes().startswith(b"# vtk")
    _no_temporaries(out.parent)


# --------------------------------------------------------------------------- interrupts


def _opened_occt(pid: int) -> bool:
    try:
        return "libTKernel" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


@pytest.mark.parametrize("command", ["seam", "mesh"])
def test_cli_ctrl_c_leaves_no_output(command, tmp_path):
    """SIGINT in the middle of the run: exit 130, one line, no output, input intact."""
    from tests._brep_checks import fixture

    src = write_shape(fixture("demo_assembly").shape, tmp_path / "demo.step")
    before = _digest(src)
    suffix = ".step" if command == "seam" else ".msh"
    out, rep = tmp_path / f"out{suffix}", tmp_path / "r.json"
    out.write_text("an earlier output\n")  # kept as it was
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "pipeseam.cli", command, str(src), "-o",
                             str(out), "--report", str(rep), "-q"], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.perf_counter()
    while not _opened_occt(proc.pid) and proc.poll() is None and time.perf_counter() - t0 < 60:
        time.sleep(0.05)
    time.sleep(1.0)  # inside the run (it takes several seconds)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    res = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)
    assert "interrupted" in _one_line_error(res, status=130)
    assert out.read_text() == "an earlier output\n" and not rep.exists()
    assert _digest(src) == before
    _no_temporaries(tmp_path)


def test_interrupt_while_writing_the_seamed_model(files, tmp_path, monkeypatch):
    """KeyboardInterrupt after half the file is written (the CLI's code path)."""
    from pipeseam.cli import seam_file
    from pipeseam.occ import roundtrip

    real = roundtrip.write_shape

    def half_then_interrupt(shape, path, **kw):
        real(shape, path, **kw)
        data = Path(path).read_bytes()
        Path(path).write_bytes(data[: len(data) // 2])
        raise KeyboardInterrupt

    monkeypatch.setattr(roundtrip, "write_shape", half_then_interrupt)
    out = tmp_path / "o.step"
    out.write_text("an earlier output\n")
    before = _digest(files["pipe"])
    with pytest.raises(KeyboardInterrupt):
        seam_file(files["pipe"], out, tmp_path / "r.json")
    assert out.read_text() == "an earlier output\n" and not (tmp_path / "r.json").exists()
    assert _digest(files["pipe"]) == before
    _no_temporaries(tmp_path)


def test_interrupt_while_writing_the_mesh(tube, tmp_path, monkeypatch):
    gmsh = pytest.importorskip("gmsh")
    real = gmsh.write

    def half_then_interrupt(name):
        real(name)
        data = Path(name).read_bytes()
        Path(name).write_bytes(data[: len(data) // 2])
        raise KeyboardInterrupt

    monkeypatch.setattr(gmsh, "write", half_then_interrupt)
    out = tmp_path / "tube.msh"
    out.write_text("an earlier mesh\n")
    with pytest.raises(KeyboardInterrupt):
        pipeseam.mesh(tube, output=out)
    assert out.read_text() == "an earlier mesh\n"
    _no_temporaries(tmp_path)


def test_atomic_output_helper(tmp_path):
    from pipeseam import _options

    target = tmp_path / "a.json"
    _options.atomic_write_text(target, "one")
    mode = target.stat().st_mode & 0o777
    with pytest.raises(RuntimeError), _options.atomic_output(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("failed while writing")
    assert target.read_text() == "one" and target.stat().st_mode & 0o777 == mode
    _no_temporaries(tmp_path)
    with pytest.raises(PathError, match="does not exist"), \
            _options.atomic_output(tmp_path / "nowhere" / "x.json"):
        pass
    assert math.isclose(_options.positive("size", 2), 2.0)
