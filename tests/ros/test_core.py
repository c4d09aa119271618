"""The node's rules without ROS: parameters, quaternions, the plan, goals, odometry age, ticks.

These need no rclpy (the logic lives in plain Python), so they run everywhere and fast; the
same rules over real DDS are in test_arrival.py and test_node.py.
"""

from __future__ import annotations

import math
import random
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.special import betaincinv

from tbgcontrol import Limits, TBGInputError, plan
from tbgcontrol.ros._core import ABORTED, ARRIVED, IDLE, RUNNING, ControllerCore
from tbgcontrol.ros._geometry import planar_pose, quaternion_from_yaw, yaw_from_quaternion
from tbgcontrol.ros._params import (
    CONTROLLER_PARAMS,
    LIMIT_KEYWORDS,
    SIM_PARAMS,
    controller_config,
    help_table,
    sim_config,
)
from tbgcontrol.ros._path import designed_path

finite = dict(allow_nan=False, allow_infinity=False)


def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def exact_arc(x: float, y: float, th: float, v: float, w: float, dt: float):
    """The unicycle under a held command, integrated here independently (closed form)."""
    if abs(w) < 1e-12:
        return x + v * dt * math.cos(th), y + v * dt * math.sin(th), th
    return (
        x + v / w * (math.sin(th + w * dt) - math.sin(th)),
        y - v / w * (math.cos(th + w * dt) - math.cos(th)),
        th + w * dt,
    )


# -- parameters ------------------------------------------------------------------------------
def test_defaults_are_the_documented_ones() -> None:
    cfg = controller_config({})
    assert (cfg.beta, cfg.tf, cfg.rate, cfg.odom_timeout, cfg.stamped) == (
        0.75,
        5.0,
        50.0,
        0.5,
        False,
    )
    assert not cfg.has_limits


@pytest.mark.parametrize(
    ("values", "named"),
    [
        ({"beta": 1.0}, "beta"),
        ({"beta": 0}, "beta"),
        ({"tf": -1.0}, "tf"),
        ({"rate": 0.0}, "rate"),
        ({"rate": "fast"}, "rate"),
        ({"v_max": -0.1}, "v_max"),
        ({"w_max": math.nan}, "w_max"),
        ({"odom_timeout": 0.001}, "odom_timeout"),
        ({"stamped": 1}, "stamped"),
        ({"wheel_speed_max": 10.0}, "wheel_speed_max"),
        ({"wheel_radius": 0.05}, "wheel_radius"),
        ({"latency": 0.6}, "latency"),
        ({"v_mx": 1.0}, "v_mx"),
        ({"goal_tolerance_xy": 0.0}, "goal_tolerance_xy"),
    ],
)
def test_a_bad_parameter_is_named(values: dict[str, object], named: str) -> None:
    with pytest.raises(TBGInputError, match=named):
        controller_config(values)


def test_integers_are_accepted_for_float_parameters() -> None:
    cfg = controller_config({"rate": 20, "v_max": 1})
    assert cfg.rate == 20.0 and isinstance(cfg.rate, float) and cfg.period == 0.05


def test_sim_parameters() -> None:
    cfg = sim_config({"x": -2, "theta": 0.3, "seed": 4})
    assert (cfg.x, cfg.y, cfg.theta, cfg.seed) == (-2.0, 0.0, 0.3, 4)
    with pytest.raises(TBGInputError, match="seed"):
        sim_config({"seed": 1.5})
    with pytest.raises(TBGInputError, match="frame_id"):
        sim_config({"frame_id": "/"})


def test_help_lists_every_parameter_with_unit_and_default() -> None:
    for table in (CONTROLLER_PARAMS, SIM_PARAMS):
        text = help_table(table).splitlines()
        assert len(text) == len(table)
        for line, p in zip(text, table, strict=True):
            fields = line.split()
            assert fields[0] == p.name
            default = str(p.default).lower() if isinstance(p.default, bool) else str(p.default)
            assert fields[1] == default
            if p.unit:
                assert fields[2] == f"[{p.unit}]"


