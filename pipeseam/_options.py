"""Checks of options and paths shared by every front end, and atomic file output.

The command line (:mod:`pipeseam.cli`), the Python API (:func:`pipeseam.add_seams`,
:func:`pipeseam.mesh`) and the FreeCAD addon check their options here, so a bad value
gets the same :class:`~pipeseam.errors.OptionError` (a ``ValueError``) everywhere, and
output paths the same :class:`~pipeseam.errors.PathError`, before any work is done.

Every output file (reports, meshes, pictures) is written through :func:`atomic_output`:
a temporary file in the target's folder, renamed over the target when complete, so a
failure or an interrupt never leaves a half-written file.  (The seamed STEP/BREP goes
through :func:`pipeseam.occ.roundtrip.write_checked`, which does the same.)

Only the standard library is imported: the module loads without OCP or gmsh.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import numbers
import os
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

from .errors import OptionError, PathError

__all__ = [
    "angle",
    "atomic_output",
    "atomic_write_text",
    "check_outputs",
    "cli_number",
    "count",
    "face_indices",
    "positive",
    "seam_options",
]

#: Numeric options of the seam pipeline (:func:`pipeseam.add_seams`) and their checks.
SEAM_NUMBERS = {"tolerance": "positive", "linear_deflection": "positive",
                "angular_deflection": "angle", "jobs": "count"}


def _real(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise OptionError(f"{name} must be a number, got {value!r} ({type(value).__name__})")
    v = float(value)
    if math.isnan(v):
        raise OptionError(f"{name} must be a number, got NaN")
    if math.isinf(v):
        raise OptionError(f"{name} must be finite, got {v}")
    return v


def positive(name: str, value: Any) -> float | None:
    """``value`` as a float if it is a positive finite number; None stays None.

    Raises
    ------
    OptionError
        Not a number (booleans included), NaN, infinite, zero or negative.
    """
    if value is None:
        return None
    v = _real(name, value)
    if not v > 0.0:
        raise OptionError(f"{name} must be positive, got {v:g}")
    return v


def angle(name: str, value: Any) -> float | None:
    """``value`` as a float if it is an angle in radians in (0, pi]; None stays None.

    Raises
    ------
    OptionError
        Not a positive finite number, or more than pi (given in degrees?).
    """
    v = positive(name, value)
    if v is not None and v > math.pi:
        raise OptionError(f"{name} is in radians and must be at most pi, got {v:g}")
    return v


def count(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` as an int if it is an integer >= ``minimum``.

    Raises
    ------
    OptionError
        Not an integer (booleans and floats included), or less than ``minimum``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise OptionError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    if value < minimum:
        raise OptionError(f"{name} must be at least {minimum}, got {value}")
    return int(value)


def face_indices(faces: Iterable[Any] | None, n_faces: int) -> list[int] | None:
    """The face indices of the ``faces`` option, checked against the model's face count.

    Raises
    ------
    OptionError
        Not an iterable of integers, or an index outside ``0 .. n_faces - 1``.
    """
    if faces is None:
        return None
    if isinstance(faces, str | bytes) or not isinstance(faces, Iterable):
        raise OptionError(f"faces must be a list of face indices, got {faces!r}")
    out = []
    for i in faces:
        k = count("a face index", i, minimum=0)
        if k >= n_faces:
            raise OptionError(f"face index {k} is out of range: the model has {n_faces} "
                              f"faces (0 .. {n_faces - 1})")
        out.append(k)
    return out


def seam_options(options: dict[str, Any]) -> dict[str, Any]:
    """``options`` of the seam pipeline with the numeric ones checked (a new dict).

    ``tolerance`` and ``linear_deflection`` must be positive finite numbers (model units),
    ``angular_deflection`` an angle in (0, pi] radians; ``None`` means the default.
    ``jobs`` must be an integer >= 1.
    """
    out = dict(options)
    for name, kind in SEAM_NUMBERS.items():
        if name in out and kind == "count":
            out[name] = count(name, out[name])
        elif name in out:
            out[name] = (angle if kind == "angle" else positive)(name, out[name])
    return out


def cli_number(name: str, check: Callable[[str, Any], Any] = positive
               ) -> Callable[[str], Any]:
    """An argparse ``type=`` that parses a float (an int for :func:`count`) and applies
    ``check`` to it.

    argparse turns the error into ``pipeseam: error: argument --NAME: ...`` (exit 2).
    """

    def parse(text: str) -> Any:
        try:
            value = int(text) if check is count else float(text)
        except ValueError:
            what = "an integer" if check is count else "a number"
            raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
        try:
            return check(name, value)
        except OptionError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = name  # argparse names the type in some messages
    return parse


# --------------------------------------------------------------------------- paths


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def _nearest_folder(path: Path) -> Path:
    parent = path.parent if str(path.parent) else Path(".")
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    return parent


def check_outputs(inputs: Sequence[str | os.PathLike | None],
                  outputs: Sequence[tuple[str, str | os.PathLike | None]], *,
                  make_folders: Sequence[str] = ()) -> None:
    """Refuse output paths that would destroy an input or cannot be written.

    Parameters
    ----------
    inputs : sequence of paths
        Files read (None entries are ignored).
    outputs : sequence of (label, path)
        Files to write, with what they are (``"output"``, ``"report"`` ...) for the
        message; None paths are ignored.
    make_folders : sequence of str
        Labels of outputs whose missing folders will be created (the nearest existing
        folder must then be writable); for the others the folder must exist.

    Raises
    ------
    PathError
        An output is an input, or the same file as another output, or an existing
        folder; or its folder is missing, not a folder, or not writable.
    """
    ins = [Path(p) for p in inputs if p is not None]
    seen: list[tuple[str, Path]] = []
    for label, p in outputs:
        if p is None:
            continue
        path = Path(p)
        for src in ins:
            if _same_file(path, src):
                raise PathError(f"{path}: the {label} would overwrite the input {src}; "
                                "choose another file name")
        for other_label, other in seen:
            if _same_file(path, other):
                raise PathError(f"{path}: the {label} and the {other_label} are the same file")
        seen.append((label, path))
        if path.is_dir():
            raise PathError(f"{path}: the {label} is a folder, not a file name")
        parent = path.parent if str(path.parent) else Path(".")
        if not parent.exists():
            if label not in make_folders:
                raise PathError(f"{path}: the folder {parent} of the {label} does not exist")
            parent = _nearest_folder(path)
        if not parent.is_dir():
            raise PathError(f"{path}: {parent} is not a folder")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise PathError(f"{path}: the folder {parent} is not writable "
                            f"(the {label} cannot be written)")
        if path.exists() and not os.access(path, os.W_OK):
            # os.replace would still succeed in a writable folder; refuse like cp would
            raise PathError(f"{path}: the {label} exists and is read-only")


def _file_mode(path: Path) -> int:
    """The mode the written file gets: the existing file's, else the umask's default."""
    if path.exists():
        return path.stat().st_mode & 0o7777
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike | None, *, make_folders: bool = False
                  ) -> Iterator[Path | None]:
    """Write a file atomically: yield a temporary path to write, renamed over ``path``.

    The temporary file is in the same folder (``.NAME.XXXXXXXX.SUFFIX``: the same
    suffix, so writers that choose the format by extension keep working).  When the
    block ends normally the file is renamed over ``path`` (``os.replace``); on any
    exception, ``KeyboardInterrupt`` included, it is removed and ``path`` is untouched.
    ``path`` None yields None and does nothing (for optional outputs).

    Parameters
    ----------
    path : path-like or None
        The file to write.
    make_folders : bool
        Create missing folders of ``path`` first.

    Raises
    ------
    PathError
        The folder is missing (without ``make_folders``) or not writable.
    """
    if path is None:
        yield None
        return
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    try:
        if make_folders:
            parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=parent)
    except FileNotFoundError:
        raise PathError(f"{path}: the folder {parent} does not exist") from None
    except OSError as exc:
        raise PathError(f"{path}: cannot write in the folder {parent} "
                        f"({exc.strerror or exc})") from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, _file_mode(path))
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through :func:`atomic_output`; returns the path."""
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def default_jobs() -> int:
    """The cores this process may use (the default of ``--jobs``)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)
