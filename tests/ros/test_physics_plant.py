"""``tbg ros-sim`` with ``plant:=physics``: the physics bench stepped live, over real DDS.

The plant itself (:class:`tbgcontrol.physics.live.LivePlant`) is checked against the
bench's own closed loop (:meth:`Bench.run`, the same physics step for step) and its twist
against finite differences of its poses; the node against the controller over DDS.
"""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

from tbgcontrol.errors import TBGInputError
from tbgcontrol.ros._params import sim_config

from .conftest import needs_rclpy

try:
    import pybullet  # noqa: F401

    HAVE_PYBULLET = True
except ImportError:
    HAVE_PYBULLET = False

needs_pybullet = pytest.mark.skipif(
    not HAVE_PYBULLET, reason="pybullet is not installed (pip install 'tbgcontrol[physics]')"
)


# how far the Husky's DDS path may stray from the bench's over the first 40% of its run, m
# (it drives 0.5 m in that time; measured 9-17 mm unloaded, 14-29 mm beside two busy cores)
PATH_GAP = 0.05


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@needs_pybullet
@pytest.mark.parametrize("latency", [0, 2])
def test_the_live_plant_replays_the_bench_s_closed_loop_exactly(latency: int) -> None:
    """Fed, at the times they were given, the commands of a :meth:`Bench.run`, the live plant
    goes through the same physics: the same poses at every tick, to the last bit, whatever
    its clock's origin (here 3.7 s) and with the latency given in seconds instead of ticks."""
    from tbgcontrol import LimitWarning
    from tbgcontrol.physics import Bench, diffbot
    from tbgcontrol.physics.laws import bench_controller
    from tbgcontrol.physics.live import LivePlant

    spec = diffbot(mass=12.0, max_torque=3.0)
    start, rate, t0 = (-0.6, 0.3, 0.4), 50.0, 3.7
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        ctl = bench_controller("tbg", spec, start, (0, 0, 0), 1.5, 0.75, rate=rate, latency=latency)
        with Bench(spec) as bench:
            run = bench.run(ctl, start, rate, 0.3, latency=latency)
    assert np.max(np.abs(run.cmd[:, 0])) > 0.3  # it drove
    with LivePlant(spec, start, t0, latency=latency / rate) as plant:
        poses = []
        for k, (v, w) in enumerate(run.cmd):
            t = t0 + k / rate
            assert plant.advance(t) == pytest.approx(t, abs=1e-12)
            poses.append(plant.pose())
            plant.command(t, v, w)
    np.testing.assert_array_equal(np.array(poses), run.pose)


@needs_pybullet
@pytest.mark.parametrize("robot", ["diffbot", "bigwheel", "husky"])
def test_the_odometry_twist_is_the_axle_centre_s_in_the_robot_frame(robot: str) -> None:
    """Turning on a circle: the twist ``odometry()`` reports (from the engine's base velocity,
    moved to the axle centre and rotated into the robot's frame) is the central difference
    of the poses 1 ms either side, in the robot's frame."""
    from tbgcontrol.physics import diffbot, husky
    from tbgcontrol.physics.live import LivePlant

    spec = {
        "diffbot": diffbot(),
        "bigwheel": diffbot(mass=20.0, max_torque=4.0, wheel_radius=0.08, track=0.4),
        "husky": husky(),
    }[robot]
    with LivePlant(spec, (0.3, -0.2, 0.5), 2.0) as plant:
        plant.command(2.0, 0.4, 0.8)
        plant.advance(3.5)
        a = plant.pose()
        assert plant.advance(3.501) == pytest.approx(3.501, abs=1e-12)
        pose, (vx, vy, wz) = plant.odometry()
        plant.advance(3.502)
        b = plant.pose()
    for x, u, w in zip(pose, a, b, strict=True):  # the pose it reports is the one between
        assert min(u, w) - 1e-12 <= x <= max(u, w) + 1e-12
    dx, dy, th = b[0] - a[0], b[1] - a[1], pose[2]
    fd = (
        (dx * math.cos(th) + dy * math.sin(th)) / 0.002,
        (-dx * math.sin(th) + dy * math.cos(th)) / 0.002,
        _wrap(b[2] - a[2]) / 0.002,
    )
    assert abs(fd[0]) > 0.3 and abs(fd[2]) > 0.2  # it is moving and turning
    assert (vx, vy, wz) == pytest.approx(fd, abs=5e-3)


