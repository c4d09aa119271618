"""A change of run keeps the rate limits: a pre-empting goal, a re-plan, a goal at the pose.

The node's logic (:class:`~tbgcontrol.ros._core.ControllerCore`) is driven here without ROS,
on a simulated clock, by an exact kinematic plant (a unicycle, or a skid steer's no-slip
point) that executes each command from when it is sent until the next. A rate limit is
the robot loop's: each command is within ``limit * h`` of the one before, ``h`` the period
it was computed for, which is the time it is held: the core never cuts a hold short (only
a goal that comes between two ticks does: its tick replaces the command early). Also here:
the stop of an abort is immediate (a safety stop), and the warning of a goal stamped in the
past.
"""

from __future__ import annotations

import math

import pytest

from tbgcontrol.ros._core import ABORTED, ARRIVED, RUNNING, ControllerCore
from tbgcontrol.ros._params import controller_config

from .test_core import exact_arc, wrap

TOL = 1e-9


class Drive:
    """The core on a fake clock and an exact plant; odometry every 10 ms.

    A skid steer (``skid_offset``, ``skid_turn_gain`` among the parameters) turns by
    ``skid_turn_gain`` of a command's geometric ``omega``, about its no-slip point
    ``skid_offset`` m behind the axle centre; ``pose`` is the axle centre's.
    """

    def __init__(self, start, **params: object) -> None:
        self.cfg = controller_config(params)
        self.core = ControllerCore(self.cfg)
        self.t = 0.0
        self.pose = start
        self.cmd = (0.0, 0.0)
        self.t_odom = -math.inf
        self.odom_on = True
        self.logs: list[tuple[str, str]] = []
        self.cmds: list[tuple[float, float, float, float]] = []  # (sent, v, omega, hold)
        self.cut: set[float] = set()  # when commands were sent that a goal replaced early
        self.next = 0.0
        self.tick(0.0)

    def move(self, dt: float) -> None:
        c = self.cfg
        v, w = self.cmd
        d, turn = c.skid_offset, w * c.skid_turn_gain
        x, y, th = self.pose
        px, py, pth = exact_arc(x - d * math.cos(th), y - d * math.sin(th), th, v, turn, dt)
        self.pose = (px + d * math.cos(pth), py + d * math.sin(pth), pth)

    def advance(self, t: float) -> None:
        while self.odom_on and self.t_odom + 0.01 <= t:
            t_o = max(self.t_odom + 0.01, self.t)
            self.move(t_o - self.t)
            self.t = self.t_odom = t_o
            self.logs += self.core.on_odom(self.t, self.t, self.pose, "odom", self.cmd)
        self.move(t - self.t)
        self.t = t

    def tick(self, t: float) -> None:
        self.advance(t)
        out = self.core.tick(t)
        self.logs += out.logs
        if out.command is not None:
            self.cmd = out.command
            self.cmds.append((t, *out.command, out.next_tick - t))
        self.next = out.next_tick

    def goal(self, pose, stamp: float | None, at: float | None = None) -> None:
        """A goal received at ``at`` (default now); the core ticks on it at once."""
        t = self.t if at is None else at
        if self.cmds and t < self.next:
            self.cut.add(self.cmds[-1][0])
        self.advance(t)
        self.logs += self.core.on_goal(t, stamp, pose, "odom")
        self.tick(t)

    def run_until(self, t_end: float) -> None:
        while self.next <= t_end:
            self.tick(self.next)

    def settle(self, limit: float) -> None:
        """Run until arrived and still (or ``limit``)."""
        while self.t < limit:
            self.run_until(self.t + 0.5)
            if self.core.state == ARRIVED and self.cmds[-1][1:3] == (0.0, 0.0):
                return

    def wheels(self, v: float, w: float) -> tuple[float, float]:
        c = self.cfg
        half = 0.5 * c.track * w
        return (v + half) / c.wheel_radius, (v - half) / c.wheel_radius


