"""Run one function in a forked process (the other core) and get its result back.

It sits beside the figures because figure work is what it overlaps: ``tbg atlas`` computes
the atlas in the child while matplotlib loads here; ``tbg reproduce`` writes half its
figures in the child. The child is a copy of this process, so nothing is imported or
pickled on the way in; the result comes back pickled through a pipe. A fork is only made
where it is safe: on Linux, with no other thread running and, if the child may use it,
numba (whose thread pool does not survive a fork) not loaded; elsewhere
:meth:`Forked.start` returns ``None`` and the caller runs the function itself.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any


def fork_is_safe(numba: bool = True) -> bool:
    """Whether :meth:`Forked.start` may fork here (``numba``: the child may use numba)."""
    return (
        sys.platform == "linux"
        and threading.active_count() == 1
        and not (numba and "numba" in sys.modules)
    )


class Forked:
    """A function running in a forked child; :meth:`result` waits for its return value."""

    def __init__(self, pid: int, fd: int) -> None:
        self.pid, self.fd = pid, fd

    @classmethod
    def start(cls, fn: Callable[..., Any], *args: Any, numba: bool = True) -> Forked | None:
        """Fork and call ``fn(*args)`` in the child; ``None`` where a fork is not safe.

        ``numba=False``: the child never calls numba, so a numba loaded here is no reason
        not to fork (its thread pool is simply not there in the child).
        """
        if not fork_is_safe(numba):
            return None
        sys.stdout.flush()
        sys.stderr.flush()
        r, w = os.pipe()
        pid = os.fork()
        if pid:
            os.close(w)
            return cls(pid, r)
        code = 0  # the child: call, send, leave without any cleanup of the parent's state
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
            os.close(r)
            try:
                payload = pickle.dumps((True, fn(*args)))
            except Exception as exc:  # sent to the parent and raised there
                try:
                    payload = pickle.dumps((False, exc))
                except Exception:
                    payload = pickle.dumps((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
            with os.fdopen(w, "wb") as fo:
                fo.write(payload)
        except BaseException:
            code = 1
        finally:
            os._exit(code)

    def result(self) -> Any:
        """Wait for the child's return value (its exception is raised here)."""
        try:
            with os.fdopen(self.fd, "rb") as fi:
                data = fi.read()
            os.waitpid(self.pid, 0)
        except BaseException:
            self.kill()
            raise
        if not data:
            raise RuntimeError("the forked process ended without a result")
        ok, value = pickle.loads(data)
        if not ok:
            raise value
        return value

    def kill(self) -> None:
        """End the child (Ctrl-C or an error in the parent)."""
        with contextlib.suppress(OSError):
            os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)
        with contextlib.suppress(OSError):
            os.close(self.fd)