@needs_pybullet
def test_the_live_plant_steps_on_its_grid_and_applies_commands_at_their_time() -> None:
    """``advance`` goes to the last physics step at or before the time asked; a command
    given between two steps (and ``latency`` later) acts from the next one; ``set_pose``
    moves the robot at once and at rest."""
    from tbgcontrol.physics import diffbot
    from tbgcontrol.physics.live import LivePlant

    with LivePlant(diffbot(), (0.0, 0.0, 0.0), 1.0, physics_hz=2000.0, latency=0.0102) as plant:
        assert plant.t == 1.0 and plant.advance(0.5) == 1.0  # never backwards
        assert plant.advance(1.01234) == pytest.approx(1.012, abs=1e-12)  # 24 steps of 0.5 ms
        plant.command(1.0203, 0.5, 0.0)  # acts from 1.0305 -> the step at 1.0305
        plant.advance(1.0300)
        assert plant.cmd == (0.0, 0.0) and plant.wheels == (0.0, 0.0)
        plant.advance(1.0305)
        assert plant.cmd == (0.5, 0.0) and plant.wheels == (10.0, 10.0)
        plant.command(1.04, 10.0, 0.0)  # beyond the driver's 30 rad/s: clipped
        plant.advance(1.06)
        assert plant.wheels == (30.0, 30.0) and plant.cmd == (10.0, 0.0)
        with pytest.raises(TBGInputError, match="finite"):
            plant.command(1.07, math.nan, 0.0)
        with pytest.raises(TBGInputError, match="time t must be finite"):
            plant.advance(math.inf)
        plant.command(1.07, 0.0, 0.0)
        plant.advance(1.5)
        plant.set_pose(1.5, (1.0, -2.0, 2.5))
        pose, twist = plant.odometry()
        assert pose == pytest.approx((1.0, -2.0, 2.5), abs=1e-6)  # the engine: float32 parts
        assert twist == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
        plant.advance(2.0)  # standing, commanded to stand: it stays
        assert plant.pose() == pytest.approx((1.0, -2.0, 2.5), abs=1e-3)


def test_the_simulator_s_physics_parameters_are_checked() -> None:
    cfg = sim_config({"plant": "physics", "robot": "diffbot", "mass": 20, "max_torque": 4.0})
    assert cfg.robot_overrides() == {"mass": 20.0, "max_torque": 4.0}
    assert sim_config({}).plant == "unicycle"
    bad = {
        "plant": ({"plant": "bullet"}, "parameter plant must be one of unicycle, physics"),
        "robot": ({"plant": "physics", "robot": "r2d2"}, "parameter robot must be one of"),
        "unicycle": ({"robot": "husky"}, "parameter robot is read by plant:=physics only"),
        "husky": (
            {"plant": "physics", "robot": "husky", "track": 0.6},
            "parameter track is read by robot:=diffbot only",
        ),
        "hz": ({"plant": "physics", "physics_hz": 500.0}, r"physics_hz \(Hz\) must be >= 1000"),
        "torque": ({"plant": "physics", "max_torque": -1.0}, "max_torque"),
    }
    for values, message in bad.values():
        with pytest.raises(TBGInputError, match=message):
            sim_config(values)


BLOCKED = """
import sys
sys.modules["pybullet"] = None  # as if the physics extra were not installed
from tbgcontrol.ros import sim_main
sys.exit(sim_main(["--ros-args", "-p", "plant:=physics", "-p", "robot:=husky"]))
"""


@needs_rclpy
def test_plant_physics_without_the_extra_is_one_line_and_exit_2(ros_domain, tmp_path) -> None:
    from ._probe import ros_env

    r = subprocess.run(
        [sys.executable, "-c", BLOCKED],
        capture_output=True,
        text=True,
        env=ros_env(ros_domain, tmp_path),
        timeout=120,
    )
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and "plant:=physics" in lines[0], lines
    assert "pip install 'tbgcontrol[physics]'" in lines[0]


