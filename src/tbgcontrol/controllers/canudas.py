"""Canudas de Wit and Sordalen's piecewise-smooth exponential law (IEEE TAC 37(11), 1992)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, positive_float
from ..geometry import wrap_angle
from .base import Controller, register


def circle_sign(x: FloatArray, y: FloatArray) -> FloatArray:
    """Sordalen's ``sgn(x, y)``: +1 if ``x > 0`` or (``x = 0`` and ``y < 0``), else -1."""
    return np.where((x > 0.0) | ((x == 0.0) & (y < 0.0)), 1.0, -1.0)


def circle_coordinates(pose: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(theta_d [rad], a [m], alpha [rad], h [rad])`` of goal-frame poses, thesis convention.

    ``theta_d = 2 arcsin(y sgn(x, y) / r)`` is the tangent at the robot of the circle through
    it and the goal tangent to the goal's x axis, ``a = r sgn / sinc(theta_d / 2)`` the signed
    arc length to the goal (``a = x`` on ``y = 0``), ``alpha = wrap(theta - theta_d)`` and
    ``h = theta_d / 2``. At the goal position ``theta_d = a = 0``.
    """
    x, y, th = pose[..., 0], pose[..., 1], pose[..., 2]
    r = np.hypot(x, y)
    sg = circle_sign(x, y)
    safe = np.where(r > 0.0, r, 1.0)
    h = np.where(r > 0.0, np.arcsin(np.clip(y * sg / safe, -1.0, 1.0)), 0.0)
    a = r * sg / _sinc(h)
    return 2.0 * h, a, wrap_angle(th - 2.0 * h), h


def _sinc(h: FloatArray) -> FloatArray:
    small = np.abs(h) < 1e-4
    hs = np.where(small, 1.0, h)
    return np.where(small, 1.0 - h * h / 6.0, np.sin(hs) / hs)


def _bfun(h: FloatArray) -> FloatArray:
    """``(sin h cos h - h) / sin(h)**2``, with its series ``-2h/3 - 4h^3/45`` near 0."""
    small = np.abs(h) < 1e-3
    hs = np.where(small, 1.0, h)
    exact = (np.sin(hs) * np.cos(hs) - hs) / np.sin(hs) ** 2
    return np.where(small, -2.0 * h / 3.0 - 4.0 * h**3 / 45.0, exact)


@register
class CanudasController(Controller):
    """Canudas de Wit-Sordalen: ``v = -gamma b1 a``, ``omega = -b2 v - k alpha``.

    In the goal frame ``a`` is the signed arc length to the goal along the circle through
    the goal tangent to its heading, ``alpha`` the heading error to that circle's tangent.
    The closed loop gives ``alpha(t) = alpha0 exp(-k t)`` and ``a' = -gamma b1**2 a``:
    exponential convergence, never in a set time.

    Parameters
    ----------
    goal : array_like, shape (3,)
        Goal pose (m, m, rad), world frame.
    gamma : float
        Gain on the arc length, 1/s (> 0). Default 1.35, the paper's design example.
    k : float
        Gain on the heading error, 1/s (> 0). Default 4.6.

    Notes
    -----
    ``b1 = cos(alpha) + B(h) sin(alpha)``, ``B(h) = (sin h cos h - h) / sin(h)**2``,
    ``h = theta_d / 2``; ``b2 = 2 (y cos theta - x sin theta) / r**2``. Evaluated with the
    thesis convention for ``sgn`` everywhere, including ``x = 0`` (not the one-sided limits
    printed in the paper). At the goal position ``v = 0`` and ``omega = -k alpha``.

    References
    ----------
    C. Canudas de Wit, O. J. Sordalen, "Exponential stabilization of mobile robots with
    nonholonomic constraints", IEEE Trans. Automatic Control 37(11):1791-1797, 1992;
    O. J. Sordalen, PhD thesis, NTH Trondheim, 1993, ch. 3.
    """

    name = "canudas"
    reference = "Canudas de Wit & Sordalen, IEEE TAC 37(11), 1992"

    def __init__(
        self, goal: ArrayLike = (0.0, 0.0, 0.0), gamma: float = 1.35, k: float = 4.6
    ) -> None:
        super().__init__(goal)
        self.gamma = positive_float(gamma, "gamma")
        self.k = positive_float(k, "k")

    @property
    def params(self) -> dict[str, Any]:
        return {"gamma": self.gamma, "k": self.k}

    def scaled(self, c: float) -> CanudasController:
        """The same law run ``c`` times faster (``gamma`` and ``k`` times ``c``)."""
        return CanudasController(self.goal, self.gamma * c, self.k * c)

    def law(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray]:
        x, y, th = pose[..., 0], pose[..., 1], pose[..., 2]
        _, a, alpha, h = circle_coordinates(pose)
        b1 = np.cos(alpha) + _bfun(h) * np.sin(alpha)
        r = np.hypot(x, y)
        safe = np.where(r > 0.0, r, 1.0)
        ux, uy = x / safe, y / safe
        q = uy * np.cos(th) - ux * np.sin(th)
        v = -self.gamma * b1 * a
        # b2 v = (2 q / r) v, with a / r = sgn / sinc(h) so nothing overflows near the goal
        a_over_r = circle_sign(x, y) / _sinc(h)
        b2v = -2.0 * q * self.gamma * b1 * a_over_r
        omega = -b2v - self.k * alpha
        return v + 0.0 * t, omega
