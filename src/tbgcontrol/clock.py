"""A fast TBG clock for control loops: ``xi(t)`` and ``xi'/xi`` from a table, in plain floats.

One scalar call of :func:`scipy.special.betaincinv` costs a few microseconds, too much for a
loop that must answer in a few. By the symmetry of eq. (4), ``1 - xi(t) = xi(tf - t) =
W(t/tf)`` with one function ``W`` on ``[0, 1/2]``. Near 0, ``I_W(a, a) = u`` gives
``W = z rho(z)`` with ``z = (a B u)^(1/a)`` (``a = 1 - beta``, ``B = B(a, a)``) and ``rho``
analytic, ``rho(0) = 1``; so ``rho`` is tabulated as piecewise degree-8 polynomials on 32
intervals of ``z``, fitted at Chebyshev nodes to :func:`betaincinv`. Relative error of
``xi`` and of ``1 - xi``: about 1e-14 over the whole run (tested against the closed form).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
from numpy.polynomial import chebyshev as cheb
from numpy.typing import ArrayLike

from ._validate import FloatArray, open_unit
from .timebase import (
    XI_ASYMPTOTIC,
    beta_constant,
    check_tf,
    gain_from_pair,
    inverse_ibeta_symmetric,
)

_INTERVALS = 32
_DEGREE = 8


@functools.lru_cache(maxsize=256)
def _table(beta: float) -> tuple[float, tuple[tuple[float, ...], ...]]:
    """The interval width in ``z`` and the polynomial coefficients of ``rho`` for ``beta``.

    ``W(u) = 1 - xi(u tf)`` does not depend on ``tf``, so neither does the table.
    """
    a = 1.0 - beta
    ab = a * beta_constant(beta)
    h = (ab * 0.5) ** (1.0 / a) * (1.0 + 1e-9) / _INTERVALS
    nodes = np.cos(np.pi * (np.arange(_DEGREE + 1) + 0.5) / (_DEGREE + 1))
    table = []
    for i in range(_INTERVALS):
        z = h * (i + (nodes + 1.0) / 2.0)
        w = inverse_ibeta_symmetric(a, z**a / ab)
        rho = w / z
        coef = cheb.cheb2poly(cheb.chebfit(nodes, rho, _DEGREE))
        coef = np.pad(coef, (0, _DEGREE + 1 - coef.size))  # cheb2poly trims trailing zeros
        table.append(tuple(float(c) for c in coef))
    return h, tuple(table)


class FastClock:
    """``xi``, ``1 - xi`` and the gain ``xi'/xi`` of a TBG, as plain floats, fast.

    Parameters
    ----------
    tf : float
        Convergence time, s.
    beta : float
        Power parameter in (0, 1).
    """

    def __init__(self, tf: float, beta: float) -> None:
        self.tf = check_tf(tf, "tf")
        self.beta = open_unit(beta, "beta")
        a = 1.0 - self.beta
        self._a = a
        big_b = beta_constant(self.beta)
        self.gamma = big_b / self.tf
        self._ab = a * big_b
        self._inv_a = 1.0 / a
        self._h, self._table = _table(self.beta)  # depends on beta only: built once per beta
        self._coef = np.array(self._table)  # (intervals, degree + 1), for pair_array
        self._flat = tuple(c for row in self._table for c in row)  # for table_w
        #: the flat table as an array (the compiled tick's argument)
        self.coef = np.array(self._flat)

    def pair_array(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """:meth:`pair` for an array of times (s): the same table, evaluated with numpy."""
        tt = np.asarray(t, dtype=np.float64)
        u = tt / self.tf
        early = u <= 0.5
        arg = np.clip(np.where(early, u, (self.tf - tt) / self.tf), 0.0, 0.5)
        z = (self._ab * arg) ** self._inv_a
        i = np.clip((z / self._h).astype(np.int64), 0, _INTERVALS - 1)
        x = 2.0 * (z - self._h * i) / self._h - 1.0
        c = self._coef[i]
        rho = c[..., _DEGREE]
        for k in range(_DEGREE - 1, -1, -1):
            rho = rho * x + c[..., k]
        w = z * rho
        xi = np.where(early, 1.0 - w, w)
        om = np.where(early, w, 1.0 - w)
        xi = np.where(u <= 0.0, 1.0, np.where(u >= 1.0, 0.0, xi))
        om = np.where(u <= 0.0, 0.0, np.where(u >= 1.0, 1.0, om))
        return xi, om

    def gain_array(self, t: ArrayLike) -> FloatArray:
        """:meth:`gain` for an array of times (s) (:func:`~tbgcontrol.timebase.gain_from_pair`)."""
        tt = np.asarray(t, dtype=np.float64)
        xi, om = self.pair_array(tt)
        return gain_from_pair(tt, xi, om, self.tf, self.beta)

    def log_xi(self, t: ArrayLike) -> FloatArray:
        """``ln xi(t)`` for an array of times (s), accurate near 0 and ``tf``; ``-inf`` at tf."""
        xi, om = self.pair_array(t)
        with np.errstate(divide="ignore"):
            return np.asarray(np.where(xi > 0.5, np.log1p(-om), np.log(xi)), dtype=np.float64)

    def _w(self, u: float) -> float:
        """``W(u) = 1 - xi(u tf)`` for ``u`` in ``[0, 1/2]``."""
        return table_w(u, self._ab, self._inv_a, self._h, self._flat)

    def pair(self, t: float) -> tuple[float, float]:
        """``(xi(t), 1 - xi(t))`` at time ``t`` (s), each to full relative precision."""
        return table_pair(t, self.tf, self._ab, self._inv_a, self._h, self._flat)

    def gain(self, t: float) -> float:
        """``xi'/xi`` (1/s) at time ``t`` (s): 0 for ``t <= 0``, ``-inf`` for ``t >= tf``."""
        return table_gain(
            t, self.tf, self._a, self.gamma, self.beta, self._ab, self._inv_a, self._h, self._flat
        )


