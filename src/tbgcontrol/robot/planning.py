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
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import FloatArray, open_unit, positive_float, single_pose
from ..errors import TBGInputError
from ..geometry import B1_TIE_TOL, reduced_start, to_goal_frame
from ..law import integrate_path, psi_of, reduced_rates
from ..plant import DifferentialDrive
from ..timebase import TF_MAX, TF_MIN, beta_constant, profile

if TYPE_CHECKING:
    from ..analysis.atlas import Atlas

#: Smallest ``|b1|`` at the start for which an atlas look-up of the peaks is within 1%.
LOOKUP_MIN_B1 = 0.1
#: Fewest points per axis of an atlas whose look-up is within 1% (there): at beta = 0.75,
#: over 300 random starts, the worst relative error of the peak turn rate was 3.2% at 64,
#: 1.1% at 128 and 0.3% at 256 points (and 100% at 32: the field's logarithm is not
#: bilinear across a cell that wide); a coarser atlas is not looked up, the run is integrated.
LOOKUP_MIN_RES = 256


@dataclass(frozen=True)
class Peaks:
    """Peaks of one run: ``v`` (m/s), ``omega`` (rad/s), ``accel`` (m/s^2),
    ``alpha`` (angular acceleration, rad/s^2), ``wheel`` (rad/s; NaN without a wheel model),
    ``lateral`` (centripetal acceleration ``|v omega|``, m/s^2), ``wheel_accel`` (wheel
    angular acceleration, rad/s^2; NaN without a wheel model)."""

    v: float
    omega: float
    accel: float
    alpha: float
    wheel: float
    lateral: float = math.nan
    wheel_accel: float = math.nan

    def at(self, tf: float) -> Peaks:
        """The peaks of the same path run in ``tf`` s instead of 1 s.

        Parameters
        ----------
        tf : float
            Duration of the run, s (> 0).

        Returns
        -------
        Peaks
            Speeds (``v`` m/s, ``omega`` and ``wheel`` rad/s) divided by ``tf``,
            accelerations (``accel`` and ``lateral`` m/s^2, ``alpha`` and ``wheel_accel``
            rad/s^2) by ``tf**2``; NaN and inf stay so.
        """
        # (x / tf) / tf, not x / tf**2: tf**2 under- or overflows for tf = 1e-300 or 1e200
        return Peaks(
            self.v / tf,
            self.omega / tf,
            self.accel / tf / tf,
            self.alpha / tf / tf,
            self.wheel / tf,
            self.lateral / tf / tf,
            self.wheel_accel / tf / tf,
        )


@dataclass(frozen=True)
class Plan:
    """Result of :func:`plan`.

    Attributes
    ----------
    tf : float
        Shortest arrival time (s) that respects every limit given.
    binding : str
        Which limit sets it: ``v_max``, ``omega_max``, ``a_max``, ``alpha_max``,
        ``wheel_speed_max``, ``lateral_accel_max`` or ``wheel_accel_max``.
    bounds : dict
        The lower bound on ``tf`` (s) from each limit given.
    peaks : Peaks
        The peaks of the run at ``tf``.
    beta : float
        The TBG parameter planned for.
    method : str
        ``"integrated"`` (the run integrated in reduced coordinates) or ``"atlas"`` (peaks
        looked up in an atlas; then ``peaks.alpha`` and ``peaks.wheel`` are NaN).
    """

    tf: float
    binding: str
    bounds: dict[str, float]
    peaks: Peaks
    beta: float
    method: str = "integrated"

    def as_dict(self) -> dict[str, Any]:
        """Plain dict for JSON: ``tf``, ``binding``, ``peak_v``, ``peak_omega``, ... .

        Returns
        -------
        dict
            ``tf`` (s), ``binding``, ``beta``, ``method``, the peaks ``peak_v`` (m/s),
            ``peak_omega`` (rad/s), ``peak_accel`` (m/s^2), ``peak_alpha`` (rad/s^2),
            ``peak_wheel`` (rad/s), ``peak_lateral`` (m/s^2), ``peak_wheel_accel``
            (rad/s^2), each None where NaN (not computed) or inf (unbounded), and
            ``bounds`` (s).
        """
        # JSON has no NaN or inf: null is "not computed" (NaN) or "unbounded" (inf)
        p = {k: v if math.isfinite(v) else None for k, v in asdict(self.peaks).items()}
        return {
            "tf": self.tf,
            "binding": self.binding,
            "beta": self.beta,
            "method": self.method,
            "peak_v": p["v"],
            "peak_omega": p["omega"],
            "peak_accel": p["accel"],
            "peak_alpha": p["alpha"],
            "peak_wheel": p["wheel"],
            "peak_lateral": p["lateral"],
            "peak_wheel_accel": p["wheel_accel"],
            "bounds": self.bounds,
        }


