"""The plant under a zero-order hold: commands held over each sample along exact arcs.

The plant runs in the goal frame (so that the pose error keeps its precision near the goal);
each sample measures the world pose (optionally with noise), asks the controller for the
command to hold, adds a velocity disturbance, and moves the robot along the exact arc of
:func:`~tbgcontrol.plant.arc`. A push displaces the robot once.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, finite_float, real_array
from ..errors import TBGInputError
from ..geometry import _from_goal_frame, _to_goal_frame
from ..plant import arc

Command = Callable[[float, FloatArray], tuple[float, float]]
Disturbance = tuple[float, float] | Callable[[float], tuple[float, float]]


def sample_bounds(t_end: float, h: float, tf: float | None) -> FloatArray:
    """Sample instants k h up to t_end, with t_end (and tf, where a run ends) added."""
    n = math.floor(t_end / h * (1.0 + 1e-12))
    marks = [k * h for k in range(n + 1)] + [t_end]
    if tf is not None and tf < t_end:
        marks.append(tf)
    bounds: FloatArray = np.unique(np.array(marks, dtype=float))
    # a sample period longer than the run (rate < 1/t_end) must not drop the row at t_end
    keep = np.concatenate([[True], np.diff(bounds) > 1e-12 * min(h, t_end)])
    out: FloatArray = bounds[keep]
    return out


def zero_order_hold(
    goal: FloatArray,
    p0: FloatArray,
    bounds: FloatArray,
    rows_t: FloatArray,
    command: Command,
    measure: Callable[[FloatArray], FloatArray] | None = None,
    disturbance: Callable[[float], tuple[float, float]] | None = None,
    push: tuple[float, float, float, float] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Hold ``command(t_k, measured world pose)`` over each sample, exact arcs between.

    The plant runs in the goal frame; ``disturbance(t_k)`` (m/s, rad/s) is added to the
    held command; ``push = (t, dx, dy, dtheta)`` displaces the world pose at the first sample at
    or after ``t``. Returns goal-frame poses and the held commands at ``rows_t``.
    """
    # the formulas of to_goal_frame / from_goal_frame, without their checks, on every sample
    q = _to_goal_frame(p0, goal)
    x, y, th = float(q[0]), float(q[1]), float(q[2])
    out_pose = np.empty((rows_t.size, 3))
    out_u = np.empty((rows_t.size, 2))
    pushed = push is None
    h_min = float(np.min(np.diff(bounds))) if bounds.size > 1 else 1.0
    j = 0
    for k in range(bounds.size):
        t_k = float(bounds[k])
        t_next = float(bounds[k + 1]) if k + 1 < bounds.size else math.inf
        if not pushed and push is not None and t_k >= push[0] - 1e-12:
            world = _from_goal_frame(np.array([x, y, th]), goal) + np.asarray(push[1:])
            x, y, th = (float(c) for c in _to_goal_frame(world, goal))
            pushed = True
        world = _from_goal_frame(np.array([x, y, th]), goal)
        v, w = command(t_k, measure(world) if measure is not None else world)
        dv, dw = (0.0, 0.0) if disturbance is None else disturbance(t_k)
        va, wa = v + dv, w + dw
        while j < rows_t.size and rows_t[j] < t_next - 1e-12 * h_min:
            out_pose[j] = arc(x, y, th, va, wa, float(rows_t[j]) - t_k)
            out_u[j] = (v, w)
            j += 1
        if math.isfinite(t_next):
            x, y, th = arc(x, y, th, va, wa, t_next - t_k)
    return out_pose, out_u


def disturbance_fn(
    d: tuple[float, float] | Callable[[float], tuple[float, float]] | None,
) -> Callable[[float], tuple[float, float]] | None:
    """A disturbance ``(dv, domega)`` (m/s, rad/s) or function of ``t`` as a function of ``t``."""
    if d is None or callable(d):
        return d
    if isinstance(d, str | bytes):
        raise TBGInputError(f"disturbance must be (dv, domega) or a function, got {d!r}")
    try:
        a, b = d
    except (TypeError, ValueError):
        raise TBGInputError(f"disturbance must be (dv, domega) or a function, got {d!r}") from None
    dv, dw = finite_float(a, "disturbance dv"), finite_float(b, "disturbance domega")
    return lambda t: (dv, dw)


def push_spec(p: ArrayLike | None) -> tuple[float, float, float, float] | None:
    """``push = (t [s], dx [m], dy [m], dtheta [rad])`` as four floats, or ``None``."""
    if p is None:
        return None
    a = real_array(p, "push")
    if a.shape != (4,):
        raise TBGInputError(f"push must be four finite numbers (t, dx, dy, dtheta), got {p!r}")
    return float(a[0]), float(a[1]), float(a[2]), float(a[3])
