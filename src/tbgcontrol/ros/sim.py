"""The ``tbg_sim`` ROS 2 node: a simulated unicycle for trying the controller and for tests.

It keeps the robot's pose in continuous time: each received ``cmd_vel`` (geometry_msgs/Twist,
or TwistStamped with ``stamped:=true``) is held until the next one, and the pose moves along
the exact arc of the held command (a circle or a segment), advanced to the moment of each
event, so the odometry it publishes at ``rate`` Hz (nav_msgs/Odometry, stamped with the time
it describes) is exact whatever the two rates are. Options: a command latency, Gaussian
odometry noise (seeded), and ``~/set_pose`` (geometry_msgs/PoseStamped) to push the robot.

With ``plant:=physics`` (the ``physics`` extra) the robot is the physics bench's instead
(:class:`tbgcontrol.physics.live.LivePlant`: PyBullet at ``physics_hz``, the ``robot``'s
torque-limited wheel motors driven with the wheel speeds of each ``cmd_vel``), stepped in
real time: every event steps the physics up to the time it happens, and the odometry is the
axle centre's true pose and its twist in the child frame, stamped with the physics clock.
"""

from __future__ import annotations

import math
import random
import sys
from collections import deque
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from ..errors import TBGInputError
from ..plant import arc
from ._geometry import planar_pose, quaternion_from_yaw
from ._params import (
    SIM_PARAMS,
    SIM_USAGE,
    SimConfig,
    calibrate_command,
    sim_config,
    usage,
    wants_help,
)
from .node import read_params, refuse_changes, run_node

if TYPE_CHECKING:
    from ..physics.live import LivePlant

NODE_NAME = "tbg_sim"
PHYSICS_HINT = "pip install 'tbgcontrol[physics]'"
#: physics further behind real time than this (s) after catching up is logged
BEHIND_WARN = 0.05


def physics_plant(c: SimConfig, t0: float) -> LivePlant:
    """The bench robot ``plant:=physics`` asks for, started at ``t0`` (s).

    Raises
    ------
    TBGInputError
        Naming ``plant:=physics`` and the install line when PyBullet is missing.
    """
    from ..physics.bench import require_pybullet
    from ..physics.live import LivePlant

    try:
        require_pybullet()
    except ImportError:
        raise TBGInputError(
            f"parameter plant:=physics needs PyBullet (the physics extra): {PHYSICS_HINT}"
        ) from None
    from ..physics.robots import ROBOTS

    spec = ROBOTS[c.robot](**c.robot_overrides())
    return LivePlant(
        spec,
        (c.x, c.y, c.theta),
        t0,
        physics_hz=c.physics_hz,
        latency=c.latency,
        lateral_friction=c.friction,
    )


class UnicycleState:
    """Pose of a unicycle under held commands, in continuous time (no ROS).

    Parameters
    ----------
    t : float
        Start time, s.
    pose : (float, float, float)
        Start pose (m, m, rad).
    latency : float
        A command given at ``t`` acts from ``t + latency`` (s).
    """

    def __init__(self, t: float, pose: tuple[float, float, float], latency: float = 0.0) -> None:
        self.t = t
        self.pose = pose
        self.latency = latency
        self.cmd = (0.0, 0.0)
        self._queue: deque[tuple[float, float, float]] = deque()

    def command(self, t: float, v: float, w: float) -> None:
        """Take the command ``(v [m/s], omega [rad/s])`` given at ``t`` (s)."""
        self.advance(t)
        self._queue.append((t + self.latency, v, w))

    def advance(self, t: float) -> tuple[float, float, float]:
        """Move the pose to time ``t`` (s) along the held commands; returns it."""
        while self._queue and self._queue[0][0] <= t:
            ta, v, w = self._queue.popleft()
            if ta > self.t:
                self.pose = arc(*self.pose, *self.cmd, ta - self.t)
                self.t = ta
            self.cmd = (v, w)
        if t > self.t:
            self.pose = arc(*self.pose, *self.cmd, t - self.t)
            self.t = t
        return self.pose

    def set_pose(self, t: float, pose: tuple[float, float, float]) -> None:
        """Move the robot to ``pose`` at ``t`` (a push); the held command continues."""
        self.advance(t)
        self.pose = pose


