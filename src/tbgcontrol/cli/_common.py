"""Shared machinery of the ``tbg`` subcommands: errors, budgets, output checks, progress.

A subcommand is a module of this package with ``NAME``, ``HELP``, ``add_arguments(parser)``
and ``run(args) -> int``, listed in :data:`tbgcontrol.cli.SUBCOMMANDS` (optionally
``PARAM_FLAGS``, a dict from library parameter names to the flags that set them, used to
reword library messages). Every subcommand gets ``--quiet``, ``--force`` and ``--debug``
from :func:`tbgcontrol.cli.build_parser`.

The contract, and how a subcommand keeps it (in this order, in ``run``):

1. **Check the flags**, naming them: ``positive(args, "tf")``, ``workers(args)``,
   ``not_with(args, "--figure", "--tf")``, ... Raise :class:`~tbgcontrol.TBGInputError`
   with a message that starts with the flag (``"--tf must be > 0, got -1"``); ``main``
   prints it as one line, ``tbg: error: ...``, and exits 2.
2. **Check every output** before any work: ``output_file(args, "--out", (".csv",),
   inputs=[args.starts])`` (suffix, not a folder, the folder takes new files, not an input,
   an existing file only with ``--force``), ``output_folder(args)`` (not a file, takes new
   files; an existing folder is reused: the command's own files in it are replaced, other
   files are left alone). Read inputs with :func:`tbgcontrol.io.read_csv` (BOM, gzip, CRLF,
   blank lines; a folder or a missing file is one line naming the flag).
3. **Check the budget** from the arguments alone: add ``add_budget_options(p)`` in
   ``add_arguments`` and call ``check_budget(args, "--dt 1e-07", rows=..., memory=...,
   seconds=...)``; it refuses, naming the flags that set the size and the budget flag to
   raise, what would exceed ``--max-rows`` (1e7), ``--max-memory`` (2 GiB),
   ``--max-time`` (30 min) or ``--max-frames`` (3000).
4. **Work with a progress bar**: ``with progress(args, total, "runs") as bar:
   library_call(..., progress=bar)``: a tqdm bar on stderr when it is a terminal (not with
   ``--quiet``), else ``None``. Library functions take ``progress(done, total)``
   (:mod:`tbgcontrol._progress`) and never import tqdm. Process pools pass
   ``initializer=tbgcontrol._progress.worker_initializer``.
5. **Write through** :class:`tbgcontrol.io.Outputs`: ``with Outputs() as staged:
   run.to_csv(staged.file(out))``: everything is renamed into place together at the end;
   an error or Ctrl-C (exit 130, one line) leaves no output behind.

Exit status: 0 done; 1 ``reproduce`` check failed, or an internal error (one line pointing
to ``--debug``); 2 refused (one line naming the flag); 130 interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import errno
import math
import os
import re
import shutil
import sys
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

from .._progress import Progress
from .._validate import finite_float, positive_float
from ..controllers import CONTROLLERS, Controller, TBGController, make_controller
from ..errors import SteepTimeBaseWarning, TBGInputError
from ..io import check_output_file, check_output_folder, open_text
from ..robot import docking as _docking  # noqa: F401  (registers "dock")
from ..robot import loop as _loop  # noqa: F401  (registers "tbg-robot")

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


#: What counts as a negative number, not an option: argparse's own pattern misses ``-1e300``
#: and ``-inf`` (so ``--start 3 4 -1e300`` was "expected 3 arguments").
NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.I)


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line naming the bad value."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:
        # "tbg physics" -> "physics: ...": the caller's line starts "tbg: error: " already
        sub = self.prog.split(" ", 1)[1] if " " in self.prog else ""
        raise TBGInputError(f"{sub}: {message}" if sub else message)

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        """As argparse's; values left over right after an option of a fixed number of values
        (``--start 1 2 3 4``) are refused naming that option and how many it takes, not as
        "unrecognized arguments: 4"."""
        argv = list(sys.argv[1:] if args is None else args)
        ns, extras = super().parse_known_args(argv, namespace)
        if extras:
            self._too_many_values(argv, extras)
        return ns, extras

    def _too_many_values(self, argv: list[str], extras: list[str]) -> None:
        """Raise naming the option whose values run into ``extras``, if there is one."""
        actions = {s: a for a in self._actions for s in a.option_strings}
        for k, token in enumerate(argv):
            action = actions.get(token)
            if action is None or not isinstance(action.nargs, int):
                continue
            n = action.nargs
            values = []
            for t in argv[k + 1 :]:
                if t.startswith("-") and not NEGATIVE_NUMBER.match(t):
                    break
                values.append(t)
            if len(values) > n and values[n] == extras[0]:
                meta = action.metavar
                names = f" ({' '.join(meta)})" if isinstance(meta, tuple) else ""
                self.error(
                    f"{token} takes {n} values{names}, got {len(values)}: {' '.join(values)}"
                )


def add_common_options(p: argparse.ArgumentParser) -> None:
    """``--quiet``, ``--force``, ``--debug``: added to every subcommand by ``build_parser``
    (each only if the subcommand has not defined it itself)."""
    have = p._option_string_actions
    g = p.add_argument_group("common options")
    if "--quiet" not in have:
        g.add_argument("--quiet", action="store_true", help="no progress bar, no notes on stderr")
    if "--force" not in have:
        g.add_argument(
            "--force",
            action="store_true",
            help="replace output files that exist (an input is never replaced)",
        )
    if "--debug" not in have:
        g.add_argument(
            "--debug", action="store_true", help="show the traceback of an internal error"
        )


# -- flags ------------------------------------------------------------------------------------
def flag_of(dest: str) -> str:
    """The flag of an argparse ``dest``: ``"t_end"`` -> ``"--t-end"``."""
    return "--" + dest.replace("_", "-")


def given(args: argparse.Namespace, flag: str) -> bool:
    """Whether ``flag`` (``"--t-end"``) was given (its value is not ``None``)."""
    return getattr(args, flag.lstrip("-").replace("-", "_"), None) is not None


def positive(args: argparse.Namespace, dest: str) -> float | None:
    """``args.<dest>`` checked finite and > 0, named by its flag; ``None`` stays ``None``."""
    value = getattr(args, dest)
    return None if value is None else positive_float(value, flag_of(dest))


def positive_int(value: Any, flag: str) -> int:
    """``value`` as an int >= 1; ``"1e6"`` is accepted where it is a whole number."""
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise TBGInputError(f"{flag} must be a whole number >= 1, got {value!r}") from None
    if not (math.isfinite(f) and f >= 1.0 and f == math.floor(f)):
        raise TBGInputError(f"{flag} must be a whole number >= 1, got {value!r}")
    return int(f)


def workers(args: argparse.Namespace) -> int:
    """``--workers``: a whole number >= 1, the same rule for every subcommand."""
    return positive_int(args.workers, "--workers")


def not_with(args: argparse.Namespace, reason: str, *flags: str) -> None:
    """Refuse each of ``flags`` that was given: it does not apply with ``reason``."""
    for f in flags:
        if given(args, f):
            raise TBGInputError(f"{f} does not apply with {reason}; leave it out")


def pose_arg(parser: argparse.ArgumentParser, flag: str, required: bool, help: str) -> None:
    parser.add_argument(
        flag, nargs=3, type=float, metavar=("X", "Y", "THETA"), required=required, help=help
    )


#: Headings beyond this (rad) are reduced to (-pi, pi] as directions first: a float there
#: is coarser than 1e-10 rad, and a run's theta column carried on from it could not say
#: where the robot points at the end (``theta = 1e17`` has a resolution of 16 rad).
HEADING_REDUCE = 1e6


def pose_of(args: argparse.Namespace, flag: str) -> tuple[float, float, float] | None:
    """The pose given by ``flag`` as three finite floats (named by the flag), or ``None``.

    A heading of magnitude above :data:`HEADING_REDUCE` is replaced by the same direction
    in (-pi, pi] (``atan2(sin, cos)``, which reduces exactly).
    """
    raw = getattr(args, flag.lstrip("-").replace("-", "_"))
    if raw is None:
        return None
    x, y, th = (finite_float(c, flag) for c in raw)
    if abs(th) > HEADING_REDUCE:
        th = math.atan2(math.sin(th), math.cos(th))
    return x, y, th


#: Arrival times the CLI accepts (s): outside, the gains xi'/xi ~ 1/tf and the commands
#: ~ distance/tf leave the float range for ordinary distances; change the time unit instead.
TF_MIN, TF_MAX = 1e-9, 1e9


def tf_of(args: argparse.Namespace, flag: str = "--tf") -> float:
    """``--tf`` checked finite and within [TF_MIN, TF_MAX] s."""
    tf = positive_float(getattr(args, flag.lstrip("-").replace("-", "_")), flag)
    if not TF_MIN <= tf <= TF_MAX:
        raise TBGInputError(
            f"{flag} must be between {TF_MIN:g} and {TF_MAX:g} s, got {tf!r} (the gains "
            "xi'/xi ~ 1/tf would leave the float range; change the time unit)"
        )
    return tf


def start_of(args: argparse.Namespace) -> tuple[float, float, float]:
    """``--start`` as three finite floats."""
    pose = pose_of(args, "--start")
    if pose is None:
        raise TBGInputError("--start X Y THETA is required")
    return pose


def add_run_options(p: argparse.ArgumentParser) -> None:
    """Options shared by ``simulate`` and ``animate``."""
    pose_arg(p, "--start", True, "start pose: x [m], y [m], theta [rad]")
    pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    timed = ", ".join(timed_controllers())
    p.add_argument("--controller", default="tbg", help="law: " + ", ".join(sorted(CONTROLLERS)))
    p.add_argument("--tf", type=float, help=f"arrival time [s] ({timed})")
    p.add_argument("--beta", type=float, help=f"TBG power parameter in (0, 1) ({timed})")
    p.add_argument("--dt", type=float, help="output step [s] (default tf/1000)")
    p.add_argument("--t-end", type=float, dest="t_end", help="last output time [s] (default tf)")


def timed_controllers() -> list[str]:
    """The registered laws that arrive at a given ``tf`` (their constructor takes ``tf`` and
    ``beta``): ``tbg``, ``tbg-robot`` (the robot loop), ``dock``."""
    import inspect

    out = []
    for name, cls in CONTROLLERS.items():
        params = inspect.signature(cls.__init__).parameters
        if "tf" in params and "beta" in params:
            out.append(name)
    return sorted(out)


def controller_from_args(args: argparse.Namespace) -> tuple[Controller, float]:
    """The controller and the run's last time (s) named by ``--controller`` and its options."""
    goal = pose_of(args, "--goal") or (0.0, 0.0, 0.0)
    if args.controller not in CONTROLLERS:
        known = ", ".join(sorted(CONTROLLERS))
        raise TBGInputError(f"--controller {args.controller!r} is unknown; choose one of: {known}")
    if args.controller in timed_controllers():
        if args.tf is None or args.beta is None:
            raise TBGInputError(f"--controller {args.controller} needs --tf and --beta")
        tf = tf_of(args)
        beta = finite_float(args.beta, "--beta")
        if not 0.0 < beta < 1.0:
            raise TBGInputError(f"--beta must lie in the open interval (0, 1), got {beta!r}")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", SteepTimeBaseWarning)
            ctrl: Controller = (
                TBGController(tf=tf, beta=beta, goal=goal)
                if args.controller == "tbg"
                else make_controller(args.controller, tf=tf, beta=beta, goal=goal)
            )
        for w in caught:  # the library's own warning, naming the flag the user typed
            if issubclass(w.category, SteepTimeBaseWarning):
                warn(str(w.message).replace(f"beta = {beta!r}", f"--beta {beta:g}"))
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        t_end = tf if args.t_end is None else args.t_end
    else:
        not_with(args, f"--controller {args.controller} (it has no tf)", "--tf", "--beta")
        if args.t_end is None:
            raise TBGInputError(f"--controller {args.controller} needs --t-end (it has no tf)")
        ctrl = make_controller(args.controller, goal=goal)
        t_end = args.t_end
    return ctrl, positive_float(t_end, "--t-end")


