"""What the ``tbg_controller`` node decides, without ROS: goals, runs, odometry age, status.

:class:`ControllerCore` is fed plain numbers by :mod:`tbgcontrol.ros.node` (times in s on the
node's clock, poses ``(x, y, theta)`` in the odometry frame) and answers with the command to
publish, the lines to log and what changed. Keeping it free of rclpy makes every rule here
testable in microseconds, and the node a thin shell around it.

Rules:

* a goal's stamp is its arrival time; a zero stamp means ``now + tf``; an arrival too early
  for the limits (or in the past) is stretched to the earliest feasible one by the library
  (:class:`~tbgcontrol.TBGRobotController` with ``limits``), or, with no limit set, to
  ``now + tf``;
* each tick runs the sampled-data law at the tick's real time, for the real time to the next
  tick, on the latest odometry predicted forward to that time along the commands sent
  (the exact arc of each held command), so a late odometry message or a late tick costs
  nothing; the tick that starts a goal reads the clock again after the start (with a
  ``clock``), so the time the start took is not charged to the first command;
* the robot loop's one-off costs (lazy imports, the clock's table for ``beta``) are paid
  before any goal, by :meth:`ControllerCore.warm_up`: paid inside the first goal's tick
  they would hold the run's first command back (0.5 s to 1 s on a loaded machine) while
  the design's clock runs;
* odometry older than ``odom_timeout`` stops the robot (zero velocity at once, status
  aborted) until a new goal; so does a goal that cannot be planned while one runs, and a
  failed solve: an abort is a safety stop, not held to the rate limits;
* a new goal pre-empts the current run from the current pose and from the command being
  sent: the new robot loop is handed that command (:func:`hand_over`) before its first, so
  ``a_max``, ``alpha_max`` and ``wheel_accel_max`` hold across the switch (the new design
  starts from rest; the loop's clamp brings the speed down to it within the limits);
* after the arrival the robot holds zero velocity and the library re-triggers on a push
  (a corrective run, in the same robot loop: its rate limits step from its last command);
* a goal stamped more than :data:`PAST_CLOCK_HINT` s in the past is stretched like any
  other, and the warning says that the sender's clock is likely not the node's;
* a skid steer (a ``skid_*`` parameter set) is driven by
  :class:`~tbgcontrol.SkidSteerController` on its no-slip point, ``skid_offset`` m behind
  the axle centre, with the effective track ``track / skid_turn_gain``: the odometry is
  carried forward on that robot's motion (the point's arc at the turn the robot makes), and
  a run it re-plans (the point strayed from the design early in the run) is announced as a
  new run with the same arrival (unless the limits stretch it).
"""

from __future__ import annotations

import bisect
import inspect
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any, Protocol

from numpy.typing import ArrayLike

from .. import (
    DifferentialDrive,
    Limits,
    LimitWarning,
    SkidSteerController,
    TBGInputError,
    TBGRobotController,
)
from ..geometry import wrap
from ..plant import arc
from ._params import LIMIT_KEYWORDS, ControllerConfig

Pose = tuple[float, float, float]

IDLE = "idle"
RUNNING = "running"
ARRIVED = "arrived"
ABORTED = "aborted"

#: Start pose of the dry run of :meth:`ControllerCore.warm_up`, in the goal's frame (m, m,
#: rad): off the goal, off its axis and turned, so that every stage of a run is exercised.
WARM_UP_START = (-1.0, 0.5, 0.3)
#: Ticks of that dry run (the last few after its tf).
WARM_UP_TICKS = 50
#: Commands that a finished run never needs again are dropped after this many seconds.
LOG_KEEP = 2.0
#: Keywords of :class:`~tbgcontrol.SkidSteerController` the skid parameters set.
SKID_KEYWORDS = ("offset", "turn_gain", "yaw_servo")
#: A goal stamped more than this many seconds in the past is likely on another clock (the
#: warning of its stretch says so): no sender is a minute late by accident.
PAST_CLOCK_HINT = 60.0


