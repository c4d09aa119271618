"""``tbg plan``: the shortest tf that respects speed and wheel limits."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from .._validate import open_unit
from ..errors import TBGInputError
from ..io import input_file
from ..robot.planning import LOOKUP_MIN_RES, atlas_is_fine
from ._common import pose_arg, pose_of, positive, start_of, warn

if TYPE_CHECKING:
    from ..analysis.atlas import Atlas

NAME = "plan"
HELP = "the shortest tf that respects speed and wheel limits"
#: plan()'s parameter names -> the flags that set them (for its messages)
PARAM_FLAGS = {
    "omega_max": "--w-max",
    "wheel_speed_max": "--wheel-max",
    "wheel_radius": "--wheel-radius",
    "beta": "--beta",
    "start": "--start",
    "goal": "--goal",
}
LIMIT_FLAGS = ("v_max", "w_max", "a_max", "alpha_max", "wheel_max")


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
        help="look the peaks up in an atlas from `tbg atlas` (same beta) where it is good to 1%% "
        f"(an atlas of --res {LOOKUP_MIN_RES} or more; a coarser one is not used)",
    )
    p.add_argument("--json", action="store_true", help="print a JSON object")


def run(args: argparse.Namespace) -> int:
    import json

    from ..robot.planning import plan

    start = start_of(args)
    goal = pose_of(args, "--goal") or (0.0, 0.0, 0.0)
    open_unit(args.beta, "--beta")
    limits = {k: positive(args, k) for k in (*LIMIT_FLAGS, "wheel_radius", "track")}
    if not any(limits[k] is not None for k in LIMIT_FLAGS):
        raise TBGInputError("give at least one limit: --v-max, --w-max, --a-max, --alpha-max "
                            "or --wheel-max")  # fmt: skip
    geometry = (limits["wheel_radius"] is not None, limits["track"] is not None)
    if limits["wheel_max"] is not None and not all(geometry):
        raise TBGInputError("--wheel-max needs --wheel-radius and --track")
    if limits["wheel_max"] is None and any(geometry):
        raise TBGInputError("--wheel-radius and --track are for --wheel-max; give it too")
    atlas = None if args.atlas is None else _atlas(args.atlas)
    if atlas is not None:
        if abs(atlas.beta - args.beta) > 1e-12:
            raise TBGInputError(
                f"--atlas {args.atlas!r} is for beta = {atlas.beta:g}, not --beta {args.beta:g}; "
                f"write one with `tbg atlas --beta {args.beta:g} --out DIR`"
            )
        if not atlas_is_fine(atlas):
            n = min(atlas.peak_v.shape)
            warn(
                f"--atlas {args.atlas!r} has {n} points per axis, fewer than the "
                f"{LOOKUP_MIN_RES} at which its look-up is good to 1%; the run is integrated "
                f"instead (write one with `tbg atlas --res {LOOKUP_MIN_RES}`)"
            )
            atlas = None
    res = plan(
        start,
        goal,
        args.beta,
        v_max=limits["v_max"],
        omega_max=limits["w_max"],
        a_max=limits["a_max"],
        alpha_max=limits["alpha_max"],
        wheel_speed_max=limits["wheel_max"],
        wheel_radius=limits["wheel_radius"],
        track=limits["track"],
        atlas=atlas,
    )
    if args.json:
        print(json.dumps(res.as_dict()))
    else:
        d = res.as_dict()
        src = "; peaks from the atlas" if res.method == "atlas" else ""
        print(f"tf = {res.tf:.6g} s (binding: {_flag(res.binding)}{src})")
        for k in ("peak_v", "peak_omega", "peak_accel", "peak_alpha", "peak_wheel"):
            if d[k] is not None:
                print(f"  {k} = {d[k]:.6g}")
    return 0


def _atlas(path: str) -> Atlas:
    """``--atlas``: an atlas.npz of ``tbg atlas``, or one line naming the flag (what else a
    file is, a CSV or a pickle, is not loaded: numpy's advice to load pickles is no help)."""
    import zipfile

    from ..analysis.atlas import load_npz

    src = input_file(path, "--atlas")
    wanted = "write one with `tbg atlas --out DIR`: DIR/atlas.npz"
    if not zipfile.is_zipfile(src):
        raise TBGInputError(f"--atlas {path!r} is not an atlas file (not a .npz; {wanted})")
    try:
        return load_npz(src)
    except TBGInputError as exc:
        said = str(exc)
        for prefix in (f"cannot read atlas {str(src)!r}: ", f"{str(src)!r} is not an atlas: "):
            said = said.removeprefix(prefix)
        if "pickle" in said.lower():
            said = "it holds Python objects, not arrays"
        raise TBGInputError(f"--atlas {path!r} is not an atlas file ({said}; {wanted})") from None


def _flag(param: str) -> str:
    return PARAM_FLAGS.get(param, "--" + param.replace("_", "-"))