# -- quaternions -----------------------------------------------------------------------------
@given(
    yaw=st.floats(-math.pi + 1e-9, math.pi - 1e-9, **finite),
    scale=st.floats(1e-3, 1e3, **finite),
)
def test_yaw_is_exact_for_unnormalised_quaternions(yaw: float, scale: float) -> None:
    x, y, z, w = (scale * c for c in quaternion_from_yaw(yaw))
    got, renorm = yaw_from_quaternion(x, y, z, w)
    assert abs(wrap(got - yaw)) < 1e-12
    assert renorm == (abs(scale * scale - 1.0) > 2e-6)


@given(
    yaw=st.floats(-3.0, 3.0, **finite),
    roll=st.floats(-1.0, 1.0, **finite),
    pitch=st.floats(-1.2, 1.2, **finite),
)
def test_yaw_of_a_tilted_robot_is_the_heading_of_its_x_axis(
    yaw: float, roll: float, pitch: float
) -> None:
    # q = Rz(yaw) Ry(pitch) Rx(roll), the body x axis is R[:, 0]; its ground heading is
    # atan2(R10, R00) = yaw for every roll (independent of the formula under test)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    q = (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )
    got, _ = yaw_from_quaternion(*q)
    assert abs(wrap(got - yaw)) < 1e-9


@pytest.mark.parametrize(
    "q",
    [
        (0.0, 0.0, 0.0, 0.0),
        (math.nan, 0.0, 0.0, 1.0),
        (0.0, 0.0, math.inf, 1.0),
        (0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4)),  # x axis straight down
    ],
)
def test_quaternions_without_a_heading_are_refused(q: tuple[float, ...]) -> None:
    with pytest.raises(TBGInputError, match="orientation"):
        yaw_from_quaternion(*q)


def test_non_finite_positions_are_refused() -> None:
    with pytest.raises(TBGInputError, match="position"):
        planar_pose(math.nan, 0.0, 0.0, 0.0, 0.0, 1.0)


# -- the published plan ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("start", "goal", "beta", "tf"),
    [
        ((-2.0, 1.0, 0.3), (0.0, 0.0, 0.0), 0.75, 4.0),
        ((1.0, 2.0, 3.0), (0.5, -1.0, 2.0), 0.6, 3.0),
        ((3.0, 0.0, math.pi / 2), (0.0, 0.0, 0.0), 0.8, 7.0),
    ],
)
def test_plan_runs_from_start_to_goal_on_the_tbg_clock(start, goal, beta, tf) -> None:
    t, poses = designed_path(start, goal, beta, tf, 201)
    assert t[0] == 0.0 and t[-1] == tf and np.all(np.diff(t) > 0)
    assert np.allclose(poses[0], start, atol=1e-12)
    assert np.allclose(poses[-1, :2], goal[:2], atol=1e-12)
    assert abs(wrap(poses[-1, 2] - goal[2])) < 1e-9
    # eq. (23): the distance to the goal is r0 xi(t), xi from its closed form
    a = 1.0 - beta
    xi = betaincinv(a, a, 1.0 - t / tf)
    r = np.hypot(poses[:, 0] - goal[0], poses[:, 1] - goal[1])
    assert np.allclose(r, math.hypot(start[0] - goal[0], start[1] - goal[1]) * xi, atol=1e-9)
    # the path is a unicycle's: the heading is the direction of motion (forward or back)
    d = np.diff(poses[:, :2], axis=0)
    mid = 0.5 * (poses[1:, 2] + poses[:-1, 2])
    step = np.hypot(d[:, 0], d[:, 1])
    ok = step > 1e-6
    lateral = np.abs(d[ok, 0] * np.sin(mid[ok]) - d[ok, 1] * np.cos(mid[ok])) / step[ok]
    assert np.max(lateral) < 0.05


def test_plan_of_a_turn_on_the_spot() -> None:
    t, poses = designed_path((1.0, 2.0, 1.0), (1.0, 2.0, 0.0), 0.75, 2.0, 5)
    assert np.all(poses[:, :2] == [1.0, 2.0])
    a = 0.25
    assert np.allclose(poses[:, 2], 1.0 * betaincinv(a, a, 1.0 - t / 2.0), atol=1e-12)


