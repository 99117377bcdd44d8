"""A process pool for the pipeline's independent solves (``jobs``), or none.

The face meshes hold OCCT objects, which cannot be pickled: the workers are forked
with the context as their initializer's argument (``fork`` hands it over in memory),
so they see it as it is; only plain results (arrays, dicts) travel back.  With ``jobs == 1``, where ``fork`` is not
available (Windows) or inside a daemonic process (a Dask worker, a pool's own worker),
tasks run in this process, one after the other, through the same interface.

A forked worker must not run OCCT's parallel algorithms (``BRepMesh`` with its parallel
flag, ...): the parent's OCCT thread pool does not exist in the child, which then waits
for it forever.  The solve tasks (refinement, the core's solve, seam snapping) do not.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

__all__ = ["FORK_MIN_FACES", "background", "model_jobs", "pool", "slices"]

#: Fewest faces for which the model-wide steps (tessellation, classification, BRepCheck,
#: the re-read check: about a millisecond per face each) are worth forking for: below
#: it, forking and joining (some 30 ms) costs more than it saves.
FORK_MIN_FACES = 200

_CONTEXT: Any = None  # what a forked worker sees (set by its initializer)


def model_jobs(jobs: int, faces: int) -> int:
    """``jobs`` for a step over all of a model's ``faces`` faces: 1 below
    :data:`FORK_MIN_FACES`."""
    return int(jobs) if faces >= FORK_MIN_FACES else 1


def slices(n: int, parts: int) -> list[tuple[int, int]]:
    """``parts`` (at least 1) contiguous ``(lo, hi)`` ranges covering ``range(n)``."""
    parts = max(1, int(parts))
    return [(k * n // parts, (k + 1) * n // parts) for k in range(parts)]


def _can_fork() -> bool:
    return ("fork" in multiprocessing.get_all_start_methods()
            and not multiprocessing.current_process().daemon)


def _call(fn: Callable, args: tuple) -> Any:
    return fn(_CONTEXT, *args)


def _start_worker(context: Any) -> None:
    """A worker's context (handed over by ``fork``, never pickled); workers leave Ctrl-C
    to the parent, which stops them (an interrupt pending in the parent when it forks
    must not kill a worker half-way)."""
    global _CONTEXT
    _CONTEXT = context
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class _Inline:
    """Runs each task at once in this process (the ``jobs == 1`` pool)."""

    def __init__(self, context: Any):
        self.context = context

    def submit(self, fn: Callable, *args) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(self.context, *args))
        except BaseException as exc:  # noqa: BLE001 - raised again by result()
            if not isinstance(exc, Exception):
                raise
            fut.set_exception(exc)
        return fut


class _Forked:
    """``fn(context, *args)`` in forked worker processes."""

    def __init__(self, executor: ProcessPoolExecutor):
        self.executor = executor

    def submit(self, fn: Callable, *args) -> Future:
        return self.executor.submit(_call, fn, args)


@contextlib.contextmanager
def _forked(n: int, context: Any) -> Iterator[_Forked]:
    executor = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("fork"),
                                   initializer=_start_worker, initargs=(context,))
    try:
        yield _Forked(executor)
    except BaseException:  # an error or Ctrl-C: stop the workers now, not after their tasks
        for proc in list(getattr(executor, "_processes", {}).values()):
            proc.terminate()
        executor.shutdown(wait=True, cancel_futures=True)
        raise
    else:
        executor.shutdown(wait=True)


@contextlib.contextmanager
def pool(jobs: int, context: Any, tasks: int) -> Iterator[_Inline | _Forked]:
    """A pool whose tasks ``fn(context, *args)`` see ``context``; at most ``jobs``
    processes, no more than ``tasks``; in this process when that is one."""
    n = min(int(jobs), int(tasks))
    if n <= 1 or not _can_fork():
        yield _Inline(context)
        return
    with _forked(n, context) as workers:
        yield workers


class _Later:
    """A task run in this process when its result is asked for."""

    def __init__(self, fn: Callable, context: Any, args: tuple):
        self._call = (fn, context, args)
        self._done: tuple | None = None

    def result(self) -> Any:
        if self._done is None:
            fn, context, args = self._call
            try:
                self._done = (fn(context, *args), None)
            except Exception as exc:  # noqa: BLE001 - raised again below, every time
                self._done = (None, exc)
        value, exc = self._done
        if exc is not None:
            raise exc
        return value


@contextlib.contextmanager
def background(jobs: int, context: Any, fn: Callable, *args) -> Iterator[Future | _Later]:
    """``fn(context, *args)`` in one forked worker while this process goes on (``jobs``
    of 2 or more); otherwise here, when its ``result()`` is first asked for."""
    if int(jobs) <= 1 or not _can_fork():
        yield _Later(fn, context, args)
        return
    with _forked(1, context) as worker:
        yield worker.submit(fn, *args)
