"""The TBG law for a real robot's control loop: plain floats, a fast clock, a sampled-data law.

:class:`TBGRobotController` is what a loop drives: ``start(t0, pose0)`` once, then
``command(t, pose)`` (or ``wheel_speeds(t, pose)``) every tick, until ``finished(t)``.

Two laws:

* ``command`` is law (19) itself, evaluated with :class:`~tbgcontrol.clock.FastClock`.
* ``sample_command`` is its **sampled-data** version for a zero-order hold of period ``h``:
  the constant ``(v, omega)`` whose arc, driven for ``h``, ends where the continuous design
  puts the next sample, ``r(t_k+1) = r(t_k) xi(t_k+1)/xi(t_k)`` and the same for ``alpha``.
  So at the samples ``r = r0 xi`` and ``alpha = alpha0 xi`` hold exactly (as feedback: each
  sample starts from the measured pose). The last two samples finish exactly: the one before
  last aims at ``alpha = 0`` (the circle family), and the last one drives the arc of that
  circle into the goal, which arrives with the goal heading. Holding law (19) instead (the
  *naive* sampled law) leaves heading errors of radians at ``tf``, because the gain
  ``xi'/xi`` grows without bound.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

from numpy.typing import ArrayLike

from .._validate import FloatArray, finite_float, nonnegative_float, positive_float
from ..clock import FastClock
from ..controllers.base import Controller, register
from ..errors import TBGInputError
from ..geometry import wrap
from ..law import B1_FLOOR, law19, law19_scalar
from ..plant import DifferentialDrive, arc
from ..timebase import TimeBaseGenerator
from .limits import Limits, LimitWarning

__all__ = ["LimitWarning", "TBGRobotController"]


@register
class TBGRobotController(Controller):
    """Law (19) for a control loop: ``start``, then ``command`` each tick, plain floats.

    Parameters
    ----------
    tf : float
        Duration of the run, s.
    beta : float
        TBG power parameter in (0, 1).
    goal : array_like, shape (3,)
        Goal pose (m, m, rad), world frame.
    robot : DifferentialDrive, optional
        Wheel geometry for :meth:`wheel_speeds`.
    b1_floor : float
        As in :class:`~tbgcontrol.controllers.TBGController`.
    limits : Limits, optional
        Speed, acceleration and wheel limits. At :meth:`start`, a ``tf`` too short for
        them is stretched to the shortest feasible one (a :class:`LimitWarning` says so and
        :attr:`delay` holds the arrival delay, s); each command is then scaled down, ``v``
        and ``omega`` together (the path's curvature kept), if it still exceeds a limit.
    noise : (float, float), optional
        Standard deviations of the pose measurement, ``(sigma_xy [m], sigma_theta [rad])``.
        Enables the noise-robust terminal phase of :meth:`sample_command`: measurements are
        blended into a dead-reckoned estimate (gain ``filter_gain``) and, once the designed
        distance ``r0 xi(t)`` falls below ``terminal_factor * sigma_xy``, the run is finished
        on the estimate alone, since measurements there are mostly noise and law (19) would
        amplify them without bound.
    filter_gain : float
        Weight of a new measurement in the estimate, in (0, 1]. Default 0.2.
    terminal_factor : float
        Where the terminal phase starts, in units of ``sigma_xy``. Default 30.
    retrigger : (float, float), optional
        ``(position [m], heading [rad])`` tolerances: after ``tf``, a pose pushed farther than
        either from the goal starts a new run (its ``tf`` from :func:`~tbgcontrol.planning.plan`
        with ``limits``, else the original ``tf``).

    Notes
    -----
    The pose is that of the axle centre (the unicycle's point), world frame.

    Examples
    --------
    >>> ctl = TBGRobotController(tf=2.0, beta=0.75)
    >>> ctl.start(0.0, (1.0, 1.0, 0.0))
    >>> v, w = ctl.command(0.5, (1.0, 1.0, 0.0))
    >>> type(v).__name__
    'float'
    """

    name = "tbg-robot"
    reference = "Tsuji, Morasso, Kaneko, ICRA 1995, law (19), exact sampled-data form"

    def __init__(
        self,
        tf: float,
        beta: float,
        goal: ArrayLike = (0.0, 0.0, 0.0),
        robot: DifferentialDrive | None = None,
        b1_floor: float = B1_FLOOR,
        limits: Limits | None = None,
        noise: tuple[float, float] | None = None,
        filter_gain: float = 0.2,
        terminal_factor: float = 30.0,
        retrigger: tuple[float, float] | None = None,
    ) -> None:
        self.clock = FastClock(tf, beta)
        self.tf = self.clock.tf
        self.tf_nominal = self.tf
        self.beta = self.clock.beta
        self.limits = limits
        if limits is not None and limits.wheel_speed_max is not None and robot is None:
            raise TBGInputError("a wheel_speed_max limit needs robot=DifferentialDrive(...)")
        if noise is not None:
            noise = (
                nonnegative_float(noise[0], "sigma_xy"),
                nonnegative_float(noise[1], "sigma_theta"),
            )
        self.noise = noise
        self.filter_gain = finite_float(filter_gain, "filter_gain")
        if not 0.0 < self.filter_gain <= 1.0:
            raise TBGInputError(f"filter_gain must lie in (0, 1], got {filter_gain!r}")
        self.terminal_factor = positive_float(terminal_factor, "terminal_factor")
        if retrigger is not None:
            retrigger = (
                positive_float(retrigger[0], "retrigger position tolerance"),
                positive_float(retrigger[1], "retrigger heading tolerance"),
            )
        self.retrigger = retrigger
        self.delay = 0.0
        self.runs = 0
        self._est: tuple[float, float, float] | None = None
        self._last: tuple[float, float, float] | None = None  # (t, v, omega) held
        self._terminal = False
        super().__init__(goal)
        g = self.goal
        self._goal = (float(g[0]), float(g[1]), float(g[2]))
        self._c, self._s = math.cos(self._goal[2]), math.sin(self._goal[2])
        self.robot = robot
        self.b1_floor = positive_float(b1_floor, "b1_floor")
        self.t0: float | None = None
        self.r0 = math.nan
        self.alpha0 = math.nan

    # -- frames --------------------------------------------------------------------------
    def _local(self, pose: ArrayLike) -> tuple[float, float, float]:
        try:
            px, py, pth = pose  # type: ignore[misc,str-unpack]
            x, y, th = float(px), float(py), float(pth)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise TBGInputError(f"pose must be three numbers (x, y, theta), got {pose!r}") from None
        if (x - x) + (y - y) + (th - th) != 0.0:  # one test for NaN or inf in any
            raise TBGInputError(f"pose must be finite, got {(x, y, th)!r}")
        dx, dy = x - self._goal[0], y - self._goal[1]
        return self._c * dx + self._s * dy, -self._s * dx + self._c * dy, th - self._goal[2]

    # -- the Controller protocol ---------------------------------------------------------
    @property
    def timebase(self) -> TimeBaseGenerator:
        """The time base of the current run (its ``tf`` may have been stretched)."""
        return TimeBaseGenerator(self.tf, self.beta)

    @property
    def params(self) -> dict[str, Any]:
        return {"tf": self.tf, "beta": self.beta}

    def law(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Law (19), vectorised, ``t`` in s since :meth:`start` (0 before it)."""
        t0 = 0.0 if self.t0 is None else self.t0
        return law19(self.timebase.gain(t - t0), pose, self.b1_floor)

    def start(self, t0: float, pose0: ArrayLike, tf: float | None = None) -> None:
        """Start a run at time ``t0`` (s) from ``pose0``: fixes the clock, ``r0`` and ``alpha0``.

        With ``limits``, a ``tf`` shorter than the shortest feasible one is stretched to it
        (warning; :attr:`delay` is the arrival delay in s). ``tf`` overrides the run's length.
        """
        if not math.isfinite(float(t0)):
            raise TBGInputError(f"t0 must be finite, got {t0!r}")
        x, y, th = self._local(pose0)
        want = self.tf_nominal if tf is None else positive_float(tf, "tf")
        self.delay = 0.0
        if self.limits is not None and (math.hypot(x, y) > 0.0 or wrap(th) != 0.0):
            feasible = self.limits.shortest_tf(pose0, self._goal, self.beta, self.robot)
            if feasible > want:
                warnings.warn(
                    f"tf = {want:g} s violates the limits; stretched to {feasible:g} s "
                    f"(arrival {feasible - want:g} s later)",
                    LimitWarning,
                    stacklevel=2,
                )
                self.delay = feasible - want
                want = feasible
        self._begin(float(t0), x, y, th, want)

    def _begin(self, t0: float, x: float, y: float, th: float, tf: float) -> None:
        """Start the clock at ``t0`` for a run of ``tf`` s from goal-frame ``(x, y, th)``."""
        if tf != self.tf:
            self.clock = FastClock(tf, self.beta)
            self.tf = tf
        self.t0 = t0
        self.r0 = math.hypot(x, y)
        self.alpha0 = wrap(th - 2.0 * math.atan2(y, x)) if self.r0 > 0 else wrap(th)
        self._est = None
        self._last = None
        self._terminal = False
        self.runs += 1

    def elapsed(self, t: float) -> float:
        """Seconds since :meth:`start`."""
        if self.t0 is None:
            raise TBGInputError("call start(t0, pose0) before using the controller")
        return float(t) - self.t0

    def finished(self, t: float) -> bool:
        """Whether the run is over (``t >= t0 + tf``)."""
        return self.elapsed(t) >= self.tf

    # -- law (19) ------------------------------------------------------------------------
    def command(self, t: float, pose: ArrayLike) -> tuple[float, float]:
        """``(v [m/s], omega [rad/s])`` of law (19) at time ``t`` (s) for world ``pose``.

        With ``limits``, scaled into them like :meth:`sample_command` (curvature kept).
        """
        tau = self.elapsed(t)
        x, y, th = self._local(pose)
        v, w = self._law_local(tau, x, y, th)
        if self.limits is not None:
            return self._saturate(v, w)
        return v, w

    def wheel_speeds(self, t: float, pose: ArrayLike) -> tuple[float, float]:
        """``(right, left)`` wheel angular speeds (rad/s) for :meth:`command`."""
        if self.robot is None:
            raise TBGInputError("wheel_speeds needs a DifferentialDrive (robot=...)")
        v, w = self.command(t, pose)
        right, left = self.robot.wheel_speeds(v, w)
        return float(right), float(left)

    # -- the sampled-data law ------------------------------------------------------------
    def sample_command(self, t: float, pose: ArrayLike, period: float) -> tuple[float, float]:
        """Constant ``(v, omega)`` to hold for ``period`` s so the next sample is on the design.

        Parameters
        ----------
        t : float
            Sample time, s.
        pose : array_like
            Measured world pose at ``t``.
        period : float
            Hold time, s (the last sample of the run may be shorter: ``t0 + tf - t``).
        """
        h = positive_float(period, "period")
        tau = self.elapsed(t)
        if tau >= self.tf - 1e-12 * self.tf:
            if self.retrigger is not None and self._pushed(pose):
                self._restart(float(t), pose, h)
                tau = 0.0
            else:
                self._last = (float(t), 0.0, 0.0)
                return 0.0, 0.0
        x, y, th = self._estimate(float(t), pose, tau)
        v, w = self._sample_law(tau, x, y, th, h)
        v, w = self._saturate(v, w)
        self._last = (float(t), v, w)
        return v, w

    def _restart(self, t: float, pose: ArrayLike, h: float) -> None:
        """A new run from a pushed pose, its ``tf`` a whole number of samples.

        ``tf`` is the shortest feasible one under ``limits`` (else the nominal ``tf``),
        rounded up to a multiple of the period so the run ends on a sample.
        """
        want = self.tf_nominal
        if self.limits is not None:
            feasible = self.limits.shortest_tf(pose, self._goal, self.beta, self.robot)
            if feasible > 0.0:
                want = feasible
        n = max(2, math.ceil(want / h * (1.0 - 1e-12)))
        self.delay = 0.0
        self._begin(t, *self._local(pose), n * h)

    def _pushed(self, pose: ArrayLike) -> bool:
        assert self.retrigger is not None
        x, y, th = self._local(pose)
        return math.hypot(x, y) > self.retrigger[0] or abs(wrap(th)) > self.retrigger[1]

    def _estimate(self, t: float, pose: ArrayLike, tau: float) -> tuple[float, float, float]:
        """The pose the law uses: the measurement, or (with ``noise``) the filtered estimate."""
        m = self._local(pose)
        if self.noise is None:
            return m
        if self._est is None or self._last is None:
            est = m
        else:
            t_prev, v, w = self._last
            pred = arc(*self._est, v, w, t - t_prev)
            if self._terminal:
                est = pred
            else:
                k = self.filter_gain
                est = (
                    pred[0] + k * (m[0] - pred[0]),
                    pred[1] + k * (m[1] - pred[1]),
                    pred[2] + k * wrap(m[2] - pred[2]),
                )
        xi, _ = self.clock.pair(max(tau, 0.0))
        if self.r0 * xi < self.terminal_factor * self.noise[0]:
            self._terminal = True
        self._est = est
        return est

    def _saturate(self, v: float, w: float) -> tuple[float, float]:
        """Scale ``(v, omega)`` together into the speed and wheel limits (curvature kept)."""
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

    def _sample_law(
        self, tau: float, x: float, y: float, th: float, h: float
    ) -> tuple[float, float]:
        """The sampled-data law in the goal frame at ``tau`` s into the run."""
        tau = max(tau, 0.0)
        t_next = min(tau + h, self.tf)
        h_eff = t_next - tau
        r = math.hypot(x, y)
        if t_next >= self.tf * (1.0 - 1e-12):
            return self._final_arc(x, y, th, r, h_eff)
        xi_now, _ = self.clock.pair(tau)
        xi_next, _ = self.clock.pair(t_next)
        ratio = xi_next / xi_now
        alpha = wrap(th - 2.0 * math.atan2(y, x)) if r > 0 else wrap(th)
        last_but_one = t_next + h >= self.tf * (1.0 - 1e-12)
        r_target = r * ratio
        a_target = 0.0 if last_but_one else alpha * ratio
        if r == 0.0:  # turn on the spot
            return 0.0, (a_target - alpha) / h_eff
        return self._solve_arc(x, y, th, r_target, a_target, h_eff, tau, t_next)

    def _final_arc(self, x: float, y: float, th: float, r: float, h: float) -> tuple[float, float]:
        """The arc from the pose through the goal: the circle family's arc if alpha = 0."""
        if r == 0.0:
            return 0.0, -wrap(th) / h
        chi = math.atan2(-y, -x)
        delta = wrap(chi - th)
        sign = 1.0
        if abs(delta) > math.pi / 2:  # the goal is behind: back along the circle
            delta = wrap(chi - th - math.pi)
            sign = -1.0
        length = r * (delta / math.sin(delta) if abs(delta) > 1e-8 else 1.0 + delta * delta / 6.0)
        return sign * length / h, 2.0 * delta / h

    def _solve_arc(
        self,
        x: float,
        y: float,
        th: float,
        r_t: float,
        a_t: float,
        h: float,
        tau: float,
        t_next: float,
    ) -> tuple[float, float]:
        """Newton on (v, omega) so the arc ends at r = r_t and alpha = a_t."""
        v, w = self._continuous_guess(x, y, th, tau, t_next)

        def residual(v_: float, w_: float) -> tuple[float, float]:
            x1, y1, th1 = arc(x, y, th, v_, w_, h)
            return math.hypot(x1, y1) - r_t, wrap(th1 - 2.0 * math.atan2(y1, x1) - a_t)

        scale_v = max(abs(v), r_t / h, 1e-12)
        scale_w = max(abs(w), 1.0 / h)
        for _ in range(30):
            f1, f2 = residual(v, w)
            if abs(f1) <= 1e-14 * max(r_t, 1e-300) + 1e-300 and abs(f2) <= 1e-15:
                break
            dv, dw = 1e-7 * scale_v, 1e-7 * scale_w
            a1, a2 = residual(v + dv, w)
            c1, c2 = residual(v, w + dw)
            j11, j21 = (a1 - f1) / dv, (a2 - f2) / dv
            j12, j22 = (c1 - f1) / dw, (c2 - f2) / dw
            det = j11 * j22 - j12 * j21
            if det == 0.0 or not math.isfinite(det):
                break
            v -= (f1 * j22 - f2 * j12) / det
            w -= (j11 * f2 - j21 * f1) / det
        return v, w

    def _continuous_guess(
        self, x: float, y: float, th: float, tau: float, t_next: float
    ) -> tuple[float, float]:
        """Mean (v, omega) of law (19) over the sample, from a few RK4 steps in time."""
        n = 8
        dt = (t_next - tau) / n
        px, py, pth = x, y, th
        dist = 0.0
        for k in range(n):
            t = tau + k * dt
            p = (px, py, pth)
            k1 = self._rate(t, p)
            k2 = self._rate(t + dt / 2, _add(p, k1, dt / 2))
            k3 = self._rate(t + dt / 2, _add(p, k2, dt / 2))
            k4 = self._rate(t + dt, _add(p, k3, dt))
            nx, ny, nth = (
                p[i] + dt / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(3)
            )
            dist += k1[3] * dt
            px, py, pth = nx, ny, nth
        dth = pth - th
        chord = math.hypot(px - x, py - y)
        half = 0.5 * dth
        sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
        h = t_next - tau
        sign = 1.0 if dist >= 0 else -1.0
        return sign * chord / max(sinc, 1e-6) / h, dth / h

    def _rate(self, t: float, p: tuple[float, float, float]) -> tuple[float, float, float, float]:
        x, y, th = p
        v, w = self._law_local(t, x, y, th)
        return v * math.cos(th), v * math.sin(th), w, v

    def _law_local(self, tau: float, x: float, y: float, th: float) -> tuple[float, float]:
        """Law (19) in the goal frame, ``tau`` s into the run ((0, 0) outside it)."""
        if tau <= 0.0 or tau >= self.tf:
            return 0.0, 0.0
        return law19_scalar(self.clock.gain(tau), x, y, th, self.b1_floor)


def _add(
    p: tuple[float, float, float], k: tuple[float, ...], h: float
) -> tuple[float, float, float]:
    return p[0] + h * k[0], p[1] + h * k[1], p[2] + h * k[2]