def check_limits(d: Drive, since: float = -math.inf) -> int:
    """Every command sent after ``since`` within the magnitude limits, and within the rate
    limits of the one before over its hold; returns the pairs checked."""
    c = d.cfg
    n = 0
    cmds = d.cmds
    for k in range(1, len(cmds) - 1):
        (_, v0, w0, _), (t1, v1, w1, h), (t2, *_) = cmds[k - 1], cmds[k], cmds[k + 1]
        if t1 < since:
            continue
        assert h > 0.0
        if t1 not in d.cut:
            assert t2 - t1 >= h - TOL, f"the command sent at {t1:.4f} was cut short"
        where = f"command {k} at t={t1:.4f}: ({v0:.4f}, {w0:.4f}) -> ({v1:.4f}, {w1:.4f})"
        if c.v_max:
            assert abs(v1) <= c.v_max * (1 + TOL), where
        if c.w_max:
            assert abs(w1) <= c.w_max * (1 + TOL), where
        if c.a_max:
            assert abs(v1 - v0) <= c.a_max * h + TOL, f"{where}, held {h:.4f} s"
        if c.alpha_max:
            assert abs(w1 - w0) <= c.alpha_max * h + TOL, f"{where}, held {h:.4f} s"
        if c.wheel_radius > 0.0:
            r1, l1 = d.wheels(v1, w1)
            r0, l0 = d.wheels(v0, w0)
            if c.wheel_speed_max:
                assert max(abs(r1), abs(l1)) <= c.wheel_speed_max * (1 + TOL), where
            if c.wheel_accel_max:
                step = max(abs(r1 - r0), abs(l1 - l0))
                assert step <= c.wheel_accel_max * h + 1e-7, f"{where}, held {h:.4f} s"
        n += 1
    return n


CASES = {
    # the user's: tbg ros -p v_max:=2.0 -p w_max:=2.0 -p a_max:=2.0
    "v_w_a": (
        {"v_max": 2.0, "w_max": 2.0, "a_max": 2.0},
        (0.0, 0.0, 0.0),
        (3.0, 0.0, 0.0),
        (3.0, 2.0, 0.0),
    ),
    "a_alpha": (
        {"v_max": 1.5, "w_max": 1.5, "a_max": 1.0, "alpha_max": 2.0},
        (-2.0, 1.0, 0.3),
        (0.0, 0.0, 0.0),
        (-0.5, 2.0, 1.5),
    ),
    "wheels": (
        {
            "wheel_radius": 0.05,
            "track": 0.3,
            "wheel_speed_max": 30.0,
            "wheel_accel_max": 40.0,
            "a_max": 1.5,
        },
        (-2.0, 1.0, 0.3),
        (0.0, 0.0, 0.0),
        (-1.0, -1.0, -1.0),
    ),
    "skid": (
        {
            "wheel_radius": 0.165,
            "track": 0.555,
            "skid_offset": 0.15,
            "skid_turn_gain": 0.5,
            "wheel_speed_max": 8.0,
            "wheel_accel_max": 30.0,
            "a_max": 1.0,
        },
        (-2.0, 1.0, 0.0),
        (0.0, 0.0, 0.0),
        (-1.0, 1.5, 1.0),
    ),
}


@pytest.mark.parametrize("when", ["on_a_tick", "between_ticks"])
@pytest.mark.parametrize("case", list(CASES))
def test_a_pre_empting_goal_steps_from_the_command_being_sent(case: str, when: str) -> None:
    params, start, first, second = CASES[case]
    d = Drive(start, **params)
    d.run_until(0.5)
    d.goal(first, d.t + 6.0)
    assert d.core.state == RUNNING and not d.core.run.stretched  # type: ignore[union-attr]
    d.run_until(2.5)
    t_pre = d.next if when == "on_a_tick" else d.t + 0.4 * d.cfg.period
    v_prev = d.cmds[-1][1]
    assert abs(v_prev) > 0.3  # moving: a pre-emption, not a start
    d.goal(second, t_pre + 5.0, at=t_pre)
    assert "pre-empts" in d.logs[-1][1] and d.core.run.goal_seq == 2  # type: ignore[union-attr]
    t_sent, v_new, *_ = d.cmds[-1]
    assert t_sent == t_pre
    # not a stop: the first command of the new run is within a_max of the last, not zero
    assert abs(v_new) > 0.5 * abs(v_prev)
    d.settle(t_pre + 30.0)
    assert check_limits(d) > 200
    assert d.core.state == ARRIVED and d.core.run.goal == second  # type: ignore[union-attr]
    # within the goal tolerance (else the node would be correcting still)
    assert math.hypot(d.pose[0] - second[0], d.pose[1] - second[1]) < d.cfg.goal_tolerance_xy
    assert abs(wrap(d.pose[2] - second[2])) < d.cfg.goal_tolerance_theta


