"""Plug the TBG law into your own control loop: 50 Hz, zero-order hold, noisy pose, a push.

Each tick the loop measures the pose (with noise), asks the controller for (v, omega),
converts them to wheel speeds and holds them for one period; the plant moves along the exact
arc. Three loops are compared:

1. law (19) held over each sample (``TBGController.command``, the *naive* sampled law): the
   heading misses at tf, and with a noisy pose the unbounded gain ``xi'/xi`` amplifies the noise;
2. the sampled-data TBG law (``TBGRobotController.sample_command``): exact at the samples,
   arrives at tf; with a noisy pose its terminal phase (always on) keeps the commands bounded;
3. the same with speed limits and a push after arrival: the push starts a new run planned for
   the limits.

Run: python examples/own_loop.py
"""

from __future__ import annotations

import math
import random
import warnings

from tbgcontrol import DifferentialDrive, Limits, LimitWarning, TBGController, TBGRobotController
from tbgcontrol.plant import arc


def drive(
    ctl: TBGController | TBGRobotController,
    pose: tuple[float, float, float],
    rate: float,
    t_end: float,
    naive: bool = False,
    noise: tuple[float, float] = (0.0, 0.0),
    push: tuple[float, float, float, float] | None = None,
) -> tuple[tuple[float, float, float], float]:
    """Run the loop from ``pose`` for ``t_end`` s; returns the final pose and peak wheel speed."""
    rng = random.Random(1)
    robot = getattr(ctl, "robot", None) or DifferentialDrive(0.05, 0.30)
    period = 1.0 / rate
    ctl.start(0.0, pose)
    peak_wheel = 0.0
    for k in range(round(t_end * rate)):
        t = k * period
        if push is not None and abs(t - push[0]) < 0.5 * period:
            pose = (pose[0] + push[1], pose[1] + push[2], pose[2] + push[3])
        measured = (
            pose[0] + rng.gauss(0.0, noise[0]),
            pose[1] + rng.gauss(0.0, noise[0]),
            pose[2] + rng.gauss(0.0, noise[1]),
        )
        if naive:
            v, w = ctl.command(t, measured)  # law (19), held for a period
        else:
            v, w = ctl.sample_command(t, measured, period)  # plain floats
        right, left = robot.wheel_speeds(v, w)
        peak_wheel = max(peak_wheel, abs(float(right)), abs(float(left)))
        pose = arc(*pose, v, w, period)
    return pose, peak_wheel


def report(name: str, pose: tuple[float, float, float], peak_wheel: float) -> None:
    err = math.hypot(pose[0], pose[1])
    head = abs(math.remainder(pose[2], 2 * math.pi))
    print(
        f"{name:<38} final position error {err:.2e} m, heading {head:.2e} rad, "
        f"peak wheel {peak_wheel:.1f} rad/s"
    )


def main() -> None:
    tf, rate, start = 5.0, 50.0, (2.0, 1.5, -0.5)
    robot = DifferentialDrive(wheel_radius=0.05, track=0.30)
    slow = 10.0  # 50 samples per tf
    law19 = TBGController(tf=tf, beta=0.75)
    report("10 Hz, naive (law 19 held)", *drive(law19, start, slow, tf, True))
    report("10 Hz, sampled-data TBG law", *drive(TBGRobotController(tf, 0.75), start, slow, tf))
    noise = (1e-3, math.radians(0.5))
    report("50 Hz, noisy pose, law 19 held", *drive(law19, start, rate, tf, True, noise=noise))
    safe = TBGRobotController(tf, 0.75, robot=robot)  # noise not declared: still bounded
    report("50 Hz, noisy pose, sampled-data law", *drive(safe, start, rate, tf, noise=noise))
    ctl = TBGRobotController(
        tf,
        0.75,
        robot=robot,
        limits=Limits(v_max=1.0, omega_max=2.0, wheel_speed_max=25.0),
        noise=noise,
        retrigger=(0.02, 0.05),
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LimitWarning)
        pose, peak = drive(ctl, start, rate, 12.0, noise=noise, push=(7.0, 0.3, -0.2, 0.4))
    for w in caught:
        print(f"warning: {w.message}")
    report("50 Hz, noisy, limits, push at 7 s", pose, peak)
    print(f"runs: {ctl.runs}, second run tf = {ctl.tf:.2f} s (planned for the limits)")


if __name__ == "__main__":
    main()