# -- budgets: estimated from the arguments, checked before any work ----------------------------
MAX_ROWS = 10_000_000
MAX_MEMORY_GIB = 2.0
MAX_FRAMES = 3000
MAX_TIME_S = 1800.0


def add_budget_options(p: argparse.ArgumentParser, rows: bool = True, frames: bool = False) -> None:
    """``--max-rows`` (and/or ``--max-frames``), ``--max-memory``, ``--max-time``."""
    g = p.add_argument_group("budgets (estimated from the arguments and checked before any work)")
    if rows:
        g.add_argument(
            "--max-rows",
            dest="max_rows",
            default=str(MAX_ROWS),
            metavar="N",
            help="refuse more output rows, samples or grid points than N (default 1e7)",
        )
    if frames:
        g.add_argument(
            "--max-frames",
            dest="max_frames",
            default=str(MAX_FRAMES),
            metavar="N",
            help=f"refuse an animation of more frames than N (default {MAX_FRAMES})",
        )
    g.add_argument(
        "--max-memory",
        dest="max_memory",
        type=float,
        default=MAX_MEMORY_GIB,
        metavar="GIB",
        help=f"refuse a job estimated to need more than GIB GiB of memory ({MAX_MEMORY_GIB:g})",
    )
    g.add_argument(
        "--max-time",
        dest="max_time",
        type=float,
        default=MAX_TIME_S,
        metavar="S",
        help=f"refuse a job estimated to take more than S seconds ({MAX_TIME_S:g})",
    )


