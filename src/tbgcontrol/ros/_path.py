"""The designed path of one TBG run with the time each pose is reached (for the ``plan`` topic).

Law (19) in the reduced coordinates of docs/reduction.md: with ``s = ln xi``, ``r = r0 e^s``,
``alpha = alpha0 e^s`` and one scalar ODE ``du/ds = u + alpha0 e^s cos(psi)`` in
``u = sin(psi)``, ``psi = theta - phi``; then

    phi(s)   = phi0   + (psi - psi0) - alpha0 (e^s - 1),
    theta(s) = theta0 + 2 (psi - psi0) - alpha0 (e^s - 1).

The times come from the TBG itself, ``xi(t)``, so a pose sampled at ``t`` is where the design
puts the robot at ``t``; the sampled-data law meets ``r`` and ``alpha`` of it at every sample.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .. import TimeBaseGenerator, wrap_angle

#: Most poses in one published plan.
MAX_POSES = 1000
#: ``s`` below which the run is taken as arrived (``xi = 4e-18``).
S_END = -40.0
#: Points of the integration grid in ``s``.
GRID = 400
#: ``|b1|`` at or below which a start is on the singular set (the library's tie tolerance).
TIE = 1e-12


def _integrate_u(u0: float, k: float, s_out: NDArray[np.float64]) -> NDArray[np.float64]:
    """``u(s)`` of ``du/ds = u + k e^s sqrt(1 - u^2)`` from ``u(0) = u0``, at ``s_out`` (<= 0).

    Classical RK4 in plain floats on the grid ``s = -40 w^2`` (``w`` even in [0, 1], so the
    steps are short near ``s = 0``, where a start near ``b1 = 0`` changes on the scale
    ``b1^2``) merged with the output points: a few ms for a whole path, inside one control
    tick, where scipy's DOP853 at rtol 1e-10 took 30 to 100 ms here. Within 2e-6 of it
    (tested), far below what a path display needs.
    """
    w = np.linspace(0.0, 1.0, GRID)
    grid = np.unique(np.concatenate([S_END * w * w, s_out]))[::-1]  # 0 down to S_END
    exp = np.exp(grid)

    def f(uu: float, e: float) -> float:
        return uu + k * e * math.sqrt(max(1.0 - uu * uu, 0.0))

    values = np.empty(grid.size)
    uu = values[0] = u0
    for i in range(1, grid.size):
        h = float(grid[i] - grid[i - 1])
        e0, e1 = float(exp[i - 1]), float(exp[i])
        em = math.exp(float(grid[i - 1]) + 0.5 * h)
        k1 = f(uu, e0)
        k2 = f(uu + 0.5 * h * k1, em)
        k3 = f(uu + 0.5 * h * k2, em)
        k4 = f(uu + h * k3, e1)
        uu = min(1.0, max(-1.0, uu + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)))
        values[i] = uu
    idx = np.searchsorted(grid[::-1], s_out)  # every output point is on the grid
    return np.asarray(values[::-1][idx], dtype=np.float64)


def designed_path(
    start: tuple[float, float, float],
    goal: tuple[float, float, float],
    beta: float,
    tf: float,
    n: int,
    offset: float = 0.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``n`` poses of the run of law (19) from ``start`` to ``goal`` in ``tf`` s, even in time.

    With ``offset``, the law drives the point ``offset`` m behind the axle centre (a skid
    steer's no-slip point, :class:`~tbgcontrol.SkidSteerController`): the design is that
    point's run, from ``start`` to ``goal`` both moved back along their headings, and the
    poses returned are the axle centre's on it, each moved forward by ``offset`` along its
    heading (the axle centre arrives at ``goal`` with the point).

    Parameters
    ----------
    start, goal : (float, float, float)
        World poses (m, m, rad).
    beta : float
        TBG power parameter in (0, 1).
    tf : float
        Run duration, s.
    n : int
        Number of poses (>= 2), the first at ``t = 0``, the last (the goal) at ``tf``.
    offset : float
        Distance of the point the law drives behind the axle centre, m (0: the axle
        centre itself).

    Returns
    -------
    t : ndarray, shape (n,)
        Seconds from the start of the run.
    poses : ndarray, shape (n, 3)
        World poses ``(x [m], y [m], theta [rad])``; ``theta`` unwrapped along the path.
    """
    n = max(2, int(n))
    d = float(offset)
    if d != 0.0:
        t, p = designed_path(_behind(start, d), _behind(goal, d), beta, tf, n)
        p[:, 0] += d * np.cos(p[:, 2])
        p[:, 1] += d * np.sin(p[:, 2])
        p[-1, :2] = goal[0], goal[1]  # the point's goal moved forward again, without rounding
        return t, p
    t = np.linspace(0.0, tf, n)
    xi = np.asarray(TimeBaseGenerator(tf=tf, beta=beta).xi(t), dtype=np.float64)
    xi[0], xi[-1] = 1.0, 0.0
    with np.errstate(divide="ignore"):
        s = np.maximum(np.log(xi), S_END)
    gx, gy, gth = goal
    c, sn = math.cos(gth), math.sin(gth)
    dx, dy = start[0] - gx, start[1] - gy
    x0, y0 = c * dx + sn * dy, -sn * dx + c * dy
    th0 = float(wrap_angle(start[2] - gth))
    r0 = math.hypot(x0, y0)
    e = np.exp(s)
    if r0 == 0.0:  # a turn on the spot: theta = alpha0 xi
        lx = np.zeros(n)
        ly = np.zeros(n)
        lth = th0 * e
    else:
        phi0 = math.atan2(y0, x0)
        psi0 = float(wrap_angle(th0 - phi0))
        alpha0 = float(wrap_angle(th0 - 2.0 * phi0))
        cs = 1.0 if math.cos(psi0) > TIE else -1.0  # b1 = 0: the forward side, as law (19)
        k = alpha0 * cs

        u = _integrate_u(math.sin(psi0), k, s)
        psi = np.arctan2(u, cs * np.sqrt(1.0 - u * u))
        dpsi = np.asarray(wrap_angle(psi - psi0), dtype=np.float64)
        phi = phi0 + dpsi - alpha0 * (e - 1.0)
        lth = th0 + 2.0 * dpsi - alpha0 * (e - 1.0)
        r = r0 * e
        lx, ly = r * np.cos(phi), r * np.sin(phi)
        lx[-1] = ly[-1] = 0.0
        lth[-1] = th0 + 2.0 * dpsi[-1] + alpha0  # = 0 mod 2 pi: the goal heading
    poses = np.empty((n, 3))
    poses[:, 0] = gx + c * lx - sn * ly
    poses[:, 1] = gy + sn * lx + c * ly
    poses[:, 2] = gth + lth + (start[2] - gth - th0)  # continuous from the start's own angle
    return t, poses


def _behind(pose: tuple[float, float, float], d: float) -> tuple[float, float, float]:
    """The point ``d`` m behind ``pose`` along its heading (same heading)."""
    x, y, th = pose
    return x - d * math.cos(th), y - d * math.sin(th), th
