"""The ``tbg_controller`` ROS 2 node: drive the robot to a goal pose at the goal's timestamp.

Topics (relative names, so ``--ros-args -r __ns:=/robot1`` or ``-r odom:=...`` remap them):

* subscribes ``odom`` (nav_msgs/Odometry, the axle centre's pose in the odometry frame;
  sensor-data QoS, so reliable and best-effort publishers both connect) and ``goal_pose``
  (geometry_msgs/PoseStamped; ``header.stamp`` is the **arrival time**, zero for
  ``now + tf``);
* publishes ``cmd_vel`` (geometry_msgs/Twist, or TwistStamped with ``stamped:=true``) every
  ``1/rate`` s while a goal is running or held; ``plan`` (nav_msgs/Path, each pose stamped
  with the time the design reaches it; once per run, transient-local); ``status``
  (action_msgs/GoalStatus, transient-local): ``status`` is ``STATUS_UNKNOWN`` (idle),
  ``STATUS_EXECUTING`` (running), ``STATUS_SUCCEEDED`` (arrived) or ``STATUS_ABORTED``;
  ``goal_info.stamp`` is the expected (or actual) arrival time, ``goal_info.goal_id`` one
  UUID per goal.

Run it with ``tbg ros [--ros-args -p NAME:=VALUE ...]`` or ``python -m tbgcontrol.ros``;
the rules are those of :mod:`tbgcontrol.ros._core`, the parameters those of
:mod:`tbgcontrol.ros._params`.
"""

from __future__ import annotations

import math
import signal
import sys
import uuid
from collections.abc import Sequence
from types import FrameType
from typing import Any

import rclpy
from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from ..errors import TBGInputError
from . import _path
from ._core import ABORTED, ARRIVED, IDLE, RUNNING, ControllerCore, Run, TickResult
from ._geometry import planar_pose, quaternion_from_yaw
from ._params import (
    CONTROLLER_PARAMS,
    CONTROLLER_USAGE,
    LIMIT_KEYWORDS,
    ControllerConfig,
    Param,
    controller_config,
    usage,
    wants_help,
)

NODE_NAME = "tbg_controller"
EXIT_BAD_ARGS = 2
#: a refused odometry message is logged at most once per cause this often, s
ODOM_WARN_EVERY = 2.0

STATUS_CODE = {
    IDLE: GoalStatus.STATUS_UNKNOWN,
    RUNNING: GoalStatus.STATUS_EXECUTING,
    ARRIVED: GoalStatus.STATUS_SUCCEEDED,
    ABORTED: GoalStatus.STATUS_ABORTED,
}

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def read_params(node: Node, params: tuple[Param, ...]) -> dict[str, Any]:
    """Declare ``params`` with their defaults and return every parameter's value by name.

    The node must be created with ``automatically_declare_parameters_from_overrides=True``, so
    an override of an unknown name shows up here (and is rejected by the checks) instead of
    being ignored, and an integer given for a float parameter (``-p rate:=50``) is accepted.
    """
    for p in params:
        if not node.has_parameter(p.name):
            node.declare_parameter(p.name, p.default)
    names = node.list_parameters([], 0).names  # every declared name, overrides included
    return {name: node.get_parameter(name).value for name in names}


def refuse_changes(params: list[Parameter[Any]]) -> SetParametersResult:
    """Parameter callback: every parameter is read once, at start-up."""
    names = ", ".join(p.name for p in params)
    return SetParametersResult(
        successful=False, reason=f"{names}: parameters are read at start-up; restart the node"
    )


