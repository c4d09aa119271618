"""The node's skid-steer mode: its parameters, the controller the core builds, the plan, and
a skid steer driven by the core (no ROS); over real DDS with the physics Husky (slow).

The skid steer here is modelled in the test itself: its no-slip point, ``offset`` m behind
the axle centre, moves on the exact arc of ``(v, gain * omega)`` (the turn the robot makes
of the geometric turn ``omega`` commanded), and the axle centre, rigidly ahead of it,
slides sideways.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from tbgcontrol import SkidSteerController, TBGInputError, TBGRobotController
from tbgcontrol.ros._core import ARRIVED, RUNNING, ControllerCore, library_support
from tbgcontrol.ros._params import CONTROLLER_PARAMS, controller_config, help_table
from tbgcontrol.ros._path import designed_path

from .conftest import needs_rclpy
from .test_arrival import xi
from .test_core import exact_arc, wrap

GEOMETRY = {"wheel_radius": 0.17775, "track": 0.5708}
SKID = {**GEOMETRY, "skid_offset": 0.18, "skid_turn_gain": 0.13}


def skid_arc(pose, v: float, w_real: float, dt: float, offset: float):
    """The axle centre of a skid steer whose no-slip point (``offset`` m behind it) moves on
    the exact arc of ``(v, w_real)`` for ``dt`` s."""
    x, y, th = pose
    px, py, pth = exact_arc(x - offset * math.cos(th), y - offset * math.sin(th), th, v, w_real, dt)
    return px + offset * math.cos(pth), py + offset * math.sin(pth), pth


# -- parameters ------------------------------------------------------------------------------
def test_the_skid_parameters_default_to_a_differential_drive() -> None:
    cfg = controller_config(GEOMETRY)
    assert (cfg.skid_offset, cfg.skid_turn_gain, cfg.skid_yaw_servo) == (0.0, 1.0, False)
    assert not cfg.skid and cfg.skid_params == []
    # and the help table lists them with their units
    text = help_table(CONTROLLER_PARAMS)
    assert "skid_offset" in text and "skid_turn_gain" in text and "skid_yaw_servo" in text


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"skid_turn_gain": 0.0}, r"parameter skid_turn_gain must lie in \(0, 1\], got 0.0"),
        ({"skid_turn_gain": 1.2}, r"parameter skid_turn_gain must lie in \(0, 1\], got 1.2"),
        ({"skid_turn_gain": -0.3}, r"skid_turn_gain must lie in \(0, 1\]"),
        ({"skid_turn_gain": math.nan}, "parameter skid_turn_gain must be finite"),
        ({"skid_turn_gain": "low"}, "parameter skid_turn_gain must be a number"),
        ({"skid_offset": math.inf}, r"parameter skid_offset \(m\) must be finite"),
        ({"skid_offset": True}, r"parameter skid_offset \(m\) must be a number"),
        ({"skid_yaw_servo": 1}, "parameter skid_yaw_servo must be true or false"),
    ],
)
def test_bad_skid_values_are_refused_naming_the_parameter(values, message) -> None:
    with pytest.raises(TBGInputError, match=message) as info:
        controller_config({**GEOMETRY, **values})
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "values",
    [
        {"skid_offset": 0.18},
        {"skid_offset": -0.05},
        {"skid_turn_gain": 0.5},
        {"skid_yaw_servo": True},
        {"skid_offset": 0.18, "skid_turn_gain": 0.5, "wheel_radius": 0.1},  # no track
    ],
)
def test_a_skid_parameter_needs_the_wheel_radius_and_track(values) -> None:
    first = next(k for k in ("skid_offset", "skid_turn_gain", "skid_yaw_servo") if k in values)
    with pytest.raises(TBGInputError, match=f"^parameter {first} needs wheel_radius and track"):
        controller_config(values)
    assert controller_config({**GEOMETRY, **values}).skid  # with them it is a skid steer


def test_this_tbgcontrol_supports_the_skid_mode() -> None:
    assert library_support()["skid"]


# -- the controller the core builds -----------------------------------------------------------
def test_without_skid_parameters_the_core_builds_the_plain_robot_loop() -> None:
    for params in ({}, GEOMETRY, {**GEOMETRY, "skid_turn_gain": 1.0, "skid_offset": 0.0}):
        ctl = ControllerCore(controller_config(params)).default_controller((1.0, 2.0, 0.5))
        assert type(ctl) is TBGRobotController


@pytest.mark.parametrize(
    "extra",
    [{}, {"skid_yaw_servo": True}, {"wheel_speed_max": 5.4, "wheel_accel_max": 45.6}],
    ids=["plain", "servo", "limits"],
)
def test_with_a_skid_parameter_the_core_builds_a_skid_steer_controller(extra) -> None:
    params = {**SKID, "latency": 0.02, "noise_xy": 0.001, "goal_tolerance_xy": 0.03, **extra}
    cfg = controller_config(params)
    ctl = ControllerCore(cfg).default_controller((1.0, 2.0, 0.5))
    assert isinstance(ctl, SkidSteerController)
    assert (ctl.offset, ctl.turn_gain, ctl.yaw_servo) == (0.18, 0.13, "skid_yaw_servo" in extra)
    # commands in the geometric terms of the robot the user described
    assert (ctl.robot.wheel_radius, ctl.robot.track) == (0.17775, 0.5708)
    assert ctl.goal_axle == (1.0, 2.0, 0.5)
    lim = ctl.limits
    if "wheel_speed_max" in extra:
        assert lim is not None and (lim.wheel_speed_max, lim.wheel_accel_max) == (5.4, 45.6)
    else:
        assert lim is None
    # the other parameters reach its inner loop as they reach the plain one
    inner = ctl.inner
    assert inner.latency == 0.02 and inner.noise == (0.001, 0.0)
    assert inner.retrigger == (0.03, cfg.goal_tolerance_theta)
    assert ctl.tf_nominal == cfg.tf and ctl.beta == cfg.beta


def test_the_warm_up_drives_the_skid_steer_through_a_whole_run() -> None:
    made: list[SkidSteerController] = []

    def make(goal):
        ctl = core.default_controller(goal)
        assert isinstance(ctl, SkidSteerController)
        made.append(ctl)
        return ctl

    core = ControllerCore(controller_config(SKID), make_controller=make)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        core.warm_up()
    (ctl,) = made
    st = ctl.stats
    assert st["calls"] == 50 and st["fallback"] == 0 and st["align"] > 0
    # on the skid steer's own motion (the core's model of it) the run did not stray: the
    # dry run is the run it will be, not re-plans
    assert ctl.replans == 0 and ctl.runs == 1
    assert core.run is None and core.ctl is None


# -- odometry carried forward ----------------------------------------------------------------
@pytest.mark.parametrize("servo", [False, True])
def test_odometry_is_carried_forward_on_the_skid_steer_s_motion(servo: bool) -> None:
    """Between the odometry's stamp and a tick the robot moved under the odometry's own
    twist (the real turn), then under the commands sent, each turning the robot by
    ``skid_turn_gain`` of its geometric turn (all of it with a yaw servo)."""
    cfg = controller_config({**SKID, "skid_yaw_servo": servo})
    core = ControllerCore(cfg)
    pose0 = (0.4, -0.3, 0.7)
    core.on_odom(1.0, 1.0, pose0, "odom", (0.3, 0.2))
    core._record(1.004, (0.5, 2.0))
    core._record(1.012, (0.4, -1.0))
    gain = 1.0 if servo else 0.13
    want = skid_arc(pose0, 0.3, 0.2, 0.004, 0.18)
    want = skid_arc(want, 0.5, 2.0 * gain, 0.008, 0.18)
    want = skid_arc(want, 0.4, -1.0 * gain, 0.008, 0.18)
    assert core.pose_at(1.02) == pytest.approx(want, abs=1e-12)
    # the axle centre slid sideways: it is not where a unicycle at the axle centre would be
    uni = exact_arc(
        *exact_arc(*exact_arc(*pose0, 0.3, 0.2, 0.004), 0.5, 2.0, 0.008), 0.4, -1, 0.008
    )
    assert math.hypot(want[0] - uni[0], want[1] - uni[1]) > 1e-4


# -- the plan ---------------------------------------------------------------------------------
def test_the_plan_is_the_axle_centre_on_the_no_slip_point_s_design() -> None:
    """With an offset, the plan's poses moved back by it (the no-slip point) keep their
    velocity along the heading (a unicycle) and close in on the point's goal as
    ``r0 xi(t)`` (the TBG's closed form); the axle centre itself slides sideways (by
    ``offset * omega``); the plan starts at the start and ends at the goal."""
    start, goal, d, tf, beta = (-2.0, 1.0, 0.3), (0.5, -0.2, 0.4), 0.18, 6.0, 0.75
    t, p = designed_path(start, goal, beta, tf, 2001, offset=d)
    assert p[0] == pytest.approx(start, abs=1e-12)
    assert p[-1, :2] == pytest.approx(goal[:2], abs=1e-15)
    assert wrap(p[-1, 2] - goal[2]) == pytest.approx(0.0, abs=1e-9)
    pt = p.copy()
    pt[:, 0] -= d * np.cos(p[:, 2])
    pt[:, 1] -= d * np.sin(p[:, 2])
    gp = (goal[0] - d * math.cos(goal[2]), goal[1] - d * math.sin(goal[2]))
    s0 = (start[0] - d * math.cos(start[2]), start[1] - d * math.sin(start[2]))
    r = np.hypot(pt[:, 0] - gp[0], pt[:, 1] - gp[1])
    r0 = math.hypot(s0[0] - gp[0], s0[1] - gp[1])
    assert np.max(np.abs(r - r0 * xi(t, tf, beta))) < 1e-4 * r0

    def sideways(q):  # the sideways speed of the points q (midpoint rule), m/s
        dx, dy = np.diff(q[:, 0]), np.diff(q[:, 1])
        th = 0.5 * (p[1:, 2] + p[:-1, 2])
        return (-np.sin(th) * dx + np.cos(th) * dy) / np.diff(t)

    omega = np.diff(p[:, 2]) / np.diff(t)
    assert np.max(np.abs(omega)) > 0.2  # it turns
    assert np.max(np.abs(sideways(pt))) < 1e-3 * np.max(np.abs(omega))
    np.testing.assert_allclose(sideways(p), d * omega, atol=1e-3 * np.max(np.abs(omega)))


# -- a skid steer driven by the core ----------------------------------------------------------
class SkidBench:
    """The core on a fake clock, driving the test's skid steer; odometry every 10 ms."""

    def __init__(self, start, offset: float, gain: float, **params: object) -> None:
        self.cfg = controller_config(params)
        self.core = ControllerCore(self.cfg)
        self.offset, self.gain = offset, gain
        self.t, self.pose, self.cmd = 0.0, start, (0.0, 0.0)
        self.t_odom = -math.inf
        self.logs: list[tuple[str, str]] = []
        self.runs: list = []
        self.cmds: list[tuple[float, float, float]] = []
        self.next = 0.0
        self.tick(0.0)

    def _move(self, dt: float) -> None:
        v, w = self.cmd
        self.pose = skid_arc(self.pose, v, self.gain * w, dt, self.offset)

    def advance(self, t: float) -> None:
        while self.t_odom + 0.01 <= t:
            t_o = max(self.t_odom + 0.01, self.t)
            self._move(t_o - self.t)
            self.t = self.t_odom = t_o
            twist = (self.cmd[0], self.gain * self.cmd[1])
            self.logs += self.core.on_odom(self.t, self.t, self.pose, "odom", twist)
        self._move(t - self.t)
        self.t = t

    def tick(self, t: float) -> None:
        self.advance(t)
        out = self.core.tick(t)
        self.logs += out.logs
        if out.new_run is not None:
            self.runs.append(out.new_run)
        if out.command is not None:
            self.cmd = out.command
            self.cmds.append((t, *out.command))
        self.next = out.next_tick

    def run_until(self, t_end: float) -> None:
        while self.next <= t_end:
            self.tick(self.next)


