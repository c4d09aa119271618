r"""Timed waypoint schedules: :func:`plan_schedule` visits each pose exactly at its time.

Segment ``k`` is one run of law (19) from waypoint ``k-1`` (the start for ``k = 0``) to
waypoint ``k``, started at ``t_{k-1}`` with ``tf = t_k - t_{k-1}``. Law (19) starts and ends
every run at rest (``xi' = 0`` at both ends), so the robot **stops** at each waypoint, at
its time exactly: the run's ``r = r0 xi(t)`` reaches 0 at ``tf`` and no earlier.

Why not pass through without stopping (``stop=False``): a run of law (19) starts with
``v = r0 xi'(0) / b1`` and ``omega = xi'(0) (alpha0 + 2 tan(psi0)/...)``, both zero for the TBG
(``xi'(0) = 0``). Chaining runs with a non-zero speed at a waypoint needs a time base with
``xi'(0) != 0`` whose start matches *both* the incoming ``v`` and ``omega``: two conditions
on one free number ``xi'(0)`` (the path's shape is fixed by ``(psi0, alpha0)``), which fail
in general; where they hold the arrival time is still exact, but we know no chaining that
keeps continuous velocity *and* exact arrival for every pose pair, so ``stop=False`` is not
offered.

Feasibility per segment: the shortest feasible ``tf`` of each segment under the limits
(:func:`tbgcontrol.plan`). A schedule is infeasible if some ``t_k - t_{k-1}`` is shorter;
the earliest feasible times then follow by propagation,
``t'_k = max(t_k, t'_{k-1} + tf_min_k)`` (a late segment delays the later waypoints only as
much as needed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import (
    FloatArray,
    finite_float,
    open_unit,
    pose_rows,
    positive_float,
    single_pose,
)
from ..controllers import TBGController
from ..errors import TBGInputError
from ..plant import DifferentialDrive
from ..robot.limits import Limits
from ..robot.planning import plan
from ..simulation import simulate
from ..timebase import TimeBaseGenerator


@dataclass
class Schedule:
    """Result of :func:`plan_schedule`.

    Attributes
    ----------
    start : ndarray, shape (3,)
        Start pose at ``t0``.
    waypoints : ndarray, shape (M, 3)
        Waypoint poses (m, m, rad).
    times : ndarray, shape (M,)
        The times the schedule runs with, s (the requested ones, or the earliest feasible
        ones if ``stretched``).
    requested : ndarray, shape (M,)
        The requested times, s.
    tf_min : ndarray, shape (M,)
        Shortest feasible duration of each segment, s (0 without limits).
    earliest : ndarray, shape (M,)
        Earliest feasible time of each waypoint, s (propagated).
    feasible : bool
        Whether the requested times respect every limit.
    stretched : bool
        Whether the times were moved to ``earliest``.
    beta : float
        TBG parameter.
    t0 : float
        Start time, s.
    """

    start: FloatArray
    waypoints: FloatArray
    times: FloatArray
    requested: FloatArray
    tf_min: FloatArray
    earliest: FloatArray
    feasible: bool
    stretched: bool
    beta: float
    t0: float
    binding: list[str]

    @property
    def boundaries(self) -> FloatArray:
        """``t0`` then every waypoint time, s."""
        return np.concatenate([[self.t0], self.times])

    def segment(self, k: int) -> tuple[FloatArray, FloatArray, float, float]:
        """``(from_pose, to_pose, t_start, tf)`` of segment ``k``."""
        a = self.start if k == 0 else self.waypoints[k - 1]
        t_a = self.t0 if k == 0 else float(self.times[k - 1])
        return a, self.waypoints[k], t_a, float(self.times[k]) - t_a

    def output_times(self, rate: float | None = None, dt: float | None = None) -> FloatArray:
        """Row times: every ``1/rate`` (or ``dt``) within each segment from its start, and
        every waypoint time exactly."""
        rows = [np.array([self.t0])]
        for k in range(self.times.size):
            _, _, t_a, tf = self.segment(k)
            step = 1.0 / rate if rate is not None else (dt if dt is not None else tf / 100.0)
            n = math.floor(tf / step * (1.0 + 1e-12))
            inner = t_a + step * np.arange(1, n + 1)
            inner = inner[inner < self.times[k] - 1e-9 * step]
            rows += [inner, self.times[k : k + 1]]
        return np.concatenate(rows)

    def run(self, rate: float | None = None, dt: float | None = None) -> FloatArray:
        """The schedule driven by law (19), rows ``t, x, y, theta, v, omega``.

        With ``rate`` (Hz) each segment is the sampled-data law under a zero-order hold at
        that rate, samples from the segment's start (its last sample shortened to end at the
        waypoint time); else the continuous law, rows every ``dt`` (default ``tf/100``).
        Each waypoint time has a row, with the pose the segment arrives at.

        Parameters
        ----------
        rate : float, optional
            Control rate, Hz (the sampled-data law).
        dt : float, optional
            Row spacing of the continuous law, s.

        Returns
        -------
        ndarray, shape (n, 6)
            Rows ``t [s], x [m], y [m], theta [rad], v [m/s], omega [rad/s]``.

        Raises
        ------
        TBGInputError
            For a schedule whose times violate its limits (not :attr:`feasible`, not
            :attr:`stretched`): plan it with ``stretch=True``, or at :attr:`earliest`.
        """
        if not self.feasible and not self.stretched:
            late = ", ".join(f"{t:.6g}" for t in self.earliest)
            raise TBGInputError(
                f"the schedule's times violate its limits ({', '.join(self.binding)}): the "
                f"earliest feasible waypoint times are {late} s; plan it with stretch=True"
            )
        out = [np.concatenate([[self.t0], self.start, [0.0, 0.0]])[None, :]]
        heading = float(self.start[2])
        for k in range(self.times.size):
            a, b, t_a, tf = self.segment(k)
            # keep theta continuous across segments: start each from the heading reached
            a = np.array([a[0], a[1], heading])
            ctl = TBGController(TimeBaseGenerator(tf, self.beta), b)
            if rate is not None:
                run = simulate(ctl, a, rate=positive_float(rate, "rate"))
                local = run.t
                keep = local > 0.0
                t_abs = t_a + local[keep]
                t_abs[-1] = self.times[k]  # the arrival row at the waypoint time itself
                block = np.column_stack([t_abs, run.pose[keep], run.u[keep]])
            else:
                t_abs = self.output_times(dt=dt)
                t_abs = t_abs[(t_abs > t_a) & (t_abs <= self.times[k])]
                local = np.minimum(t_abs - t_a, tf)
                local[-1] = tf
                run = simulate(ctl, a, t_eval=local)
                block = np.column_stack([t_abs, run.pose, run.u])
            # simulate takes the start heading modulo 2 pi: continue the column from here
            block[:, 3] += 2.0 * math.pi * round((heading - float(run.start[2])) / (2.0 * math.pi))
            heading = float(block[-1, 3])
            out.append(block)
        return np.vstack(out)


def plan_schedule(
    start: ArrayLike,
    waypoints: ArrayLike,
    times: ArrayLike,
    beta: float = 0.75,
    *,
    limits: Limits | None = None,
    robot: DifferentialDrive | None = None,
    t0: float = 0.0,
    stretch: bool = False,
    stop: bool = True,
) -> Schedule:
    """Plan a robot through waypoint poses at prescribed absolute times.

    Parameters
    ----------
    start : array_like, shape (3,)
        Pose at ``t0`` (m, m, rad).
    waypoints : array_like, shape (M, 3)
        Poses to reach, in order.
    times : array_like, shape (M,)
        Absolute times (s) to reach them, strictly increasing and after ``t0``.
    beta : float
        TBG parameter in (0, 1).
    limits : Limits, optional
        Speed, acceleration and wheel limits, checked per segment.
    robot : DifferentialDrive, optional
        Wheel geometry (for ``wheel_speed_max``).
    t0 : float
        Start time, s.
    stretch : bool
        If the times are infeasible, run at the earliest feasible ones instead (else the
        returned schedule has ``feasible = False`` and keeps the requested times).
    stop : bool
        Must be True: the robot stops at each waypoint (see the module docstring).

    Returns
    -------
    Schedule
    """
    if not stop:
        raise TBGInputError(
            "stop=False is not offered: law (19) starts and ends each run at rest, and no "
            "chaining keeps both a continuous velocity and the exact arrival time in general"
        )
    p0 = single_pose(start, "start")
    wp = pose_rows(waypoints, "waypoints")
    tt = np.asarray(times, dtype=np.float64).ravel()
    beta = open_unit(beta, "beta")
    t0 = finite_float(t0, "t0")
    if tt.size != wp.shape[0]:
        raise TBGInputError(f"{wp.shape[0]} waypoints but {tt.size} times")
    if tt.size == 0:
        raise TBGInputError("a schedule needs at least one waypoint")
    if not np.all(np.isfinite(tt)):
        raise TBGInputError(f"times must be finite, got {tt.tolist()}")
    prev = np.concatenate([[t0], tt[:-1]])
    bad = np.flatnonzero(tt <= prev)
    if bad.size:
        k = int(bad[0])
        raise TBGInputError(
            f"times must increase strictly from t0 = {t0:g} s: waypoint {k} at {tt[k]:g} s "
            f"is not after {prev[k]:g} s"
        )
    if limits is not None and limits.wheel_speed_max is not None and robot is None:
        raise TBGInputError("a wheel_speed_max limit needs robot=DifferentialDrive(...)")
    froms = np.vstack([p0[None, :], wp[:-1]])
    tf_min = np.zeros(tt.size)
    binding = [""] * tt.size
    for k in range(tt.size):
        if limits is None:
            continue
        tf_min[k], binding[k] = _segment_tf(froms[k], wp[k], beta, limits, robot)
    earliest = np.empty(tt.size)
    t_prev = t0
    for k in range(tt.size):
        earliest[k] = max(tt[k], t_prev + tf_min[k])
        t_prev = earliest[k]
    feasible = bool(np.all(earliest <= tt))
    stretched = stretch and not feasible
    return Schedule(
        start=p0,
        waypoints=wp,
        times=earliest if stretched else tt.copy(),
        requested=tt.copy(),
        tf_min=tf_min,
        earliest=earliest,
        feasible=feasible,
        stretched=stretched,
        beta=beta,
        t0=t0,
        binding=binding,
    )


def _segment_tf(
    a: FloatArray, b: FloatArray, beta: float, limits: Limits, robot: DifferentialDrive | None
) -> tuple[float, str]:
    """Shortest feasible tf of one segment and its binding limit ("" if it does not move)."""
    kw: dict[str, Any] = {
        k: getattr(limits, k)
        for k in ("v_max", "omega_max", "a_max", "alpha_max", "wheel_speed_max")
        if getattr(limits, k) is not None
    }
    if not kw:
        return 0.0, ""
    if robot is not None:
        kw.update(wheel_radius=robot.wheel_radius, track=robot.track)
    # the same pose (heading up to whole turns): nothing moves
    if a[0] == b[0] and a[1] == b[1] and math.remainder(a[2] - b[2], 2 * math.pi) == 0.0:
        return 0.0, ""
    try:
        p = plan(a, b, beta, **kw)
    except TBGInputError as exc:
        raise TBGInputError(f"segment to waypoint ({b[0]:g}, {b[1]:g}, {b[2]:g}): {exc}") from None
    return p.tf, p.binding
