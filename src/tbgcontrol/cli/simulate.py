"""``tbg simulate``: simulate one closed-loop run."""

from __future__ import annotations

import argparse
import sys

from .._validate import finite_float, nonnegative_float, positive_float
from ..errors import TBGInputError
from ..robot.loop import TBGRobotController
from ._common import add_run_options, check_out, controller_from_args

NAME = "simulate"
HELP = "simulate one closed-loop run"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_run_options(p)
    p.add_argument("--rate", type=float, help="sampled-data run: zero-order hold at RATE Hz")
    p.add_argument(
        "--sampled-law",
        dest="sampled_law",
        choices=("exact", "naive"),
        help="with --rate: exact (default for tbg) or naive (hold law (19))",
    )
    p.add_argument(
        "--noise",
        nargs=2,
        type=float,
        metavar=("SIGMA_XY", "SIGMA_THETA"),
        help="with --rate: Gaussian pose-measurement noise [m, rad]; the tbg law then filters "
        "and finishes on dead reckoning (docs/robot-loop.md). Rows are the true pose",
    )
    p.add_argument("--seed", type=int, help="seed of the --noise draws")
    p.add_argument("--out", help="trajectory file: .csv (default: CSV on stdout) or .json")
    p.add_argument("--plot", help="figure file: .png, .svg or .pdf")


def run(args: argparse.Namespace) -> int:
    from ..simulation import simulate

    out = check_out(args.out, (".csv", ".json"), "--out")
    plot = check_out(args.plot, (".png", ".svg", ".pdf"), "--plot")
    if args.dt is not None:
        positive_float(args.dt, "--dt")
    ctrl, t_end = controller_from_args(args)
    start = [finite_float(a, "--start") for a in args.start]
    noise = None
    if args.rate is not None:
        positive_float(args.rate, "--rate")
    else:
        for flag, value in (
            ("--sampled-law", args.sampled_law),
            ("--noise", args.noise),
            ("--seed", args.seed),
        ):
            if value is not None:
                raise TBGInputError(f"{flag} needs --rate (a sampled-data run)")
    if args.seed is not None and args.noise is None:
        raise TBGInputError("--seed needs --noise")
    if args.noise is not None:
        if args.controller != "tbg" or args.sampled_law == "naive":
            raise TBGInputError("--noise runs the tbg controller's sampled-data law only")
        noise = (
            nonnegative_float(args.noise[0], "--noise SIGMA_XY"),
            nonnegative_float(args.noise[1], "--noise SIGMA_THETA"),
        )
        tb = ctrl.timebase
        assert tb is not None
        ctrl = TBGRobotController(tb.tf, tb.beta, ctrl.goal, noise=noise)
    run = simulate(
        ctrl,
        start,
        t_end=t_end,
        dt=args.dt,
        rate=args.rate,
        sampled_law=None if noise is not None else args.sampled_law,
        noise=noise,
        seed=args.seed,
    )
    if out is None:
        sys.stdout.write(run.to_csv())
    elif out.suffix.lower() == ".json":
        run.to_json(out)
    else:
        run.to_csv(out)
    if plot is not None:
        run.plot(plot)
    return 0
