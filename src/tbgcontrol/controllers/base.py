"""The interface every controller shares, and the name -> class registry.

One protocol for every law, used by the simulator and by a robot's loop alike:

* ``start(t0, pose0)``: begin a run at time ``t0`` (s) from world pose ``pose0``;
* ``controller(t, pose) -> (v, omega)``: the law for one pose (two floats) or an array of
  poses ``(..., 3)`` (two arrays), world frame;
* ``command(t, pose) -> (v, omega)``: the law for one pose, plain floats;
* ``sample_command(t, pose, period) -> (v, omega)``: the command to hold for ``period`` s in a
  sampled loop (a zero-order hold). By default the law is held as it is; the TBG law's
  exact sampled-data version is :class:`~tbgcontrol.robot.loop.TBGRobotController`.

Subclasses implement :meth:`Controller.law` in the goal frame (goal at the origin, heading
0); the base class does the frame change, the checks and the return types. A new law is a
new module with a new subclass decorated by :func:`register`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, poses, real_array, single_pose
from ..errors import TBGInputError
from ..geometry import to_goal_frame, wrap
from ..timebase import TimeBaseGenerator

CONTROLLERS: dict[str, type[Controller]] = {}
C = TypeVar("C", bound="type[Controller]")


def register(cls: C) -> C:
    """Class decorator: make ``cls`` selectable by its ``name`` (CLI ``--controller``)."""
    CONTROLLERS[cls.name] = cls
    return cls


class Controller(ABC):
    """Feedback law ``u = (v [m/s], omega [rad/s])`` of time and pose.

    Parameters
    ----------
    goal : array_like, shape (3,)
        Goal pose ``(x [m], y [m], theta [rad])`` in the world frame.

    Notes
    -----
    Calling with one pose of shape ``(3,)`` returns two Python floats; with poses of
    shape ``(..., 3)`` it returns two arrays of the batch shape, ``t`` broadcasting
    against it.
    """

    #: Registry name, as used by ``tbg simulate --controller NAME``.
    name: ClassVar[str] = ""
    #: Source of the law (shown in docs and plots).
    reference: ClassVar[str] = ""

    def __init__(self, goal: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        self.goal = single_pose(goal, "goal").copy()
        if abs(self.goal[2]) > 1e6:  # a heading, not a float that cannot resolve 1e-7 rad
            self.goal[2] = wrap(float(self.goal[2]))

    @property
    def timebase(self) -> TimeBaseGenerator | None:
        """The time base of a prescribed-time law, ``None`` for asymptotic laws."""
        return None

    @property
    def params(self) -> dict[str, Any]:
        """The law's parameters (gains, tf, ...) as plain values, for result files."""
        return {}

    def start(self, t0: float, pose0: ArrayLike) -> None:  # noqa: B027 - optional hook
        """Start a run at time ``t0`` (s) from world pose ``pose0``; stateless laws ignore it.

        :func:`~tbgcontrol.simulate` calls it before integrating. Laws that choose
        something once per run (a driving direction, a clock origin) do it here.
        """

    def reset(self, t0: float, pose0: ArrayLike) -> None:
        """Alias of :meth:`start` (kept for code written against earlier versions)."""
        self.start(t0, pose0)

    def command(self, t: float, pose: ArrayLike) -> tuple[float, float]:
        """``(v [m/s], omega [rad/s])`` for one world pose at time ``t`` (s), plain floats."""
        v, w = self(t, pose)
        return float(v), float(w)

    def sample_command(self, t: float, pose: ArrayLike, period: float) -> tuple[float, float]:
        """The command to hold for ``period`` s from sample time ``t`` (s): the law, held.

        Laws with an exact sampled-data version override it.
        """
        if not (period > 0.0 and math.isfinite(period)):
            raise TBGInputError(f"period must be finite and > 0, got {period!r}")
        return self.command(t, pose)

    def finished(self, t: float) -> bool:
        """Whether a prescribed-time run is over at ``t`` (s); asymptotic laws never finish."""
        tb = self.timebase
        return tb is not None and t >= tb.tf

    def scaled(self, c: float) -> Controller:
        """The same law run ``c`` times faster: ``pose_c(t) = pose(c t)``, speeds times ``c``.

        Used to compare laws at equal peak speed. Laws for which no such scaling exists
        raise :class:`NotImplementedError`.
        """
        raise NotImplementedError(f"{type(self).__name__} has no time scaling")

    def _goal_frame_pose(self, pose: ArrayLike) -> FloatArray:
        return to_goal_frame(single_pose(pose), self.goal)

    @abstractmethod
    def law(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The law in the goal frame.

        Parameters
        ----------
        t : ndarray
            Time in s, broadcastable against ``pose[..., 0]``.
        pose : ndarray, shape (..., 3)
            Finite goal-frame poses (m, m, rad).

        Returns
        -------
        v, omega : ndarray
            Linear (m/s) and angular (rad/s) speeds, finite, of the batch shape.
        """

    def __call__(self, t: ArrayLike, pose: ArrayLike) -> tuple[Any, Any]:
        """Command ``(v [m/s], omega [rad/s])`` at time ``t`` (s) for world ``pose``."""
        p = poses(pose)
        tt = real_array(t, "t")
        q = to_goal_frame(p, self.goal)
        v, w = self.law(np.broadcast_to(tt, q.shape[:-1]), q)
        if p.ndim == 1:
            return float(v), float(w)
        return np.asarray(v, dtype=np.float64), np.asarray(w, dtype=np.float64)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{type(self).__name__}(goal={tuple(float(g) for g in self.goal)}, {args})"


def make_controller(name: str | Controller | type[Controller], **params: Any) -> Controller:
    """Return a controller from a registered name, a class, or an instance (returned as is).

    Parameters
    ----------
    name : str or Controller subclass or Controller
        ``"tbg"``, ``"canudas"``, ... (see :data:`CONTROLLERS`), or a class or instance.
    **params
        Keyword arguments of the controller's constructor (``goal``, gains, ``tf`` ...).

    Raises
    ------
    TBGInputError
        For an unknown name or an unknown parameter.
    """
    if isinstance(name, Controller):
        if params:
            raise TBGInputError(f"parameters {sorted(params)} given with a controller instance")
        return name
    if isinstance(name, str):
        try:
            cls = CONTROLLERS[name]
        except KeyError:
            known = ", ".join(sorted(CONTROLLERS))
            raise TBGInputError(f"unknown controller {name!r}; choose one of: {known}") from None
    else:
        cls = name
    try:
        return cls(**params)
    except TypeError as exc:
        raise TBGInputError(f"bad parameters for controller {cls.name!r}: {exc}") from None
