"""Error types raised by pipeseam.

Every rejection of bad input is a :class:`PipeseamError`, which is a
``ValueError`` so callers that already catch ``ValueError`` keep working.
"""

from __future__ import annotations


class PipeseamError(ValueError):
    """Base class of all errors raised by pipeseam for bad input."""


class MeshError(PipeseamError):
    """The triangulation given to the core is not usable (shape, values, topology)."""


class SeamError(PipeseamError):
    """A seam could not be solved on an otherwise valid mesh."""


class OptionError(PipeseamError):
    """An option has a bad value: not a number, NaN, infinite, zero or negative, out of range.

    Raised the same way by every front end (:func:`pipeseam.add_seams`,
    :func:`pipeseam.mesh`, the ``pipeseam`` command, the FreeCAD addon) through the
    checks in :mod:`pipeseam._options`; the message names the option and the value.
    """


class PathError(PipeseamError):
    """An output path cannot be used: it is the input (or another output), its folder is
    missing or read-only, or it is a folder.  Raised before any work is done."""


class MissingDependencyError(ImportError):
    """An optional dependency (an extra of the package) is not installed."""


def require(module: str, extra: str):
    """Import ``module`` or raise :class:`MissingDependencyError` naming the extra to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - depends on the environment
        if _interrupted(exc):  # Ctrl-C during a compiled module's init is no missing module
            raise KeyboardInterrupt from exc
        raise MissingDependencyError(
            f"pipeseam needs the optional dependency {module!r} for this; "
            f"install it with: pip install 'pipeseam[{extra}]'"
        ) from exc


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` was caused by a ``KeyboardInterrupt`` (pybind11 turns one raised
    while a compiled module initialises, OCP's for instance, into an ``ImportError``)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
