"""SkidSteerController and fit_skid_steer on a kinematic skid-steer model (no engine).

The model: a rigid body whose no-slip point, ``d`` m behind the axle centre, moves as a
unicycle at the commanded speed and ``g`` times the commanded (geometric) turn rate; the
axle centre is that point plus ``d`` along the heading. Its exact motion under a held
command is an arc of the no-slip point.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from tbgcontrol import DifferentialDrive, Limits, LimitWarning, TBGInputError, TBGRobotController
from tbgcontrol.robot.skid import SkidSteerController, fit_skid_steer

R, TRACK = 0.17775, 0.5708


def _arc(
    p: tuple[float, float, float], v: float, w: float, dt: float
) -> tuple[float, float, float]:
    half = 0.5 * w * dt
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-6 else math.sin(half) / half
    d = v * dt * sinc
    return p[0] + d * math.cos(p[2] + half), p[1] + d * math.sin(p[2] + half), p[2] + 2 * half


def drive(
    ctl: object,
    start: tuple[float, float, float],
    d: float,
    g: float,
    rate: float = 50.0,
    t_after: float = 0.5,
    push: tuple[float, tuple[float, float]] | None = None,
) -> tuple[np.ndarray, list[tuple[float, float]], float]:
    """Closed loop on the kinematic skid steer; returns the axle-centre poses, the
    commands and the arrival time the controller reported at the end."""
    h = 1.0 / rate
    x, y, th = start
    p = (x - d * math.cos(th), y - d * math.sin(th), th)  # the no-slip point
    ctl.start(0.0, start)  # type: ignore[attr-defined]
    poses, cmds = [], []
    k = 0
    while k * h <= ctl.tf + t_after:  # type: ignore[attr-defined]
        t = k * h
        if push is not None and abs(t - push[0]) < 0.5 * h:
            p = (p[0] + push[1][0], p[1] + push[1][1], p[2])
        axle = (p[0] + d * math.cos(p[2]), p[1] + d * math.sin(p[2]), p[2])
        poses.append(axle)
        v, w = ctl.sample_command(t, axle, h)  # type: ignore[attr-defined]
        cmds.append((v, w))
        p = _arc(p, v, g * w, h)
        k += 1
    return np.array(poses), cmds, float(ctl.tf)  # type: ignore[attr-defined]


def _err(pose: np.ndarray, goal: tuple[float, float, float]) -> tuple[float, float]:
    dth = (pose[2] - goal[2] + math.pi) % (2 * math.pi) - math.pi
    return float(math.hypot(pose[0] - goal[0], pose[1] - goal[1])), abs(float(dth))


@pytest.mark.parametrize("start", [(-2.0, 1.0, 0.0), (1.5, -1.0, 2.0), (0.0, 2.0, 0.0)])
def test_arrives_on_a_skid_steer_that_the_axle_centre_law_misses(start) -> None:  # type: ignore[no-untyped-def]
    d, g, goal = 0.17, 0.35, (0.3, -0.2, 0.5)
    robot = DifferentialDrive(R, TRACK)
    skid = SkidSteerController(
        8.0, 0.75, goal=goal, robot=robot, offset=d, turn_gain=g, replan=None
    )
    poses, _, tf = drive(skid, start, d, g)
    assert tf == pytest.approx(8.0)
    e, h = _err(poses[-1], goal)
    assert e < 1e-3 and h < math.radians(0.1), (e, h)
    # the same loop on the axle centre, told nothing about the skid, ends off by about
    # the offset times the heading it turns late
    plain = TBGRobotController(8.0, 0.75, goal=goal, robot=robot)
    poses2, _, _ = drive(plain, start, d, g)
    assert _err(poses2[-1], goal)[0] > 10 * e


def test_commands_are_geometric_and_the_plan_uses_the_effective_track() -> None:
    d, g = 0.15, 0.3
    top = 6.0
    robot = DifferentialDrive(R, TRACK)
    lim = Limits(wheel_speed_max=top)
    skid = SkidSteerController(
        6.0, 0.75, robot=robot, limits=lim, offset=d, turn_gain=g, replan=None
    )
    start = (1.5, -1.0, 2.0)
    with pytest.warns(UserWarning, match="stretched"):
        poses, cmds, tf = drive(skid, start, d, g)
    # the stretch is the plan of the no-slip point's run with the effective track
    eff = DifferentialDrive(R, TRACK / g)
    want = lim.shortest_tf(skid._point(start), skid.inner.goal, 0.75, eff)
    assert tf == pytest.approx(want, rel=1e-9)
    # the wheel speeds sent (the geometric command's) stay inside the limit, though the
    # robot turns only g times the geometric turn; and the limit is used: the plan is
    # not stretched further than the real turn needs
    peak = max(max(abs(a) for a in skid.wheel_speeds(v, w)) for v, w in cmds)
    assert 0.8 * top < peak <= top * (1 + 1e-9)
    assert _err(poses[-1], (0.0, 0.0, 0.0))[0] < 2e-3


def test_a_push_mid_run_is_replanned_to_the_same_arrival() -> None:
    d, g = 0.16, 0.4
    robot = DifferentialDrive(R, TRACK)
    skid = SkidSteerController(8.0, 0.75, robot=robot, offset=d, turn_gain=g, replan=0.05)
    poses, _, tf = drive(skid, (-2.0, 1.0, 0.0), d, g, push=(1.0, (-0.8, 0.0)))
    assert skid.replans == 1
    assert tf == pytest.approx(8.0)  # the new run arrives when the first would have
    e, h = _err(poses[-1], (0.0, 0.0, 0.0))
    assert e < 2e-3 and h < math.radians(0.2)
    # a push below the bound is left to the tracking loop
    skid2 = SkidSteerController(8.0, 0.75, robot=robot, offset=d, turn_gain=g)
    poses2, _, tf2 = drive(skid2, (-2.0, 1.0, 0.0), d, g, push=(1.0, (-0.1, 0.0)))
    assert skid2.replans == 0 and tf2 == pytest.approx(8.0)
    assert _err(poses2[-1], (0.0, 0.0, 0.0))[0] < 2e-3


def test_fit_recovers_offset_and_turn_gain_of_a_known_body() -> None:
    d, g, h = 0.14, 0.3, 0.02
    rng = np.random.default_rng(1)
    p = (0.0, 0.0, 0.0)  # no-slip point
    t, poses, wheels = [], [], []
    right = left = 0.0
    for k in range(400):
        if k % 50 == 0:
            right, left = rng.uniform(-5, 5, 2)
        axle = (p[0] + d * math.cos(p[2]), p[1] + d * math.sin(p[2]), p[2])
        t.append(k * h)
        poses.append(axle)
        wheels.append((right, left))
        v = 0.5 * R * (right + left)
        w = g * R * (right - left) / TRACK
        p = _arc(p, v, w, h)
    offset, gain = fit_skid_steer(t, poses, wheels, R, TRACK, quantile=0.5)
    assert offset == pytest.approx(d, rel=1e-2)
    assert gain == pytest.approx(g, rel=1e-2)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"turn_gain": 1.5}, "turn_gain"),
        ({"turn_gain": 0.0}, "turn_gain"),
        ({"offset": math.nan}, "offset"),
        ({"replan": 0.0}, "replan distance"),
        ({"max_replans": -1}, "max_replans"),
        ({"goal": (0.0, 0.0)}, "goal"),
    ],
)
def test_bad_input_names_the_value(kw, match) -> None:  # type: ignore[no-untyped-def]
    args = {"robot": DifferentialDrive(R, TRACK), **kw}
    with pytest.raises(TBGInputError, match=match):
        SkidSteerController(5.0, 0.75, **args)


def test_fit_rejects_a_drive_that_does_not_turn() -> None:
    t = np.arange(10) * 0.02
    poses = np.c_[0.1 * t, np.zeros(10), np.zeros(10)]
    with pytest.raises(TBGInputError, match="turns too little"):
        fit_skid_steer(t, poses, np.ones((10, 2)), R, TRACK)


# -- the model learned on-line (offset and turn_gain not given) ---------------------------


@pytest.mark.parametrize(
    ("d", "g", "start"),
    [
        (0.17, 0.35, (-2.0, 1.0, 0.0)),
        (0.18, 0.13, (0.0, 2.0, 0.0)),
        (-0.05, 0.6, (-0.3, 0.0, math.pi)),
        (0.1, 0.25, (1.5, -1.0, 2.0)),
    ],
)
def test_the_model_is_learned_on_line_from_the_geometric_track_alone(d, g, start) -> None:  # type: ignore[no-untyped-def]
    # the kinematic skid steer follows the model exactly: the fit recovers it from the
    # first turn, and the run ends where the calibrated controller's does
    goal = (0.3, -0.2, 0.5)
    top, acc = 8.0, 20.0
    lim = Limits(wheel_speed_max=top, wheel_accel_max=acc)
    robot = DifferentialDrive(R, TRACK)
    skid = SkidSteerController(8.0, 0.75, goal=goal, robot=robot, limits=lim)
    assert skid.learn_offset and skid.learn_gain
    with warnings.catch_warnings():  # the first plan may be stretched (geometric turn)
        warnings.simplefilter("ignore", LimitWarning)
        poses, cmds, tf = drive(skid, start, d, g)
    assert skid.offset == pytest.approx(d, abs=1e-3)
    assert skid.turn_gain == pytest.approx(g, rel=1e-2)
    assert skid.model_updates >= 1 and skid.stats["model_updates"] == skid.model_updates
    assert tf >= 8.0  # the arrival kept, or later if the learned turn needs it
    e, h = _err(poses[-1], goal)
    assert e < 1e-3 and h < math.radians(0.1), (e, h)
    # the wheel speeds sent never exceed the limit, and never step by more than the wheel
    # acceleration limit allows, across the model changes too (the new inner loop takes
    # over the moving robot's last command)
    wheels = np.array([skid.wheel_speeds(v, w) for v, w in cmds])
    assert np.abs(wheels).max() <= top * (1 + 1e-9)
    steps = np.abs(np.diff(wheels, axis=0))
    assert steps.max() <= acc / 50.0 * (1 + 1e-9), steps.max()


def test_a_learned_model_is_kept_for_the_next_run() -> None:
    d, g = 0.17, 0.3
    robot = DifferentialDrive(R, TRACK)
    skid = SkidSteerController(8.0, 0.75, robot=robot)
    drive(skid, (-2.0, 1.0, 0.0), d, g)
    learned = (skid.offset, skid.turn_gain)
    assert learned == (pytest.approx(d, abs=1e-3), pytest.approx(g, rel=1e-2))
    # a second goal: started on the learned model, nothing to change, the run is the
    # calibrated controller's
    poses, _, tf = drive(skid, (1.5, -1.0, 2.0), d, g)
    assert skid.model_updates == 0 and tf == pytest.approx(8.0)
    assert (skid.offset, skid.turn_gain) == learned
    e, h = _err(poses[-1], (0.0, 0.0, 0.0))
    assert e < 1e-3 and h < math.radians(0.1)


def test_only_what_is_not_given_is_learned() -> None:
    d, g = 0.12, 0.4
    robot = DifferentialDrive(R, TRACK)
    skid = SkidSteerController(8.0, 0.75, robot=robot, turn_gain=g)  # offset learned
    drive(skid, (-2.0, 1.0, 0.0), d, g)
    assert skid.turn_gain == g and skid.offset == pytest.approx(d, abs=1e-3)
    skid = SkidSteerController(8.0, 0.75, robot=robot, offset=d)  # turn gain learned
    drive(skid, (-2.0, 1.0, 0.0), d, g)
    assert skid.offset == d and skid.turn_gain == pytest.approx(g, rel=1e-2)
    # with a yaw servo the driver changes the wheel speeds sent: without measured wheel
    # speeds the turn gain cannot be told (kept), the offset still is
    skid = SkidSteerController(8.0, 0.75, robot=robot, yaw_servo=True)
    drive(skid, (-2.0, 1.0, 0.0), d, 1.0)  # the servo makes the commanded turn
    assert skid.turn_gain == 1.0 and skid.offset == pytest.approx(d, abs=1e-3)


def test_learn_true_goes_on_from_a_model_given_and_false_learns_nothing() -> None:
    d, g = 0.15, 0.3
    robot = DifferentialDrive(R, TRACK)
    # from a model off by 5 cm and 50 %: learned again
    skid = SkidSteerController(8.0, 0.75, robot=robot, offset=0.1, turn_gain=0.45, learn=True)
    poses, _, _ = drive(skid, (-2.0, 1.0, 0.0), d, g)
    assert skid.offset == pytest.approx(d, abs=1e-3)
    assert skid.turn_gain == pytest.approx(g, rel=1e-2)
    assert _err(poses[-1], (0.0, 0.0, 0.0))[0] < 1e-3
    # learn=False: the plain axle-centre model, kept
    skid = SkidSteerController(8.0, 0.75, robot=robot, learn=False)
    drive(skid, (-2.0, 1.0, 0.0), d, g)
    assert (skid.offset, skid.turn_gain, skid.model_updates) == (0.0, 1.0, 0)
    with pytest.raises(TBGInputError, match="learn"):
        SkidSteerController(8.0, 0.75, robot=robot, learn=1)  # type: ignore[arg-type]


def test_the_inner_loop_runs_without_the_governor_unless_asked() -> None:
    # the skid steer re-plans a run the robot left on its own timing, which the governor
    # would move; asked for, it is on
    robot = DifferentialDrive(R, TRACK)
    assert SkidSteerController(8.0, 0.75, robot=robot).inner.governor is None
    assert SkidSteerController(8.0, 0.75, robot=robot, governor=0.02).inner.governor == 0.02


@pytest.mark.parametrize(
    ("d", "g", "start", "given"),
    [
        (0.15, 0.3, (-2.0, 1.0, 0.0), (0.05, 0.4)),
        (0.1, 0.25, (1.5, -1.0, 2.0), (0.2, 0.25)),
        (-0.05, 0.6, (0.0, 2.0, 0.0), (0.1, 0.5)),
    ],
)
def test_a_model_learned_too_late_for_a_new_run_moves_the_offset_in_place(  # type: ignore[no-untyped-def]
    d, g, start, given
) -> None:
    # replan_min_time longer than the run: every model change comes too late for a new
    # run. The offset is changed in place (the axle centre arrives at the goal, not the
    # given offset's error, |d - offset| along the heading, away from it); the turn gain
    # waits for the next start
    robot = DifferentialDrive(R, TRACK)
    skid = SkidSteerController(
        8.0, 0.75, robot=robot, offset=given[0], turn_gain=given[1], learn=True,
        replan_min_time=100.0,
    )  # fmt: skip
    poses, _, tf = drive(skid, start, d, g)
    assert skid.runs == 1 and tf == pytest.approx(8.0)  # no new run
    assert skid.offset == pytest.approx(d, abs=1e-3)
    assert skid.turn_gain == given[1]  # kept for this run ...
    assert skid.next_model == (pytest.approx(d, abs=1e-3), pytest.approx(g, rel=1e-2))
    assert skid.model_updates == 1  # (one change, not one per later fit)
    e, h = _err(poses[-1], (0.0, 0.0, 0.0))
    assert e < 5e-3 and h < math.radians(0.5), (e, h)
    # ... and the next run plans on it
    skid.start(0.0, start)
    assert skid.turn_gain == pytest.approx(g, rel=1e-2) and skid.next_model[1] == skid.turn_gain
    # the same robot told nothing new (learn=False) ends outside the 5 mm bound, and many
    # times the learned run's error off
    fixed = SkidSteerController(
        8.0, 0.75, robot=robot, offset=given[0], turn_gain=given[1], learn=False
    )
    poses, _, _ = drive(fixed, start, d, g)
    e_fixed = _err(poses[-1], (0.0, 0.0, 0.0))[0]
    assert e_fixed > 5e-3 and e_fixed > 5.0 * e, (e_fixed, e)