#: Wall-clock seconds per simulated second of a law without a ``tf`` (the baselines),
#: integrated by DOP853 in ``t``: its steps follow the law's own time scale, so a run costs
#: in proportion to its length (canudas 0.7 ms, samson 1 ms per simulated second on a
#: 2-core machine; doubled for a loaded one). A law with a ``tf`` costs the same whatever
#: its length (it is integrated in the TBG's own time, or in closed form).
SECONDS_PER_SIMULATED_SECOND = 2e-3


def integration_seconds(controller: str, t_end: float) -> float:
    """Estimated wall-clock seconds (s) to integrate ``t_end`` s of the law ``controller``
    (a registry name) in continuous time: 0 for a law with a ``tf`` (its cost is its rows'),
    ``t_end`` x :data:`SECONDS_PER_SIMULATED_SECOND` for the others."""
    if controller in timed_controllers():
        return 0.0
    return t_end * SECONDS_PER_SIMULATED_SECOND


def gif_frames(fps: int, duration: float) -> int:
    """Frames of a GIF of ``duration`` s at ``fps`` frames per second (``--fps``,
    ``--duration``), refused below 2 (rounded up to 2 it would play longer than asked)."""
    n = round(fps * duration)
    if n < 2:
        raise TBGInputError(
            f"--duration {duration:g} s at --fps {fps} makes {fps * duration:.3g} frames; an "
            f"animation needs at least 2: give --duration >= {2.0 / fps:g} s or a higher --fps"
        )
    return n


