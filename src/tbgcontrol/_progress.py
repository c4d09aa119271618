"""Progress reporting for long library calls, without a progress-bar library in the core.

A long function takes ``progress: Progress | None`` and calls ``progress(done, total)`` as it
goes (``done`` from 0 to ``total``, in the function's own units: runs, rows, frames,
figures). That is the whole protocol; the ``tbg`` command line turns it into a terminal bar
(:func:`tbgcontrol.cli._common.progress`), a test into a list, a GUI into whatever it likes.

Worker processes: :func:`worker_initializer` makes a pool's workers end silently on Ctrl-C
(the terminal sends SIGINT to every process of the job), so that only the parent reports
the interruption; pass it as ``ProcessPoolExecutor(initializer=worker_initializer)``.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

#: ``progress(done, total)``: called with the work done so far and the total, same units.
Progress = Callable[[int, int], None]

T = TypeVar("T")


def report(progress: Progress | None, done: int, total: int) -> None:
    """Call ``progress(done, total)`` if there is a callback (``done`` clipped to ``total``)."""
    if progress is not None:
        progress(min(int(done), int(total)), int(total))


def track(items: Iterable[T], total: int, progress: Progress | None) -> Iterator[T]:
    """Yield ``items``, reporting ``(k, total)`` after the k-th (and ``(0, total)`` first)."""
    report(progress, 0, total)
    for k, item in enumerate(items, start=1):
        yield item
        report(progress, k, total)


def scaled(progress: Progress | None, offset: int, total: int) -> Progress | None:
    """A callback for one stage of a longer job: its ``(d, n)`` maps to ``offset + d`` of
    ``total`` (``n`` is ignored; the stage's share is fixed by the caller)."""
    if progress is None:
        return None
    outer = progress

    def inner(done: int, _n: int) -> None:
        outer(min(offset + int(done), total), total)

    return inner


def worker_initializer() -> None:
    """Initializer for pool workers: SIGINT ends the worker at once, without a traceback.

    The parent process gets its own ``KeyboardInterrupt`` and reports it once.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
