"""Samson's time-varying smooth feedback (1991), the paper's ref. [2]."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, positive_float
from ..geometry import wrap_angle
from .base import Controller, register


@register
class SamsonController(Controller):
    """Samson: ``z = theta + y sin(nu t)``, ``omega = -r2 z - nu y cos(nu t)``, ``v = -r1 x + ...``.

    In full, ``v = -r1 x + sin(nu t) omega z``.

    ``(x, y)`` is the robot's position relative to the goal expressed in the robot's own
    frame, ``x = X cos(th) + Y sin(th)``, ``y = -X sin(th) + Y cos(th)``. Along every run
    ``V = x**2 + y**2 + z**2`` obeys ``V' = -2 r1 x**2 - 2 r2 z**2 <= 0``. The time-varying
    term ``k(y, t) = y sin(nu t)`` makes it smooth; convergence is slow (not exponential).
    The law is not 2 pi-periodic in the heading: :meth:`reset` removes the whole turns of the
    start heading once (a start at 2 pi is at the goal heading), and the run then uses the
    continuous heading, along which ``V`` never increases.

    Parameters
    ----------
    goal : array_like, shape (3,)
        Goal pose (m, m, rad), world frame.
    r1, r2 : float
        Gains, 1/s (> 0). Defaults 0.5, 1.
    nu : float
        Frequency of the time-varying term, rad/s (> 0). Default 1, Samson's ``sin(t)``.

    References
    ----------
    C. Samson, "Velocity and torque feedback control of a nonholonomic cart", in *Advanced
    Robot Control*, LNCIS 162, pp. 125-151, Springer 1991.
    """

    name = "samson"
    reference = "Samson, LNCIS 162, 1991"

    def __init__(
        self, goal: ArrayLike = (0.0, 0.0, 0.0), r1: float = 0.5, r2: float = 1.0, nu: float = 1.0
    ) -> None:
        super().__init__(goal)
        self.r1 = positive_float(r1, "r1")
        self.r2 = positive_float(r2, "r2")
        self.nu = positive_float(nu, "nu")
        self._turns = 0.0

    def start(self, t0: float, pose0: ArrayLike) -> None:
        """Remove the whole turns of the start heading (goal frame) for this run."""
        th0 = float(self._goal_frame_pose(pose0)[2])
        self._turns = float(th0 - wrap_angle(th0))

    @property
    def params(self) -> dict[str, Any]:
        return {"r1": self.r1, "r2": self.r2, "nu": self.nu}

    def scaled(self, c: float) -> SamsonController:
        """The same law run ``c`` times faster (``r1``, ``r2`` and ``nu`` times ``c``)."""
        out = SamsonController(self.goal, self.r1 * c, self.r2 * c, self.nu * c)
        out._turns = self._turns
        return out

    def lyapunov(self, t: ArrayLike, pose: FloatArray) -> FloatArray:
        """``x**2 + y**2 + z**2`` for goal-frame poses at time ``t`` (s)."""
        bx, by, z = self._body(np.asarray(t, dtype=np.float64), pose)
        return np.asarray(bx**2 + by**2 + z**2, dtype=np.float64)

    def _body(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        big_x, big_y = pose[..., 0], pose[..., 1]
        th = pose[..., 2] - self._turns
        c, s = np.cos(th), np.sin(th)
        bx = big_x * c + big_y * s
        by = -big_x * s + big_y * c
        return bx, by, th + by * np.sin(self.nu * t)

    def law(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray]:
        bx, by, z = self._body(t, pose)
        omega = -self.r2 * z - self.nu * by * np.cos(self.nu * t)
        v = -self.r1 * bx + np.sin(self.nu * t) * omega * z
        return v, omega