def _peak(values: FloatArray) -> float:
    k = int(np.argmax(values))
    top = float(values[k])
    if 0 < k < values.size - 1 and 0.0 < top < math.inf:
        # the parabola through the top sample and its neighbours, relative to the top (the
        # peaks scale with r0: squares of 1e200 or 1e-300 would over- or underflow)
        y0, y2 = float(values[k - 1]) / top, float(values[k + 1]) / top
        den = y0 - 2.0 + y2
        if den < 0:
            return top * max(1.0, 1.0 - 0.125 * (y2 - y0) ** 2 / den)
    return top


def s_samples() -> FloatArray:
    """Where :func:`unit_peaks` samples a run, in ``s = ln xi`` (descending from 0 to -40).

    Log-spaced near ``s = 0`` (a start near the singular set ``b1 = 0`` changes there on the
    scale ``b1(0)^2``), dense in ``w`` with ``s = -10 w^2`` where the peaks of speed lie,
    then linear to ``s = -40`` (``xi = 4e-18``), where accelerations may peak for ``beta``
    near 1/2.

    Returns
    -------
    ndarray
        The samples of ``s`` (dimensionless), read-only, strictly descending.
    """
    return _S_SAMPLES


def _s_samples() -> FloatArray:
    w = np.linspace(0.0, 1.0, 2001)[1:]
    s = np.concatenate(
        [-np.logspace(-16.0, -6.0, 121), -10.0 * w**2, np.linspace(-10.0, -40.0, 301)[1:]]
    )
    out: FloatArray = np.unique(s)[::-1].copy()
    out.setflags(write=False)
    return out


_S_SAMPLES = _s_samples()


