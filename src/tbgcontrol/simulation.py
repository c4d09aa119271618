"""Closed-loop simulation: ``simulate(controller, start, ...)`` and its result.

Two integrators, chosen by the controller:

* **In the TBG's own variable** ``s = ln xi`` for prescribed-time laws (those with a
  ``timebase``). The gain ``xi'/xi`` of law (19) blows up at ``tf``, so a solver stepping
  in ``t`` loses accuracy exactly where it matters; with ``ds/dt = xi'/xi`` the closed loop
  ``d pose/ds = G(pose) u / (xi'/xi)`` is smooth (for law (19) it is
  ``(r cos theta / b1, r sin theta / b1, alpha - b2 r / b1)``), and the closed form
  ``t(s) = tf (1 - I_{e^s}(1-beta, 1-beta))`` maps it back to time. The same gain divides
  the controller's command and the rate, so the computed *path* is exact whatever the
  rounding of ``t(s)``. The run stops at ``xi < 1e-13``-ish (``r < 1e-13 r0``), the pose
  held from there to ``tf``.
* **In time** for every other law: DOP853 with tight tolerances.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from ._io import atomic_write_text
from ._validate import FloatArray, nonnegative_float, positive_float, single_pose
from .controllers.base import Controller
from .coordinates import PolarState, from_goal_frame, polar_state, to_goal_frame, wrap_angle
from .errors import TBGInputError
from .robot import unicycle_rates
from .timebase import TimeBaseGenerator

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .robot_loop import TBGRobotController

CSV_COLUMNS = ("t", "x", "y", "theta", "v", "omega")
#: Offset below s = 0 where the s-integration starts (xi' = 0 exactly at s = 0).
_S_START = -1e-15
#: The s-integration stops where tf - t = this * tf, or at s = _S_FLOOR.
_TAU_STOP = 1e-13
_S_FLOOR = -60.0


@dataclass
class SimulationResult:
    """One closed-loop run, sampled at the output times.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Output times, s.
    pose : ndarray, shape (n, 3)
        World poses ``(x [m], y [m], theta [rad])``, theta continuous (unwrapped).
    u : ndarray, shape (n, 2)
        Commands ``(v [m/s], omega [rad/s])`` the controller gives at those poses.
    controller : Controller
        The law that ran.
    start, goal : ndarray, shape (3,)
        Start and goal poses, world frame.
    method : str
        How the run was integrated.
    success : bool
        Whether the integrator finished.
    message : str
        The integrator's message.
    nfev : int
        Number of closed-loop evaluations.
    """

    t: FloatArray
    pose: FloatArray
    u: FloatArray
    controller: Controller
    start: FloatArray
    goal: FloatArray
    method: str
    success: bool = True
    message: str = ""
    nfev: int = 0
    extra: dict[str, Any] = field(default_factory=dict)
    pose_goal: FloatArray | None = None

    @property
    def v(self) -> FloatArray:
        """Linear speed column, m/s."""
        return self.u[:, 0]

    @property
    def omega(self) -> FloatArray:
        """Angular speed column, rad/s."""
        return self.u[:, 1]

    @property
    def params(self) -> dict[str, Any]:
        """Run parameters: controller name and parameters, start, goal, method."""
        return {
            "controller": self.controller.name,
            **self.controller.params,
            "start": [float(a) for a in self.start],
            "goal": [float(a) for a in self.goal],
            "method": self.method,
            **self.extra,
        }

    def goal_frame(self) -> FloatArray:
        """Poses in the goal frame, shape (n, 3), as integrated (full relative precision)."""
        if self.pose_goal is not None:
            return self.pose_goal
        return to_goal_frame(self.pose, self.goal)

    def polar(self) -> PolarState:
        """The paper's ``(r, theta_d, alpha, b1, b2)`` along the run (goal frame)."""
        return polar_state(self.goal_frame())

    def pose_error(self, index: int = -1) -> tuple[float, float]:
        """``(position error [m], |heading error| [rad])`` at row ``index`` (default: last)."""
        q = self.goal_frame()[index]
        return float(math.hypot(q[0], q[1])), float(abs(wrap_angle(q[2])))

    def at(self, t: float) -> FloatArray:
        """Pose at output time ``t`` (s), which must be one of the rows."""
        hits = np.flatnonzero(np.isclose(self.t, t, rtol=0.0, atol=1e-12 * max(1.0, abs(t))))
        if hits.size == 0:
            raise TBGInputError(f"t={t!r} is not an output time of this run")
        return np.asarray(self.pose[hits[0]], dtype=np.float64)

    # -- output ------------------------------------------------------------------------
    def table(self) -> FloatArray:
        """The run as one array with columns ``t, x, y, theta, v, omega``."""
        return np.column_stack([self.t, self.pose, self.u])

    def to_csv(self, path: str | Path | None = None) -> str:
        """CSV, header ``t,x,y,theta,v,omega`` (SI units, rad); written atomically if ``path``."""
        lines = [",".join(CSV_COLUMNS)]
        lines += [",".join(repr(float(c)) for c in row) for row in self.table()]
        text = "\n".join(lines) + "\n"
        if path is not None:
            atomic_write_text(path, text)
        return text

    def to_json(self, path: str | Path | None = None) -> str:
        """JSON: the CSV's columns as arrays plus ``params``; written atomically if ``path``."""
        doc: dict[str, Any] = {
            name: col.tolist() for name, col in zip(CSV_COLUMNS, self.table().T, strict=True)
        }
        doc["params"] = self.params
        text = json.dumps(doc, indent=1) + "\n"
        if path is not None:
            atomic_write_text(path, text)
        return text

    def plot(self, path: str | Path | None = None, **kw: Any) -> Figure:
        """Path in the plane with the robot drawn, and ``v(t)``, ``omega(t)``, ``r(t)``.

        See :func:`tbgcontrol.plotting.plot_run`; saved atomically when ``path`` is given.
        """
        from .plotting import plot_run

        return plot_run(self, path, **kw)


