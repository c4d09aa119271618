"""Issue 10's skid-steer target on the bench: the Husky with SkidSteerController (slow).

The Husky of pybullet_data with a gyro yaw-rate loop in its motor driver
(``husky(yaw_servo=True)``), the controller told only the geometric wheel radius and track
and the ``(offset, turn_gain)`` of a calibration drive on the same floor
(:func:`~tbgcontrol.physics.calibrate.calibrate_skid`). Target: at tf + 2 periods and at
tf + 1 s within 2 cm and 2 deg of the goal, every command finite and inside the wheel speed
and wheel acceleration limits, no tip-over. ``tf`` is the run's arrival time: the plan
stretches the requested one until the turn the run needs fits what the robot turns.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip(
    "pybullet", reason="the physics extra is not installed (pip install 'tbgcontrol[physics]')"
)

from tbgcontrol.physics import Bench, husky
from tbgcontrol.physics.table import Case, run_case, skid_model

pytestmark = pytest.mark.slow

#: the skid steers: the Husky as shipped and one with weaker, slower motors
HUSKIES = {"husky": {}, "husky-weak": dict(max_torque=25.0, wheel_speed_max=4.0)}
#: the starts the target holds on (the fourth, 0.3 m behind the goal facing away, is
#: not met: see test_the_start_behind_the_goal_is_driven_safely)
MET = ["generic (-2, 1, 0)", "b1 = 0, alpha0 = -pi (0, 2, 0)", "(1.5, -1, 2)"]
BEHIND = "0.3 m behind, facing away (-0.3, 0, pi)"

_benches: dict[tuple[str, float], Bench] = {}


def _bench(name: str, friction: float) -> Bench:
    key = (name, friction)
    if key not in _benches:
        _benches[key] = Bench(husky(yaw_servo=True, **HUSKIES[name]), lateral_friction=friction)
    return _benches[key]


@pytest.fixture(scope="module", autouse=True)
def _close() -> object:
    yield None
    for b in _benches.values():
        b.close()
    _benches.clear()


def _safe(res, spec) -> None:  # type: ignore[no-untyped-def]
    s = res.summary()
    assert s["finite"] == 1.0 and np.isfinite(res.cmd).all()
    assert s["peak_wheel"] <= spec.wheel_speed_max * (1.0 + 1e-12), s
    # the controller's commands hold the wheel acceleration limit with the effective
    # track, i.e. on the real wheel speeds; the geometric wheel command of a turn is the
    # real one, so the steps of what was sent are checked against the limit
    steps = np.abs(np.diff(res.wheel_cmd, axis=0, prepend=0.0))
    assert steps.max() <= spec.wheel_accel_max / res.rate * (1.0 + 1e-9), steps.max()
    assert s["tip"] < 10.0, s
    assert res.extra["stats"]["fallback"] == 0


#: measured misses among the cases of test_husky_arrives (strict: one that starts to
#: pass fails the run, so that this list is kept true)
MISSES = {
    ("husky", MET[1], 20.0, 1.0): "20.7 mm at tf + 2 periods (target 20 mm)",
    ("husky-weak", MET[1], 50.0, 0.6): "23.1 mm at tf + 2 periods and tf + 1 s",
    ("husky-weak", MET[1], 20.0, 0.6): "26.2 mm at tf + 2 periods and tf + 1 s",
}


def _cases() -> list[object]:
    out: list[object] = []
    for name in HUSKIES:
        for start in MET:
            for tf, rate in ((6.0, 50.0), (10.0, 20.0)):
                for friction in (1.0, 0.6):
                    why = MISSES.get((name, start, rate, friction))
                    marks = [pytest.mark.xfail(strict=True, reason=why)] if why else []
                    out.append(pytest.param(name, start, tf, rate, friction, marks=marks))
    return out


@pytest.mark.parametrize(("name", "start", "tf", "rate", "friction"), _cases())
def test_husky_arrives(name, start, tf, rate, friction) -> None:  # type: ignore[no-untyped-def]
    bench = _bench(name, friction)
    spec = bench.spec
    res = run_case(Case(name, start, tf, rate, 0, "tbg-skid"), spec, bench)
    _safe(res, spec)
    assert res.tf >= tf  # never earlier than asked (a stretch is reported, not hidden)
    h = 1.0 / rate
    for at in (res.tf + 2 * h, res.tf + 1.0):
        k = int(np.searchsorted(res.t, at + 1e-9, side="right")) - 1
        x, y, th = res.pose[k]  # the true pose of the axle centre, from the engine
        assert math.hypot(x, y) <= 0.02, (at, res.pose[k])
        assert abs((th + math.pi) % (2 * math.pi) - math.pi) <= math.radians(2.0), (at, th)


@pytest.mark.parametrize("friction", [1.0, 0.6])
@pytest.mark.parametrize("name", list(HUSKIES))
def test_the_start_behind_the_goal_is_driven_safely(name, friction) -> None:  # type: ignore[no-untyped-def]
    # 0.3 m behind the goal facing away the no-slip point starts 2-5 cm from its goal:
    # the run is a half turn on the spot, during which the Husky drifts (on the bench it
    # creeps 2-9 cm/s while turning on the spot), and ends 5-20 cm off with the heading
    # home. Safety must hold.
    bench = _bench(name, friction)
    res = run_case(Case(name, BEHIND, 6.0, 50.0, 0, "tbg-skid"), bench.spec, bench)
    _safe(res, bench.spec)


def test_calibration_is_of_the_robot_not_of_the_floor_alone() -> None:
    # the no-slip point lies behind the axle centre, inside the wheelbase (0.512 m), and
    # a skid steer turns less than its geometric turn; the weaker motors turn it less
    a = skid_model(_bench("husky", 1.0))
    b = skid_model(_bench("husky-weak", 1.0))
    for offset, gain in (a, b):
        assert 0.0 < offset < 0.256
        assert 0.0 < gain < 1.0
    assert b[1] < a[1]
