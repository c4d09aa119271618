"""``tbg plan``: the shortest tf that respects speed and wheel limits."""

from __future__ import annotations

import argparse

from ._common import pose_arg

NAME = "plan"
HELP = "the shortest tf that respects speed and wheel limits"


def add_arguments(p: argparse.ArgumentParser) -> None:
    pose_arg(p, "--start", True, "start pose: x [m], y [m], theta [rad]")
    pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument("--v-max", type=float, dest="v_max", help="largest |v| [m/s]")
    p.add_argument("--w-max", type=float, dest="w_max", help="largest |omega| [rad/s]")
    p.add_argument("--a-max", type=float, dest="a_max", help="largest |dv/dt| [m/s^2]")
    p.add_argument(
        "--alpha-max", type=float, dest="alpha_max", help="largest |d omega/dt| [rad/s^2]"
    )
    p.add_argument("--wheel-max", type=float, dest="wheel_max", help="largest wheel speed [rad/s]")
    p.add_argument("--wheel-radius", type=float, dest="wheel_radius", help="wheel radius [m]")
    p.add_argument("--track", type=float, help="wheel track [m]")
    p.add_argument(
        "--atlas",
        metavar="FILE.npz",
        help="look the peaks up in an atlas from `tbg atlas` (same beta) where it is good to 1%%",
    )
    p.add_argument("--json", action="store_true", help="print a JSON object")


def run(args: argparse.Namespace) -> int:
    import json

    from ..robot.planning import plan

    goal = tuple(args.goal) if args.goal is not None else (0.0, 0.0, 0.0)
    atlas = None
    if args.atlas is not None:
        from ..analysis.atlas import load_npz

        atlas = load_npz(args.atlas)
    res = plan(
        args.start,
        goal,
        args.beta,
        v_max=args.v_max,
        omega_max=args.w_max,
        a_max=args.a_max,
        alpha_max=args.alpha_max,
        wheel_speed_max=args.wheel_max,
        wheel_radius=args.wheel_radius,
        track=args.track,
        atlas=atlas,
    )
    if args.json:
        print(json.dumps(res.as_dict()))
    else:
        d = res.as_dict()
        src = "; peaks from the atlas" if res.method == "atlas" else ""
        print(f"tf = {res.tf:.6g} s (binding: {res.binding}{src})")
        for k in ("peak_v", "peak_omega", "peak_accel", "peak_alpha", "peak_wheel"):
            if d[k] is not None:
                print(f"  {k} = {d[k]:.6g}")
    return 0