def test_the_skid_mode_brings_a_skid_steer_to_the_goal_at_its_stamp() -> None:
    """A skid steer that turns at 0.13 of its wheels' turn about a point 0.18 m behind its
    axle centre: the node in skid mode (told those two numbers) has it at the goal at the
    stamp; told only the geometric track it is far off then."""
    start, goal, stamp = (-2.0, 1.0, 0.0), (0.0, 0.0, 0.0), 12.5
    errors = {}
    for mode, params in (("skid", SKID), ("plain", GEOMETRY)):
        b = SkidBench(start, 0.18, 0.13, **params)
        b.run_until(0.5)
        b.core.on_goal(b.t, stamp, goal, "odom")
        b.tick(b.t)
        assert b.core.run is not None and b.core.run.arrival == stamp
        b.run_until(stamp)
        errors[mode] = (math.hypot(*b.pose[:2]), abs(wrap(b.pose[2])))
        if mode == "skid":
            assert b.core.state == ARRIVED
            assert isinstance(b.core.ctl, SkidSteerController) and b.core.ctl.replans == 0
            assert len(b.runs) == 1  # no re-plan, no corrective run: on time
            assert all(math.isfinite(v) and math.isfinite(w) for _, v, w in b.cmds)
    assert errors["skid"][0] < 1e-3 and errors["skid"][1] < math.radians(0.1), errors
    assert errors["plain"][0] > 0.02 or errors["plain"][1] > math.radians(2.0), errors