class RobotLoop(Protocol):
    """What the core reads of a robot loop: :class:`~tbgcontrol.TBGRobotController` and
    :class:`~tbgcontrol.SkidSteerController` both are one.

    ``t0 + tf`` is the absolute arrival of the current run (s), after any stretch, re-plan
    or re-trigger (the plain loop counts both from its current run's start, the skid steer
    controller from its first :meth:`start`; ``t0`` is ``None`` before it). ``runs`` counts
    the runs started: a change seen after a tick's :meth:`sample_command` means a new run
    began at that tick's time.
    """

    @property
    def t0(self) -> float | None: ...

    @property
    def tf(self) -> float: ...

    @property
    def tf_nominal(self) -> float: ...

    @property
    def runs(self) -> int: ...

    def start(self, t0: float, pose0: ArrayLike, tf: float | None = None) -> None: ...

    def sample_command(self, t: float, pose: ArrayLike, period: float) -> tuple[float, float]: ...

    def finished(self, t: float) -> bool: ...


def library_support() -> dict[str, bool]:
    """Which optional features this tbgcontrol's robot loop has (keyword -> present).

    ``latency`` and ``terminal_distance`` are keywords of
    :class:`~tbgcontrol.TBGRobotController` (:class:`~tbgcontrol.SkidSteerController`
    hands its further keywords to one); ``skid`` whether
    :class:`~tbgcontrol.SkidSteerController` takes every keyword of
    :data:`SKID_KEYWORDS`; the others are fields of :class:`~tbgcontrol.Limits`.
    """
    ctl_kw = inspect.signature(TBGRobotController).parameters
    skid_kw = inspect.signature(SkidSteerController).parameters
    limit_fields = {f.name for f in fields(Limits)}
    out = {k: k in ctl_kw for k in ("latency", "terminal_distance")}
    out["skid"] = all(k in skid_kw for k in SKID_KEYWORDS)
    out.update({k: k in limit_fields for _, k in LIMIT_KEYWORDS})
    return out


def check_supported(cfg: ControllerConfig) -> None:
    """Reject parameters this tbgcontrol cannot honour (rather than ignoring them).

    Raises
    ------
    TBGInputError
        Naming the parameter.
    """
    have = library_support()
    if cfg.latency > 0.0 and not have["latency"]:
        raise TBGInputError(
            "parameter latency: this tbgcontrol's TBGRobotController has no latency "
            "compensation; leave latency at 0 or upgrade tbgcontrol"
        )
    if cfg.skid and not have["skid"]:
        raise TBGInputError(
            f"parameter {cfg.skid_params[0]}: this tbgcontrol's SkidSteerController does not "
            f"take {', '.join(SKID_KEYWORDS)}; leave the skid parameters at their defaults "
            "or upgrade tbgcontrol"
        )
    for param, keyword in LIMIT_KEYWORDS:
        if getattr(cfg, param) > 0.0 and not have[keyword]:
            raise TBGInputError(
                f"parameter {param}: this tbgcontrol's Limits has no {keyword}; leave it at 0 "
                "or upgrade tbgcontrol"
            )


@dataclass(frozen=True)
class Run:
    """One run of the law: where from, where to, when.

    Attributes
    ----------
    goal_seq : int
        Number of the goal it serves (1, 2, ...); a re-triggered run keeps its goal's.
    start, goal : Pose
        Odometry-frame poses (m, m, rad).
    t0 : float
        Start time, s on the node clock.
    arrival : float
        Designed arrival time, s (``t0 + tf``).
    requested : float or None
        Arrival the goal asked for (``None`` for a re-trigger).
    stretched : bool
        Whether ``arrival`` is later than ``requested``.
    retriggered : bool
        Whether a push started it.
    """

    goal_seq: int
    start: Pose
    goal: Pose
    t0: float
    arrival: float
    requested: float | None
    stretched: bool
    retriggered: bool = False

    @property
    def tf(self) -> float:
        """Duration, s."""
        return self.arrival - self.t0


@dataclass
class TickResult:
    """What one tick decided.

    Attributes
    ----------
    command : (float, float) or None
        ``(v [m/s], omega [rad/s])`` to publish now; ``None``: publish nothing (idle).
    logs : list of (str, str)
        ``(level, text)`` with level ``info``, ``warn`` or ``error``.
    new_run : Run or None
        A run that started at this tick (publish its plan).
    status_changed : bool
        Whether :attr:`ControllerCore.state` or the arrival changed.
    next_tick : float
        When to tick next, s (see :meth:`ControllerCore.next_tick`).
    """

    command: tuple[float, float] | None
    logs: list[tuple[str, str]] = field(default_factory=list)
    new_run: Run | None = None
    status_changed: bool = False
    next_tick: float = math.nan


@dataclass
class _Goal:
    stamp: float | None
    pose: Pose
    frame: str
    received: float


