"""The TBG robot loop for a skid-steer robot: its no-slip point, and the turn it can make.

A skid steer (four or six wheels, no steering, turned by driving the sides at different
speeds) is not a unicycle at its axle centre, and its turn is not the geometric one:

* it turns about a **no-slip point** on its centre line, ``offset`` m behind the axle
  centre (where the lateral friction of its front and rear wheels balances): the axle
  centre slides sideways at ``offset * omega``. That point *is* a unicycle: its velocity
  lies along the heading. :class:`SkidSteerController` gives the law the pose of that
  point and the goal moved the same way (the longitudinal speed ``v`` and the turn rate
  are the same for every point of the centre line, so the commands need no change), and
  the axle centre arrives where the point does, with the goal heading;
* its wheels scrub sideways, so a wheel-speed difference turns it by only a fraction
  ``turn_gain`` of the geometric turn ``r (w_R - w_L) / track``: an **effective track**
  ``track / turn_gain``. The inner :class:`~tbgcontrol.robot.TBGRobotController` is given
  that track, so its plan stretches ``tf`` until the *real* turn the run needs fits inside
  the wheel limits (with the geometric track the plan asked for 2-5 times more turn than
  the robot makes, and the heading fell 40-60 deg behind), its wheel-speed clamp holds the
  real wheel speeds, and its on-line gain ``kw`` learns only what is left.

Both are properties of the robot on its floor: :func:`fit_skid_steer` fits them to a
recorded drive (poses and measured wheel speeds; the physics bench's
:func:`~tbgcontrol.physics.calibrate.calibrate_skid` drives a short pattern for it), and
they are kept across runs.

The robot's commands: ``(v, omega)`` with ``omega`` the geometric turn rate
``r (w_R - w_L) / track`` of the wheel speeds to send. A robot whose driver servoes its
yaw rate on a gyro (``yaw_servo=True``; real skid steers' drivers do) turns at the
commanded ``omega``, and the command is the real turn the law wants; without, the command
is that turn over ``turn_gain``.

**Re-planning.** When the no-slip point's distance to its goal leaves the design's
``r0 xi(t)`` by more than ``replan`` m and ``REPLAN_FRACTION`` of it, in the first
``REPLAN_BEFORE`` of a run and with ``replan_min_time`` s left, a new run starts from
where the point is, arriving when the old one would have (later only if the limits
stretch it): :attr:`tf` is then the arrival time since the first :meth:`start`.
"""

from __future__ import annotations

import math
from typing import Any

from numpy.typing import ArrayLike

from .._validate import finite_float, positive_float
from ..errors import TBGInputError
from ..geometry import wrap
from ..plant import DifferentialDrive
from .limits import Limits
from .loop import TBGRobotController

__all__ = ["FEEDBACK_TIME", "SLIP_LAG", "SkidSteerController", "fit_skid_steer"]

