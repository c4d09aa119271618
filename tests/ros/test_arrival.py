"""The node and the simulated robot as two processes over real DDS: arrival at the stamp."""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.special import betaincinv

from .conftest import needs_rclpy

pytestmark = needs_rclpy

# delivery and scheduling on a loaded 2-core machine: one CI dry run's probe received the
# SUCCEEDED status 98 ms after the stamp, the node having logged its arrival at +8.7 ms
# (30 ms failed it; the node's own timing is checked to the nanosecond by the EXECUTING
# status's stamp, and the pose at the stamp below)
SLACK_NS = 100_000_000


def xi(t: np.ndarray, tf: float, beta: float) -> np.ndarray:
    """The TBG from its closed form, ``I_xi(1-beta, 1-beta) = 1 - t/tf`` (independent of
    the library's implementation)."""
    a = 1.0 - beta
    return np.asarray(betaincinv(a, a, np.clip(1.0 - t / tf, 0.0, 1.0)))


def check_arrival(
    probe,
    start,
    goal,
    stamp: int,
    rate: float = 50.0,
    beta: float = 0.75,
    tol_xy: float = 0.01,
    tol_deg: float = 1.0,
    start_tol: float = 1e-3,
    r_tol: float = 0.01,
    noisy: bool = False,
) -> None:
    """The run to ``goal`` arrives at ``stamp`` (ns): status, pose, commands, TBG timing."""
    from ._probe import STATUS, to_ns, wrap

    period_ns = int(1e9 / rate)
    done = lambda: any(c == STATUS.SUCCEEDED and a >= stamp for _, c, a in probe.statuses())  # noqa: E731
    probe.wait(done, (stamp - probe.node_now()) * 1e-9 + 5.0, "status arrived")
    t_arrived = next(t for t, c, a in probe.statuses() if c == STATUS.SUCCEEDED and a >= stamp)
    probe.wait(lambda: probe.odom_poses()[-1][0] > stamp + 300_000_000, 5.0, "odometry after")

    # the node announced the arrival asked for, to the nanosecond, and reported it on time
    running = [a for _, c, a in probe.statuses() if c == STATUS.EXECUTING]
    assert running and running[-1] == stamp
    assert stamp <= t_arrived <= stamp + period_ns + SLACK_NS

    # at the stamp the robot is at the goal, and it stays there
    for t in (stamp, stamp + 300_000_000):
        x, y, th = probe.pose_at(t)
        assert math.hypot(x - goal[0], y - goal[1]) < tol_xy
        assert abs(wrap(th - goal[2])) < math.radians(tol_deg)

    # the run's motion ends at the stamp: after it the robot holds (or the library's final
    # alignment closes the last fraction of a millimetre), it does not move on
    after = [(x, y, th) for ts, x, y, th in probe.odom_poses() if ts >= stamp]
    assert len(after) > 20
    if not noisy:  # the path length and the total turn after the stamp
        travel = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(after))
        turn = sum(abs(wrap(b[2] - a[2])) for a, b in itertools.pairwise(after))
    else:  # noisy odometry: the drift between the means of the first and last ten
        a, b = np.mean(after[:10], axis=0), np.mean(after[-10:], axis=0)
        travel, turn = math.hypot(*(b[:2] - a[:2])), abs(wrap(b[2] - a[2]))
    assert travel < 2e-3 and turn < math.radians(0.5)
    assert max(abs(v) for t, v, _ in probe.commands() if t < stamp) > 0.05  # it did drive

    # and the way there keeps the TBG's clock: r(t) = r0 xi(t - t0) (eq. 23), t0 the plan's
    # first stamp and xi from the closed form
    plan = probe.plan[-1].msg
    t0 = to_ns(plan.poses[0].header.stamp)
    assert to_ns(plan.poses[-1].header.stamp) == stamp
    p0 = plan.poses[0].pose.position
    assert math.hypot(p0.x - start[0], p0.y - start[1]) < start_tol
    start = (p0.x, p0.y)  # where the run began (a pre-empting goal starts on the move)
    tf = (stamp - t0) * 1e-9
    odo = np.array([(ts, x, y) for ts, x, y, _ in probe.odom_poses() if t0 <= ts <= stamp])
    r = np.hypot(odo[:, 1] - goal[0], odo[:, 2] - goal[1])
    r0 = math.hypot(start[0] - goal[0], start[1] - goal[1])
    design = r0 * xi((odo[:, 0] - t0) * 1e-9, tf, beta)
    assert np.max(np.abs(r - design)) < r_tol * max(r0, 1.0)
    # the robot did make the whole way in that time (it did not idle, then rush)
    assert r[0] > 0.99 * r0 and (odo[-1, 0] - odo[0, 0]) > 0.9 * (stamp - t0)


