"""``tbg calibrate-skid``: a skid steer's no-slip point and turn gain, as ``tbg ros`` parameters.

Two sources: ``--robot`` drives the physics bench's robot (the one ``tbg ros-sim
plant:=physics`` simulates, with the same motor and floor options) through the calibration
pattern of :func:`tbgcontrol.physics.calibrate.calibrate_skid`; ``--drive`` fits
:func:`tbgcontrol.fit_skid_steer` to a drive recorded on a real robot. Either way it prints
one line of ``-p NAME:=VALUE`` arguments for ``tbg ros --ros-args``, so that
``tbg ros --ros-args $(tbg calibrate-skid --robot husky)`` runs the node in skid mode.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Iterator

import numpy as np

from .._validate import positive_float, text_float
from ..errors import TBGInputError
from ._common import add_budget_options, check_budget
from .physics import SECONDS_PER_SIM_SECOND

NAME = "calibrate-skid"
HELP = (
    "a skid steer's no-slip point and turn gain (physics bench robot or a recorded drive), "
    "printed as tbg ros parameters"
)
#: options of ``--robot`` only, and of ``--drive`` only
BENCH_ONLY = ("--max-torque", "--wheel-speed-max", "--friction", "--physics-hz", "--rate")
DRIVE_ONLY = ("--wheel-radius", "--track")
#: the columns of a recorded drive (those of ``tbg physics``'s run.csv)
DRIVE_COLUMNS = ("t", "x", "y", "theta", "wheel_right", "wheel_left")

EPILOG = (
    "prints one line of tbg ros parameters, e.g.\n"
    "  tbg ros --ros-args $(tbg calibrate-skid --robot husky)\n"
    "--robot: the bench robot of tbg ros-sim plant:=physics (same --max-torque,\n"
    "--wheel-speed-max, --friction, --physics-hz as its parameters), driven through a 13.5 s\n"
    "pattern; printed with its geometry and its wheel limits with the bench's 10% headroom.\n"
    "--drive: a CSV with columns " + ",".join(DRIVE_COLUMNS) + " (s, m, m, rad,\n"
    "rad/s, rad/s), a drive of the real robot with turns both ways, with --wheel-radius and\n"
    "--track (m, geometric). See docs/ros.md, section Skid steers."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``tbg calibrate-skid``."""
    from ..ros._params import SIM_ROBOTS

    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = EPILOG
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--robot", help=f"a bench robot: {', '.join(SIM_ROBOTS)}")
    src.add_argument("--drive", help="a recorded drive, CSV (see below)")
    p.add_argument("--max-torque", type=float, help="--robot: wheel motor torque limit [N*m]")
    p.add_argument(
        "--wheel-speed-max", type=float, help="--robot: motor driver wheel speed limit [rad/s]"
    )
    p.add_argument("--friction", type=float, help="--robot: ground friction (default 1)")
    p.add_argument("--physics-hz", type=float, help="--robot: physics rate [Hz] (default 1000)")
    p.add_argument(
        "--rate", type=float, help="--robot: rate of the pattern's commands [Hz] (default 50)"
    )
    p.add_argument("--wheel-radius", type=float, help="--drive: wheel radius [m]")
    p.add_argument("--track", type=float, help="--drive: distance between the wheels [m]")
    add_budget_options(p, rows=False)
    p.set_defaults(command="calibrate_skid")  # the module's name, for the dispatch in cli.main


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """The process's standard output (file descriptor 1) to /dev/null for a while: the
    physics engine prints its model loader's warnings there from C, and this command's
    output is meant for ``$(...)``."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no file descriptor 1 (an embedding that has none): nothing to guard
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def _get(args: argparse.Namespace, flag: str, default: float | None = None) -> float | None:
    """The value of ``flag`` (``default`` when not given)."""
    value = getattr(args, flag[2:].replace("-", "_"))
    return default if value is None else float(value)


def _line(values: dict[str, float | bool]) -> str:
    out = []
    for k, v in values.items():
        out.append(f"-p {k}:={str(v).lower() if isinstance(v, bool) else format(v, '.6g')}")
    return " ".join(out)


def _bench(args: argparse.Namespace) -> dict[str, float | bool]:
    from ..ros._params import SIM_ROBOTS

    if args.robot not in SIM_ROBOTS:
        raise TBGInputError(
            f"--robot {args.robot!r} is unknown; choose one of: {', '.join(SIM_ROBOTS)}"
        )
    for flag in DRIVE_ONLY:
        if _get(args, flag) is not None:
            raise TBGInputError(f"{flag} is for --drive (a bench robot has its own)")
    overrides = {}
    for flag in ("--max-torque", "--wheel-speed-max"):
        value = _get(args, flag)
        if value is not None:
            overrides[flag[2:].replace("-", "_")] = positive_float(value, flag)
    friction = positive_float(_get(args, "--friction", 1.0), "--friction")
    physics_hz = positive_float(_get(args, "--physics-hz", 1000.0), "--physics-hz")
    if physics_hz < 1000.0:
        raise TBGInputError(f"--physics-hz must be >= 1000, got {args.physics_hz!r}")
    rate = positive_float(_get(args, "--rate", 50.0), "--rate")
    import importlib.util

    if importlib.util.find_spec("pybullet") is None:  # the core never imports the extra
        raise TBGInputError("--robot needs PyBullet: pip install 'tbgcontrol[physics]'")
    from ..physics.bench import Bench
    from ..physics.calibrate import PATTERN, calibrate_skid
    from ..physics.laws import HEADROOM
    from ..physics.robots import ROBOTS

    # the pattern steps the physics every 1/physics-hz s, or every command if they come faster
    pattern_s = sum(seg[0] for seg in PATTERN)
    ticks_hz = max(physics_hz, rate)
    flag = "--rate" if rate > physics_hz else "--physics-hz"
    check_budget(
        args,
        f"{flag} {ticks_hz:g} over the {pattern_s:g} s calibration pattern",
        seconds=pattern_s * SECONDS_PER_SIM_SECOND * ticks_hz / 1000.0,
    )
    with _quiet_stdout():
        spec = ROBOTS[args.robot](**overrides)
        if not spec.skid_steer:
            raise TBGInputError(
                f"--robot {args.robot} is a two-wheel differential drive, not a skid steer: "
                "its wheels roll in a turn, so it has no no-slip point or turn gain to "
                "calibrate (drive it with the plain loop: tbg ros, tbg physics)"
            )
        with Bench(spec, physics_hz=physics_hz, lateral_friction=friction) as bench:
            try:
                offset, gain = calibrate_skid(bench, rate=rate)
            except TBGInputError as exc:
                if "turns too little" not in str(exc):
                    raise
                typed = [
                    f"{f} {_get(args, f):g}" for f in ("--max-torque", "--wheel-speed-max",
                    "--friction") if _get(args, f) is not None
                ]  # fmt: skip
                if not typed:
                    raise
                raise TBGInputError(
                    f"{' with '.join(typed)}: the {args.robot} hardly moves through the "
                    "calibration pattern (its drive turns too little to fit a skid steer); "
                    "raise it"
                ) from None
    out: dict[str, float | bool] = {
        "wheel_radius": spec.wheel_radius,
        "track": spec.track,
        "wheel_speed_max": HEADROOM * spec.wheel_speed_max,
        "wheel_accel_max": HEADROOM * spec.wheel_accel_max,
        "skid_offset": offset,
        "skid_turn_gain": gain,
    }
    if spec.yaw_servo is not None:
        out["skid_yaw_servo"] = True
    return out


def _drive(args: argparse.Namespace) -> dict[str, float | bool]:
    from ..io import input_file, read_csv
    from ..robot.skid import fit_skid_steer

    for flag in BENCH_ONLY:
        if _get(args, flag) is not None:
            raise TBGInputError(f"{flag} is for --robot (a recorded drive is what it is)")
    for flag in DRIVE_ONLY:
        if _get(args, flag) is None:
            raise TBGInputError(f"--drive needs {flag} (m, the robot's geometric one)")
    r = positive_float(args.wheel_radius, "--wheel-radius")
    b = positive_float(args.track, "--track")
    rows = []
    with read_csv(input_file(args.drive, "--drive"), DRIVE_COLUMNS, "--drive") as table:
        for line, cells in table:
            rows.append([text_float(c, f"--drive {args.drive!r}, line {line}:") for c in cells])
    if len(rows) < 3:
        raise TBGInputError(f"--drive {args.drive!r}: needs at least 3 rows, got {len(rows)}")
    a = np.array(rows)
    try:
        offset, gain = fit_skid_steer(a[:, 0], a[:, 1:4], a[:, 4:6], r, b)
    except TBGInputError as exc:
        raise TBGInputError(f"--drive {args.drive!r}: {exc}") from None
    return {"wheel_radius": r, "track": b, "skid_offset": offset, "skid_turn_gain": gain}


def run(args: argparse.Namespace) -> int:
    """Calibrate and print the parameters; see the module docstring."""
    values = _bench(args) if args.robot is not None else _drive(args)
    print(_line(values))
    return 0