#: the inner loop's default ``feedback_time``, s: a skid steer answers a turn command in
#: 0.2-0.5 s (wheel scrub), and the default 0.1 s made the Husky's last metres overshoot
#: and swerve on the physics bench (36 mm off from (-2, 1, 0) against 4 mm at 0.4 s)
FEEDBACK_TIME = 0.4
#: the inner loop's default ``sanity`` (no command beyond this many times the designed
#: run's peak speeds; two-wheel robots: 3): a skid steer's no-slip point wanders in a spin
#: on the spot, and from 0.3 m behind the goal facing away (the point 5 cm from its goal, the
#: design's peak 1.7 cm/s) the feedback capped at 3x could not bring it back: the calibrated
#: Husky swung 28 cm aside and ended 39 mm off at the planned arrival; at 10x 8 mm (the
#: bench's 32 Husky runs on time: learned 26, calibrated 26; at 3x 25 and 25)
SANITY = 10.0
#: the inner loop's default ``slip_lag``, s: the calibration has taken out the skid steer's
#: turn gain, and what is left (a turn that varies with speed and floor) must be learned at
#: once; with the two-wheel robots' 0.1 s allowance 22 of the bench's 32 runs were on
#: target at their planned arrival, 27 with none
SLIP_LAG = 0.0
#: a re-plan needs the distance to differ from the design's by this fraction of it too:
#: a new run starts from rest, so re-planning a robot that merely lags along its path
#: (5 cm at 0.3 m/s is 0.17 s) brakes it for nothing
REPLAN_FRACTION = 0.25
#: re-plans only in this first fraction of a run: later the design turns hard onto the
#: goal and a robot a little behind it catches up, while a new run (from rest) would not
#: (re-planned late, the Husky ended 2-8 cm off where the tracking alone ended 1-4 cm off)
REPLAN_BEFORE = 0.5
#: learning the model on-line (``offset`` or ``turn_gain`` None): a fit needs the robot to
#: have turned this much (rad) in the record, over at least ``LEARN_MIN_SAMPLES`` turning
#: intervals; a second fit (a better one, from more turn) needs ``LEARN_REFIT`` times more
#: (the bench's 32 Husky runs learned on-line: 21 on target at the planned arrival at 2x,
#: 17 at 4x, before the inner loop's tighter tracking (25 at 2x after it); at 4x the second
#: fit from (-2, 1, 0) came 2.5 s before the arrival)
LEARN_TURN = 0.3
LEARN_MIN_SAMPLES = 10
LEARN_REFIT = 2.0
#: the model is changed (a new run from where the robot is) only when the fit moves the
#: turn gain by this fraction or the offset by ``LEARN_OFFSET_STEP`` m
LEARN_GAIN_STEP = 0.15
LEARN_OFFSET_STEP = 0.01
#: the learned turn gain is this quantile of the record's per-interval ratios of real to
#: geometric turn (the plan needs what the robot turns at least; the median made the
#: Husky from (-2, 1, 0) end 86 mm off against 31 mm)
LEARN_QUANTILE = 0.1
#: the record the fit reads: this many seconds back
LEARN_WINDOW = 60.0


