"""``tbg fleet``: robots that arrive together, with the space-time clearance check."""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from ..errors import TBGInputError
from ..plant import DifferentialDrive
from ..robot.limits import Limits
from ._common import (
    add_budget_options,
    check_budget,
    gif_frames,
    given,
    output_folder,
    table_number,
    table_rows,
    tf_of,
)
from .animate import BYTES_PER_FRAME, FPS_MAX, SECONDS_PER_FRAME

NAME = "fleet"
HELP = "plan robots that arrive together and check their clearance in space-time"
COLUMNS = ("id", "x", "y", "theta", "goal_x", "goal_y", "goal_theta")
#: Files written into --out (an existing folder keeps its other files).
OUTPUTS = ("schedule.csv", "runs.csv", "clearance.csv", "fleet.png", "fleet.gif")
#: Estimated cost of one row of runs.csv (the poses, commands and CSV text of it): bytes
#: and seconds (on a loaded 2-core machine); the GIF's frames cost what ``tbg animate``'s do.
BYTES_PER_ROW = 700
SECONDS_PER_ROW = 3e-5


def add_limit_arguments(p: argparse.ArgumentParser) -> None:
    """The limit flags of ``tbg plan``."""
    p.add_argument("--v-max", type=float, dest="v_max", help="largest |v| [m/s]")
    p.add_argument("--w-max", type=float, dest="w_max", help="largest |omega| [rad/s]")
    p.add_argument("--a-max", type=float, dest="a_max", help="largest |dv/dt| [m/s^2]")
    p.add_argument(
        "--alpha-max", type=float, dest="alpha_max", help="largest |d omega/dt| [rad/s^2]"
    )
    p.add_argument("--wheel-max", type=float, dest="wheel_max", help="largest wheel speed [rad/s]")
    p.add_argument("--wheel-radius", type=float, dest="wheel_radius", help="wheel radius [m]")
    p.add_argument("--track", type=float, help="wheel track [m]")


def limits_from_args(args: argparse.Namespace) -> tuple[Limits | None, DifferentialDrive | None]:
    """``Limits`` and ``DifferentialDrive`` of the limit flags, errors naming the flag."""
    flags = {
        "v_max": "--v-max",
        "w_max": "--w-max",
        "a_max": "--a-max",
        "alpha_max": "--alpha-max",
        "wheel_max": "--wheel-max",
        "wheel_radius": "--wheel-radius",
        "track": "--track",
    }
    for key, flag in flags.items():
        val = getattr(args, key)
        if val is not None and not (math.isfinite(val) and val > 0.0):
            raise TBGInputError(f"{flag} must be finite and > 0, got {val!r}")
    robot = None
    if (args.wheel_radius is None) != (args.track is None):
        raise TBGInputError("--wheel-radius and --track go together")
    if args.wheel_radius is not None:
        robot = DifferentialDrive(args.wheel_radius, args.track)
    if args.wheel_max is not None and robot is None:
        raise TBGInputError("--wheel-max needs --wheel-radius and --track")
    given = {
        "v_max": args.v_max,
        "omega_max": args.w_max,
        "a_max": args.a_max,
        "alpha_max": args.alpha_max,
        "wheel_speed_max": args.wheel_max,
    }
    if all(v is None for v in given.values()):
        return None, robot
    return Limits(**given), robot


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robots", required=True, metavar="FILE.csv", help="CSV: " + ",".join(COLUMNS))
    p.add_argument(
        "--t-arrive",
        type=float,
        dest="t_arrive",
        help="common arrival time [s] (default: the shortest feasible one; stretched if too short)",
    )
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument("--radius", type=float, required=True, help="robot radius [m]")
    add_limit_arguments(p)
    p.add_argument(
        "--resolve",
        action="store_true",
        help="if pairs conflict, reassign goals and retime robots (same arrival time)",
    )
    p.add_argument(
        "--keep-goals",
        action="store_true",
        dest="keep_goals",
        help="with --resolve: robots keep their goals (retime only: per-robot beta, start delay)",
    )
    p.add_argument(
        "--assignment",
        choices=("sum", "max"),
        default="sum",
        help="with --resolve: minimise the sum (default) or the largest of the shortest tf",
    )
    p.add_argument("--dt", type=float, help="runs.csv row step [s] (default T/200)")
    p.add_argument(
        "--fps", type=int, default=20, help=f"GIF frames per second, 1 to {FPS_MAX} (20)"
    )
    p.add_argument("--duration", type=float, default=5.0, help="GIF length [s] (5)")
    p.add_argument("--out", required=True, help="output folder (created; its parent must exist)")
    add_budget_options(p, rows=True, frames=True)


