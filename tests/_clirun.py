"""Run ``tbg`` in a bounded time and read back what it did (helpers for the hardening tests).

Two ways, both bounded:

* :func:`run_cli` calls :func:`tbgcontrol.cli.main` in this process with stdout/stderr
  captured and an interval timer that aborts a run past ``timeout`` s (a hang is a test
  failure, not a stuck CI); about 1 s cheaper per call than a subprocess.
* :func:`run_sub` runs ``python -m tbgcontrol`` as a child process with a hard timeout (for
  signals, TTYs and whatever must be seen from outside); ``PYTHONPATH`` points at the source
  tree of the ``tbgcontrol`` these tests imported, so a work tree tests itself.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import tbgcontrol

SRC = Path(tbgcontrol.__file__).resolve().parents[1]
#: Exit statuses of the documented contract.
OK, FAILED, USAGE, INTERRUPTED = 0, 1, 2, 130


@dataclass
class Result:
    """What one ``tbg`` run did."""

    rc: int
    out: str
    err: str
    seconds: float

    @property
    def err_lines(self) -> list[str]:
        return [ln for ln in self.err.splitlines() if ln.strip()]


class Hung(BaseException):
    """Raised by the timer inside a run that took too long (not an Exception: main can't eat it)."""


#: Memory a run in this process may add (virtual), so a runaway allocation fails fast.
MEMORY_HEADROOM = 3 * 2**30


def _vm_size() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")


@contextlib.contextmanager
def _bounded(seconds: float) -> Iterator[None]:
    """Abort past ``seconds`` (interval timer) or past MEMORY_HEADROOM more memory (rlimit)."""

    def fire(_sig: int, _frame: object) -> None:
        raise Hung(f"tbg ran longer than {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    try:
        cap = _vm_size() + MEMORY_HEADROOM
        if hard == resource.RLIM_INFINITY or cap < hard:
            resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    except (OSError, ValueError):
        pass
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)


def run_cli(argv: Sequence[str], timeout: float = 20.0) -> Result:
    """``tbgcontrol.cli.main(argv)`` in this process, bounded by ``timeout`` s."""
    from tbgcontrol.cli import main

    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    try:
        with (
            _bounded(timeout),
            contextlib.redirect_stdout(out),
            contextlib.redirect_stderr(err),
        ):
            rc = main([str(a) for a in argv])
    except Hung:
        pytest.fail(f"tbg {' '.join(map(str, argv))} hung (> {timeout} s)")
    return Result(int(rc), out.getvalue(), err.getvalue(), time.perf_counter() - t0)


def sub_env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(SRC) + os.pathsep + env.get("PYTHONPATH", "")
    env["MPLBACKEND"] = "Agg"
    env.pop("TBG_DEBUG", None)
    env.update(extra)
    return env


def limit_child() -> None:
    """preexec_fn of a child tbg: at most 4 GiB of address space (a runaway fails fast)."""
    resource.setrlimit(resource.RLIMIT_AS, (4 * 2**30, resource.RLIM_INFINITY))


def run_sub(
    argv: Sequence[str], timeout: float = 20.0, cwd: Path | None = None, stdin: str | None = None
) -> Result:
    """``python -m tbgcontrol argv`` as a child process, killed after ``timeout`` s."""
    cmd = [sys.executable, "-m", "tbgcontrol", *map(str, argv)]
    t0 = time.perf_counter()
    try:
        p = subprocess.run(
            cmd,
            capture_output=True,
            text=True,
            timeout=timeout,
            env=sub_env(),
            cwd=cwd,
            input=stdin,
            preexec_fn=limit_child,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"tbg {' '.join(map(str, argv))} hung (> {timeout} s)")
    return Result(p.returncode, p.stdout, p.stderr, time.perf_counter() - t0)


def assert_usage_error(res: Result, *must_name: str, forbid: Sequence[str] = ()) -> str:
    """Exit 2, exactly one line on stderr, no traceback, naming every string of ``must_name``."""
    assert "Traceback" not in res.err, res.err
    assert res.rc == USAGE, (res.rc, res.err[-2000:])
    lines = res.err_lines
    assert len(lines) == 1, res.err
    line = lines[0]
    assert line.startswith("tbg"), line
    for name in must_name:
        assert name in line, (name, line)
    for word in forbid:
        # a Python parameter name where the user typed a flag
        assert not any(tok.strip(":,.'\"()") == word for tok in line.split()), (word, line)
    return line


def assert_clean(res: Result) -> None:
    """Exit 0 or 2, no traceback, no numpy floating-point warning; on 2 one line on stderr."""
    assert "Traceback" not in res.err, res.err
    assert "encountered in" not in res.err, res.err  # numpy's "overflow encountered in ..."
    assert res.rc in (OK, USAGE), (res.rc, res.err[-2000:])
    if res.rc == USAGE:
        assert len(res.err_lines) == 1, res.err


def read_rows(text: str) -> tuple[list[str], np.ndarray]:
    """Header and float rows of a CSV text."""
    lines = [ln for ln in text.splitlines() if ln.strip()]
    head = lines[0].split(",")
    data = np.array([[float(c) for c in ln.split(",")] for ln in lines[1:]], dtype=np.float64)
    return head, data.reshape(-1, len(head))


def heading_error(theta: float, goal_theta: float) -> float:
    """Angle (rad) between the headings ``theta`` and ``goal_theta`` as directions.

    ``cos``/``sin`` reduce any finite angle exactly (libm), so this is right for
    ``theta = 1e17`` too, where ``theta - goal_theta`` or ``fmod`` would not be.
    """
    c1, s1, c2, s2 = math.cos(theta), math.sin(theta), math.cos(goal_theta), math.sin(goal_theta)
    return abs(math.atan2(s1 * c2 - c1 * s2, c1 * c2 + s1 * s2))


def position_slack(goal: Sequence[float]) -> float:
    """Rounding of a world coordinate at the goal: a goal-frame error below it is invisible."""
    return 2.0 * float(np.spacing(max(abs(goal[0]), abs(goal[1]), 0.0) or 0.0))


def assert_at_goal(
    start: Sequence[float], final: Sequence[float], goal: Sequence[float] = (0.0, 0.0, 0.0)
) -> None:
    """The core accuracy: position within 1e-8 r0, heading within 1e-7 rad (world frame)."""
    r0 = math.hypot(start[0] - goal[0], start[1] - goal[1])
    err = math.hypot(final[0] - goal[0], final[1] - goal[1])
    assert err <= 1e-8 * r0 + position_slack(goal), (start, final, err, r0)
    assert heading_error(final[2], goal[2]) <= 1e-7, (start, final)


@contextlib.contextmanager
def read_only_dir(path: Path) -> Iterator[Path]:
    """A folder nobody can create files in: chmod for a user, ``chattr +i`` for root.

    Falls back to a folder under /sys (sysfs refuses new files, root or not).
    """
    path.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        path.chmod(0o555)
        try:
            yield path
        finally:
            path.chmod(0o755)
        return
    done = subprocess.run(["chattr", "+i", str(path)], capture_output=True, check=False)
    if done.returncode == 0:
        try:
            yield path
        finally:
            subprocess.run(["chattr", "-i", str(path)], capture_output=True, check=False)
        return
    yield Path("/sys/kernel")  # exists, and no file can be created in it


def no_temp_left(folder: Path) -> list[str]:
    """Names in ``folder`` that look like a half-written output (hidden temp files)."""
    return [p.name for p in folder.iterdir() if p.name.startswith(".")]
