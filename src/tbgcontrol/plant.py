"""The plant: the unicycle of eqs. (1)-(2), the exact arc of a held command, differential drive."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._validate import FloatArray, poses, positive_float, real_array
from .errors import TBGInputError


def unicycle_rates(pose: ArrayLike, v: ArrayLike, omega: ArrayLike) -> FloatArray:
    """Pose rates ``G(x) u`` of eq. (1): ``(v cos theta, v sin theta, omega)``.

    Parameters
    ----------
    pose : array_like, shape (3,) or (..., 3)
        Poses (m, m, rad).
    v : array_like
        Linear speeds, m/s, broadcast against the pose batch.
    omega : array_like
        Angular speeds, rad/s.

    Returns
    -------
    ndarray, shape like ``pose``
        ``(x_dot [m/s], y_dot [m/s], theta_dot [rad/s])``.
    """
    p = poses(pose)
    vv = real_array(v, "v")
    ww = real_array(omega, "omega")
    try:
        np.broadcast_shapes(vv.shape, ww.shape, p.shape[:-1])
    except ValueError:
        raise TBGInputError(
            f"v {vv.shape}, omega {ww.shape} and the poses {p.shape[:-1]} do not broadcast"
        ) from None
    return rates(p, vv, ww)


def rates(p: FloatArray, v: FloatArray, omega: FloatArray) -> FloatArray:
    """:func:`unicycle_rates` without the checks (float arrays that broadcast), for an ODE's
    right-hand side."""
    th = p[..., 2]
    return np.stack(np.broadcast_arrays(v * np.cos(th), v * np.sin(th), omega), axis=-1)


def nonholonomic_residual(pose: ArrayLike, pose_rate: ArrayLike) -> FloatArray:
    """Residual of constraint (3), ``x_dot sin theta - y_dot cos theta`` (0 if rolling).

    Parameters
    ----------
    pose : array_like, shape (3,) or (..., 3)
        Poses ``(x [m], y [m], theta [rad])``.
    pose_rate : array_like, same shape
        Their rates ``(x_dot [m/s], y_dot [m/s], theta_dot [rad/s])``.

    Returns
    -------
    ndarray
        The lateral velocity, m/s, in the poses' leading shape.

    Raises
    ------
    TBGInputError
        For NaN, inf, text, a rate that is not three numbers per pose, or shapes that do
        not broadcast.
    """
    p = poses(pose)
    d = poses(pose_rate, "pose_rate")
    try:
        out = d[..., 0] * np.sin(p[..., 2]) - d[..., 1] * np.cos(p[..., 2])
    except ValueError:
        raise TBGInputError(
            f"pose_rate of shape {d.shape} does not match pose of shape {p.shape}"
        ) from None
    return np.asarray(out)


def _speeds(a: ArrayLike, b: ArrayLike, na: str, nb: str) -> tuple[FloatArray, FloatArray]:
    """Two speed arguments as finite float arrays of one broadcast shape, naming them."""
    aa, bb = real_array(a, na), real_array(b, nb)
    try:
        aa, bb = np.broadcast_arrays(aa, bb)
    except ValueError:
        raise TBGInputError(
            f"{na} of shape {aa.shape} and {nb} of shape {bb.shape} do not broadcast"
        ) from None
    return aa, bb


@dataclass(frozen=True)
class DifferentialDrive:
    """Two driving wheels on one axle, the axle centre being the unicycle's point.

    Parameters
    ----------
    wheel_radius : float
        Wheel radius, m (> 0).
    track : float
        Distance between the two wheels' contact points, m (> 0).

    Examples
    --------
    >>> robot = DifferentialDrive(wheel_radius=0.05, track=0.3)
    >>> robot.wheel_speeds(1.0, 0.0)
    (20.0, 20.0)
    """

    wheel_radius: float
    track: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "wheel_radius", positive_float(self.wheel_radius, "wheel_radius"))
        object.__setattr__(self, "track", positive_float(self.track, "track"))

    def wheel_speeds(self, v: ArrayLike, omega: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Wheel angular speeds for a body velocity.

        Parameters
        ----------
        v : array_like
            Forward speed of the axle centre, m/s.
        omega : array_like
            Turn rate, rad/s (broadcast with ``v``).

        Returns
        -------
        (float or ndarray, float or ndarray)
            ``(right, left)`` wheel speeds, rad/s (floats for scalar input).

        Raises
        ------
        TBGInputError
            For NaN, inf, text or shapes that do not broadcast.
        """
        vv, ww = _speeds(v, omega, "v", "omega")
        half = 0.5 * self.track * ww
        right = (vv + half) / self.wheel_radius
        left = (vv - half) / self.wheel_radius
        return _scalar_or_array(right), _scalar_or_array(left)

    def body_velocity(self, right: ArrayLike, left: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Body velocity from the wheels' angular speeds.

        Parameters
        ----------
        right, left : array_like
            Wheel angular speeds, rad/s (broadcast together).

        Returns
        -------
        (float or ndarray, float or ndarray)
            ``(v [m/s], omega [rad/s])`` of the axle centre (floats for scalar input).

        Raises
        ------
        TBGInputError
            For NaN, inf, text or shapes that do not broadcast.
        """
        rr, ll = _speeds(right, left, "right", "left")
        wr = rr * self.wheel_radius
        wl = ll * self.wheel_radius
        return _scalar_or_array(0.5 * (wr + wl)), _scalar_or_array((wr - wl) / self.track)


def _scalar_or_array(a: FloatArray) -> FloatArray:
    return float(a) if np.ndim(a) == 0 else a  # type: ignore[return-value]


def arc(x: float, y: float, th: float, v: float, w: float, dt: float) -> tuple[float, float, float]:
    """Exact unicycle motion for a command ``v`` (m/s), ``w`` (rad/s) held for ``dt`` (s).

    Plain floats (the robot loop's hot path): the chord of the circular arc, ``v dt
    sinc(w dt / 2)``, along the mean heading ``th + w dt / 2``. Returns ``(x, y, theta)``.
    """
    big = w * dt
    half = 0.5 * big
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
    d = v * dt * sinc
    return x + d * math.cos(th + half), y + d * math.sin(th + half), th + big
