"""Astolfi's polar-coordinate linear law, as in Corke's Robotics Toolbox and PythonRobotics."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, finite_float
from ..errors import TBGInputError
from ..geometry import wrap_angle
from .base import Controller, register

REVERSE_MODES = ("never", "auto")


def _bearing(x: ArrayLike, y: ArrayLike, at_goal: float) -> FloatArray:
    """Direction (rad) of the goal seen from goal-frame positions ``(x, y)`` (m); at the goal
    position itself ``at_goal`` (the goal heading: there ``alpha = goal_heading - heading``
    and ``beta = 0``, and the law turns the robot on the spot onto the goal heading, not
    half a turn away as ``atan2(-0, -0) = -pi`` did)."""
    xx, yy = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    return np.where(np.hypot(xx, yy) > 0.0, np.arctan2(-yy, -xx), at_goal)


@register
class PolarController(Controller):
    """Polar law ``v = k_rho rho``, ``omega = k_alpha alpha + k_beta beta``.

    ``rho = |goal - p|``, ``alpha = wrap(atan2(dy, dx) - heading)`` (bearing of the goal
    from the robot), ``beta = wrap(goal_heading - heading - alpha)``. Locally exponentially
    stable for ``k_rho > 0``, ``k_beta < 0``, ``k_alpha - k_rho > 0`` (Siegwart & Nourbakhsh,
    *Introduction to Autonomous Mobile Robots*, sec. 3.6; Corke, *Robotics, Vision and
    Control*, sec. 4.1.1.4); other gains are rejected.

    Parameters
    ----------
    goal : array_like, shape (3,)
        Goal pose (m, m, rad), world frame.
    k_rho, k_alpha, k_beta : float
        Gains, 1/s. Defaults 3, 8, -3.
    reverse : {"never", "auto"}
        ``"auto"``: when the goal starts behind the robot (``|alpha0| > pi/2``) it drives
        backwards for the whole run, the law applied to the robot turned by pi. Chosen once,
        in :meth:`reset` (which :func:`~tbgcontrol.simulate` calls at the start).
    """

    name = "polar"
    reference = "Astolfi 1999 / Corke RVC sl_drivepose / PythonRobotics move_to_pose"

    def __init__(
        self,
        goal: ArrayLike = (0.0, 0.0, 0.0),
        k_rho: float = 3.0,
        k_alpha: float = 8.0,
        k_beta: float = -3.0,
        reverse: str = "never",
    ) -> None:
        super().__init__(goal)
        self.k_rho = finite_float(k_rho, "k_rho")
        self.k_alpha = finite_float(k_alpha, "k_alpha")
        self.k_beta = finite_float(k_beta, "k_beta")
        if not (self.k_rho > 0 and self.k_beta < 0 and self.k_alpha - self.k_rho > 0):
            raise TBGInputError(
                "polar gains must satisfy k_rho > 0, k_beta < 0, k_alpha - k_rho > 0; got "
                f"k_rho={self.k_rho!r}, k_alpha={self.k_alpha!r}, k_beta={self.k_beta!r}"
            )
        if reverse not in REVERSE_MODES:
            raise TBGInputError(f"reverse must be one of {REVERSE_MODES}, got {reverse!r}")
        self.reverse = reverse
        self.direction = 1.0

    @property
    def params(self) -> dict[str, Any]:
        return {
            "k_rho": self.k_rho,
            "k_alpha": self.k_alpha,
            "k_beta": self.k_beta,
            "reverse": self.reverse,
            "direction": self.direction,
        }

    def scaled(self, c: float) -> PolarController:
        """The same law run ``c`` times faster (every gain times ``c``)."""
        out = PolarController(
            self.goal, self.k_rho * c, self.k_alpha * c, self.k_beta * c, self.reverse
        )
        out.direction = self.direction
        return out

    def start(self, t0: float, pose0: ArrayLike) -> None:
        """Choose the driving direction for a run starting at ``pose0`` (world frame)."""
        self.direction = 1.0
        if self.reverse == "auto":
            q = self._goal_frame_pose(pose0)
            alpha = wrap_angle(_bearing(q[0], q[1], 0.0) - q[2])
            if abs(float(alpha)) > np.pi / 2:
                self.direction = -1.0

    def law(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray]:
        x, y, th = pose[..., 0], pose[..., 1], pose[..., 2]
        d = self.direction
        heading = th if d > 0 else th + np.pi  # the backwards robot is the forward one turned
        goal_heading = 0.0 if d > 0 else np.pi
        rho = np.hypot(x, y)
        alpha = wrap_angle(_bearing(x, y, goal_heading) - heading)
        beta = wrap_angle(goal_heading - heading - alpha)
        v = d * self.k_rho * rho
        omega = self.k_alpha * alpha + self.k_beta * beta
        return v + 0.0 * t, omega