# -- goals, runs, odometry age (the core, on a simulated clock and plant) ----------------------
class Bench:
    """The core driven by a fake clock and an exact unicycle; odometry every ``odom_dt``."""

    def __init__(self, start=(-2.0, 1.0, 0.3), odom_dt=0.01, **params: object) -> None:
        self.cfg = controller_config(params)
        self.core = ControllerCore(self.cfg)
        self.t = 0.0
        self.pose = start
        self.cmd = (0.0, 0.0)
        self.odom_dt = odom_dt
        self.t_odom = -math.inf
        self.odom_on = True
        self.stuck = False  # the motors ignore the commands
        self.logs: list[tuple[str, str]] = []
        self.cmds: list[tuple[float, float, float]] = []
        self.next = 0.0
        self.tick(0.0)

    def advance(self, t: float) -> None:
        """Move the plant to ``t``, publishing odometry on its own grid on the way."""
        while True:
            t_o = self.t_odom + self.odom_dt
            if not self.odom_on or t_o > t:
                break
            t_o = max(t_o, self.t)
            self.pose = exact_arc(*self.pose, *self.acts(), t_o - self.t)
            self.t = self.t_odom = t_o
            self.logs += self.core.on_odom(self.t, self.t, self.pose, "odom", self.acts())
        self.pose = exact_arc(*self.pose, *self.acts(), t - self.t)
        self.t = t

    def acts(self) -> tuple[float, float]:
        return (0.0, 0.0) if self.stuck else self.cmd

    def tick(self, t: float) -> None:
        self.advance(t)
        out = self.core.tick(t)
        self.logs += out.logs
        if out.command is not None:
            self.cmd = out.command
            self.cmds.append((t, *out.command))
        self.next = out.next_tick

    def goal(self, pose, stamp: float | None, frame: str = "odom") -> None:
        self.logs += self.core.on_goal(self.t, stamp, pose, frame)
        self.tick(self.t)

    def run_until(self, t_end: float, delay=None) -> None:
        while self.next <= t_end:
            late = delay() if delay else 0.0
            self.tick(self.next + late)


def test_a_stamped_goal_arrives_at_its_stamp_with_ticks_on_a_grid_ending_there() -> None:
    b = Bench()
    b.run_until(0.5)
    b.goal((0.0, 0.0, 0.0), 4.5)
    run = b.core.run
    assert run is not None and run.arrival == 4.5 and not run.stretched
    ticks = []
    while b.next <= 5.0:
        ticks.append(b.next)
        b.tick(b.next)
    assert b.core.state == ARRIVED
    assert math.hypot(*b.pose[:2]) < 1e-4 and abs(wrap(b.pose[2])) < 1e-3
    during = np.array([t for t in ticks if t <= 4.5])
    k = (4.5 - during) / b.cfg.period
    assert np.allclose(k, np.round(k), atol=1e-6)  # every tick on arrival - k period
    assert 4.5 in ticks  # and one on the arrival itself, where the zero goes out
    assert all(v == w == 0.0 for t, v, w in b.cmds if t >= 4.5)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_ticks_late_by_up_to_half_a_period_still_arrive(seed: int) -> None:
    rng = random.Random(seed)
    b = Bench()
    b.goal((0.5, -0.5, 1.0), 4.0)
    b.run_until(4.5, delay=lambda: rng.uniform(0.0, 0.5 * b.cfg.period))
    assert b.core.state == ARRIVED
    assert math.hypot(b.pose[0] - 0.5, b.pose[1] + 0.5) < 0.01
    assert abs(wrap(b.pose[2] - 1.0)) < math.radians(1.0)


def test_zero_stamp_means_now_plus_tf() -> None:
    b = Bench(tf=3.0)
    b.run_until(0.3)
    now = b.t
    b.goal((0.0, 0.0, 0.0), None)
    assert b.core.run is not None and b.core.run.arrival == pytest.approx(now + 3.0, abs=1e-12)


