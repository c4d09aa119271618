"""Continuous-time integrators of the closed loop, one per kind of law.

* :func:`integrate_reduced_tbg` -- law (19) itself: the reduced ODE of :mod:`tbgcontrol.law`
  (one scalar ODE in ``s = ln xi``, :func:`~tbgcontrol.law.integrate_path`) and the pose in
  closed form, ``r = r0 xi``, ``alpha = alpha0 xi``; times map to ``s`` by the closed-form
  TBG. About a millisecond for a thousand rows.
* :func:`integrate_timebase` -- any prescribed-time law, in the TBG's own variable
  ``s = ln xi``: ``d pose/ds = G(pose) u / (xi'/xi)`` is smooth where the gain ``xi'/xi``
  blows up (for law (19): ``(r cos theta / b1, r sin theta / b1, alpha - b2 r / b1)``).
  DOP853 integrates it in Cartesian goal-frame coordinates; it is the independent check of
  the reduced form (``method="cartesian"``). The run stops at ``tf - 1e-13 tf`` (or
  ``s = -60``), the pose held from there to ``tf``.
* :func:`integrate_time` -- every other law: DOP853 in ``t``.

Each returns a function from output times to goal-frame poses, and a dict of solver facts.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..clock import FastClock
from ..controllers.base import Controller
from ..errors import TBGInputError
from ..geometry import reduced_start
from ..law import integrate_path, law19_scalar, psi_of, reduced_pose, reduced_rates
from ..plant import rates
from ..timebase import TimeBaseGenerator

#: Offset below s = 0 where the s-integration starts (xi' = 0 exactly at s = 0).
_S_START = -1e-15
#: The s-integration stops where tf - t = this * tf, or at s = _S_FLOOR.
_TAU_STOP = 1e-13
_S_FLOOR = -60.0

#: ``scale`` at or below this (m): a start at the goal position, which has no distance.
_NO_LENGTH = 1e-300

PoseFunction = Callable[[FloatArray], FloatArray]


def integrate_time(
    controller: Controller, p0: FloatArray, t_end: float, rtol: float, scale: float
) -> tuple[PoseFunction, dict[str, Any]]:
    from scipy.integrate import solve_ivp

    def rhs(t: float, y: FloatArray) -> FloatArray:
        v, w = controller.law(np.asarray(t), y)
        return np.array([v * math.cos(y[2]), v * math.sin(y[2]), w])

    # absolute tolerances: the position's on the start distance ``scale`` (m), the heading's
    # on at least 1 rad. A start at the goal position has no distance (``scale`` is 1e-300
    # there): its position is held to rtol 1e-2 m (the laws' own length, 1 m per rad of
    # heading error), not to 1e-314 m, which overflowed the first step's estimate (samson,
    # which drives away and back), and its heading to rtol 1e-2 rad, not to 1e-314 rad,
    # with which a turn on the spot whose gain grows without bound at its tf (``dock``)
    # stepped ever closer to tf and never got there
    length = scale if scale > _NO_LENGTH else 1.0
    atol = rtol * 1e-2 * np.array([length, length, max(length, 1.0)])
    sol = solve_ivp(rhs, (0.0, t_end), p0, method="DOP853", rtol=rtol, atol=atol, dense_output=True)

    def pose_at(times: FloatArray) -> FloatArray:
        return np.asarray(sol.sol(np.clip(times, 0.0, t_end)).T, dtype=np.float64)

    return pose_at, {"success": sol.success, "message": sol.message, "nfev": sol.nfev}


def _s_stop(tb: TimeBaseGenerator) -> float:
    """Where the s-integration of a TBG run ends: ``ln xi`` at ``tf - 1e-13 tf``, >= -60."""
    xi_stop = float(tb.xi(tb.tf * (1.0 - _TAU_STOP)))
    return max(math.log(xi_stop) if xi_stop > 0.0 else _S_FLOOR, _S_FLOOR)


def integrate_timebase(
    controller: Controller,
    tb: TimeBaseGenerator,
    p0: FloatArray,
    t_end: float,
    rtol: float,
    scale: float,
    b1_floor: float | None = None,
) -> tuple[PoseFunction, dict[str, Any]]:
    """A prescribed-time law in Cartesian goal-frame coordinates, integrated in ``s = ln xi``.

    With ``b1_floor`` the law is law (19) itself, whose ``d pose/ds`` does not depend on the
    gain (:func:`~tbgcontrol.law.law19_scalar` at gain 1); otherwise the controller's law is
    divided by the TBG gain at ``t(s)``.
    """
    from scipy.integrate import solve_ivp

    s_last = _s_stop(tb) if t_end >= tb.tf else max(float(tb.log_xi(t_end)), _s_stop(tb))

    def rhs(s: float, y: FloatArray) -> FloatArray:
        if b1_floor is not None:
            x, yy, th = float(y[0]), float(y[1]), float(y[2])
            v, w = law19_scalar(1.0, x, yy, th, b1_floor)
            return np.array([v * math.cos(th), v * math.sin(th), w])
        t = float(tb.time_at_log(s))
        g = float(tb.gain(t))
        if not (math.isfinite(g) and g < 0.0):
            return np.zeros(3)
        vv, ww = controller.law(np.asarray(t), y)
        return rates(y, np.asarray(vv, dtype=np.float64), np.asarray(ww, dtype=np.float64)) / g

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
        s = tb.log_xi(times)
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


def integrate_reduced_tbg(
    clock: FastClock, q0: FloatArray, rtol: float
) -> tuple[PoseFunction, dict[str, Any]]:
    """Law (19) from goal-frame ``q0`` in the reduced form (see the module docstring).

    ``clock`` maps the output times to ``s = ln xi`` (:meth:`FastClock.log_xi`, 1e-14
    relative, a table rather than ``betaincinv``).
    """
    tb = clock
    r0, _, psi0, a0 = (float(c) for c in reduced_start(q0))
    theta0 = float(q0[2])
    if r0 == 0.0:  # a turn on the spot: alpha = alpha0 xi, i.e. theta = theta0 + a0 (xi - 1)

        def spot(times: FloatArray) -> FloatArray:
            s = tb.log_xi(times)
            return np.stack(
                [np.zeros_like(s), np.zeros_like(s), theta0 + a0 * np.expm1(s)], axis=-1
            )

        return spot, {"success": True, "message": "turn on the spot (closed form)", "nfev": 0}
    path = integrate_path(psi0, a0, rtol=rtol)
    psi_start = float(psi_of(math.sin(psi0), path.c_sign))  # psi0 on the branch of psi_of

    def pose_at(times: FloatArray) -> FloatArray:
        s = tb.log_xi(times)
        psi = psi_of(path.u_at(s), path.c_sign)
        return reduced_pose(q0, psi_start, a0, s, psi)

    def commands_at(times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Law (19)'s ``(v, omega)`` from the reduced state: ``b1 = cos psi`` from the path,
        not from the pose (where it cancels to 0 when ``r0`` is huge and ``b1`` tiny)."""
        s = tb.log_xi(times)
        psi = psi_of(path.u_at(s), path.c_sign)
        vh, wh, _, _ = reduced_rates(s, np.sin(psi), np.cos(psi), a0, tb.beta)
        with np.errstate(over="ignore", invalid="ignore"):
            v, w = vh * (r0 / tb.tf), wh / tb.tf
        inside = (s < 0.0) & np.isfinite(s)
        finite = np.isfinite(v) & np.isfinite(w)
        if np.any(inside & ~finite & np.isfinite(vh) & np.isfinite(wh)):
            raise TBGInputError(
                f"start and goal are {r0:.3g} m apart: too far, the run's speeds overflow the "
                "float range (measure in a larger unit)"
            )
        inside &= finite
        return np.where(inside, v, 0.0), np.where(inside, w, 0.0)

    info = {
        "success": True,
        "message": f"reduced ODE: {len(path.w)} steps, {path.touched} cusps",
        "nfev": path.nfev,
        "commands": commands_at,
    }
    return pose_at, info