def test_skid_learn_learns_the_model_on_line_and_keeps_it_for_the_next_goal() -> None:
    """Told only the geometric track and ``skid_learn``, the node learns the skid steer's
    no-slip point and turn gain from the odometry during the first goal (each model change
    announced as a re-plan) and arrives; the second goal starts on the learned model."""
    d, g = 0.18, 0.13
    lim = {"tf": 10.0, "wheel_speed_max": 6.0, "wheel_accel_max": 40.0}
    b = SkidBench((-2.0, 1.0, 0.0), d, g, **GEOMETRY, **lim, skid_learn=True)
    assert b.cfg.skid and b.cfg.skid_params == ["skid_learn"]
    b.core.on_goal(b.t, None, (0.0, 0.0, 0.0), "odom")
    b.tick(b.t)
    while b.core.state != ARRIVED and b.t < 100.0:  # re-plans move the arrival
        b.run_until(b.core.run.arrival)  # type: ignore[union-attr]
    ctl = b.core.ctl
    assert isinstance(ctl, SkidSteerController) and ctl.learn_offset and ctl.learn_gain
    assert ctl.model_updates >= 1 and len(b.runs) >= 1 + ctl.model_updates
    assert any("re-planned" in text for _, text in b.logs)
    assert (ctl.offset, ctl.turn_gain) == (pytest.approx(d, abs=5e-3), pytest.approx(g, rel=0.05))
    assert b.core.skid_model == (ctl.offset, ctl.turn_gain)
    assert b.core.state == ARRIVED
    assert math.hypot(*b.pose[:2]) < 2e-3 and abs(wrap(b.pose[2])) < math.radians(0.2)
    # the next goal: a new controller on the learned model, nothing left to learn
    b.core.on_goal(b.t, None, (1.0, -1.0, 1.0), "odom")
    b.tick(b.t)
    second = b.core.ctl
    assert second is not ctl and isinstance(second, SkidSteerController)
    assert (second.offset, second.turn_gain) == (ctl.offset, ctl.turn_gain)
    b.run_until(b.core.run.arrival)  # type: ignore[union-attr]
    assert second.model_updates == 0 and b.core.state == ARRIVED
    # within what the model learned from odometry (1.5 % off here) leaves: well inside the
    # skid target of 2 cm
    assert math.hypot(b.pose[0] - 1.0, b.pose[1] + 1.0) < 5e-3