def unit_peaks(
    start: ArrayLike, goal: ArrayLike, beta: float, robot: DifferentialDrive | None = None
) -> Peaks:
    """Peaks of the run of law (19) from ``start`` to ``goal`` with ``tf = 1 s``.

    The run is integrated in the reduced coordinates of :mod:`tbgcontrol.law`
    (:func:`~tbgcontrol.law.integrate_path`: the path depends on ``(psi0, alpha0)`` alone);
    speeds and accelerations are the closed forms of :func:`~tbgcontrol.law.reduced_rates`
    sampled on :func:`s_samples` and refined by a parabola (about 1 ms, no finite
    differences in time).

    Accelerations are infinite for ``beta < 1/2`` (the TBG's ``xi''`` is unbounded at 0 and
    tf). From an exactly singular start (``b1 = 0``) the speeds are infinite for
    ``beta < 1/2`` and the accelerations for ``beta < 3/4``.

    Parameters
    ----------
    start, goal : array_like, shape (3,)
        One start and one goal pose (m, m, rad), world frame.
    beta : float
        TBG power parameter (dimensionless), in (0, 1).
    robot : DifferentialDrive, optional
        Wheel radius and track (m), for the wheel peaks.

    Returns
    -------
    Peaks
        The peaks at ``tf = 1 s`` (:meth:`Peaks.at` scales them to another ``tf``): ``v``
        (m/s), ``omega`` (rad/s), ``accel`` and ``lateral`` (m/s^2), ``alpha`` (rad/s^2),
        ``wheel`` (rad/s) and ``wheel_accel`` (rad/s^2), the last two NaN without
        ``robot``.

    Raises
    ------
    TBGInputError
        For a bad pose or ``beta``, or a start so far from the goal that its speeds overflow
        the float range.
    """
    p0, g0 = single_pose(start, "start"), single_pose(goal, "goal")
    r0, _, psi0, a0 = _reduced(p0, g0)
    beta = open_unit(beta, "beta")
    s = s_samples()
    if r0 == 0.0:  # turn on the spot: omega = alpha0 xi'
        bell, g, shape = profile(s, beta)  # |xi'|, xi'/xi at tf = 1, d ln(bell)/ds
        v = vh = np.zeros_like(s)
        dv = dvh = np.zeros_like(s)
        w = -a0 * bell
        dw = g * w * shape
    else:
        psi_p, a_p = psi0, a0
        if abs(math.cos(psi0)) <= B1_TIE_TOL and abs(abs(a0) - math.pi) <= 1e-9:
            psi_p, a_p = _tie_neighbour(p0, g0)
        path = integrate_path(psi_p, a_p, rtol=1e-10, h_max=0.04)
        u = path.u_at(s)
        c = np.cos(psi_of(u, path.c_sign))
        vh, w, dvh, dw = reduced_rates(s, u, c, a0, beta)
        with np.errstate(over="ignore"):  # a start too far out: refused just below
            v, dv = r0 * vh, r0 * dvh
    with np.errstate(over="ignore", invalid="ignore"):
        lateral = v * w
        wheels = None if robot is None else (*robot.wheel_speeds(v, w), *robot.wheel_speeds(dv, dw))
    unit = np.isfinite(vh) & np.isfinite(dvh) & np.isfinite(w) & np.isfinite(dw)
    _refuse_overflow(r0, unit, (v, dv, lateral, *(wheels or ())))
    # From b1 = 0 exactly, b1 ~ sqrt(2 |s|) at first: speeds ~ |s|^(beta - 1/2) and
    # accelerations ~ |s|^(2 beta - 3/2), unbounded below beta = 1/2 and 3/4.
    on_singular = r0 > 0.0 and abs(math.cos(psi0)) <= B1_TIE_TOL
    singular = on_singular and beta < 0.5
    inf_acc = beta < 0.5 or (on_singular and beta < 0.75)
    moves_v = bool(np.any(v != 0))
    moves_w = bool(np.any(w != 0))
    wheel = wheel_acc = math.nan
    if robot is not None and wheels is not None:
        right, left, acc_r, acc_l = wheels
        wheel = math.inf if singular else _peak(np.maximum(np.abs(right), np.abs(left)))
        if r0 == 0.0:  # a turn on the spot: the wheels at the exact omega peak (closed form)
            wheel = abs(float(robot.wheel_speeds(0.0, _spot_omega(a0, beta))[0]))
        if inf_acc and (moves_v or moves_w):
            wheel_acc = math.inf
        else:
            wheel_acc = _peak(np.maximum(np.abs(acc_r), np.abs(acc_l)))
    # a turn on the spot peaks exactly at t = tf/2: |alpha0| max|xi'| = |alpha0| B 4^-beta
    omega = _spot_omega(a0, beta) if r0 == 0.0 else _peak(np.abs(w))
    return Peaks(
        v=math.inf if singular else _peak(np.abs(v)),
        omega=math.inf if singular else omega,
        accel=math.inf if inf_acc and moves_v else _peak(np.abs(dv)),
        alpha=math.inf if inf_acc and moves_w else _peak(np.abs(dw)),
        wheel=wheel,
        lateral=math.inf if singular else _peak(np.abs(lateral)),
        wheel_accel=wheel_acc,
    )


def _refuse_overflow(r0: float, unit: NDArray[np.bool_], scaled: tuple[FloatArray, ...]) -> None:
    """Raise if a rate at ``tf = 1 s`` (they scale with ``r0``) left the float range where
    its unit form (``unit``: finite, per sample) did not."""
    if any(bool(np.any(unit & ~np.isfinite(a))) for a in scaled):
        raise TBGInputError(
            f"start and goal are {r0:.3g} m apart: too far, the run's speeds overflow the float "
            "range (measure in a larger unit)"
        )


def _spot_omega(alpha0: float, beta: float) -> float:
    """Peak ``|omega|`` (1/s at tf = 1) of a turn on the spot: ``|alpha0| B 4^-beta``, at tf/2."""
    return float(abs(alpha0) * beta_constant(beta) * 4.0**-beta)


def _tie_neighbour(start: FloatArray, goal: FloatArray) -> tuple[float, float]:
    """``(psi0, alpha0)`` of the start 1e-7 rad of heading off one on ``b1 = 0`` and
    ``alpha0 = +-pi`` at once.

    There the two tie rules (``b1 = 0`` forward, ``alpha = +pi`` as ``-pi``) together pick
    the branch that neither side of the set takes; the starts on both sides share one path
    up to a mirror image, with the same peaks. :func:`unit_peaks` (and the robot loop's
    latched branch) take that one, so the plan is continuous in the start there.
    """
    near = start.copy()
    near[2] += 1e-7
    _, _, psi_n, a_n = _reduced(near, goal)
    return psi_n, a_n


