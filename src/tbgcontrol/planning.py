"""The shortest feasible ``tf`` under speed, acceleration and wheel limits: :func:`plan`.

For a fixed start, goal and ``beta`` the path of law (19) does not depend on ``tf``; only
its timing does, and it scales: speeds go as ``1/tf``, accelerations as ``1/tf^2``. So one
run at ``tf = 1 s`` gives every peak, and each limit gives a lower bound on ``tf``:

    tf >= P_v / v_max,   tf >= P_omega / omega_max,   tf >= sqrt(P_a / a_max),
    tf >= sqrt(P_alpha / alpha_max),   tf >= P_wheel / wheel_speed_max,

with ``P_*`` the peaks at ``tf = 1``. The shortest feasible ``tf`` is the largest bound; the
limit that gives it *binds*: the run at that ``tf`` reaches it, and no other is exceeded.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._validate import FloatArray, open_unit, positive_float, single_pose
from .controllers import TBGController
from .errors import TBGInputError
from .robot import DifferentialDrive
from .simulation import simulate
from .timebase import TimeBaseGenerator

#: Samples of the reference run at tf = 1 s (peaks refined by a parabola through the top 3).
N_SAMPLES = 20001


@dataclass(frozen=True)
class Peaks:
    """Peaks of one run: ``v`` (m/s), ``omega`` (rad/s), ``accel`` (m/s^2),
    ``alpha`` (angular acceleration, rad/s^2), ``wheel`` (rad/s; NaN without a wheel model)."""

    v: float
    omega: float
    accel: float
    alpha: float
    wheel: float

    def at(self, tf: float) -> Peaks:
        """The peaks of the same path run in ``tf`` s instead of 1 s."""
        return Peaks(
            self.v / tf, self.omega / tf, self.accel / tf**2, self.alpha / tf**2, self.wheel / tf
        )


@dataclass(frozen=True)
class Plan:
    """Result of :func:`plan`.

    Attributes
    ----------
    tf : float
        Shortest arrival time (s) that respects every limit given.
    binding : str
        Which limit sets it: ``v_max``, ``omega_max``, ``a_max``, ``alpha_max`` or
        ``wheel_speed_max``.
    bounds : dict
        The lower bound on ``tf`` (s) from each limit given.
    peaks : Peaks
        The peaks of the run at ``tf``.
    beta : float
        The TBG parameter planned for.
    """

    tf: float
    binding: str
    bounds: dict[str, float]
    peaks: Peaks
    beta: float

    def as_dict(self) -> dict[str, Any]:
        """Plain dict for JSON: ``tf``, ``binding``, ``peak_v``, ``peak_omega``, ... ."""
        p = asdict(self.peaks)
        return {
            "tf": self.tf,
            "binding": self.binding,
            "beta": self.beta,
            "peak_v": p["v"],
            "peak_omega": p["omega"],
            "peak_accel": p["accel"],
            "peak_alpha": p["alpha"],
            "peak_wheel": None if math.isnan(p["wheel"]) else p["wheel"],
            "bounds": self.bounds,
        }


def _peak(values: FloatArray) -> float:
    k = int(np.argmax(values))
    if 0 < k < values.size - 1:
        y0, y1, y2 = values[k - 1], values[k], values[k + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            return float(max(y1, y1 - 0.125 * (y2 - y0) ** 2 / den))
    return float(values[k])


def unit_peaks(
    start: ArrayLike, goal: ArrayLike, beta: float, robot: DifferentialDrive | None = None
) -> Peaks:
    """Peaks of the run of law (19) from ``start`` to ``goal`` with ``tf = 1 s``.

    Accelerations are infinite for ``beta < 1/2`` (the TBG's ``xi''`` is unbounded at 0 and tf).
    """
    ctrl = TBGController(TimeBaseGenerator(1.0, beta), goal)
    t = np.linspace(0.0, 1.0, N_SAMPLES)
    run = simulate(ctrl, start, t_eval=t)
    v, w = run.v, run.omega
    dt = t[1] - t[0]
    acc = np.abs(np.gradient(v, dt))
    ang = np.abs(np.gradient(w, dt))
    unbounded = beta < 0.5 and (np.any(v != 0) or np.any(w != 0))
    wheel = math.nan
    if robot is not None:
        right, left = robot.wheel_speeds(v, w)
        wheel = _peak(np.maximum(np.abs(right), np.abs(left)))
    return Peaks(
        v=_peak(np.abs(v)),
        omega=_peak(np.abs(w)),
        accel=math.inf if unbounded and np.any(v != 0) else _peak(acc),
        alpha=math.inf if unbounded and np.any(w != 0) else _peak(ang),
        wheel=wheel,
    )


def plan(
    start: ArrayLike,
    goal: ArrayLike = (0.0, 0.0, 0.0),
    beta: float = 0.75,
    *,
    v_max: float | None = None,
    omega_max: float | None = None,
    a_max: float | None = None,
    alpha_max: float | None = None,
    wheel_speed_max: float | None = None,
    wheel_radius: float | None = None,
    track: float | None = None,
) -> Plan:
    """The shortest ``tf`` for which the whole run of law (19) respects every given limit.

    Parameters
    ----------
    start, goal : array_like, shape (3,)
        Poses (m, m, rad), world frame.
    beta : float
        TBG power parameter in (0, 1).
    v_max : float, optional
        Largest ``|v|``, m/s.
    omega_max : float, optional
        Largest ``|omega|``, rad/s.
    a_max : float, optional
        Largest ``|dv/dt|``, m/s^2 (needs ``beta >= 1/2``: below, it is unbounded).
    alpha_max : float, optional
        Largest ``|d omega/dt|``, rad/s^2 (likewise).
    wheel_speed_max : float, optional
        Largest wheel angular speed, rad/s; needs ``wheel_radius`` and ``track`` (m).
    wheel_radius, track : float, optional
        Differential-drive geometry, m.

    Returns
    -------
    Plan

    Raises
    ------
    TBGInputError
        For no limit, a non-positive limit, a wheel limit without geometry, or an
        acceleration limit with ``beta < 1/2``.
    """
    p0 = single_pose(start, "start")
    g = single_pose(goal, "goal")
    beta = open_unit(beta, "beta")
    limits = {
        "v_max": v_max,
        "omega_max": omega_max,
        "a_max": a_max,
        "alpha_max": alpha_max,
        "wheel_speed_max": wheel_speed_max,
    }
    given = {k: positive_float(v, k) for k, v in limits.items() if v is not None}
    if not given:
        raise TBGInputError("plan needs at least one limit (v_max, omega_max, a_max, ...)")
    robot = None
    if wheel_speed_max is not None:
        if wheel_radius is None or track is None:
            raise TBGInputError("wheel_speed_max needs wheel_radius and track")
        robot = DifferentialDrive(wheel_radius, track)
    unit = unit_peaks(p0, g, beta, robot)
    peak_of = {
        "v_max": unit.v,
        "omega_max": unit.omega,
        "a_max": unit.accel,
        "alpha_max": unit.alpha,
        "wheel_speed_max": unit.wheel,
    }
    bounds: dict[str, float] = {}
    for k, lim in given.items():
        peak = peak_of[k]
        if math.isinf(peak):
            raise TBGInputError(
                f"{k}: with beta = {beta} < 1/2 the acceleration of law (19) is "
                "unbounded at t = 0 and tf; no tf respects it (use beta >= 0.5)"
            )
        bounds[k] = math.sqrt(peak / lim) if k in ("a_max", "alpha_max") else peak / lim
    binding = max(bounds, key=lambda k: bounds[k])
    tf = bounds[binding]
    if tf <= 0.0:
        raise TBGInputError("the start is the goal: nothing to plan")
    return Plan(tf=tf, binding=binding, bounds=bounds, peaks=unit.at(tf), beta=beta)