def test_a_re_plan_is_a_new_run_with_the_same_arrival() -> None:
    """Pushed 0.8 m farther from the goal early in the run (the no-slip point far off its
    design's distance ``r0 xi(t)``), the skid steer controller starts a new run from there
    arriving when the old one would have: the core announces it (new plan, status) as a
    re-plan, not a push, with the goal's arrival, and the robot arrives then."""
    start, goal, stamp = (-2.0, 1.0, 0.0), (0.0, 0.0, 0.0), 14.0
    b = SkidBench(start, 0.18, 0.13, **SKID)
    b.core.on_goal(b.t, stamp, goal, "odom")
    b.tick(b.t)
    b.run_until(1.5)
    assert b.core.state == RUNNING and len(b.runs) == 1
    x, y, th = b.pose
    b.pose = (x - 0.8, y + 0.4, th)
    t_push = b.next
    b.run_until(t_push)
    assert len(b.runs) == 2, b.logs
    run = b.runs[-1]
    assert run.t0 == t_push and run.arrival == stamp and run.retriggered
    assert run.requested == stamp and not run.stretched
    assert run.start == pytest.approx(b.core.pose_at(t_push), abs=1e-12)
    assert any("re-planned" in text for _, text in b.logs)
    assert not any("pushed" in text for _, text in b.logs)
    ctl = b.core.ctl
    assert isinstance(ctl, SkidSteerController) and ctl.replans == 1
    b.run_until(stamp)
    assert b.core.state == ARRIVED and len(b.runs) == 2
    assert math.hypot(*b.pose[:2]) < 2e-3 and abs(wrap(b.pose[2])) < math.radians(0.2)