#: limits on quantities that scale as 1/tf^2 (the rest scale as 1/tf)
_SQUARE = ("a_max", "alpha_max", "lateral_accel_max", "wheel_accel_max")
#: limits on accelerations along the path (unbounded for beta < 1/2)
_ACCEL = ("a_max", "alpha_max", "wheel_accel_max")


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
    lateral_accel_max: float | None = None,
    wheel_accel_max: float | None = None,
    wheel_radius: float | None = None,
    track: float | None = None,
    atlas: Atlas | None = None,
) -> Plan:
    """The shortest ``tf`` for which the whole run of law (19) respects every given limit.

    Parameters
    ----------
    start, goal : array_like, shape (3,)
        One start and one goal pose (m, m, rad), world frame; for many starts call it once
        per start (the runs differ in their paths, not just their scale).
    beta : float
        TBG power parameter (dimensionless) in (0, 1).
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
    lateral_accel_max : float, optional
        Largest centripetal acceleration ``|v omega|``, m/s^2 (below the friction limit
        ``mu g``: no sideways skid, no tip-over).
    wheel_accel_max : float, optional
        Largest wheel angular acceleration, rad/s^2; needs ``wheel_radius`` and ``track``.
    wheel_radius, track : float, optional
        Differential-drive geometry, m.
    atlas : Atlas, optional
        A chart from :func:`~tbgcontrol.analysis.atlas.compute_atlas` at this ``beta``:
        the peaks become a table look-up (about 0.1 ms instead of 20 ms) wherever it is
        good to 1%: limits on ``v``, ``omega`` and ``dv/dt`` only, from a start with
        ``|b1| >= LOOKUP_MIN_B1``, on an atlas of at least ``LOOKUP_MIN_RES`` points per
        axis (:func:`atlas_is_fine`). Elsewhere the run is integrated as without it;
        :attr:`Plan.method` tells which.

    Returns
    -------
    Plan
        Its ``tf`` is at least the 1e-9 s a time base accepts
        (:data:`~tbgcontrol.timebase.TF_MIN`; a start a hair off the goal).

    Raises
    ------
    TBGInputError
        For no limit, a non-positive limit, a wheel limit without geometry, an
        acceleration limit with ``beta < 1/2``, a limit unbounded from a start with
        ``b1 = 0`` (speeds for ``beta < 1/2``, accelerations for ``beta < 3/4``), a start
        at the goal, or at its position (a turn on the spot) with no limit on the turn
        (``omega_max``, ``alpha_max`` or a wheel limit), a ``tf`` beyond the 1e9 s a time
        base accepts
        (:data:`~tbgcontrol.timebase.TF_MAX`), a start so far from the goal that its speeds
        overflow the float range, or an ``atlas`` for another ``beta``.
    """
    p0 = single_pose(start, "start", hint="plan takes one start: call it once per start")
    g = single_pose(goal, "goal")
    beta = open_unit(beta, "beta")
    limits = {
        "v_max": v_max,
        "omega_max": omega_max,
        "a_max": a_max,
        "alpha_max": alpha_max,
        "wheel_speed_max": wheel_speed_max,
        "lateral_accel_max": lateral_accel_max,
        "wheel_accel_max": wheel_accel_max,
    }
    given = {k: positive_float(v, k) for k, v in limits.items() if v is not None}
    if not given:
        raise TBGInputError("plan needs at least one limit (v_max, omega_max, a_max, ...)")
    robot = None
    if wheel_speed_max is not None or wheel_accel_max is not None:
        if wheel_radius is None or track is None:
            which = "wheel_speed_max" if wheel_speed_max is not None else "wheel_accel_max"
            raise TBGInputError(f"{which} needs wheel_radius and track")
        robot = DifferentialDrive(wheel_radius, track)
    unit, method = None, "integrated"
    if atlas is not None:
        unit = _atlas_peaks(atlas, p0, g, beta, set(given))
        method = "atlas" if unit is not None else method
    if unit is None:
        unit = unit_peaks(p0, g, beta, robot)
    peak_of = {
        "v_max": unit.v,
        "omega_max": unit.omega,
        "a_max": unit.accel,
        "alpha_max": unit.alpha,
        "wheel_speed_max": unit.wheel,
        "lateral_accel_max": unit.lateral,
        "wheel_accel_max": unit.wheel_accel,
    }
    bounds: dict[str, float] = {}
    for k, lim in given.items():
        peak = peak_of[k]
        if math.isinf(peak):
            if k in _ACCEL and beta < 0.5:
                why = f"with beta = {beta} < 1/2 the acceleration of law (19) is unbounded"
                fix = "beta >= 0.5"
            elif k in _ACCEL:
                why = f"from a start with b1 = 0 and beta = {beta} < 3/4 it is unbounded"
                fix = "beta >= 0.75 or a start off b1 = 0"
            else:
                why = f"from a start with b1 = 0 and beta = {beta} < 1/2 it is unbounded"
                fix = "beta >= 0.5 or a start off b1 = 0"
            raise TBGInputError(f"{k}: {why}; no tf respects it (use {fix})")
        bounds[k] = math.sqrt(peak / lim) if k in _SQUARE else peak / lim
    binding = max(bounds, key=lambda k: bounds[k])
    tf = bounds[binding]
    if tf <= 0.0:
        r0, _, _, a0 = _reduced(p0, g)
        if r0 == 0.0 and a0 != 0.0:  # a turn on the spot: v = 0 throughout
            raise TBGInputError(
                f"the start is at the goal position, {abs(a0):.3g} rad off its heading: a turn "
                "on the spot (v = 0), which v_max and a_max do not bound; give omega_max, "
                "alpha_max or wheel_speed_max"
            )
        raise TBGInputError("start is the goal: nothing to plan")
    if not tf <= TF_MAX:
        r0 = _reduced(p0, g)[0]
        raise TBGInputError(
            f"{binding}: the shortest tf that respects it is {tf:.3g} s (start and goal "
            f"{r0:.3g} m apart), beyond the {TF_MAX:g} s a time base accepts; measure in a "
            f"larger unit or raise {binding}"
        )
    if tf < TF_MIN:  # a start a hair off the goal: the shortest tf a time base accepts (a
        tf = TF_MIN  # longer run respects every limit too)
    return Plan(tf=tf, binding=binding, bounds=bounds, peaks=unit.at(tf), beta=beta, method=method)