def _robot_limits(spec: object) -> dict[str, float]:
    """The controller's parameters for a bench robot, as the bench's own TBG law plans
    (physics/laws.py): its geometry, its wheel speed and acceleration limits with the
    bench's headroom."""
    from tbgcontrol.physics.laws import HEADROOM

    return {
        "wheel_radius": spec.wheel_radius,  # type: ignore[attr-defined]
        "track": spec.track,  # type: ignore[attr-defined]
        "wheel_speed_max": HEADROOM * spec.wheel_speed_max,  # type: ignore[attr-defined]
        "wheel_accel_max": HEADROOM * spec.wheel_accel_max,  # type: ignore[attr-defined]
    }


@needs_rclpy
@needs_pybullet
@pytest.mark.slow
@pytest.mark.parametrize(
    "case",
    [
        ("diffbot", {}, (-2.0, 1.0, 0.3), (0.0, 0.0, 0.0)),
        ("diffbot", {"mass": 20.0, "max_torque": 4.0}, (-1.0, -0.8, 1.0), (0.3, 0.2, -0.5)),
    ],
    ids=["diffbot", "heavy-diffbot"],
)
def test_the_physics_robot_arrives_at_the_stamp_over_dds(ros_system, case) -> None:
    """``tbg_controller`` and ``tbg_sim plant:=physics`` as two processes: a goal stamped
    now + 5 s is reached at the stamp within 2 mm and 0.2 deg (on the bench the same law
    comes within 0.1 mm and 0.01 deg; the rest is room for a loaded machine's scheduling),
    and the robot stays there."""
    from tbgcontrol.physics import diffbot
    from tbgcontrol.physics.laws import time_budget

    from ._probe import STATUS, to_ns, wrap
    from .test_arrival import xi

    robot, shape, start, goal = case
    spec = diffbot(**shape)
    # 5 s is feasible for the robot's limits (with the headroom): the stamp is not stretched
    assert time_budget(spec, start, goal, 1e-3, 0.75) < 4.9
    probe, node, sim = ros_system(
        node=_robot_limits(spec),
        sim={"x": start[0], "y": start[1], "theta": start[2], "plant": "physics", "robot": robot}
        | shape,
    )
    stamp = probe.node_now() + 5_000_000_000
    probe.send_goal(*goal, stamp)
    probe.wait(
        lambda: any(c == STATUS.SUCCEEDED and a >= stamp for _, c, a in probe.statuses()),
        (stamp - probe.node_now()) * 1e-9 + 5.0,
        "status arrived",
    )
    running = [a for _, c, a in probe.statuses() if c == STATUS.EXECUTING]
    assert running and running[-1] == stamp
    probe.wait(lambda: probe.odom_poses()[-1][0] > stamp + 1_000_000_000, 5.0, "odometry after")
    for t in (stamp, stamp + 1_000_000_000):
        x, y, th = probe.pose_at(t)
        assert math.hypot(x - goal[0], y - goal[1]) < 2e-3, (t - stamp, x, y)
        assert abs(wrap(th - goal[2])) < math.radians(0.2), (t - stamp, th)
    # the odometry is stamped by the physics clock: its stamps differ by whole 1 ms steps
    stamps = np.array([ts for ts, *_ in probe.odom_poses()], dtype=np.int64)
    gaps = np.diff(stamps)
    assert np.all(gaps > 0) and np.all(np.abs(gaps - 1_000_000 * np.round(gaps / 1e6)) <= 2)
    # and that clock keeps real time: a message arrives a few ms after the moment it describes
    with probe.lock:
        lag = np.array([s.t - to_ns(s.msg.header.stamp) for s in probe.odom]) * 1e-9
    print(f"odometry lag: median {np.median(lag) * 1e3:.2f} ms, max {lag.max() * 1e3:.1f} ms")
    assert lag.min() > -0.002 and np.median(lag) < 0.02
    # and the way there keeps the TBG's clock, r(t) = r0 xi(t - t0), xi from its closed form
    plan = probe.plan[-1].msg
    t0 = to_ns(plan.poses[0].header.stamp)
    p0 = plan.poses[0].pose.position
    assert math.hypot(p0.x - start[0], p0.y - start[1]) < 5e-3  # where the robot settled
    odo = np.array([(ts, x, y) for ts, x, y, _ in probe.odom_poses() if t0 <= ts <= stamp])
    r = np.hypot(odo[:, 1] - goal[0], odo[:, 2] - goal[1])
    r0 = math.hypot(p0.x - goal[0], p0.y - goal[1])
    design = r0 * xi((odo[:, 0] - t0) * 1e-9, (stamp - t0) * 1e-9, 0.75)
    assert np.max(np.abs(r - design)) < 0.02 * r0
    assert max(abs(v) for _, v, _ in probe.commands()) > 0.2  # it did drive
    assert node.popen.poll() is None and sim.popen.poll() is None


