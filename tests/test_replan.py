"""A push mid-run: the robot loop re-plans from where it was pushed, to the same arrival."""

from __future__ import annotations

import math
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tbgcontrol import (
    DifferentialDrive,
    Limits,
    LimitWarning,
    TBGInputError,
    TBGRobotController,
    simulate,
    wrap_angle,
)


def _end(run) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    p = run.pose_goal[-1]
    return math.hypot(p[0], p[1]), abs(float(wrap_angle(p[2])))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    r=st.floats(0.5, 3.0),
    phi=st.floats(-math.pi, math.pi),
    th=st.floats(-math.pi, math.pi),
    tf=st.floats(4.0, 10.0),
    frac=st.floats(0.2, 0.75),
    dth=st.floats(1.2, 3.1),
    sign=st.sampled_from([-1.0, 1.0]),
    rate=st.sampled_from([20.0, 50.0]),
)
def test_a_robot_turned_round_mid_run_arrives_on_time(  # type: ignore[no-untyped-def]
    r, phi, th, tf, frac, dth, sign, rate
) -> None:
    # the unicycle is turned by 1.2-3.1 rad at 20-75 % of its run: it re-plans and is at
    # the goal at the tf it was given (law (19) from any pose converges at its tf)
    start = (r * math.cos(phi), r * math.sin(phi), th)
    ctl = TBGRobotController(tf, 0.75)
    run = simulate(ctl, start, rate=rate, push=(frac * tf, 0.0, 0.0, sign * dth))
    e, h = _end(run)
    assert e < 1e-4 and h < 1e-4, (e, h)
    assert run.t[-1] == pytest.approx(tf) and ctl.tf == pytest.approx(tf)  # on time
    assert ctl.stats["replans"] >= 1


@pytest.mark.parametrize(
    "push",
    [(3.0, 0.0, 0.0, 1.5), (2.0, 0.0, 0.0, 2.8), (2.0, -0.5, 0.5, 0.0), (4.5, 0.15, 0.1, 0.0)],
)
def test_without_replan_the_tracking_alone_does_not_recover(push) -> None:  # type: ignore[no-untyped-def]
    # the contrast: replan=None tracks the old design and ends centimetres to metres off
    # after the larger pushes (a lateral 0.7 m one early is caught up by the feedback)
    start = (-2.0, 1.0, 0.0)
    on = TBGRobotController(6.0, 0.75)
    off = TBGRobotController(6.0, 0.75, replan=None)
    e_on, h_on = _end(simulate(on, start, rate=50, push=push))
    e_off, h_off = _end(simulate(off, start, rate=50, push=push))
    assert e_on < 1e-4 and h_on < 1e-4
    assert on.stats["replans"] >= 1 and off.stats["replans"] == 0
    if push[0] >= 3.0 or abs(push[3]) > 2.0:
        assert e_off > 0.02 or h_off > math.radians(5.0), (e_off, h_off)


def test_small_deviations_do_not_replan() -> None:
    # a push below both thresholds is left to the feedback: no new run
    ctl = TBGRobotController(6.0, 0.75)
    run = simulate(ctl, (-2.0, 1.0, 0.0), rate=50, push=(2.0, 0.02, 0.02, 0.2))
    assert ctl.stats["replans"] == 0 and ctl.runs == 1
    assert _end(run)[0] < 1e-3


def test_a_replan_the_limits_cannot_meet_arrives_later() -> None:
    # turned round 2 s before the arrival, a robot with a wheel limit cannot make it in
    # time: the new run is stretched (ctl.delay) and arrives on target then
    robot = DifferentialDrive(0.05, 0.3)
    lim = Limits(wheel_speed_max=30.0)
    ctl = TBGRobotController(6.0, 0.75, robot=robot, limits=lim)
    with warnings.catch_warnings():
        warnings.simplefilter("error", LimitWarning)  # the re-plan itself does not warn
        ctl.start(0.0, (-2.0, 1.0, 0.0))
    h = 0.02
    from tbgcontrol.plant import arc

    pose = (-2.0, 1.0, 0.0)
    t, peak = 0.0, 0.0
    while t < ctl.tf + 1.0 - 1e-9:
        if abs(t - 4.0) < 1e-9:
            pose = (pose[0], pose[1], pose[2] + 3.0)
        v, w = ctl.sample_command(t, pose, h)
        right, left = (v + 0.15 * w) / 0.05, (v - 0.15 * w) / 0.05
        peak = max(peak, abs(right), abs(left))
        pose = tuple(float(c) for c in arc(*pose, v, w, h))  # type: ignore[assignment]
        t = round(t + h, 9)
    assert ctl.stats["replans"] == 1 and ctl.delay > 0.0
    assert ctl.tf == pytest.approx(6.0 + ctl.delay)
    assert math.hypot(pose[0], pose[1]) < 1e-3 and abs(float(wrap_angle(pose[2]))) < 1e-3
    assert peak <= 30.0 + 1e-9