def output_times(t_end: float, dt: float, tf: float | None = None) -> FloatArray:
    """Rows every ``dt`` from 0, with exact rows at ``tf`` (if ``<= t_end``) and ``t_end``.

    Parameters
    ----------
    t_end : float
        Last time, s.
    dt : float
        Spacing, s.
    tf : float, optional
        Arrival time that must have its own row, s.
    """
    n = math.floor(t_end / dt * (1.0 + 1e-12))
    grid = dt * np.arange(n + 1, dtype=np.float64)
    must = [t_end] + ([tf] if tf is not None and tf <= t_end else [])
    keep = np.ones(grid.shape, dtype=bool)
    for m in must:
        keep &= np.abs(grid - m) > 1e-9 * dt
    return np.unique(np.concatenate([grid[keep], must]))


def simulate(
    controller: Controller,
    start: ArrayLike,
    *,
    t_end: float | None = None,
    dt: float | None = None,
    t_eval: ArrayLike | None = None,
    rtol: float = 1e-12,
    rate: float | None = None,
    sampled_law: str | None = None,
) -> SimulationResult:
    """Simulate the unicycle (1) under ``controller`` from ``start``.

    Parameters
    ----------
    controller : Controller
        Any law with the :class:`~tbgcontrol.controllers.Controller` interface.
    start : array_like, shape (3,)
        Start pose ``(x [m], y [m], theta [rad])``, world frame.
    t_end : float, optional
        Last output time, s. Default: the controller's ``tf``; required for laws without
        a time base.
    dt : float, optional
        Output spacing, s. Default ``tf / 1000`` (or ``t_end / 1000``).
    t_eval : array_like, optional
        Explicit output times (s, ascending, >= 0), instead of ``dt``.
    rtol : float
        Relative tolerance of the integrator.
    rate : float, optional
        Sample rate of a zero-order hold, Hz: the command is computed at each sample and
        held, and the plant moves along the exact arc (or segment) in between. Output rows
        are the sample instants (and every ``dt`` in between if ``dt`` is given).
    sampled_law : {"exact", "naive"}, optional
        With ``rate`` and the TBG law: ``"exact"`` (default) is the sampled-data law of
        :meth:`~tbgcontrol.robot_loop.TBGRobotController.sample_command`, exact at the
        samples; ``"naive"`` holds law (19). Other laws are always held as they are.

    Returns
    -------
    SimulationResult
        The run; ``result.t``, ``result.pose``, ``result.u``.

    Examples
    --------
    >>> from tbgcontrol import TBGController, simulate
    >>> run = simulate(TBGController.from_params(tf=1.0, beta=0.75), (3.0, 4.0, 2.0))
    >>> bool(run.pose_error()[0] < 1e-8 * 5.0)
    True
    """
    if not isinstance(controller, Controller):
        raise TBGInputError(f"controller must be a Controller, got {controller!r}")
    p0 = single_pose(start, "start")
    controller.reset(0.0, p0)
    tb = controller.timebase
    if t_end is None and t_eval is not None:
        t_end = float(np.max(np.asarray(t_eval, dtype=np.float64)))
    if t_end is None:
        if tb is None:
            raise TBGInputError(
                f"t_end is required for controller {controller.name!r} (it has no tf)"
            )
        t_end = tb.tf
    t_end = positive_float(t_end, "t_end")
    rtol = positive_float(rtol, "rtol")
    if rate is not None:
        return _simulate_sampled(
            controller,
            p0,
            t_end,
            positive_float(rate, "rate"),
            sampled_law,
            None if dt is None else positive_float(dt, "dt"),
        )
    if sampled_law is not None:
        raise TBGInputError("sampled_law needs rate (a sampled-data run)")
    if t_eval is None:
        step = positive_float(dt, "dt") if dt is not None else (tb.tf if tb else t_end) / 1000.0
        times = output_times(t_end, step, tb.tf if tb else None)
    else:
        times = np.asarray(t_eval, dtype=np.float64).ravel()
        if times.size == 0 or not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
            raise TBGInputError("t_eval must be finite, non-empty and ascending")
        if times[0] < 0:
            raise TBGInputError(f"t_eval must be >= 0, got {times[0]!r}")
        t_end = max(t_end, float(times[-1]))
    # Integrated in the goal frame: the pose error keeps its relative precision down to
    # 1e-20 r0 and beyond, where world coordinates near a goal at (1, 2) would be noise.
    q0 = to_goal_frame(p0, controller.goal)
    scale = max(1.0, float(np.hypot(q0[0], q0[1])))
    if tb is not None:
        pose_at, info = _integrate_timebase(controller, tb, q0, t_end, rtol, scale)
        method = "DOP853 in s = ln xi (TBG time), mapped to t by the closed form"
    else:
        pose_at, info = _integrate_time(controller, q0, t_end, rtol, scale)
        method = "DOP853 in t"
    pose_goal = pose_at(times)
    pose = from_goal_frame(pose_goal, controller.goal)
    if times[0] == 0.0:
        pose[0] = p0  # the exact start, not its round trip through the goal frame
    v, w = controller.law(times, pose_goal)
    return SimulationResult(
        t=times,
        pose=pose,
        u=np.column_stack([v, w]),
        controller=controller,
        start=p0,
        goal=controller.goal.copy(),
        method=method,
        success=bool(info["success"]),
        message=str(info["message"]),
        nfev=int(info["nfev"]),
        pose_goal=pose_goal,
    )


