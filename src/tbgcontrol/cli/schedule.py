"""``tbg schedule``: visit waypoint poses at prescribed times, stopping at each."""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from ..errors import TBGInputError
from ._common import (
    add_budget_options,
    check_budget,
    output_file,
    pose_arg,
    table_number,
    table_rows,
)
from .fleet import add_limit_arguments, limits_from_args
from .simulate import BYTES_PER_ROW, SECONDS_PER_ROW, SECONDS_PER_SAMPLE

NAME = "schedule"
HELP = "visit waypoint poses at prescribed times (law (19) per segment, a stop at each)"
COLUMNS = ("t", "x", "y", "theta")
#: the limit flags (argparse dest, flag), for the messages
LIMIT_FLAGS = (
    ("v_max", "--v-max"),
    ("w_max", "--w-max"),
    ("a_max", "--a-max"),
    ("alpha_max", "--alpha-max"),
    ("wheel_max", "--wheel-max"),
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    pose_arg(p, "--start", True, "start pose at t = 0: x [m], y [m], theta [rad]")
    p.add_argument(
        "--waypoints", required=True, metavar="FILE.csv", help="CSV: t,x,y,theta (absolute t)"
    )
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    add_limit_arguments(p)
    p.add_argument("--rate", type=float, help="sampled-data run: zero-order hold at RATE Hz")
    p.add_argument("--dt", type=float, help="row step within a segment [s] (default tf/100)")
    p.add_argument(
        "--stretch",
        action="store_true",
        help="run an infeasible schedule at its earliest feasible times instead of failing",
    )
    p.add_argument("--out", required=True, help="output CSV: t,x,y,theta,v,omega")
    add_budget_options(p)


def read_waypoints(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Times (M,) and poses (M, 3) of a ``--waypoints`` CSV; bad rows name the row."""
    rows: list[list[float]] = []
    for n, cells in table_rows(path, "--waypoints", COLUMNS):
        vals = [
            table_number(path, "--waypoints", n, c, t) for c, t in zip(COLUMNS, cells, strict=True)
        ]
        if rows and vals[0] <= rows[-1][0]:
            raise TBGInputError(
                f"--waypoints {path!r}: row {n}: t = {vals[0]:g} s does not increase "
                f"(previous {rows[-1][0]:g} s)"
            )
        if vals[0] <= 0.0:
            raise TBGInputError(
                f"--waypoints {path!r}: row {n}: t = {vals[0]:g} s must be after the start (t = 0)"
            )
        rows.append(vals)
    if not rows:
        raise TBGInputError(f"--waypoints {path!r}: no waypoints")
    arr = np.asarray(rows, dtype=np.float64)
    return arr[:, 0], arr[:, 1:]


def run(args: argparse.Namespace) -> int:
    from ..analysis.schedule import plan_schedule
    from ..io import write_csv

    if not 0.0 < args.beta < 1.0:
        raise TBGInputError(f"--beta must lie in the open interval (0, 1), got {args.beta!r}")
    if args.rate is not None and not args.rate > 0.0:
        raise TBGInputError(f"--rate must be > 0, got {args.rate!r}")
    if args.dt is not None and not args.dt > 0.0:
        raise TBGInputError(f"--dt must be > 0, got {args.dt!r}")
    if args.rate is not None and args.dt is not None:
        raise TBGInputError("give --rate or --dt, not both")
    limits, robot = limits_from_args(args)
    times, wps = read_waypoints(args.waypoints)  # its errors first: it is small
    # never the --waypoints file, even with --force; an existing file only with --force
    out = output_file(args, "--out", (".csv",), inputs=[args.waypoints])
    assert out is not None
    _check_budget(args, float(times[-1]), times.size)
    sched = plan_schedule(
        args.start, wps, times, args.beta, limits=limits, robot=robot, stretch=args.stretch
    )
    if not sched.feasible and not args.stretch:
        late = ", ".join(
            f"{k + 1}: {t:.6g} s" for k, t in enumerate(sched.earliest) if t > times[k]
        )
        limits_typed = " ".join(
            f"{f} {getattr(args, d):g}" for d, f in LIMIT_FLAGS if getattr(args, d) is not None
        )
        raise TBGInputError(
            f"--waypoints {args.waypoints!r}: its times (column t) are too early for "
            f"{limits_typed}; the earliest feasible times: "
            + ", ".join(f"{t:.6g}" for t in sched.earliest)
            + f" s (late waypoints {late}); give later times, or --stretch to run them"
        )
    if sched.stretched:
        _check_budget(args, float(sched.times[-1]), times.size)
    table = sched.run(rate=args.rate, dt=args.dt)
    write_csv(out, ("t", "x", "y", "theta", "v", "omega"), table)
    if sched.stretched:
        print(
            "tbg: warning: infeasible schedule run at its earliest feasible times: "
            + ", ".join(f"{t:.6g}" for t in sched.times)
            + " s",
            file=sys.stderr,
        )
    return 0


def _check_budget(args: argparse.Namespace, t_last: float, segments: int) -> None:
    """Rows (and samples) of the run from the arguments, before anything is computed: every
    ``1/--rate`` or ``--dt`` s from 0 to the last waypoint time ``t_last`` (s), plus one per
    waypoint; with the defaults, 101 a segment. (A stretched schedule is longer: its rows
    are checked again once it is planned.)"""
    if args.rate is not None:
        rows = t_last * args.rate + 2.0 * segments + 1.0
        seconds = rows * (SECONDS_PER_SAMPLE + SECONDS_PER_ROW)
        cause = f"--rate {args.rate:g} Hz up to the last waypoint time {t_last:g} s"
    elif args.dt is not None:
        rows = t_last / args.dt + 2.0 * segments + 1.0
        seconds = rows * SECONDS_PER_ROW
        cause = f"--dt {args.dt:g} up to the last waypoint time {t_last:g} s"
    else:
        return  # 100 rows a segment: the --waypoints file's size, read already
    if not math.isfinite(rows):
        rows = math.inf
    check_budget(args, cause, rows=rows, memory=rows * BYTES_PER_ROW, seconds=seconds)