def test_a_push_mid_run_keeps_the_rate_limits_across_its_re_plan() -> None:
    d = Drive((-2.0, 1.0, 0.3), v_max=1.5, w_max=2.0, a_max=1.5, alpha_max=4.0)
    d.goal((0.0, 0.0, 0.0), 6.0)
    d.run_until(2.0)
    runs = d.core.ctl.runs  # type: ignore[union-attr]
    x, y, th = d.pose
    d.pose = (x + 0.3, y - 0.2, th + 0.4)  # pushed
    d.settle(30.0)
    assert d.core.ctl.runs > runs  # type: ignore[union-attr]
    if isinstance(getattr(type(d.core.ctl), "replans", None), property):
        # a loop that counts its re-plans: announced as one, not as a push after the arrival
        assert any("(the robot left the design)" in text for _, text in d.logs)
    assert check_limits(d) > 200
    assert d.core.state == ARRIVED and math.hypot(*d.pose[:2]) < 1e-3


def test_a_goal_at_the_pose_of_a_moving_robot_brings_it_to_rest_within_the_limits() -> None:
    d = Drive((-2.0, 1.0, 0.3), v_max=2.0, w_max=2.0, a_max=2.0)
    d.goal((0.0, 0.0, 0.0), 5.0)
    d.run_until(2.5)
    assert abs(d.cmds[-1][1]) > 0.5
    here = d.pose
    d.goal(here, d.t + 3.0)
    assert d.core.state == ARRIVED
    assert abs(d.cmds[-1][1]) > 0.3  # not stopped in one tick
    d.settle(40.0)
    assert check_limits(d) > 100
    assert d.core.state == ARRIVED
    assert math.hypot(d.pose[0] - here[0], d.pose[1] - here[1]) < d.cfg.goal_tolerance_xy


def test_an_abort_stops_at_once_and_the_next_goal_starts_from_rest() -> None:
    d = Drive((-2.0, 1.0, 0.3), v_max=2.0, w_max=2.0, a_max=2.0, odom_timeout=0.1)
    d.goal((0.0, 0.0, 0.0), 5.0)
    d.run_until(2.5)
    assert abs(d.cmds[-1][1]) > 0.5
    d.odom_on = False
    n = len(d.cmds)
    d.run_until(3.0)
    assert d.core.state == ABORTED
    moving = [c for c in d.cmds[n:] if c[1:3] != (0.0, 0.0)]
    assert abs(moving[-1][1]) > 0.5
    # the safety stop: zero at once, whatever a_max, and zero from then on
    assert all(c[1:3] == (0.0, 0.0) for c in d.cmds[n + len(moving) :])
    d.odom_on = True
    d.run_until(3.5)
    d.goal((0.0, 0.0, 0.0), d.t + 4.0)
    assert d.core.state == RUNNING
    d.settle(30.0)
    assert check_limits(d, since=3.5) > 100
    assert d.core.state == ARRIVED and math.hypot(*d.pose[:2]) < 1e-3


def _stretch_warning(d: Drive) -> str:
    warn = [text for level, text in d.logs if level == "warn" and "stretched" in text]
    assert len(warn) == 1
    return warn[0]


@pytest.mark.parametrize("limits", [{"a_max": 2.0, "v_max": 2.0}, {}])
def test_a_goal_an_hour_in_the_past_asks_about_the_clocks(limits: dict[str, float]) -> None:
    d = Drive((-2.0, 1.0, 0.3), **limits)
    d.run_until(0.5)
    d.goal((0.0, 0.0, 0.0), d.t - 3600.0)
    text = _stretch_warning(d)
    assert "in the past (-3600.000 s from now)" in text
    assert text.endswith(
        "(more than a minute in the past: are the sender's and the node's clocks the same? "
        "use_sim_time set on one of them only?)"
    )


def test_a_goal_seconds_in_the_past_does_not() -> None:
    d = Drive((-2.0, 1.0, 0.3), a_max=2.0, v_max=2.0)
    d.run_until(0.5)
    d.goal((0.0, 0.0, 0.0), d.t - 10.0)
    text = _stretch_warning(d)
    assert "(-10.000 s from now)" in text and "clocks" not in text


@pytest.mark.parametrize("behind", [0.0, 1e-5, 4e-4])
def test_a_stamp_of_now_is_zero_seconds_from_now_without_a_sign(behind: float) -> None:
    d = Drive((-2.0, 1.0, 0.3), a_max=2.0, v_max=2.0)
    d.run_until(0.5)
    d.goal((0.0, 0.0, 0.0), d.t - behind)
    text = _stretch_warning(d)
    assert "in the past (0.000 s from now)" in text and "-0.000" not in text
