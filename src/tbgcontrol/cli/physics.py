"""``tbg physics``: one closed-loop run on the PyBullet bench (extra ``physics``)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING, Any

from .._validate import finite_float, nonnegative_float, open_unit, positive_float, seed_value
from ..errors import TBGInputError
from ..io import Outputs, write_text
from ..timebase import TF_MAX
from ._common import add_budget_options, check_budget, output_folder, pose_arg, progress

if TYPE_CHECKING:
    from ..controllers import Controller
    from ..physics.robots import RobotSpec
    from ..robot.skid import SkidSteerController

#: wall-clock seconds per simulated second, for the --max-time estimate (1 kHz physics; the
#: Husky, the slower of the robots, ran at about 0.25 on a 2-core machine)
SECONDS_PER_SIM_SECOND = 0.5
#: the figure's and summary's files in --out
NAMES = ("run.csv", "run.png", "summary.json")
#: the skid-steer loops: only on a robot with more than one driven wheel a side
SKID_CONTROLLERS = ("tbg-skid", "tbg-skid-learn")
#: the TBG loops of the bench (every other law but ``dock`` is a baseline given the budget)
TBG_LOOPS = ("tbg", "tbg-robot", *SKID_CONTROLLERS)
#: summary.json's key for the time, relative to the run's tf (s), after which the robot
#: stays within 1 cm and 1 deg of the goal (RunResult.summary's ``"arrival"``; stdout's
#: "arrival" is the run's tf itself)
SETTLED_KEY = "within_1cm_1deg_from_tf_s"

NAME = "physics"
HELP = "one closed-loop run on the physics bench (PyBullet): CSV, figure, summary"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        required=True,
        help="diffbot (two wheels + caster), husky, or husky-servo (a yaw-rate loop in its driver)",
    )
    pose_arg(p, "--start", True, "start pose of the axle centre: x [m], y [m], theta [rad]")
    pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--tf", type=float, required=True, help="arrival time [s]")
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument("--rate", type=float, required=True, help="control rate [Hz], divides 1000")
    p.add_argument(
        "--latency",
        type=int,
        default=0,
        help="actuator delay [ticks] (declared); below the run's tf times --rate",
    )
    p.add_argument(
        "--noise",
        nargs=2,
        type=float,
        metavar=("SIGMA_XY", "SIGMA_THETA"),
        help="Gaussian pose noise [m, rad] (declared to the tbg controller)",
    )
    p.add_argument("--seed", type=int, help="seed of the --noise draws")
    p.add_argument(
        "--controller",
        help="tbg (the default on a two-wheel robot), tbg-skid (a skid steer's no-slip point "
        "and turn, calibrated on the bench first), tbg-skid-learn (the same learned on-line "
        "from the run's poses: the default on a skid steer), dock (law (19) composed for "
        "docking, planned for the robot's limits), or a baseline (aicardi, polar, ...) with "
        "the same time budget",
    )
    p.add_argument(
        "--odometry",
        action="store_true",
        help="give the TBG loops (tbg, tbg-skid, tbg-skid-learn) the measured wheel speeds "
        "(tbg-skid-learn on a yaw-servo robot always gets them)",
    )
    p.add_argument("--out", required=True, help="output folder: run.csv, run.png, summary.json")
    add_budget_options(p, rows=False)


def run(args: argparse.Namespace) -> int:
    from ..physics.robots import SKID_STEER_ROBOTS, check_robot_name, robot_spec

    # the robot's name and drive without building its spec (the Husky's needs PyBullet)
    skid_steer = check_robot_name(args.robot) in SKID_STEER_ROBOTS
    if args.controller in SKID_CONTROLLERS and not skid_steer:
        skids = ", ".join(SKID_STEER_ROBOTS)
        raise TBGInputError(
            f"--controller {args.controller} is for a skid-steer robot ({skids}); --robot "
            f"{args.robot} drives on two wheels: use tbg or a baseline"
        )
    start = tuple(finite_float(a, "--start") for a in args.start)
    goal = (
        (0.0, 0.0, 0.0)
        if args.goal is None
        else tuple(finite_float(a, "--goal") for a in args.goal)
    )
    tf = positive_float(args.tf, "--tf")
    beta = open_unit(args.beta, "--beta")
    rate = positive_float(args.rate, "--rate")
    if not 1.0 <= rate <= 1000.0 or abs(1000.0 / rate - round(1000.0 / rate)) > 1e-9:
        raise TBGInputError(
            f"--rate must lie in [1, 1000] Hz and divide the 1000 Hz physics rate, got "
            f"{args.rate!r}"
        )
    if args.latency < 0:
        raise TBGInputError(f"--latency must be >= 0 ticks, got {args.latency!r}")
    noise = None
    if args.noise is not None:
        noise = (
            nonnegative_float(args.noise[0], "--noise SIGMA_XY"),
            nonnegative_float(args.noise[1], "--noise SIGMA_THETA"),
        )
    seed_value(args.seed, "--seed")
    if args.seed is not None and noise is None:
        raise TBGInputError("--seed needs --noise")
    if math.hypot(start[0] - goal[0], start[1] - goal[1]) == 0.0 and (
        math.remainder(start[2] - goal[2], 2.0 * math.pi) == 0.0
    ):
        raise TBGInputError(
            f"--start {' '.join(map(str, args.start))} is the --goal: nothing to drive"
        )
    out = output_folder(args, "--out", names=NAMES)
    import importlib.util

    if importlib.util.find_spec("pybullet") is None:  # the core never imports the extra
        raise TBGInputError("tbg physics needs PyBullet: pip install 'tbgcontrol[physics]'")
    spec = robot_spec(args.robot)
    if args.controller is None:  # the TBG loop made for the robot's drive
        args.controller = "tbg-skid-learn" if spec.skid_steer else "tbg"
    run_tf = _run_tf(args, spec, start, goal, tf, beta)
    _check_latency(args, rate, tf, run_tf)
    sim_s = run_tf + 1.0  # and the second after
    check_budget(
        args,
        f"--tf {args.tf:g} from --start to --goal (with the robot's limits {sim_s:.4g} s of "
        "physics)",
        seconds=sim_s * SECONDS_PER_SIM_SECOND,
    )
    import warnings

    from ..physics.bench import Bench
    from ..physics.calibrate import calibrate_skid
    from ..physics.figure import run_figure
    from ..physics.laws import bench_controller, reads_wheels
    from ..robot import LimitWarning
    from ..robot.skid import SkidSteerController

    skid = args.controller == "tbg-skid"
    if not skid:
        ctl = _controller(args, spec, start, goal, tf, beta, rate, noise)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LimitWarning)
        samples = math.floor(sim_s * rate + 1e-9) + 1
        with Bench(spec) as bench, progress(args, samples, "samples", "physics") as bar:
            if skid:  # the robot's no-slip point and turn on this floor, then the run
                ctl = bench_controller(
                    args.controller, spec, start, goal, tf, beta, rate=rate,
                    latency=args.latency, noise=noise, skid=calibrate_skid(bench),
                )  # fmt: skip
            res = bench.run(
                ctl,
                start,
                rate,
                goal=goal,
                latency=args.latency,
                noise=noise,
                seed=args.seed,
                t_end=run_tf,
                odometry=reads_wheels(args.controller, spec, args.odometry),
                progress=bar,
            )
    for w in caught:
        print(f"tbg: warning: {w.message}", file=sys.stderr)
    fig = run_figure(res, spec.track, f"{args.controller} on {spec.name}, {rate:g} Hz")
    summary = res.summary()
    planned = float(res.extra.get("tf_planned", res.tf))
    skid_info: dict[str, Any] = {}
    if isinstance(ctl, SkidSteerController):
        skid_info = {
            "skid_model": {
                "offset": ctl.offset,
                "turn_gain": ctl.turn_gain,
                "learned": ctl.learn_offset or ctl.learn_gain,
                "model_updates": ctl.model_updates,
                "replans": ctl.replans,
            }
        }
    info = {
        "units": {
            "start, goal": "m, m, rad",
            f"tf, tf_planned, {SETTLED_KEY}": "s",
            "rate": "Hz",
            "latency": "ticks",
            "pos_*": "mm",
            "head_*": "deg",
            "peak_wheel": "rad/s",
            "tip": "deg",
        },
        "robot": spec.name,
        "controller": args.controller,
        "start": start,
        "goal": goal,
        "tf": res.tf,
        "tf_planned": planned,
        "beta": beta,
        "rate": rate,
        "latency": args.latency,
        "noise": noise,
        "seed": args.seed,
        **{
            (SETTLED_KEY if k == "arrival" else k): (v if math.isfinite(v) else None)
            for k, v in summary.items()
        },
        "stats": res.extra.get("stats"),
        **skid_info,
    }
    with Outputs() as staged:  # the three files, or none of them
        folder = staged.folder(out)
        res.write_csv(folder / "run.csv")
        fig.savefig(folder / "run.png", dpi=110)
        write_text(folder / "summary.json", json.dumps(info, indent=2) + "\n")
    when = f"arrival {res.tf:.2f} s" + (
        f" (planned {planned:.2f} s, then corrected)" if res.tf > planned + 1e-9 else ""
    )
    if skid_info:
        m = skid_info["skid_model"]
        when += f"; skid model offset {m['offset']:.3f} m, turn gain {m['turn_gain']:.3f}" + (
            f" (learned, {m['model_updates']} model changes)" if m["learned"] else ""
        )
    print(
        f"{spec.name} {args.controller}: {when}; at tf+2 periods {summary['pos_tf2']:.3f} mm "
        f"{summary['head_tf2']:.3f} deg; at tf+1 s {summary['pos_end']:.3f} mm "
        f"{summary['head_end']:.3f} deg; within 1 cm/1 deg from tf{summary['arrival']:+.2f} s; "
        f"peak wheel {summary['peak_wheel']:.2f} rad/s; tip {summary['tip']:.2f} deg"
    )
    return 0


def _pose_text(pose: tuple[float, ...]) -> str:
    """A pose as the user would type it: ``-2 1 0``."""
    return " ".join(f"{c:g}" for c in pose)


def _run_tf(
    args: argparse.Namespace,
    spec: RobotSpec,
    start: tuple[float, ...],
    goal: tuple[float, ...],
    tf: float,
    beta: float,
) -> float:
    """The run's tf (s): ``--tf`` stretched to the robot's limits, as the TBG loop stretches
    it (:func:`tbgcontrol.physics.laws.time_budget`).

    Raises
    ------
    TBGInputError
        Naming ``--goal`` and ``--start`` when they are too far apart for the robot's limits
        in the time a run accepts, ``--beta`` when no tf respects the limits at that beta.
    """
    from ..physics.laws import time_budget

    try:
        return time_budget(spec, start, goal, tf, beta)
    except TBGInputError as exc:
        said = str(exc)
        if "beyond the" in said or "too far" in said:
            r0 = math.hypot(start[0] - goal[0], start[1] - goal[1])
            raise TBGInputError(
                f"--goal {_pose_text(goal)} is too far from --start {_pose_text(start)} "
                f"({r0:.3g} m) for {spec.name}: under its wheel and acceleration limits the "
                f"shortest arrival is beyond the {TF_MAX:g} s a run accepts; choose a "
                "--goal nearer the --start"
            ) from None
        if "no tf respects it" in said:
            raise TBGInputError(
                f"--beta {args.beta:g}: {spec.name}'s acceleration limits cannot be met by law "
                "(19) at this beta (its acceleration is unbounded); use --beta >= 0.5 (>= "
                "0.75 from a start facing sideways to the goal)"
            ) from None
        raise


def _check_latency(args: argparse.Namespace, rate: float, tf: float, run_tf: float) -> None:
    """Refuse a ``--latency`` of at least the run's tf: its first command would reach the
    motors at or after the arrival time (the robot would not move before it)."""
    delay = args.latency / rate
    if delay < run_tf:
        return
    most = max(math.ceil(run_tf * rate) - 1, 0)
    which = (
        f"--tf {tf:g} stretched to the robot's limits" if run_tf > tf * (1.0 + 1e-12) else "--tf"
    )
    raise TBGInputError(
        f"--latency {args.latency} ticks at --rate {rate:g} Hz is {delay:.4g} s, not less than "
        f"the run's tf of {run_tf:.4g} s ({which}): no command would reach the motors before "
        f"the arrival time; --latency must be below tf x rate, at most {most} ticks here"
    )


def _controller(
    args: argparse.Namespace,
    spec: RobotSpec,
    start: tuple[float, ...],
    goal: tuple[float, ...],
    tf: float,
    beta: float,
    rate: float,
    noise: tuple[float, float] | None,
) -> Controller | SkidSteerController:
    """The law named by ``--controller`` for one bench run (all but ``tbg-skid``, which is
    built after the bench's calibration).

    ``dock`` is :class:`~tbgcontrol.robot.docking.DockingController` given ``--tf`` and the
    robot's geometry and limits (with the bench's headroom, which the TBG loop plans with),
    so that it stretches ``tf`` to them as the TBG loop does; the TBG loops and the
    baselines are :func:`tbgcontrol.physics.laws.bench_controller`'s.

    Raises
    ------
    TBGInputError
        Naming ``--controller`` when a baseline cannot be given the time budget from this
        start (it does not settle within 1% of the start distance of the goal).
    """
    from ..physics.laws import HEADROOM, bench_controller

    law = str(args.controller)
    if law == "dock":
        from ..plant import DifferentialDrive
        from ..robot.docking import DockingController

        return DockingController(
            tf,
            beta,
            goal,
            limits=spec.limits().scaled(HEADROOM),
            robot=DifferentialDrive(spec.wheel_radius, spec.track),
        )
    try:
        return bench_controller(
            law, spec, start, goal, tf, beta, rate=rate, latency=args.latency, noise=noise
        )
    except TBGInputError as exc:
        if law in TBG_LOOPS or "does not reach" not in str(exc):
            raise
        raise TBGInputError(
            f"--controller {law} cannot be given the time budget from --start "
            f"{_pose_text(start)} to --goal {_pose_text(goal)}: on the ideal unicycle this law "
            "does not settle within 1% of the start distance of the goal, so no scaling of "
            "its gains makes it arrive by --tf; try another --controller (tbg, dock, or "
            "another baseline) or another --start"
        ) from None
