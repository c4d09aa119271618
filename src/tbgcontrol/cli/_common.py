"""Shared machinery of the ``tbg`` subcommands: the parser class, pose flags, output checks.

A subcommand is a module of this package with ``NAME``, ``HELP``, ``add_arguments(parser)``
and ``run(args) -> int``, listed in :data:`tbgcontrol.cli.SUBCOMMANDS`. Errors are raised as
:class:`~tbgcontrol.TBGInputError` naming the flag the user typed; :func:`tbgcontrol.cli.main`
prints them as one line on stderr and exits 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from .._validate import positive_float
from ..controllers import CONTROLLERS, Controller, TBGController, make_controller
from ..errors import TBGInputError
from ..io import check_writable

EXIT_USAGE = 2


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line naming the bad value."""

    def error(self, message: str) -> NoReturn:
        raise TBGInputError(f"{self.prog}: {message}")


def pose_arg(parser: argparse.ArgumentParser, flag: str, required: bool, help: str) -> None:
    parser.add_argument(
        flag, nargs=3, type=float, metavar=("X", "Y", "THETA"), required=required, help=help
    )


def add_run_options(p: argparse.ArgumentParser) -> None:
    """Options shared by ``simulate`` and ``animate``."""
    pose_arg(p, "--start", True, "start pose: x [m], y [m], theta [rad]")
    pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--controller", default="tbg", help="law: " + ", ".join(sorted(CONTROLLERS)))
    p.add_argument("--tf", type=float, help="arrival time [s] (tbg)")
    p.add_argument("--beta", type=float, help="TBG power parameter in (0, 1) (tbg)")
    p.add_argument("--dt", type=float, help="output step [s] (default tf/1000)")
    p.add_argument("--t-end", type=float, dest="t_end", help="last output time [s] (default tf)")


def controller_from_args(args: argparse.Namespace) -> tuple[Controller, float]:
    """The controller and the run's last time (s) named by ``--controller`` and its options."""
    goal = tuple(args.goal) if args.goal is not None else (0.0, 0.0, 0.0)
    if args.controller not in CONTROLLERS:
        known = ", ".join(sorted(CONTROLLERS))
        raise TBGInputError(f"--controller {args.controller!r} is unknown; choose one of: {known}")
    if args.controller == "tbg":
        if args.tf is None or args.beta is None:
            raise TBGInputError("--controller tbg needs --tf and --beta")
        ctrl: Controller = TBGController(tf=args.tf, beta=args.beta, goal=goal)
        t_end = args.tf if args.t_end is None else args.t_end
    else:
        if args.tf is not None or args.beta is not None:
            print(
                f"tbg: warning: --tf/--beta apply to --controller tbg only; ignored for "
                f"{args.controller!r}",
                file=sys.stderr,
            )
        if args.t_end is None:
            raise TBGInputError(f"--controller {args.controller} needs --t-end (it has no tf)")
        ctrl = make_controller(args.controller, goal=goal)
        t_end = args.t_end
    return ctrl, positive_float(t_end, "--t-end")


def check_out(path: str | None, suffixes: Sequence[str], flag: str) -> Path | None:
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise TBGInputError(f"{flag} {path!r}: the file must end in one of {', '.join(suffixes)}")
    return check_writable(p)
