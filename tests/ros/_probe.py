"""Test harness: the node and the simulated robot as processes, and a probe node that watches.

The probe is an ordinary rclpy node in this process (its own context, spun in a thread) that
records every message on the run's topics with the time it arrived, and publishes goals the
way any third-party node would. Each test gets its own namespace on a domain chosen per test
run, and discovery is confined to localhost.
"""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def now_ns() -> int:
    """System time, ns (the nodes' ROS time: no use_sim_time here)."""
    return time.time_ns()


def to_ns(t: TimeMsg) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def time_msg(ns: int) -> TimeMsg:
    return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def yaw(q: Any) -> float:
    """Heading of a quaternion message (normalised or not)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), q.w**2 + q.x**2 - q.y**2 - q.z**2)


def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class Proc:
    """A node running as a child process; its stderr and stdout go to files."""

    popen: subprocess.Popen[bytes]
    log: Path
    is_controller: bool = False

    def text(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""

    def stop(self, timeout: float = 10.0) -> int:
        if self.popen.poll() is None:
            self.popen.send_signal(2)  # SIGINT, as Ctrl-C
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        return int(self.popen.returncode)


def ros_env(domain: int, log_dir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_LOG_DIR=str(log_dir),
        RCUTILS_COLORIZED_OUTPUT="0",
        PYTHONUNBUFFERED="1",
    )
    return env


def param_args(params: dict[str, Any]) -> list[str]:
    out: list[str] = []
    for k, v in params.items():
        val = str(v).lower() if isinstance(v, bool) else repr(v) if isinstance(v, float) else str(v)
        out += ["-p", f"{k}:={val}"]
    return out


def launch(cmd: list[str], ns: str, params: dict[str, Any], domain: int, log: Path) -> Proc:
    """``cmd --ros-args -r __ns:=ns -p ...`` as a child process."""
    args = [*cmd, "--ros-args", "-r", f"__ns:={ns}", *param_args(params)]
    with log.open("wb") as f:
        p = subprocess.Popen(
            args, stdout=f, stderr=subprocess.STDOUT, env=ros_env(domain, log.parent)
        )
    return Proc(p, log, is_controller=cmd[-1] != "tbgcontrol.ros.sim")


NODE_CMD = [sys.executable, "-m", "tbgcontrol.ros"]
SIM_CMD = [sys.executable, "-m", "tbgcontrol.ros.sim"]


@dataclass
class Stamped:
    """A received message and the time it arrived (ns)."""

    t: int
    msg: Any


@dataclass
class Probe:
    """The watching node; see the module docstring."""

    ns: str
    domain: int
    stamped: bool = False
    odom: list[Stamped] = field(default_factory=list)
    cmd: list[Stamped] = field(default_factory=list)
    status: list[Stamped] = field(default_factory=list)
    plan: list[Stamped] = field(default_factory=list)

    def __post_init__(self) -> None:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=self.domain)
        self.node = Node("probe", namespace=self.ns, context=self.context)
        self.lock = threading.RLock()
        n = self.node
        n.create_subscription(Odometry, "odom", self._rec(self.odom), 100)
        n.create_subscription(
            TwistStamped if self.stamped else Twist, "cmd_vel", self._rec(self.cmd), 100
        )
        n.create_subscription(GoalStatus, "status", self._rec(self.status), LATCHED)
        n.create_subscription(PathMsg, "plan", self._rec(self.plan), LATCHED)
        self.goal_pub = n.create_publisher(PoseStamped, "goal_pose", 10)
        self.set_pose_pub = n.create_publisher(PoseStamped, "tbg_sim/set_pose", 10)
        self.odom_pub: Any = None
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(n)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except Exception:  # the context went down under us: the test is over
            pass

    def _rec(self, store: list[Stamped]) -> Callable[[Any], None]:
        def cb(msg: Any) -> None:
            with self.lock:
                store.append(Stamped(now_ns(), msg))

        return cb

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        self.thread.join(2.0)

    # -- waiting ---------------------------------------------------------------------------
    def wait(self, cond: Callable[[], bool], timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                if cond():
                    return
            time.sleep(0.005)
        with self.lock:
            odom = [to_ns(s.msg.header.stamp) for s in self.odom]
        gaps = sorted(b - a for a, b in itertools.pairwise(odom))[-3:]
        raise AssertionError(
            f"timed out after {timeout} s waiting for {what} (odometry seen: {len(odom)}, "
            f"largest gaps {[g * 1e-9 for g in gaps]} s)"
        )

    def wait_ready(self, procs: list[Proc], timeout: float = 30.0) -> None:
        """Until odometry flows, the node's status is seen and it subscribes goal_pose."""

        def ready() -> bool:
            for p in procs:
                if p.popen.poll() is not None:
                    raise AssertionError(f"{p.log.name} exited early:\n{p.text()}")
            return (
                len(self.odom) > 2
                and len(self.status) > 0
                and self.goal_pub.get_subscription_count() > 0
                and all("odometry received" in p.text() for p in procs if p.is_controller)
            )

        self.wait(ready, timeout, "the node and the simulated robot")

    def node_now(self) -> int:
        """The probe's ROS clock, ns (the same system clock the nodes use)."""
        return int(self.node.get_clock().now().nanoseconds)

    # -- publishing ------------------------------------------------------------------------
    def send_goal(
        self,
        x: float,
        y: float,
        th: float,
        stamp_ns: int,
        frame: str = "odom",
        quat: tuple[float, float, float, float] | None = None,
    ) -> PoseStamped:
        msg = PoseStamped()
        msg.header.frame_id = frame
        msg.header.stamp = time_msg(stamp_ns)
        msg.pose.position.x, msg.pose.position.y = x, y
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (
            quat if quat is not None else (0.0, 0.0, math.sin(th / 2), math.cos(th / 2))
        )
        self.goal_pub.publish(msg)
        return msg

    def set_pose(self, x: float, y: float, th: float) -> None:
        msg = PoseStamped()
        msg.pose.position.x, msg.pose.position.y = x, y
        msg.pose.orientation.z, msg.pose.orientation.w = math.sin(th / 2), math.cos(th / 2)
        self.set_pose_pub.publish(msg)

    # -- reading ---------------------------------------------------------------------------
    def statuses(self) -> Iterator[tuple[int, int, int]]:
        """``(receipt ns, status code, arrival stamp ns)`` of every status message."""
        with self.lock:
            items = list(self.status)
        for s in items:
            yield s.t, int(s.msg.status), to_ns(s.msg.goal_info.stamp)

    def odom_poses(self) -> list[tuple[int, float, float, float]]:
        """``(stamp ns, x, y, theta)`` of every odometry message."""
        with self.lock:
            items = list(self.odom)
        out = []
        for s in items:
            p = s.msg.pose.pose
            out.append((to_ns(s.msg.header.stamp), p.position.x, p.position.y, yaw(p.orientation)))
        return out

    def commands(self) -> list[tuple[int, float, float]]:
        """``(receipt ns, v, omega)`` of every cmd_vel."""
        with self.lock:
            items = list(self.cmd)
        out = []
        for s in items:
            tw = s.msg.twist if self.stamped else s.msg
            out.append((s.t, tw.linear.x, tw.angular.z))
        return out

    def pose_at(self, t_ns: int, timeout: float = 3.0) -> tuple[float, float, float]:
        """The first odometry pose stamped at or after ``t_ns`` (waits for it)."""
        self.wait(
            lambda: bool(self.odom) and to_ns(self.odom[-1].msg.header.stamp) >= t_ns,
            timeout,
            "odometry that late",
        )
        for ts, x, y, th in self.odom_poses():
            if ts >= t_ns:
                return x, y, th
        raise AssertionError("no odometry that late")


class STATUS:
    """The node's status codes (action_msgs/GoalStatus)."""

    IDLE = GoalStatus.STATUS_UNKNOWN
    EXECUTING = GoalStatus.STATUS_EXECUTING
    SUCCEEDED = GoalStatus.STATUS_SUCCEEDED
    ABORTED = GoalStatus.STATUS_ABORTED