PoseFunction = Callable[[FloatArray], FloatArray]


def _integrate_time(
    controller: Controller, p0: FloatArray, t_end: float, rtol: float, scale: float
) -> tuple[PoseFunction, dict[str, Any]]:
    def rhs(t: float, y: FloatArray) -> FloatArray:
        v, w = controller.law(np.asarray(t), y)
        return np.array([v * math.cos(y[2]), v * math.sin(y[2]), w])

    sol = solve_ivp(
        rhs,
        (0.0, t_end),
        p0,
        method="DOP853",
        rtol=rtol,
        atol=rtol * 1e-2 * scale,
        dense_output=True,
    )

    def pose_at(times: FloatArray) -> FloatArray:
        return np.asarray(sol.sol(np.clip(times, 0.0, t_end)).T, dtype=np.float64)

    return pose_at, {"success": sol.success, "message": sol.message, "nfev": sol.nfev}


def s_stop(tb: TimeBaseGenerator) -> float:
    """Where the s-integration of a TBG run ends: ``ln xi`` at ``tf - 1e-13 tf``, >= -60."""
    xi_stop = float(tb.xi(tb.tf * (1.0 - _TAU_STOP)))
    return max(math.log(xi_stop) if xi_stop > 0.0 else _S_FLOOR, _S_FLOOR)