@pytest.mark.parametrize(
    "stamp",
    [-3600.0, pytest.param(0.2, marks=pytest.mark.slow), pytest.param(1.0, marks=pytest.mark.slow)],
)
def test_an_arrival_too_early_for_the_limits_is_stretched_to_the_earliest_feasible(
    stamp: float,
) -> None:
    start, goal = (-2.0, 1.0, 0.3), (0.0, 0.0, 0.0)
    b = Bench(start=start, v_max=0.5, a_max=1.0)
    b.run_until(0.1)
    now = b.t
    b.goal(goal, stamp)
    run = b.core.run
    earliest = plan(start, goal, 0.75, v_max=0.5, a_max=1.0).tf
    assert run is not None and run.stretched
    assert run.arrival == pytest.approx(now + earliest, rel=1e-9)
    assert any(level == "warn" and "stretched" in text for level, text in b.logs)
    b.run_until(now + earliest + 0.1)
    assert b.core.state == ARRIVED and math.hypot(*b.pose[:2]) < 1e-3
    assert max(abs(v) for _, v, _ in b.cmds) <= 0.5 + 1e-12


def test_an_arrival_in_the_past_without_limits_takes_the_nominal_tf() -> None:
    b = Bench(tf=2.0)
    b.run_until(1.0)
    b.goal((0.0, 0.0, 0.0), 0.5)
    assert b.core.run is not None and b.core.run.stretched
    assert b.core.run.arrival == pytest.approx(b.t + 2.0)


def test_a_goal_at_the_current_pose_holds_still() -> None:
    b = Bench(start=(1.0, 2.0, 0.5))
    b.run_until(0.2)
    b.goal((1.0, 2.0, 0.5), 3.0)
    assert b.core.state == ARRIVED
    b.run_until(4.0)
    assert all(v == w == 0.0 for _, v, w in b.cmds)
    assert b.pose == (1.0, 2.0, 0.5)


def test_a_second_goal_pre_empts_from_the_current_pose() -> None:
    b = Bench()
    b.goal((0.0, 0.0, 0.0), 4.0)
    b.run_until(2.0)
    here = b.pose
    b.goal((1.0, 1.0, -1.0), 5.0)
    run = b.core.run
    assert run is not None and run.goal_seq == 2 and run.arrival == 5.0
    assert np.allclose(run.start, here, atol=1e-9)
    b.run_until(5.1)
    assert b.core.state == ARRIVED
    assert math.hypot(b.pose[0] - 1.0, b.pose[1] - 1.0) < 1e-3


def test_stale_odometry_stops_the_robot_until_a_new_goal() -> None:
    b = Bench(odom_timeout=0.2)
    b.goal((0.0, 0.0, 0.0), 4.0)
    b.run_until(1.0)
    b.odom_on = False
    last_odom = b.t_odom
    b.run_until(2.0)
    assert b.core.state == ABORTED
    stop = min(t for t, v, w in b.cmds if t > last_odom and v == w == 0.0)
    assert stop <= last_odom + 0.2 + b.cfg.period
    assert all(v == w == 0.0 for t, v, w in b.cmds if t >= stop)
    b.odom_on = True
    b.run_until(2.5)
    assert b.core.state == ABORTED  # odometry back is not a licence to move
    b.goal((0.0, 0.0, 0.0), 5.5)
    assert b.core.state == RUNNING
    b.run_until(5.6)
    assert b.core.state == ARRIVED and math.hypot(*b.pose[:2]) < 1e-3


def test_a_push_after_arrival_retriggers() -> None:
    b = Bench()
    b.goal((0.0, 0.0, 0.0), 3.0)
    b.run_until(3.2)
    assert b.core.state == ARRIVED
    b.pose = (0.1, 0.05, 0.2)
    b.run_until(3.3)
    assert b.core.state == RUNNING and b.core.run is not None and b.core.run.retriggered
    b.run_until(b.core.run.arrival + 0.1)
    assert b.core.state == ARRIVED and math.hypot(*b.pose[:2]) < 1e-3


