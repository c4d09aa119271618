"""Aicardi, Casalino, Bicchi and Balestrino's smooth polar law (IEEE RAM 2(1), 1995)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, positive_float
from ..geometry import wrap_angle
from .base import Controller, register


def _sinc(a: FloatArray) -> FloatArray:
    small = np.abs(a) < 1e-4
    safe = np.where(small, 1.0, a)
    return np.where(small, 1.0 - a * a / 6.0, np.sin(safe) / safe)


@register
class AicardiController(Controller):
    """Aicardi et al.: ``u = gamma cos(alpha) e``, ``omega = k alpha + gamma ...``.

    In full, ``omega = k alpha + gamma cos(alpha) (sin(alpha) / alpha) (alpha + h theta)``.

    In the goal frame ``e`` is the distance to the goal, ``theta = atan2(-y, -x)`` the
    direction from the robot to the goal and ``alpha = wrap(theta - heading)``. The closed
    loop gives ``e' = -gamma cos(alpha)**2 e``; convergence is asymptotic, never in a set time.

    Parameters
    ----------
    goal : array_like, shape (3,)
        Goal pose (m, m, rad), world frame.
    gamma : float
        Speed gain, 1/s (> 0). Default 3.
    h : float
        Weight of the goal-heading angle, dimensionless (> 0). Default 1.
    k : float
        Heading gain, 1/s (> 0). Default 6.

    Notes
    -----
    ``sin(alpha)/alpha`` is taken as 1 at 0. At the goal position ``theta = 0`` (the goal
    heading: the direction from which a robot on the goal's axis, behind it, sees the goal)
    and ``u = 0``: the robot turns on the spot onto the goal heading, and a robot at the goal
    pose gets ``u = omega = 0``.

    References
    ----------
    M. Aicardi, G. Casalino, A. Bicchi, A. Balestrino, "Closed loop steering of unicycle-like
    vehicles via Lyapunov techniques", IEEE Robotics & Automation Magazine 2(1):27-35, 1995.
    """

    name = "aicardi"
    reference = "Aicardi, Casalino, Bicchi, Balestrino, IEEE RAM 1995"

    def __init__(
        self, goal: ArrayLike = (0.0, 0.0, 0.0), gamma: float = 3.0, h: float = 1.0, k: float = 6.0
    ) -> None:
        super().__init__(goal)
        self.gamma = positive_float(gamma, "gamma")
        self.h = positive_float(h, "h")
        self.k = positive_float(k, "k")

    @property
    def params(self) -> dict[str, Any]:
        return {"gamma": self.gamma, "h": self.h, "k": self.k}

    def scaled(self, c: float) -> AicardiController:
        """The same law run ``c`` times faster (``gamma`` and ``k`` times ``c``)."""
        return AicardiController(self.goal, self.gamma * c, self.h, self.k * c)

    def law(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray]:
        x, y, th = pose[..., 0], pose[..., 1], pose[..., 2]
        e = np.hypot(x, y)
        # at the goal position the direction to the goal is the goal's heading, 0 (not
        # atan2(-0, -0) = -pi, which turned a robot already at the goal half a turn away)
        theta = np.where(e > 0.0, np.arctan2(-y, -x), 0.0)
        alpha = wrap_angle(theta - th)
        ca = np.cos(alpha)
        u = self.gamma * ca * e
        omega = self.k * alpha + self.gamma * ca * _sinc(alpha) * (alpha + self.h * theta)
        return u + 0.0 * t, omega
