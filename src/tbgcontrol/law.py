r"""Law (19) of Tsuji, Morasso and Kaneko (ICRA 1995), and its reduced form: one definition.

In the goal frame, with ``r``, ``alpha``, ``b1``, ``b2`` of :mod:`tbgcontrol.geometry` and the
TBG gain ``g = xi'/xi`` (1/s),

    v = r g / b1,        omega = -b2 v + alpha g = g (alpha - 2 q / b1),   q = r b2 / 2.

:func:`law19` is the vectorised law; :func:`law19_scalar` is the same law on plain floats for
control loops (cross-tested against :func:`law19` in ``tests/test_law.py``).

**Reduced form.** With ``s = ln xi``, ``phi = atan2(y, x)`` and ``psi = theta - phi`` (``b1 =
cos psi``) the closed loop is ``r = r0 e^s``, ``alpha = alpha0 e^s`` and one scalar ODE,

    d psi/ds = alpha0 e^s + tan psi,   or in u = sin psi:   du/ds = u + alpha0 e^s cos psi,

``cos psi = c sqrt(1 - u^2)`` with the sign ``c = sign(b1)`` fixed for the whole run (the
singular set ``b1 = 0`` repels). The pose follows in closed form (:func:`reduced_pose`):

    phi = phi0 + (psi - psi0) - alpha0 (e^s - 1),
    theta = theta0 + 2 (psi - psi0) - alpha0 (e^s - 1).

:func:`reduced_rates` gives the commands along it in closed form (dimensionless, at
``tf = 1 s`` and ``r0 = 1 m``); :func:`integrate_path` integrates the ODE for one run (a few
hundred microseconds, pure floats), used by :func:`~tbgcontrol.simulate` and
:func:`~tbgcontrol.plan`; the batch engine integrates the same ODE for many runs at once
(:func:`reduced_rate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._validate import FloatArray
from .geometry import B1_TIE_TOL, wrap, wrap_angle
from .timebase import profile

#: Default smallest ``|b1|`` used in ``v = r g / b1`` (the command at a singular pose).
B1_FLOOR = 1e-4


def law19(
    gain: ArrayLike, pose: FloatArray, b1_floor: float = B1_FLOOR
) -> tuple[FloatArray, FloatArray]:
    """Law (19) in the goal frame, vectorised.

    Parameters
    ----------
    gain : array_like
        ``xi'/xi`` in 1/s (<= 0), broadcastable against ``pose[..., 0]``; non-finite values
        (``t >= tf``) give ``(0, 0)``.
    pose : ndarray, shape (..., 3)
        Goal-frame poses (m, m, rad).
    b1_floor : float
        Smallest ``|b1|`` used; an exact tie ``|b1| <= 1e-12`` counts as negative (forward).

    Returns
    -------
    v, omega : ndarray
        Linear (m/s) and angular (rad/s) speed.
    """
    g = np.asarray(gain, dtype=np.float64)
    g = np.where(np.isfinite(g), g, 0.0)
    x, y, th = pose[..., 0], pose[..., 1], pose[..., 2]
    r = np.hypot(x, y)
    safe = np.where(r > 0.0, r, 1.0)
    ux, uy = x / safe, y / safe
    c, s = np.cos(th), np.sin(th)
    b1 = ux * c + uy * s
    q = uy * c - ux * s  # r b2 / 2
    b1e = np.where(np.abs(b1) >= b1_floor, b1, np.where(b1 > B1_TIE_TOL, b1_floor, -b1_floor))
    alpha = wrap_angle(th - 2.0 * np.arctan2(y, x))
    v = r * g / b1e
    omega = g * (alpha - 2.0 * q / b1e)
    return v, omega


def law19_scalar(
    gain: float, x: float, y: float, th: float, b1_floor: float = B1_FLOOR
) -> tuple[float, float]:
    """:func:`law19` for one goal-frame pose in plain floats (about 1 us).

    ``gain`` must be finite (callers return ``(0, 0)`` outside the run themselves).
    """
    r = math.hypot(x, y)
    if r == 0.0:
        return 0.0, gain * wrap(th)
    ux, uy = x / r, y / r
    c, s = math.cos(th), math.sin(th)
    b1 = ux * c + uy * s
    q = uy * c - ux * s
    if abs(b1) < b1_floor:
        b1 = b1_floor if b1 > B1_TIE_TOL else -b1_floor
    return r * gain / b1, gain * (wrap(th - 2.0 * math.atan2(y, x)) - 2.0 * q / b1)


# -- the reduced form ----------------------------------------------------------------------
def reduced_rate(u: FloatArray, k_es: ArrayLike) -> FloatArray:
    """``du/ds = u + k e^s sqrt(1 - u^2)`` with ``k = alpha0 c`` (``k_es = k e^s``), vectorised."""
    root = np.sqrt(np.maximum(1.0 - u * u, 0.0))
    root *= k_es
    root += u
    return root


def reduced_rates(
    s: FloatArray, u: FloatArray, c: FloatArray, alpha0: ArrayLike, beta: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Commands along a reduced run, dimensionless (``tf = 1 s``, ``r0 = 1 m``).

    Parameters
    ----------
    s : ndarray
        ``ln xi`` (<= 0), broadcastable against ``u``.
    u, c : ndarray
        ``sin psi`` and ``cos psi`` along the run.
    alpha0 : array_like
        Start ``alpha`` (rad).
    beta : float
        TBG power parameter.

    Returns
    -------
    v, omega, dv, domega : ndarray
        ``v tf / r0 = -|xi'| / c``, ``omega tf = -|xi'| (alpha0 + 2 tan psi e^-s)``, and their
        time derivatives ``(dv/dt) tf^2 / r0``, ``(d omega/dt) tf^2`` (``d/dt = g d/ds``).
        Infinite or NaN where ``c = 0`` or ``s = 0`` (the caller sets the start row).
    """
    bell, g, shape = profile(s, beta)  # |xi'|, xi'/xi, d ln|xi'|/ds, all at tf = 1
    a0 = np.asarray(alpha0, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        tan = u / c
        ems = np.exp(-s)
        v = -bell / c
        w = -bell * (a0 + 2.0 * tan * ems)
        turn = a0 * np.exp(s) + tan  # d psi/ds
        dv = g * v * (shape + tan * turn)
        dw = g * (shape * w - 2.0 * bell * ems * ((1.0 + tan * tan) * turn - tan))
    return v, w, dv, dw


def reduced_pose(
    q0: FloatArray, psi0: float, alpha0: float, s: FloatArray, psi: FloatArray
) -> FloatArray:
    """Goal-frame poses ``(n, 3)`` at ``s = ln xi`` on the run from goal-frame ``q0``.

    ``psi`` is the reduced state at ``s`` on the same branch as ``psi0`` (see :func:`psi_of`).
    The position is the start's, scaled by ``xi = e^s`` and turned by ``phi - phi0 = (psi -
    psi0) - alpha0 (e^s - 1)`` (exact zeros stay zeros: a straight run keeps ``y = 0``).
    """
    em1 = np.expm1(s)  # e^s - 1, exact near s = 0
    dpsi = psi - psi0
    dphi = dpsi - alpha0 * em1
    xi = np.exp(s)
    c, sn = np.cos(dphi), np.sin(dphi)
    x0, y0 = float(q0[0]), float(q0[1])
    x = xi * (c * x0 - sn * y0)
    y = xi * (sn * x0 + c * y0)
    return np.stack([x, y, float(q0[2]) + 2.0 * dpsi - alpha0 * em1], axis=-1)


def psi_of(u: ArrayLike, c_sign: float) -> FloatArray:
    """``psi`` from ``u = sin psi`` on the branch ``sign(cos psi) = c_sign``, in (-pi, 3 pi/2)."""
    a = np.arcsin(np.clip(np.asarray(u, dtype=np.float64), -1.0, 1.0))
    return np.asarray(a if c_sign > 0 else np.pi - a, dtype=np.float64)


#: The near grid of :func:`integrate_path`: ``s = -S_NEAR w^2`` for ``w`` in [0, 1] ...
S_NEAR = 6.0
#: ... then linear in ``s`` down to this, below which the pose is in closed form.
S_FAR = -40.0


#: ``w`` at ``s = S_FAR``: past ``w = 1`` the map is ``s = -S_NEAR (2 w - 1)`` (C1 at w = 1).
_W_FAR = 0.5 * (1.0 - S_FAR / S_NEAR)


def _s_of_w(w: float) -> float:
    return -S_NEAR * w * w if w <= 1.0 else -S_NEAR * (2.0 * w - 1.0)


@dataclass(frozen=True)
class ReducedPath:
    """One run of the reduced ODE (:func:`integrate_path`): ``z = u e^-s`` at nodes in ``w``.

    Evaluate with :meth:`u_at` (the Dormand-Prince continuous extension, 4th order, between
    the nodes); below ``s = S_FAR`` the tail is in closed form, ``z = z_far + k (s - S_FAR)``
    (``sqrt(1 - u^2) = 1`` to double precision there).
    """

    w: FloatArray  # nodes, shape (n + 1,)
    z: FloatArray  # z at the nodes
    dense: FloatArray  # (n, 4): z(w_i + theta h_i) = z_i + dense_i . (theta, theta^2, ...)
    k: float
    c_sign: float
    touched: int
    nfev: int

    @property
    def s(self) -> FloatArray:
        """``s = ln xi`` at the nodes."""
        w = self.w
        return np.where(w <= 1.0, -S_NEAR * w * w, -S_NEAR * (2.0 * w - 1.0))

    def u_at(self, s: ArrayLike) -> FloatArray:
        """``u = sin psi`` at ``s = ln xi`` (array of values <= 0)."""
        ss = np.asarray(s, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            w = np.where(
                ss >= -S_NEAR, np.sqrt(np.maximum(-ss, 0.0) / S_NEAR), 0.5 * (1.0 - ss / S_NEAR)
            )
        w = np.minimum(w, _W_FAR)
        nodes = self.w
        i = np.clip(np.searchsorted(nodes, w, side="right") - 1, 0, nodes.size - 2)
        th = (w - nodes[i]) / (nodes[i + 1] - nodes[i])
        d = self.dense[i]
        zi = self.z[i] + th * (d[..., 0] + th * (d[..., 1] + th * (d[..., 2] + th * d[..., 3])))
        tail = ss < S_FAR
        with np.errstate(invalid="ignore", under="ignore", over="ignore"):
            zi = np.where(tail, self.z[-1] + self.k * (np.maximum(ss, -1e300) - S_FAR), zi)
            u = np.where(np.isneginf(ss), 0.0, zi * np.exp(ss))  # u -> 0 at tf
        return np.asarray(np.clip(u, -1.0, 1.0), dtype=np.float64)


def load_tables() -> None:
    """Load what :func:`integrate_path` needs on first use (scipy's RK45 table), now.

    A control loop calls it at construction, so that its first ``start`` in a process does not
    pay the import inside a tick.
    """
    _dp_dense()


def _dp_dense() -> FloatArray:
    """The Dormand-Prince 5(4) continuous extension (scipy's RK45 table), loaded once."""
    global _DP_P
    if _DP_P is None:
        from scipy.integrate import RK45  # lazily: `import tbgcontrol` stays light

        _DP_P = np.asarray(RK45.P, dtype=np.float64)
    return _DP_P


_DP_P: FloatArray | None = None


def integrate_path(
    psi0: float, alpha0: float, rtol: float = 1e-12, h_max: float = 0.04
) -> ReducedPath:
    """Integrate the reduced ODE of one run from ``psi0``, ``alpha0`` (rad), in plain floats.

    The state is ``z = u e^-s`` (``dz/ds = k sqrt(1 - u^2)``, ``k = alpha0 c``), exact for
    ``alpha0 = 0`` and slowly varying otherwise, integrated by the Dormand-Prince 5(4) pair
    with step control in ``w = sqrt(-s / 6)`` (smooth even from an exactly singular start,
    where ``cos psi ~ sqrt(-2 s)``), then, past ``w = 1``, in ``s = -6 (2 w - 1)`` down to
    ``S_FAR = -40``; steps at most ``h_max`` in ``w`` so that the cubic Hermite read-out of
    :meth:`ReducedPath.u_at` keeps the integrator's accuracy.

    Parameters
    ----------
    psi0, alpha0 : float
        Reduced start (rad): heading relative to the goal-to-robot line, and ``alpha0``.
    rtol : float
        Local error bound per step on ``z`` (relative to ``max(1, |z|)``).
    h_max : float
        Largest step in ``w``.

    Returns
    -------
    ReducedPath
    """
    c_sign = 1.0 if math.cos(psi0) > B1_TIE_TOL else -1.0  # the documented tie: forward
    k = alpha0 * c_sign
    sqrt, exp = math.sqrt, math.exp

    two_s = -2.0 * S_NEAR

    def rate(w: float, z: float) -> float:  # dz/dw = ds/dw k sqrt(1 - u^2), u = z e^s
        if w <= 1.0:
            u = z * exp(-S_NEAR * w * w)
            d = 1.0 - u * u
            return two_s * w * k * sqrt(d) if d > 0.0 else 0.0
        u = z * exp(-S_NEAR * (2.0 * w - 1.0))
        d = 1.0 - u * u
        return two_s * k * sqrt(d) if d > 0.0 else 0.0

    z = math.sin(psi0)
    nfev = 1
    ws = [0.0]
    zs = [z]
    f = rate(0.0, z)
    stages: list[tuple[float, ...]] = []
    touched = 0
    w = 0.0
    h = 1e-6
    while w < _W_FAR:
        # a step at most 0.3 w near the start, where cos psi ~ w (a singular start), so that
        # the cubic read-out stays accurate relative to cos psi; 5 h_max in the smooth tail
        h = min(h, max(0.3 * w, 1e-6), h_max if w < 1.0 else 5.0 * h_max, _W_FAR - w)
        if w < 1.0 < w + h:
            h = 1.0 - w  # a node at the junction of the two maps
        k1 = f
        k2 = rate(w + 0.2 * h, z + h * 0.2 * k1)
        k3 = rate(w + 0.3 * h, z + h * (3 / 40 * k1 + 9 / 40 * k2))
        k4 = rate(w + 0.8 * h, z + h * (44 / 45 * k1 - 56 / 15 * k2 + 32 / 9 * k3))
        k5 = rate(
            w + 8 / 9 * h,
            z + h * (19372 / 6561 * k1 - 25360 / 2187 * k2 + 64448 / 6561 * k3 - 212 / 729 * k4),
        )
        k6 = rate(
            w + h,
            z
            + h
            * (
                9017 / 3168 * k1
                - 355 / 33 * k2
                + 46732 / 5247 * k3
                + 49 / 176 * k4
                - 5103 / 18656 * k5
            ),
        )
        z1 = z + h * (
            35 / 384 * k1 + 500 / 1113 * k3 + 125 / 192 * k4 - 2187 / 6784 * k5 + 11 / 84 * k6
        )
        f1 = rate(w + h, z1)
        err = h * abs(
            71 / 57600 * k1
            - 71 / 16695 * k3
            + 71 / 1920 * k4
            - 17253 / 339200 * k5
            + 22 / 525 * k6
            - 1 / 40 * f1
        )
        tol = rtol * max(1.0, abs(z))
        nfev += 6
        if err > tol and h > 1e-12:
            h *= max(0.2, 0.9 * (tol / err) ** 0.2)
            continue
        w += h
        z = z1
        f = f1
        lim = exp(-_s_of_w(w))
        if abs(z) >= lim:  # |u| reached 1: a cusp (never, for law (19), after t = 0)
            touched += 1
            z = math.copysign(lim, z)
            f = rate(w, z)
        ws.append(w)
        zs.append(z)
        stages.append((h * k1, 0.0, h * k3, h * k4, h * k5, h * k6, h * f1))
        h *= min(5.0, 0.9 * (tol / err) ** 0.2) if err > 0.0 else 5.0
    dense = np.asarray(stages, dtype=np.float64).reshape(-1, 7) @ _dp_dense()
    return ReducedPath(
        w=np.asarray(ws),
        z=np.asarray(zs),
        dense=dense,
        k=k,
        c_sign=c_sign,
        touched=touched,
        nfev=nfev,
    )


__all__ = [
    "B1_FLOOR",
    "ReducedPath",
    "integrate_path",
    "law19",
    "law19_scalar",
    "psi_of",
    "reduced_pose",
    "reduced_rate",
    "reduced_rates",
]
