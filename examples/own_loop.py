"""Plug the TBG law into your own control loop: a 100 Hz loop with a zero-order hold.

Each tick the loop measures the pose, asks the controller for (v, omega), converts them to
wheel speeds and holds them for one period; the plant moves along the exact arc. Holding
law (19) constant over a sample is the *naive* sampled law: the position arrives, but the
heading is badly off at tf, because the gain xi'/xi grows without bound as t -> tf and the
last samples overshoot. A sampled-data law exact at the samples is future work (see the
project's issues); this script shows the problem it solves.

Run: python examples/own_loop.py
"""

from __future__ import annotations

import math

from tbgcontrol import DifferentialDrive, TBGController, TimeBaseGenerator


def arc_step(
    pose: tuple[float, float, float], v: float, w: float, dt: float
) -> tuple[float, float, float]:
    """Exact unicycle motion for constant (v, w) over dt: a circular arc or a segment."""
    x, y, th = pose
    if abs(w) < 1e-12:
        return x + v * dt * math.cos(th), y + v * dt * math.sin(th), th
    th1 = th + w * dt
    return (
        x + v / w * (math.sin(th1) - math.sin(th)),
        y - v / w * (math.cos(th1) - math.cos(th)),
        th1,
    )


def main() -> None:
    tf, rate = 5.0, 100.0
    ctrl = TBGController(TimeBaseGenerator(tf, beta=0.75), goal=(0.0, 0.0, 0.0))
    robot = DifferentialDrive(wheel_radius=0.05, track=0.30)
    pose = (2.0, 1.5, -0.5)
    dt = 1.0 / rate
    peak_wheel = 0.0
    for k in range(round(tf * rate)):
        v, w = ctrl(k * dt, pose)  # plain floats
        right, left = robot.wheel_speeds(v, w)
        peak_wheel = max(peak_wheel, abs(right), abs(left))
        pose = arc_step(pose, v, w, dt)
    err = math.hypot(pose[0], pose[1])
    head = abs(math.remainder(pose[2], 2 * math.pi))
    print(f"{rate:g} Hz, tf = {tf:g} s: final position error {err:.2e} m, heading {head:.2e} rad")
    print(f"peak wheel speed {peak_wheel:.1f} rad/s")


if __name__ == "__main__":
    main()
