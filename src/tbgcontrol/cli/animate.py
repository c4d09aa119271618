"""``tbg animate``: write an animated GIF of a run or a paper figure."""

from __future__ import annotations

import argparse

from .._validate import positive_float
from ..controllers import CONTROLLERS
from ..errors import TBGInputError
from ..paper.reproduce import figure_runs
from ._common import check_out, controller_from_args, pose_arg

NAME = "animate"
HELP = "write an animated GIF of a run or a paper figure"


def add_arguments(p: argparse.ArgumentParser) -> None:
    pose_arg(p, "--start", False, "start pose: x [m], y [m], theta [rad]")
    pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--controller", default="tbg", help="law: " + ", ".join(sorted(CONTROLLERS)))
    p.add_argument("--tf", type=float, help="arrival time [s] (tbg)")
    p.add_argument("--beta", type=float, help="TBG power parameter in (0, 1) (tbg)")
    p.add_argument("--dt", type=float, help="simulation output step [s]")
    p.add_argument("--t-end", type=float, dest="t_end", help="last time [s] (default tf)")
    p.add_argument(
        "--figure",
        type=int,
        choices=(7, 8, 9, 11),
        help="animate all runs of a paper experiment instead of --start",
    )
    p.add_argument("--fps", type=int, default=25, help="frames per second (default 25)")
    p.add_argument("--duration", type=float, default=4.0, help="GIF length [s] (default 4)")
    p.add_argument("--out", required=True, help="output .gif")


def run(args: argparse.Namespace) -> int:
    from ..simulation import simulate
    from ..viz.animation import animate_runs

    out = check_out(args.out, (".gif",), "--out")
    assert out is not None
    if args.fps <= 0:
        raise TBGInputError(f"--fps must be > 0, got {args.fps}")
    positive_float(args.duration, "--duration")
    if (args.figure is None) == (args.start is None):
        raise TBGInputError("give exactly one of --start and --figure")
    if args.figure is not None:
        runs, title = figure_runs(args.figure)
    else:
        ctrl, t_end = controller_from_args(args)
        runs = [simulate(ctrl, args.start, t_end=t_end, dt=args.dt)]
        title = f"{ctrl.name} from {tuple(args.start)}"
    animate_runs(runs, out, fps=args.fps, duration=args.duration, title=title)
    return 0