def test_a_robot_that_cannot_reach_the_goal_is_corrected_then_held() -> None:
    b = Bench()
    b.goal((0.0, 0.0, 0.0), 3.0)
    b.run_until(3.2)
    assert b.core.state == ARRIVED
    b.pose, b.stuck = (0.1, 0.05, 0.2), True  # pushed, and its motors give out
    b.run_until(60.0)
    # three corrective runs, each of which the robot loop may re-plan once its reference
    # has arrived with the stuck robot still off it
    assert b.core.ctl is not None and b.core.ctl.runs == 1 + 3 + b.core.ctl.replans
    warn = [text for level, text in b.logs if "corrective runs stopped" in text]
    assert len(warn) == 1 and b.logs[[t for _, t in b.logs].index(warn[0])][0] == "warn"
    assert warn[0].startswith("corrective runs stopped after 3 in a row")
    assert "(max_corrections 3)" in warn[0] and "holding at (0.09" in warn[0]
    assert all(v == w == 0.0 for t, v, w in b.cmds if t > 55.0)  # it holds still
    # a new goal starts afresh
    b.stuck = False
    b.goal((0.1, 0.0, 0.0), b.t + 3.0)
    b.run_until(b.t + 3.2)
    assert b.core.state == ARRIVED and math.hypot(b.pose[0] - 0.1, b.pose[1]) < 1e-3


def test_a_robot_left_aside_within_the_tolerance_side_steps_and_says_so() -> None:
    """Pushed 8 mm across the goal heading after its arrival, within the 2 cm goal
    tolerance (no corrective run): the loop's side-step brings it onto the goal, and the
    log says what it is (not "pushed beyond the goal tolerance")."""
    b = Bench()
    b.goal((0.0, 0.0, 0.0), 3.0)
    b.run_until(3.5)
    assert b.core.state == ARRIVED
    b.pose = (b.pose[0], b.pose[1] + 0.008, b.pose[2])
    b.run_until(12.0)
    texts = [t for _, t in b.logs]
    first = [t for t in texts if t.startswith("side-step from")]
    assert len(first) == 1 and "8.0 mm aside the goal's axis" in first[0]
    assert any(t.startswith("side-step, second run") for t in texts)
    assert not any("beyond the goal tolerance" in t for t in texts)
    assert b.core.state == ARRIVED and math.hypot(*b.pose[:2]) < 1e-6
    # a goal given within the tolerance of the pose holds still, as it says: no side-step
    b = Bench(start=(0.0, 0.012, 0.0))
    b.run_until(0.3)
    b.goal((0.0, 0.0, 0.0), 3.0)
    b.run_until(10.0)
    assert b.pose == (0.0, 0.012, 0.0) and "holding still" in b.logs[-1][1]


def test_goals_in_another_frame_and_odometry_in_another_frame_are_refused() -> None:
    b = Bench()
    logs = b.core.on_goal(0.0, 3.0, (0.0, 0.0, 0.0), "map")
    assert logs and "map" in logs[0][1] and b.core.state == IDLE
    assert not b.core.on_goal(0.0, 3.0, (0.0, 0.0, 0.0), "/odom")  # same frame, tf2 style
    before = b.core.odom_age(0.05)
    b.core.on_odom(0.05, 0.05, (5.0, 5.0, 0.0), "base_link", (0.0, 0.0))
    assert b.core.odom_age(0.05) == before


def test_odometry_is_carried_forward_along_the_commands_sent() -> None:
    # an odometry message 30 ms old, commands changing in between: the prediction is the
    # exact arcs of those commands from the stamp (computed here independently)
    b = Bench(start=(0.0, 0.0, 0.0), odom_dt=1.0)
    core = b.core
    core.on_odom(10.0, 10.0, (1.0, 2.0, 0.5), "odom", (0.3, 0.1))
    core._record(10.01, (0.5, -0.4))
    core._record(10.02, (0.2, 1.0))
    want = exact_arc(1.0, 2.0, 0.5, 0.3, 0.1, 0.01)
    want = exact_arc(*want, 0.5, -0.4, 0.01)
    want = exact_arc(*want, 0.2, 1.0, 0.01)
    assert np.allclose(core.pose_at(10.03), want, atol=1e-12)