def human_seconds(s: float) -> str:
    """``95`` -> ``"2 min"``: a duration for a message."""
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    if s < 172800:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.3g} days"


def _count(n: float) -> str:
    """A count for a message: ``10,000,003`` (exact to the unit), ``1e+15`` when huge."""
    return f"{n:,.0f}" if n < 1e13 else f"{n:.3g}"


def check_budget(
    args: argparse.Namespace,
    cause: str,
    *,
    rows: float = 0.0,
    frames: float = 0.0,
    memory: float = 0.0,
    seconds: float = 0.0,
    unit: str = "rows",
) -> None:
    """Refuse a job whose estimated ``rows``, ``frames``, ``memory`` (bytes) or ``seconds``
    exceeds its budget, naming ``cause`` (the flags and values that set the size, e.g.
    ``"--dt 1e-07"``) and the budget flag. Budget flags absent from ``args`` are not checked.
    """
    checks: list[tuple[str, float, str]] = [
        ("max_rows", rows, f"{_count(rows)} {unit}"),
        ("max_frames", frames, f"{_count(frames)} frames"),
        ("max_memory", memory / 2**30, f"about {memory / 2**30:.3g} GiB of memory"),
        ("max_time", seconds, f"about {human_seconds(seconds)}"),
    ]
    for dest, need, said in checks:
        if not hasattr(args, dest) or not need > 0.0:
            continue
        flag = flag_of(dest)
        raw = getattr(args, dest)
        if dest in ("max_rows", "max_frames"):
            budget: float = positive_int(raw, flag)
            shown = _count(budget)
        else:
            budget = positive_float(raw, flag)
            shown = f"{budget:g}"
        if need > budget:
            raise TBGInputError(
                f"{cause} asks for {said}, over the budget {flag} {shown}; "
                f"ask for less or raise {flag}"
            )