def log_xi(tb: TimeBaseGenerator, t: ArrayLike) -> FloatArray:
    """``ln xi(t)``, accurate near ``t = 0`` (via ``log1p(-(1 - xi))``); ``-inf`` at ``tf``."""
    xi, om = tb.xi_pair(t)
    with np.errstate(divide="ignore"):
        return np.where(xi > 0.5, np.log1p(-om), np.log(xi))


def _integrate_timebase(
    controller: Controller,
    tb: TimeBaseGenerator,
    p0: FloatArray,
    t_end: float,
    rtol: float,
    scale: float,
) -> tuple[PoseFunction, dict[str, Any]]:
    s_last = s_stop(tb) if t_end >= tb.tf else max(float(log_xi(tb, t_end)), s_stop(tb))

    def rhs(s: float, y: FloatArray) -> FloatArray:
        t = float(tb.time_at_log(s))
        g = float(tb.gain(t))
        if not (math.isfinite(g) and g < 0.0):
            return np.zeros(3)
        v, w = controller.law(np.asarray(t), y)
        return np.asarray(unicycle_rates(y, v, w), dtype=np.float64) / g

    if s_last < _S_START:
        sol = solve_ivp(
            rhs,
            (_S_START, s_last),
            p0,
            method="DOP853",
            rtol=rtol,
            atol=rtol * 1e-2 * scale,
            dense_output=True,
        )
        info = {"success": sol.success, "message": sol.message, "nfev": sol.nfev}
        dense = sol.sol
        y_last = sol.y[:, -1]
    else:
        info = {"success": True, "message": "no motion before t_end", "nfev": 0}
        dense = None
        y_last = p0

    def pose_at(times: FloatArray) -> FloatArray:
        s = log_xi(tb, times)
        out = np.empty((times.size, 3))
        before = s >= _S_START
        after = s <= s_last
        mid = ~before & ~after
        out[before] = p0
        out[after] = y_last
        if dense is not None and np.any(mid):
            out[mid] = dense(s[mid]).T
        return out

    return pose_at, info


SAMPLED_LAWS = ("exact", "naive")
Command = Callable[[float, FloatArray], tuple[float, float]]


def _sample_bounds(t_end: float, h: float, tf: float | None) -> FloatArray:
    """Sample instants k h up to t_end, with t_end (and tf, where a run ends) added."""
    n = math.floor(t_end / h * (1.0 + 1e-12))
    marks = [k * h for k in range(n + 1)] + [t_end]
    if tf is not None and tf < t_end:
        marks.append(tf)
    bounds: FloatArray = np.unique(np.array(marks, dtype=float))
    keep = np.concatenate([[True], np.diff(bounds) > 1e-12 * h])
    out: FloatArray = bounds[keep]
    return out