def test_a_push_after_the_arrival_is_a_run_from_the_push_to_the_goal() -> None:
    """After the arrival a push re-triggers (the inner loop's corrective run): the core's
    new run starts at the tick that saw it, from the pushed pose, and its arrival is that
    run's own (the controller's ``tf`` counts from its first start, not from the push)."""
    start, goal, stamp = (-1.0, 0.5, 0.3), (0.0, 0.0, 0.0), 6.0
    b = SkidBench(start, 0.18, 0.13, **SKID)
    b.core.on_goal(b.t, stamp, goal, "odom")
    b.tick(b.t)
    b.run_until(stamp + 0.5)
    assert b.core.state == ARRIVED and len(b.runs) == 1
    b.pose = (0.3, -0.2, 0.2)
    t_push = b.next
    b.run_until(t_push)
    assert len(b.runs) == 2 and b.core.state == RUNNING
    run, ctl = b.runs[-1], b.core.ctl
    assert isinstance(ctl, SkidSteerController) and ctl.replans == 0
    assert run.t0 == t_push and run.start == pytest.approx(b.pose, abs=1e-9)
    assert run.arrival == pytest.approx(ctl.inner.t0 + ctl.inner.tf, abs=1e-12)
    assert run.tf == pytest.approx(ctl.inner.tf, abs=1e-12) and run.tf < ctl.tf
    assert any("pushed" in text for _, text in b.logs)
    b.run_until(run.arrival)
    assert b.core.state == ARRIVED
    assert math.hypot(*b.pose[:2]) < 1e-3 and abs(wrap(b.pose[2])) < math.radians(0.1)


class _Relearning:
    """A robot loop that, 1 s into its run, re-plans on a model it learned by replacing its
    inner loop: its ``runs`` starts again at 1, its ``model_updates`` counts the change, its
    arrival (counted from its first start) stays."""

    def __init__(self) -> None:
        self.t0: float | None = None
        self.tf = self.tf_nominal = 5.0
        self.runs = self.replans = self.model_updates = 0

    def start(self, t0, pose0, tf=None) -> None:
        self.t0, self.tf, self.runs = t0, self.tf if tf is None else tf, 1

    def sample_command(self, t, pose, period):
        assert self.t0 is not None
        if t >= self.t0 + 1.0 and self.model_updates == 0:
            self.model_updates, self.runs = 1, 1  # a new inner loop, its first run
        return 0.1, 0.0

    def finished(self, t) -> bool:
        assert self.t0 is not None
        return t >= self.t0 + self.tf


def test_a_run_re_planned_on_a_learned_model_is_announced_though_runs_starts_again() -> None:
    core = ControllerCore(controller_config(SKID), make_controller=lambda goal: _Relearning())
    core.on_odom(0.0, 0.0, (-1.0, 0.0, 0.0), "odom", (0.0, 0.0))
    core.on_goal(0.0, 4.0, (0.0, 0.0, 0.0), "odom")
    out, t, new = core.tick(0.0), 0.0, []
    assert out.new_run is not None and core.run is not None and core.run.arrival == 4.0
    while t < 1.5:
        t = out.next_tick
        core.on_odom(t, t, core.pose_at(t), "odom", (0.1, 0.0))
        out = core.tick(t)
        if out.new_run is not None:
            new.append((t, out.new_run, out.logs))
    assert len(new) == 1
    t_new, run, logs = new[0]
    assert 1.0 <= t_new < 1.0 + 1.25 * core.cfg.period and run.t0 == t_new
    assert run.arrival == 4.0 and run.requested == 4.0 and not run.stretched
    assert any("re-planned" in text for _, text in logs) and core.state == RUNNING


def test_a_goal_at_the_current_pose_holds_the_skid_steer_still() -> None:
    b = SkidBench((1.0, 2.0, 0.5), 0.18, 0.13, **SKID)
    b.run_until(0.2)
    b.core.on_goal(b.t, 3.0, (1.0, 2.0, 0.5), "odom")
    b.tick(b.t)
    assert b.core.state == ARRIVED
    b.run_until(4.0)
    assert all(v == w == 0.0 for _, v, w in b.cmds) and b.pose == (1.0, 2.0, 0.5)


