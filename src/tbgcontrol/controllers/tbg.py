"""The TBG feedback law (19) of Tsuji, Morasso and Kaneko (ICRA 1995)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, positive_float
from ..coordinates import wrap_angle
from ..timebase import TimeBaseGenerator
from .base import Controller, register

#: ``|b1|`` at or below this is an exact tie on the singular set (resolved forward).
B1_TIE_TOL = 1e-12


@register
class TBGController(Controller):
    r"""Prescribed-time law (19): ``v = r xi'/(b1 xi)``, ``omega = -b2 v + alpha xi'/xi``.

    Under it ``r(t) = r0 xi(t)`` and ``alpha(t) = alpha0 xi(t)``: the robot reaches the goal
    pose exactly at ``tf`` with the TBG's bell-shaped speed profile.

    Parameters
    ----------
    tbg : TimeBaseGenerator
        Time base; its ``tf`` (s) is the arrival time.
    goal : array_like, shape (3,)
        Goal pose (m, m, rad), world frame.
    b1_floor : float
        Smallest ``|b1|`` used in ``v = r xi'/(b1 xi)``; default 1e-4. A start that has to
        climb out of ``|b1| < b1_floor`` ends with ``r / (r0 xi)`` off 1 by about
        ``b1_floor**2 / 2`` (5e-9 at the default), and the command at a singular pose is
        bounded by ``r |xi'/xi| / b1_floor``.

    Notes
    -----
    Edge cases, all finite:

    * ``t <= 0`` (``xi' = 0``) and ``t >= tf``: ``(0, 0)``; at the goal pose: ``(0, 0)``.
    * ``r = 0`` with a heading error: ``v = 0`` and ``omega = alpha xi'/xi`` with
      ``alpha = wrap(theta - goal_theta)``, a turn on the spot with error ``alpha0 xi(t)``.
    * ``|b1| < b1_floor`` (heading perpendicular to the line to the goal): ``b1`` is replaced
      by ``sign(b1) b1_floor``, and ``|b1| <= 1e-12`` (zero up to the rounding of, say,
      ``cos(pi/2)``) counts as negative, i.e. the robot drives *forward*. ``omega`` uses
      the same ``b1``, so ``alpha = alpha0 xi`` stays exact, and
      ``r / xi`` stays constant once ``|b1|`` exceeds the floor (the singular set is
      repelling, so that happens almost at once): the run still ends at ``tf``.
    * ``alpha = +-pi`` (the discontinuity of the piecewise-smooth law): ``alpha = -pi``
      (see :func:`tbgcontrol.coordinates.wrap_angle`).
    * near ``tf`` the gain ``xi'/xi`` comes from :meth:`TimeBaseGenerator.gain`, which is
      finite for every ``t < tf``; no ``0/0`` is formed.

    References
    ----------
    T. Tsuji, P. G. Morasso, M. Kaneko, "Feedback control of nonholonomic mobile robots
    using time base generator", Proc. IEEE ICRA 1995, pp. 1385-1390.
    """

    name = "tbg"
    reference = "Tsuji, Morasso, Kaneko, ICRA 1995, law (19)"

    def __init__(
        self,
        tbg: TimeBaseGenerator,
        goal: ArrayLike = (0.0, 0.0, 0.0),
        b1_floor: float = 1e-4,
    ) -> None:
        super().__init__(goal)
        if not isinstance(tbg, TimeBaseGenerator):
            raise TypeError(f"tbg must be a TimeBaseGenerator, got {tbg!r}")
        self.tbg = tbg
        self.b1_floor = positive_float(b1_floor, "b1_floor")

    @classmethod
    def from_params(
        cls, tf: float, beta: float, goal: ArrayLike = (0.0, 0.0, 0.0), **kw: Any
    ) -> TBGController:
        """Shortcut: ``TBGController(TimeBaseGenerator(tf, beta), goal)``."""
        return cls(TimeBaseGenerator(tf, beta), goal, **kw)

    @property
    def timebase(self) -> TimeBaseGenerator:
        return self.tbg

    @property
    def params(self) -> dict[str, Any]:
        return {"tf": self.tbg.tf, "beta": self.tbg.beta, "gamma": self.tbg.gamma}

    def scaled(self, c: float) -> TBGController:
        """The same law run ``c`` times faster: ``tf / c``, same ``beta`` and path."""
        return TBGController(
            TimeBaseGenerator(self.tbg.tf / c, self.tbg.beta), self.goal, self.b1_floor
        )

    def law(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray]:
        x, y, th = pose[..., 0], pose[..., 1], pose[..., 2]
        g = self.tbg.gain(t)
        active = np.isfinite(g)
        g = np.where(active, g, 0.0)
        r = np.hypot(x, y)
        safe = np.where(r > 0.0, r, 1.0)
        ux, uy = x / safe, y / safe
        c, s = np.cos(th), np.sin(th)
        b1 = ux * c + uy * s
        q = uy * c - ux * s  # r b2 / 2
        floor = self.b1_floor
        b1e = np.where(np.abs(b1) >= floor, b1, np.where(b1 > B1_TIE_TOL, floor, -floor))
        alpha = wrap_angle(th - 2.0 * np.arctan2(y, x))
        v = r * g / b1e
        omega = g * (alpha - 2.0 * q / b1e)
        return v, omega
