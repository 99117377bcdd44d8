"""Reading, writing and converting B-rep shapes.

The only conversions between the CAD kernels' wrappers (CadQuery, build123d)
and plain OCP ``TopoDS_Shape`` objects live here.  CadQuery and build123d are
never imported unless the object handed in is one of theirs.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from ..errors import require
from .errors import BRepError

require("OCP", "cad")

from OCP.BRep import BRep_Builder  # noqa: E402
from OCP.BRepTools import BRepTools  # noqa: E402
from OCP.IFSelect import IFSelect_RetDone  # noqa: E402
from OCP.STEPControl import (  # noqa: E402
    STEPControl_AsIs,
    STEPControl_Controller,
    STEPControl_Reader,
    STEPControl_Writer,
)
from OCP.TopAbs import TopAbs_FACE  # noqa: E402
from OCP.TopExp import TopExp  # noqa: E402
from OCP.TopoDS import TopoDS, TopoDS_Compound, TopoDS_Face, TopoDS_Shape  # noqa: E402
from OCP.TopTools import TopTools_IndexedMapOfShape  # noqa: E402

__all__ = [
    "STEP_SUFFIXES",
    "BREP_SUFFIXES",
    "read_shape",
    "write_shape",
    "to_topods",
    "from_topods",
    "faces_of",
    "make_compound",
    "step_statics",
]

STEP_SUFFIXES = (".step", ".stp")
BREP_SUFFIXES = (".brep", ".brp")


def _kind(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix in STEP_SUFFIXES:
        return "step"
    if suffix in BREP_SUFFIXES:
        return "brep"
    raise BRepError(
        f"{path}: unknown file type {suffix or '(no extension)'!r}; "
        f"expected one of {', '.join(STEP_SUFFIXES + BREP_SUFFIXES)}"
    )


def _count_faces(shape: TopoDS_Shape) -> int:
    fmap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, fmap)
    return fmap.Size()


@contextlib.contextmanager
def quiet_native_output(enabled: bool = True) -> Iterator[None]:
    """Send what OCCT prints on the C level (fds 1 and 2) to /dev/null meanwhile."""
    if not enabled:
        yield
        return
    saved: list[tuple[int, int]] = []
    try:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            for fd in (1, 2):
                with contextlib.suppress(OSError):
                    saved.append((fd, os.dup(fd)))
                    os.dup2(devnull, fd)
        finally:
            os.close(devnull)
    except OSError:  # pragma: no cover - no fds to redirect
        pass
    try:
        yield
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)


@contextlib.contextmanager
def step_statics(options: Mapping[str, int | float | str] | None) -> Iterator[None]:
    """Set OCCT ``Interface_Static`` values (``write.precision.mode`` ...) meanwhile.

    Integers go through ``SetIVal``, floats through ``SetRVal``, strings through
    ``SetCVal``; the previous values are put back afterwards.  The statics are
    process-wide: do not write STEP files from several threads at once.
    """
    if not options:
        yield
        return
    from OCP.Interface import Interface_Static

    STEPControl_Controller.Init_s()  # the statics exist only once the controller is set up
    saved: list[tuple[str, Any]] = []
    try:
        for name, value in options.items():
            if isinstance(value, bool) or not isinstance(value, int | float | str):
                raise BRepError(f"STEP option {name}: unsupported value {value!r}")
            if isinstance(value, int):
                saved.append((name, Interface_Static.IVal_s(name)))
                ok = Interface_Static.SetIVal_s(name, value)
            elif isinstance(value, float):
                saved.append((name, Interface_Static.RVal_s(name)))
                ok = Interface_Static.SetRVal_s(name, value)
            else:
                saved.append((name, Interface_Static.CVal_s(name)))
                ok = Interface_Static.SetCVal_s(name, value)
            if not ok:
                raise BRepError(f"STEP option {name}: OCCT does not accept {value!r}")
        yield
    finally:
        for name, value in reversed(saved):
            if isinstance(value, int):
                Interface_Static.SetIVal_s(name, value)
            elif isinstance(value, float):
                Interface_Static.SetRVal_s(name, value)
            else:
                Interface_Static.SetCVal_s(name, value)


def read_shape(path: str | os.PathLike, *, quiet: bool = True) -> TopoDS_Shape:
    """Read a STEP (``.step``/``.stp``) or BREP (``.brep``/``.brp``) file.

    Parameters
    ----------
    path : str or path-like
        The file to read.
    quiet : bool
        Silence the messages OCCT's readers print on stdout/stderr (the
        reason for a failure is in the raised error instead).

    Returns
    -------
    TopoDS_Shape
        The whole model (all roots of a STEP file in one shape).

    Raises
    ------
    BRepError
        If the file is missing, empty, of an unknown type, unreadable or
        corrupt, or holds no faces.  The message names the file.
    """
    path = Path(path)
    kind = _kind(path)
    if not path.exists():
        raise BRepError(f"{path}: no such file")
    if not path.is_file():
        raise BRepError(f"{path}: not a regular file")
    if path.stat().st_size == 0:
        raise BRepError(f"{path}: the file is empty")
    try:
        with open(path, "rb"):
            pass
    except OSError as exc:
        raise BRepError(f"{path}: cannot be read ({exc.strerror})") from exc

    shape: TopoDS_Shape | None
    if kind == "step":
        reader = STEPControl_Reader()
        try:
            with quiet_native_output(quiet):
                status = reader.ReadFile(str(path))
        except Exception as exc:  # OCCT exceptions surface as Standard_Failure
            raise BRepError(f"{path}: not a readable STEP file ({exc})") from exc
        if status != IFSelect_RetDone:
            raise BRepError(f"{path}: not a readable STEP file (reader status {status.name})")
        try:
            with quiet_native_output(quiet):
                nroots = reader.TransferRoots()
        except Exception as exc:
            raise BRepError(f"{path}: the STEP file could not be translated ({exc})") from exc
        if nroots == 0:
            raise BRepError(f"{path}: the STEP file holds no shapes")
        shape = reader.OneShape()
    else:
        shape = TopoDS_Shape()
        try:
            with quiet_native_output(quiet):
                ok = BRepTools.Read_s(shape, str(path), BRep_Builder())
        except Exception as exc:
            raise BRepError(f"{path}: not a readable BREP file ({exc})") from exc
        if not ok:
            raise BRepError(f"{path}: not a readable BREP file")
    if shape is None or shape.IsNull():
        raise BRepError(f"{path}: the file holds no shape")
    if _count_faces(shape) == 0:
        raise BRepError(f"{path}: the model has no faces (no solids, shells or faces)")
    return shape


def write_shape(
    shape: Any,
    path: str | os.PathLike,
    *,
    quiet: bool = True,
    step_options: Mapping[str, int | float | str] | None = None,
) -> Path:
    """Write a shape to STEP or BREP, chosen by the file's extension.

    Parameters
    ----------
    shape : TopoDS_Shape or a CadQuery/build123d object
        What to write (converted with :func:`to_topods`).
    path : str or path-like
        Target file; ``.step``/``.stp`` or ``.brep``/``.brp``.
    quiet : bool
        Silence the statistics OCCT's STEP writer prints on stdout.
    step_options : mapping, optional
        OCCT ``Interface_Static`` settings of the STEP writer for this write only,
        e.g. ``{"write.precision.mode": 1}`` (see :func:`step_statics`); ignored for BREP.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    BRepError
        Unknown extension, missing directory, or the writer failed.
    """
    path = Path(path)
    kind = _kind(path)
    shape = to_topods(shape)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise BRepError(f"{path}: the directory {parent} does not exist")
    if kind == "step":
        writer = STEPControl_Writer()  # first: it initialises the STEP statics
        try:
            with step_statics(step_options), quiet_native_output(quiet):
                status = writer.Transfer(shape, STEPControl_AsIs)
                if status == IFSelect_RetDone:
                    status = writer.Write(str(path))
                    if status != IFSelect_RetDone:
                        raise BRepError(f"{path}: writing the STEP file failed")
        except BRepError:
            raise
        except Exception as exc:  # OCCT exceptions surface as Standard_Failure
            raise BRepError(f"{path}: writing the STEP file failed ({exc})") from exc
        if status != IFSelect_RetDone:
            raise BRepError(f"{path}: the shape could not be translated to STEP")
    else:
        from OCP.TopTools import TopTools_FormatVersion

        # without triangulations: the file holds the geometry only (ours are temporary)
        version = TopTools_FormatVersion.TopTools_FormatVersion_VERSION_1
        try:
            ok = BRepTools.Write_s(shape, str(path), False, False, version)
        except Exception as exc:
            raise BRepError(f"{path}: writing the BREP file failed ({exc})") from exc
        if not ok:
            raise BRepError(f"{path}: writing the BREP file failed")
    return path


def make_compound(shapes: list[TopoDS_Shape]) -> TopoDS_Compound:
    """Put ``shapes`` into one ``TopoDS_Compound``."""
    comp = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(comp)
    for s in shapes:
        builder.Add(comp, s)
    return comp


def _module_of(obj: Any) -> str:
    return type(obj).__module__.split(".")[0]


def to_topods(obj: Any) -> TopoDS_Shape:
    """Return the OCP ``TopoDS_Shape`` behind ``obj``.

    Accepted: an OCP ``TopoDS_Shape``; a CadQuery ``Workplane`` (all its
    objects that are shapes, combined into a compound when there are several);
    any object with a ``.wrapped`` ``TopoDS_Shape`` (CadQuery ``Shape``,
    build123d shapes); a build123d builder with a ``.part``/``.sketch``/``.line``.

    Raises
    ------
    BRepError
        If ``obj`` is none of these, or holds no shape.
    """
    if isinstance(obj, TopoDS_Shape):
        if obj.IsNull():
            raise BRepError("the shape is null")
        return obj
    vals = getattr(obj, "vals", None)
    if callable(vals) and hasattr(obj, "val"):  # CadQuery Workplane (duck-typed)
        shapes = [
            v.wrapped for v in vals() if isinstance(getattr(v, "wrapped", None), TopoDS_Shape)
        ]
        if not shapes:
            raise BRepError("the Workplane holds no shapes")
        return shapes[0] if len(shapes) == 1 else make_compound(shapes)
    wrapped = getattr(obj, "wrapped", None)
    if isinstance(wrapped, TopoDS_Shape):
        if wrapped.IsNull():
            raise BRepError(f"the {type(obj).__name__} is empty (null shape)")
        return wrapped
    for attr in ("part", "sketch", "line"):  # build123d builders
        inner = getattr(obj, attr, None) if _module_of(obj) == "build123d" else None
        if inner is not None and isinstance(getattr(inner, "wrapped", None), TopoDS_Shape):
            return inner.wrapped
    raise BRepError(
        f"cannot use an object of type {type(obj).__name__} as a CAD shape; expected an OCP "
        "TopoDS_Shape, a CadQuery Shape or Workplane, or a build123d shape"
    )


def from_topods(shape: TopoDS_Shape, like: Any) -> Any:
    """Wrap ``shape`` into the same kind of object as ``like``.

    Parameters
    ----------
    shape : TopoDS_Shape
        The result shape.
    like : object
        The object originally given to :func:`to_topods`.

    Returns
    -------
    object
        ``shape`` itself for OCP input; a CadQuery ``Workplane`` (via
        ``like.newObject``) or ``Shape`` for CadQuery input; a build123d
        ``Part``/``Compound`` or cast shape for build123d input.
    """
    if isinstance(like, TopoDS_Shape):
        return shape
    module = _module_of(like)
    if module == "cadquery":
        import cadquery as cq

        wrapped = cq.Shape.cast(shape)
        if callable(getattr(like, "vals", None)) and hasattr(like, "newObject"):
            return like.newObject([wrapped])
        return wrapped
    if module == "build123d":
        import build123d as bd

        if hasattr(like, "part") and not isinstance(like, bd.Shape):
            like = like.part
        if isinstance(like, bd.Compound):
            comp = shape if isinstance(shape, TopoDS_Compound) else make_compound([shape])
            comp = TopoDS.Compound_s(comp)
            return bd.Part(comp) if isinstance(like, bd.Part) else bd.Compound(comp)
        return bd.Shape.cast(shape)
    return shape


def faces_of(shape: TopoDS_Shape) -> list[TopoDS_Face]:
    """The faces of ``shape`` in ``TopExp.MapShapes_s(shape, TopAbs_FACE, map)`` order.

    The position in this list is the face ``index`` used in every report.
    """
    fmap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, fmap)
    return [TopoDS.Face_s(fmap.FindKey(i)) for i in range(1, fmap.Size() + 1)]