class TBGControllerNode(Node):
    """The node; see the module docstring. Raises :class:`TBGInputError` for bad parameters."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(
            NODE_NAME, automatically_declare_parameters_from_overrides=True, **node_kwargs
        )
        self.cfg: ControllerConfig = controller_config(read_params(self, CONTROLLER_PARAMS))
        self._epoch_ns = self.get_clock().now().nanoseconds
        self.core = ControllerCore(self.cfg, clock=self._now)
        # the robot loop's one-off costs, now rather than in the first goal's tick (where
        # the robot would stand still for them while the design's clock runs)
        self.core.warm_up()
        self.add_on_set_parameters_callback(refuse_changes)
        self.period = self.cfg.period
        twist_type = TwistStamped if self.cfg.stamped else Twist
        self.cmd_pub = self.create_publisher(twist_type, "cmd_vel", 10)
        self.plan_pub = self.create_publisher(Path, "plan", LATCHED)
        self.status_pub = self.create_publisher(GoalStatus, "status", LATCHED)
        self.create_subscription(Odometry, "odom", self._on_odom, qos_profile_sensor_data)
        self.create_subscription(PoseStamped, "goal_pose", self._on_goal, 10)
        self.timer = self.create_timer(self.period, self._on_timer)
        self.create_timer(1.0, self._publish_status)
        self._goal_uuid = bytes(16)
        self._base_frame = "base_link"
        self._odom_warned: dict[str, float] = {}  # cause of a refused odometry -> last log
        self._publish_status()
        c = self.cfg
        skid = (
            f", skid steer (no-slip point {c.skid_offset:g} m behind the axle centre, turn gain "
            f"{c.skid_turn_gain:g}{', yaw servo' if c.skid_yaw_servo else ''}"
            f"{', learned on-line' if c.skid_learn else ''})"
            if c.skid
            else ""
        )
        self.get_logger().info(
            f"ready: rate {c.rate:g} Hz, beta {c.beta:g}, tf {c.tf:g} s, limits "
            f"{self._limits_text()}{skid}; waiting for odom and goal_pose"
        )

    # -- time ------------------------------------------------------------------------------
    def _now(self) -> float:
        """Node clock, s since the node started (floats keep ns resolution that way)."""
        return (self.get_clock().now().nanoseconds - self._epoch_ns) * 1e-9

    def _sec(self, t: TimeMsg) -> float | None:
        """A message time on the node's time axis; ``None`` for a zero stamp ("none")."""
        if t.sec == 0 and t.nanosec == 0:
            return None
        return (int(t.sec) * 1_000_000_000 + int(t.nanosec) - self._epoch_ns) * 1e-9

    def _time_msg(self, t: float) -> TimeMsg:
        ns = self._epoch_ns + round(t * 1e9)
        return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _limits_text(self) -> str:
        c = self.cfg
        parts = [f"{p} {getattr(c, p):g}" for p, _ in LIMIT_KEYWORDS if getattr(c, p) > 0.0]
        return ", ".join(parts) if parts else "none"

    # -- callbacks -------------------------------------------------------------------------
    def _log(self, logs: list[tuple[str, str]]) -> None:
        log = self.get_logger()
        for level, text in logs:
            # one call site per severity: rclpy refuses a severity change at one call site
            if level == "info":
                log.info(text)
            elif level == "warn":
                log.warning(text)
            else:
                log.error(text)

    def _on_odom(self, msg: Odometry) -> None:
        try:
            self._take_odom(msg)
        except Exception as exc:  # a stranger's message must not end the node
            self._failed("odometry callback", exc)

    def _on_goal(self, msg: PoseStamped) -> None:
        try:
            self._take_goal(msg)
        except Exception as exc:
            self._failed("goal callback", exc)

    def _failed(self, where: str, exc: Exception) -> None:
        n = self.core.counts[where] = self.core.counts.get(where, 0) + 1
        if n <= 10 or n % 100 == 0:
            self.get_logger().error(f"{where} failed ({n} so far): {exc!r}")

    def _take_odom(self, msg: Odometry) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        try:
            pose, renorm = planar_pose(p.x, p.y, q.x, q.y, q.z, q.w)
        except TBGInputError as exc:
            n = self.core.counts["odom_rejected"] = self.core.counts.get("odom_rejected", 0) + 1
            # at most one line per cause every ODOM_WARN_EVERY s (rclpy's own throttle is
            # per call site: a second cause within it went unlogged)
            cause, now = str(exc).split(",")[0], self._now()
            if now - self._odom_warned.get(cause, -math.inf) >= ODOM_WARN_EVERY:
                self._odom_warned[cause] = now
                self.get_logger().warning(f"odometry ignored ({n} so far): {exc}")
            return
        if renorm and self.core.counts.get("odom_renorm", 0) == 0:
            self.core.counts["odom_renorm"] = 1
            self.get_logger().warning(
                f"odometry quaternion is not normalised (|q|^2 = "
                f"{q.x**2 + q.y**2 + q.z**2 + q.w**2:.6g}): its heading is used as it is"
            )
        if msg.child_frame_id:
            self._base_frame = msg.child_frame_id
        tw = msg.twist.twist
        self._log(
            self.core.on_odom(
                self._now(),
                self._sec(msg.header.stamp),
                pose,
                msg.header.frame_id,
                (tw.linear.x, tw.angular.z),
            )
        )

    def _take_goal(self, msg: PoseStamped) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        try:
            pose, renorm = planar_pose(p.x, p.y, q.x, q.y, q.z, q.w)
        except TBGInputError as exc:
            n = self.core.counts["goal_refused"] = self.core.counts.get("goal_refused", 0) + 1
            if n <= 10 or n % 100 == 0:  # a stream of bad goals must not flood the log
                self.get_logger().warning(f"goal refused ({n} so far): {exc}")
            return
        if renorm:
            self.get_logger().warning(
                f"goal quaternion is not normalised (|q|^2 = "
                f"{q.x**2 + q.y**2 + q.z**2 + q.w**2:.6g}): its heading is used as it is"
            )
        self._log(
            self.core.on_goal(self._now(), self._sec(msg.header.stamp), pose, msg.header.frame_id)
        )
        self._on_timer()  # start at once rather than at the next tick

    def _on_timer(self) -> None:
        now = self._now()
        try:
            out = self.core.tick(now)
        except Exception as exc:  # never leave the robot on its last command
            self.core.counts["tick_failed"] = self.core.counts.get("tick_failed", 0) + 1
            self._publish_cmd(now, 0.0, 0.0)
            self.get_logger().error(f"tick failed ({exc!r}): zero velocity published")
            self._schedule(now + self.period)
            return
        self._schedule(out.next_tick)
        self._apply(now, out)

    def _schedule(self, t_next: float) -> None:
        """Make the timer fire next at ``t_next`` (s): its period is the gap, from now."""
        gap_ns = round((t_next - self._now()) * 1e9)
        self.timer.timer_period_ns = max(gap_ns, 100_000)
        self.timer.reset()

    def _apply(self, now: float, out: TickResult) -> None:
        if out.command is not None:
            self._publish_cmd(now, *out.command)
            self.core.sent(self._now())
        self._log(out.logs)
        if out.new_run is not None:
            if out.new_run.goal_seq != getattr(self, "_uuid_seq", 0):
                self._uuid_seq = out.new_run.goal_seq
                self._goal_uuid = uuid.uuid4().bytes
            self._publish_plan(out.new_run)
        if out.status_changed:
            self._publish_status()

    # -- outputs ---------------------------------------------------------------------------
    def _publish_cmd(self, now: float, v: float, w: float) -> None:
        twist = Twist()
        twist.linear.x, twist.angular.z = float(v), float(w)
        if self.cfg.stamped:
            msg = TwistStamped()
            msg.header.stamp = self._time_msg(now)
            msg.header.frame_id = self._base_frame
            msg.twist = twist
            self.cmd_pub.publish(msg)
        else:
            self.cmd_pub.publish(twist)

    def publish_zero(self) -> None:
        """Publish zero velocity once and wait (up to 0.5 s) until subscribers have it."""
        self._publish_cmd(self._now(), 0.0, 0.0)
        self.cmd_pub.wait_for_all_acked(Duration(seconds=0.5))

    def _publish_plan(self, run: Run) -> None:
        n = min(_path.MAX_POSES, max(2, math.ceil(run.tf * self.cfg.rate) + 1))
        path = Path()
        path.header.frame_id = self.core.odom_frame or "odom"
        path.header.stamp = self._time_msg(run.t0)
        times: list[float] = [0.0]
        poses: list[tuple[float, float, float]] = [run.goal]
        if run.tf > 0.0:
            try:
                t, p = _path.designed_path(
                    run.start, run.goal, self.cfg.beta, run.tf, n, offset=self.cfg.skid_offset
                )
            except Exception as exc:  # the plan is information: never let it stop the loop
                self.get_logger().error(f"plan not published: {exc}")
                return
            times = [float(tk) for tk in t]
            poses = [(float(a), float(b), float(c)) for a, b, c in p]
        for tk, (x, y, th) in zip(times, poses, strict=True):
            ps = PoseStamped()
            ps.header.frame_id = path.header.frame_id
            ps.header.stamp = self._time_msg(run.t0 + float(tk))
            ps.pose.position.x, ps.pose.position.y = float(x), float(y)
            qx, qy, qz, qw = quaternion_from_yaw(float(th))
            o = ps.pose.orientation
            o.x, o.y, o.z, o.w = qx, qy, qz, qw
            path.poses.append(ps)
        # the plan ends at the arrival exactly, whatever the rounding of the sampling
        path.poses[-1].header.stamp = self._time_msg(run.arrival)
        self.plan_pub.publish(path)

    def _publish_status(self) -> None:
        msg = GoalStatus()
        msg.status = STATUS_CODE[self.core.state]
        msg.goal_info.goal_id.uuid = list(self._goal_uuid)
        run = self.core.run
        if run is not None and self.core.state != IDLE:
            msg.goal_info.stamp = self._time_msg(run.arrival)
        self.status_pub.publish(msg)


