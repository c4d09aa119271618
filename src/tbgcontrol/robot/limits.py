"""Robot limits (:class:`Limits`) and the warning given when a ``tf`` is stretched for them."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from numpy.typing import ArrayLike

from .._validate import positive_float
from ..errors import TBGInputError
from ..plant import DifferentialDrive
from .planning import plan


class LimitWarning(UserWarning):
    """A requested ``tf`` violated the limits and was stretched."""


@dataclass(frozen=True)
class Limits:
    """Limits of a robot; ``None`` is no limit.

    Attributes
    ----------
    v_max : float, optional
        Largest ``|v|``, m/s.
    omega_max : float, optional
        Largest ``|omega|``, rad/s.
    a_max : float, optional
        Largest ``|dv/dt|``, m/s^2.
    alpha_max : float, optional
        Largest ``|d omega/dt|``, rad/s^2.
    wheel_speed_max : float, optional
        Largest wheel angular speed, rad/s.
    """

    v_max: float | None = None
    omega_max: float | None = None
    a_max: float | None = None
    alpha_max: float | None = None
    wheel_speed_max: float | None = None

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if value is not None:
                object.__setattr__(self, name, positive_float(value, name))

    def shortest_tf(
        self, start: ArrayLike, goal: ArrayLike, beta: float, robot: DifferentialDrive | None = None
    ) -> float:
        """Shortest feasible ``tf`` (s) from ``start`` to ``goal`` (see :func:`plan`)."""
        kw: dict[str, Any] = {k: v for k, v in asdict(self).items() if v is not None}
        if robot is not None:
            kw.update(wheel_radius=robot.wheel_radius, track=robot.track)
        elif "wheel_speed_max" in kw:
            raise TBGInputError("wheel_speed_max needs a DifferentialDrive")
        if not kw:
            return 0.0
        return plan(start, goal, beta, **kw).tf