class ControllerCore:
    """The node's logic; see the module docstring.

    Parameters
    ----------
    cfg : ControllerConfig
        Checked parameters.
    make_controller : callable, optional
        ``goal -> RobotLoop`` (tests replace it); by default :meth:`default_controller`.
    clock : callable, optional
        ``() -> float``: the node's clock (s, the time axis of :meth:`tick`). When given,
        a tick that starts a goal reads it again after the start and computes the first
        command for that time.
    """

    def __init__(
        self,
        cfg: ControllerConfig,
        make_controller: Callable[[Pose], RobotLoop] | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        check_supported(cfg)
        self.cfg = cfg
        self._make = make_controller or self.default_controller
        self._clock = clock
        self.state = IDLE
        self.run: Run | None = None
        self.ctl: RobotLoop | None = None
        self.odom_frame: str | None = None
        self.goal_seq = 0
        self._runs_seen = (0, 0, 0)  # _run_key of the controller after the last tick
        self._stops_seen = 0  # the controller's corrections_stopped already logged
        self._sides_seen = 0  # the controller's side-steps already logged
        self._side_leg = False  # the last new run was a side-step's first
        self._odom: tuple[float, Pose, float, float] | None = None  # (t, pose, v, omega)
        self._cmd_t: list[float] = []  # when each command took effect (sent + latency), s
        self._cmd_vw: list[tuple[float, float]] = []
        self._pending: _Goal | None = None
        self._last_goal: _Goal | None = None
        self._last_tick: float | None = None
        self.counts: dict[str, int] = {}

    # -- construction ----------------------------------------------------------------------
    def default_controller(self, goal: Pose) -> RobotLoop:
        """The robot loop for ``goal`` from the parameters: a
        :class:`~tbgcontrol.SkidSteerController` for a skid steer (a ``skid_*`` parameter
        set), else a :class:`~tbgcontrol.TBGRobotController`."""
        c = self.cfg
        lim = c.limits()
        robot = DifferentialDrive(c.wheel_radius, c.track) if c.wheel_radius > 0.0 else None
        # the noise the user declared, and only that: the robot loop's terminal phase is
        # always on, and declared noise makes it filter and track its reference from the
        # first tick
        noise = (c.noise_xy, c.noise_theta) if c.noise_xy > 0.0 or c.noise_theta > 0.0 else None
        # what both loops are told (the latency only when declared)
        common: dict[str, Any] = {
            "goal": goal,
            "robot": robot,
            "limits": Limits(**lim) if lim else None,
            "noise": noise,
            "retrigger": (c.goal_tolerance_xy, c.goal_tolerance_theta),
            "max_corrections": c.max_corrections,
        }
        if c.latency > 0.0:
            common["latency"] = c.latency
        if c.skid:
            assert robot is not None  # controller_config: skid parameters need both
            offset, gain = self.skid_model
            if c.skid_learn and isinstance(self.ctl, SkidSteerController):
                offset, gain = self.ctl.next_model  # with a gain learned too late for its run
            return SkidSteerController(
                c.tf,
                c.beta,
                offset=offset,
                turn_gain=gain,
                yaw_servo=c.skid_yaw_servo,
                learn=c.skid_learn,
                **common,
            )
        # without the governor: the node announces the stamp's arrival (status, plan) and
        # keeps to it; a governed run would arrive after what it announced
        return TBGRobotController(c.tf, c.beta, governor=None, **common)

    def warm_up(self) -> None:
        """Pay the robot loop's one-off costs now, before any goal; nothing is kept.

        The first controller of a process costs far more than the next ones (its start
        integrates the design's path, which imports scipy.integrate on first use; the TBG
        clock's table is built once per ``beta``): about 0.5 s here, 1 s on a loaded
        machine, against a few ms afterwards. Paid inside the tick of the first goal, that
        time would pass with the robot standing while the design's clock runs. This builds
        a controller with the node's parameters and drives it on the ideal robot of the
        parameters (:meth:`move`: a unicycle, or a skid steer's no-slip point) from
        :data:`WARM_UP_START` through every stage of a run (law, terminal phase, final
        arc, alignment) in :data:`WARM_UP_TICKS` ticks.

        Raises
        ------
        TBGInputError
            If the parameters give no controller (the node refuses to start).
        """
        goal = (0.0, 0.0, 0.0)
        ctl = self._make(goal)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a stretch, a singular pose: not a real run
            ctl.start(0.0, WARM_UP_START)
            h = max(self.cfg.period, float(ctl.tf) / (WARM_UP_TICKS - 5))
            pose: Pose = WARM_UP_START
            t = 0.0
            for _ in range(WARM_UP_TICKS):
                v, w = ctl.sample_command(t, pose, h)
                pose = self.move(pose, v, self.turn_of(w), h)
                t += h

    def turn_of(self, w: float) -> float:
        """The turn rate (rad/s) the robot makes under a command's ``omega`` (rad/s).

        A skid steer's wheels turn it by only ``skid_turn_gain`` of the geometric turn a
        command asks for, unless its driver servoes the yaw rate (``skid_yaw_servo``).
        """
        c = self.cfg
        return w if c.skid_yaw_servo else w * self.skid_model[1]

    @property
    def skid_model(self) -> tuple[float, float]:
        """``(offset [m], turn_gain)`` of the skid steer now: the parameters', or with
        ``skid_learn`` what the running controller has learned (kept for the next goal)."""
        ctl = self.ctl
        if self.cfg.skid_learn and isinstance(ctl, SkidSteerController):
            return ctl.offset, ctl.turn_gain
        return self.cfg.skid_offset, self.cfg.skid_turn_gain

    def move(self, pose: Pose, v: float, w: float, dt: float) -> Pose:
        """The axle-centre ``pose`` moved ``dt`` s at speed ``v`` (m/s) and real turn rate
        ``w`` (rad/s).

        The point of the centre line that does not slip sideways (``skid_offset`` m behind
        the axle centre; the axle centre itself when that is 0) moves along the exact arc;
        the axle centre, rigidly ahead of it, slides sideways at ``skid_offset * w``.
        """
        d = self.skid_model[0]
        if d == 0.0:
            return arc(*pose, v, w, dt)
        x, y, th = pose
        px, py, pth = arc(x - d * math.cos(th), y - d * math.sin(th), th, v, w, dt)
        return px + d * math.cos(pth), py + d * math.sin(pth), pth

    def _count(self, key: str) -> int:
        self.counts[key] = self.counts.get(key, 0) + 1
        return self.counts[key]

    # -- inputs ----------------------------------------------------------------------------
    def on_odom(
        self, now: float, stamp: float | None, pose: Pose, frame: str, twist: tuple[float, float]
    ) -> list[tuple[str, str]]:
        """Take one odometry message (pose already checked finite); returns lines to log.

        ``stamp`` is the header time (s; ``None`` for a zero stamp). A zero stamp or one in
        the future is replaced by ``now`` (the receipt time); a message older than the latest
        is dropped.
        """
        logs: list[tuple[str, str]] = []
        frame = frame.lstrip("/") or "odom"
        if self.odom_frame is None:
            self.odom_frame = frame
            logs.append(("info", f"odometry received: {_fmt(pose)} in frame {frame!r}"))
        elif frame != self.odom_frame:
            if self._count("odom_frame") == 1:
                logs.append(
                    (
                        "warn",
                        f"odometry in frame {frame!r} ignored: this node follows "
                        f"{self.odom_frame!r} (the frame of the first odometry it received)",
                    )
                )
            return logs
        if stamp is None:
            t = now
            if self._count("odom_unstamped") == 1:
                logs.append(("warn", "odometry has a zero stamp: using the time of receipt"))
        elif stamp > now + self.cfg.period:
            t = now
            if self._count("odom_future") == 1:
                logs.append(
                    (
                        "warn",
                        f"odometry stamped {stamp - now:.3f} s in the future (clocks out "
                        "of step?): using the time of receipt",
                    )
                )
        else:
            t = stamp
        if self._odom is not None and t < self._odom[0]:
            self._count("odom_out_of_order")
            return logs
        v, w = twist
        if not (math.isfinite(v) and math.isfinite(w)):
            v = w = 0.0
        self._odom = (t, pose, v, w)
        self._prune(t)
        return logs

    def on_goal(
        self, now: float, stamp: float | None, pose: Pose, frame: str
    ) -> list[tuple[str, str]]:
        """Take one goal (pose already checked finite); it starts at the next :meth:`tick`.

        ``stamp`` is the arrival time (s), ``None`` (a zero stamp) for ``now + tf``. A goal
        in a frame other than the odometry's is refused: this node does not transform poses
        (no tf2).
        """
        frame = frame.lstrip("/")
        if frame and self.odom_frame is not None and frame != self.odom_frame:
            return [
                (
                    "warn",
                    f"goal in frame {frame!r} refused: goals must be in the odometry "
                    f"frame {self.odom_frame!r} (or have an empty frame_id); this node does "
                    "not transform poses",
                )
            ]
        last = self._last_goal
        if (
            last is not None
            and self.state in (RUNNING, ARRIVED)
            and last.stamp == stamp
            and all(abs(a - b) <= 1e-9 for a, b in zip(last.pose, pose, strict=True))
        ):
            # the same goal again (a planner or a tool re-publishing it): restarting the run
            # would restart the bell-shaped profile from rest, each time
            if self._count("goal_repeated") == 1:
                return [("info", f"goal {_fmt(pose)} repeated: ignored (same pose and stamp)")]
            return []
        self._pending = self._last_goal = _Goal(stamp, pose, frame, now)
        return []

    # -- the tick --------------------------------------------------------------------------
    def odom_age(self, now: float) -> float:
        """Seconds since the latest odometry (inf before any)."""
        return math.inf if self._odom is None else now - self._odom[0]

    def pose_at(self, now: float) -> Pose:
        """The latest odometry pose carried forward to ``now`` along the commands in effect.

        Between the odometry's stamp and ``now`` the robot executed the commands this node
        sent (each from its send time plus ``latency``); before the first of them, the
        odometry's own twist. Each held command moves the robot along its exact arc (a
        skid steer: its no-slip point's, at the turn the command makes, :meth:`move`).
        """
        assert self._odom is not None
        t, pose, v, w = self._odom  # the odometry's twist: the turn the robot made
        if now <= t:
            return pose
        i = bisect.bisect_right(self._cmd_t, t) - 1
        if i >= 0:
            v, w = self._cmd_vw[i]
            w = self.turn_of(w)
        cur = t
        for j in range(i + 1, len(self._cmd_t)):
            tj = self._cmd_t[j]
            if tj >= now:
                break
            pose = self.move(pose, v, w, tj - cur)
            cur = tj
            v, w = self._cmd_vw[j]
            w = self.turn_of(w)
        return self.move(pose, v, w, now - cur)

    @property
    def last_command(self) -> tuple[float, float]:
        """The last command sent ``(v [m/s], omega [rad/s])``; zero before any (a robot at
        rest: the node is idle until its first goal)."""
        return self._cmd_vw[-1] if self._cmd_vw else (0.0, 0.0)

    def _prune(self, t: float) -> None:
        """Forget commands that took effect before the last one in effect at ``t - LOG_KEEP``."""
        k = bisect.bisect_right(self._cmd_t, t - LOG_KEEP) - 1
        if k > 0:
            del self._cmd_t[:k]
            del self._cmd_vw[:k]

    def _record(self, now: float, cmd: tuple[float, float]) -> None:
        ta = now + self.cfg.latency
        if self._cmd_t and ta < self._cmd_t[-1]:
            ta = self._cmd_t[-1]
        self._cmd_t.append(ta)
        self._cmd_vw.append(cmd)

    def sent(self, t: float) -> None:
        """The last command left at ``t`` (s), after its computation: it acts from then on.

        The prediction of :meth:`pose_at` follows the commands from when they acted; the
        time between the tick and the publication (the law's solve, a busy machine) would
        otherwise make the robot seem ahead of where it is.
        """
        if self._cmd_t:
            ta = t + self.cfg.latency
            if ta > self._cmd_t[-1]:
                self._cmd_t[-1] = ta

    def next_tick(self, now: float) -> float:
        """When the tick after one at ``now`` (s) should come.

        While a run is on, ticks lie on a grid anchored at the arrival, ``arrival - k
        period``, so the last sample is a whole period long and a tick falls on the arrival
        itself (the zero command goes out on time); the first gap after a new goal is
        between 0.25 and 1.25 periods. Otherwise every ``period``, keeping the phase.
        """
        p = self.cfg.period
        run = self.run
        if self.state == RUNNING and run is not None and run.arrival > now:
            n = math.floor((run.arrival - now - 0.25 * p) / p)
            t_next = run.arrival - max(n, 0) * p
        else:
            t_next = p + (self._last_tick if self._last_tick is not None else now)
            if t_next < now + 0.25 * p:
                t_next = now + p
        self._last_tick = t_next
        return t_next

    def tick(self, now: float) -> TickResult:
        """One control tick at ``now`` (s, the real time of the tick, late or not).

        Returns
        -------
        TickResult
            With :attr:`TickResult.next_tick`, when the caller should tick next; the
            command is the one to hold until then.
        """
        out = TickResult(None)
        age = self.odom_age(now)
        fresh = age <= self.cfg.odom_timeout
        if self._pending is not None:
            if fresh:
                self._start_goal(now, self._pending, out)
                self._pending = None
                if out.new_run is not None and self._clock is not None:
                    # the start itself took time (a plan under limits, a busy machine):
                    # the first command is for now, not for when the tick began
                    now = max(now, self._clock())
            elif self._odom is not None:
                g, self._pending = self._pending, None
                out.logs.append(
                    (
                        "error",
                        f"goal {_fmt(g.pose)} refused: the odometry is {age:.3f} s old "
                        f"(odom_timeout {self.cfg.odom_timeout:g} s){_clock_hint(age)}",
                    )
                )
            elif self._count("goal_waits") == 1:
                out.logs.append(("warn", "goal received before any odometry: waiting for odom"))
        if self.state in (RUNNING, ARRIVED) and not fresh:
            self._set(ABORTED, out)
            out.logs.append(
                (
                    "error",
                    f"odometry is {age:.3f} s old (odom_timeout "
                    f"{self.cfg.odom_timeout:g} s): zero velocity, status aborted until a new "
                    f"goal{_clock_hint(age)}",
                )
            )
        out.next_tick = self.next_tick(now)
        if self.state == IDLE:
            return out
        if self.state == ABORTED:
            return self._emit(now, (0.0, 0.0), out)
        assert self.ctl is not None and self.run is not None
        pose = self.pose_at(now)
        h = out.next_tick - now
        try:
            v, w = self.ctl.sample_command(now, pose, h)
        except Exception as exc:  # a failed solve must stop the robot, not the node
            self._set(ABORTED, out)
            out.logs.append(("error", f"the control law failed ({exc}): zero velocity, aborted"))
            return self._emit(now, (0.0, 0.0), out)
        if not (math.isfinite(v) and math.isfinite(w)):
            n = self._count("nonfinite_command")
            out.logs.append(("error", f"non-finite command ({v}, {w}) replaced by zero ({n})"))
            v = w = 0.0
            hand_over(self.ctl, v, w)  # its next command steps from what was sent
        key = _run_key(self.ctl)
        if key != self._runs_seen:
            # a new run began at this tick (the library starts it at the time it is given):
            # a push after the arrival, or a skid steer's re-plan during the run (off its
            # design, or on a model it learned)
            replanned = key[1:] != self._runs_seen[1:]
            self._runs_seen = key
            arrival = _arrival(self.ctl, now)
            prev = self.run
            requested = prev.requested if replanned else None
            self.run = Run(
                self.goal_seq,
                pose,
                prev.goal,
                now,
                arrival,
                requested,
                requested is not None and arrival > requested + 1e-9,
                retriggered=True,
            )
            out.new_run = self.run
            self._set(RUNNING, out, force=True)
            # onto the new run's grid (a corrective run's tf is whole periods from now), but
            # not before the hold this command was computed for: its rate limits allow a
            # step of (limit x h) from the last command, which a shorter hold would break
            # (a re-plan whose arrival the limits moved)
            out.next_tick = max(self.next_tick(now), now + h)
            self._last_tick = out.next_tick
            if replanned:
                later = arrival - prev.arrival
                who = (
                    "the skid steer's no-slip point"
                    if isinstance(self.ctl, SkidSteerController)
                    else "the robot"
                )
                out.logs.append(
                    (
                        "info",
                        f"re-planned from {_fmt(pose)} ({who} left the design): new run, "
                        f"arrival in {self.run.tf:.3f} s"
                        + (f", {later:.3f} s later than planned" if later > 1e-9 else ""),
                    )
                )
            else:
                sides = getattr(self.ctl, "stats", {}).get("sidesteps", 0)
                gx, gy, gth = prev.goal
                aside = abs(-math.sin(gth) * (pose[0] - gx) + math.cos(gth) * (pose[1] - gy))
                first, self._side_leg = self._side_leg, sides > self._sides_seen
                if self._side_leg:
                    self._sides_seen = sides
                    text = (
                        f"side-step from {_fmt(pose)}, {aside * 1e3:.1f} mm aside the goal's "
                        "axis (within the goal tolerance, out of the final alignment's reach): "
                        f"a run to a point of the axis, arrival in {self.run.tf:.3f} s"
                    )
                elif first:
                    text = (
                        f"side-step, second run: along the goal's axis onto the goal, arrival "
                        f"in {self.run.tf:.3f} s"
                    )
                else:
                    text = (
                        f"pushed to {_fmt(pose)}, beyond the goal tolerance: new run, arrival "
                        f"in {self.run.tf:.3f} s"
                    )
                out.logs.append(("info", text))
        elif self.state == RUNNING and self.ctl.finished(now):
            self._set(ARRIVED, out)
            gx, gy, gth = self.run.goal
            out.logs.append(
                (
                    "info",
                    f"arrived {_signed(now - self.run.arrival, 4)} s from the arrival time; "
                    f"position error {math.hypot(pose[0] - gx, pose[1] - gy):.4f} m, heading "
                    f"error {abs(wrap(pose[2] - gth)):.4f} rad",
                )
            )
        if self.state == ARRIVED:
            # (a controller a test or a user wrote may have no such counter)
            stops = getattr(self.ctl, "stats", {}).get("corrections_stopped", 0)
            if stops > self._stops_seen:
                self._stops_seen = stops
                gx, gy, gth = self.run.goal
                out.logs.append(
                    (
                        "warn",
                        f"corrective runs stopped after {getattr(self.ctl, 'corrections', '?')} "
                        "in a row that ended beyond the goal tolerance (max_corrections "
                        f"{self.cfg.max_corrections}): holding at {_fmt(pose)}, "
                        f"{math.hypot(pose[0] - gx, pose[1] - gy):.4f} m and "
                        f"{abs(wrap(pose[2] - gth)):.4f} rad from the goal, until pushed "
                        "farther or a new goal",
                    )
                )
        return self._emit(now, (v, w), out)

    def _emit(self, now: float, cmd: tuple[float, float], out: TickResult) -> TickResult:
        self._record(now, cmd)
        out.command = cmd
        return out

    def _set(self, state: str, out: TickResult, force: bool = False) -> None:
        if state != self.state or force:
            self.state = state
            out.status_changed = True

    def _start_goal(self, now: float, g: _Goal, out: TickResult) -> None:
        """Start a run to ``g`` from the current pose, pre-empting any run."""
        assert self.odom_frame is not None
        if g.frame and g.frame != self.odom_frame:
            out.logs.append(
                (
                    "warn",
                    f"goal in frame {g.frame!r} refused: goals must be in the odometry "
                    f"frame {self.odom_frame!r} (or have an empty frame_id)",
                )
            )
            return
        pose = self.pose_at(now)
        c = self.cfg
        gx, gy, gth = g.pose
        try:
            ctl = self._make(g.pose)
        except TBGInputError as exc:
            out.logs.append(("error", f"goal {_fmt(g.pose)} refused: {exc}"))
            return
        pre = " (pre-empts the running goal)" if self.state == RUNNING else ""
        self.goal_seq += 1
        near = (
            math.hypot(pose[0] - gx, pose[1] - gy) <= c.goal_tolerance_xy
            and abs(wrap(pose[2] - gth)) <= c.goal_tolerance_theta
        )
        if near:
            # Already there: a run that ended at `now` from the goal itself, so the
            # controller holds zero and watches for a push like after any arrival (from
            # the command being sent: a robot still moving is brought to rest within the
            # rate limits, and back if that takes it beyond the tolerance).
            ctl.start(now - ctl.tf_nominal, g.pose)
            if isinstance(ctl, TBGRobotController):
                ctl.sidestep = None  # holding still: no side-step either
            hand_over(ctl, *self.last_command)
            self._adopt(ctl)
            self.run = Run(self.goal_seq, pose, g.pose, now, now, g.stamp, False)
            out.new_run = self.run
            self._set(ARRIVED, out, force=True)
            out.logs.append(
                (
                    "info",
                    f"goal {_fmt(g.pose)}{pre} is within the goal tolerance of the "
                    "current pose: holding still",
                )
            )
            return
        want = c.tf if g.stamp is None else g.stamp - now
        reason = "the earliest arrival the limits allow"
        if want < 2.0 * c.period:  # the sampled-data law needs two samples
            if c.has_limits:
                want = 2.0 * c.period
            else:
                want = c.tf
                reason = "no limit is set, so the run takes the nominal tf"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", LimitWarning)
            try:
                ctl.start(now, pose, tf=want)
            except TBGInputError as exc:
                self.goal_seq -= 1
                out.logs.append(("error", f"goal {_fmt(g.pose)} refused: {exc}"))
                if self.state == RUNNING:
                    self._set(ABORTED, out)
                    out.logs.append(("error", "the running goal is aborted: zero velocity"))
                return
        for wmsg in caught:  # the stretch is reported below, from ctl.tf; others go on
            if not issubclass(wmsg.category, LimitWarning):
                warnings.warn_explicit(wmsg.message, wmsg.category, wmsg.filename, wmsg.lineno)
        # a pre-emption is not a stop: the new loop's rate limits step from the command the
        # robot is executing (zero from rest, or after an abort)
        hand_over(ctl, *self.last_command)
        self._adopt(ctl)
        t0 = float(ctl.t0 if ctl.t0 is not None else now)
        arrival = _arrival(ctl, now)
        requested = now + c.tf if g.stamp is None else g.stamp
        stretched = arrival > requested + 1e-9
        self.run = Run(self.goal_seq, pose, g.pose, t0, arrival, requested, stretched)
        out.new_run = self.run
        self._set(RUNNING, out, force=True)
        if stretched:
            when = "in the past" if requested <= now else "too early for the limits"
            hint = ""
            if now - requested > PAST_CLOCK_HINT:
                hint = (
                    " (more than a minute in the past: are the sender's and the node's clocks "
                    "the same? use_sim_time set on one of them only?)"
                )
            out.logs.append(
                (
                    "warn",
                    f"goal {_fmt(g.pose)}: the arrival asked for is {when} "
                    f"({_signed(requested - now)} s from now); stretched to "
                    f"{arrival - now:.3f} s from now, {arrival - requested:.3f} s late: "
                    f"{reason}{hint}",
                )
            )
        out.logs.append(
            (
                "info",
                f"goal {_fmt(g.pose)}{pre}: from {_fmt(pose)}, arrival in {arrival - now:.3f} s",
            )
        )

    def _adopt(self, ctl: RobotLoop) -> None:
        self.ctl = ctl
        self._runs_seen = _run_key(ctl)
        self._stops_seen = 0
        self._sides_seen = 0
        self._side_leg = False


def hand_over(ctl: RobotLoop, v: float, w: float) -> None:
    """Tell ``ctl``, before its first command, that the robot is executing ``(v [m/s],
    omega [rad/s])`` (the last command sent), so its rate limits step from it.

    A loop with ``hand_over`` (:meth:`~tbgcontrol.TBGRobotController.hand_over`,
    :meth:`~tbgcontrol.SkidSteerController.hand_over`) is told; one without (a test's
    stand-in, an older tbgcontrol) starts from rest.
    """
    if not (math.isfinite(v) and math.isfinite(w)):
        v = w = 0.0
    own = getattr(ctl, "hand_over", None)
    if callable(own):
        own(v, w)


def _arrival(ctl: RobotLoop, now: float) -> float:
    """Absolute arrival time (s) of ``ctl``'s current run: ``t0 + tf``, both counted from
    its first start (``now`` if it has none)."""
    return float(ctl.t0 if ctl.t0 is not None else now) + float(ctl.tf)


def _run_key(ctl: RobotLoop) -> tuple[int, int, int]:
    """``(runs, replans, model_updates)`` of ``ctl``: any change means a new run.

    ``replans`` (runs re-planned off the design mid-run: a skid steer controller's, and a
    plain loop's that counts them) and ``model_updates`` (runs re-planned on a model
    learned on-line, a skid steer controller's) are 0 for a loop without them; with both a
    re-plan is told from a push, and a controller that replaces its inner loop (whose
    ``runs`` then starts again) is still seen to start a run.
    """
    out = [int(ctl.runs)]
    for name in ("replans", "model_updates"):
        n = getattr(ctl, name, 0)
        out.append(n if isinstance(n, int) and not isinstance(n, bool) else 0)
    return out[0], out[1], out[2]


def _clock_hint(age: float) -> str:
    """A hint when an age is too large to be a delay: two clocks that disagree."""
    if math.isfinite(age) and age > 3600.0:
        return " (its stamps are on another clock: use_sim_time set on one node only?)"
    return ""


def _signed(x: float, digits: int = 3) -> str:
    """``x`` with its sign and ``digits`` decimals; one that rounds to zero without a
    sign (``0.000``, not ``-0.000``)."""
    s = f"{x:+.{digits}f}"
    return s[1:] if float(s) == 0.0 else s


def _fmt(p: Pose) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f})"
