"""One BLAS thread while the solver runs.

SuperLU (``scipy.sparse.linalg.splu``) calls BLAS on small supernodes.  With
OpenBLAS's default of one thread per core, each of those calls wakes and waits for the
other threads; when the other cores are busy (another process, or pipeseam's own
``--jobs``), a factorisation of a few thousand unknowns that takes 10 ms on one thread
was measured taking 0.1 to 2.5 s, and varying from call to call.  The solver's own
matrices are small and sparse, so it gains nothing from BLAS threads: its entry points
run with one (``threadpoolctl``; without it, unchanged).
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable
from typing import TypeVar

__all__ = ["one_blas_thread"]

F = TypeVar("F", bound=Callable)


def _limits():
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # an interpreter without it (FreeCAD's may lack it): as it is
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def one_blas_thread(func: F) -> F:
    """Run ``func`` with BLAS limited to one thread (the previous limits restored after)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with _limits():
            return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
