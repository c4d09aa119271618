"""Benchmarks of the ROS node's own work (no DDS): one control tick, and one plan message.

``rows(quick)`` returns the rows for benchmarks/run.py. Each value is timed beside a yardstick
that does not call tbgcontrol, in the same run; ``ratio`` is value / yardstick.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from tbgcontrol.ros._core import ControllerCore
from tbgcontrol.ros._params import controller_config
from tbgcontrol.ros._path import designed_path


def _median_time(fn: Callable[[], object], repeat: int, number: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times)


def _polar_step() -> tuple[float, float]:
    """Yardstick: one step of the polar law with the math module, what a hand loop costs."""
    x, y, th = -1.2, 0.7, 0.3
    rho = math.hypot(x, y)
    alpha = math.remainder(math.atan2(-y, -x) - th, 2 * math.pi)
    beta = math.remainder(-th - alpha, 2 * math.pi)
    return 3.0 * rho, 8.0 * alpha - 3.0 * beta


def _tick_cost(quick: bool) -> float:
    """Seconds per tick of a running goal: odometry in, prediction, sampled-data law, out."""
    core = ControllerCore(controller_config({}))
    t, pose, cmd = 0.0, (-2.0, 1.0, 0.3), (0.0, 0.0)
    core.on_odom(t, t, pose, "odom", cmd)
    core.on_goal(t, 4.0, (0.0, 0.0, 0.0), "odom")
    n = 50 if quick else 190
    out = core.tick(t)
    t0 = time.perf_counter()
    for _ in range(n):
        t_next = out.next_tick
        cmd = out.command or (0.0, 0.0)
        v, w = cmd
        pose = (
            pose[0] + v * 0.02 * math.cos(pose[2]),
            pose[1] + v * 0.02 * math.sin(pose[2]),
            pose[2] + w * 0.02,
        )
        core.on_odom(t_next, t_next, pose, "odom", cmd)
        out = core.tick(t_next)
    return (time.perf_counter() - t0) / n


def _ivp_yardstick() -> None:
    """Yardstick for the plan: DOP853 on a scalar ODE of the same kind, at the same rtol."""
    sol = solve_ivp(
        lambda s, y: [y[0] + 0.5 * math.exp(s)],
        (0.0, -40.0),
        [0.3],
        method="DOP853",
        rtol=1e-10,
        atol=1e-14,
        dense_output=True,
    )
    sol.sol(np.linspace(0.0, -40.0, 201))


def rows(quick: bool) -> list[dict[str, object]]:
    """The benchmark rows (see the module docstring)."""
    repeat = 3 if quick else 7
    tick = statistics.median(_tick_cost(quick) for _ in range(repeat))
    polar = _median_time(_polar_step, repeat, 2000)
    path = _median_time(
        lambda: designed_path((-2.0, 1.0, 0.3), (0.0, 0.0, 0.0), 0.75, 4.0, 201), repeat, 3
    )
    ivp = _median_time(_ivp_yardstick, repeat, 3)
    return [
        {
            "name": "ros: one control tick of a running goal (ControllerCore.tick)",
            "value": tick * 1e6,
            "unit": "us",
            "yardstick": "one polar-law step with the math module",
            "yardstick_value": polar * 1e6,
            "ratio": tick / polar,
            "target": "well under the 20 ms period at 50 Hz (< 1 ms)",
            "note": "prediction along the sent commands + the sampled-data law (Newton)",
        },
        {
            "name": "ros: plan message poses (designed_path, 201 poses)",
            "value": path * 1e3,
            "unit": "ms",
            "yardstick": "DOP853 on a scalar ODE, rtol 1e-10, 201 dense outputs",
            "yardstick_value": ivp * 1e3,
            "ratio": path / ivp,
            "target": "< one control period (20 ms), once per goal",
            "note": "reduced ODE in s = ln xi, times from the TBG",
        },
    ]


if __name__ == "__main__":
    for row in rows(quick=False):
        print(
            f"{row['name']}: {row['value']:.3g} {row['unit']} "
            f"(yardstick {row['yardstick_value']:.3g}, ratio {row['ratio']:.3g})"
        )
