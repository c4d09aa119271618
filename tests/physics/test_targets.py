"""Issue 10's targets on the physics bench (slow: a real engine, many runs).

Two-wheel robot with torque-limited motors and Limits(wheel_speed_max=...), beta 0.75, tf 4
and 10 s, 50 and 20 Hz, starts incl. b1 = 0 with alpha0 = -pi and 0.3 m behind the goal
facing away, 0/1/2 ticks of declared latency; pose noise 1 cm / 1 deg over 20 seeds;
robots the controller was not tuned on.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

pytest.importorskip(
    "pybullet", reason="the physics extra is not installed (pip install 'tbgcontrol[physics]')"
)

from tbgcontrol.physics import Bench, RobotSpec, diffbot
from tbgcontrol.physics.table import STARTS, Case, run_case
from tbgcontrol.robot import LimitWarning

pytestmark = pytest.mark.slow
THREE = list(STARTS)[:3]


def check_targets(s: dict[str, float], spec: RobotSpec) -> None:
    assert s["finite"] == 1.0
    assert s["pos_tf2"] <= 5.0 and s["head_tf2"] <= 0.5, s
    assert s["pos_end"] <= 5.0 and s["head_end"] <= 0.5, s
    assert s["arrival"] <= 0.1, s
    assert s["peak_wheel"] <= spec.wheel_speed_max + 1e-9, s
    assert s["tip"] < 10.0, s


@pytest.fixture(scope="module")
def two_wheel() -> Iterator[tuple[RobotSpec, Bench]]:
    spec = diffbot()
    bench = Bench(spec)
    yield spec, bench
    bench.close()


@pytest.mark.parametrize("latency", [0, 1, 2])
@pytest.mark.parametrize("rate", [50.0, 20.0])
@pytest.mark.parametrize("tf", [4.0, 10.0])
@pytest.mark.parametrize("start", THREE)
def test_two_wheel_targets(two_wheel, start, tf, rate, latency) -> None:  # type: ignore[no-untyped-def]
    spec, bench = two_wheel
    res = run_case(Case("diffbot", start, tf, rate, latency, "tbg"), spec, bench)
    check_targets(res.summary(), spec)
    assert res.extra["stats"]["fallback"] == 0
    assert res.extra["stats"]["governed"] == 0  # it follows the design: on time


@pytest.mark.parametrize(("tf", "rate"), [(4.0, 50.0), (10.0, 20.0)])
@pytest.mark.parametrize("start", THREE)
def test_two_wheel_noise_targets(two_wheel, start, tf, rate) -> None:  # type: ignore[no-untyped-def]
    spec, bench = two_wheel
    sigma = (0.01, math.radians(1.0))
    sums = [
        run_case(Case("diffbot", start, tf, rate, 0, "tbg", sigma, seed), spec, bench).summary()
        for seed in range(20)
    ]
    pos = np.array([s["pos_end"] for s in sums]) * 1e-3
    head = np.radians([s["head_end"] for s in sums])
    assert np.median(pos) <= sigma[0] and pos.max() <= 3 * sigma[0]
    assert np.median(head) <= sigma[1] and head.max() <= 3 * sigma[1]
    assert all(s["finite"] == 1.0 and s["peak_wheel"] <= spec.wheel_speed_max + 1e-9 for s in sums)
    assert all(s["tip"] < 10.0 for s in sums)


OTHER = {
    "heavy": dict(mass=20.0, max_torque=4.0),
    "bigwheel": dict(wheel_radius=0.08, track=0.4, wheel_speed_max=20.0),
    "narrow": dict(track=0.2, mass=5.0, max_torque=1.0),
    "weak": dict(max_torque=0.6),
}


@pytest.mark.parametrize("latency", [0, 2])
@pytest.mark.parametrize("start", THREE)
@pytest.mark.parametrize("name", list(OTHER))
def test_robots_not_tuned_on(name, start, latency) -> None:  # type: ignore[no-untyped-def]
    spec = diffbot(name=name, **OTHER[name])
    with Bench(spec) as bench:
        res = run_case(Case(name, start, 4.0, 50.0, latency, "tbg"), spec, bench)
    check_targets(res.summary(), spec)
    assert res.extra["stats"]["fallback"] == 0


#: robots whose motors lag a changing command (torque-limited): a one-gain slip learner read
#: that lag as a turn gain of 0.7 and they ended 6-19 cm off from (1.5, -1, 2) at 20 Hz
LAGGING = {
    "heavy": OTHER["heavy"],
    "narrow": OTHER["narrow"],
    "mid": dict(mass=12.0, wheel_radius=0.06, track=0.35, max_torque=2.0, wheel_speed_max=25.0),
}


@pytest.mark.parametrize("latency", [0, 1, 2])
@pytest.mark.parametrize("name", list(LAGGING))
def test_torque_limited_robots_at_20_hz(name, latency) -> None:  # type: ignore[no-untyped-def]
    spec = diffbot(name=name, **LAGGING[name])
    with Bench(spec) as bench:
        res = run_case(Case(name, "(1.5, -1, 2)", 4.0, 20.0, latency, "tbg"), spec, bench)
    check_targets(res.summary(), spec)
    assert res.extra["stats"]["fallback"] == 0


#: robots whose motors cannot drive the run planned at their declared limits from (1.5, -1,
#: 2) in 4 s (0.5-0.6 N m: a bump of a wheel at speed leaves them behind and aside of the
#: design, and the feedback meets the limits): without the governor (governor=None) they
#: ended 0.14-1 m and up to 120 deg off. weak3 and weak4 are robots no other test drives.
CANNOT_FOLLOW = {
    "weak": OTHER["weak"],
    "weak3": dict(mass=10.0, max_torque=0.6, wheel_radius=0.055, track=0.32),
    "weak4": dict(mass=7.0, max_torque=0.5),
}


@pytest.mark.parametrize("latency", [0, 1, 2])
@pytest.mark.parametrize("rate", [50.0, 20.0])
@pytest.mark.parametrize("name", list(CANNOT_FOLLOW))
def test_a_robot_that_cannot_follow_arrives_later_where_it_says(name, rate, latency) -> None:  # type: ignore[no-untyped-def]
    from tbgcontrol.physics.laws import bench_controller, time_budget
    from tbgcontrol.robot.loop import GOVERNOR_MAX

    spec = diffbot(name=name, **CANNOT_FOLLOW[name])
    start, goal = STARTS["(1.5, -1, 2)"], (0.0, 0.0, 0.0)
    planned = time_budget(spec, start, goal, 4.0, 0.75)
    with warnings.catch_warnings(), Bench(spec) as bench:
        warnings.simplefilter("ignore", LimitWarning)
        ctl = bench_controller("tbg", spec, start, goal, 4.0, 0.75, rate=rate, latency=latency)
        res = bench.run(ctl, start, rate, latency=latency, t_end=planned)
    # the bench runs until the arrival the controller reports (read every tick) and takes
    # the errors there: the targets hold at the reported arrival
    assert res.tf == ctl.tf
    check_targets(res.summary(), spec)
    assert res.extra["stats"]["fallback"] == 0
    # later than planned (4 s, stretched at the start to the limits) only by the governor,
    # and by at most GOVERNOR_MAX times the plan
    run = ctl.tf_nominal + ctl.delay
    assert run == pytest.approx(planned, rel=1e-3)
    assert run <= ctl.tf <= GOVERNOR_MAX * run
    assert (ctl.tf > run) == (res.extra["stats"]["governed"] > 0)


def _perturbed(seed: int) -> tuple[str, tuple[float, float, float], float, float, int]:
    """A run the table does not hold: a start of the table moved by a few cm and degrees,
    tf drawn in [4, 10] s, 50 or 20 Hz (the variants at 50 Hz), 0-2 ticks of latency."""
    rng = np.random.default_rng(seed)
    name = ["diffbot", *OTHER][seed % (1 + len(OTHER))]
    base = np.array(STARTS[THREE[seed % 3]])
    start = base + rng.normal(0.0, [0.03, 0.03, 0.1])
    tf = float(rng.uniform(4.0, 10.0))
    rate = float(rng.choice([50.0, 20.0])) if name == "diffbot" else 50.0
    return name, (float(start[0]), float(start[1]), float(start[2])), tf, rate, seed % 3


@pytest.mark.parametrize("seed", range(15))
def test_targets_on_starts_and_times_the_table_does_not_hold(seed: int) -> None:
    from tbgcontrol.physics.laws import bench_controller, time_budget

    name, start, tf, rate, latency = _perturbed(seed)
    spec = diffbot() if name == "diffbot" else diffbot(name=name, **OTHER[name])
    goal = (0.0, 0.0, 0.0)
    with warnings.catch_warnings(), Bench(spec) as bench:
        warnings.simplefilter("ignore", LimitWarning)  # a tf too short is stretched
        ctl = bench_controller("tbg", spec, start, goal, tf, 0.75, rate=rate, latency=latency)
        t_end = time_budget(spec, start, goal, tf, 0.75)
        res = bench.run(ctl, start, rate, latency=latency, t_end=t_end)
    check_targets(res.summary(), spec)
    assert res.extra["stats"]["fallback"] == 0


@pytest.mark.parametrize("start", THREE[:2])
def test_baselines_on_the_same_bench(two_wheel, start) -> None:  # type: ignore[no-untyped-def]
    # with the same time budget the asymptotic laws end centimetres and degrees off
    spec, bench = two_wheel
    tbg = run_case(Case("diffbot", start, 4.0, 50.0, 0, "tbg"), spec, bench).summary()
    for law in ("aicardi", "polar"):
        s = run_case(Case("diffbot", start, 4.0, 50.0, 0, law), spec, bench).summary()
        assert s["finite"] == 1.0
        assert s["pos_tf2"] > 10 * tbg["pos_tf2"] or s["head_tf2"] > 10 * tbg["head_tf2"]


#: skid steers of the safety test: the Husky as shipped and one with weaker, slower motors
HUSKIES: dict[str, dict[str, Any]] = {
    "husky": {},
    "husky-weak": {"max_torque": 25.0, "wheel_speed_max": 4.0},
}


@pytest.mark.parametrize("friction", [1.0, 0.6])
@pytest.mark.parametrize(("tf", "rate"), [(6.0, 50.0), (10.0, 20.0)])
@pytest.mark.parametrize("start", list(STARTS))
@pytest.mark.parametrize("name", list(HUSKIES))
def test_husky_is_driven_safely(name, start, tf, rate, friction) -> None:  # type: ignore[no-untyped-def]
    # Husky (pybullet_data, as shipped) with the plain TBGRobotController told its
    # geometric track: the accuracy target (2 cm, 2 deg) is not met this way (2-17 cm on
    # (-2, 1, 0) and (1.5, -1, 2), 0.4-2.5 m on the starts that loop: the base frame is
    # not the point a skid steer turns about, and the design asks more turn than it
    # makes). SkidSteerController meets it on most cases: tests/physics/test_skid.py.
    # What must hold here is safety: finite commands inside the wheel speed and wheel
    # acceleration limits, no tip-over, no failed solve.
    from tbgcontrol.physics import husky

    spec = husky(**HUSKIES[name])
    with Bench(spec, lateral_friction=friction) as bench:
        res = run_case(Case(name, start, tf, rate, 0, "tbg"), spec, bench)
    s = res.summary()
    assert s["finite"] == 1.0 and np.isfinite(res.cmd).all()
    assert s["peak_wheel"] <= spec.wheel_speed_max * (1.0 + 1e-12), s
    steps = np.abs(np.diff(res.wheel_cmd, axis=0, prepend=0.0))
    assert steps.max() <= spec.wheel_accel_max / rate * (1.0 + 1e-9), steps.max()
    assert s["tip"] < 10.0, s
    assert res.extra["stats"]["fallback"] == 0
