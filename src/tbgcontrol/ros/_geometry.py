"""Planar poses from and to ROS quaternions, checked the way a node must check a stranger's data.

No rclpy here: plain floats, so the rules are testable without the ``ros`` extra.
"""

from __future__ import annotations

import math

from ..errors import TBGInputError

#: Relative deviation of ``|q|`` from 1 tolerated without comment (float32 round trips).
NORM_TOL = 1e-6
#: A heading is undefined when the body x axis is within this (rad) of vertical.
VERTICAL_TOL = 1e-3


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, bool]:
    """Heading (rad) of the body x axis projected on the ground plane, and whether ``|q| != 1``.

    Exact for any non-zero quaternion, normalised or not: the heading of the rotated x axis
    is ``atan2(2 (w z + x y), w^2 + x^2 - y^2 - z^2)``, and both arguments scale with
    ``|q|^2``. For a planar rotation (``x = y = 0``) it is the usual ``2 atan2(z, w)``.

    Raises
    ------
    TBGInputError
        For a non-finite or zero quaternion, or one that points the body x axis (almost)
        straight up or down, where the heading is undefined.
    """
    q = (x, y, z, w)
    if not all(math.isfinite(c) for c in q):
        raise TBGInputError(f"orientation must be finite, got {q!r}")
    n2 = x * x + y * y + z * z + w * w
    if n2 == 0.0:
        raise TBGInputError("orientation is the zero quaternion: no heading")
    sy = 2.0 * (w * z + x * y)
    cy = w * w + x * x - y * y - z * z
    if math.hypot(sy, cy) < math.sin(VERTICAL_TOL) * n2:
        raise TBGInputError(f"orientation {q!r} points the robot's x axis vertically: no heading")
    return math.atan2(sy, cy), abs(n2 - 1.0) > 2.0 * NORM_TOL


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion ``(x, y, z, w)`` of a rotation by ``yaw`` (rad) about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def planar_pose(
    px: float, py: float, qx: float, qy: float, qz: float, qw: float
) -> tuple[tuple[float, float, float], bool]:
    """``((x [m], y [m], theta [rad]), unnormalised)`` of a ROS pose.

    See :func:`yaw_from_quaternion`; the position must be finite (``z`` is ignored).
    """
    if not (math.isfinite(px) and math.isfinite(py)):
        raise TBGInputError(f"position must be finite, got ({px!r}, {py!r})")
    yaw, odd = yaw_from_quaternion(qx, qy, qz, qw)
    return (float(px), float(py), yaw), odd


def same_frame(a: str, b: str) -> bool:
    """Whether two frame ids name the same frame (a leading ``/`` is ignored, as tf2 does)."""
    return a.lstrip("/") == b.lstrip("/")