def _bad_param_rule(argv: list[str]) -> str:
    """Why a ``-p``/``--param`` rule after ``--ros-args`` is malformed ("" if none is).

    rcl would say so too, but over two lines and with its source locations.
    """
    inside = False
    for i, a in enumerate(argv):
        if a == "--ros-args":
            inside = True
        elif a == "--":
            inside = False
        elif inside and a in ("-p", "--param"):
            nxt = argv[i + 1] if i + 1 < len(argv) else ""
            if ":=" not in nxt or nxt.startswith(":="):
                return f"{a} must be followed by NAME:=VALUE, got {nxt!r}"
    return ""


def run_node(argv: Sequence[str], make_node: Any, name: str) -> int:
    """Initialise rclpy with ``argv`` (``--ros-args ...``), run ``make_node()`` until a signal.

    Bad arguments or parameters give one line (stderr, or the node's FATAL log line) and
    exit status 2; SIGINT and SIGTERM end the node cleanly: a node with ``publish_zero``
    publishes zero velocity once before it goes.
    """
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import remove_ros_args

    args = [name, *argv]
    bad = _bad_param_rule(list(argv))
    if bad:
        print(f"{name}: bad --ros-args: {bad}", file=sys.stderr)
        return EXIT_BAD_ARGS
    try:
        context = rclpy.context.Context()
        rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rcl's parse errors are long and multi-line
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        first = first.split(", at /")[0]  # drop rcl's source locations
        print(f"{name}: bad --ros-args: {first}", file=sys.stderr)
        return EXIT_BAD_ARGS
    try:
        extra = remove_ros_args(args)[1:]
        if extra:
            print(
                f"{name}: unexpected argument {extra[0]!r} (use --ros-args -p NAME:=VALUE)",
                file=sys.stderr,
            )
            return EXIT_BAD_ARGS
        try:
            node = make_node(context=context)
        except TBGInputError as exc:
            rclpy.logging.get_logger(name).fatal(str(exc))
            return EXIT_BAD_ARGS
        stop = []

        def on_signal(signum: int, frame: FrameType | None) -> None:
            stop.append(signum)

        old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        try:
            while not stop and context.ok():
                executor.spin_once(timeout_sec=0.05)
        finally:
            for s, h in old.items():
                signal.signal(s, h)
            if hasattr(node, "publish_zero") and context.ok():
                node.publish_zero()
            executor.shutdown()
            node.destroy_node()
        return 0
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tbg ros`` and ``python -m tbgcontrol.ros``; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if wants_help(argv):
        print(usage(CONTROLLER_PARAMS, CONTROLLER_USAGE))
        return 0
    return run_node(argv, TBGControllerNode, NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
