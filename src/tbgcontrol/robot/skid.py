"""The TBG robot loop for a skid-steer robot: its no-slip point, and the turn it can make.

A skid steer (four or six wheels, no steering, turned by driving the sides at different
speeds) is not a unicycle at its axle centre, and its turn is not the geometric one:

* it turns about a **no-slip point** on its centre line, ``offset`` m behind the axle
  centre (where the lateral friction of its front and rear wheels balances): the axle
  centre slides sideways at ``offset * omega``. That point *is* a unicycle: its velocity
  lies along the heading. :class:`SkidSteerController` gives the law the pose of that
  point and the goal moved the same way (the longitudinal speed ``v`` and the turn rate
  are the same for every point of the centre line, so the commands need no change), and
  the axle centre arrives where the point does, with the goal heading;
* its wheels scrub sideways, so a wheel-speed difference turns it by only a fraction
  ``turn_gain`` of the geometric turn ``r (w_R - w_L) / track``: an **effective track**
  ``track / turn_gain``. The inner :class:`~tbgcontrol.robot.TBGRobotController` is given
  that track, so its plan stretches ``tf`` until the *real* turn the run needs fits inside
  the wheel limits (with the geometric track the plan asked for 2-5 times more turn than
  the robot makes, and the heading fell 40-60 deg behind), its wheel-speed clamp holds the
  real wheel speeds, and its on-line gain ``kw`` learns only what is left.
"""

from __future__ import annotations

import math
from typing import Any

from numpy.typing import ArrayLike

from .._validate import finite_float, positive_float
from ..errors import TBGInputError
from ..plant import DifferentialDrive
from .limits import Limits
from .loop import TBGRobotController

__all__ = ["SkidSteerController"]


class SkidSteerController:
    """:class:`~tbgcontrol.robot.TBGRobotController` on a skid steer's no-slip point.

    Parameters
    ----------
    tf, beta : float
        As for :class:`~tbgcontrol.robot.TBGRobotController` (``tf`` s).
    goal : array_like, shape (3,)
        Goal pose of the axle centre (m, m, rad), world frame.
    robot : DifferentialDrive
        The geometric wheel radius and track (m): what the commands are expressed in.
    limits : Limits, optional
        The robot's limits (wheel limits are held on the real wheel speeds).
    offset : float
        Distance of the no-slip point behind the axle centre, m (negative: ahead).
    turn_gain : float
        Real turn over geometric turn, in (0, 1]: the plan and the wheel clamp use the
        effective track ``robot.track / turn_gain``.
    yaw_servo : bool
        Whether the robot's driver servoes its yaw rate to the commanded geometric turn
        rate (a gyro loop): then the command's ``omega`` is the real turn rate; without,
        it is ``omega / turn_gain``.
    **kwargs
        Further keywords of :class:`~tbgcontrol.robot.TBGRobotController`.
    """

    name = "tbg-skid"

    def __init__(
        self,
        tf: float,
        beta: float,
        goal: ArrayLike = (0.0, 0.0, 0.0),
        *,
        robot: DifferentialDrive,
        limits: Limits | None = None,
        offset: float = 0.0,
        turn_gain: float = 1.0,
        yaw_servo: bool = False,
        **kwargs: Any,
    ) -> None:
        if not isinstance(robot, DifferentialDrive):
            raise TBGInputError(f"robot must be a DifferentialDrive, got {robot!r}")
        self.offset = finite_float(offset, "offset")
        self.turn_gain = positive_float(turn_gain, "turn_gain")
        if self.turn_gain > 1.0:
            raise TBGInputError(f"turn_gain must lie in (0, 1], got {turn_gain!r}")
        gx, gy, gth = self._pose(goal, "goal")
        self.goal_axle = (gx, gy, gth)
        self.yaw_servo = bool(yaw_servo)
        self.robot = robot
        eff = DifferentialDrive(robot.wheel_radius, robot.track / self.turn_gain)
        self.inner = TBGRobotController(
            tf, beta, goal=self._point((gx, gy, gth)), robot=eff, limits=limits, **kwargs
        )

    # -- the no-slip point ----------------------------------------------------------------
    @staticmethod
    def _pose(pose: Any, what: str = "pose") -> tuple[float, float, float]:
        try:
            x, y, th = (float(c) for c in pose)
        except (TypeError, ValueError):
            raise TBGInputError(
                f"{what} must be three numbers (x, y, theta), got {pose!r}"
            ) from None
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise TBGInputError(f"{what} must be finite, got {(x, y, th)!r}")
        return x, y, th

    def _point(self, pose: Any) -> tuple[float, float, float]:
        """World pose of the no-slip point of an axle-centre pose."""
        x, y, th = self._pose(pose)
        d = self.offset
        return x - d * math.cos(th), y - d * math.sin(th), th

    # -- the controller's public face -----------------------------------------------------
    @property
    def tf(self) -> float:
        """Arrival time of the current run, s since its start (after any stretch)."""
        return self.inner.tf

    @property
    def beta(self) -> float:
        return self.inner.beta

    @property
    def limits(self) -> Limits | None:
        return self.inner.limits

    @property
    def stats(self) -> dict[str, int]:
        return self.inner.stats

    @property
    def kv(self) -> float:
        return self.inner.kv

    @property
    def kw(self) -> float:
        """Learned turn gain left over the effective track's (1: the model is right)."""
        return self.inner.kw

    @property
    def delay(self) -> float:
        return self.inner.delay

    def start(self, t0: float, pose0: ArrayLike, tf: float | None = None) -> None:
        """Start a run at ``t0`` (s) from the axle-centre pose ``pose0``."""
        self.inner.start(t0, self._point(pose0), tf)

    def finished(self, t: float) -> bool:
        return self.inner.finished(t)

    def sample_command(
        self,
        t: float,
        pose: ArrayLike,
        period: float,
        *,
        wheels: tuple[float, float] | None = None,
        yaw_rate: float | None = None,
    ) -> tuple[float, float]:
        """``(v [m/s], omega [rad/s])`` to hold for ``period`` s, in geometric terms.

        ``omega`` is the geometric turn rate ``r (w_R - w_L) / track`` of the wheel speeds
        to send (what :meth:`DifferentialDrive.wheel_speeds` of ``robot`` turns into them);
        the robot turns at about ``turn_gain`` times it.
        """
        if wheels is not None:  # the inner loop reads wheel speeds through its own track
            wheels = (float(wheels[0]), float(wheels[1]))
        v, w = self.inner.sample_command(
            t, self._point(pose), period, wheels=wheels, yaw_rate=yaw_rate
        )
        return v, (w if self.yaw_servo else w / self.turn_gain)

    def wheel_speeds(self, v: float, omega: float) -> tuple[float, float]:
        """``(right, left)`` wheel speeds (rad/s) of a command of :meth:`sample_command`."""
        r, half = self.robot.wheel_radius, 0.5 * self.robot.track
        return (v + half * omega) / r, (v - half * omega) / r
