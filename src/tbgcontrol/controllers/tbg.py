"""The TBG feedback law (19) of Tsuji, Morasso and Kaneko (ICRA 1995)."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, _refuse_non_numbers, finite_float, open_unit
from ..clock import FastClock
from ..errors import SingularPoseWarning, TBGInputError
from ..law import B1_FLOOR, law19, law19_scalar
from ..timebase import TimeBaseGenerator
from .base import Controller, register

#: the number types of the one-pose fast path (bools and text go through the checks)
_PLAIN = frozenset({float, int, np.float64})


@register
class TBGController(Controller):
    r"""Prescribed-time law (19): ``v = r xi'/(b1 xi)``, ``omega = -b2 v + alpha xi'/xi``.

    Under it ``r(t) = r0 xi(t)`` and ``alpha(t) = alpha0 xi(t)``: the robot reaches the goal
    pose exactly at ``tf`` with the TBG's bell-shaped speed profile.

    Parameters
    ----------
    tbg : TimeBaseGenerator, optional
        Time base; its ``tf`` (s) is the arrival time. Or give ``tf`` and ``beta``.
    goal : array_like, shape (3,)
        Goal pose (m, m, rad), world frame; default the origin, heading 0.
    b1_floor : float
        Smallest ``|b1|`` (dimensionless) used in ``v = r xi'/(b1 xi)``, in (0, 1)
        (``|b1| <= 1``: a floor of 1 or more would replace every ``b1``); default 1e-4. A
        start that has to climb out of ``|b1| < b1_floor`` ends with ``r / (r0 xi)`` off 1
        by about ``b1_floor**2 / 2`` (5e-9 at the default), and the command at a singular
        pose is bounded by ``r |xi'/xi| / b1_floor`` (m/s).
    tf, beta : float, optional
        Instead of ``tbg``: ``TimeBaseGenerator(tf, beta)``, ``tf`` in s, ``beta``
        dimensionless in (0, 1) (so ``make_controller("tbg", tf=2.0, beta=0.75,
        goal=...)`` works).

    Raises
    ------
    TBGInputError
        Without ``tbg`` and without both ``tf`` and ``beta``, or with ``tbg`` and either
        of them; for a ``tf``, ``beta``, ``goal`` or ``b1_floor`` outside its domain.
    TypeError
        For a ``tbg`` that is not a :class:`TimeBaseGenerator`.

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
      (see :func:`tbgcontrol.geometry.wrap_angle`).
    * near ``tf`` the gain ``xi'/xi`` comes from the tabulated clock :attr:`clock`
      (:class:`~tbgcontrol.clock.FastClock`: the formula of
      :func:`~tbgcontrol.timebase.gain_from_pair`, as :meth:`TimeBaseGenerator.gain`),
      which is finite for every ``t < tf``; no ``0/0`` is formed.

    References
    ----------
    T. Tsuji, P. G. Morasso, M. Kaneko, "Feedback control of nonholonomic mobile robots
    using time base generator", Proc. IEEE ICRA 1995, pp. 1385-1390.

    Examples
    --------
    >>> ctrl = TBGController(tf=2.0, beta=0.75, goal=(1.0, 2.0, 0.5))
    >>> v, omega = ctrl(0.3, (4.0, -1.0, 2.0))
    >>> isinstance(v, float)
    True
    """

    name = "tbg"
    reference = "Tsuji, Morasso, Kaneko, ICRA 1995, law (19)"

    def __init__(
        self,
        tbg: TimeBaseGenerator | None = None,
        goal: ArrayLike = (0.0, 0.0, 0.0),
        b1_floor: float = B1_FLOOR,
        *,
        tf: float | None = None,
        beta: float | None = None,
    ) -> None:
        super().__init__(goal)
        if tbg is None:
            if tf is None or beta is None:
                raise TBGInputError("TBGController needs tbg=TimeBaseGenerator(...) or tf and beta")
            tbg = TimeBaseGenerator(tf, beta)
        elif tf is not None or beta is not None:
            raise TBGInputError("give either tbg or tf and beta, not both")
        if not isinstance(tbg, TimeBaseGenerator):
            raise TypeError(f"tbg must be a TimeBaseGenerator, got {tbg!r}")
        self.tbg = tbg
        self.b1_floor = open_unit(b1_floor, "b1_floor")
        self._clock = FastClock(tbg.tf, tbg.beta)
        g = self.goal
        self._g = (float(g[0]), float(g[1]), float(g[2]), math.cos(g[2]), math.sin(g[2]))

    @classmethod
    def from_params(
        cls, tf: float, beta: float, goal: ArrayLike = (0.0, 0.0, 0.0), **kw: Any
    ) -> TBGController:
        """Shortcut: ``TBGController(TimeBaseGenerator(tf, beta), goal)``.

        Parameters
        ----------
        tf : float
            Convergence time, s, in ``[1e-9, 1e9]``.
        beta : float
            TBG power parameter (dimensionless), in (0, 1).
        goal : array_like, shape (3,)
            Goal pose (m, m, rad), world frame.
        **kw
            Further keywords of the constructor (``b1_floor``).

        Returns
        -------
        TBGController
        """
        return cls(TimeBaseGenerator(tf, beta), goal, **kw)

    @property
    def timebase(self) -> TimeBaseGenerator:
        """The time base :attr:`tbg`: ``tf`` (s) is the arrival time."""
        return self.tbg

    @property
    def params(self) -> dict[str, Any]:
        """``tf`` (s), ``beta`` (dimensionless) and ``gamma`` (1/s) of the time base."""
        return {"tf": self.tbg.tf, "beta": self.tbg.beta, "gamma": self.tbg.gamma}

    def scaled(self, c: float) -> TBGController:
        """The same law run ``c`` times faster: ``tf / c``, same ``beta`` and path.

        Parameters
        ----------
        c : float
            Speed-up factor (dimensionless, > 0): speeds (m/s, rad/s) times ``c``.

        Returns
        -------
        TBGController
            Same goal and ``b1_floor``, ``tf / c`` s.

        Raises
        ------
        TBGInputError
            If ``tf / c`` is not a valid ``tf`` (negative, or outside ``[1e-9, 1e9]`` s).
        """
        return TBGController(
            TimeBaseGenerator(self.tbg.tf / c, self.tbg.beta), self.goal, self.b1_floor
        )

    @property
    def clock(self) -> FastClock:
        """The tabulated clock of :attr:`tbg` (``xi`` to about 1e-14 relative)."""
        return self._clock

    def law(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Law (19) in the goal frame, vectorised (:func:`~tbgcontrol.law.law19`).

        Parameters
        ----------
        t : ndarray
            Time in s, broadcastable against ``pose[..., 0]``.
        pose : ndarray, shape (..., 3)
            Finite goal-frame poses (m, m, rad).

        Returns
        -------
        v, omega : ndarray
            Linear (m/s) and angular (rad/s) speeds of the batch shape; 0 for ``t <= 0``
            and ``t >= tf``.
        """
        return law19(self._clock.gain_array(t), pose, self.b1_floor)

    def __call__(self, t: ArrayLike, pose: ArrayLike) -> tuple[Any, Any]:
        """Command ``(v [m/s], omega [rad/s])`` at time ``t`` (s) for world ``pose``.

        One pose (a sequence of three numbers) takes a plain-float path (the fast clock and
        :func:`~tbgcontrol.law.law19_scalar`, a few microseconds); arrays go through
        :func:`~tbgcontrol.law.law19`. The plain-float path (:meth:`command`) is taken for a
        tuple or list of three ``float``, ``int`` or ``numpy.float64`` at a ``t`` of those
        types; a pose given as an array of shape (3,) goes through the vectorised law and
        also returns two floats.

        Parameters
        ----------
        t : float or array_like
            Time in s, finite; with poses of shape ``(..., 3)`` it broadcasts against their
            batch shape, with one pose it is one number.
        pose : array_like, shape (3,) or (..., 3)
            World pose(s) ``(x [m], y [m], theta [rad])``, finite.

        Returns
        -------
        v, omega : float or ndarray
            Linear speed, m/s, and angular speed, rad/s: two floats for one pose, two arrays
            of the batch shape for poses ``(..., 3)``. ``(0, 0)`` for ``t <= 0``, for
            ``t >= tf`` and at the goal pose.

        Raises
        ------
        TBGInputError
            For a pose not of shape (3,) or (..., 3), NaN or inf in ``t`` or ``pose``, text,
            bools or None; on the plain-float path also for a pose so far from the goal that
            the command overflows the float range.

        Warns
        -----
        SingularPoseWarning
            On the plain-float path, at a pose with ``|b1| < b1_floor`` (see
            :meth:`command`).
        """
        p: Any = pose
        tt: Any = t
        tp = type(p)
        if (
            type(tt) in _PLAIN
            and (tp is tuple or tp is list)
            and len(p) == 3
            and type(p[0]) in _PLAIN
            and type(p[1]) in _PLAIN
            and type(p[2]) in _PLAIN
        ):
            return self.command(float(tt), p)
        return super().__call__(t, pose)

    def command(self, t: float, pose: ArrayLike) -> tuple[float, float]:
        """Law (19) for one world pose in plain floats (the fast path of ``__call__``).

        Parameters
        ----------
        t : float
            Time in s, finite.
        pose : array_like, shape (3,)
            World pose ``(x [m], y [m], theta [rad])``: three finite numbers.

        Returns
        -------
        v, omega : float
            Linear speed, m/s, and angular speed, rad/s. ``(0, 0)`` for ``t <= 0`` and
            ``t >= tf``; at the goal position ``(0, alpha xi'/xi)``, the turn on the spot.

        Raises
        ------
        TBGInputError
            For a pose that is not three numbers, NaN or inf in ``t`` or ``pose``, or a
            pose so far from the goal that the command overflows the float range.

        Warns
        -----
        SingularPoseWarning
            At a pose with ``|b1| < b1_floor`` (heading perpendicular to the line to the
            goal): the command is then bounded by ``r |xi'/xi| / b1_floor`` (m/s).
        """
        try:
            px, py, pth = pose  # type: ignore[misc,str-unpack]
            if not (type(px) is float and type(py) is float and type(pth) is float):
                _refuse_non_numbers((px, py, pth), "pose", pose)  # text, bools
            x, y, th = float(px), float(py), float(pth)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise TBGInputError(f"pose must be three numbers (x, y, theta), got {pose!r}") from None
        tt = t if type(t) is float else finite_float(t, "t")
        if (x - x) + (y - y) + (th - th) + (tt - tt) != 0.0:  # one test for NaN or inf in any
            if not math.isfinite(tt):
                raise TBGInputError(f"t must be finite, got {t!r}")
            raise TBGInputError(f"pose must be finite, got {(x, y, th)!r}")
        gain = self._clock.gain(tt)
        if not math.isfinite(gain) or gain == 0.0:
            return 0.0, 0.0
        gx, gy, gth, c, s = self._g
        dx, dy = x - gx, y - gy
        lx, ly, lth = c * dx + s * dy, -s * dx + c * dy, th - gth
        r = math.hypot(lx, ly)
        if r > 0.0 and abs(lx * math.cos(lth) + ly * math.sin(lth)) < self.b1_floor * r:
            b1 = (lx * math.cos(lth) + ly * math.sin(lth)) / r
            warnings.warn(
                f"b1 = {b1:.3g} at pose {(x, y, th)!r} (heading perpendicular to the line to "
                f"the goal): law (19)'s command is bounded by b1_floor = {self.b1_floor:g} "
                "there (v = r xi'/(b1_floor xi)); a run leaves such poses at once, a robot "
                "should start on TBGRobotController's latched branch",
                SingularPoseWarning,
                stacklevel=2,
            )
        v, w = law19_scalar(gain, lx, ly, lth, self.b1_floor)
        if not (math.isfinite(v) and math.isfinite(w)):  # r xi'/(b1 xi) beyond any float
            raise TBGInputError(
                f"pose {(x, y, th)!r} is too far from the goal for a finite command"
            )
        return v, w
