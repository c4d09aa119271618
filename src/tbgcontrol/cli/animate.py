"""``tbg animate``: write an animated GIF of a run or a paper figure."""

from __future__ import annotations

import argparse

from ..controllers import CONTROLLERS
from ..errors import TBGInputError
from ..io import Outputs
from ._common import (
    add_budget_options,
    check_budget,
    controller_from_args,
    gif_frames,
    given,
    integration_seconds,
    not_with,
    output_file,
    pose_arg,
    positive,
    progress,
    start_of,
)

NAME = "animate"
HELP = "write an animated GIF of a run or a paper figure"
#: A GIF counts frame delays in 1/100 s and viewers slow delays under 2/100 s down to
#: 1/10 s: above 50 frames per second the GIF would play slower than asked, silently.
FPS_MAX = 50
#: Estimated cost of one frame (a 440 x 440 px, 64-colour image kept until the GIF is
#: written; matplotlib's draw on a loaded machine), plus a share per run drawn in it.
BYTES_PER_FRAME = 440 * 440 + 4096
SECONDS_PER_FRAME = 0.1
SECONDS_PER_RUN_FRAME = 0.01
BYTES_PER_ROW = 700


def add_arguments(p: argparse.ArgumentParser) -> None:
    pose_arg(p, "--start", False, "start pose: x [m], y [m], theta [rad]")
    pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--controller", default="tbg", help="law: " + ", ".join(sorted(CONTROLLERS)))
    p.add_argument("--tf", type=float, help="arrival time [s] (tbg)")
    p.add_argument("--beta", type=float, help="TBG power parameter in (0, 1) (tbg)")
    p.add_argument("--dt", type=float, help="simulation output step [s] (default tf/1000)")
    p.add_argument("--t-end", type=float, dest="t_end", help="last time [s] (default tf)")
    p.add_argument(
        "--figure",
        type=int,
        choices=(7, 8, 9, 11),
        help="animate all runs of a paper experiment instead of --start (then none of "
        "--goal, --controller, --tf, --beta, --dt, --t-end)",
    )
    p.add_argument(
        "--fps",
        type=int,
        default=25,
        help=f"frames per second, 1 to {FPS_MAX} (GIF delays are in 1/100 s) (default 25)",
    )
    p.add_argument("--duration", type=float, default=4.0, help="GIF length [s] (default 4)")
    p.add_argument("--out", required=True, help="output .gif (an existing one needs --force)")
    add_budget_options(p, rows=True, frames=True)


def run(args: argparse.Namespace) -> int:
    if (args.figure is None) == (args.start is None):
        raise TBGInputError("give exactly one of --start and --figure")
    if not 1 <= args.fps <= FPS_MAX:
        raise TBGInputError(
            f"--fps must be 1 to {FPS_MAX} (a GIF counts delays in 1/100 s), got {args.fps}"
        )
    duration = positive(args, "duration")
    assert duration is not None
    out = output_file(args, "--out", (".gif",))
    assert out is not None
    frames = gif_frames(args.fps, duration)
    if args.figure is not None:
        not_with(args, "--figure", "--goal", "--tf", "--beta", "--dt", "--t-end")
        if args.controller != "tbg":
            raise TBGInputError("--controller does not apply with --figure; leave it out")
        n_runs, rows = 10, 10 * 1001.0
    else:
        dt = positive(args, "dt")
        ctrl, t_end = controller_from_args(args)
        tb = ctrl.timebase
        step = dt if dt is not None else (tb.tf if tb is not None else t_end) / 1000.0
        n_runs, rows = 1, t_end / step + 3.0
        start = start_of(args)
    integrate = 0.0 if args.figure is not None else integration_seconds(args.controller, t_end)
    typed = [f"{f} {getattr(args, f[2:])}" for f in ("--fps", "--duration") if given(args, f)]
    check_budget(
        args,
        (" x ".join(typed) or f"--fps {args.fps} x --duration {duration:g}")
        + (f" with --t-end {args.t_end:g}" if integrate > 0.0 else ""),
        frames=frames,
        rows=rows,
        memory=frames * BYTES_PER_FRAME + rows * BYTES_PER_ROW,
        seconds=frames * (SECONDS_PER_FRAME + n_runs * SECONDS_PER_RUN_FRAME) + integrate,
    )
    from ..simulation import simulate
    from ..viz.animation import animate_runs

    if args.figure is not None:
        from ..paper.reproduce import figure_runs

        runs, title = figure_runs(args.figure)
    else:
        runs = [simulate(ctrl, start, t_end=t_end, dt=dt)]
        title = f"{ctrl.name} from {start}"
    with progress(args, frames, "frames", "animate") as bar, Outputs() as staged:
        animate_runs(
            runs, staged.file(out), fps=args.fps, duration=duration, title=title, progress=bar
        )
    return 0