class TBGSimNode(Node):
    """The simulated robot; see the module docstring."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(
            NODE_NAME, automatically_declare_parameters_from_overrides=True, **node_kwargs
        )
        self.cfg: SimConfig = sim_config(read_params(self, SIM_PARAMS))
        self.add_on_set_parameters_callback(refuse_changes)
        c = self.cfg
        # the physics world first (loading and settling take a while), then the clock starts
        self.physics = physics_plant(c, 0.0) if c.plant == "physics" else None
        self._epoch_ns = self.get_clock().now().nanoseconds
        self.state = UnicycleState(0.0, (c.x, c.y, c.theta), c.latency)
        self.rng = random.Random(c.seed)
        self.rejected = 0
        twist_type = TwistStamped if c.stamped else Twist
        self.odom_pub = self.create_publisher(Odometry, "odom", 10)
        self.create_subscription(twist_type, "cmd_vel", self._on_cmd, 10)
        self.create_subscription(PoseStamped, "~/set_pose", self._on_set_pose, 10)
        self.create_timer(1.0 / c.rate, self._publish)
        if self.physics is None:
            what = "unicycle"
        else:
            r = self.physics.spec
            what = (
                f"{r.name} in PyBullet at {c.physics_hz:g} Hz (wheel radius {r.wheel_radius:g} m, "
                f"track {r.track:g} m, {r.max_torque:g} N m, {r.wheel_speed_max:g} rad/s)"
            )
        self.get_logger().info(
            f"{what} at ({c.x:g}, {c.y:g}, {c.theta:g}), odom at {c.rate:g} Hz in {c.frame_id!r}"
        )
        cal = calibrate_command(c)
        if cal is not None:
            self.get_logger().info(
                f"a skid steer: run the controller in skid mode, calibrated on this robot: "
                f"tbg ros --ros-args $({cal})"
            )

    def destroy_node(self) -> None:
        """Destroy the node and disconnect its physics."""
        if self.physics is not None:
            self.physics.close()
        super().destroy_node()

    def _now(self) -> float:
        return (self.get_clock().now().nanoseconds - self._epoch_ns) * 1e-9

    def _time_msg(self, t: float) -> TimeMsg:
        ns = self._epoch_ns + round(t * 1e9)
        return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _on_cmd(self, msg: Twist | TwistStamped) -> None:
        tw = msg.twist if isinstance(msg, TwistStamped) else msg
        v, w = float(tw.linear.x), float(tw.angular.z)
        if not (math.isfinite(v) and math.isfinite(w)):
            self.rejected += 1
            self.get_logger().warning(
                f"non-finite cmd_vel ({v}, {w}) ignored ({self.rejected} so far)",
                throttle_duration_sec=1.0,
            )
            return
        if self.physics is not None:
            self.physics.command(self._now(), v, w)
        else:
            self.state.command(self._now(), v, w)

    def _on_set_pose(self, msg: PoseStamped) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        try:
            pose, _ = planar_pose(p.x, p.y, q.x, q.y, q.z, q.w)
        except TBGInputError as exc:
            self.get_logger().warning(f"set_pose ignored: {exc}")
            return
        if self.physics is not None:
            self.physics.set_pose(self._now(), pose)
        else:
            self.state.set_pose(self._now(), pose)
        self.get_logger().info(f"moved to ({pose[0]:.3f}, {pose[1]:.3f}, {pose[2]:.3f})")

    def _odometry(self) -> tuple[float, tuple[float, float, float], tuple[float, float, float]]:
        """Time (s), pose and twist in the child frame of the robot, now."""
        t = self._now()
        if self.physics is None:
            pose = self.state.advance(t)
            v, w = self.state.cmd
            return t, pose, (v, 0.0, w)
        ts = self.physics.advance(t)
        behind = self._now() - ts
        if behind > BEHIND_WARN:
            self.get_logger().warning(
                f"the physics is {behind:.3f} s behind real time (the machine is too busy)",
                throttle_duration_sec=1.0,
            )
        pose, twist = self.physics.odometry()
        return ts, pose, twist

    def _publish(self) -> None:
        t, (x, y, th), (vx, vy, wz) = self._odometry()
        c = self.cfg
        if c.noise_xy > 0.0:
            x += self.rng.gauss(0.0, c.noise_xy)
            y += self.rng.gauss(0.0, c.noise_xy)
        if c.noise_theta > 0.0:
            th += self.rng.gauss(0.0, c.noise_theta)
        msg = Odometry()
        msg.header.stamp = self._time_msg(t)
        msg.header.frame_id = c.frame_id
        msg.child_frame_id = c.child_frame_id
        msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
        o = msg.pose.pose.orientation
        o.x, o.y, o.z, o.w = quaternion_from_yaw(th)
        cov_xy, cov_th = c.noise_xy**2, c.noise_theta**2
        cov = [0.0] * 36
        cov[0] = cov[7] = cov_xy
        cov[35] = cov_th
        msg.pose.covariance = cov
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = vx, vy
        msg.twist.twist.angular.z = wz
        self.odom_pub.publish(msg)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tbg ros-sim``; returns the exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    if wants_help(args):
        print(usage(SIM_PARAMS, SIM_USAGE))
        return 0
    return run_node(args, TBGSimNode, NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
