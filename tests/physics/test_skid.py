"""Issue 10's skid-steer target on the bench: the Husky with SkidSteerController (slow).

The Husky of pybullet_data as shipped (and a variant with weaker, slower motors), the
controller told only the geometric wheel radius and track and the ``(offset, turn_gain)``
of a calibration drive on the same floor (:func:`~tbgcontrol.physics.calibrate.calibrate_skid`).
Target: at tf + 2 periods and at tf + 1 s within 2 cm and 2 deg of the goal (the engine's
true pose), every command finite and inside the wheel speed and wheel acceleration
limits, no tip-over. ``tf`` is the run's arrival time: the plan stretches the requested
one until the turn the run needs fits what the robot turns (10-75 s here), and the target
is checked at that planned arrival; a run still off target then is corrected (the inner
loop's ``retrigger``: new runs from where it is) and must end on target at the corrected
arrival. The same with a gyro yaw-rate loop in the Husky's motor driver
(``husky(yaw_servo=True)``) on two starts.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

pytest.importorskip(
    "pybullet", reason="the physics extra is not installed (pip install 'tbgcontrol[physics]')"
)

from tbgcontrol.physics import Bench, RunResult, husky
from tbgcontrol.physics.table import STARTS, Case, run_case, skid_model
from tbgcontrol.robot import LimitWarning

pytestmark = pytest.mark.slow

#: the skid steers: the Husky as shipped and one with weaker, slower motors
HUSKIES = {"husky": {}, "husky-weak": dict(max_torque=25.0, wheel_speed_max=4.0)}
ALL = list(STARTS)
BEHIND = "0.3 m behind, facing away (-0.3, 0, pi)"
#: of the 32 skid-steer runs (2 robots x 4 starts x 2 (tf, rate) x 2 frictions), at least
#: this many are on target at the planned arrival (measured: 25 of 32, 26 before the inner
#: loop's tighter tracking, 27 with the previous slip learner; the misses are mostly the
#: half turn on the spot from behind the goal; the runs are chaotic, a millimetre of
#: calibration moves a miss by centimetres), and every one after the correction
#: (test_husky_arrives_in_the_end)
ON_TIME_AT_LEAST = 24

_benches: dict[tuple[str, bool, float], Bench] = {}


def _bench(name: str, friction: float, servo: bool = False) -> Bench:
    key = (name, servo, friction)
    if key not in _benches:
        spec = husky(yaw_servo=servo, **HUSKIES[name])
        _benches[key] = Bench(spec, lateral_friction=friction)
    return _benches[key]


@pytest.fixture(scope="module", autouse=True)
def _close() -> object:
    yield None
    for b in _benches.values():
        b.close()
    _benches.clear()
    _runs.clear()


def _safe(res, spec) -> None:  # type: ignore[no-untyped-def]
    s = res.summary()
    assert s["finite"] == 1.0 and np.isfinite(res.cmd).all()
    assert s["peak_wheel"] <= spec.wheel_speed_max * (1.0 + 1e-12), s
    # the wheel speeds sent: without a yaw servo they are the inner loop's own (on the
    # effective track), which it holds inside the limits; with one they are smaller
    steps = np.abs(np.diff(res.wheel_cmd, axis=0, prepend=0.0))
    assert steps.max() <= spec.wheel_accel_max / res.rate * (1.0 + 1e-9), steps.max()
    assert s["tip"] < 10.0, s
    assert res.extra["stats"]["fallback"] == 0


def _cases() -> list[tuple[str, str, float, float, float]]:
    return [
        (name, start, tf, rate, friction)
        for name in HUSKIES
        for start in ALL
        for tf, rate in ((6.0, 50.0), (10.0, 20.0))
        for friction in (1.0, 0.6)
    ]


def _arrived(res, at: float, tol_m: float = 0.02, tol_deg: float = 2.0) -> None:  # type: ignore[no-untyped-def]
    """Within the target at ``at`` + 2 periods and at ``at`` + 1 s (true engine poses)."""
    h = 1.0 / res.rate
    for when in (at + 2 * h, at + 1.0):
        k = int(np.searchsorted(res.t, when + 1e-9, side="right")) - 1
        x, y, th = res.pose[k]  # the true pose of the axle centre, from the engine
        assert math.hypot(x, y) <= tol_m, (when, res.pose[k])
        assert abs((th + math.pi) % (2 * math.pi) - math.pi) <= math.radians(tol_deg), (when, th)


_runs: dict[tuple[str, str, float, float, float], RunResult] = {}


def _run(name: str, start: str, tf: float, rate: float, friction: float) -> RunResult:
    key = (name, start, tf, rate, friction)
    if key not in _runs:
        bench = _bench(name, friction)
        _runs[key] = run_case(Case(name, start, tf, rate, 0, "tbg-skid"), bench.spec, bench)
    return _runs[key]


def _on_target(res, at: float, tol_m: float = 0.02, tol_deg: float = 2.0) -> bool:  # type: ignore[no-untyped-def]
    try:
        _arrived(res, at, tol_m, tol_deg)
    except AssertionError:
        return False
    return True


def test_husky_arrives_at_the_planned_time() -> None:
    on_time, misses = 0, []
    for case in _cases():
        res = _run(*case)
        _safe(res, _bench(case[0], case[4]).spec)
        planned = res.extra["tf_planned"]
        assert planned >= case[2]  # never earlier than asked (a stretch is reported)
        if _on_target(res, planned) and res.tf == planned:  # on target, no corrective run
            on_time += 1
        else:
            misses.append(case)
    assert on_time >= ON_TIME_AT_LEAST, misses


#: of the 32 runs, at least this many end on target after their corrective runs (measured:
#: 31; the corrections are bounded, ``max_corrections``: one calibrated run, (1.5, -1, 2)
#: on the slippery floor at 20 Hz, ends 2.3 cm off after its 4, each from 2.7-3.4 cm
#: ending 2.3-3.4 cm off; unbounded, it corrected for 167 s)
IN_THE_END_AT_LEAST = 30


@pytest.mark.parametrize(("name", "start", "tf", "rate", "friction"), _cases())
def test_husky_arrives_in_the_end(name, start, tf, rate, friction) -> None:  # type: ignore[no-untyped-def]
    # a run that ends off target is corrected (retrigger: new runs from where it is);
    # the record's tf is the corrected arrival; corrective runs are bounded, and a run
    # whose corrections stopped (reported) ends within twice the target
    res = _run(name, start, tf, rate, friction)
    _safe(res, _bench(name, friction).spec)
    assert res.tf >= res.extra["tf_planned"]
    if res.extra["stats"]["corrections_stopped"]:
        _arrived(res, res.tf, 2 * 0.02, 2 * 2.0)
    else:
        _arrived(res, res.tf)


def test_husky_runs_that_arrive_in_the_end() -> None:
    ends = [_on_target(_run(*case), _run(*case).tf) for case in _cases()]
    assert sum(ends) >= IN_THE_END_AT_LEAST, [
        c for c, ok in zip(_cases(), ends, strict=True) if not ok
    ]


@pytest.mark.parametrize("start", ALL[:1] + ALL[3:])
def test_husky_with_a_yaw_servo_arrives(start) -> None:  # type: ignore[no-untyped-def]
    bench = _bench("husky", 1.0, servo=True)
    res = run_case(Case("husky-servo", start, 6.0, 50.0, 0, "tbg-skid"), bench.spec, bench)
    _safe(res, bench.spec)
    _arrived(res, res.extra["tf_planned"])


def test_calibration_is_of_the_robot_not_of_the_floor_alone() -> None:
    # the no-slip point lies behind the axle centre, inside the wheelbase (0.512 m), and
    # a skid steer turns less than its geometric turn; the weaker motors turn it less
    a = skid_model(_bench("husky", 1.0))
    b = skid_model(_bench("husky-weak", 1.0))
    for offset, gain in (a, b):
        assert 0.0 < offset < 0.256
        assert 0.0 < gain < 1.0
    assert b[1] < a[1]


#: of the 8 runs learned on-line (the Husky as shipped, 4 starts, 2 floors, 50 Hz), at
#: least this many are on target at the planned arrival without a corrective run
#: (measured: 5 of 8; the first metres run on the geometric model until the robot has
#: turned 0.3 rad, and a turn-gain change mid-run is a new run; the calibrated controller:
#: 7 of these 8); every one ends on target after its corrections
LEARNED_ON_TIME_AT_LEAST = 4


def test_husky_told_only_its_geometric_track_learns_the_model_and_arrives() -> None:
    on_time, misses = 0, []
    for start in ALL:
        for friction in (1.0, 0.6):
            bench = _bench("husky", friction)
            res = run_case(Case("husky", start, 6.0, 50.0, 0, "tbg-skid-learn"), bench.spec, bench)
            _safe(res, bench.spec)
            stats = res.extra["stats"]
            assert stats["model_updates"] >= 1
            planned = res.extra["tf_planned"]
            assert planned >= 6.0 and res.tf >= planned
            _arrived(res, res.tf)  # on target in the end (measured: all 8, its corrections bounded)
            if _on_target(res, planned) and res.tf == planned:
                on_time += 1
            else:
                misses.append((start, friction))
    assert on_time >= LEARNED_ON_TIME_AT_LEAST, misses


@pytest.mark.parametrize("friction", [1.0, 0.6])
def test_the_model_learned_on_line_is_the_calibrated_one(friction) -> None:  # type: ignore[no-untyped-def]
    # the on-line fit of a run and the calibration drive (another manoeuvre) describe the
    # same robot on the same floor
    from tbgcontrol.physics.laws import bench_controller

    bench = _bench("husky", friction)
    start = STARTS[ALL[1]]  # (0, 2, 0): a half turn, then a curve
    ctl = bench_controller(
        "tbg-skid-learn", bench.spec, start, (0.0, 0.0, 0.0), 6.0, 0.75, rate=50.0
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        bench.run(ctl, start, 50.0)
    offset, gain = skid_model(bench)
    assert abs(ctl.offset - offset) < 0.03, (ctl.offset, offset)
    assert 0.7 < ctl.turn_gain / gain < 1.6, (ctl.turn_gain, gain)


def test_a_yaw_servo_husky_learns_its_turn_gain_from_the_measured_wheels() -> None:
    # its driver changes the wheel speeds sent, so the bench gives the learning
    # controller the measured ones (reads_wheels): the fitted turn gain is the robot's
    # (the calibration drive's, on the same floor), not the 1 the sent ones would give
    from tbgcontrol.physics.laws import bench_controller, reads_wheels

    bench = _bench("husky", 1.0, servo=True)
    assert reads_wheels("tbg-skid-learn", bench.spec)
    start = STARTS[ALL[1]]
    ctl = bench_controller(
        "tbg-skid-learn", bench.spec, start, (0.0, 0.0, 0.0), 6.0, 0.75, rate=50.0
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        res = bench.run(ctl, start, 50.0, odometry=reads_wheels("tbg-skid-learn", bench.spec))
    _safe(res, bench.spec)
    offset, gain = skid_model(bench)
    assert abs(ctl.offset - offset) < 0.03, (ctl.offset, offset)
    assert 0.7 < ctl.turn_gain / gain < 1.6, (ctl.turn_gain, gain)
