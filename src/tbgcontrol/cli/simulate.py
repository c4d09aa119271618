"""``tbg simulate``: simulate one closed-loop run."""

from __future__ import annotations

import argparse
import math
import sys

from .._validate import nonnegative_float, seed_value
from ..errors import TBGInputError
from ..io import Outputs
from ._common import (
    add_budget_options,
    add_run_options,
    check_budget,
    check_distinct,
    controller_from_args,
    given,
    integration_seconds,
    output_file,
    positive,
    start_of,
)

NAME = "simulate"
HELP = "simulate one closed-loop run"
PARAM_FLAGS = {"sigma_xy": "--noise", "sigma_theta": "--noise", "start": "--start"}

#: Estimated cost of one output row of a continuous run (memory: arrays, the CSV text and
#: the law's temporaries; time on a loaded 2-core machine), and of one sample of a
#: sampled-data run (a Python step of the sampled law).
BYTES_PER_ROW = 700
SECONDS_PER_ROW = 3e-5
SECONDS_PER_SAMPLE = 6e-4


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_run_options(p)
    for action in p._actions:
        if action.dest == "dt":
            action.help = (
                "output step [s] (default tf/1000, or t-end/1000 without tf; with --rate the "
                "rows are the sample instants, plus every DT if given)"
            )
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
    p.add_argument(
        "--out", help="trajectory file: .csv or .json (default: CSV on stdout); see --force"
    )
    p.add_argument("--plot", help="figure file: .png, .svg or .pdf")
    add_budget_options(p)


def run(args: argparse.Namespace) -> int:
    from ..robot.loop import TBGRobotController
    from ..simulation import simulate

    start = start_of(args)
    dt = positive(args, "dt")
    rate = positive(args, "rate")
    seed_value(args.seed, "--seed")
    if args.seed is not None and args.noise is None:
        raise TBGInputError("--seed needs --noise")
    if rate is None:
        for flag in ("--sampled-law", "--noise"):
            if given(args, flag):
                raise TBGInputError(f"{flag} needs --rate (a sampled-data run)")
    ctrl, t_end = controller_from_args(args)
    out = output_file(args, "--out", (".csv", ".json"))
    plot = output_file(args, "--plot", (".png", ".svg", ".pdf"))
    check_distinct(("--out", out), ("--plot", plot))
    _check_budget(args, ctrl.timebase.tf if ctrl.timebase else None, t_end, dt, rate)
    noise = None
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
    result = simulate(
        ctrl,
        start,
        t_end=t_end,
        dt=dt,
        rate=rate,
        sampled_law=None if noise is not None else args.sampled_law,
        noise=noise,
        seed=args.seed,
    )
    text = result.to_csv() if out is None else ""
    with Outputs() as staged:
        if out is not None and out.suffix.lower() == ".json":
            result.to_json(staged.file(out))
        elif out is not None:
            result.to_csv(staged.file(out))
        if plot is not None:
            result.plot(staged.file(plot))
    sys.stdout.write(text)
    return 0


def _check_budget(
    args: argparse.Namespace, tf: float | None, t_end: float, dt: float | None, rate: float | None
) -> None:
    """Rows (and samples) from the arguments, before anything is computed."""
    sizes = (("--t-end", "t_end"), ("--dt", "dt"), ("--rate", "rate"))
    typed = [f"{f} {getattr(args, d):g}" for f, d in sizes if given(args, f)]
    cause = " with ".join(typed) or "the run"
    rows = 0.0
    seconds = 0.0
    if rate is not None:
        samples = t_end * rate + 2.0
        rows = samples + (t_end / dt + 1.0 if dt is not None else 0.0)
        seconds = samples * SECONDS_PER_SAMPLE + rows * SECONDS_PER_ROW
    else:
        step = dt if dt is not None else (tf if tf is not None else t_end) / 1000.0
        if not step > 0.0:
            raise TBGInputError(f"--t-end {t_end:g} is too short: its output step underflows")
        rows = t_end / step + 3.0
        seconds = rows * SECONDS_PER_ROW + integration_seconds(args.controller, t_end)
    if not math.isfinite(rows):
        rows = math.inf
    check_budget(args, cause, rows=rows, memory=rows * BYTES_PER_ROW, seconds=seconds)