def test_odometry_without_a_stamp_or_from_the_future_uses_the_receipt_time() -> None:
    b = Bench()
    logs = b.core.on_odom(1.0, None, (0.0, 0.0, 0.0), "odom", (0.0, 0.0))
    assert b.core.odom_age(1.0) == 0.0 and any("zero stamp" in x for _, x in logs)
    logs = b.core.on_odom(2.0, 50.0, (0.0, 0.0, 0.0), "odom", (0.0, 0.0))
    assert b.core.odom_age(2.0) == 0.0 and any("future" in x for _, x in logs)


@pytest.mark.parametrize(("param", "keyword"), LIMIT_KEYWORDS)
def test_each_limit_reaches_the_controller_or_is_refused(param: str, keyword: str) -> None:
    """A limit this tbgcontrol's Limits has goes into the controller; one it lacks is refused
    at start-up, naming the parameter (never silently ignored)."""
    cfg = controller_config({param: 2.0, "wheel_radius": 0.05, "track": 0.3})
    if keyword in {f.name for f in fields(Limits)}:
        ctl = ControllerCore(cfg).default_controller((0.0, 0.0, 0.0))
        assert getattr(ctl.limits, keyword) == 2.0
    else:
        with pytest.raises(TBGInputError, match=param):
            ControllerCore(cfg)


