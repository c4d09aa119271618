"""``simulate(controller, start, ...)``: the one front door for closed-loop runs.

A continuous run integrates the unicycle (1) under the law (:mod:`.continuous`); with
``rate`` the run is sampled-data: the controller's ``sample_command`` is held over each
sample along exact arcs (:mod:`.sampled`), with optional measurement noise, velocity
disturbances and a push. The result holds the controller that ran.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import (
    FloatArray,
    nonnegative_float,
    positive_float,
    real_array,
    seed_value,
    single_pose,
)
from ..controllers.base import Controller
from ..controllers.tbg import TBGController
from ..errors import TBGInputError, TBGWarning
from ..geometry import _from_goal_frame, to_goal_frame, wrap
from ..law import law19
from ..robot.loop import TBGRobotController
from .continuous import integrate_reduced_tbg, integrate_time, integrate_timebase
from .result import SimulationResult, _output_times
from .sampled import Disturbance, disturbance_fn, push_spec, sample_bounds, zero_order_hold

SAMPLED_LAWS = ("exact", "naive")
#: fewer samples than this over ``tf`` warn: one held command (one arc) can reach the goal
#: position but not its heading too (the exact sampled-data law arrives exactly from two)
MIN_SAMPLES = 2
#: Start headings up to this (rad) keep their turns in the theta column (its resolution there
#: is 1e-10 rad); beyond, the column starts from the heading reduced modulo 2 pi.
_TURNS_KEPT = 1e6
#: ``|b1|`` floor of the reduced form's commands: none in effect (b1 = 0 only at t = 0,
#: where xi' = 0 and the command is 0).
_EXACT_FLOOR = 1e-300
METHODS = ("reduced", "cartesian")


class _FunctionController(Controller):
    """A plain callable ``f(t, pose) -> (v, omega)`` (world frame) as a controller."""

    name = "function"

    def __init__(self, fn: Callable[[float, FloatArray], tuple[float, float]], goal: ArrayLike):
        super().__init__(goal)
        self.fn = fn

    def law(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray]:
        world = _from_goal_frame(pose, self.goal)  # (an integrator's state: no checks)
        tt = np.broadcast_to(np.asarray(t, dtype=np.float64), world.shape[:-1])
        flat_t, flat_p = tt.ravel(), world.reshape(-1, 3)
        out = np.array([self.fn(float(a), p) for a, p in zip(flat_t, flat_p, strict=True)])
        out = out.reshape(-1, 2)
        if not np.all(np.isfinite(out)):
            raise TBGInputError(f"the controller function returned a non-finite command {out!r}")
        return out[:, 0].reshape(tt.shape), out[:, 1].reshape(tt.shape)


#: loosest relative tolerance of a continuous run (rtol = 1 ended 8.8e7 m off, reported a
#: success)
RTOL_MAX = 1e-3
#: with t_end defaulted, a robot loop's run is simulated again to its later arrival (the
#: governor, a re-plan) up to this many times
GOVERNED_RERUNS = 3


def simulate(
    controller: Controller | Callable[[float, FloatArray], tuple[float, float]],
    start: ArrayLike,
    *,
    goal: ArrayLike | None = None,
    t_end: float | None = None,
    dt: float | None = None,
    t_eval: ArrayLike | None = None,
    rtol: float | None = None,
    method: str | None = None,
    rate: float | None = None,
    sampled_law: str | None = None,
    noise: tuple[float, float] | None = None,
    seed: int | None = None,
    disturbance: Disturbance | None = None,
    push: ArrayLike | None = None,
) -> SimulationResult:
    """Simulate the unicycle (1) under ``controller`` from ``start``.

    Parameters
    ----------
    controller : Controller or callable
        Any law with the :class:`~tbgcontrol.controllers.Controller` interface (a name from
        the registry goes through :func:`~tbgcontrol.make_controller` first), or a plain
        function ``f(t [s], pose) -> (v [m/s], omega [rad/s])`` of world poses (then
        ``goal`` says where the run should end, for the result's errors, and ``t_end`` is
        required).
    start : array_like, shape (3,)
        One start pose ``(x [m], y [m], theta [rad])``, world frame. For many starts at once
        use :func:`~tbgcontrol.simulate_batch`.
    goal : array_like, shape (3,), optional
        Only with a plain function (a controller carries its goal).
    t_end : float, optional
        Last output time, s. Default: the controller's ``tf``; required for laws without a
        time base. A :class:`~tbgcontrol.TBGRobotController` whose arrival moves later
        during the run (its governor, a re-plan) is run again to it (up to
        ``GOVERNED_RERUNS`` = 3 times; with noise and no ``seed``, on fresh noise).
    dt : float, optional
        Output spacing, s. Default ``tf / 1000`` (or ``t_end / 1000``). With ``rate``: rows
        every ``dt`` in addition to the samples.
    t_eval : array_like, optional
        Explicit output times (s, ascending, >= 0), instead of ``dt``.
    rtol : float, optional
        Relative tolerance of the integrator, in (0, 1e-3]; not for sampled runs. Default
        1e-12 (DOP853),
        and for the reduced form of law (19) 1e-10 per step, which keeps the path within
        about 2e-9 rad of the exact one (``r = r0 xi`` and ``alpha = alpha0 xi`` hold
        exactly by construction there).
    method : {"reduced", "cartesian"}, optional
        For law (19) (:class:`~tbgcontrol.TBGController`): ``"reduced"`` (default) integrates
        the reduced ODE and maps the pose in closed form; ``"cartesian"`` integrates the
        Cartesian closed loop in ``s = ln xi`` (DOP853), an independent check. The reduced
        form is law (19) exactly; the controller's ``b1_floor`` (a bound on the command a
        robot receives at a singular pose, ``|b1| < 1e-4``) enters only the Cartesian one.
    rate : float, optional
        Sample rate of a zero-order hold, Hz: a sampled-data run.
    sampled_law : {"exact", "naive"}, optional
        With ``rate`` and the TBG law: ``"exact"`` (default) is the sampled-data law of
        :meth:`~tbgcontrol.TBGRobotController.sample_command`; ``"naive"`` holds law (19).
        A :class:`~tbgcontrol.TBGRobotController` (or any other controller) runs its own
        ``sample_command``.
    noise : (float, float), optional
        With ``rate``: Gaussian measurement noise ``(sigma_xy [m], sigma_theta [rad])``.
    seed : int, optional
        Seed of the noise.
    disturbance : (float, float) or callable, optional
        With ``rate``: a velocity disturbance ``(dv [m/s], domega [rad/s])`` added to every
        held command, or a function of the sample time returning one.
    push : (t, dx, dy, dtheta), optional
        With ``rate``: the robot is displaced once, at the first sample at or after ``t`` (s).

    Returns
    -------
    SimulationResult
        The run; ``result.t``, ``result.pose``, ``result.u``, ``result.controller`` (the one
        that ran).

    Notes
    -----
    The start heading is used modulo 2 pi relative to the goal heading (``theta - goal``
    is wrapped into ``[-pi, pi)`` before anything else, so that a heading of 1e17 rad is a
    heading, not a loss of precision). The ``theta`` column is continuous from the given
    start for ``|theta| <= 1e6`` rad, and from the reduced one beyond (a float of 1e17 rad
    has a resolution of 16 rad); the errors (:meth:`SimulationResult.pose_error`) always come
    from the wrapped goal-frame run.

    Examples
    --------
    >>> from tbgcontrol import TBGController, simulate
    >>> run = simulate(TBGController(tf=1.0, beta=0.75), (3.0, 4.0, 2.0))
    >>> bool(run.pose_error()[0] < 1e-8 * 5.0)
    True
    """
    kw: dict[str, Any] = dict(
        goal=goal, dt=dt, t_eval=t_eval, rtol=rtol, method=method, rate=rate,
        sampled_law=sampled_law, noise=noise, seed=seed, disturbance=disturbance, push=push,
    )  # fmt: skip
    res = _simulate_once(controller, start, t_end=t_end, **kw)
    if t_end is None and t_eval is None and isinstance(res.controller, TBGRobotController):
        # the loop's arrival moved on during the run (the governor, a re-plan): run to it
        for _ in range(GOVERNED_RERUNS):
            tf_run = float(res.controller.tf)
            if not tf_run > float(res.t[-1]) * (1.0 + 1e-12):
                break
            with warnings.catch_warnings():  # (the first run gave them)
                warnings.simplefilter("ignore")
                res = _simulate_once(controller, start, t_end=tf_run, **kw)
    return res


def _simulate_once(
    controller: Controller | Callable[[float, FloatArray], tuple[float, float]],
    start: ArrayLike,
    *,
    goal: ArrayLike | None = None,
    t_end: float | None = None,
    dt: float | None = None,
    t_eval: ArrayLike | None = None,
    rtol: float | None = None,
    method: str | None = None,
    rate: float | None = None,
    sampled_law: str | None = None,
    noise: tuple[float, float] | None = None,
    seed: int | None = None,
    disturbance: Disturbance | None = None,
    push: ArrayLike | None = None,
) -> SimulationResult:
    """:func:`simulate` to the given (or the controller's initial) ``t_end``."""
    if not isinstance(controller, Controller):
        if not callable(controller):
            raise TBGInputError(
                "controller must be a Controller (TBGController, TBGRobotController, ...) "
                f"or a function f(t, pose) -> (v, omega), got {controller!r}"
            )
        controller = _FunctionController(controller, (0.0, 0.0, 0.0) if goal is None else goal)
    elif goal is not None:
        raise TBGInputError("goal= is only for a plain function; a controller carries its goal")
    p_in = single_pose(start, "start")
    # headings modulo 2 pi relative to the goal, first: theta = 1e17 is a heading, not a number
    p0 = p_in.copy()
    p0[2] = controller.goal[2] + wrap(float(p_in[2] - controller.goal[2]))
    if abs(p_in[2]) > _TURNS_KEPT:  # a float there cannot resolve the core accuracy (1e-7 rad)
        p_in = p0
    controller.start(0.0, p0)  # may stretch a robot controller's tf to its limits
    tb = controller.timebase
    if t_eval is not None:
        times = real_array(t_eval, "t_eval").ravel()
        if times.size == 0:
            raise TBGInputError("t_eval must not be empty")
        if np.any(np.diff(times) < 0):
            raise TBGInputError("t_eval must be ascending")
        if times[0] < 0:
            raise TBGInputError(f"t_eval must be >= 0, got {times[0]!r}")
        if dt is not None:
            raise TBGInputError("give dt or t_eval, not both")
        if t_end is None:
            t_end = float(times[-1])
    run_tf = getattr(controller, "tf", None)  # a multi-phase run (docking) has a tf, no TBG
    if t_end is None and tb is None and isinstance(run_tf, float) and math.isfinite(run_tf):
        t_end = run_tf
    if t_end is None:
        if tb is None:
            raise TBGInputError(
                f"t_end is required for controller {controller.name!r} (it has no tf)"
            )
        t_end = tb.tf
    t_end = positive_float(t_end, "t_end")
    if t_eval is not None and t_end < float(times[-1]):
        raise TBGInputError(f"t_end = {t_end} is before the last t_eval {float(times[-1])}")
    step = None if dt is None else positive_float(dt, "dt")
    if rate is not None:
        if rtol is not None:
            raise TBGInputError("rtol is for continuous runs; a sampled run has no integrator")
        if method is not None:
            raise TBGInputError("method is for continuous runs of law (19), not with rate")
        hz = positive_float(rate, "rate")
        if not math.isfinite(1.0 / hz):
            raise TBGInputError(f"rate is too small: its period 1/rate overflows, got {rate!r}")
        return _simulate_sampled(
            controller,
            p_in,
            p0,
            t_end,
            hz,
            sampled_law,
            step,
            None if t_eval is None else times,
            noise,
            seed,
            disturbance,
            push,
        )
    for name, value in (
        ("sampled_law", sampled_law),
        ("noise", noise),
        ("seed", seed),
        ("disturbance", disturbance),
        ("push", push),
    ):
        if value is not None:
            raise TBGInputError(f"{name} needs rate (a sampled-data run)")
    tol = 1e-12 if rtol is None else positive_float(rtol, "rtol")
    if tol > RTOL_MAX:
        raise TBGInputError(
            f"rtol must lie in (0, {RTOL_MAX:g}] (looser, the integrator's error control "
            f"lets the path go anywhere), got {rtol!r}"
        )
    tol_reduced = 1e-10 if rtol is None else tol
    if t_eval is None:
        spacing = step if step is not None else (tb.tf if tb else t_end) / 1000.0
        times = _output_times(t_end, spacing, tb.tf if tb else None)
    q0 = to_goal_frame(p0, controller.goal)  # (refuses a start too far out to express)
    q0[2] = wrap(float(q0[2]))
    scale = max(1e-300, float(np.hypot(q0[0], q0[1])))
    is_law19 = isinstance(controller, TBGController) and type(controller).law is TBGController.law
    if method is not None and method not in METHODS:
        raise TBGInputError(f"method must be one of {METHODS}, got {method!r}")
    if method == "reduced" and not is_law19:
        raise TBGInputError(f"method='reduced' is for law (19) only, not {controller.name!r}")
    if tb is not None and is_law19 and method != "cartesian":
        assert isinstance(controller, TBGController)
        pose_at, info = integrate_reduced_tbg(controller.clock, q0, tol_reduced)
        how = "reduced ODE in s = ln xi (Dormand-Prince 5(4)), closed-form pose and time map"
    elif tb is not None:
        floor = controller.b1_floor if is_law19 else None  # type: ignore[attr-defined]
        pose_at, info = integrate_timebase(controller, tb, q0, t_end, tol, scale, floor)
        how = "DOP853 in s = ln xi (TBG time), mapped to t by the closed form"
    else:
        pose_at, info = integrate_time(controller, q0, t_end, tol, scale)
        how = "DOP853 in t"
    pose_goal = pose_at(times)
    pose = _from_goal_frame(pose_goal, controller.goal)
    pose[:, 2] += p_in[2] - p0[2]  # the user's turns back: theta continuous from the start
    if times[0] == 0.0:
        pose[0] = p_in  # the exact start, not its round trip through the goal frame
    if how.startswith("reduced"):
        assert isinstance(controller, TBGController)
        # the reduced form is law (19) exactly: its commands, without the robot's b1 floor;
        # where they overflow (b1 from a pose millions of km out cancels to 0), law (19)'s
        # commands from the reduced state itself (b1 = cos psi of the path)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            v, w = law19(controller.clock.gain_array(times), pose_goal, _EXACT_FLOOR)
        bad = ~(np.isfinite(v) & np.isfinite(w))
        if bad.any() and "commands" in info:
            v[bad], w[bad] = (c[bad] for c in info["commands"](times))
    else:
        v, w = controller.law(times, pose_goal)
    return SimulationResult(
        t=times,
        pose=pose,
        u=np.column_stack([v, w]),
        controller=controller,
        start=p_in,
        goal=controller.goal.copy(),
        method=how,
        success=bool(info["success"]),
        message=str(info["message"]),
        nfev=int(info["nfev"]),
        pose_goal=pose_goal,
    )


def _simulate_sampled(
    controller: Controller,
    p_in: FloatArray,
    p0: FloatArray,
    t_end: float,
    rate: float,
    law: str | None,
    dt: float | None,
    t_eval: FloatArray | None,
    noise: tuple[float, float] | None,
    seed: int | None,
    disturbance: Disturbance | None,
    push: ArrayLike | None,
) -> SimulationResult:
    """Zero-order hold at ``rate`` Hz, exact arcs in between (see :func:`simulate`)."""
    runner: Controller = controller
    if isinstance(controller, TBGRobotController):
        if law is not None:
            raise TBGInputError(
                "sampled_law is for TBGController; a TBGRobotController runs its own"
            )
        law = "robot"
    elif isinstance(controller, TBGController):
        law = "exact" if law is None else law
        if law not in SAMPLED_LAWS:
            raise TBGInputError(f"sampled_law must be one of {SAMPLED_LAWS}, got {law!r}")
        if law == "exact":
            runner = TBGRobotController(
                controller.tbg.tf,
                controller.tbg.beta,
                controller.goal,
                b1_floor=controller.b1_floor,
            )
    else:
        if law == "exact":
            raise TBGInputError(
                f"the exact sampled-data law is the TBG law's; {controller.name!r} "
                "can only be held (sampled_law='naive')"
            )
        if law is not None and law not in SAMPLED_LAWS:
            raise TBGInputError(f"sampled_law must be one of {SAMPLED_LAWS}, got {law!r}")
        own = type(controller).sample_command is not Controller.sample_command
        law = "own" if own and law is None else "naive"
    h = 1.0 / rate
    if runner is not controller:
        runner.start(0.0, p0)
    tf_run = runner.timebase.tf if runner.timebase is not None else getattr(runner, "tf", None)
    tf_run = tf_run if isinstance(tf_run, float) else None
    if tf_run is not None and tf_run * rate < MIN_SAMPLES:
        warnings.warn(
            f"rate {rate:g} Hz gives {tf_run * rate:.3g} samples over tf = {tf_run:g} s: "
            f"below {MIN_SAMPLES} one held arc cannot reach the goal heading as well",
            TBGWarning,
            stacklevel=3,
        )
    bounds = sample_bounds(t_end, h, tf_run)
    if t_eval is not None:
        rows_t = np.union1d(bounds, t_eval)
    elif dt is not None:
        rows_t = np.union1d(bounds, _output_times(t_end, dt, tf_run))
    else:
        rows_t = bounds
    rows_t = _dedupe(rows_t, min(h, t_end))
    measure = None
    if noise is not None:
        try:
            sx, st = noise
        except (TypeError, ValueError):
            raise TBGInputError(f"noise must be (sigma_xy, sigma_theta), got {noise!r}") from None
        sxy = nonnegative_float(sx, "sigma_xy")
        sth = nonnegative_float(st, "sigma_theta")
        rng = np.random.default_rng(seed_value(seed))

        def measure(world: FloatArray) -> FloatArray:
            noisy: FloatArray = world + rng.normal(0.0, 1.0, 3) * np.array([sxy, sxy, sth])
            return noisy

    elif seed is not None:
        raise TBGInputError("seed needs noise")
    if law == "naive":

        def command(t: float, pose: FloatArray) -> tuple[float, float]:
            return runner.command(t, pose)
    else:
        # each command is held until the next sample instant: a period, or less before the
        # sample simulate adds at tf (the loop designs its last arc over what it is held)
        holds = np.append(np.diff(bounds), h)

        def command(t: float, pose: FloatArray) -> tuple[float, float]:
            k = int(np.searchsorted(bounds, t))
            hold = float(holds[k]) if k < holds.size and holds[k] > 0.0 else h
            return runner.sample_command(t, pose, hold if hold < h else h)

    out_pose, out_u = zero_order_hold(
        controller.goal,
        p0,
        bounds,
        rows_t,
        command,
        measure,
        disturbance_fn(disturbance),
        push_spec(push),
    )
    pose = _from_goal_frame(out_pose, controller.goal)
    pose[:, 2] += p_in[2] - p0[2]  # the user's turns back: theta continuous from the start
    if rows_t[0] == 0.0:
        pose[0] = p_in
    extra: dict[str, Any] = {"rate": rate, "sampled_law": law}
    if noise is not None:
        extra.update(noise=[float(c) for c in noise], seed=seed)
    if isinstance(runner, TBGRobotController):
        extra.update(runs=runner.runs, delay=runner.delay)
    return SimulationResult(
        t=rows_t,
        pose=pose,
        u=out_u,
        controller=runner,
        start=p_in,
        goal=controller.goal.copy(),
        method=f"zero-order hold at {rate:g} Hz, exact arcs; {law} sampled law",
        message="sampled-data run",
        nfev=0,
        samples=int(bounds.size),
        extra=extra,
        pose_goal=out_pose,
    )


def _dedupe(times: FloatArray, h: float) -> FloatArray:
    """Drop rows within 1e-9 of a sample period of the one before (0.3 and 0.30000000000000004)."""
    if times.size < 2:
        return times
    keep = np.concatenate([[True], np.diff(times) > 1e-9 * h])
    out: FloatArray = times[keep]
    return out


def simulate_loop(
    loop: TBGRobotController, start: ArrayLike, rate: float, t_end: float | None = None, **kw: Any
) -> SimulationResult:
    """Deprecated spelling of ``simulate(loop, start, rate=rate, t_end=t_end, ...)``."""
    return simulate(loop, start, rate=rate, t_end=t_end, **kw)


__all__ = ["METHODS", "SAMPLED_LAWS", "simulate", "simulate_loop"]
