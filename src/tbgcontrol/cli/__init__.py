"""The ``tbg`` command line: one small module per subcommand, each a thin shell over the library.

Exit status: 0 done; 1 a failed check (``reproduce``) or an internal error (one line on
stderr; ``--debug`` shows the traceback); 2 refused: bad input, a budget exceeded, an output
that cannot be written (one line on stderr naming the flag, never a traceback); 130
interrupted by Ctrl-C (one line, no output written).
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import importlib
import os
import re
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Iterator, Sequence
from types import ModuleType
from typing import Any

import numpy as np

from ..errors import TBGInputError
from ._common import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_USAGE,
    Parser,
    add_common_options,
)

#: The subcommand modules of this package, in ``tbg --help`` order.
SUBCOMMANDS = (
    "simulate",
    "reproduce",
    "animate",
    "compare",
    "batch",
    "atlas",
    "plan",
    "fleet",
    "schedule",
    "ros",
    "ros_sim",
    "physics",
    "calibrate_skid",
)

#: Per subcommand: Python parameter name -> the flag that sets it (for library messages).
_FLAGS: dict[str, dict[str, str]] = {}


def _module(name: str) -> ModuleType:
    return importlib.import_module(f"{__name__}.{name}")


def build_parser() -> argparse.ArgumentParser:
    """The ``tbg`` argument parser with all its subcommands."""
    from .. import __version__

    parser = Parser(prog="tbg", description=__doc__, formatter_class=_Formatter)
    parser.add_argument("--version", action="version", version=f"tbg {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name in SUBCOMMANDS:
        mod = _module(name)
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        add_common_options(p)
        flags = {a.dest: max(a.option_strings, key=len) for a in p._actions if a.option_strings}
        flags.update(getattr(mod, "PARAM_FLAGS", {}))
        _FLAGS[mod.NAME] = flags
    return parser


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the module docstring's line breaks (the exit-status table)."""


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tbg``; returns the exit status (see the module docstring)."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args_list
    command: str | None = None
    with _interrupts(), _one_line_warnings():
        try:
            args = build_parser().parse_args(args_list)
            command = args.command
            _check_finite_args(args)
            return int(_module(command).run(args))
        except TBGInputError as exc:
            _say(f"tbg: error: {_flagify(str(exc), command)}")
            return EXIT_USAGE
        except KeyboardInterrupt:
            _say("tbg: interrupted; nothing written")
            return EXIT_INTERRUPTED
        except SystemExit as exc:  # --help, --version
            return (
                EXIT_OK if exc.code is None else int(exc.code) if isinstance(exc.code, int) else 2
            )
        except BrokenPipeError:  # `tbg simulate ... | head`
            _silence_stdout()
            return EXIT_OK
        except MemoryError:
            if debug:
                traceback.print_exc()
            _say("tbg: error: out of memory; ask for less (see --max-memory in --help)")
            return EXIT_FAILED
        except Exception as exc:
            if debug:
                traceback.print_exc()
            what = f"{type(exc).__name__}: {exc}".replace("\n", " ")[:300]
            _say(f"tbg: internal error ({what}); run again with --debug for the traceback")
            return EXIT_FAILED


def _say(line: str) -> None:
    print(line, file=sys.stderr)
    sys.stderr.flush()


def _silence_stdout() -> None:
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def _flagify(message: str, command: str | None) -> str:
    """Name flags, not Python parameters: ``v_max must be > 0`` -> ``--v-max must be > 0``.

    Names with an underscore are replaced wherever they stand as a word; plain names
    (``tf``, ``beta``) only as the subject the message starts with.
    """
    flags = _FLAGS.get(command or "", {})
    for name in sorted(flags, key=len, reverse=True):
        flag = flags[name]
        if "_" in name:
            message = re.sub(rf"(?<![-\w]){re.escape(name)}(?!\w)", flag, message)
        elif re.match(rf"{re.escape(name)}(?![-\w])", message):
            message = flag + message[len(name) :]
    return message


@contextlib.contextmanager
def _interrupts() -> Iterator[None]:
    """SIGINT -> KeyboardInterrupt here; forked pool workers that inherit it exit silently.

    After a Ctrl-C, errors that threads and finalizers raise while the job is torn down (a
    process pool's manager thread finding its workers gone) are not printed: the one line
    ``tbg: interrupted`` says it all.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    main_pid = os.getpid()
    interrupted = False

    def on_sigint(_sig: int, _frame: Any) -> None:
        nonlocal interrupted
        if os.getpid() != main_pid:
            os._exit(EXIT_INTERRUPTED)
        interrupted = True
        raise KeyboardInterrupt

    old_thread_hook, old_unraisable = threading.excepthook, sys.unraisablehook

    def thread_hook(info: Any) -> None:
        if not interrupted:
            old_thread_hook(info)

    def unraisable_hook(info: Any) -> None:
        if not interrupted:
            old_unraisable(info)

    old = signal.signal(signal.SIGINT, on_sigint)
    threading.excepthook = thread_hook
    sys.unraisablehook = unraisable_hook
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if interrupted:  # the pool's threads may still be winding down: keep them quiet
            atexit.register(_quiet_exit)
        else:
            threading.excepthook, sys.unraisablehook = old_thread_hook, old_unraisable


def _quiet_exit() -> None:
    threading.excepthook = lambda info: None
    sys.unraisablehook = lambda info: None


#: The modules whose deprecation warnings ``tbg`` shows: its own (a third party's, such as
#: lark's "module 'sre_parse' is deprecated" under ``tbg ros``, are for its developers).
OWN_MODULES = r"tbgcontrol(\.|$)"


def _warning_filters() -> None:
    """Show every warning once per place (the library's, numpy's RuntimeWarnings), except
    (pending) deprecation warnings raised from modules other than tbgcontrol's."""
    warnings.simplefilter("default")
    for category in (DeprecationWarning, PendingDeprecationWarning):
        warnings.filterwarnings("ignore", category=category)
        warnings.filterwarnings("default", category=category, module=OWN_MODULES)


@contextlib.contextmanager
def _one_line_warnings() -> Iterator[None]:
    """Every warning shown (see :func:`_warning_filters`) as one line ``tbg: warning: ...``
    on stderr."""

    def show(message: Warning | str, *_: Any, **__: Any) -> None:
        text = str(message).replace("\n", " ")
        print(f"tbg: warning: {text}", file=sys.stderr)

    with warnings.catch_warnings():
        _warning_filters()
        warnings.showwarning = show
        yield


def _check_finite_args(args: argparse.Namespace) -> None:
    """Reject NaN/inf in any numeric option, naming the flag."""
    for key, value in vars(args).items():
        vals: list[Any] = value if isinstance(value, list) else [value]
        for v in vals:
            if isinstance(v, float) and not np.isfinite(v):
                flag = "--" + key.replace("_", "-")
                raise TBGInputError(f"{flag} must be finite, got {value!r}")