def _zero_order_hold(
    goal: FloatArray,
    p0: FloatArray,
    bounds: FloatArray,
    rows_t: FloatArray,
    command: Command,
    measure: Callable[[FloatArray], FloatArray] | None = None,
    disturbance: Callable[[float], tuple[float, float]] | None = None,
    push: tuple[float, float, float, float] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Hold ``command(t_k, measured world pose)`` over each sample, exact arcs between.

    The plant runs in the goal frame; ``disturbance(t_k)`` (m/s, rad/s) is added to the
    held command; ``push = (t, dx, dy, dtheta)`` displaces the world pose at the first sample at
    or after ``t``. Returns goal-frame poses and the held commands at ``rows_t``.
    """
    from .robot_loop import arc

    q = to_goal_frame(p0, goal)
    x, y, th = float(q[0]), float(q[1]), float(q[2])
    out_pose = np.empty((rows_t.size, 3))
    out_u = np.empty((rows_t.size, 2))
    pushed = push is None
    h_min = float(np.min(np.diff(bounds))) if bounds.size > 1 else 1.0
    j = 0
    for k in range(bounds.size):
        t_k = float(bounds[k])
        t_next = float(bounds[k + 1]) if k + 1 < bounds.size else math.inf
        if not pushed and push is not None and t_k >= push[0] - 1e-12:
            world = from_goal_frame(np.array([x, y, th]), goal) + np.asarray(push[1:])
            x, y, th = (float(c) for c in to_goal_frame(world, goal))
            pushed = True
        world = from_goal_frame(np.array([x, y, th]), goal)
        v, w = command(t_k, measure(world) if measure is not None else world)
        dv, dw = (0.0, 0.0) if disturbance is None else disturbance(t_k)
        va, wa = v + dv, w + dw
        while j < rows_t.size and rows_t[j] < t_next - 1e-12 * h_min:
            out_pose[j] = arc(x, y, th, va, wa, float(rows_t[j]) - t_k)
            out_u[j] = (v, w)
            j += 1
        if math.isfinite(t_next):
            x, y, th = arc(x, y, th, va, wa, t_next - t_k)
    return out_pose, out_u


def _simulate_sampled(
    controller: Controller,
    p0: FloatArray,
    t_end: float,
    rate: float,
    law: str | None,
    dt: float | None,
) -> SimulationResult:
    """Zero-order hold at ``rate`` Hz, exact arcs in between (see :func:`simulate`)."""
    from .robot_loop import TBGRobotController

    tb = controller.timebase
    if law is None:
        law = "exact" if tb is not None else "naive"
    if law not in SAMPLED_LAWS:
        raise TBGInputError(f"sampled_law must be one of {SAMPLED_LAWS}, got {law!r}")
    if law == "exact" and tb is None:
        raise TBGInputError(
            f"the exact sampled-data law is the TBG law's; {controller.name!r} "
            "can only be held (sampled_law='naive')"
        )
    h = 1.0 / rate
    bounds = _sample_bounds(t_end, h, tb.tf if tb is not None else None)
    rows_t = bounds if dt is None else np.union1d(bounds, output_times(t_end, dt))
    if law == "exact" and tb is not None:
        loop = TBGRobotController(
            tb.tf, tb.beta, controller.goal, b1_floor=getattr(controller, "b1_floor", 1e-4)
        )
        loop.start(0.0, p0)

        def command(t: float, pose: FloatArray) -> tuple[float, float]:
            return loop.sample_command(t, pose, h)
    else:

        def command(t: float, pose: FloatArray) -> tuple[float, float]:
            vv, ww = controller(t, pose)
            return float(vv), float(ww)

    out_pose, out_u = _zero_order_hold(controller.goal, p0, bounds, rows_t, command)
    return _sampled_result(
        controller,
        p0,
        rows_t,
        out_pose,
        out_u,
        bounds.size,
        f"zero-order hold at {rate:g} Hz, exact arcs; {law} sampled law",
        {"rate": rate, "sampled_law": law},
    )


def _sampled_result(
    controller: Controller,
    p0: FloatArray,
    rows_t: FloatArray,
    out_pose: FloatArray,
    out_u: FloatArray,
    n: int,
    method: str,
    extra: dict[str, Any],
) -> SimulationResult:
    pose = from_goal_frame(out_pose, controller.goal)
    pose[0] = p0
    return SimulationResult(
        t=rows_t,
        pose=pose,
        u=out_u,
        controller=controller,
        start=p0,
        goal=controller.goal.copy(),
        method=method,
        message="sampled-data run",
        nfev=int(n),
        extra=extra,
        pose_goal=out_pose,
    )


def _disturbance_fn(
    d: tuple[float, float] | Callable[[float], tuple[float, float]] | None,
) -> Callable[[float], tuple[float, float]] | None:
    if d is None or callable(d):
        return d
    try:
        dv, dw = (float(c) for c in d)
    except (TypeError, ValueError):
        raise TBGInputError(f"disturbance must be (dv, domega) or a function, got {d!r}") from None
    if not (math.isfinite(dv) and math.isfinite(dw)):
        raise TBGInputError(f"disturbance must be finite, got {d!r}")
    return lambda t: (dv, dw)


def _push_spec(p: ArrayLike | None) -> tuple[float, float, float, float] | None:
    if p is None:
        return None
    a = np.asarray(p, dtype=float)
    if a.shape != (4,) or not np.all(np.isfinite(a)):
        raise TBGInputError(f"push must be four finite numbers (t, dx, dy, dtheta), got {p!r}")
    return float(a[0]), float(a[1]), float(a[2]), float(a[3])


def simulate_loop(
    loop: TBGRobotController,
    start: ArrayLike,
    rate: float,
    t_end: float | None = None,
    *,
    dt: float | None = None,
    noise: tuple[float, float] | None = None,
    seed: int | None = None,
    disturbance: tuple[float, float] | Callable[[float], tuple[float, float]] | None = None,
    push: tuple[float, float, float, float] | None = None,
) -> SimulationResult:
    """Run a :class:`~tbgcontrol.robot_loop.TBGRobotController` as a robot would.

    At ``rate`` Hz the loop measures the pose (with Gaussian noise ``noise = (sigma_xy [m],
    sigma_theta [rad])``, seeded by ``seed``), calls ``loop.sample_command``, and the plant
    holds the command plus a velocity disturbance along exact arcs: ``disturbance`` is a
    constant ``(dv [m/s], domega [rad/s])`` or a function of the sample time ``t`` (s)
    returning one (held over the sample like the command).
    ``push = (t, dx, dy, dtheta)`` shoves the robot once at time ``t`` (s). The loop is
    started at ``t = 0`` from ``start``.

    Returns
    -------
    SimulationResult
        True poses at the samples; ``u`` the commands sent.
    """
    from .robot_loop import TBGRobotController

    if not isinstance(loop, TBGRobotController):
        raise TBGInputError(f"loop must be a TBGRobotController, got {loop!r}")
    p0 = single_pose(start, "start")
    rate = positive_float(rate, "rate")
    loop.start(0.0, p0)
    tf = loop.tf
    t_end = loop.tf if t_end is None else positive_float(t_end, "t_end")
    h = 1.0 / rate
    bounds = _sample_bounds(t_end, h, loop.tf)
    rows_t = (
        bounds if dt is None else np.union1d(bounds, output_times(t_end, positive_float(dt, "dt")))
    )
    rng = np.random.default_rng(seed)
    measure = None
    if noise is not None:
        sxy = nonnegative_float(noise[0], "sigma_xy")
        sth = nonnegative_float(noise[1], "sigma_theta")

        def measure(world: FloatArray) -> FloatArray:
            noisy: FloatArray = world + rng.normal(0.0, 1.0, 3) * np.array([sxy, sxy, sth])
            return noisy

    out_pose, out_u = _zero_order_hold(
        np.asarray(loop.goal),
        p0,
        bounds,
        rows_t,
        lambda t, p: loop.sample_command(t, p, h),
        measure,
        _disturbance_fn(disturbance),
        _push_spec(push),
    )
    from .controllers import TBGController

    ctrl = TBGController(TimeBaseGenerator(tf, loop.beta), loop.goal)
    return _sampled_result(
        ctrl,
        p0,
        rows_t,
        out_pose,
        out_u,
        bounds.size,
        f"robot loop at {rate:g} Hz, exact arcs, noise {noise}",
        {"rate": rate, "noise": noise, "seed": seed, "runs": loop.runs, "delay": loop.delay},
    )
