"""Robot-loop benchmarks: ``sample_command`` and ``command`` per call, ``plan`` per call.

Each beside a yardstick timed in the same run that calls no project code: the exact arc of
a held command and one Newton residual of the sampled-data solve written with the math
module only (what one tick of a hand-written sampled law must at least do). CPU time
(``time.process_time``), best of several rounds, so other processes on the machine do not
enter. Run: ``python benchmarks/bench_robot.py`` (or through ``benchmarks/run.py``).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable

from tbgcontrol import DifferentialDrive, Limits, LimitWarning, TBGRobotController, plan

H = 0.02
START = (-2.0, 1.0, 0.3)


def _yardstick_step(x: float, y: float, th: float, v: float, w: float) -> tuple[float, ...]:
    """Math-only: the exact arc over H, then one residual of the arc solve at its end."""
    half = 0.5 * w * H
    d = v * H * (math.sin(half) / half if half else 1.0)
    x1, y1, th1 = x + d * math.cos(th + half), y + d * math.sin(th + half), th + 2 * half
    r = math.hypot(x1, y1)
    chi = math.atan2(-y1, -x1)
    f = math.remainder(2.0 * chi - th1, 2.0 * math.pi)
    return x1, y1, th1, r, f


def _cpu_per_call(fn: Callable[[], object], number: int, rounds: int) -> float:
    best = math.inf
    for _ in range(rounds):
        t0 = time.process_time()
        for _ in range(number):
            fn()
        best = min(best, (time.process_time() - t0) / number)
    return best


def _trajectory(ctl: TBGRobotController) -> list[tuple[float, tuple[float, float, float]]]:
    """The poses a clean run visits (so the timed calls see a real run, not one pose)."""
    from tbgcontrol.plant import arc

    ctl.start(0.0, START)
    x, y, th = START
    out = []
    n = round(ctl.tf / H) + 1
    for k in range(n):
        out.append((k * H, (x, y, th)))
        v, w = ctl.sample_command(k * H, (x, y, th), H)
        x, y, th = arc(x, y, th, v, w, H)
    return out


def _per_tick(ctl: TBGRobotController, method: str, rounds: int) -> float:
    traj = _trajectory(ctl)
    best = math.inf
    for _ in range(rounds):
        ctl.start(0.0, START)
        call = getattr(ctl, method)
        t0 = time.process_time()
        if method == "sample_command":
            for t, p in traj:
                call(t, p, H)
        else:
            for t, p in traj:
                call(t, p)
        best = min(best, (time.process_time() - t0) / len(traj))
    return best


def _all_on() -> TBGRobotController:
    robot = DifferentialDrive(0.05, 0.3)
    limits = Limits(
        v_max=2.0,
        omega_max=5.0,
        a_max=5.0,
        alpha_max=20.0,
        wheel_speed_max=40.0,
        lateral_accel_max=5.0,
        wheel_accel_max=200.0,
    )
    return TBGRobotController(
        5.0, 0.75, robot=robot, limits=limits, latency=2 * H, noise=(0.001, 0.01)
    )


def rows(quick: bool) -> list[dict[str, object]]:
    """Benchmark rows: name, value, unit, yardstick, yardstick_value, ratio, target, note."""
    rounds = 3 if quick else 7
    yard = _cpu_per_call(lambda: _yardstick_step(-1.0, 0.5, 0.3, 0.8, 0.4), 20000, rounds)
    out: list[dict[str, object]] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        cases = [
            ("sample_command, clean pose", TBGRobotController(5.0, 0.75), "sample_command"),
            ("sample_command, everything on", _all_on(), "sample_command"),
            ("command (law 19)", TBGRobotController(5.0, 0.75), "command"),
        ]
        for name, ctl, method in cases:
            sec = _per_tick(ctl, method, rounds)
            out.append(
                {
                    "name": f"robot loop: {name}",
                    "value": sec * 1e6,
                    "unit": "us/call",
                    "yardstick": "math-only arc + one solve residual",
                    "yardstick_value": yard * 1e6,
                    "ratio": sec / yard,
                    "target": "<= 10 us (issue 10)" if method == "sample_command" else "",
                    "note": (
                        "limits (7 kinds), 2-tick latency, declared noise, slip learning"
                        if "everything" in name
                        else "250 ticks of a 5 s run at 50 Hz, CPU time"
                    ),
                }
            )
        kw = dict(
            v_max=1.0,
            omega_max=2.0,
            wheel_speed_max=30.0,
            lateral_accel_max=2.0,
            wheel_accel_max=100.0,
            wheel_radius=0.05,
            track=0.3,
        )
        sec = _cpu_per_call(
            lambda: plan(START, (0.0, 0.0, 0.0), 0.75, **kw), 5 if quick else 20, rounds
        )
    out.append(
        {
            "name": "plan, five limits incl. lateral and wheel acceleration",
            "value": sec * 1e3,
            "unit": "ms/call",
            "yardstick": "math-only arc + one solve residual",
            "yardstick_value": yard * 1e3,  # in the row's unit (ms)
            "ratio": sec / yard,
            "target": "<= 2 ms",
            "note": "start (-2, 1, 0.3), beta 0.75",
        }
    )
    return out


if __name__ == "__main__":
    for row in rows(quick=False):
        print(
            f"{row['name']:<60} {row['value']:9.2f} {row['unit']:<8} "
            f"yardstick {row['yardstick_value']:.4g} {row['unit']:<8} ratio {row['ratio']:8.1f}  "
            f"{row['target']}"
        )