def test_replan_is_checked() -> None:
    for bad in [(0.1,), (0.0, 1.0), (0.1, -1.0), "x", (math.nan, 1.0)]:
        with pytest.raises(TBGInputError, match="replan"):
            TBGRobotController(6.0, 0.75, replan=bad)  # type: ignore[arg-type]
    # under declared noise the thresholds are at least 5 sigma
    ctl = TBGRobotController(6.0, 0.75, noise=(0.05, 0.3))
    assert ctl.replan == (pytest.approx(0.25), pytest.approx(1.5))


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    r=st.floats(0.5, 3.0),
    phi=st.floats(-math.pi, math.pi),
    th=st.floats(-math.pi, math.pi),
    tf=st.floats(4.0, 10.0),
    frac=st.floats(0.5, 0.92),
    d=st.floats(0.01, 0.09),
    a=st.floats(-math.pi, math.pi),
    dth=st.floats(-0.6, 0.6),
    rate=st.sampled_from([20.0, 50.0]),
)
def test_a_small_push_late_in_the_run_is_never_made_worse(  # type: ignore[no-untyped-def]
    r, phi, th, tf, frac, d, a, dth, rate
) -> None:
    # a push below the re-plan's thresholds (1-9 cm, up to 0.6 rad) with 0.6 s or more
    # left: the tracking brings the robot back (the same as without re-plans), or, once
    # the reference has (nearly) arrived with the robot still off it, a new run does, and
    # a new run is law (19) from where the robot is: exact at the tf it was given
    t_push = min(frac * tf, tf - 0.6)
    t_push = math.floor(t_push * rate) / rate
    start = (r * math.cos(phi), r * math.sin(phi), th)
    push = (t_push, d * math.cos(a), d * math.sin(a), dth)
    on = TBGRobotController(tf, 0.75)
    off = TBGRobotController(tf, 0.75, replan=None)
    e_on, h_on = _end(simulate(on, start, rate=rate, push=push))
    e_off, h_off = _end(simulate(off, start, rate=rate, push=push))
    assert on.tf == pytest.approx(tf)  # on time
    if on.stats["replans"]:
        assert e_on < 1e-4 and h_on < 1e-4, (e_on, h_on)
    else:
        assert (e_on, h_on) == (pytest.approx(e_off, abs=1e-9), pytest.approx(h_off, abs=1e-9))


@pytest.mark.parametrize(
    ("tf", "start", "push"),
    [
        (4.1, (-2.0, 1.0, 0.0), (3.44, 0.0075, 0.058, 0.05)),
        (6.0, (-2.0, 1.0, 0.0), (4.5, 0.05, 0.05, 0.0)),
        (9.3, (1.5, -1.0, 2.0), (8.34, 0.024, -0.05, 0.11)),
    ],
)
def test_a_late_push_is_replanned_once_the_reference_has_arrived(tf, start, push) -> None:  # type: ignore[no-untyped-def]
    # the contrast: tracking alone ends centimetres off (its lateral correction scales
    # with the reference's speed, gone at the end), the re-plan on target
    on = TBGRobotController(tf, 0.75)
    off = TBGRobotController(tf, 0.75, replan=None)
    e_on, h_on = _end(simulate(on, start, rate=50, push=push))
    e_off, h_off = _end(simulate(off, start, rate=50, push=push))
    assert on.stats["replans"] == 1 and on.tf == pytest.approx(tf)
    assert e_on < 1e-4 and h_on < 1e-4, (e_on, h_on)
    assert e_off > 0.01, (e_off, h_off)


def test_a_robot_turned_round_near_the_goal_is_left_to_the_feedback() -> None:
    # 2 cm from the goal, 1 s before the arrival, turned by 3 rad: a new run would be a
    # maneuver of that size with a near half turn (``REPLAN_MIN_DISTANCE``,
    # ``REPLAN_NEAR_TURN``), which a physical robot with latency does not follow; the
    # feedback turns it back, the final alignment brings the heading home, and the 6.4 mm
    # it is left aside the goal's axis is closed by a side-step (two shallow runs after tf:
    # to a point of the axis, then along it), exactly, 3.5 s later
    from tbgcontrol.plant import arc
    from tbgcontrol.robot.loop import REPLAN_MIN_DISTANCE

    robot = DifferentialDrive(0.05, 0.3)
    ctl = TBGRobotController(6.0, 0.75, robot=robot, limits=Limits(wheel_speed_max=30.0))
    ctl.start(0.0, (-2.0, 1.0, 0.0))
    pose, t, h, peak = (-2.0, 1.0, 0.0), 0.0, 0.02, 0.0
    while t < ctl.tf + 2.0 - 1e-9:
        if abs(t - 5.0) < 1e-9:
            assert math.hypot(pose[0], pose[1]) < 0.5 * REPLAN_MIN_DISTANCE
            pose = (pose[0], pose[1], pose[2] + 3.0)
        v, w = ctl.sample_command(t, pose, h)
        assert math.isfinite(v) and math.isfinite(w)
        peak = max(peak, abs(v + 0.15 * w) / 0.05, abs(v - 0.15 * w) / 0.05)
        pose = tuple(float(c) for c in arc(*pose, v, w, h))  # type: ignore[assignment]
        t = round(t + h, 9)
    assert ctl.stats["replans"] == 0 and ctl.stats["sidesteps"] == 1 and ctl.tf > 6.0
    assert math.hypot(pose[0], pose[1]) < 1e-9 and abs(float(wrap_angle(pose[2]))) < 1e-9
    assert peak <= 30.0 + 1e-9