# -- tbg calibrate-skid -----------------------------------------------------------------------
def _calibrate(capsys, *argv: str) -> tuple[int, str, str]:
    from tbgcontrol.cli import main

    code = main(["calibrate-skid", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def _node_params(line: str) -> dict[str, object]:
    """The ``-p NAME:=VALUE`` words of ``line``, each value read as YAML, as rcl does."""
    import yaml

    words = line.split()
    assert words[::2] == ["-p"] * (len(words) // 2) and len(words) % 2 == 0, line
    return {k: yaml.safe_load(v) for k, v in (w.split(":=", 1) for w in words[1::2])}


def test_calibrate_skid_fits_a_recorded_drive(tmp_path, capsys) -> None:
    """A drive of the test's skid steer (no-slip point 0.21 m behind, 0.3 of the geometric
    turn), recorded as poses and wheel speeds: the printed parameters are its offset and
    turn gain, and the node takes them as they are."""
    r, track, d, g, h = 0.11, 0.48, 0.21, 0.3, 0.02
    rows, pose, t = [], (0.3, -0.2, 0.4), 0.0
    for wr, wl, n in ((4.0, -4.0, 150), (-3.0, 3.0, 150), (6.0, 4.0, 150), (3.0, 5.0, 150)):
        for _ in range(n):
            rows.append((t, *pose, wr, wl))
            v, w = r * (wr + wl) / 2.0, r * (wr - wl) / track
            pose = skid_arc(pose, v, g * w, h, d)
            t += h
    drive = tmp_path / "drive.csv"
    lines = ["t,x,y,theta,wheel_right,wheel_left", *(",".join(map(repr, row)) for row in rows)]
    drive.write_text("\n".join(lines) + "\n", encoding="utf-8")
    args = ("--drive", str(drive), "--wheel-radius", str(r), "--track", str(track))
    code, out, err = _calibrate(capsys, *args)
    assert code == 0 and err == "" and out.count("\n") == 1
    params = _node_params(out)
    assert params["skid_offset"] == pytest.approx(d, rel=1e-3)
    assert params["skid_turn_gain"] == pytest.approx(g, rel=1e-4)
    cfg = controller_config(params)
    assert cfg.skid and (cfg.wheel_radius, cfg.track) == (r, track)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (("--robot", "r2d2"), "--robot 'r2d2' is unknown"),
        (("--robot", "husky", "--track", "0.5"), "--track is for --drive"),
        (("--robot", "husky", "--max-torque", "-2"), "--max-torque must be > 0"),
        (("--robot", "husky", "--physics-hz", "500"), "--physics-hz must be >= 1000"),
        (("--robot", "husky", "--friction", "nan"), "--friction must be"),
        (("--drive", "drive.csv", "--wheel-radius", "0.1"), "--drive needs --track"),
        (("--drive", "d.csv", "--wheel-radius", "1", "--track", "1", "--rate", "20"), "--rate is"),
        (("--drive", "missing.csv", "--wheel-radius", "0.1", "--track", "0.5"), "--drive"),
        ((), "one of the arguments --robot --drive is required"),
        (("--robot", "husky", "--drive", "d.csv"), "not allowed with argument"),
    ],
)
def test_calibrate_skid_refuses_bad_flags_in_one_line(
    argv, message, capsys, tmp_path, monkeypatch
) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, err = _calibrate(capsys, *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and message in err, err


@pytest.mark.parametrize(
    "sim",
    [
        {"plant": "physics", "robot": "husky"},
        {"plant": "physics", "robot": "husky", "max_torque": 25, "wheel_speed_max": 4.0},
        {"plant": "physics", "robot": "husky", "friction": 0.6, "physics_hz": 2000.0},
    ],
)
def test_the_simulated_husky_names_the_calibration_of_itself(sim) -> None:
    """``tbg_sim`` with the Husky logs the ``tbg calibrate-skid`` line of the robot it
    simulates: the same robot, motor limits, floor and physics rate, as the calibration
    command reads them; a diffbot or the unicycle gets none."""
    from tbgcontrol.cli import build_parser
    from tbgcontrol.ros._params import calibrate_command, sim_config

    cfg = sim_config(sim)
    line = calibrate_command(cfg)
    assert line is not None and line.startswith("tbg calibrate-skid ")
    args = build_parser().parse_args(line.split()[1:])
    assert args.robot == cfg.robot and args.drive is None
    got = {k: getattr(args, k) for k in ("max_torque", "wheel_speed_max") if getattr(args, k)}
    assert got == cfg.robot_overrides()
    assert (args.friction or 1.0, args.physics_hz or 1000.0) == (cfg.friction, cfg.physics_hz)
    assert calibrate_command(sim_config({"plant": "physics", "robot": "diffbot"})) is None
    assert calibrate_command(sim_config({})) is None


@pytest.mark.slow
def test_calibrate_skid_prints_the_bench_calibration_as_node_parameters(capfd) -> None:
    """``--robot husky`` with motor and floor options: the numbers are those of
    :func:`calibrate_skid` on that bench robot, with its geometry and its wheel limits at
    the bench's headroom; nothing else reaches the standard output (the engine's loader
    warnings included), and the node takes the line as it is."""
    pytest.importorskip("pybullet")
    from tbgcontrol.physics import Bench, husky
    from tbgcontrol.physics.calibrate import calibrate_skid
    from tbgcontrol.physics.laws import HEADROOM

    spec = husky(max_torque=30.0, wheel_speed_max=5.0)
    with Bench(spec, lateral_friction=0.8) as bench:
        offset, gain = calibrate_skid(bench)
    argv = ("--robot", "husky", "--max-torque", "30", "--wheel-speed-max", "5", "--friction", "0.8")
    capfd.readouterr()  # the engine's loader warnings of the bench above
    code, out, _ = _calibrate(capfd, *argv)  # the file descriptors: the engine's C output
    assert code == 0 and out.count("\n") == 1
    params = _node_params(out)
    assert params == pytest.approx(
        {
            "wheel_radius": spec.wheel_radius,
            "track": spec.track,
            "wheel_speed_max": HEADROOM * spec.wheel_speed_max,
            "wheel_accel_max": HEADROOM * spec.wheel_accel_max,
            "skid_offset": offset,
            "skid_turn_gain": gain,
        },
        rel=1e-5,
    )
    assert controller_config(params).skid


# -- over DDS: the physics Husky (slow) -------------------------------------------------------
@needs_rclpy
@pytest.mark.slow
def test_the_physics_husky_in_skid_mode_arrives_over_dds(ros_system) -> None:
    """``tbg_sim plant:=physics robot:=husky`` and the node in skid mode, told the no-slip
    point and turn gain that :func:`~tbgcontrol.physics.calibrate.calibrate_skid` measures
    on a bench Husky: a goal 8 s ahead is stretched to the skid steer controller's own
    arrival (the turn the run needs must fit what the Husky turns), and at that arrival
    (+ 2 periods) the Husky is within the bench's skid target, 2 cm and 2 deg; every
    command is finite and inside the wheel-speed limit the node was given."""
    pytest.importorskip("pybullet")
    from tbgcontrol import DifferentialDrive, Limits, LimitWarning
    from tbgcontrol.physics import Bench, husky
    from tbgcontrol.physics.calibrate import calibrate_skid

    from ._probe import STATUS, to_ns
    from .test_physics_plant import _robot_limits

    spec = husky()
    with Bench(spec) as bench:
        offset, gain = calibrate_skid(bench)
    assert 0.0 < gain < 0.5 and offset > 0.05  # a skid steer, its no-slip point behind
    node = {**_robot_limits(spec), "skid_offset": offset, "skid_turn_gain": gain}
    start, goal, lead, rate = (-2.0, 1.0, 0.0), (0.0, 0.0, 0.0), 8.0, 50.0
    probe, node_p, sim_p = ros_system(
        node=node,
        sim={"x": start[0], "y": start[1], "theta": start[2], "plant": "physics", "robot": "husky"},
    )
    sent = probe.node_now()
    stamp = sent + int(lead * 1e9)
    probe.send_goal(*goal, stamp)
    probe.wait(lambda: any(c == STATUS.EXECUTING for _, c, _ in probe.statuses()), 5.0, "the run")
    first = next(a for _, c, a in probe.statuses() if c == STATUS.EXECUTING)
    # the skid steer controller's plan from that start, independently of the node
    lim = Limits(wheel_speed_max=node["wheel_speed_max"], wheel_accel_max=node["wheel_accel_max"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        ref = SkidSteerController(
            lead, 0.75, goal, robot=DifferentialDrive(spec.wheel_radius, spec.track),
            limits=lim, offset=offset, turn_gain=gain,
        )  # fmt: skip
        ref.start(0.0, start)
    assert first > stamp and (first - sent) * 1e-9 == pytest.approx(ref.tf, abs=0.15)
    probe.wait(
        lambda: any(c == STATUS.SUCCEEDED for _, c, _ in probe.statuses()),
        (first - probe.node_now()) * 1e-9 + 20.0,
        "status arrived",
    )
    codes = list(probe.statuses())
    done = next(i for i, (_, c, _) in enumerate(codes) if c == STATUS.SUCCEEDED)
    arrival = [a for _, c, a in codes[:done] if c == STATUS.EXECUTING][-1]
    assert arrival >= first  # a re-plan keeps the arrival (later only if stretched)
    x, y, th = probe.pose_at(arrival + int(2e9 / rate), timeout=5.0)
    err, head = math.hypot(x - goal[0], y - goal[1]), abs(wrap(th - goal[2]))
    print(f"skid mode over DDS: {err * 1e3:.1f} mm, {math.degrees(head):.2f} deg at the arrival")
    assert err < 0.02 and head < math.radians(2.0), (err, math.degrees(head))
    assert math.hypot(x - start[0], y - start[1]) > 2.0  # it drove the whole way
    # the plan of the run ends at the arrival, at the goal
    plan = probe.plan[-1].msg
    assert to_ns(plan.poses[-1].header.stamp) == arrival
    last = plan.poses[-1].pose.position
    assert math.hypot(last.x - goal[0], last.y - goal[1]) < 1e-9
    cmds = probe.commands()
    assert cmds and all(math.isfinite(v) and math.isfinite(w) for _, v, w in cmds)
    r, half = spec.wheel_radius, 0.5 * spec.track
    peak = max(max(abs(v + half * w), abs(v - half * w)) / r for _, v, w in cmds)
    assert 0.5 * node["wheel_speed_max"] < peak <= node["wheel_speed_max"] * (1 + 1e-9)
    assert node_p.popen.poll() is None and sim_p.popen.poll() is None


@needs_rclpy
@pytest.mark.slow
def test_the_physics_husky_learned_on_line_arrives_over_dds(ros_system) -> None:
    """The node told only the Husky's geometric track and ``skid_learn``: it learns the
    skid steer's model from the odometry (a model change is a re-plan: a new plan), and
    the Husky ends within the skid target, 2 cm and 2 deg, at the last arrival the node
    announced (a corrective run after the first one may move it); commands finite and
    inside the wheel-speed limit."""
    pytest.importorskip("pybullet")
    from tbgcontrol.physics import husky

    from ._probe import STATUS
    from .test_physics_plant import _robot_limits

    spec = husky()
    node = {**_robot_limits(spec), "skid_learn": True}
    start, goal, lead, rate = (1.5, -1.0, 2.0), (0.0, 0.0, 0.0), 8.0, 50.0
    probe, node_p, sim_p = ros_system(
        node=node,
        sim={"x": start[0], "y": start[1], "theta": start[2], "plant": "physics", "robot": "husky"},
    )
    probe.send_goal(*goal, probe.node_now() + int(lead * 1e9))
    probe.wait(lambda: any(c == STATUS.EXECUTING for _, c, _ in probe.statuses()), 5.0, "the run")

    def settled() -> bool:  # arrived, and no run announced since
        codes = list(probe.statuses())
        return bool(codes) and codes[-1][1] == STATUS.SUCCEEDED

    probe.wait(settled, 150.0, "status arrived")
    arrival = [a for _, c, a in probe.statuses() if c == STATUS.EXECUTING][-1]
    x, y, th = probe.pose_at(arrival + int(2e9 / rate), timeout=5.0)
    err, head = math.hypot(x - goal[0], y - goal[1]), abs(wrap(th - goal[2]))
    print(f"learned skid mode over DDS: {err * 1e3:.1f} mm, {math.degrees(head):.2f} deg")
    assert err < 0.02 and head < math.radians(2.0), (err, math.degrees(head))
    assert "re-planned" in node_p.text()  # the model learned: at least one model change
    cmds = probe.commands()
    assert cmds and all(math.isfinite(v) and math.isfinite(w) for _, v, w in cmds)
    r, half = spec.wheel_radius, 0.5 * spec.track
    peak = max(max(abs(v + half * w), abs(v - half * w)) / r for _, v, w in cmds)
    assert peak <= node["wheel_speed_max"] * (1 + 1e-9)
    assert node_p.popen.poll() is None and sim_p.popen.poll() is None