def _reduced(start: FloatArray, goal: FloatArray) -> tuple[float, float, float, float]:
    """``(r0, phi0, psi0, alpha0)`` of one start, as floats (see :func:`reduced_start`)."""
    r0, phi0, psi0, a0 = reduced_start(to_goal_frame(start, goal))
    return float(r0), float(phi0), float(psi0), float(a0)


def atlas_is_fine(atlas: Atlas) -> bool:
    """Whether ``atlas`` is fine enough for its look-up to be within 1% (where ``|b1| >=
    LOOKUP_MIN_B1``): at least :data:`LOOKUP_MIN_RES` points along each axis.

    Parameters
    ----------
    atlas : Atlas
        A chart from :func:`~tbgcontrol.analysis.atlas.compute_atlas`.

    Returns
    -------
    bool
    """
    return bool(min(np.shape(atlas.peak_v)) >= LOOKUP_MIN_RES)


def _atlas_peaks(
    atlas: Atlas, start: FloatArray, goal: FloatArray, beta: float, limits: set[str]
) -> Peaks | None:
    """Peaks at ``tf = 1`` from the atlas, or None where the look-up is not good to 1%."""
    if abs(atlas.beta - beta) > 1e-12:
        raise TBGInputError(f"the atlas is for beta = {atlas.beta}, not beta = {beta}")
    if not limits <= {"v_max", "omega_max", "a_max"} or not atlas_is_fine(atlas):
        return None
    r0, _, psi0, a0 = _reduced(start, goal)
    if r0 == 0.0 or abs(math.cos(psi0)) < LOOKUP_MIN_B1:
        return None
    v, w, a = (float(atlas.lookup(f, psi0, a0)) for f in ("peak_v", "peak_omega", "peak_accel"))
    if not (math.isfinite(r0 * v) and math.isfinite(r0 * a)):  # too far: integrate, which says so
        return None
    return Peaks(v=r0 * v, omega=w, accel=r0 * a, alpha=math.nan, wheel=math.nan)