# -- the clock in plain floats: also compiled into the robot loop's tick (robot/_tick.py) ----
def table_w(u: float, ab: float, inv_a: float, hz: float, coef: Sequence[float]) -> float:
    """``W(u) = 1 - xi(u tf)`` for ``u`` in ``[0, 1/2]`` from the flat table ``coef``.

    ``coef`` holds the degree-8 coefficients of interval ``i`` at ``9 i .. 9 i + 8``;
    ``ab = a B``, ``inv_a = 1 / a`` (``a = 1 - beta``), ``hz`` the interval width in ``z``.
    """
    if u <= 0.0:
        return 0.0
    z = (ab * u) ** inv_a
    i = int(z / hz)
    if i >= _INTERVALS:
        i = _INTERVALS - 1
    x = 2.0 * (z - hz * i) / hz - 1.0
    k = (_DEGREE + 1) * i  # degree 8, Horner unrolled
    rho = coef[k + 8] * x + coef[k + 7]
    rho = rho * x + coef[k + 6]
    rho = rho * x + coef[k + 5]
    rho = rho * x + coef[k + 4]
    rho = rho * x + coef[k + 3]
    rho = rho * x + coef[k + 2]
    rho = (rho * x + coef[k + 1]) * x
    return float(z * (rho + coef[k]))


def table_pair(
    t: float, tf: float, ab: float, inv_a: float, hz: float, coef: Sequence[float]
) -> tuple[float, float]:
    """``(xi(t), 1 - xi(t))`` at ``t`` (s) of a run of ``tf`` s (see :func:`table_w`)."""
    u = t / tf
    if u <= 0.0:
        return 1.0, 0.0
    if u >= 1.0:
        return 0.0, 1.0
    if u <= 0.5:
        w = table_w(u, ab, inv_a, hz, coef)
        return 1.0 - w, w
    w = table_w((tf - t) / tf, ab, inv_a, hz, coef)
    return w, 1.0 - w


def table_gain(
    t: float,
    tf: float,
    a: float,
    gamma: float,
    beta: float,
    ab: float,
    inv_a: float,
    hz: float,
    coef: Sequence[float],
) -> float:
    """``xi'/xi`` (1/s) at ``t`` (s): 0 for ``t <= 0``, ``-inf`` for ``t >= tf``."""
    if t <= 0.0:
        return 0.0
    if t >= tf:
        return -math.inf
    xi, om = table_pair(t, tf, ab, inv_a, hz, coef)
    if xi < XI_ASYMPTOTIC:  # timebase.asymptotic_gain, in floats
        return -1.0 / (a * (tf - t))
    return float(-gamma * xi ** (beta - 1.0) * om**beta)
