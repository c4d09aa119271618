r"""Docking with law (19): a driving direction, a straight final approach, a motor deadband.

:class:`DockingController` (registry name ``"dock"``) composes runs of
:class:`~tbgcontrol.TBGRobotController`, each started from the *measured* pose at its phase
boundary, so that the whole motion still arrives at the goal at ``t0 + tf``:

1. **turn** (only if the direction needs it): under law (19) the sign of ``v`` never changes
   during a run and is fixed by the start, ``v = r g / b1`` with ``g < 0``: forward if
   ``b1 < 0`` (facing the target), backward if ``b1 > 0``. A start that would drive the wrong
   way for ``direction="forward"`` / ``"reverse"`` first turns on the spot (``v = 0``
   exactly: law (19)'s ``r = 0`` branch, ``omega = alpha0 xi'``) to a heading with
   ``|b1| >= 1/2`` on the right side, the one of a few candidates that needs the least time;
2. **run** to the target: the goal, or with ``approach = d`` the *pre-dock pose* ``P``, ``d``
   metres before the goal along the goal heading (behind it for ``"reverse"``), with the goal
   heading (``"any"`` with an approach takes the direction in which law (19) drives toward the
   forward pre-dock pose, and keeps it);
3. **approach** (``d > 0``): from ``P`` law (19) drives the straight line into the goal
   (``alpha0 = 0`` and ``psi0 = pi`` or 0 make ``d psi/ds = 0``: the last ``d`` metres are
   straight along the goal heading).

The phases share ``tf``: each gets its shortest feasible time under ``limits`` plus a share
of the slack proportional to its time at unit limits (1 m/s, 1 rad/s), so that all arrive on
time; a ``tf`` shorter than the sum of the shortest times is stretched to it
(:class:`~tbgcontrol.LimitWarning`, :attr:`delay`). In a sampled loop the phase boundaries are
rounded to whole samples (at least two per phase) at the first :meth:`sample_command`.

**Deadband** ``v_min``: no command has ``0 < |v| < v_min`` before the goal is reached.

* at the start of a phase, where law (19)'s speed rises from 0, a command below ``v_min``
  is scaled up to ``|v| = v_min`` with ``omega`` scaled by the same factor (the arc's
  curvature kept): the robot runs ahead of the design, and the sampled-data law, which aims
  each sample at ``r(t_k) xi(t_k+1)/xi(t_k)`` from the *measured* pose, absorbs it;
* at the end, once the speed that would finish the remaining path on time,
  ``v_req = L / (T_end - t)`` (``L`` the length of the circle arc through the target tangent
  to the heading, which is close to the remaining path there), would fall below ``v_min`` by
  the next sample, or at the latest when two whole samples are left before ``T_end``, the
  phase **creeps**. Every sample it plans the landing ``m`` whole
  samples ahead: ``m`` is the number of whole samples left before ``T_end`` (so the landing
  is at the last sample at or before ``T_end``, never after it), or fewer, as many as keep
  ``L / (m h) >= 1.02 v_min``; the sample runs ``L / m`` of the way, ``|v| = L / (m h)``.
  The held arc is the sampled-data law's (:func:`~tbgcontrol.robot.sampled_law.solve_arc`):
  it ends at the radius ``r (m - 1) / m`` with ``alpha`` (the heading relative to the
  circles into the goal heading) shrunk by the square of that ratio; the sample before the
  last aims at ``alpha = 0`` and the last drives that circle's arc into the goal, so the
  creep lands with the goal heading (to rounding). Law (19)'s own path, on which ``alpha``
  shrinks like ``r``, curves like ``ln r`` at the goal: at ``|v| >= v_min`` its last arcs
  turned faster than ``omega_max`` allows and the creep stalled; ``alpha ~ r^2`` ends on a
  circle of finite curvature. An arc that still needs more turn than the limits allow is
  scaled into them (counted in :attr:`limited`), or, if that would put ``|v|`` below
  ``v_min``, that sample turns on the spot by half the arc's turn instead; the landing then
  misses the goal heading and the final alignment closes it at the goal.

  **Arrival time** (kinematic model, every command executed): the deadband adds **nothing**:
  the creep lands at the last sample at or before ``T_end`` (or at ``T_end`` itself, if the
  whole samples leave fewer than two steps or need more than ``v_max``: a loop that samples
  there, as the phases assume), earlier ahead of the design (the start-up boost, a
  disturbance: by less than the time left when the creep began), then holds ``v = 0``; no
  alignment sample follows (the heading left is far below ``ALIGN_TOL``). Only where the
  limits cut creep arcs (:attr:`limited` > 0) may the landing come after ``T_end`` (as
  behind the design, below) and the alignment run (within ``ALIGN_TIME`` past ``tf``).
  **Behind the design** (an obstacle, a slipping wheel) the creep continues past ``T_end``
  at ``v_min <= |v| = L / (m h)``, ``m`` the most whole samples at ``>= 1.02 v_min`` (or
  the fewest at ``<= v_max``): it lands ``m h <= L / (1.02 v_min)`` after its first sample
  past ``T_end`` (``L`` measured
  there), so the delay is at most ``L(tf) / v_min`` plus the time to that sample. The
  final position error from the deadband is at most ``v_min h / 2`` (a last step shorter
  than one at ``v_min`` takes ``v_min`` or 0, whichever end is nearer the target).
* on the **straight approach** the creep holds the dock heading instead of law (19)'s
  path: ``omega = -wrap(theta - theta_goal) / max(0.1 s, 2.5 h)`` (the robot loop's feedback
  gain), the turn capped so that ``|v|`` stays at the creep speed inside the limits, and the
  last step lands straight in. The lateral offset the run leaves (its tracking error on a
  physical robot, about a millimetre on the bench) is kept; the heading, which the final
  alignment would otherwise turn out after ``tf``, is closed before arrival. (Following law
  (19)'s path, the creep's motor lag left 0.8-1.3 deg at ``tf`` + 2 periods on the bench.)
* the creep stops where the goal no longer lies ahead along the direction of travel (a
  robot coasting on its motors' lag passes it; going round, the creep drove away from it).

**Final alignment.** After the last phase lands (on the design: at the last sample at or
before ``tf``), a residual heading error larger than ``ALIGN_TOL`` (1 mrad) is turned out on
the spot (``v = 0``, half the error per sample, from the landing sample on), for at most
``ALIGN_TIME`` (1 s) past ``tf``: on a physical robot, motor lag leaves the creep's arc with a
heading error of a degree or so. In the kinematic model the creep lands with the goal
heading and nothing is added (see the arrival time above).

Each phase runs :class:`~tbgcontrol.TBGRobotController` with ``track=False`` (the law
re-planned from every measured pose): it absorbs the deadband's start-up boost, which a
tracked reference would pull back against the direction of motion.

The direction is enforced on every command (for ``"any"``: law (19)'s sign, fixed at the
start): a command of the wrong sign (the sampled law's final arc backs up if the target lies
behind) is replaced by a turn on the spot, toward the target if it is farther than
``ALIGN_RADIUS``, else onto the target's heading (a wrong-way sliver of 1e-6 m/s at the
target, turned toward it, turned the robot by 9 mrad), and counted in :attr:`fallbacks`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, finite_float, nonnegative_float, positive_float, single_pose
from ..controllers.base import Controller, register
from ..errors import TBGInputError
from ..geometry import B1_TIE_TOL, to_goal_frame, wrap
from ..law import law19_scalar
from ..plant import DifferentialDrive
from .limits import Limits, LimitWarning
from .loop import FEEDBACK_PERIODS, TBGRobotController
from .planning import plan
from .sampled_law import FAILED, solve_arc

DIRECTIONS = ("forward", "reverse", "any")
#: Final alignment on the spot: heading tolerance (rad), position within which it runs (m),
#: and the most time it may take past ``tf`` (s).
ALIGN_TOL = 1e-3
ALIGN_RADIUS = 0.02
ALIGN_TIME = 1.0
#: Turn targets: heading relative to the line from the target to the robot is pi + delta
#: (forward) or delta (reverse), delta in these (rad): |b1| = cos(delta) >= 1/2.
_TURN_OFFSETS = (
    0.0,
    math.pi / 9,
    -math.pi / 9,
    2 * math.pi / 9,
    -2 * math.pi / 9,
    math.pi / 3,
    -math.pi / 3,
)
#: The creep plans its landing for speeds this fraction above ``v_min`` (its arc-length
#: estimate is the circle's, not the held arcs' exact length).
_CREEP_MARGIN = 0.02
#: The unit limits that weigh the phases when sharing slack.
_UNIT = {"v_max": 1.0, "omega_max": 1.0}


@dataclass
class Phase:
    """One run of the docking motion.

    Attributes
    ----------
    kind : str
        ``"turn"``, ``"run"`` or ``"approach"``.
    goal : tuple of float
        Its target pose (m, m, rad), world frame (for a turn, the start position and the
        target heading: the position is re-taken from the measured pose when it starts).
    t_start, t_end : float
        Planned boundaries, s (absolute).
    sign : float
        Sign of ``v`` in this phase (0 for a turn).
    """

    kind: str
    goal: tuple[float, float, float]
    t_start: float
    t_end: float
    sign: float
    ctl: TBGRobotController | None = None
    creep: bool = False
    done: bool = False


@register
class DockingController(Controller):
    """Law (19) for docking: direction, straight approach and motor deadband (module doc).

    Parameters
    ----------
    tf : float, optional
        Total time from :meth:`start` to arrival, s. Default: the shortest feasible one under
        ``limits`` (which are then required).
    beta : float
        TBG power parameter in (0, 1).
    goal : array_like, shape (3,)
        Dock pose (m, m, rad), world frame.
    direction : {"forward", "reverse", "any"}
        Required sign of ``v`` for the whole motion (``"any"``: what law (19) gives).
    approach : float
        Length of the straight final approach along the goal heading, m (0: none).
    v_min : float
        Motor deadband, m/s: no command with ``0 < |v| < v_min`` (0: none).
    limits : Limits, optional
        Speed, acceleration and wheel limits: phase times are planned for them and every
        command is scaled into the speed and wheel limits (curvature kept).
    robot : DifferentialDrive, optional
        Wheel geometry, m (needed for ``wheel_speed_max``).

    Raises
    ------
    TBGInputError
        For an unknown ``direction``, a ``tf`` not > 0, a ``beta`` outside (0, 1), a
        negative ``approach`` or ``v_min``, a ``limits`` that is not a :class:`Limits`, a
        ``v_min`` above ``limits.v_max``, a ``wheel_speed_max`` without ``robot``, or
        neither ``tf`` nor a limit on ``v``, ``omega``, their rates or the wheel speed.
    """

    name = "dock"
    reference = "law (19) of Tsuji, Morasso, Kaneko (ICRA 1995), composed for docking"

    def __init__(
        self,
        tf: float | None = None,
        beta: float = 0.75,
        goal: ArrayLike = (0.0, 0.0, 0.0),
        *,
        direction: str = "any",
        approach: float = 0.0,
        v_min: float = 0.0,
        limits: Limits | None = None,
        robot: DifferentialDrive | None = None,
    ) -> None:
        super().__init__(goal)
        if direction not in DIRECTIONS:
            raise TBGInputError(f"direction must be one of {DIRECTIONS}, got {direction!r}")
        self.direction = direction
        self.tf_nominal = None if tf is None else positive_float(tf, "tf")
        self.beta = finite_float(beta, "beta")
        if not 0.0 < self.beta < 1.0:
            raise TBGInputError(f"beta must lie in the open interval (0, 1), got {beta!r}")
        self.approach = nonnegative_float(approach, "approach")
        self.v_min = nonnegative_float(v_min, "v_min")
        if limits is not None and not isinstance(limits, Limits):
            raise TBGInputError(f"limits must be a Limits, got {limits!r}")
        if limits is not None and limits.v_max is not None and limits.v_max < self.v_min:
            raise TBGInputError(f"v_min = {self.v_min} exceeds v_max = {limits.v_max}")
        if limits is not None and limits.wheel_speed_max is not None and robot is None:
            raise TBGInputError("a wheel_speed_max limit needs robot=DifferentialDrive(...)")
        if tf is None and (limits is None or not _any_limit(limits)):
            raise TBGInputError("DockingController needs tf or limits")
        self.limits = limits
        self.robot = robot
        self.phases: list[Phase] = []
        self.t0: float | None = None
        self.tf = math.nan
        self.delay = 0.0
        self.fallbacks = 0
        #: creep samples whose arc the limits cut (scaled, or turned on the spot)
        self.limited = 0
        self._period: float | None = None
        self._k = 0
        self._arrived = False
        self._aligned = False
        self._align_t = 0.0

    # -- Controller protocol ---------------------------------------------------------------
    @property
    def params(self) -> dict[str, Any]:
        """``tf`` (s: the planned total once started, else the one given, None for the
        shortest), ``beta``, ``direction``, ``approach`` (m) and ``v_min`` (m/s)."""
        return {
            "tf": self.tf if math.isfinite(self.tf) else self.tf_nominal,
            "beta": self.beta,
            "direction": self.direction,
            "approach": self.approach,
            "v_min": self.v_min,
        }

    def law(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The composed continuous law (each phase's law (19)), vectorised, goal frame.

        The deadband is a sampled-loop feature (:meth:`sample_command`); this is the law the
        design follows.

        Parameters
        ----------
        t : ndarray
            Time in s (the clock of :meth:`start`'s ``t0``), broadcastable against
            ``pose[..., 0]``.
        pose : ndarray, shape (..., 3)
            Finite goal-frame poses (m, m, rad).

        Returns
        -------
        v, omega : ndarray
            Linear (m/s) and angular (rad/s) speeds of the batch shape: the law of the
            phase each ``t`` falls in, 0 before ``t0`` and from ``t0 + tf`` on.

        Raises
        ------
        TBGInputError
            Before :meth:`start`.
        """
        if self.t0 is None:
            raise TBGInputError("call start(t0, pose0) before using the controller")
        tt = np.broadcast_to(np.asarray(t, dtype=np.float64), pose.shape[:-1])
        world = _from_goal(pose, self.goal)
        v = np.zeros(tt.shape)
        w = np.zeros(tt.shape)
        for ph in self.phases:
            assert ph.ctl is not None
            m = (tt >= ph.t_start) & (tt < ph.t_end)
            if not np.any(m):
                continue
            p = world[m]
            if ph.kind == "turn":
                p = p.copy()
                p[..., 0], p[..., 1] = ph.goal[0], ph.goal[1]
            vv, ww = ph.ctl(tt[m], p)
            v[m], w[m] = vv, ww
        return v, w

    def start(self, t0: float, pose0: ArrayLike) -> None:
        """Plan the phases from ``pose0`` at ``t0`` (s): turn, run, approach (module doc).

        Sets :attr:`t0`, :attr:`tf` (the total, s), :attr:`delay` and :attr:`phases`, and
        resets :attr:`fallbacks` and :attr:`limited`.

        Parameters
        ----------
        t0 : float
            Start time, s (the clock of the loop's ``t``).
        pose0 : array_like, shape (3,)
            Measured world pose of the axle centre (m, m, rad).

        Raises
        ------
        TBGInputError
            For a non-finite time or a bad pose, a start at the dock pose without ``tf``,
            or a phase :func:`~tbgcontrol.plan` cannot plan under ``limits`` (e.g. an
            acceleration limit with ``beta < 1/2``).

        Warns
        -----
        LimitWarning
            When ``tf`` is shorter than the phases' shortest times under ``limits``: it is
            stretched to their sum (:attr:`delay`, s).
        """
        t0 = finite_float(t0, "t0")
        p0 = single_pose(pose0, "pose0")
        g = (float(self.goal[0]), float(self.goal[1]), float(self.goal[2]))
        phases: list[tuple[str, tuple[float, float, float], float]] = []
        here = (float(p0[0]), float(p0[1]), float(p0[2]))
        want = {"forward": 1.0, "reverse": -1.0}.get(self.direction, 0.0)
        target = g
        if self.approach > 0.0:
            if want == 0.0:  # "any": the way law (19) drives toward the forward pre-dock pose
                want = _v_sign(here, _pre_dock(g, self.approach, 1.0)) or 1.0
            target = _pre_dock(g, self.approach, want)
        sign = _v_sign(here, target)
        if sign != 0.0 and want != 0.0 and sign != want:
            heading = self._turn_target(here, target, want)
            phases.append(("turn", (here[0], here[1], heading), 0.0))
            here = (here[0], here[1], heading)
            sign = want
        if sign != 0.0 or _heading_error(here, target) != 0.0:
            phases.append(("run", target, sign))
            here = target
        if self.approach > 0.0:
            phases.append(("approach", g, want))
        if not phases:
            phases.append(("run", g, 0.0))  # already docked: a run that holds still
        starts = [(float(p0[0]), float(p0[1]), float(p0[2]))]
        for _kind, goal_k, _ in phases[:-1]:
            starts.append(goal_k)
        t_min = [self._shortest(a, ph[1]) for a, ph in zip(starts, phases, strict=True)]
        weight = [self._unit_time(a, ph[1]) for a, ph in zip(starts, phases, strict=True)]
        need = sum(t_min)
        total = self.tf_nominal if self.tf_nominal is not None else need
        self.delay = 0.0
        if need > total * (1.0 + 1e-12):
            warnings.warn(
                f"tf = {total:g} s is too short for the docking phases under the limits; "
                f"stretched to {need:g} s",
                LimitWarning,
                stacklevel=2,
            )
            self.delay = need - total
            total = need
        if total <= 0.0:
            raise TBGInputError("the start is the dock pose and no tf was given")
        slack = total - need
        wsum = sum(weight)
        durations = [
            m + (slack * wk / wsum if wsum > 0 else slack / len(phases))
            for m, wk in zip(t_min, weight, strict=True)
        ]
        self.t0 = t0
        self.tf = total
        self.phases = []
        t = t0
        for (kind, goal_k, sgn), dur in zip(phases, durations, strict=True):
            self.phases.append(Phase(kind, goal_k, t, t + dur, sgn))
            t += dur
        self.phases[-1].t_end = t0 + total
        self._period = None
        self._k = 0
        self._arrived = False
        self._aligned = False
        self._align_t = 0.0
        self.fallbacks = 0
        self.limited = 0
        self._begin_phase(0, p0, continuous=True)
        for k in range(1, len(self.phases)):  # the design: each phase from the last's target
            self._begin_phase(k, np.asarray(self.phases[k - 1].goal), continuous=True)

    def finished(self, t: float) -> bool:
        """Whether the docking is over at ``t`` (s): after ``t0 + tf`` and not creeping.

        In a sampled loop (after a :meth:`sample_command`) the final alignment must be done
        too: a creep still on its way or an alignment still turning keeps it going past
        ``t0 + tf``.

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
            Before :meth:`start`.
        """
        if self.t0 is None:
            raise TBGInputError("call start(t0, pose0) before using the controller")
        last = self.phases[-1]
        return (
            t >= self.t0 + self.tf
            and (not last.creep or self._arrived)
            and (self._aligned or self._period is None)
        )

    def command(self, t: float, pose: ArrayLike) -> tuple[float, float]:
        """The composed continuous law for one pose (see :meth:`law`), plain floats.

        Scaled into the speed and wheel limits (``v_max``, ``omega_max``,
        ``wheel_speed_max``; curvature kept); no deadband.

        Parameters
        ----------
        t : float
            Time, s.
        pose : array_like, shape (3,)
            World pose (m, m, rad).

        Returns
        -------
        v, omega : float
            Linear (m/s) and angular (rad/s) speed.

        Raises
        ------
        TBGInputError
            Before :meth:`start`, or for a bad ``t`` or pose.
        """
        v, w = self(t, pose)
        return self._saturate(float(v), float(w))

    # -- the sampled loop -------------------------------------------------------------------
    def sample_command(self, t: float, pose: ArrayLike, period: float) -> tuple[float, float]:
        """The command to hold for ``period`` s from sample time ``t``: direction, approach
        and deadband enforced (module doc).

        The first call rounds the phase boundaries to whole samples of ``period``; each
        phase starts from the measured pose of its first sample.

        Parameters
        ----------
        t : float
            Sample time, s (the clock of :meth:`start`'s ``t0``).
        pose : array_like, shape (3,)
            Measured world pose of the axle centre (m, m, rad).
        period : float
            Hold time, s (> 0); the loop's sample period.

        Returns
        -------
        v, omega : float
            Linear (m/s) and angular (rad/s) speed, inside the speed and wheel limits; no
            ``0 < |v| < v_min`` before the goal is reached; ``(0, 0)`` once done.

        Raises
        ------
        TBGInputError
            Before :meth:`start`, for a ``period`` not > 0 or a bad pose.

        Warns
        -----
        LimitWarning
            At the first call, if ``period`` leaves fewer than two samples in a phase.
        """
        h = positive_float(period, "period")
        if self.t0 is None:
            raise TBGInputError("call start(t0, pose0) before using the controller")
        p = single_pose(pose, "pose")
        t = float(t)
        if self._period is None:
            self._quantise(h)
        k = self._phase_at(t)
        ph = self.phases[k]
        if k != self._k:  # a new phase: start it from the measured pose
            self._k = k
            self._begin_phase(k, p, continuous=False)
        last = k == len(self.phases) - 1
        creeping = ph.creep and not self._arrived  # a creep still on its way, past tf too
        due = self._arrived or (t >= ph.t_end - 1e-9 * h and not creeping)
        if last and due and not self._aligned:
            align = self._align(p, h)
            if align is not None:
                return align
        if t >= ph.t_end - 1e-9 * h and not (last and ph.creep and not self._arrived):
            return 0.0, 0.0
        assert ph.ctl is not None
        if ph.kind == "turn" or ph.sign == 0.0:
            q = p.copy()
            if ph.kind == "turn":
                q[0], q[1] = ph.goal[0], ph.goal[1]  # a pure turn, whatever the drift
            v, w = ph.ctl.sample_command(t, q, min(h, max(ph.t_end - t, 1e-12)))
            return self._saturate(0.0 if ph.kind == "turn" else v, w)
        if self.v_min > 0.0:
            arrived = self._arrived
            v, w = self._deadband(ph, t, p, h, last)
            if self._arrived and not arrived and not self._aligned:  # landed now: align now
                align = self._align(p, h)
                if align is not None:
                    return align
            return v, w
        v, w = ph.ctl.sample_command(t, p, min(h, ph.t_end - t))
        return self._directed(ph, v, w, p, h)

    # -- internals --------------------------------------------------------------------------
    def _align(self, p: FloatArray, h: float) -> tuple[float, float] | None:
        """At the dock position after arrival: turn on the spot (``v = 0``) onto the dock
        heading, half the error per sample (robust to a sample of actuator lag), until it is
        within ``ALIGN_TOL``; at most ``ALIGN_TIME`` s past ``tf``. None when nothing to do."""
        assert self.t0 is not None
        q = to_goal_frame(p, self.goal)
        err = wrap(float(q[2]))
        near = math.hypot(float(q[0]), float(q[1])) <= max(0.5 * self.v_min * h, ALIGN_RADIUS)
        if abs(err) <= ALIGN_TOL or not near or self._align_t >= ALIGN_TIME:
            self._aligned = abs(err) <= ALIGN_TOL or self._align_t >= ALIGN_TIME or not near
            return None
        self._align_t += h
        return self._saturate(0.0, -0.5 * err / h)

    def _deadband(
        self, ph: Phase, t: float, p: FloatArray, h: float, last: bool
    ) -> tuple[float, float]:
        x, y, th = (float(c) for c in to_goal_frame(p, np.asarray(ph.goal)))
        r = math.hypot(x, y)
        length, delta = _arc_to_goal(x, y, th, ph.sign)
        remaining = ph.t_end - t
        tol = 0.5 * self.v_min * h  # the deadband's position bound: half a step at v_min
        if ph.creep or self._creep_now(ph, t, length, h):
            ph.creep = True
            # the goal's distance ahead along the direction of travel: a robot that lags its
            # commands can coast past the goal, which the creep would then go round
            ahead = -ph.sign * (x * math.cos(th) + y * math.sin(th))
            if length <= tol or r == 0.0 or ahead <= tol:
                if last:
                    self._arrived = True
                return 0.0, 0.0
            v, w = self._creep(ph, x, y, th, length, delta, remaining, h)
            vs, ws = self._saturate(v, w)
            if (vs, ws) != (v, w) and ph.kind != "approach":
                self.limited += 1  # the arc turns faster than the limits allow: it is cut
            if 0.0 < abs(vs) < self.v_min:
                # the limits cut it below the deadband: turn on the spot by half the arc's
                # turn instead (toward its chord: the next arc is straighter); the final
                # alignment closes the heading at the goal
                return self._saturate(0.0, 0.5 * w)
            return vs, ws
        assert ph.ctl is not None
        v, w = ph.ctl.sample_command(t, p, min(h, remaining))
        v, w = self._directed(ph, v, w, p, h)
        if 0.0 < abs(v) < self.v_min:  # the start-up: scale up, curvature kept
            w *= self.v_min / abs(v)
            v = math.copysign(self.v_min, v)  # exactly v_min, not a rounding below it
        v, w = self._saturate(v, w)
        if 0.0 < abs(v) < self.v_min:  # the limits cut it below the deadband: stop
            self.fallbacks += 1
            return 0.0, 0.0
        return v, w

    def _creep(
        self,
        ph: Phase,
        x: float,
        y: float,
        th: float,
        length: float,
        delta: float,
        remaining: float,
        h: float,
    ) -> tuple[float, float]:
        """One sample of the final creep from goal-frame ``(x, y, th)`` (module doc).

        The landing is planned ``land`` s ahead: on the last whole sample at or before the
        phase's end, or sooner, as many whole samples as keep ``|v| >= 1.02 v_min`` on the
        remaining arc length ``length``; at the phase's end itself if that is the only time
        inside ``[v_min, v_max]``; behind the design, as soon as ``v_max`` and ``v_min``
        allow. Each sample runs ``h / land`` of the way. Off the straight approach the held
        arc is the sampled-data law's (:func:`~tbgcontrol.robot.sampled_law.solve_arc`):
        radius ``r (1 - h / land)``, ``alpha`` by the square of that ratio; the sample
        before the last aims at ``alpha = 0`` and the last drives the circle arc into the
        goal, which lands with the goal heading. On the straight approach the dock heading
        is held by feedback and the last step lands straight in.
        """
        n = math.floor(remaining / h + 1e-9)  # whole samples left before the phase's end
        fit = math.floor(length / (self.v_min * h * (1.0 + _CREEP_MARGIN)))
        lim = self.limits
        v_cap = lim.v_max if lim is not None and lim.v_max is not None else math.inf
        # the time to the landing: on the last whole sample at or before the phase's end (or
        # sooner, at >= 1.02 v_min); else at the end itself (a loop that samples there, as
        # the phases assume); else (behind) as soon as v_max allows
        land = min(n, fit) * h if n >= 1 else 0.0
        # the end itself when the whole samples give one step or none (the sample before
        # the last aims at the goal heading: two steps land with it), if that leaves a last
        # step of half a sample at least (a shorter one must turn the last arc in too short
        # a time), or when they need more than v_max
        few = land <= h * (1.0 + 1e-9)
        fast = land > 0.0 and length / land > v_cap
        fits = remaining > land and self.v_min <= length / remaining <= v_cap
        if (few or fast) and fits and (fast or n < 1 or remaining - n * h >= 0.5 * h):
            land = remaining
        elif n < 1 and land == 0.0:  # behind, past the end: at v_min (v_max if need be)
            land = max(fit, math.ceil(length / (v_cap * h))) * h
        elif fast:  # behind: as soon as v_max allows
            land = math.ceil(length / (v_cap * h)) * h
        sign = ph.sign
        if land <= h * (1.0 + 1e-9):  # the last step: land (shorter than one at v_min: v_min or 0)
            speed = length / (land if land > 0.0 else h)
            if speed < self.v_min:
                speed = self.v_min if length >= 0.5 * self.v_min * h else 0.0
            v = sign * speed
            if ph.kind == "approach":  # straight in: the heading matters, not 0.1 mm
                return v, self._cap_turn(v, -wrap(th) / max(0.1, FEEDBACK_PERIODS * h))
            return v, (2.0 * delta * speed / length if speed > 0.0 else 0.0)
        speed = length / land
        if ph.kind == "approach":  # the dock heading held, at the creep speed
            v = sign * speed
            return v, self._cap_turn(v, -wrap(th) / max(0.1, FEEDBACK_PERIODS * h))
        rho = 1.0 - h / land
        alpha = wrap(th - 2.0 * math.atan2(y, x))  # 0 on the circles into the goal heading
        a_t = 0.0 if land <= 2.0 * h * (1.0 + 1e-9) else alpha * rho * rho
        v, w, status = solve_arc(x, y, th, -h / land, a_t, h, math.log(rho), sign)
        if status == FAILED or v * sign <= 0.0:  # no arc: law (19)'s curvature, as it is
            v19, w19 = law19_scalar(-1.0, x, y, th)
            v = sign * speed
            w = w19 * speed / abs(v19) if v19 != 0.0 else 0.0
        elif abs(v) < self.v_min:  # the length estimate was short: same arc, at v_min
            w *= self.v_min / abs(v)
            v = math.copysign(self.v_min, v)
        return v, w

    def _creep_now(self, ph: Phase, t: float, length: float, h: float) -> bool:
        """Whether the speed that finishes on time would fall below ``v_min`` by the next
        sample (on the design, ``L`` shrinks by ``xi(t + h) / xi(t)`` over it), or at most
        two whole samples are left (the creep lands in two steps, with the goal heading)."""
        assert ph.ctl is not None
        t_next = t + h
        if t + 3.0 * h > ph.t_end + 1e-9 * h:  # at the latest: two whole samples to land in
            return True
        tau = t - ph.t_start
        xi_now, _ = ph.ctl.clock.pair(tau)
        xi_next, _ = ph.ctl.clock.pair(tau + h)
        if xi_now <= 0.0:
            return True
        if length / (ph.t_end - t) < self.v_min and tau > 0.5 * (ph.t_end - ph.t_start):
            return True
        predicted = length * (xi_next / xi_now) / (ph.t_end - t_next)
        past_peak = tau + h > 0.5 * (ph.t_end - ph.t_start)
        return past_peak and predicted < self.v_min

    def _directed(
        self, ph: Phase, v: float, w: float, p: FloatArray, h: float
    ) -> tuple[float, float]:
        """Replace a command of the wrong sign (against the phase's direction, which for
        ``"any"`` is law (19)'s own, fixed at the start) by a turn on the spot: toward the
        target if it is farther than ``ALIGN_RADIUS``, else onto the target's heading (at
        the target a wrong-way sliver of the last arc must not turn the robot round)."""
        if ph.sign == 0.0 or v * ph.sign >= 0.0:
            return self._saturate(v, w)
        self.fallbacks += 1
        x, y, th = (float(c) for c in to_goal_frame(p, np.asarray(ph.goal)))
        if math.hypot(x, y) <= ALIGN_RADIUS:
            return self._saturate(0.0, -wrap(th) / max(0.1, FEEDBACK_PERIODS * h))
        face = math.atan2(-y, -x) if ph.sign > 0 else math.atan2(y, x)
        return self._saturate(0.0, wrap(face - th) / h)

    def _cap_turn(self, v: float, w: float) -> float:
        """``w`` capped so that ``(v, w)`` is inside the speed and wheel limits as it is
        (the creep keeps its speed ``v``; the turn yields)."""
        lim = self.limits
        if lim is None:
            return w
        cap = math.inf
        if lim.omega_max is not None:
            cap = lim.omega_max
        if lim.wheel_speed_max is not None and self.robot is not None:
            room = lim.wheel_speed_max * self.robot.wheel_radius - abs(v)
            cap = min(cap, max(room, 0.0) / (0.5 * self.robot.track))
        return max(-cap, min(cap, w))

    def _saturate(self, v: float, w: float) -> tuple[float, float]:
        lim = self.limits
        if lim is None:
            return v, w
        scale = 1.0
        if lim.v_max is not None and abs(v) > lim.v_max:
            scale = min(scale, lim.v_max / abs(v))
        if lim.omega_max is not None and abs(w) > lim.omega_max:
            scale = min(scale, lim.omega_max / abs(w))
        if lim.wheel_speed_max is not None and self.robot is not None:
            right, left = self.robot.wheel_speeds(v, w)
            peak = max(abs(float(right)), abs(float(left)))
            if peak > lim.wheel_speed_max:
                scale = min(scale, lim.wheel_speed_max / peak)
        return v * scale, w * scale

    def _phase_at(self, t: float) -> int:
        for k, ph in enumerate(self.phases):
            if t < ph.t_end - 1e-9 * (self._period or 1.0):
                return k
        return len(self.phases) - 1

    def _begin_phase(self, k: int, pose: FloatArray, continuous: bool) -> None:
        ph = self.phases[k]
        if ph.kind == "turn":
            ph.goal = (float(pose[0]), float(pose[1]), ph.goal[2])
        tf = ph.t_end - ph.t_start
        # track=False: the re-planning law, which absorbs the deadband's start-up boost (a
        # tracked reference would pull the boosted robot back, against the direction);
        # learn_slip=False: the commands the robot gets are this controller's, directed,
        # boosted and saturated, not the phase's (from those it learned a speed gain of
        # 0.998 on an exact plant, and the last sample drove the wrong way by 2e-5 m/s)
        ctl = TBGRobotController(
            max(tf, 1e-9),
            self.beta,
            ph.goal,
            robot=self.robot,
            track=False,
            learn_slip=False,
            sidestep=None,  # (its phases keep their direction of travel)
        )
        start = np.array([ph.goal[0], ph.goal[1], float(pose[2])]) if ph.kind == "turn" else pose
        ctl.start(ph.t_start, start)
        ph.ctl = ctl
        ph.creep = False

    def _quantise(self, h: float) -> None:
        """Phase boundaries on whole samples from ``t0`` (at least two per phase)."""
        assert self.t0 is not None
        self._period = h
        n_total = self.tf / h
        edges = [0]
        for ph in self.phases[:-1]:
            edges.append(max(edges[-1] + 2, round((ph.t_end - self.t0) / h)))
        if len(self.phases) > 1 and edges[-1] > n_total - 2:
            warnings.warn(
                f"a sample period of {h:g} s leaves fewer than two samples in a docking phase",
                LimitWarning,
                stacklevel=3,
            )
        for k, ph in enumerate(self.phases):
            ph.t_start = self.t0 + edges[k] * h
            if k + 1 < len(self.phases):
                ph.t_end = self.t0 + edges[k + 1] * h
        self.phases[-1].t_end = self.t0 + self.tf
        self._k = -1  # the next sample starts the phase it falls in, from the measured pose

    def _shortest(self, a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
        if self.limits is None or not _any_limit(self.limits):
            return 0.0
        if _heading_error(a, b) == 0.0 and a[:2] == b[:2]:
            return 0.0
        return self.limits.shortest_tf(a, b, self.beta, self.robot)

    def _unit_time(self, a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
        if _heading_error(a, b) == 0.0 and a[:2] == b[:2]:
            return 0.0
        return plan(a, b, self.beta, v_max=_UNIT["v_max"], omega_max=_UNIT["omega_max"]).tf

    def _turn_target(
        self, here: tuple[float, float, float], target: tuple[float, float, float], want: float
    ) -> float:
        """The heading to turn to: ``|b1| >= 1/2`` on the side of ``want``, least total time."""
        q = to_goal_frame(np.asarray(here), np.asarray(target))
        phi = math.atan2(float(q[1]), float(q[0]))
        base = phi + (math.pi if want > 0 else 0.0)
        best, best_cost = base, math.inf
        for off in _TURN_OFFSETS:
            heading_local = base + off
            heading = here[2] + wrap(heading_local + target[2] - here[2])
            turned = (here[0], here[1], heading)
            lim = self.limits if self.limits is not None and _any_limit(self.limits) else None
            if lim is not None:
                cost = self._shortest(here, turned) + self._shortest(turned, target)
                cost += 1e-9 * self._unit_time(here, turned)  # ties: the smaller turn
            else:
                cost = self._unit_time(here, turned) + self._unit_time(turned, target)
            if cost < best_cost:
                best, best_cost = heading, cost
        return best


def _any_limit(lim: Limits) -> bool:
    return any(
        getattr(lim, k) is not None
        for k in ("v_max", "omega_max", "a_max", "alpha_max", "wheel_speed_max")
    )


def _v_sign(here: tuple[float, float, float], target: tuple[float, float, float]) -> float:
    """Sign of ``v`` of law (19) from ``here`` to ``target`` (0 if at the target position)."""
    q = to_goal_frame(np.asarray(here), np.asarray(target))
    r = math.hypot(float(q[0]), float(q[1]))
    if r == 0.0:
        return 0.0
    b1 = (float(q[0]) * math.cos(float(q[2])) + float(q[1]) * math.sin(float(q[2]))) / r
    return 1.0 if b1 <= B1_TIE_TOL else -1.0  # v = r g / b1, g < 0; the tie drives forward


def _pre_dock(g: tuple[float, float, float], d: float, sign: float) -> tuple[float, float, float]:
    """The pose ``d`` m before the dock ``g`` along its heading (behind it if ``sign < 0``)."""
    back = -d if sign > 0 else d
    return (g[0] + back * math.cos(g[2]), g[1] + back * math.sin(g[2]), g[2])


def _heading_error(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    return abs(wrap(a[2] - b[2]))


def _arc_to_goal(x: float, y: float, th: float, sign: float) -> tuple[float, float]:
    """Length (m) and half-turn ``delta`` (rad) of the circle arc from goal-frame ``(x, y,
    th)`` through the origin, tangent to the heading (driven with the sign of ``sign``)."""
    r = math.hypot(x, y)
    if r == 0.0:
        return 0.0, 0.0
    heading = th if sign >= 0 else th + math.pi
    delta = wrap(math.atan2(-y, -x) - heading)
    if abs(delta) >= math.pi / 2:  # behind: the tangent circle is not a short arc; go round
        delta = math.copysign(math.pi / 2, delta)
    length = r * (delta / math.sin(delta) if abs(delta) > 1e-8 else 1.0 + delta * delta / 6.0)
    return length, delta  # the direction of motion (th, or th + pi backwards) turns by 2 delta


def _from_goal(pose: FloatArray, goal: FloatArray) -> FloatArray:
    c, s = math.cos(float(goal[2])), math.sin(float(goal[2]))
    x, y = pose[..., 0], pose[..., 1]
    return np.stack(
        [goal[0] + c * x - s * y, goal[1] + s * x + c * y, pose[..., 2] + goal[2]], axis=-1
    )


def plan_dock(
    start: ArrayLike,
    goal: ArrayLike,
    beta: float = 0.75,
    *,
    limits: Limits,
    direction: str = "any",
    approach: float = 0.0,
    robot: DifferentialDrive | None = None,
) -> tuple[float, list[tuple[str, tuple[float, float, float], float]]]:
    """The shortest feasible total time of a docking motion, and its phases.

    :func:`~tbgcontrol.plan` for a dock: ``direction`` and ``approach`` as in
    :class:`DockingController` (a wrong-way start gets its turn on the spot, an approach its
    pre-dock pose), each phase at its own shortest feasible ``tf`` under ``limits``.

    Parameters
    ----------
    start : array_like, shape (3,)
        Start pose (m, m, rad), world frame.
    goal : array_like, shape (3,)
        Dock pose (m, m, rad), world frame.
    beta : float
        TBG power parameter (dimensionless), in (0, 1).
    limits : Limits
        The robot's limits; at least one of ``v_max`` (m/s), ``omega_max`` (rad/s),
        ``a_max`` (m/s^2), ``alpha_max`` (rad/s^2) or ``wheel_speed_max`` (rad/s).
    direction : {"forward", "reverse", "any"}
        Required sign of ``v`` for the whole motion (``"any"``: what law (19) gives).
    approach : float
        Length of the straight final approach along the goal heading, m (0: none).
    robot : DifferentialDrive, optional
        Wheel geometry, m (needed for ``wheel_speed_max``).

    Returns
    -------
    tf : float
        Shortest total time, s.
    phases : list of (kind, target pose, duration [s])
        ``kind`` in ``"turn"``, ``"run"``, ``"approach"``; the target pose in (m, m, rad),
        world frame (for a turn: the start position and the heading turned to).

    Raises
    ------
    TBGInputError
        For what :class:`DockingController` refuses (no limit among those above, an
        unknown ``direction``, ...), a bad start, a start at the dock pose (nothing to
        plan), or a phase :func:`~tbgcontrol.plan` cannot plan under ``limits``.
    """
    ctl = DockingController(
        None, beta, goal, direction=direction, approach=approach, limits=limits, robot=robot
    )
    ctl.start(0.0, start)
    return ctl.tf, [(p.kind, p.goal, p.t_end - p.t_start) for p in ctl.phases]


__all__ = ["DIRECTIONS", "DockingController", "Phase", "plan_dock"]
