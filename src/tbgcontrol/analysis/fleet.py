r"""Fleets that arrive together: :func:`plan_fleet` and the space-time clearance check.

Every robot runs law (19) to its own goal, all with one arrival time ``T``: the largest of
the robots' shortest feasible ``tf`` (or a requested ``t_arrive``, stretched to that if it
is too short). Running a robot slower than its shortest ``tf`` is always feasible: on the
same path its speeds scale as ``1/tf`` and its accelerations as ``1/tf^2``.

Cheap for many robots because of the reduction of law (19) (``docs/reduction.md``): in
``s = ln xi`` the path of each robot is one scalar ODE in ``u = sin(psi)``,

    du/ds = u + alpha0 e^s cos(psi),    r = r0 e^s,
    phi = phi0 + (psi - psi0) + alpha0 (1 - e^s),
    theta = theta0 + 2 (psi - psi0) + alpha0 (1 - e^s),

which contains neither ``tf`` nor ``beta``. All robots are integrated at once (classical RK4,
vectorised over robots, on a fixed grid in ``s``); a pose at any time ``t`` is then the path at
``s = ln xi(t)``, the grid values joined by cubic Hermite interpolation in ``s`` (``du/ds``
known exactly at the nodes). The peaks at ``tf = 1 s`` are closed-form functions of ``s`` and
``psi`` on the grid (as in :func:`tbgcontrol.plan`), so each robot's shortest ``tf`` is one
division per limit. Starts within ``FALLBACK_B1`` of the singular set ``b1 = 0``, where the
path changes on the scale ``b1(0)^2`` near the start, are planned by :func:`tbgcontrol.plan`.

The clearance check works on the runs in space-time: all robots' positions on a common
uniform time grid of ``CLEAR_INTERVALS`` intervals, the distance of every pair at every grid
time, each pair's smallest one refined by cubic Hermite interpolation of both positions in
time (exact positions and velocities at the grid times). It is *certified* against the
threshold ``2 radius``: between two grid times ``d(t) >= (d_k + d_k+1 - L dt) / 2`` with
``L = peak_v_a + peak_v_b`` (a bound on the relative speed), and every interval where that
bound falls below ``2 radius`` while the grid distances do not is subdivided with exact
positions until the bound clears it or a sample conflicts. So "clear" is never reported
for a fleet that is not (to the accuracy of the positions, about 1e-7 m: the peaks carry a
1e-6 relative margin, the positions match :func:`~tbgcontrol.simulate` to ~1e-8 m). What the
subdivision cannot settle within ``MAX_DEPTH`` levels is reported as *undecided*, and counts
as not clear.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from .._validate import (
    FloatArray,
    nonnegative_float,
    open_unit,
    pose_rows,
    positive_float,
    real_array,
)
from ..clock import FastClock
from ..errors import TBGInputError
from ..geometry import B1_TIE_TOL, wrap_angle
from ..plant import DifferentialDrive
from ..robot.limits import Limits
from ..robot.planning import unit_peaks
from ..timebase import beta_constant
from .batch import _peak as _batch_peak

IntArray = NDArray[np.int64]

#: Starts with ``0 < |b1(0)|`` below this are planned one by one with :func:`tbgcontrol.plan`.
FALLBACK_B1 = 1e-6
#: RK4 grid in ``s``: ``N_NEAR`` steps on ``s = S_NEAR w^2``, ``N_FAR`` linear steps to ``S_END``.
N_NEAR = 800
S_NEAR = -10.0
N_FAR = 120
S_END = -40.0
N_LOG = 400
S_LOG = -1e-2
#: Intervals of the common time grid of the clearance check.
CLEAR_INTERVALS = 1024
#: Deepest subdivision (factor 16 each) of an interval the certification has to look into.
MAX_DEPTH = 5
LIMIT_NAMES = ("v_max", "omega_max", "a_max", "alpha_max", "wheel_speed_max")


def _big_b(beta: FloatArray) -> FloatArray:
    """``B = Gamma(1-beta)^2 / Gamma(2-2beta) = gamma tf`` (:func:`beta_constant`), elementwise."""
    b = np.asarray(beta, dtype=np.float64)
    return np.array([beta_constant(float(x)) for x in b.ravel()]).reshape(b.shape)


def s_grid(n_near: int = N_NEAR, n_far: int = N_FAR, n_log: int = N_LOG) -> FloatArray:
    """The fixed RK4 grid in ``s = ln xi``, descending from 0 to ``S_END``.

    Log-spaced from ``-1e-14`` (a start near the singular set changes on the scale
    ``b1(0)^2``), then ``s = S_NEAR w^2`` (dense where the speeds peak), then linear.
    """
    w = np.linspace(0.0, 1.0, n_near + 1)
    near = S_NEAR * w**2
    near = near[near < S_LOG]
    logs = -np.logspace(-14.0, math.log10(-S_LOG), n_log + 1)
    far = np.linspace(S_NEAR, S_END, n_far + 1)[1:]
    return np.concatenate([[0.0], logs, near, far])


class ReducedPaths:
    """The paths of law (19) for N (start, goal) pairs, integrated together in ``s``.

    Parameters
    ----------
    starts, goals : ndarray, shape (N, 3)
        World poses (m, m, rad).
    n_near, n_far : int
        Grid resolution (see :func:`s_grid`).
    """

    def __init__(
        self, starts: FloatArray, goals: FloatArray, n_near: int = N_NEAR, n_far: int = N_FAR
    ) -> None:
        self.starts = starts
        self.goals = goals
        c, s = np.cos(goals[:, 2]), np.sin(goals[:, 2])
        dx, dy = starts[:, 0] - goals[:, 0], starts[:, 1] - goals[:, 1]
        x, y = c * dx + s * dy, -s * dx + c * dy
        self.theta0 = starts[:, 2] - goals[:, 2]
        self.r0 = np.hypot(x, y)
        self.phi0 = np.arctan2(y, x)
        self.psi0 = wrap_angle(self.theta0 - self.phi0)
        self.at_goal = self.r0 == 0.0
        self.a0 = np.where(
            self.at_goal, wrap_angle(self.theta0), wrap_angle(self.theta0 - 2.0 * self.phi0)
        )
        self.cs = np.where(np.cos(self.psi0) > B1_TIE_TOL, 1.0, -1.0)
        self.b1_0 = np.where(self.at_goal, 1.0, np.cos(self.psi0))
        self.s = s_grid(n_near, n_far)
        self.u = self._integrate(np.sin(self.psi0))
        self.du = self._rate(np.exp(self.s)[:, None], self.u)
        self.psi_start = self._psi(self.u[0])
        self.psi_end_limit = np.where(self.cs > 0, 0.0, math.pi)

    def _rate(self, e: Any, u: FloatArray) -> FloatArray:
        root = np.sqrt(np.maximum(1.0 - u * u, 0.0))
        return np.asarray(u + (self.a0 * self.cs) * e * root)

    def _integrate(self, u0: FloatArray) -> FloatArray:
        s = self.s
        out = np.empty((s.size, u0.size))
        out[0] = u = u0
        ex = np.exp(s)
        ex_mid = np.exp(0.5 * (s[1:] + s[:-1]))
        for k in range(s.size - 1):
            h = s[k + 1] - s[k]
            k1 = self._rate(ex[k], u)
            k2 = self._rate(ex_mid[k], u + (0.5 * h) * k1)
            k3 = self._rate(ex_mid[k], u + (0.5 * h) * k2)
            k4 = self._rate(ex[k + 1], u + h * k3)
            u = np.clip(u + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4), -1.0, 1.0)
            out[k + 1] = u
        return out

    def _psi(self, u: FloatArray) -> FloatArray:
        a = np.arcsin(np.clip(u, -1.0, 1.0))
        return np.asarray(np.where(self.cs > 0, a, math.pi - a))

    def take(self, idx: Sequence[int] | IntArray) -> ReducedPaths:
        """The paths of robots ``idx`` (repeats allowed), without re-integrating."""
        ii = np.asarray(idx, dtype=np.int64)
        out = object.__new__(ReducedPaths)
        for name, val in vars(self).items():
            if name in ("s",):
                setattr(out, name, val)
            elif name in ("u", "du"):
                setattr(out, name, val[:, ii])
            else:
                setattr(out, name, val[ii])
        return out

    def u_at(self, s: FloatArray, cols: IntArray | None = None) -> FloatArray:
        """``u = sin(psi)`` at ``s`` by cubic Hermite interpolation in ``s``.

        ``s`` has shape (K, N) with column j for robot j, or any shape with ``cols`` (same
        shape, broadcastable) naming the robot of each entry.
        """
        grid = self.s
        if cols is None:
            cols = np.arange(s.shape[-1])
        cols = np.broadcast_to(cols, s.shape)
        ss = np.minimum(s, 0.0)
        k = np.clip(np.searchsorted(-grid, -ss, side="right") - 1, 0, grid.size - 2)
        s0, s1 = grid[k], grid[k + 1]
        h = s1 - s0
        with np.errstate(invalid="ignore"):
            x = np.clip(np.where(np.isfinite(ss), (ss - s0) / h, 1.0), 0.0, 1.0)
        y0, y1 = self.u[k, cols], self.u[k + 1, cols]
        d0, d1 = self.du[k, cols] * h, self.du[k + 1, cols] * h
        x2 = x * x
        x3 = x2 * x
        u = (2 * x3 - 3 * x2 + 1) * y0 + (x3 - 2 * x2 + x) * d0 + (3 * x2 - 2 * x3) * y1
        u += (x3 - x2) * d1
        beyond = ss < grid[-1]  # du/ds = u there to double precision (e^s < 5e-18)
        if np.any(beyond):
            with np.errstate(invalid="ignore", over="ignore"):
                tail = self.u[-1][cols] * np.exp(np.where(beyond, ss - grid[-1], 0.0))
            u = np.where(beyond, tail, u)
        return np.asarray(np.clip(u, -1.0, 1.0))

    def goal_frame_pose(
        self, s: FloatArray, cols: IntArray | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Goal-frame ``(x, y, theta)`` at ``s`` (see :meth:`u_at`); theta continuous."""
        if cols is None:
            cols = np.arange(s.shape[-1])
        cols = np.broadcast_to(cols, s.shape)
        u = self.u_at(s, cols)
        e = np.exp(s)
        cs = self.cs[cols]
        a0 = self.a0[cols]
        spot = self.at_goal[cols]
        a = np.arcsin(u)
        psi = np.where(cs > 0, a, math.pi - a)
        psi = np.where(np.isneginf(s), self.psi_end_limit[cols], psi)
        dpsi = np.where(spot, 0.0, psi - self.psi_start[cols])
        turn = np.where(spot, -a0 * (1.0 - e), 2.0 * dpsi + a0 * (1.0 - e))
        phi = self.phi0[cols] + dpsi + a0 * (1.0 - e)
        r = self.r0[cols] * e
        return r * np.cos(phi), r * np.sin(phi), self.theta0[cols] + turn

    def world(
        self, x: FloatArray, y: FloatArray, th: FloatArray, cols: IntArray | None = None
    ) -> FloatArray:
        """Goal-frame coordinates to world poses (shape + (3,)); ``cols`` as in :meth:`u_at`."""
        if cols is None:
            cols = np.arange(x.shape[-1])
        g = self.goals[np.broadcast_to(cols, x.shape)]
        c, s = np.cos(g[..., 2]), np.sin(g[..., 2])
        return np.stack(
            [g[..., 0] + c * x - s * y, g[..., 1] + s * x + c * y, th + g[..., 2]], axis=-1
        )

    def unit_peaks(
        self, beta: FloatArray, wheel_radius: FloatArray, track: FloatArray
    ) -> dict[str, FloatArray]:
        """Peaks of every run at ``tf = 1 s``: ``v_max``, ``omega_max``, ... keyed as the limits.

        ``wheel_radius`` and ``track`` are NaN for robots without a wheel model.
        """
        s = self.s[1:, None]  # s = 0 is the start, where every rate vanishes
        e = np.exp(s)
        b = beta[None, :]
        big = _big_b(beta)[None, :]
        one = -np.expm1(s)
        bell = big * e**b * one**b
        g = -big * e ** (b - 1.0) * one**b
        shape = b - b * e / one
        u = self.u[1:]
        c = self.cs * np.sqrt(np.maximum(1.0 - u * u, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            tan = u / c
            ems = np.exp(-s)
            v = -self.r0 * bell / c
            w = -bell * (self.a0 + 2.0 * tan * ems)
            turn = self.a0 * e + tan
            dv = g * v * (shape + tan * turn)
            dw = g * (shape * w - 2.0 * bell * ems * ((1.0 + tan * tan) * turn - tan))
        spot = self.at_goal[None, :]
        w = np.where(spot, -self.a0 * bell, w)
        v = np.where(spot, 0.0, v)
        dv = np.where(spot, 0.0, dv)
        dw = np.where(spot, g * w * shape, dw)
        half = 0.5 * track[None, :] * w
        wheel = np.maximum(np.abs(v + half), np.abs(v - half)) / wheel_radius[None, :]
        out = {
            "v_max": _peak(np.abs(v)),
            "omega_max": _peak(np.abs(w)),
            "a_max": _peak(np.abs(dv)),
            "alpha_max": _peak(np.abs(dw)),
            "wheel_speed_max": _peak(wheel),
        }
        low = beta < 0.5  # the TBG's own acceleration is unbounded at 0 and tf
        out["a_max"] = np.where(low & ~self.at_goal, math.inf, out["a_max"])
        out["alpha_max"] = np.where(low, math.inf, out["alpha_max"])
        return out


def _peak(values: FloatArray) -> FloatArray:
    """Column maxima refined by a parabola (:func:`~tbgcontrol.analysis.batch._peak`), with
    non-finite samples taken as 0."""
    return _batch_peak(np.where(np.isfinite(values), values, 0.0))


# -- per-robot limits --------------------------------------------------------------------
def _per_robot(value: Any, n: int, kind: type, name: str) -> list[Any]:
    if value is None or isinstance(value, kind):
        return [value] * n
    items = list(value)
    if len(items) != n:
        raise TBGInputError(f"{name} must be one {kind.__name__} or {n} of them, got {len(items)}")
    for i, it in enumerate(items):
        if it is not None and not isinstance(it, kind):
            raise TBGInputError(f"{name}[{i}] must be a {kind.__name__}, got {it!r}")
    return items


def _limit_table(limits: list[Limits | None], robots: list[DifferentialDrive | None]) -> FloatArray:
    """Limits as an (N, 5) array in :data:`LIMIT_NAMES` order, NaN where not given."""
    tab = np.full((len(limits), len(LIMIT_NAMES)), np.nan)
    for i, (lim, rob) in enumerate(zip(limits, robots, strict=True)):
        if lim is None:
            continue
        for j, name in enumerate(LIMIT_NAMES):
            val = getattr(lim, name)
            if val is not None:
                tab[i, j] = val
        if lim.wheel_speed_max is not None and rob is None:
            raise TBGInputError(f"robot {i}: wheel_speed_max needs a DifferentialDrive (robots=)")
    return tab


def _bounds(peaks: dict[str, FloatArray], table: FloatArray) -> FloatArray:
    """Lower bounds on tf (N, 5) from each limit; NaN where the limit is not given."""
    out = np.full(table.shape, np.nan)
    for j, name in enumerate(LIMIT_NAMES):
        lim = table[:, j]
        given = np.isfinite(lim)
        with np.errstate(invalid="ignore", divide="ignore"):
            b = peaks[name] / lim
            if name in ("a_max", "alpha_max"):
                b = np.sqrt(b)
        out[:, j] = np.where(given, b, np.nan)
    return out


@dataclass(frozen=True)
class _Timing:
    """Per-robot timing: TBG ``beta``, start ``delay`` (s) and run length ``tf`` (s)."""

    beta: FloatArray
    delay: FloatArray
    tf: FloatArray


def xi_pair_fast(tf: float, beta: float, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(xi(t), 1 - xi(t))`` for an array of times: :meth:`FastClock.pair_array` (about 1e-14
    relative, 50x faster than the closed form's ``betaincinv``; the table is cached per beta)."""
    return FastClock(tf, beta).pair_array(t)


def _log_xi(timing: _Timing, t: FloatArray, cols: IntArray | None = None) -> FloatArray:
    """``s = ln xi`` at times ``t``: shape (K,) for every robot -> (K, N); or ``t`` of any
    shape with ``cols`` (broadcastable) naming the robot of each entry. 0 before a start."""
    keys = np.stack([timing.beta, timing.delay, timing.tf], axis=1)
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    inv = inv.ravel()
    if cols is None:
        tt = np.broadcast_to(t[:, None], (t.size, timing.beta.size))
        cols = np.broadcast_to(np.arange(timing.beta.size), tt.shape)
    else:
        tt, cols = np.broadcast_arrays(t, cols)
    out = np.empty(tt.shape)
    group = inv[cols]
    for gi, (beta, delay, tf) in enumerate(uniq):
        m = group == gi
        if not m.any():
            continue
        xi, om = xi_pair_fast(float(tf), float(beta), np.ascontiguousarray(tt[m]) - delay)
        with np.errstate(divide="ignore"):
            out[m] = np.where(xi > 0.5, np.log1p(-om), np.log(xi))
    return out


def _xi_dot(timing: _Timing, t: FloatArray, s: FloatArray) -> FloatArray:
    """``d xi/dt`` (1/s) of every robot at ``t`` (K,) given its ``s`` (K, N)."""
    big = _big_b(timing.beta)
    xi = np.exp(s)
    om = -np.expm1(s)
    rate = -(big / timing.tf) * (xi * om) ** timing.beta
    tau = t[:, None] - timing.delay
    return np.asarray(np.where((tau <= 0.0) | (tau >= timing.tf), 0.0, rate))


# -- results -----------------------------------------------------------------------------
@dataclass
class Clearance:
    """The space-time clearance check of a fleet.

    Attributes
    ----------
    pair_a, pair_b : ndarray of int, shape (P,)
        Robot indices of every pair (``pair_a < pair_b``).
    min_distance : ndarray, shape (P,)
        Smallest centre distance of each pair over ``[0, T]``, m.
    t_min : ndarray, shape (P,)
        When it occurs, s.
    threshold : float
        ``2 radius``, m.
    conflicts : list of dict
        Pairs closer than ``threshold`` somewhere: ``a``, ``b``, ``min_distance``, ``t_min``,
        ``t_first``, ``t_last`` (first and last conflicting times found, s).
    undecided : list of tuple
        Pairs the certification could not settle within ``MAX_DEPTH`` subdivisions (counted
        as not clear).
    clear : bool
        True only if no pair conflicts and none is undecided.
    """

    pair_a: IntArray
    pair_b: IntArray
    min_distance: FloatArray
    t_min: FloatArray
    threshold: float
    conflicts: list[dict[str, float]] = field(default_factory=list)
    undecided: list[tuple[int, int]] = field(default_factory=list)

    @property
    def clear(self) -> bool:
        return not self.conflicts and not self.undecided

    @property
    def smallest(self) -> float:
        """Smallest distance between any two robots over the run, m (inf for one robot)."""
        return float(self.min_distance.min()) if self.min_distance.size else math.inf


@dataclass
class FleetPlan:
    """Result of :func:`plan_fleet`.

    Attributes
    ----------
    t_arrive : float
        The common arrival time, s.
    t_requested : float or None
        The ``t_arrive`` asked for (None: the shortest common one was taken).
    stretched : bool
        Whether ``t_requested`` was infeasible and stretched to ``t_arrive``.
    starts, goals : ndarray, shape (N, 3)
        Start and goal poses (the goals after any reassignment).
    assignment : ndarray of int, shape (N,)
        ``goals[i] = goals_given[assignment[i]]``.
    tf_min : ndarray, shape (N,)
        Each robot's shortest feasible ``tf`` for its goal and ``beta``, s.
    limiting : list of str
        The limit that sets each ``tf_min`` (``""`` without limits).
    beta, delay, tf : ndarray, shape (N,)
        Each run's TBG parameter, start delay (s) and length (s): it starts at ``delay``
        and arrives at ``delay + tf = t_arrive``.
    peaks : dict of ndarray
        Peaks of each run as run (keys as the limits: ``v_max`` is the peak ``|v|``, ...).
    binding : list of str
        The limit each run reaches (``"none"`` if it runs slower than its limits allow).
    clearance : Clearance
        The clearance check of the runs.
    resolution : dict
        What ``resolve=True`` tried and whether it cleared (empty if not asked).
    """

    t_arrive: float
    t_requested: float | None
    stretched: bool
    starts: FloatArray
    goals: FloatArray
    assignment: IntArray
    tf_min: FloatArray
    limiting: list[str]
    beta: FloatArray
    delay: FloatArray
    tf: FloatArray
    peaks: dict[str, FloatArray]
    binding: list[str]
    clearance: Clearance
    radius: float
    resolution: dict[str, Any] = field(default_factory=dict)
    _paths: ReducedPaths | None = field(default=None, repr=False)

    @property
    def n(self) -> int:
        return int(self.starts.shape[0])

    @property
    def clear(self) -> bool:
        """Whether no two robots come closer than ``2 radius`` (certified)."""
        return self.clearance.clear

    def _timing(self) -> _Timing:
        return _Timing(self.beta, self.delay, self.tf)

    def poses(self, t: ArrayLike) -> FloatArray:
        """World poses of every robot at times ``t`` (s), shape (K, N, 3)."""
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
        assert self._paths is not None
        return _poses(self._paths, self._timing(), tt)

    def commands(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(v [m/s], omega [rad/s])`` of every robot at times ``t``, each shape (K, N)."""
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
        assert self._paths is not None
        return _commands(self._paths, self._timing(), tt)

    def output_times(self, dt: float | None = None) -> FloatArray:
        """Rows every ``dt`` (default ``t_arrive / 200``) and one exactly at ``t_arrive``."""
        step = self.t_arrive / 200.0 if dt is None else positive_float(dt, "dt")
        n = math.floor(self.t_arrive / step * (1.0 + 1e-12))
        grid = step * np.arange(n + 1, dtype=np.float64)
        grid = grid[np.abs(grid - self.t_arrive) > 1e-9 * step]
        return np.append(grid, self.t_arrive)

    def table(self, dt: float | None = None) -> FloatArray:
        """The runs as rows ``(robot, t, x, y, theta, v, omega)``, robot by robot."""
        t = self.output_times(dt)
        p = self.poses(t)
        v, w = self.commands(t)
        rows = [
            np.column_stack([np.full(t.size, i), t, p[:, i], v[:, i], w[:, i]])
            for i in range(self.n)
        ]
        return np.vstack(rows)


def _poses(paths: ReducedPaths, timing: _Timing, t: FloatArray) -> FloatArray:
    s = _log_xi(timing, t)
    return paths.world(*paths.goal_frame_pose(s))


def _commands(paths: ReducedPaths, timing: _Timing, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    s = _log_xi(timing, t)
    xd = _xi_dot(timing, t, s)
    u = paths.u_at(s)
    c = paths.cs * np.sqrt(np.maximum(1.0 - u * u, 0.0))
    xi = np.exp(s)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = paths.r0 * xd / c
        w = xd * (paths.a0 + 2.0 * (u / c) / xi)
    moving = xd != 0.0
    v = np.where(moving & ~paths.at_goal, v, 0.0)
    w = np.where(moving, np.where(paths.at_goal, paths.a0 * xd, w), 0.0)
    return np.asarray(v), np.asarray(w)


# -- planning ------------------------------------------------------------------------------
def _shortest(
    paths: ReducedPaths,
    beta: FloatArray,
    table: FloatArray,
    robots: list[DifferentialDrive | None],
) -> tuple[FloatArray, list[str], dict[str, FloatArray]]:
    """Each robot's shortest tf, its limiting limit and its peaks at ``tf = 1``."""
    radius = np.array([np.nan if r is None else r.wheel_radius for r in robots])
    track = np.array([np.nan if r is None else r.track for r in robots])
    unit = paths.unit_peaks(beta, radius, track)
    near = (~paths.at_goal) & (np.abs(paths.b1_0) < FALLBACK_B1)
    for i in np.flatnonzero(near):  # near the singular set: integrate it as plan() does
        p = unit_peaks(paths.starts[i], paths.goals[i], float(beta[i]), robots[i])
        for name, val in zip(LIMIT_NAMES, (p.v, p.omega, p.accel, p.alpha, p.wheel), strict=True):
            unit[name][i] = val
    bounds = _bounds(unit, table)
    for i, j in zip(*np.nonzero(np.isinf(bounds)), strict=True):
        raise TBGInputError(
            f"robot {i}: {LIMIT_NAMES[j]} cannot be met by law (19) with beta = {beta[i]:g} "
            "(its peak is unbounded: beta < 1/2 for accelerations, or a start with b1 = 0)"
        )
    has = np.isfinite(bounds).any(axis=1)
    tf_min = np.where(has, np.nanmax(np.where(np.isfinite(bounds), bounds, -1.0), axis=1), 0.0)
    tf_min = np.maximum(tf_min, 0.0)
    limiting = [
        LIMIT_NAMES[int(np.nanargmax(np.where(np.isfinite(b), b, -1.0)))] if h and m > 0 else ""
        for b, h, m in zip(
            bounds, [bool(x) for x in np.asarray(has).ravel()], tf_min.tolist(), strict=True
        )
    ]
    return tf_min, limiting, unit


def _run_peaks(unit: dict[str, FloatArray], tf: FloatArray) -> dict[str, FloatArray]:
    out = {}
    for name, val in unit.items():
        p = 2 if name in ("a_max", "alpha_max") else 1
        with np.errstate(divide="ignore", invalid="ignore"):
            out[name] = np.where(tf > 0, val / tf**p, 0.0)
    return out


def _binding(peaks: dict[str, FloatArray], table: FloatArray) -> list[str]:
    out = []
    for i in range(table.shape[0]):
        hit = [
            name
            for j, name in enumerate(LIMIT_NAMES)
            if np.isfinite(table[i, j]) and peaks[name][i] >= table[i, j] * (1.0 - 1e-9)
        ]
        out.append(hit[0] if hit else "none")
    return out


def plan_fleet(
    starts: ArrayLike,
    goals: ArrayLike,
    beta: float | ArrayLike = 0.75,
    *,
    limits: Limits | Sequence[Limits | None] | None = None,
    robots: DifferentialDrive | Sequence[DifferentialDrive | None] | None = None,
    radius: float = 0.0,
    t_arrive: float | None = None,
    resolve: bool = False,
    assignment: str = "sum",
    levers: tuple[str, ...] = ("assign", "timing"),
) -> FleetPlan:
    """Plan a fleet of law-(19) runs that all arrive at one time, and check their clearance.

    Parameters
    ----------
    starts, goals : array_like, shape (N, 3)
        Start and goal poses (m, m, rad), world frame; robot ``i`` goes to ``goals[i]``.
    beta : float or array_like, shape (N,)
        TBG power parameter(s) in (0, 1).
    limits : Limits or sequence of Limits, optional
        One for all robots or one per robot (``None``: no limit for that robot).
    robots : DifferentialDrive or sequence, optional
        Wheel geometry (needed for ``wheel_speed_max``).
    radius : float
        Robot radius, m (>= 0): a pair conflicts where its centres come closer than
        ``2 radius``.
    t_arrive : float, optional
        Requested common arrival time, s; stretched (``stretched=True``) to the largest
        shortest feasible ``tf`` if shorter. Default: that time. Needed without limits.
    resolve : bool
        If the runs conflict, search for a resolution that keeps the arrival time (a goal
        reassignment, then per-robot ``beta`` and start delays) and apply it if it clears
        (or, if none clears, the best found); ``resolution`` says what was tried.
    assignment : {"sum", "max"}
        Objective of the goal reassignment of ``resolve``: the sum of the shortest ``tf``,
        or the largest one (ties broken by the sum).
    levers : tuple of str
        What ``resolve`` may change: ``"assign"`` (goal reassignment, for interchangeable
        robots) and/or ``"timing"`` (per-robot ``beta`` and start delay, paths kept).

    Returns
    -------
    FleetPlan

    Raises
    ------
    TBGInputError
        For bad poses, shapes, limits, or neither limits nor ``t_arrive``.
    """
    p0 = pose_rows(starts, "starts")
    g0 = pose_rows(goals, "goals")
    n = p0.shape[0]
    if g0.shape[0] != n:
        raise TBGInputError(f"starts and goals differ in number: {n} vs {g0.shape[0]}")
    if n == 0:
        raise TBGInputError("plan_fleet needs at least one robot")
    b_arr = real_array(beta, "beta")
    try:
        betas = np.broadcast_to(b_arr, (n,)).copy()
    except ValueError:
        raise TBGInputError(
            f"beta must be one value or one per robot ({n}), got {beta!r}"
        ) from None
    for i, b in enumerate(betas):
        open_unit(float(b), f"beta[{i}]" if np.ndim(beta) else "beta")
    radius = nonnegative_float(radius, "radius")
    if assignment not in ("sum", "max"):
        raise TBGInputError(f"assignment must be 'sum' or 'max', got {assignment!r}")
    bad = set(levers) - {"assign", "timing"}
    if bad or not levers:
        raise TBGInputError(f"levers must be some of ('assign', 'timing'), got {levers!r}")
    lims = _per_robot(limits, n, Limits, "limits")
    robs = _per_robot(robots, n, DifferentialDrive, "robots")
    table = _limit_table(lims, robs)
    if t_arrive is not None:
        t_arrive = positive_float(t_arrive, "t_arrive")
    elif not np.isfinite(table).any():
        raise TBGInputError("plan_fleet needs limits or t_arrive")
    paths = ReducedPaths(p0, g0)
    tf_min, limiting, unit = _shortest(paths, betas, table, robs)
    t_need = float(tf_min.max())
    if t_need <= 0.0 and t_arrive is None:
        raise TBGInputError("every robot starts at its goal: nothing to plan")
    t_common = t_need if t_arrive is None else max(t_arrive, t_need)
    stretched = t_arrive is not None and t_need > t_arrive
    ident = np.arange(n)
    fp = _assemble(
        paths,
        ident,
        tf_min,
        limiting,
        unit,
        betas,
        np.zeros(n),
        t_common,
        table,
        radius,
        t_arrive,
        stretched,
    )
    if resolve and not fp.clear:
        fp = resolve_fleet(fp, table, robs, assignment, levers)
    return fp


def _assemble(
    paths: ReducedPaths,
    assign: IntArray,
    tf_min: FloatArray,
    limiting: list[str],
    unit: dict[str, FloatArray],
    beta: FloatArray,
    delay: FloatArray,
    t_common: float,
    table: FloatArray,
    radius: float,
    t_requested: float | None,
    stretched: bool,
) -> FleetPlan:
    tf = t_common - delay
    timing = _Timing(beta, delay, tf)
    peaks = _run_peaks(unit, tf)
    clearance = check_clearance(paths, timing, t_common, 2.0 * radius, peaks["v_max"])
    return FleetPlan(
        t_arrive=t_common,
        t_requested=t_requested,
        stretched=stretched,
        starts=paths.starts,
        goals=paths.goals,
        assignment=assign,
        tf_min=tf_min,
        limiting=limiting,
        beta=beta,
        delay=delay,
        tf=tf,
        peaks=peaks,
        binding=_binding(peaks, table),
        clearance=clearance,
        radius=radius,
        _paths=paths,
    )


# -- clearance -----------------------------------------------------------------------------
#: Largest number of intervals the certification looks into at one depth.
MAX_SUSPECTS = 200_000


def positions(paths: ReducedPaths, timing: _Timing, rob: IntArray, t: FloatArray) -> FloatArray:
    """World ``(x, y)`` of robot ``rob[q]`` at times ``t[q, :]``, shape ``t.shape + (2,)``."""
    cols = np.broadcast_to(rob[:, None], t.shape)
    s = _log_xi(timing, t, cols)
    x, y, th = paths.goal_frame_pose(s, cols)
    return paths.world(x, y, th, cols)[..., :2]


def check_clearance(
    paths: ReducedPaths,
    timing: _Timing,
    t_end: float,
    threshold: float,
    peak_v: FloatArray,
    intervals: int = CLEAR_INTERVALS,
) -> Clearance:
    """The clearance check of runs (see the module docstring): pairs, minima, conflicts."""
    n = paths.r0.size
    ia, ib = np.triu_indices(n, 1)
    if ia.size == 0:
        e = np.zeros(0)
        return Clearance(ia, ib, e, e.copy(), threshold)
    t = np.linspace(0.0, t_end, intervals + 1)
    dt = t[1] - t[0]
    pose = _poses(paths, timing, t)
    v, _ = _commands(paths, timing, t)
    xy = pose[..., :2]
    vel = np.stack([v * np.cos(pose[..., 2]), v * np.sin(pose[..., 2])], axis=-1)
    lip = (peak_v[ia] + peak_v[ib]) * (1.0 + 1e-6)  # a margin over the peaks' accuracy
    npair = ia.size
    xs = np.ascontiguousarray(xy[..., 0])
    ys = np.ascontiguousarray(xy[..., 1])
    best = np.empty(npair)
    kbest = np.empty(npair, dtype=np.int64)
    first = np.full(npair, -1, dtype=np.int64)
    last = np.full(npair, -1, dtype=np.int64)
    sus_p: list[IntArray] = []
    sus_k: list[IntArray] = []
    chunk = max(1, 4_000_000 // t.size)
    for p0 in range(0, npair, chunk):  # pairs in chunks, every grid time at once
        sl = slice(p0, min(p0 + chunk, npair))
        a, b = ia[sl], ib[sl]
        dx = xs[:, a] - xs[:, b]
        dy = ys[:, a] - ys[:, b]
        dx *= dx
        dy *= dy
        dx += dy
        d = np.sqrt(dx, out=dx)
        kk = np.argmin(d, axis=0)
        best[sl] = d[kk, np.arange(kk.size)]
        kbest[sl] = kk
        # only pairs that come within the Lipschitz slack of the threshold need more
        near = np.flatnonzero(best[sl] < threshold + 0.5 * lip[sl] * dt)
        if near.size == 0 or threshold <= 0.0:
            continue
        dn = d[:, near]
        under = dn < threshold
        hit = under.any(axis=0)
        idx = near + p0
        first[idx] = np.where(hit, np.argmax(under, axis=0), -1)
        last[idx] = np.where(hit, t.size - 1 - np.argmax(under[::-1], axis=0), -1)
        lower = 0.5 * (dn[1:] + dn[:-1] - lip[idx] * dt)
        sus = (lower < threshold) & ~under[1:] & ~under[:-1]
        kq, pq = np.nonzero(sus)
        sus_p.append(idx[pq])
        sus_k.append(kq)
    d_min, t_min = _refine_min(xy, vel, t, ia, ib, kbest, best)
    found = first >= 0
    t_first = np.where(found, t[np.maximum(first, 0)], np.nan)
    t_last = np.where(found, t[np.maximum(last, 0)], np.nan)
    undecided = np.zeros(npair, dtype=bool)
    if sus_p:
        pq = np.concatenate(sus_p)
        kq = np.concatenate(sus_k)
        keep = ~found[pq]
        _certify(
            paths,
            timing,
            ia,
            ib,
            lip,
            threshold,
            pq[keep],
            t[kq[keep]],
            t[kq[keep] + 1],
            found,
            d_min,
            t_min,
            t_first,
            t_last,
            undecided,
        )
    undecided &= ~found
    conflicts = [
        {
            "a": int(ia[p]),
            "b": int(ib[p]),
            "min_distance": float(d_min[p]),
            "t_min": float(t_min[p]),
            "t_first": float(t_first[p]),
            "t_last": float(t_last[p]),
        }
        for p in np.flatnonzero(found)[np.argsort(d_min[found], kind="stable")]
    ]
    return Clearance(
        ia,
        ib,
        d_min,
        t_min,
        threshold,
        conflicts,
        [(int(ia[p]), int(ib[p])) for p in np.flatnonzero(undecided)],
    )


def _refine_min(
    xy: FloatArray,
    vel: FloatArray,
    t: FloatArray,
    ia: IntArray,
    ib: IntArray,
    kbest: IntArray,
    best: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Each pair's grid minimum refined on both neighbouring intervals (cubic Hermite in t)."""
    nk = t.size
    d_out = best.copy()
    t_out = t[kbest].copy()
    x = np.linspace(0.0, 1.0, 65)[1:-1, None]
    h00, h10 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x
    h01, h11 = -2 * x**3 + 3 * x**2, x**3 - x**2
    cols = np.arange(ia.size)
    for side in (-1, 0):
        k0 = np.clip(kbest + side, 0, nk - 2)
        k1 = k0 + 1
        h = (t[k1] - t[k0])[:, None]
        rel0 = xy[k0, ia] - xy[k0, ib]
        rel1 = xy[k1, ia] - xy[k1, ib]
        dv0 = (vel[k0, ia] - vel[k0, ib]) * h
        dv1 = (vel[k1, ia] - vel[k1, ib]) * h
        rel = h00[..., None] * rel0 + h10[..., None] * dv0 + h01[..., None] * rel1
        rel += h11[..., None] * dv1
        d = np.hypot(rel[..., 0], rel[..., 1])
        j = np.argmin(d, axis=0)
        dj = d[j, cols]
        tj = t[k0] + x[j, 0] * h[:, 0]
        better = dj < d_out
        d_out = np.where(better, dj, d_out)
        t_out = np.where(better, tj, t_out)
    return d_out, t_out


def _certify(
    paths: ReducedPaths,
    timing: _Timing,
    ia: IntArray,
    ib: IntArray,
    lip: FloatArray,
    threshold: float,
    pq: IntArray,
    ta: FloatArray,
    tb: FloatArray,
    found: NDArray[np.bool_],
    d_min: FloatArray,
    t_min: FloatArray,
    t_first: FloatArray,
    t_last: FloatArray,
    undecided: NDArray[np.bool_],
) -> None:
    """Settle the suspect intervals ``[ta, tb]`` of pairs ``pq`` with exact positions.

    Each is sampled at 17 points: a sample under ``threshold`` is a conflict (recorded in
    place); sub-intervals whose Lipschitz bound still falls below it are looked into at the
    next depth; what is left at ``MAX_DEPTH`` (or beyond ``MAX_SUSPECTS``) is undecided.
    """
    frac = np.linspace(0.0, 1.0, 17)
    for _depth in range(MAX_DEPTH + 1):
        live = ~found[pq]
        pq, ta, tb = pq[live], ta[live], tb[live]
        if pq.size == 0:
            return
        if pq.size > MAX_SUSPECTS:
            undecided[pq] = True
            return
        tt = ta[:, None] + (tb - ta)[:, None] * frac
        pa = positions(paths, timing, ia[pq], tt)
        pb = positions(paths, timing, ib[pq], tt)
        d = np.hypot(pa[..., 0] - pb[..., 0], pa[..., 1] - pb[..., 1])
        j = np.argmin(d, axis=1)
        dj = d[np.arange(pq.size), j]
        tj = tt[np.arange(pq.size), j]
        for q in np.flatnonzero(dj < d_min[pq]):  # a smaller sample than the refined minimum
            p = pq[q]
            if dj[q] < d_min[p]:
                d_min[p], t_min[p] = dj[q], tj[q]
        for q in np.flatnonzero(dj < threshold):
            p = pq[q]
            found[p] = True
            t_first[p] = min(t_first[p], tj[q]) if np.isfinite(t_first[p]) else tj[q]
            t_last[p] = max(t_last[p], tj[q]) if np.isfinite(t_last[p]) else tj[q]
        step = (tb - ta) / 16.0
        lower = 0.5 * (d[:, 1:] + d[:, :-1] - (lip[pq] * step)[:, None])
        qq, jj = np.nonzero(lower < threshold)
        if _depth == MAX_DEPTH:
            undecided[pq[qq]] = True
            return
        pq, ta, tb = pq[qq], tt[qq, jj], tt[qq, jj + 1]


def reassign_goals(cost: FloatArray, objective: str, cap: float) -> IntArray | None:
    """Goal assignment minimising the sum (or the largest) of ``cost[i, j]``, all ``<= cap``.

    Returns ``assign`` with robot ``i`` to goal ``assign[i]``, or None if none respects ``cap``.
    """
    n = cost.shape[0]
    big = 1e6 * (np.nanmax(np.where(np.isfinite(cost), cost, 0.0)) + 1.0) * n
    ok = cost <= cap * (1.0 + 1e-12)
    c = np.where(ok, cost, big)
    if objective == "max":
        levels = np.unique(c[ok])
        lo, hi = 0, levels.size - 1
        while lo < hi:  # bottleneck: the smallest level that still admits a perfect matching
            mid = (lo + hi) // 2
            r, col = linear_sum_assignment(np.where(c <= levels[mid], 0.0, 1.0))
            if np.all(c[r, col] <= levels[mid]):
                hi = mid
            else:
                lo = mid + 1
        c = np.where(c <= levels[lo], c, big)
    r, col = linear_sum_assignment(c)
    if np.any(c[r, col] >= big):
        return None
    out = np.empty(n, dtype=np.int64)
    out[r] = col
    return out


# -- resolutions ---------------------------------------------------------------------------
# Resolutions of fleet conflicts that keep the common arrival time (see :func:`plan_fleet`).
#
# Two levers, tried in this order until the certified clearance check passes:
#
# 1. **Goal reassignment** (robots interchangeable, the set of goal poses kept): the assignment
#    that minimises the sum (or the largest) of the robots' shortest ``tf``, restricted to
#    assignments that every robot can still run within the arrival time ``T``
#    (:func:`scipy.optimize.linear_sum_assignment`). For straight-ish paths the min-sum
#    assignment also tends to uncross them.
# 2. **Timing** (paths kept): law (19)'s path does not depend on ``beta`` or ``tf``, only when a
#    robot passes each point does. Each robot may take another ``beta`` and a start delay
#    ``d`` (its run then lasts ``T - d``, never shorter than its shortest feasible ``tf`` for
#    that ``beta``), so every robot still arrives at ``T``. A greedy repair takes the closest
#    conflicting pair and gives one of its robots the timing that maximises its smallest
#    distance to all others, while that improves.
#
# The result is re-checked with the full certified clearance check; ``resolution["clear"]``
# is that check's verdict, never the search's.
BETAS = (0.5, 0.6, 0.7, 0.8, 0.9)
DELAY_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
SEARCH_INTERVALS = 256
#: Robots whose timing options are weighed in one round of the repair.
CANDIDATES = 6


def _coarse_cost(
    fp: FleetPlan, goals: np.ndarray, table: np.ndarray, robots: list[DifferentialDrive | None]
) -> np.ndarray:
    """Shortest tf of robot i to goal j, (N, N), on a coarser s grid (ranking only)."""
    n = fp.n
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    paths = ReducedPaths(fp.starts[ii.ravel()], goals[jj.ravel()], n_near=240, n_far=40)
    rob = [robots[i] for i in ii.ravel()]
    tf_min, _, _ = _shortest(paths, fp.beta[ii.ravel()], table[ii.ravel()], rob)
    return tf_min.reshape(n, n)


def _grid_min(xy: np.ndarray) -> np.ndarray:
    """Smallest grid distance of every pair, (N, N) (inf on the diagonal)."""
    d: np.ndarray = np.sqrt(((xy[:, :, None, :] - xy[:, None, :, :]) ** 2).sum(-1)).min(axis=0)
    np.fill_diagonal(d, np.inf)
    return d


def _repair(
    fp: FleetPlan, table: np.ndarray, robots: list[DifferentialDrive | None], max_rounds: int
) -> tuple[np.ndarray, np.ndarray, int]:
    assert fp._paths is not None
    paths = fp._paths
    n, big_t, thr = fp.n, fp.t_arrive, 2.0 * fp.radius
    beta, delay = fp.beta.copy(), fp.delay.copy()
    t = np.linspace(0.0, big_t, SEARCH_INTERVALS + 1)
    # each robot's options: (beta, delay) with T - delay >= its shortest tf for that beta
    opts: list[list[tuple[float, float]]] = []
    for i in range(n):
        bs = sorted({float(fp.beta[i]), *BETAS})
        sub = paths.take([i] * len(bs))
        tf_b, _, _ = _shortest_safe(sub, np.array(bs), table[[i] * len(bs)], [robots[i]] * len(bs))
        o = []
        for b, tmin in zip(bs, tf_b, strict=True):
            if not np.isfinite(tmin) or tmin > big_t:
                continue
            for f in DELAY_FRACTIONS:
                o.append((b, f * (big_t - tmin)))
        opts.append(o or [(float(fp.beta[i]), 0.0)])
    xy = _poses(paths, _Timing(beta, delay, big_t - delay), t)[..., :2]
    rounds = 0
    tried: set[tuple[int, int]] = set()
    while rounds < max_rounds:
        dmin = _grid_min(xy)
        count = (dmin < thr).sum(axis=1)
        if not count.any():
            break
        # the robots in most conflicts first (at most CANDIDATES of them a round)
        cand = [int(i) for i in np.argsort(-count, kind="stable")[:CANDIDATES] if count[i] > 0]
        best_gain, best = 0.0, None
        for i in cand:
            o = opts[i]
            ob = np.array([p[0] for p in o])
            od = np.array([p[1] for p in o])
            sub = paths.take([i] * len(o))
            pi = _poses(sub, _Timing(ob, od, big_t - od), t)[..., :2]  # (K, O, 2)
            others = np.delete(np.arange(n), i)
            d = np.sqrt(((pi[:, :, None, :] - xy[:, None, others, :]) ** 2).sum(-1)).min(axis=0)
            # score: the number of conflicts first, then the smallest clearance
            score = -(d < thr).sum(axis=1) * 1e9 + np.minimum(d, thr * 4).min(axis=1)
            cur_d = dmin[i, others]
            cur = -(cur_d < thr).sum() * 1e9 + np.minimum(cur_d, thr * 4).min()
            order = np.argsort(-score, kind="stable")
            k = next((int(k) for k in order if (i, int(k)) not in tried), None)
            if k is None:
                continue
            gain = float(score[k] - cur)
            if gain > best_gain:
                best_gain, best = gain, (i, k, pi[:, k])
        if best is None:
            break
        i, k, pk = best
        tried.add((i, k))
        beta[i], delay[i] = opts[i][k]
        xy[:, i] = pk
        rounds += 1
    return beta, delay, rounds


def _shortest_safe(
    paths: ReducedPaths, beta: np.ndarray, table: np.ndarray, robots: list[DifferentialDrive | None]
) -> tuple[np.ndarray, Any, Any]:
    """Like ``_shortest`` but an unbounded peak (beta < 1/2 with an acceleration limit) is an
    infinite tf instead of an error."""
    radius = np.array([np.nan if r is None else r.wheel_radius for r in robots])
    track = np.array([np.nan if r is None else r.track for r in robots])
    unit = paths.unit_peaks(beta, radius, track)
    b = _bounds(unit, table)
    with np.errstate(invalid="ignore"):
        tf = np.where(
            np.isfinite(b).any(axis=1) | np.isinf(b).any(axis=1),
            np.nanmax(np.where(np.isnan(b), -1.0, b), axis=1),
            0.0,
        )
    return tf, None, None


def resolve_fleet(
    fp: FleetPlan,
    table: np.ndarray,
    robots: list[DifferentialDrive | None],
    objective: str,
    levers: tuple[str, ...] = ("assign", "timing"),
) -> FleetPlan:
    """Try the resolutions in order; return the first plan that clears, else the best one."""
    big_t = fp.t_arrive
    tried: list[dict[str, Any]] = []
    candidates: list[tuple[str, FleetPlan]] = []
    base = fp
    goals_given = fp.goals
    assign = None
    if "assign" in levers:
        cost = _coarse_cost(fp, goals_given, table, robots)
        assign = reassign_goals(cost, objective, big_t * (1.0 + 1e-3))
    if assign is not None and not np.array_equal(assign, fp.assignment):
        re = _replan(fp, assign, goals_given, table, robots)
        if re is not None:
            tried.append(
                {
                    "step": f"reassign goals (min {objective})",
                    "clear": re.clear,
                    "conflicts": len(re.clearance.conflicts),
                }
            )
            candidates.append(("reassign", re))
            if re.clear:
                return _done(re, tried, "reassign")
            base = re
    for name, start in (("timing", fp), ("reassign + timing", base)):
        if "timing" not in levers or (name == "reassign + timing" and start is fp):
            continue
        beta, delay, rounds = _repair(start, table, robots, max_rounds=3 * start.n)
        assert start._paths is not None
        unit = _shortest(start._paths, beta, table, robots)
        tf_min, limiting, peaks_unit = unit
        cand = _assemble(
            start._paths,
            start.assignment,
            tf_min,
            limiting,
            peaks_unit,
            beta,
            delay,
            big_t,
            table,
            start.radius,
            start.t_requested,
            start.stretched,
        )
        tried.append(
            {
                "step": name,
                "rounds": rounds,
                "clear": cand.clear,
                "conflicts": len(cand.clearance.conflicts),
            }
        )
        candidates.append((name, cand))
        if cand.clear:
            return _done(cand, tried, name)
    best_name, best = min(
        candidates or [("none", fp)],
        key=lambda c: (len(c[1].clearance.conflicts), -c[1].clearance.smallest),
    )
    if len(best.clearance.conflicts) >= len(fp.clearance.conflicts):
        best_name, best = "none", fp
    return _done(best, tried, best_name, cleared=False)


def _replan(
    fp: FleetPlan,
    assign: IntArray,
    goals: np.ndarray,
    table: np.ndarray,
    robots: list[DifferentialDrive | None],
) -> FleetPlan | None:
    paths = ReducedPaths(fp.starts, goals[assign])
    tf_min, limiting, unit = _shortest(paths, fp.beta, table, robots)
    if tf_min.max() > fp.t_arrive * (1.0 + 1e-12):
        return None  # the coarse ranking let one through that does not fit: keep T
    return _assemble(
        paths,
        assign,
        tf_min,
        limiting,
        unit,
        fp.beta,
        np.zeros(fp.n),
        fp.t_arrive,
        table,
        fp.radius,
        fp.t_requested,
        fp.stretched,
    )


def _done(
    fp: FleetPlan, tried: list[dict[str, Any]], applied: str, cleared: bool | None = None
) -> FleetPlan:
    fp.resolution = {"tried": tried, "applied": applied, "clear": fp.clear}
    return fp
