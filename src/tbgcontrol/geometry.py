"""Coordinates of the paper (eqs. 7-18): goal frame, ``r``, ``theta_d``, ``alpha``, ``b1``, ``b2``.

Every function takes one pose ``(x, y, theta)`` (shape ``(3,)``) or an array of poses
(shape ``(..., 3)``), and a goal that is one pose or poses whose shape broadcasts against
them; lengths in m, angles in rad. Bad input (a wrong shape, NaN or inf, text, a bool)
raises :class:`~tbgcontrol.errors.TBGInputError` naming the argument. The two tie rules of
law (19) live here:
``alpha = +-pi`` is taken as ``-pi`` (:func:`wrap_angle`), and ``b1 = 0`` (up to
:data:`B1_TIE_TOL`) counts as negative, i.e. the robot drives forward (:func:`b1_sign`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ._validate import FloatArray, poses, real_array, show
from .errors import TBGInputError

TWO_PI = 2.0 * math.pi
#: Angles within this of +pi are taken as -pi, so that the tie-break at the
#: discontinuity alpha = +-pi does not depend on the last bit of a rounding.
PI_TIE_TOL = 1e-12
#: Angles beyond this (rad) are reduced as directions (``atan2(sin, cos)``), not by ``fmod``.
_BIG_ANGLE = 1e6
#: ``|b1|`` at or below this is an exact tie on the singular set (resolved forward).
B1_TIE_TOL = 1e-12


def wrap_angle(angle: ArrayLike) -> FloatArray:
    """Wrap angles (rad) into ``[-pi, pi)``; values within 1e-12 rad of ``+pi`` map to ``-pi``.

    Parameters
    ----------
    angle : array_like
        Finite angles in rad.

    Returns
    -------
    ndarray
        Wrapped angles in rad, same shape.

    Raises
    ------
    TBGInputError
        For NaN, inf, text or bools.
    """
    return _wrap_angle(real_array(angle, "angle"))


def _wrap_angle(a: FloatArray) -> FloatArray:
    """:func:`wrap_angle` of an array already checked (the formula, written once)."""
    w = np.fmod(a, TWO_PI)
    # beyond 1e6 rad the float 2 pi is too far from 2 pi: reduce as a direction (libm's sin and
    # cos reduce exactly; numpy's vectorised ones, on CPUs with AVX-512, differ from them by a
    # unit in the last place, so these few angles go through libm's, one by one)
    big = np.abs(a) > _BIG_ANGLE
    if big.any():
        w = np.array(w, dtype=float)
        idx = np.flatnonzero(big)
        flat, src = w.reshape(-1), np.asarray(a, dtype=float).reshape(-1)
        for i in idx.tolist():
            x = float(src[i])
            flat[i] = math.atan2(math.sin(x), math.cos(x))
    w = np.where(w < -np.pi, w + TWO_PI, w)
    return np.where(w >= np.pi - PI_TIE_TOL, w - TWO_PI, w)


def wrap(angle: float) -> float:
    """Scalar :func:`wrap_angle` for one float (rad): into ``[-pi, pi)``, ties to ``-pi``.

    The robot loop's hot path uses it; it is cross-tested against :func:`wrap_angle`.
    """
    if abs(angle) > _BIG_ANGLE:  # as a direction: libm's sin and cos reduce exactly
        w = math.atan2(math.sin(angle), math.cos(angle))
    else:
        w = math.fmod(angle, TWO_PI)
    if w < -math.pi:
        w += TWO_PI
    return w - TWO_PI if w >= math.pi - PI_TIE_TOL else w


def b1_sign(b1: ArrayLike) -> FloatArray:
    """The branch of law (19) for ``b1``: ``+1`` or ``-1``; an exact tie (``|b1| <= 1e-12``) is -1.

    ``v`` has the sign of ``-b1`` throughout a run (``v = r xi'/(b1 xi)``, ``xi' < 0``), so a
    start on the singular set ``b1 = 0`` drives forward.

    Parameters
    ----------
    b1 : array_like
        Finite values of ``b1`` (eq. 17), dimensionless.

    Returns
    -------
    ndarray
        ``+1.0`` or ``-1.0``, the shape of ``b1``.

    Raises
    ------
    TBGInputError
        For NaN, inf, text or bools.
    """
    return np.where(real_array(b1, "b1") > B1_TIE_TOL, 1.0, -1.0)


def _pose_and_goal(pose: ArrayLike, goal: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``pose`` and ``goal`` checked, with shapes that broadcast, or raise naming them."""
    p, g = poses(pose, "pose"), poses(goal, "goal")
    try:
        if g.ndim > 1 and p.shape != g.shape:  # (one goal, or as many: they broadcast)
            np.broadcast_shapes(p.shape, g.shape)
    except ValueError:
        raise TBGInputError(
            f"pose (shape {p.shape}) and goal (shape {g.shape}) do not broadcast: give one "
            "goal of shape (3,), or goals whose shape broadcasts against the poses'"
        ) from None
    return p, g


def _change_frame(
    formula: Callable[[FloatArray, FloatArray], FloatArray], pose: ArrayLike, goal: ArrayLike
) -> FloatArray:
    """``formula(pose, goal)`` of the checked arrays, unless the change of frame overflowed
    (finite poses, coordinates near 1e308)."""
    p, g = _pose_and_goal(pose, goal)
    with np.errstate(over="ignore", invalid="ignore"):
        out = formula(p, g)
    if not np.isfinite(out).all():
        raise TBGInputError(
            f"pose {show(pose)} is too far from goal {show(goal)}: the change of frame is not "
            "finite (it overflows the float range)"
        )
    return out