# -- outputs ----------------------------------------------------------------------------------
def output_file(
    args: argparse.Namespace,
    flag: str,
    suffixes: Sequence[str],
    inputs: Sequence[str | Path | None] = (),
) -> Path | None:
    """The file named by ``flag`` (``None`` if not given), checked before any work (see
    :func:`tbgcontrol.io.check_output_file`); replaced if it exists only with ``--force``,
    never if it is one of ``inputs`` (not even with ``--force``)."""
    raw = getattr(args, flag.lstrip("-").replace("-", "_"))
    if raw is None:
        return None
    _not_empty(flag, raw, "a file")
    ins = [i for i in inputs if i is not None]
    with _output_messages(flag, raw, "a file"):
        return check_output_file(raw, flag, suffixes, bool(getattr(args, "force", False)), ins)


def output_folder(
    args: argparse.Namespace,
    flag: str = "--out",
    inputs: Sequence[str | Path | None] = (),
    *,
    names: Sequence[str],
) -> Path:
    """The folder named by ``flag``, checked before any work (see
    :func:`tbgcontrol.io.check_output_folder`): ``names`` are every file the command writes
    in it, so that none of ``inputs`` (every input file of the command) is replaced."""
    raw = getattr(args, flag.lstrip("-").replace("-", "_"))
    _not_empty(flag, raw, "a folder")
    ins = [i for i in inputs if i is not None]
    what = "a file" if Path(raw).is_dir() else "a folder"
    with _output_messages(flag, raw, what):
        return check_output_folder(raw, flag, ins, names)


def _not_empty(flag: str, raw: str | Path | None, what: str) -> None:
    """Refuse an empty output path (``--out ""``): ``Path("")`` is ``.``, so the command
    would write into the current folder instead of refusing."""
    if raw is None or not str(raw):
        raise TBGInputError(f"{flag} must name {what}, got an empty path {str(raw or '')!r}")


#: The message of :func:`tbgcontrol.io.probe_folder` when no file could be created.
_PROBE_FAILED = re.compile(r"(?P<where>.+?): cannot write in (?P<folder>.+) \((?P<why>[^()]*)\)")
#: What an error of the probe means, said plainly (any other: the folder takes no new files,
#: as /proc and /sys, whose file systems answer "No such file or directory").
_PROBE_WHY = {
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.EROFS: "the file system is read-only",
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "the disk quota is used up",
}


@contextlib.contextmanager
def _output_messages(flag: str, raw: str | Path, what: str) -> Iterator[None]:
    """Around the output checks of :mod:`tbgcontrol.io`: a path under a file (``--out
    taken.csv/sub``) is refused as such (not "folder 'taken.csv' does not exist"), and a
    folder that takes no new files is said to be one (not "cannot write in '/proc' (No such
    file or directory)", as if /proc were missing)."""
    for folder in Path(raw).parents:
        if folder.exists():
            if not folder.is_dir():
                raise TBGInputError(f"{flag} {str(raw)!r}: {str(folder)!r} is a file, not a folder")
            break
    try:
        yield
    except TBGInputError as exc:
        m = _PROBE_FAILED.fullmatch(str(exc))
        if m is None:
            raise
        said = {os.strerror(code): why for code, why in _PROBE_WHY.items()}
        why = said.get(m["why"], "it exists, but its file system takes no new files")
        raise TBGInputError(
            f"{m['where']}: cannot create {what} in {m['folder']} ({why})"
        ) from None


