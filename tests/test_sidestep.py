"""The side-step after tf: a robot left aside the goal's axis (the final alignment moves it
along its heading only) is brought onto the goal by two shallow law-(19) runs."""

from __future__ import annotations

import math

import pytest

from tbgcontrol import DifferentialDrive, Limits, TBGRobotController
from tbgcontrol.geometry import wrap_angle
from tbgcontrol.plant import arc
from tbgcontrol.robot.loop import SIDE_TURN


def _drive(ctl, start, h, push=None, latency_ticks=0, t_extra=6.0):  # type: ignore[no-untyped-def]
    """An exact plant (delayed by ``latency_ticks``) from ``start``; ``push`` = (t, dx, dy)
    moves it once. Returns the final pose, the largest |heading| after the push, the
    largest wheel speed (rad/s, r 0.05 m, track 0.3 m) and the commands."""
    ctl.start(0.0, start)
    pose, t, big, peak = start, 0.0, 0.0, 0.0
    pending = [(0.0, 0.0)] * latency_ticks
    cmds = []
    while t < ctl.tf + t_extra - 1e-9:
        if push is not None and abs(t - push[0]) < 1e-9:
            pose = (pose[0] + push[1], pose[1] + push[2], pose[2])
        v, w = ctl.sample_command(t, pose, h)
        assert math.isfinite(v) and math.isfinite(w)
        cmds.append((t, v, w))
        peak = max(peak, abs(v + 0.15 * w) / 0.05, abs(v - 0.15 * w) / 0.05)
        pending.append((v, w))
        va, wa = pending.pop(0)
        pose = tuple(float(c) for c in arc(*pose, va, wa, h))
        if push is not None and t > push[0]:
            big = max(big, abs(float(wrap_angle(pose[2]))))
        t = round(t + h, 9)
    return pose, big, peak, cmds


@pytest.mark.parametrize("aside", [0.008, -0.03, 0.045])
@pytest.mark.parametrize("along", [0.0, 0.004, -0.02])
def test_a_robot_pushed_aside_after_tf_side_steps_onto_the_goal(aside, along) -> None:
    """Pushed 8-45 mm across the goal heading 0.5 s after its arrival at 6 s (below any
    re-trigger: there is none by default): the alignment holds, then the side-step brings
    it back, exactly, never turning far from the goal heading (law (19) from there would
    turn by a half turn)."""
    robot = DifferentialDrive(0.05, 0.3)
    ctl = TBGRobotController(6.0, 0.75, robot=robot, limits=Limits(wheel_speed_max=30.0))
    pose, big, peak, _ = _drive(ctl, (-2.0, 1.0, 0.3), 0.02, push=(6.5, along, aside))
    assert ctl.stats["sidesteps"] == 1 and ctl.tf > 6.0
    assert math.hypot(pose[0], pose[1]) < 1e-9 and abs(float(wrap_angle(pose[2]))) < 1e-9
    assert big < 2.0 * SIDE_TURN  # shallow (its first run turns by at most SIDE_TURN)
    assert peak <= 30.0 + 1e-9


def test_within_the_threshold_or_off_there_is_no_side_step() -> None:
    robot = DifferentialDrive(0.05, 0.3)
    lim = Limits(wheel_speed_max=30.0)
    ctl = TBGRobotController(6.0, 0.75, robot=robot, limits=lim)
    pose, _, _, _ = _drive(ctl, (-2.0, 1.0, 0.3), 0.02, push=(6.5, 0.0, 0.004))
    assert ctl.stats["sidesteps"] == 0 and ctl.tf == 6.0
    assert pose[1] == pytest.approx(0.004, abs=1e-6)  # within 5 mm: left there
    # beyond about 5 cm aside (SIDE_AXIS_MAX) it is a push, for ``retrigger``
    ctl = TBGRobotController(6.0, 0.75, robot=robot, limits=lim)
    pose, _, _, _ = _drive(ctl, (-2.0, 1.0, 0.3), 0.02, push=(6.5, 0.0, 0.1))
    assert ctl.stats["sidesteps"] == 0 and pose[1] == pytest.approx(0.1, abs=1e-6)
    ctl = TBGRobotController(6.0, 0.75, robot=robot, limits=lim, sidestep=None)
    pose, _, _, _ = _drive(ctl, (-2.0, 1.0, 0.3), 0.02, push=(6.5, 0.0, 0.02))
    assert ctl.stats["sidesteps"] == 0 and ctl.tf == 6.0
    assert pose[1] == pytest.approx(0.02, abs=1e-6)  # the alignment cannot move it aside


def test_a_side_step_under_latency_is_planned_from_where_the_robot_will_be() -> None:
    """Two ticks of declared latency on a plant delayed by two ticks: the trigger and the
    runs are designed from the pose predicted through the commands in flight."""
    ctl = TBGRobotController(5.0, 0.75, latency=0.04)
    pose, _, _, _ = _drive(ctl, (1.0, 2.0, 0.3), 0.02, push=(5.6, 0.0, 0.015), latency_ticks=2)
    assert ctl.stats["sidesteps"] == 1
    assert math.hypot(pose[0], pose[1]) < 1e-8 and abs(float(wrap_angle(pose[2]))) < 1e-8
    # an on-target arrival under latency does not side-step (the measured pose lags)
    ctl = TBGRobotController(4.0, 0.75, latency=1.0, learn_slip=False)
    pose, _, _, _ = _drive(ctl, (-1.0, 0.5, 0.2), 0.005, latency_ticks=200, t_extra=1.0)
    assert ctl.stats["sidesteps"] == 0 and math.hypot(pose[0], pose[1]) < 1e-9


def test_beyond_the_retrigger_tolerance_a_corrective_run_goes_instead() -> None:
    ctl = TBGRobotController(4.0, 0.75, retrigger=(0.01, 0.1))
    pose, _, _, _ = _drive(ctl, (-2.0, 1.0, 0.3), 0.02, push=(4.5, 0.0, 0.03))
    assert ctl.stats["sidesteps"] == 0 and ctl.runs == 2  # the corrective run
    assert math.hypot(pose[0], pose[1]) < 1e-9


def test_a_start_during_a_side_step_is_planned_to_the_goal() -> None:
    """The side-step's first run moves the goal frame to a point of the goal's axis: a new
    start in the middle of it plans to the goal again."""
    ctl = TBGRobotController(4.0, 0.75)
    ctl.start(0.0, (-2.0, 1.0, 0.3))
    pose, t, h = (-2.0, 1.0, 0.3), 0.0, 0.02
    while ctl.stats["sidesteps"] == 0 or t < ctl.t0 + 5.0:
        if abs(t - 4.5) < 1e-9:
            pose = (pose[0], pose[1] + 0.02, pose[2])
        v, w = ctl.sample_command(t, pose, h)
        pose = tuple(float(c) for c in arc(*pose, v, w, h))
        t = round(t + h, 9)
        assert t < 20.0
    goal = tuple(float(g) for g in ctl.goal)
    assert goal == (0.0, 0.0, 0.0)
    ctl.start(t, (1.0, 1.0, 0.0))
    assert tuple(float(g) for g in ctl.goal) == (0.0, 0.0, 0.0)
    assert ctl.r0 == pytest.approx(math.sqrt(2.0))