def to_goal_frame(pose: ArrayLike, goal: ArrayLike) -> FloatArray:
    """Express world poses in the frame of ``goal`` (the goal becomes ``(0, 0, 0)``).

    Parameters
    ----------
    pose : array_like, shape (3,) or (..., 3)
        World poses ``(x [m], y [m], theta [rad])``, finite.
    goal : array_like, shape (3,) or (..., 3)
        Goal pose in the world frame, or goals whose shape broadcasts against ``pose``.

    Returns
    -------
    ndarray, shape (..., 3)
        Poses in the goal frame (the broadcast shape); theta is not wrapped.

    Raises
    ------
    TBGInputError
        Naming ``pose`` or ``goal``: a last axis other than 3, NaN or inf, text or bools,
        shapes that do not broadcast, or a result that overflows.
    """
    return _change_frame(_to_goal_frame, pose, goal)


def _to_goal_frame(p: FloatArray, g: FloatArray) -> FloatArray:
    """:func:`to_goal_frame` of arrays already checked (the formula, written once)."""
    c, s = np.cos(g[..., 2]), np.sin(g[..., 2])
    dx = p[..., 0] - g[..., 0]
    dy = p[..., 1] - g[..., 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, p[..., 2] - g[..., 2]], axis=-1)


def from_goal_frame(pose: ArrayLike, goal: ArrayLike) -> FloatArray:
    """Inverse of :func:`to_goal_frame`: goal-frame poses back to the world frame.

    Parameters
    ----------
    pose : array_like, shape (3,) or (..., 3)
        Poses in the frame of ``goal``, ``(x [m], y [m], theta [rad])``, finite.
    goal : array_like, shape (3,) or (..., 3)
        Goal pose in the world frame (m, m, rad), or goals whose shape broadcasts against
        ``pose``.

    Returns
    -------
    ndarray, shape (..., 3)
        World poses (m, m, rad), the broadcast shape; theta is not wrapped.

    Raises
    ------
    TBGInputError
        As :func:`to_goal_frame`.
    """
    return _change_frame(_from_goal_frame, pose, goal)


def _from_goal_frame(p: FloatArray, g: FloatArray) -> FloatArray:
    """:func:`from_goal_frame` of arrays already checked (the formula, written once)."""
    c, s = np.cos(g[..., 2]), np.sin(g[..., 2])
    x, y = p[..., 0], p[..., 1]
    return np.stack(
        [g[..., 0] + c * x - s * y, g[..., 1] + s * x + c * y, p[..., 2] + g[..., 2]], axis=-1
    )


class PolarState(NamedTuple):
    """The paper's reduced coordinates of a goal-frame pose (arrays of the pose's batch shape).

    Attributes
    ----------
    r : ndarray
        Distance to the goal, m (eq. 7).
    theta_d : ndarray
        ``2 atan2(y, x)``, tangent direction of the circle through the goal, rad (eq. 10).
    alpha : ndarray
        ``wrap(theta - theta_d)`` in ``[-pi, pi)``, rad (eqs. 8-9). At ``r = 0`` it is
        ``wrap(theta)``, the heading error.
    b1 : ndarray
        ``(x cos theta + y sin theta) / r``, dimensionless (eq. 17); 0 at ``r = 0``.
    b2 : ndarray
        ``2 (y cos theta - x sin theta) / r**2``, 1/m (eq. 18); 0 at ``r = 0``.
    """

    r: FloatArray
    theta_d: FloatArray
    alpha: FloatArray
    b1: FloatArray
    b2: FloatArray


def polar_state(pose: ArrayLike) -> PolarState:
    """Reduced coordinates ``(r, theta_d, alpha, b1, b2)`` of goal-frame poses.

    Parameters
    ----------
    pose : array_like, shape (3,) or (..., 3)
        Poses in the goal frame (m, m, rad).

    Returns
    -------
    PolarState
        Named arrays; see :class:`PolarState`. The row of J for ``r`` is
        ``(x/r, y/r, 0)`` (eq. 14 of the paper misprints it).
    """
    p = poses(pose)
    x, y, th = p[..., 0], p[..., 1], p[..., 2]
    r = np.hypot(x, y)
    theta_d = 2.0 * np.arctan2(y, x)
    alpha = _wrap_angle(th - theta_d)
    safe = np.where(r > 0.0, r, 1.0)
    ux, uy = x / safe, y / safe
    c, s = np.cos(th), np.sin(th)
    b1 = ux * c + uy * s
    b2 = 2.0 * (uy * c - ux * s) / safe
    return PolarState(r, theta_d, alpha, b1, b2)


def reduced_start(pose: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(r0 [m], phi0 [rad], psi0 [rad], alpha0 [rad])`` of goal-frame poses ``(..., 3)``.

    ``phi0 = atan2(y, x)``, ``psi0 = wrap(theta - phi0)`` (so ``b1 = cos psi0``) and
    ``alpha0 = wrap(theta - 2 phi0)`` (``wrap(theta)`` at the goal position).
    """
    p = poses(pose)
    x, y, th = p[..., 0], p[..., 1], p[..., 2]
    r0 = np.hypot(x, y)
    phi0 = np.arctan2(y, x)
    psi0 = _wrap_angle(th - phi0)
    alpha0 = np.where(r0 > 0.0, _wrap_angle(th - 2.0 * phi0), _wrap_angle(th))
    return r0, phi0, psi0, alpha0


def relative_heading(pose: ArrayLike) -> FloatArray:
    """``psi = wrap(theta - atan2(y, x))``, heading relative to the goal-to-robot line, rad.

    ``b1 = cos(psi)``; ``psi = +-pi/2`` is the singular set of law (19).
    """
    p = poses(pose)
    return _wrap_angle(p[..., 2] - np.arctan2(p[..., 1], p[..., 0]))