@needs_rclpy
@needs_pybullet
@pytest.mark.slow
def test_the_husky_over_dds_does_as_well_as_on_the_bench(ros_system) -> None:
    """The Husky, a skid steer, is the hard case of the bench: the same law in the bench's
    own closed loop (no DDS, no real time) sets what it can reach. Over DDS, with
    ``tbg_sim plant:=physics robot:=husky`` as the plant, the robot follows the bench's path
    over the first 40% of the run (at the same time from the plan's start; later the two part:
    the skid steer's stick-slip amplifies the DDS run's timing), and at the stamp it is no
    farther from the goal than the bench plus 8 cm: it drives the plant into the goal's
    neighbourhood, on time.

    The heading at the stamp is not checked: the plain law on a skid steer (told its
    geometric track) is chaotic near the goal and each DDS run's timing differs. Measured at
    the stamp: 0.8-6 deg over 12 unloaded runs against the bench's 2 deg, 22-41 deg in 3 of 4
    runs beside two busy cores, and 27 deg on one CI run (a re-plan 1.2 s before the stamp).
    The skid mode's DDS tests (tests/ros/test_skid.py) are the tight ones, heading
    included."""
    from tbgcontrol import LimitWarning
    from tbgcontrol.physics import Bench, husky
    from tbgcontrol.physics.laws import bench_controller

    from ._probe import STATUS, to_ns

    spec = husky()
    start, goal, lead = (-1.5, 0.8, 0.3), (0.0, 0.0, 0.0), 6.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        # as the node runs it: without the governor (it keeps to the stamp it announced)
        ctl = bench_controller("tbg", spec, start, goal, lead, 0.75, rate=50.0, governor=None)
        with Bench(spec) as bench:
            run = bench.run(ctl, start, 50.0, 0.5)
    assert run.tf == lead  # feasible: not stretched on the bench either
    e_bench, _ = run.at(lead)

    probe, _, _ = ros_system(
        node=_robot_limits(spec),
        sim={"x": start[0], "y": start[1], "theta": start[2], "plant": "physics", "robot": "husky"},
    )
    stamp = probe.node_now() + int(lead * 1e9)
    probe.send_goal(*goal, stamp)
    probe.wait(
        lambda: any(c == STATUS.EXECUTING and a == stamp for _, c, a in probe.statuses()),
        5.0,
        "the run to the stamp",
    )
    x, y, _ = probe.pose_at(stamp, timeout=lead + 5.0)
    e_ros = math.hypot(x - goal[0], y - goal[1])
    assert e_ros < e_bench + 0.08, (e_ros, e_bench)
    # the way there: the bench's path, at the same time since the plan's start
    t0 = to_ns(probe.plan[0].msg.poses[0].header.stamp)
    odo = np.array([p for p in probe.odom_poses() if t0 <= p[0] <= t0 + int(lead * 0.4e9)])
    assert odo.shape[0] > 100
    tb = (odo[:, 0] - t0) * 1e-9
    xb = np.interp(tb, run.t, run.pose[:, 0])
    yb = np.interp(tb, run.t, run.pose[:, 1])
    gap = np.hypot(odo[:, 1] - xb, odo[:, 2] - yb)
    print(f"the DDS path from the bench's: max {gap.max() * 1e3:.1f} mm")
    assert gap.max() < PATH_GAP, gap.max()
    assert math.hypot(x - start[0], y - start[1]) > 1.0  # it did drive most of the way