@pytest.mark.parametrize(("u0", "k"), [(0.3, 0.5), (0.999999, -2.0), (1.0, 3.0), (0.0, -3.14)])
def test_the_plan_s_integration_matches_a_tight_dop853(u0: float, k: float) -> None:
    from scipy.integrate import solve_ivp

    from tbgcontrol.ros._path import _integrate_u

    s_out = -np.sort(40.0 * np.random.default_rng(1).random(100))
    sol = solve_ivp(
        lambda s_, y: [y[0] + k * math.exp(s_) * math.sqrt(max(1.0 - y[0] ** 2, 0.0))],
        (0.0, -40.0),
        [u0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-15,
        dense_output=True,
    )
    assert np.max(np.abs(_integrate_u(u0, k, s_out) - sol.sol(s_out)[0])) < 5e-6


def test_a_goal_the_limits_cannot_plan_is_refused_and_stops_the_running_one() -> None:
    # beta < 3/4 from a start on b1 = 0 (heading across the line to the goal): the
    # acceleration of law (19) is unbounded, so no tf meets a_max (docs/robot-loop.md)
    b = Bench(start=(-1.0, 0.0, 0.2), beta=0.6, a_max=1.0)
    b.goal((0.0, 0.0, 0.0), 5.0)
    assert b.core.state == RUNNING
    b.run_until(1.0)
    x, y, th = b.pose
    b.logs.clear()
    # the goal straight abeam of the robot, facing the same way: b1 = 0 exactly
    abeam = (x - math.sin(th), y + math.cos(th), th)
    b.goal(abeam, 6.0)
    assert b.core.state == ABORTED
    assert any(level == "error" and "a_max" in text for level, text in b.logs)
    b.run_until(1.5)
    assert b.cmds[-1][1:] == (0.0, 0.0)


def test_stale_odometry_on_another_clock_says_so() -> None:
    b = Bench()
    b.goal((0.0, 0.0, 0.0), 3.0)
    b.run_until(0.5)
    b.odom_on = False
    out = b.core.tick(7200.0)  # two hours later, not one odometry message
    assert any("another clock" in text for _, text in out.logs)


def test_a_command_acts_from_when_it_was_sent() -> None:
    b = Bench(start=(0.0, 0.0, 0.0), odom_dt=1.0)
    core = b.core
    core.on_odom(10.0, 10.0, (0.0, 0.0, 0.0), "odom", (0.0, 0.0))
    core._record(10.0, (1.0, 0.0))
    core.sent(10.004)  # the law took 4 ms: the robot starts moving then
    assert np.allclose(core.pose_at(10.01), (0.006, 0.0, 0.0), atol=1e-12)
    core.sent(10.001)  # never earlier than recorded
    assert np.allclose(core.pose_at(10.01), (0.006, 0.0, 0.0), atol=1e-12)


def test_the_same_goal_sent_again_does_not_restart_the_run() -> None:
    b = Bench()
    b.goal((0.0, 0.0, 0.0), 4.0)
    first = b.core.run
    for t in (0.5, 1.0, 1.5):  # a tool re-publishing the goal at 2 Hz
        b.run_until(t)
        b.goal((0.0, 0.0, 0.0), 4.0)
    assert b.core.run is first and b.core.goal_seq == 1
    b.goal((0.0, 0.0, 0.0), 4.5)  # the same pose at another time is a new goal
    assert b.core.run is not first and b.core.run.arrival == 4.5
    b.run_until(4.6)
    assert b.core.state == ARRIVED and math.hypot(*b.pose[:2]) < 1e-3


def test_the_noise_passed_to_the_loop_is_the_declared_one_only() -> None:
    # the loop's terminal phase is always on; declared noise switches it to filtering and
    # reference tracking from the first tick, so none is made up when the user gave none
    assert ControllerCore(controller_config({})).default_controller((0, 0, 0)).noise is None
    cfg = controller_config({"noise_xy": 0.002, "noise_theta": 0.01})
    assert ControllerCore(cfg).default_controller((0, 0, 0)).noise == (0.002, 0.01)


@pytest.mark.parametrize("params", [{}, {"v_max": 0.05, "a_max": 0.1, "rate": 20}])
def test_warm_up_runs_a_whole_dry_run_and_keeps_nothing(params: dict[str, float]) -> None:
    made = []

    def make(goal):
        ctl = core.default_controller(goal)
        made.append(ctl)
        return ctl

    core = ControllerCore(controller_config(params), make_controller=make)
    core.warm_up()  # the tight limits stretch the dry run: no warning escapes
    (ctl,) = made
    st = ctl.stats
    assert st["calls"] == 50 and st["fallback"] == 0
    assert 0 < st["terminal"] < st["calls"] and st["align"] > 0  # law, terminal, alignment
    # and the core is as new: no run, no goal, no command to carry odometry forward with
    assert (core.state, core.run, core.ctl, core.goal_seq) == (IDLE, None, None, 0)
    assert core._cmd_t == [] and core.counts == {}


def test_a_slow_start_does_not_hold_the_first_command_back() -> None:
    """The tick that starts a goal re-reads the clock after the start: the first command is
    the law's for the time it goes out, the run still ends at the stamp."""
    b = Bench()
    b.run_until(0.5)
    slow = 0.3  # the controller's construction and start took 0.3 s of the node's clock
    extra = [0.0]
    calls: list[float] = []

    def make(goal):
        ctl = b.core.default_controller(goal)
        extra[0] += slow
        sample = ctl.sample_command

        def spy(t, pose, h, **kw):
            calls.append(t)
            return sample(t, pose, h, **kw)

        ctl.sample_command = spy
        return ctl

    core = ControllerCore(b.cfg, make_controller=make, clock=lambda: b.t + extra[0])
    core.on_odom(b.t, b.t, b.pose, "odom", (0.0, 0.0))
    b.core = core
    t_goal = b.t
    b.goal((0.0, 0.0, 0.0), t_goal + 4.0)
    run = core.run
    assert run is not None and run.t0 == t_goal and run.arrival == t_goal + 4.0
    assert calls == [t_goal + slow]  # the law at the time the command leaves
    p = b.cfg.period
    gap = b.next - (t_goal + slow)
    assert 0.25 * p - 1e-9 <= gap <= 1.25 * p + 1e-9  # the next tick: from then, on the grid
    k = (run.arrival - b.next) / p
    assert abs(k - round(k)) < 1e-6
    b.run_until(t_goal + 4.5)
    assert core.state == ARRIVED
    assert math.hypot(*b.pose[:2]) < 1e-3 and abs(wrap(b.pose[2])) < math.radians(0.5)
