"""The robot loop's compiled tick is its Python tick, compiled: the same commands.

A ``sample_command`` is one call of :func:`tbgcontrol.robot._tick.tick` over the loop's
state vector, compiled with numba from the same source (extra ``fast``). These tests drive
whole closed-loop runs with every feature on (limits of all seven kinds, latency, declared
noise with noisy poses, slip learning on a slipping plant, wheel and gyro odometry, late
ticks, a push re-triggering a run, a latency long enough to grow the command history) in
this process (compiled) and in a subprocess without numba (``TBGCONTROL_NO_JIT=1``: the
Python functions over lists), and compare every command, the learned gains and the
counters. The two differ only by libm against CPython's own ``math.hypot`` (a few ulps).
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from tbgcontrol import DifferentialDrive, Limits, LimitWarning, TBGRobotController
from tbgcontrol.plant import arc

#: (not importorskip: the subprocess imports this module without numba)
pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("numba") is None, reason="the compiled path needs numba (extra fast)"
)


def _runs(seed: int, n_cases: int) -> list[dict[str, object]]:
    """Closed-loop runs with random robots, limits, options and a slipping plant."""
    rng = np.random.default_rng(seed)
    out: list[dict[str, object]] = []
    for case in range(n_cases):
        h = [0.005, 0.02, 0.05][case % 3]  # case 3: 200 Hz with 1 s of latency
        robot = DifferentialDrive(float(rng.uniform(0.03, 0.1)), float(rng.uniform(0.2, 0.6)))
        limits = Limits(
            v_max=float(rng.uniform(0.5, 2.0)),
            omega_max=float(rng.uniform(1.0, 5.0)),
            a_max=float(rng.uniform(1.0, 5.0)),
            alpha_max=float(rng.uniform(5.0, 30.0)),
            wheel_speed_max=float(rng.uniform(10.0, 40.0)),
            lateral_accel_max=float(rng.uniform(1.0, 5.0)),
            wheel_accel_max=float(rng.uniform(50.0, 300.0)),
        )
        noisy = case % 2 == 0
        latency = [0.0, h, 2 * h, 1.0][case % 4] if h == 0.005 else [0.0, h, 2 * h][case % 3]
        ctl = TBGRobotController(
            float(rng.uniform(2.0, 6.0)),
            float(rng.uniform(0.5, 0.9)),
            goal=tuple(float(v) for v in rng.uniform(-1.0, 1.0, 3)),
            robot=robot,
            limits=limits if case % 3 else None,
            noise=(0.003, 0.005) if noisy else None,
            latency=latency,
            track=case % 5 != 1,
            retrigger=(0.05, 0.1),
        )
        start = tuple(float(v) for v in rng.uniform(-3.0, 3.0, 3))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LimitWarning)
            ctl.start(0.0, start)
        kv_true, kw_true = float(rng.uniform(0.7, 1.1)), float(rng.uniform(0.4, 1.1))
        odometry = case % 4  # none, wheels, gyro, both
        x, y, th = start
        pending = [(0.0, 0.0)] * round(latency / h)
        acting = (0.0, 0.0)
        cmds, gains = [], []
        k, k_end, arrival = -1, -1, ctl.tf
        while k + 1 != k_end:  # 1.5 s after the first run's arrival (the governor may
            k += 1  # delay it) a push
            t = k * h + (0.3 * h if k % 37 == 5 else 0.0)  # now and then a late tick
            if ctl.runs == 1:
                arrival = ctl.tf  # (t0 = 0)
            if k_end < 0 and k * h >= arrival + 1.5:
                x += 0.3  # a push after tf: a new run
                k_end = k + int(1.0 / h)
            pose = (x, y, th)
            if noisy:
                pose = (
                    x + rng.normal(0, 0.003),
                    y + rng.normal(0, 0.003),
                    th + rng.normal(0, 0.005),
                )
            va, wa = kv_true * acting[0], kw_true * acting[1]
            kw_args: dict[str, object] = {}
            if odometry in (1, 3):
                half = 0.5 * robot.track * wa
                kw_args["wheels"] = (
                    (va + half) / robot.wheel_radius,
                    (va - half) / robot.wheel_radius,
                )
            if odometry in (2, 3):
                kw_args["yaw_rate"] = wa
            v, w = ctl.sample_command(t, pose, h, **kw_args)  # type: ignore[arg-type]
            cmds.append((v, w))
            gains.append((ctl.kv, ctl.kw))
            pending.append((v, w))
            acting = pending.pop(0)
            x, y, th = arc(x, y, th, kv_true * acting[0], kw_true * acting[1], h)
        out.append({"cmds": cmds, "gains": gains, "stats": ctl.stats, "runs": ctl.runs})
    return out


SEED, CASES = 11, 8


def test_the_tick_is_compiled_from_its_own_source() -> None:
    from tbgcontrol.robot import _tick

    fn, compiled = _tick.compiled_tick()
    assert compiled and hasattr(fn, "py_func")
    assert fn.py_func.__code__ is _tick.tick.__code__
    ctl = TBGRobotController(2.0, 0.75)
    assert ctl._tick is fn  # every controller calls the one compiled tick


def test_compiled_and_python_ticks_give_the_same_runs() -> None:
    here = _runs(SEED, CASES)
    code = (
        "import os, sys, json; os.environ['TBGCONTROL_NO_JIT'] = '1'\n"
        f"sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "import test_tick\n"
        f"print(json.dumps(test_tick._runs({SEED}, {CASES})))\n"
        "assert 'numba' not in sys.modules\n"
    )
    done = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    there = json.loads(done.stdout)
    assert len(here) == len(there) == CASES
    for a, b in zip(here, there, strict=True):
        ca, cb = np.array(a["cmds"]), np.array(b["cmds"])
        assert np.isfinite(ca).all()
        np.testing.assert_allclose(ca, cb, rtol=1e-8, atol=1e-8)  # m/s, rad/s
        np.testing.assert_allclose(np.array(a["gains"]), np.array(b["gains"]), rtol=1e-8)
        assert a["runs"] == b["runs"] >= 2  # the push re-ran (a retrigger before it may too)
        # "a rate limit yielded" counts a magnitude scaling of a rate-clipped command, however
        # small: a command an ulp above a limit counts, so the two differ there (not compared)
        sa, sb = dict(a["stats"]), dict(b["stats"])  # type: ignore[call-overload]
        del sa["rate_yield"], sb["rate_yield"]
        assert sa == sb
    stats = [a["stats"] for a in here]
    assert any(s["saturated"] > 0 for s in stats)  # the limits did act
    assert any(s["align"] > 0 for s in stats)


def test_a_long_latency_grows_the_history_and_predicts_through_it() -> None:
    # 1 s of latency at 200 Hz: 200 commands in flight, more than the history's first room
    # (2 x 66 + 1 rows). With the delay declared, the prediction through the commands sent
    # makes the robot arrive as without delay (the plant is exact and delayed by 1 s).
    h, lat = 0.005, 1.0
    for latency in (0.0, lat):
        ctl = TBGRobotController(4.0, 0.75, latency=latency, learn_slip=False)
        ctl.start(0.0, (-1.0, 0.5, 0.2))
        x, y, th = -1.0, 0.5, 0.2
        pending = [(0.0, 0.0)] * round(latency / h)
        for k in range(round((4.0 + 0.5) / h)):
            v, w = ctl.sample_command(k * h, (x, y, th), h)
            pending.append((v, w))
            va, wa = pending.pop(0)
            x, y, th = arc(x, y, th, va, wa, h)
        assert math.hypot(x, y) < 1e-4 and abs(th) < 1e-3, (latency, x, y, th)