def check_distinct(*outs: tuple[str, Path | None]) -> None:
    """Two outputs of one command must not be the same file."""
    seen: dict[Path, str] = {}
    for flag, p in outs:
        if p is None:
            continue
        key = p.resolve()
        if key in seen:
            raise TBGInputError(f"{flag} and {seen[key]} name the same file {str(p)!r}")
        seen[key] = flag


# -- progress and notes on stderr ---------------------------------------------------------------
def wants_bar(args: argparse.Namespace) -> bool:
    """A progress bar is drawn when stderr is a terminal and ``--quiet`` is not given."""
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


@contextlib.contextmanager
def progress(
    args: argparse.Namespace, total: int, unit: str, desc: str = ""
) -> Iterator[Progress | None]:
    """A ``progress(done, total)`` callback drawing a tqdm bar on stderr, or ``None``.

    ``None`` (nothing drawn, nothing imported) when stderr is not a terminal or with
    ``--quiet``. The bar shows up only for jobs that last more than half a second.
    """
    if not wants_bar(args):
        yield None
        return
    from tqdm import tqdm

    try:  # a terminal that reports no size (some ptys) gets $COLUMNS x $LINES or 80 x 24
        size = os.get_terminal_size(sys.stderr.fileno())
        sized = size.columns > 0 and size.lines > 0
    except OSError:
        sized = False
    fallback = shutil.get_terminal_size()
    width: dict[str, Any] = (
        {"dynamic_ncols": True}
        if sized
        else {"ncols": fallback.columns, "nrows": max(fallback.lines, 2)}
    )
    bar = tqdm(
        total=total, unit=unit, desc=desc or None, file=sys.stderr, delay=0.5, leave=True, **width
    )

    def update(done: int, n: int) -> None:
        if n != bar.total:
            bar.total = n
        if done > bar.n:
            bar.update(done - bar.n)

    try:
        yield update
    finally:
        bar.close()


def note(args: argparse.Namespace, message: str) -> None:
    """One informational line on stderr (not with ``--quiet``)."""
    if not getattr(args, "quiet", False):
        print(f"tbg: {message}", file=sys.stderr)


def warn(message: str) -> None:
    """One warning line on stderr, ``tbg: warning: ...`` (also with ``--quiet``)."""
    print(f"tbg: warning: {message}", file=sys.stderr)


def table_rows(path: str, flag: str, columns: Sequence[str]) -> Iterator[tuple[int, list[str]]]:
    """``(row number, cells of columns)`` of a CSV input named by ``flag``, one way for all.

    The file may carry a UTF-8 BOM or be gzipped (:func:`tbgcontrol.io.open_text`); its header
    must hold every column; blank lines are skipped (but counted, so row numbers are the data
    lines of the file); a row with another field count than the header is refused, naming it.
    """
    if not Path(path).is_file():
        raise TBGInputError(f"{flag} {path!r}: no such file")
    with open_text(path, flag) as fh:
        reader = csv.reader(fh)
        try:
            header = next(reader, None)
            names = [h.strip() for h in header] if header else []
            missing = [c for c in columns if c not in names]
            if missing:
                raise TBGInputError(
                    f"{flag} {path!r}: the header must have {','.join(columns)}; missing "
                    f"{','.join(missing)}"
                )
            idx = [names.index(c) for c in columns]
            for n, row in enumerate(reader, start=1):
                if not row or all(not c.strip() for c in row):
                    continue
                if len(row) != len(names):
                    raise TBGInputError(
                        f"{flag} {path!r}: row {n} has {len(row)} fields, the header {len(names)}"
                    )
                yield n, [row[j] for j in idx]
        except UnicodeDecodeError:
            raise TBGInputError(f"{flag} {path!r}: not UTF-8 text") from None
        except csv.Error as exc:
            raise TBGInputError(f"{flag} {path!r}: {exc}") from None


def table_number(path: str, flag: str, n: int, column: str, text: str) -> float:
    """The cell ``text`` of row ``n`` as a finite float, or a one-line error naming both."""
    try:
        v = float(text)
    except ValueError:
        raise TBGInputError(
            f"{flag} {path!r}: row {n}: {column} = {text!r} is not a number"
        ) from None
    if not math.isfinite(v):
        raise TBGInputError(f"{flag} {path!r}: row {n}: {column} must be finite")
    return v