def read_robots(path: str) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Ids, starts (N, 3) and goals (N, 3) from a ``--robots`` CSV; bad rows name the row."""
    ids: list[str] = []
    rows: list[list[float]] = []
    for n, cells in table_rows(path, "--robots", COLUMNS):
        rid = cells[0].strip()
        if not rid:
            raise TBGInputError(f"--robots {path!r}: row {n} has an empty id")
        if rid in ids:
            raise TBGInputError(f"--robots {path!r}: row {n} repeats id {rid!r}")
        rows.append(
            [
                table_number(path, "--robots", n, c, t)
                for c, t in zip(COLUMNS[1:], cells[1:], strict=True)
            ]
        )
        ids.append(rid)
    if not rows:
        raise TBGInputError(f"--robots {path!r}: no robots")
    arr = np.asarray(rows, dtype=np.float64)
    return ids, arr[:, :3], arr[:, 3:]


def _text(header: tuple[str, ...], rows: list[list[Any]]) -> str:
    out = [",".join(header)]
    for r in rows:
        out.append(
            ",".join(repr(float(c)) if isinstance(c, float | np.floating) else str(c) for c in r)
        )
    return "\n".join(out) + "\n"


def run(args: argparse.Namespace) -> int:
    from ..analysis.fleet import plan_fleet
    from ..io import Outputs, write_text
    from ..viz.fleet import animate_fleet, plot_fleet

    if args.radius is None or not (math.isfinite(args.radius) and args.radius >= 0.0):
        raise TBGInputError(f"--radius must be finite and >= 0, got {args.radius!r}")
    if args.dt is not None and not args.dt > 0.0:
        raise TBGInputError(f"--dt must be > 0, got {args.dt!r}")
    if not 1 <= args.fps <= FPS_MAX:
        raise TBGInputError(
            f"--fps must be 1 to {FPS_MAX} (a GIF counts delays in 1/100 s), got {args.fps!r}"
        )
    if not args.duration > 0.0:
        raise TBGInputError(f"--duration must be > 0, got {args.duration!r}")
    if args.t_arrive is not None:
        tf_of(args, "--t-arrive")
    if not 0.0 < args.beta < 1.0:
        raise TBGInputError(f"--beta must lie in the open interval (0, 1), got {args.beta!r}")
    limits, robot = limits_from_args(args)
    if limits is None and args.t_arrive is None:
        raise TBGInputError("give --t-arrive or at least one limit (--v-max, --w-max, ...)")
    # before any work; the --robots file is never one of the files written in --out
    out = output_folder(args, "--out", inputs=[args.robots], names=OUTPUTS)
    frames = gif_frames(args.fps, args.duration)
    check_budget(
        args,
        f"--fps {args.fps} x --duration {args.duration:g}",
        frames=frames,
        memory=frames * BYTES_PER_FRAME,
        seconds=frames * SECONDS_PER_FRAME,
    )
    ids, starts, goals = read_robots(args.robots)
    fp = plan_fleet(
        starts,
        goals,
        args.beta,
        limits=limits,
        robots=robot,
        radius=args.radius,
        t_arrive=args.t_arrive,
        resolve=args.resolve,
        assignment=args.assignment,
        levers=("timing",) if args.keep_goals else ("assign", "timing"),
    )
    sched = [
        [
            ids[i],
            float(fp.tf[i]),
            float(fp.peaks["v_max"][i]),
            float(fp.peaks["omega_max"][i]),
            fp.binding[i],
        ]
        for i in range(fp.n)
    ]
    _check_rows(args, fp.n, fp.t_arrive)  # the arrival time is planned (milliseconds) first
    table = fp.table(args.dt)
    runs = [[ids[int(r[0])], *map(float, r[1:])] for r in table]
    c = fp.clearance
    order = np.argsort(c.min_distance, kind="stable")
    pairs = [
        [ids[int(c.pair_a[k])], ids[int(c.pair_b[k])], float(c.min_distance[k]), float(c.t_min[k])]
        for k in order
    ]
    import matplotlib.pyplot as plt

    with Outputs() as staged:  # all five files, or none of them
        folder = staged.folder(out)
        header = ("id", "tf", "peak_v", "peak_omega", "binding")
        write_text(folder / "schedule.csv", _text(header, sched))
        write_text(folder / "runs.csv", _text(("id", "t", "x", "y", "theta", "v", "omega"), runs))
        write_text(
            folder / "clearance.csv", _text(("id_a", "id_b", "min_distance", "t_min"), pairs)
        )
        fig = plot_fleet(fp, folder / "fleet.png")
        plt.close(fig)
        animate_fleet(fp, folder / "fleet.gif", fps=args.fps, duration=args.duration)
    stretched = f" (t_arrive {fp.t_requested:g} s stretched)" if fp.stretched else ""
    print(f"arrival at T = {fp.t_arrive:.6g} s{stretched}; {fp.n} robots")
    print(f"smallest distance {c.smallest:.6g} m (threshold 2 radius = {c.threshold:g} m)")
    if fp.clear:
        print("clear: no two robots come closer than 2 radius")
    else:
        print(f"NOT clear: {len(c.conflicts)} conflicting pairs, {len(c.undecided)} undecided")
        for cf in c.conflicts[:10]:
            print(
                f"  {ids[int(cf['a'])]} - {ids[int(cf['b'])]}: {cf['min_distance']:.4g} m at "
                f"t = {cf['t_min']:.4g} s (closer than 2 radius from {cf['t_first']:.4g} to "
                f"{cf['t_last']:.4g} s)"
            )
    if fp.resolution:
        res = fp.resolution
        print(f"resolution: applied {res['applied']!r}; clear: {res['clear']}")
        for step in res["tried"]:
            print(f"  tried {step['step']}: clear {step['clear']}, {step['conflicts']} conflicts")
        for i in range(fp.n):
            if fp.delay[i] > 0.0 or fp.beta[i] != args.beta:
                print(
                    f"  {ids[i]}: beta {fp.beta[i]:g}, starts at t = {fp.delay[i]:.6g} s "
                    f"(run of {fp.tf[i]:.6g} s)"
                )
            if fp.assignment[i] != i:
                print(f"  {ids[i]}: goal of {ids[int(fp.assignment[i])]}")
    return 0


def _check_rows(args: argparse.Namespace, robots: int, t_arrive: float) -> None:
    """runs.csv's rows (``robots`` x ``T / dt``, ``T`` the planned arrival time in s) held
    to the budget before any row is computed."""
    step = t_arrive / 200.0 if args.dt is None else float(args.dt)
    rows = robots * (t_arrive / step + 2.0)
    if not math.isfinite(rows):
        rows = math.inf
    typed = f"--dt {args.dt:g}" if given(args, "--dt") else "the default --dt (T/200)"
    check_budget(
        args,
        f"{typed} over T = {t_arrive:.6g} s for {robots} robots",
        rows=rows,
        memory=rows * BYTES_PER_ROW,
        seconds=rows * SECONDS_PER_ROW,
    )