class SkidSteerController:
    """:class:`~tbgcontrol.robot.TBGRobotController` on a skid steer's no-slip point.

    Parameters
    ----------
    tf, beta : float
        As for :class:`~tbgcontrol.robot.TBGRobotController` (``tf`` s).
    goal : array_like, shape (3,)
        Goal pose of the axle centre (m, m, rad), world frame.
    robot : DifferentialDrive
        The geometric wheel radius and track (m): what the commands are expressed in.
    limits : Limits, optional
        The robot's limits (wheel limits are held on the real wheel speeds).
    offset : float, optional
        Distance of the no-slip point behind the axle centre, m (negative: ahead). None:
        learned on-line (from 0).
    turn_gain : float, optional
        Real turn over geometric turn, in (0, 1]: the plan and the wheel clamp use the
        effective track ``robot.track / turn_gain``. None: learned on-line (from 1).
    yaw_servo : bool
        Whether the robot's driver servoes its yaw rate to the commanded geometric turn
        rate (a gyro loop): then the command's ``omega`` is the real turn rate; without,
        it is ``omega / turn_gain``.
    learn : bool, optional
        Learn the model on-line: None (default) what is left out, True both (from the
        values given: a model learned before), False neither (0 and 1 for left-out ones).
    replan : float or None
        Re-planning distance, m (> 0; default 0.05): when the no-slip point's distance to
        its goal differs from the current run's design ``r0 xi(t)`` by more than this and
        by more than ``REPLAN_FRACTION`` (0.25) of ``r0 xi(t)``, in the first
        ``REPLAN_BEFORE`` (half) of that run, a new run starts from where the point is,
        arriving when the current one would have (later only if the limits stretch it).
        None: no re-planning. The inner loop's own mid-run ``replan`` is off either way.
    replan_min_time : float
        Least time left before the arrival, s (> 0; default 3.0), for a re-plan, and for a
        turn gain learned on-line to start a new run at once (with less left it waits for
        the next :meth:`start`).
    max_replans : int
        Most re-plans per :meth:`start` (a whole number >= 0; default 3; 0: none), counted
        in ``stats["replans"]``.
    **kwargs
        Further keywords of :class:`~tbgcontrol.robot.TBGRobotController`. Defaults that
        differ from its own: ``feedback_time`` :data:`FEEDBACK_TIME` (0.4 s), ``slip_lag``
        :data:`SLIP_LAG` (0 s), ``sanity`` ``SANITY`` (10), ``governor`` None,
        ``corrective_share`` 1.0 and ``sidestep`` None.

    Raises
    ------
    TBGInputError
        For a ``robot`` that is not a :class:`DifferentialDrive`, a ``learn`` not None,
        True or False, a non-finite ``offset``, a ``turn_gain`` outside (0, 1], a ``goal``
        that is not three finite numbers, a ``replan`` or ``replan_min_time`` not > 0, a
        ``max_replans`` that is not a whole number >= 0, and whatever
        :class:`~tbgcontrol.robot.TBGRobotController` refuses.
    """

    name = "tbg-skid"

    def __init__(
        self,
        tf: float,
        beta: float,
        goal: ArrayLike = (0.0, 0.0, 0.0),
        *,
        robot: DifferentialDrive,
        limits: Limits | None = None,
        offset: float | None = None,
        turn_gain: float | None = None,
        yaw_servo: bool = False,
        learn: bool | None = None,
        replan: float | None = 0.05,
        replan_min_time: float = 3.0,
        max_replans: int = 3,
        **kwargs: Any,
    ) -> None:
        if not isinstance(robot, DifferentialDrive):
            raise TBGInputError(f"robot must be a DifferentialDrive, got {robot!r}")
        #: whether the offset / the turn gain are learned on-line (given as None)
        if learn is not None and not isinstance(learn, bool):
            raise TBGInputError(f"learn must be None, True or False, got {learn!r}")
        self.learn_offset = offset is None if learn is None else learn
        self.learn_gain = turn_gain is None if learn is None else learn
        self.offset = 0.0 if offset is None else finite_float(offset, "offset")
        self.turn_gain = 1.0 if turn_gain is None else positive_float(turn_gain, "turn_gain")
        if self.turn_gain > 1.0:
            raise TBGInputError(f"turn_gain must lie in (0, 1], got {turn_gain!r}")
        gx, gy, gth = self._pose(goal, "goal")
        self.goal_axle = (gx, gy, gth)
        self.yaw_servo = bool(yaw_servo)
        self.replan = None if replan is None else positive_float(replan, "replan distance")
        self.replan_min_time = positive_float(replan_min_time, "replan_min_time")
        if isinstance(max_replans, bool) or not isinstance(max_replans, int) or max_replans < 0:
            raise TBGInputError(f"max_replans must be a whole number >= 0, got {max_replans!r}")
        self.max_replans = max_replans
        self.replans = 0
        self._t_first: float | None = None
        self._arrival = math.nan  # absolute arrival time of the current run, s
        self._design = (math.nan, math.nan, math.nan)  # (t0, r0, alpha0) of the current run
        self.robot = robot
        kwargs.setdefault("feedback_time", FEEDBACK_TIME)
        kwargs.setdefault("slip_lag", SLIP_LAG)
        kwargs.setdefault("sanity", SANITY)
        # the inner loop's governor off: this controller re-plans a run the robot left on
        # its own (against the run's timing, which the governor would move)
        kwargs.setdefault("governor", None)
        # and its mid-run re-plan off: this controller re-plans the no-slip point's run
        kwargs.setdefault("replan", None)
        # its corrective runs (retrigger) at the limits themselves: within half of them the
        # bench's Husky from 0.3 m behind the goal (learned on-line) corrected for 300 s
        # and ended 17.5 mm off, against 70 s and 9 mm (on its 32-run grid: ends within
        # 11.8 mm against 16.8 mm, the corrections 1.3-2.4 times as long)
        kwargs.setdefault("corrective_share", 1.0)
        # and its side-step off: within the skid target (2 cm) a skid steer is on target, and
        # beyond it the corrective runs (retrigger) bring it back
        kwargs.setdefault("sidestep", None)
        self._make = (float(tf), beta, limits, kwargs)
        self.inner = self._inner(tf)
        #: model changes learned on-line (each a new run from where the robot is)
        self.model_updates = 0
        self._rec: list[tuple[float, float, float, float, float, float]] = []
        self._sent: list[tuple[float, float, float]] = []  # (t, right, left) sent, rad/s
        self._turned = 0.0  # |turn| in the record, rad
        self._fit_at = LEARN_TURN  # the record's turn at which the next fit is tried, rad
        self._support = 0.0  # the turn (rad) of the record the current model was fitted on
        # a model learned too late for its run: (offset, turn gain), for the next start
        self._pending: tuple[float, float] | None = None
        self._last = (0.0, 0.0)  # the last command returned (v, geometric omega)

    def _inner(self, tf: float) -> TBGRobotController:
        """The inner loop on the current model (offset, effective track)."""
        _, beta, limits, kwargs = self._make
        eff = DifferentialDrive(self.robot.wheel_radius, self.robot.track / self.turn_gain)
        self._inner_offset = self.offset  # the offset the inner loop's goal is built on
        inner = TBGRobotController(
            tf, beta, goal=self._point(self.goal_axle), robot=eff, limits=limits, **kwargs
        )
        g = inner.goal
        self._goal_p = (float(g[0]), float(g[1]), float(g[2]))
        return inner

    # -- the no-slip point ----------------------------------------------------------------
    @staticmethod
    def _pose(pose: Any, what: str = "pose") -> tuple[float, float, float]:
        try:
            x, y, th = (float(c) for c in pose)
        except (TypeError, ValueError):
            raise TBGInputError(
                f"{what} must be three numbers (x, y, theta), got {pose!r}"
            ) from None
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise TBGInputError(f"{what} must be finite, got {(x, y, th)!r}")
        return x, y, th

    def _point(self, pose: Any) -> tuple[float, float, float]:
        """The no-slip point of an axle-centre pose, in the inner loop's world.

        That is the point's world pose, moved by ``(offset - o) * (cos, sin)(goal
        heading)`` when the inner loop's goal was built on an older offset ``o`` (an
        offset learned in place, :meth:`_learn`): its pose relative to its goal is then
        the point's relative to the goal of the current offset.
        """
        x, y, th = self._pose(pose)
        d = self.offset
        px, py = x - d * math.cos(th), y - d * math.sin(th)
        shift = d - self._inner_offset
        if shift != 0.0:
            gth = self.goal_axle[2]
            px += shift * math.cos(gth)
            py += shift * math.sin(gth)
        return px, py, th

    # -- the controller's public face -----------------------------------------------------
    @property
    def tf(self) -> float:
        """Arrival time, s since the first :meth:`start` (after any stretch or re-plan)."""
        if self._t_first is None:
            return self.inner.tf
        return self._end() - self._t_first

    @property
    def planned_tf(self) -> float:
        """The arrival the runs were planned for, s since the first :meth:`start` (a
        re-plan keeps it unless the limits stretch it; a run the inner loop re-triggers
        after it, with ``retrigger=``, is a correction and does not count)."""
        if self._t_first is None:
            return self.inner.tf
        return self._arrival - self._t_first

    def _end(self) -> float:
        """Absolute arrival time of the inner loop's current run (it may re-trigger)."""
        t0 = self.inner.t0
        return self._arrival if t0 is None else t0 + self.inner.tf

    @property
    def next_model(self) -> tuple[float, float]:
        """``(offset [m], turn_gain)`` the next :meth:`start` plans on: the current model,
        or the one learned too late for its run (kept for the next)."""
        return (self.offset, self.turn_gain) if self._pending is None else self._pending

    @property
    def t0(self) -> float | None:
        """Time of the first :meth:`start`, s (None before it): :attr:`tf` counts from it."""
        return self._t_first

    @property
    def tf_nominal(self) -> float:
        """The ``tf`` given at construction, s."""
        return self.inner.tf_nominal

    @property
    def runs(self) -> int:
        """Runs the inner loop has started (starts, re-plans and corrective runs)."""
        return self.inner.runs

    @property
    def beta(self) -> float:
        """TBG power parameter (dimensionless), in (0, 1)."""
        return self.inner.beta

    @property
    def limits(self) -> Limits | None:
        """The robot's limits as given (None: none); the plan and the wheel clamp hold
        them on the effective track."""
        return self.inner.limits

    @property
    def stats(self) -> dict[str, int]:
        """The inner loop's counters of its current run, with ``replans`` (off the design)
        and ``model_updates`` (learned model changes) since :meth:`start`."""
        st = self.inner.stats
        if st:
            st = {**st, "replans": self.replans, "model_updates": self.model_updates}
        return st

    @property
    def max_corrections(self) -> int:
        """The inner loop's ``max_corrections`` (corrective runs in a row off target)."""
        return self.inner.max_corrections

    @property
    def corrections(self) -> int:
        """The inner loop's :attr:`~tbgcontrol.TBGRobotController.corrections`."""
        return self.inner.corrections

    @property
    def kv(self) -> float:
        """The inner loop's learned effective speed gain (1: the model is right)."""
        return self.inner.kv

    @property
    def kw(self) -> float:
        """Learned turn gain left over the effective track's (1: the model is right)."""
        return self.inner.kw

    @property
    def delay(self) -> float:
        """The inner loop's :attr:`~tbgcontrol.TBGRobotController.delay`: by how much the
        limits stretched its current run's ``tf``, s."""
        return self.inner.delay

    def start(self, t0: float, pose0: ArrayLike, tf: float | None = None) -> None:
        """Start a run at ``t0`` (s) from the axle-centre pose ``pose0``.

        A model learned too late in the last run is taken up first; the counters
        (``replans``, ``model_updates``) and the learning record start afresh, a model
        learned before is kept.

        Parameters
        ----------
        t0 : float
            Start time, s (the clock of the loop's ``t``).
        pose0 : array_like, shape (3,)
            Measured world pose of the axle centre (m, m, rad).
        tf : float, optional
            Duration of this run, s (default: the constructor's), stretched by the limits
            if too short.

        Raises
        ------
        TBGInputError
            For a non-finite time, a pose that is not three finite numbers, a ``tf`` not
            > 0, or a ``latency`` not shorter than the run's ``tf``.

        Warns
        -----
        LimitWarning
            When the limits stretch ``tf`` (:attr:`delay`).
        """
        t0 = finite_float(t0, "t0")
        if self._pending is not None:
            # a model learned too late in the last run: this one plans on it
            (self.offset, self.turn_gain), self._pending = self._pending, None
            self.inner = self._inner(self._make[0])
        self._begin(t0, self._point(pose0), tf)
        self._t_first = t0
        self.replans = 0
        self.model_updates = 0
        self._rec.clear()
        self._sent.clear()
        self._turned = 0.0
        # a model learned in an earlier run is kept: this run's record changes it only
        # once it holds more turn than the record the model came from
        self._fit_at = max(LEARN_TURN, self._support)

    def _begin(self, t0: float, p: tuple[float, float, float], tf: float | None) -> None:
        self.inner.start(t0, p, tf)
        x, y, th = self._local(p)
        r = math.hypot(x, y)
        self._design = (t0, r, wrap(th - 2.0 * math.atan2(y, x)) if r > 0.0 else 0.0)
        self._arrival = t0 + self.inner.tf

    def _local(self, p: tuple[float, float, float]) -> tuple[float, float, float]:
        gx, gy, gth = self._goal_p
        c, s = math.cos(gth), math.sin(gth)
        dx, dy = p[0] - gx, p[1] - gy
        return c * dx + s * dy, -s * dx + c * dy, p[2] - gth

    def _off_design(self, t: float, p: tuple[float, float, float]) -> bool:
        """Whether the no-slip point left the designed run: its distance to the goal
        differs from the design's ``r0 xi(t)`` by more than ``replan`` m and than
        ``REPLAN_FRACTION`` of the design's distance, in the first ``REPLAN_BEFORE`` of
        the run."""
        assert self.replan is not None
        t0, r0, _ = self._design
        if t - t0 > REPLAN_BEFORE * self.inner.tf:
            return False
        xi = float(self.inner.timebase.xi(t - t0))
        x, y, _ = self._local(p)
        return abs(math.hypot(x, y) - r0 * xi) > max(self.replan, REPLAN_FRACTION * r0 * xi)

    def finished(self, t: float) -> bool:
        """Whether the run is over at ``t`` (s): ``t >= t0 + tf`` (:attr:`t0`, :attr:`tf`).

        The arrival is that of the inner loop's current run: after any stretch by the
        limits, re-plan or model change, and of a corrective run (``retrigger=``) once one
        starts. False before :meth:`start`.

        Parameters
        ----------
        t : float
            Time, s (the clock of :meth:`start`'s ``t0``).

        Returns
        -------
        bool

        Raises
        ------
        TBGInputError
            For a ``t`` that is not a finite number.
        """
        return finite_float(t, "t") >= self._end()

    def sample_command(
        self,
        t: float,
        pose: ArrayLike,
        period: float,
        *,
        wheels: tuple[float, float] | None = None,
        yaw_rate: float | None = None,
    ) -> tuple[float, float]:
        """``(v [m/s], omega [rad/s])`` to hold for ``period`` s, in geometric terms.

        ``omega`` is the geometric turn rate ``r (w_R - w_L) / track`` of the wheel speeds
        to send (:meth:`wheel_speeds`): the real turn the law wants with ``yaw_servo``
        (the driver servoes to it), that turn over ``turn_gain`` without. ``pose`` is the
        axle centre's; ``wheels`` (odometry) are read through the effective track (a
        skid steer's wheel odometry misreads its turn: prefer ``yaw_rate``, a gyro).

        Parameters
        ----------
        t : float
            Time of the measurement, s (the command is sent at ``t``).
        pose : array_like, shape (3,)
            Measured world pose of the axle centre at ``t`` (m, m, rad).
        period : float
            Hold time, s (> 0).
        wheels : (float, float), optional
            Measured ``(right, left)`` wheel speeds at ``t``, rad/s (also the record the
            on-line learning fits; without, the wheel speeds sent).
        yaw_rate : float, optional
            Measured yaw rate at ``t``, rad/s (a gyro).

        Returns
        -------
        (float, float)
            ``v`` in m/s and the geometric turn rate ``omega`` in rad/s.

        Raises
        ------
        TBGInputError
            Before :meth:`start`, or for a non-finite ``t``, a pose that is not three finite
            numbers or a ``period`` not > 0.

        Warns
        -----
        LimitWarning
            When the limits stretch a re-planned run (it then arrives later).
        """
        t = finite_float(t, "t")
        if (self.learn_offset or self.learn_gain) and self._t_first is not None:
            self._learn(t, pose, wheels)
        p = self._point(pose)
        left = self._arrival - t
        if (
            self.replan is not None
            and self.replans < self.max_replans
            and left >= self.replan_min_time
            and self._off_design(float(t), p)
        ):
            # a new run from where the point is, arriving when the run would have
            self.replans += 1
            self._begin(float(t), p, left)
        v, w = self.inner.sample_command(t, p, period, wheels=wheels, yaw_rate=yaw_rate)
        w = w if self.yaw_servo else w / self.turn_gain
        self._last = (v, w)
        if self.learn_offset or self.learn_gain:
            right, left_w = self.wheel_speeds(v, w)
            self._sent.append((t, right, left_w))
        return v, w

    # -- learning the model on-line -------------------------------------------------------
    def _learn(self, t: float, pose: Any, wheels: tuple[float, float] | None) -> None:
        """Record the measurement and, once the robot has turned enough, fit the model;
        a model that moved starts a new run from here on it."""
        x, y, th = self._pose(pose)
        if self._rec and t <= self._rec[-1][0]:
            return
        if self._rec:
            self._turned += abs(wrap(th - self._rec[-1][3]))
        mr = ml = math.nan  # measured wheel speeds, if given
        if wheels is not None:
            mr, ml = float(wheels[0]), float(wheels[1])
        self._rec.append((t, x, y, th, mr, ml))
        while self._rec[0][0] < t - LEARN_WINDOW:
            old = self._rec.pop(0)
            self._turned -= abs(wrap(self._rec[0][3] - old[3]))
        if self._turned < self._fit_at or len(self._rec) < LEARN_MIN_SAMPLES:
            return
        self._fit_at = self._turned * LEARN_REFIT
        fit = self._fit()
        if fit is None:
            return
        offset, gain, gain_known = fit
        # against the model the next run would plan on (one learned too late included)
        now_offset, now_gain = self.next_model
        if not gain_known:
            gain = now_gain
        gain_moved = self.learn_gain and abs(gain / now_gain - 1.0) > LEARN_GAIN_STEP
        if not gain_moved and not (
            self.learn_offset and abs(offset - now_offset) > LEARN_OFFSET_STEP
        ):
            return
        self._support = self._turned
        offset = offset if self.learn_offset else self.offset
        if gain_moved and self._arrival - t >= self.replan_min_time:
            # the turn the plan counted on changed: a new run on the new model
            self._relearn(t, (x, y, th), offset, gain)
            return
        # only the offset moved, or it is too late for a new run to help (as for
        # re-plans): before the arrival the offset is changed in place (the point the
        # inner loop steers moves, not its run: near the goal heading the step is small,
        # and the axle centre arrives at the goal, not the old offset's error away from
        # it), a new turn gain waits for the next start; after the arrival a robot at
        # rest is left alone, and the whole model waits
        if t < self._arrival:
            self.offset = offset
            if gain_moved:
                self._pending = (offset, gain)
            elif self._pending is not None:
                self._pending = (offset, self._pending[1])
        else:
            self._pending = (offset, gain if gain_moved else now_gain)
        self.model_updates += 1

    def _fit(self) -> tuple[float, float, bool] | None:
        """:func:`fit_skid_steer` of the record: the wheel speeds held over each interval
        (measured if given, else the ones sent ``latency`` s before), and whether its turn
        gain tells the robot's (not with a yaw servo and sent wheel speeds: its driver
        changes them); None if it cannot fit."""
        import numpy as np

        rec = np.asarray(self._rec)
        lat = self.inner.latency
        wh = rec[:, 4:6].copy()
        sent_t = np.asarray([c[0] for c in self._sent])
        sent = np.asarray([(c[1], c[2]) for c in self._sent]).reshape(-1, 2)
        missing = ~np.isfinite(wh[:, 0])
        if np.any(missing):
            k = np.searchsorted(sent_t, rec[:, 0] - lat + 1e-9, side="right") - 1
            ok = k >= 0
            wh[missing & ok] = sent[k[missing & ok]]
            wh[missing & ~ok] = 0.0
        try:
            offset, gain = fit_skid_steer(
                rec[:, 0],
                rec[:, 1:4],
                wh,
                self.robot.wheel_radius,
                self.robot.track,
                quantile=LEARN_QUANTILE,
            )
        except TBGInputError:
            return None
        return offset, gain, not (self.yaw_servo and bool(np.any(missing)))

    def _relearn(
        self, t: float, pose: tuple[float, float, float], offset: float, gain: float
    ) -> None:
        """A new inner loop on the model ``(offset, gain)``, taking over the moving robot
        with the last command, and a new run from here to the same arrival (later only if
        the limits stretch it)."""
        import warnings

        from .limits import LimitWarning

        left = max(self._arrival - t, 2.0 * self.inner.feedback_time)
        self.offset, self.turn_gain, self._pending = offset, gain, None
        self.inner = self._inner(self._make[0])
        self.hand_over(*self._last)
        self.model_updates += 1
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LimitWarning)  # the new arrival is in tf
            self._begin(t, self._point(pose), left)

    def hand_over(self, v: float, omega: float) -> None:
        """Take over a robot executing the command ``(v [m/s], omega [rad/s])`` of
        :meth:`sample_command` (geometric terms): the inner loop's rate limits step from it,
        in its own terms (the real turn: ``omega`` times ``turn_gain``, unless the driver
        servoes the yaw rate).

        Parameters
        ----------
        v : float
            Linear speed, m/s.
        omega : float
            Geometric turn rate ``r (w_R - w_L) / track``, rad/s.

        Raises
        ------
        TBGInputError
            For a non-finite ``v`` or ``omega``.
        """
        self.inner.hand_over(v, omega if self.yaw_servo else omega * self.turn_gain)

    def wheel_speeds(self, v: float, omega: float) -> tuple[float, float]:
        """``(right, left)`` wheel speeds (rad/s) of a command of :meth:`sample_command`.

        Parameters
        ----------
        v : float
            Linear speed, m/s.
        omega : float
            Geometric turn rate, rad/s (as :meth:`sample_command` returns it).

        Returns
        -------
        (float, float)
            ``(v +- omega track / 2) / wheel_radius`` of the geometric :attr:`robot`, rad/s.
        """
        r, half = self.robot.wheel_radius, 0.5 * self.robot.track
        return (v + half * omega) / r, (v - half * omega) / r