@pytest.mark.slow
def test_goal_stamped_four_seconds_ahead_arrives_at_the_stamp(ros_system) -> None:
    start, goal = (-2.0, 1.0, 0.3), (0.0, 0.0, 0.0)
    probe, node, _ = ros_system(sim={"x": start[0], "y": start[1], "theta": start[2]})
    stamp = probe.node_now() + 4_000_000_000
    probe.send_goal(*goal, stamp)
    check_arrival(probe, start, goal, stamp)
    assert node.popen.poll() is None


@pytest.mark.slow
def test_ticks_delayed_at_random_by_up_to_half_a_period_still_arrive(ros_system) -> None:
    start, goal = (-2.0, 1.0, 0.3), (0.5, 0.2, -0.4)
    jitter = [sys.executable, str(Path(__file__).with_name("_jitter_node.py"))]
    probe, _, _ = ros_system(sim={"x": start[0], "y": start[1], "theta": start[2]}, node_cmd=jitter)
    stamp = probe.node_now() + 4_000_000_000
    probe.send_goal(*goal, stamp)
    # a tick late by d holds the previous command d longer: between ticks the robot strays
    # from r0 xi(t) by up to about v d (1.5 m/s x 10 ms, more when the machine is busy)
    check_arrival(probe, start, goal, stamp, r_tol=0.03)


@pytest.mark.slow
def test_twist_stamped_and_another_rate(ros_system) -> None:
    start, goal = (1.0, -1.0, 2.0), (0.0, 0.0, math.pi / 2)
    probe, _, _ = ros_system(
        node={"rate": 20, "beta": 0.6},
        sim={"x": start[0], "y": start[1], "theta": start[2]},
        stamped=True,
    )
    stamp = probe.node_now() + 3_000_000_000
    probe.send_goal(*goal, stamp)
    check_arrival(probe, start, goal, stamp, rate=20.0, beta=0.6)
    msg = probe.cmd[-1].msg
    assert msg.header.frame_id == "base_link" and msg.header.stamp.sec > 0


@pytest.mark.slow
def test_noisy_odometry_still_arrives(ros_system) -> None:
    start, goal = (-1.5, -1.0, 0.5), (0.0, 0.0, 0.0)
    noise = {"noise_xy": 1e-3, "noise_theta": 5e-3}
    probe, _, _ = ros_system(
        node=noise, sim={"x": start[0], "y": start[1], "theta": start[2], "seed": 7, **noise}
    )
    stamp = probe.node_now() + 4_000_000_000
    probe.send_goal(*goal, stamp)
    # the odometry itself is noisy (1 mm, 0.3 deg): judged on it, with room for that noise
    check_arrival(probe, start, goal, stamp, tol_xy=0.01, tol_deg=1.5, start_tol=0.006, noisy=True)


@pytest.mark.slow
def test_command_latency_is_compensated_or_refused(ros_system, ros_domain, tmp_path) -> None:
    """A robot that acts 40 ms after each command: with a tbgcontrol whose robot loop
    compensates latency the node arrives on time; with one that cannot, it refuses to start."""
    from tbgcontrol.ros._core import library_support

    from ._probe import NODE_CMD, ros_env

    if not library_support()["latency"]:
        r = subprocess.run(
            [*NODE_CMD, "--ros-args", "-p", "latency:=0.04"],
            capture_output=True,
            text=True,
            env=ros_env(ros_domain, tmp_path),
            timeout=120,
        )
        lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
        assert r.returncode == 2 and len(lines) == 1 and "latency" in lines[0]
        return
    start, goal = (-2.0, 1.0, 0.3), (0.0, 0.0, 0.0)
    probe, _, _ = ros_system(
        node={"latency": 0.04},
        sim={"x": start[0], "y": start[1], "theta": start[2], "latency": 0.04},
    )
    stamp = probe.node_now() + 4_000_000_000
    probe.send_goal(*goal, stamp)
    check_arrival(probe, start, goal, stamp, r_tol=0.03)
