"""The node's rules over real DDS: stamps, pre-emption, stale odometry, shutdown, bad input.

Each test starts ``tbg_controller`` and ``tbg_sim`` as processes in a namespace of its own;
the probe in this process plays the third-party node that sends goals and watches topics.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time

import pytest

from tbgcontrol import plan

from .conftest import needs_rclpy

pytestmark = needs_rclpy

PERIOD_NS = 20_000_000
SLACK_NS = 30_000_000


def _status(probe, code, after: int = 0):
    return [(t, a) for t, c, a in probe.statuses() if c == code and t >= after]


# -- bad parameters --------------------------------------------------------------------------
BAD_NODE = [
    (["-p", "beta:=1.5"], "beta"),
    (["-p", "v_mx:=1.0"], "v_mx"),
    (["-p", "rate:=fast"], "rate"),
    (["-p", "beta"], "-p"),
    (["-p", "wheel_speed_max:=20.0"], "wheel_speed_max"),
    (["-p", "odom_timeout:=-1.0"], "odom_timeout"),
    (["-p", "stamped:=maybe"], "stamped"),
    (["-p", "skid_offset:=0.18"], "skid_offset needs wheel_radius and track"),
    (
        ["-p", "wheel_radius:=0.1", "-p", "track:=0.5", "-p", "skid_turn_gain:=1.5"],
        "skid_turn_gain",
    ),
]
BAD_SIM = [(["-p", "rate:=0.0"], "rate"), (["-p", "x:=.nan"], "x")]


def _check_bad(env, cases) -> None:
    procs = [
        (
            subprocess.Popen(
                [*cmd, "--ros-args", *args],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                env=env,
            ),
            name,
        )
        for cmd, args, name in cases
    ]
    for p, name in procs:
        out, err = p.communicate(timeout=120)
        lines = [ln for ln in (out + err).decode().splitlines() if ln.strip()]
        assert p.returncode == 2, lines
        assert len(lines) == 1, lines
        assert name in lines[0]


def test_bad_parameters_give_one_line_and_a_non_zero_exit(ros_domain, tmp_path) -> None:
    from ._probe import NODE_CMD, ros_env

    _check_bad(ros_env(ros_domain, tmp_path), [(NODE_CMD, *BAD_NODE[0])])


@pytest.mark.slow
def test_every_kind_of_bad_parameter_gives_one_line(ros_domain, tmp_path) -> None:
    from ._probe import NODE_CMD, SIM_CMD, ros_env

    cases = [(NODE_CMD, *c) for c in BAD_NODE[1:]] + [(SIM_CMD, *c) for c in BAD_SIM]
    _check_bad(ros_env(ros_domain, tmp_path), cases)


# -- stamps ----------------------------------------------------------------------------------
@pytest.mark.slow
def test_a_zero_stamp_arrives_tf_after_the_goal(ros_system) -> None:
    from ._probe import STATUS

    probe, _, _ = ros_system(node={"tf": 1.5}, sim={"x": 0.5, "y": 0.3, "theta": 0.0})
    sent = probe.node_now()
    probe.send_goal(0.0, 0.0, 0.0, 0)
    probe.wait(lambda: _status(probe, STATUS.SUCCEEDED, sent), 8.0, "arrived")
    ((seen, arrival),) = _status(probe, STATUS.EXECUTING, sent)[:1]
    # tf after the node received the goal: after it was sent, before its status was seen
    assert sent + 1_500_000_000 <= arrival <= seen + 1_500_000_000
    x, y, th = probe.pose_at(arrival)
    assert math.hypot(x, y) < 0.01 and abs(th) < math.radians(1.0)


@pytest.mark.slow
@pytest.mark.parametrize("ahead_s", [-7200.0, 0.5])
def test_a_stamp_in_the_past_or_too_early_is_stretched_and_reported(
    ros_system, ahead_s: float
) -> None:
    from ._probe import STATUS

    start, goal = (-1.0, 0.5, 0.0), (0.0, 0.0, 0.0)
    probe, node, _ = ros_system(
        node={"v_max": 0.5, "a_max": 1.0}, sim={"x": start[0], "y": start[1], "theta": start[2]}
    )
    sent = probe.node_now()
    stamp = sent + int(ahead_s * 1e9)
    probe.send_goal(*goal, stamp)
    probe.wait(lambda: _status(probe, STATUS.EXECUTING, sent), 5.0, "running")
    seen, arrival = _status(probe, STATUS.EXECUTING, sent)[0]
    earliest = plan(start, goal, 0.75, v_max=0.5, a_max=1.0).tf  # about 3.0 s
    assert arrival > stamp
    # the earliest arrival from when the node received the goal (between sent and seen)
    assert sent + earliest * 1e9 <= arrival <= seen + earliest * 1e9
    probe.wait(lambda: len(probe.plan) > 0, 2.0, "the plan")  # (may come after the status)
    assert to_s(probe.plan[-1].msg.poses[-1].header.stamp) == arrival
    probe.wait(lambda: "stretched" in node.text(), 2.0, "the warning")
    warn = [ln for ln in node.text().splitlines() if "stretched" in ln]
    assert len(warn) == 1 and warn[0].startswith("[WARN]")
    probe.wait(lambda: _status(probe, STATUS.SUCCEEDED, sent), earliest + 3.0, "arrived")
    x, y, _ = probe.pose_at(arrival)
    assert math.hypot(x, y) < 0.01
    assert max(abs(v) for _, v, _ in probe.commands()) <= 0.5 + 1e-9


def to_s(t) -> int:
    from ._probe import to_ns

    return to_ns(t)


@pytest.mark.slow
def test_a_goal_at_the_current_pose_holds_still(ros_system) -> None:
    from ._probe import STATUS

    here = (1.0, 2.0, 0.5)
    probe, _, _ = ros_system(sim={"x": here[0], "y": here[1], "theta": here[2]})
    sent = probe.node_now()
    probe.send_goal(*here, sent + 2_000_000_000)
    probe.wait(lambda: _status(probe, STATUS.SUCCEEDED, sent), 3.0, "arrived")
    time.sleep(1.0)
    assert probe.commands() and all(v == 0.0 and w == 0.0 for _, v, w in probe.commands())
    for _, x, y, th in probe.odom_poses():
        assert (x, y) == here[:2] and abs(th - here[2]) < 1e-12


@pytest.mark.slow
def test_a_second_goal_pre_empts_the_first(ros_system) -> None:
    from ._probe import STATUS
    from .test_arrival import check_arrival

    probe, node, _ = ros_system(sim={"x": -1.5, "y": 0.0, "theta": 0.0})
    first = probe.node_now() + 4_000_000_000
    probe.send_goal(0.0, 0.0, 0.0, first)
    time.sleep(1.5)
    here = probe.odom_poses()[-1][1:]
    second = probe.node_now() + 3_000_000_000
    probe.send_goal(-1.0, 1.0, 1.5, second)
    # the second run starts at b1 = -0.19 (heading well across the line to the goal): fast
    # early turns, so between samples r strays further from r0 xi(t) than from a head-on start
    check_arrival(probe, here, (-1.0, 1.0, 1.5), second, start_tol=0.05, r_tol=0.03)
    assert not any(a == first for _, a in _status(probe, STATUS.SUCCEEDED))
    assert "pre-empts" in node.text()


# -- safety ----------------------------------------------------------------------------------
@pytest.mark.slow
def test_odometry_that_stops_stops_the_robot(ros_system) -> None:
    """No moving command is stamped later than a timeout and a tick after the last odometry.

    The times are the node's own stamps (TwistStamped) and the moment the odometry source
    was frozen, not when the probe received anything: on a loaded machine the probe can
    miss or receive late, and a stalled node sends nothing at all, which is safe.
    """
    from ._probe import STATUS, to_ns

    timeout_ns = 300_000_000
    probe, _, sim = ros_system(node={"odom_timeout": 0.3}, sim={"x": -2.0, "y": 1.0}, stamped=True)
    probe.send_goal(0.0, 0.0, 0.0, probe.node_now() + 4_000_000_000)
    time.sleep(1.5)
    os.kill(sim.popen.pid, signal.SIGSTOP)  # the odometry source freezes mid-run
    t_stop = probe.node_now()  # no odometry can be stamped after this
    try:
        deadline = t_stop + timeout_ns + PERIOD_NS
        probe.wait(lambda: _status(probe, STATUS.ABORTED, t_stop), 3.0, "aborted")
        probe.wait(
            lambda: any(to_ns(s.msg.header.stamp) > deadline + PERIOD_NS for s in probe.cmd),
            3.0,
            "commands after the odometry timed out",
        )
        with probe.lock:
            cmds = [
                (to_ns(s.msg.header.stamp), s.msg.twist.linear.x, s.msg.twist.angular.z)
                for s in probe.cmd
            ]
            seen = max(to_ns(s.msg.header.stamp) for s in probe.odom)
        assert max(abs(v) for t, v, _ in cmds if t < seen) > 0.1  # it was moving
        after = [(v, w) for t, v, w in cmds if t > deadline]
        assert after, "no command after the odometry timed out"
        assert all(v == 0.0 and w == 0.0 for v, w in after)
        zero = min(t for t, v, w in cmds if t > seen and v == 0.0 and w == 0.0)
        assert all(v == 0.0 and w == 0.0 for t, v, w in cmds if t >= zero)
    finally:
        os.kill(sim.popen.pid, signal.SIGCONT)


@pytest.mark.slow
def test_shutdown_publishes_zero_velocity_once(ros_system) -> None:
    probe, node, _ = ros_system(sim={"x": -2.0, "y": 1.0})
    probe.send_goal(0.0, 0.0, 0.0, probe.node_now() + 4_000_000_000)
    time.sleep(1.0)
    assert node.stop() == 0
    time.sleep(0.3)
    cmds = probe.commands()
    assert abs(cmds[-2][1]) > 0.1  # moving until the end ...
    assert cmds[-1][1:] == (0.0, 0.0)  # ... then one zero


@pytest.mark.slow
def test_a_push_after_arrival_retriggers(ros_system) -> None:
    from ._probe import STATUS

    probe, node, _ = ros_system(sim={"x": -1.0, "y": 0.5})
    probe.send_goal(0.0, 0.0, 0.0, probe.node_now() + 2_000_000_000)
    probe.wait(lambda: _status(probe, STATUS.SUCCEEDED), 5.0, "arrived")
    pushed = probe.node_now()
    probe.set_pose(0.1, -0.05, 0.2)
    probe.wait(lambda: _status(probe, STATUS.EXECUTING, pushed), 3.0, "re-triggered")
    probe.wait(lambda: _status(probe, STATUS.SUCCEEDED, pushed), 10.0, "arrived again")
    x, y, th = probe.odom_poses()[-1][1:]
    assert math.hypot(x, y) < 0.01 and abs(th) < math.radians(1.0)
    assert "pushed" in node.text()


# -- a third party's odd messages ----------------------------------------------------------
@pytest.mark.slow
def test_odd_goals_from_a_third_party(ros_system) -> None:
    from ._probe import STATUS

    probe, node, _ = ros_system(node={"v_max": 1.0}, sim={"x": -1.0, "y": 0.5})
    now = probe.node_now()
    probe.send_goal(math.nan, 0.0, 0.0, now + 3_000_000_000)
    probe.send_goal(0.0, 0.0, 0.0, now + 3_000_000_000, quat=(0.0, 0.0, 0.0, 0.0))
    probe.send_goal(0.0, 0.0, 0.0, now + 3_000_000_000, quat=(0.0, 0.0, 0.0, math.inf))
    probe.send_goal(0.0, 0.0, 0.0, now + 3_000_000_000, frame="map")
    time.sleep(1.0)
    assert not _status(probe, STATUS.EXECUTING)  # none of them started a run
    assert all(v == 0.0 for _, v, _ in probe.commands())
    text = node.text()
    for why in (
        "position must be finite",
        "zero quaternion",
        "orientation must be finite",
        "frame 'map' refused",
    ):
        assert why in text
    # a quaternion scaled by 3 (not normalised) means the same heading; and a stamp hours
    # in the past is stretched, not refused
    yaw = 0.7
    q = (0.0, 0.0, 3 * math.sin(yaw / 2), 3 * math.cos(yaw / 2))
    sent = probe.node_now()
    probe.send_goal(0.2, 0.1, yaw, sent - 3 * 3600 * 1_000_000_000, quat=q)
    probe.wait(lambda: _status(probe, STATUS.SUCCEEDED, sent), 15.0, "arrived")
    x, y, th = probe.odom_poses()[-1][1:]
    assert math.hypot(x - 0.2, y - 0.1) < 0.01 and abs(th - yaw) < math.radians(1.0)
    assert "not normalised" in node.text() and "in the past" in node.text()
    assert node.popen.poll() is None


@pytest.mark.slow
def test_odd_odometry_from_a_third_party(ros_domain, tmp_path) -> None:
    """No simulator: the probe publishes the odometry itself, as a badly written driver."""
    from nav_msgs.msg import Odometry

    from ._probe import NODE_CMD, Probe, launch, time_msg

    ns = f"/tbgodd_{os.getpid()}"
    node = launch(NODE_CMD, ns, {}, ros_domain, tmp_path / "node.log")
    probe = Probe(ns, ros_domain)
    try:
        pub = probe.node.create_publisher(Odometry, "odom", 10)
        probe.wait(lambda: pub.get_subscription_count() > 1 and probe.status, 30.0, "the node")

        def odom(x, y, q, frame="odom", stamp=None):
            m = Odometry()
            m.header.frame_id = frame
            m.header.stamp = time_msg(probe.node_now() if stamp is None else stamp)
            m.pose.pose.position.x, m.pose.pose.position.y = x, y
            o = m.pose.pose.orientation
            o.x, o.y, o.z, o.w = q
            pub.publish(m)

        for _ in range(20):  # garbage first: the node must neither crash nor move
            odom(math.nan, 0.0, (0.0, 0.0, 0.0, 1.0))
            odom(0.0, 0.0, (0.0, 0.0, 0.0, 0.0))
            time.sleep(0.01)
        probe.send_goal(0.0, 0.0, 0.0, probe.node_now() + 2_000_000_000)
        time.sleep(0.5)
        assert not probe.commands()
        assert "waiting for odom" in node.text() and "odometry ignored" in node.text()
        # each cause logged (rclpy's throttle, per call site, kept only the first one)
        assert "position must be finite" in node.text() and "zero quaternion" in node.text()
        # then usable odometry, unnormalised and without stamps, at 50 Hz: the node runs
        # the goal (the pose is frozen here, so nothing arrives; the commands must be sane)
        for _ in range(50):
            odom(-0.5, 0.2, (0.0, 0.0, 0.0, 2.0), stamp=0)
            time.sleep(0.02)
        cmds = probe.commands()
        assert cmds and all(math.isfinite(v) and math.isfinite(w) for _, v, w in cmds)
        assert "zero stamp" in node.text() and "not normalised" in node.text()
        # odometry in another frame is ignored, so the node ends up with stale odometry
        for _ in range(50):
            odom(-0.5, 0.2, (0.0, 0.0, 0.0, 1.0), frame="map")
            time.sleep(0.02)
        assert "frame 'map' ignored" in node.text()
        assert probe.commands()[-1][1:] == (0.0, 0.0)
        assert node.popen.poll() is None
    finally:
        node.stop()
        probe.close()