def fit_skid_steer(
    t: ArrayLike,
    pose: ArrayLike,
    wheels: ArrayLike,
    wheel_radius: float,
    track: float,
    min_turn: float = 0.05,
    quantile: float = 0.1,
) -> tuple[float, float]:
    """A skid steer's ``(offset, turn_gain)`` from a recorded drive.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s (increasing).
    pose : array_like, shape (n, 3)
        Measured world poses of the axle centre (m, m, rad).
    wheels : array_like, shape (n, 2)
        Measured ``(right, left)`` wheel speeds, rad/s.
    wheel_radius, track : float
        Geometric wheel radius and track, m.
    min_turn : float
        Intervals turning slower than this (rad/s) are left out (also those whose wheels'
        geometric turn is slower, from the turn gain).
    quantile : float
        The turn gain is this quantile (dimensionless, in [0, 1]) of the per-interval
        ratios of the real turn to the geometric turn of the wheels (a low one: the plan
        needs what the robot turns at least, not on average).

    Returns
    -------
    (float, float)
        ``offset``: the no-slip point's distance behind the axle centre, m (least squares
        of the sideways velocity against the yaw rate, ``v_y = offset * omega``);
        ``turn_gain``: real over geometric turn, in (0, 1] (at least 1e-3).

    Raises
    ------
    TBGInputError
        For arrays not of shapes (n,), (n, 3), (n, 2) with n >= 3, non-finite values, times
        not increasing, a ``wheel_radius``, ``track`` or ``min_turn`` not > 0, fewer than
        two intervals turning faster than ``min_turn``, or no turn that follows its wheels
        (no positive ratio).
    """
    import numpy as np

    ts = np.asarray(t, dtype=float)
    p = np.asarray(pose, dtype=float)
    wh = np.asarray(wheels, dtype=float)
    n = ts.size
    if n < 3 or p.shape != (n, 3) or wh.shape != (n, 2):
        raise TBGInputError(
            f"t, pose, wheels must be (n,), (n, 3), (n, 2) with n >= 3, got "
            f"{ts.shape}, {p.shape}, {wh.shape}"
        )
    if not (np.all(np.isfinite(ts)) and np.all(np.isfinite(p)) and np.all(np.isfinite(wh))):
        raise TBGInputError("t, pose and wheels must be finite")
    dt = np.diff(ts)
    if np.any(dt <= 0.0):
        raise TBGInputError("t must be increasing")
    r = positive_float(wheel_radius, "wheel_radius")
    b = positive_float(track, "track")
    th = np.unwrap(p[:, 2])
    dth = np.diff(th)
    mid = th[:-1] + 0.5 * dth
    dx, dy = np.diff(p[:, 0]), np.diff(p[:, 1])
    vy = (-np.sin(mid) * dx + np.cos(mid) * dy) / dt
    w = dth / dt
    geo = r * (wh[:-1, 0] - wh[:-1, 1]) / b  # the turn of the wheels held over the interval
    turning = np.abs(w) > positive_float(min_turn, "min_turn")
    if np.count_nonzero(turning) < 2:
        raise TBGInputError("the drive turns too little to fit a skid steer")
    offset = float(np.sum(vy[turning] * w[turning]) / np.sum(w[turning] ** 2))
    ok = turning & (np.abs(geo) > positive_float(min_turn, "min_turn"))
    ratio = w[ok] / geo[ok]
    ratio = ratio[ratio > 0.0]
    if ratio.size == 0:
        raise TBGInputError("the drive's turns do not follow its wheels")
    gain = float(np.quantile(ratio, quantile))
    return offset, min(1.0, max(gain, 1e-3))
