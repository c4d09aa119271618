"""The Time Base Generator (TBG) of Tsuji, Morasso and Kaneko (1995), eqs. (4)-(6).

``xi(t)`` falls from 1 to 0 in exactly ``tf`` seconds with a bell-shaped rate
``xi_dot = -gamma (xi (1 - xi))**beta``. Integrating eq. (4) from ``xi = 1`` gives the
closed form

    1 - t / tf = I_xi(1 - beta, 1 - beta)     so     xi(t) = I^-1_{1 - t/tf}(1 - beta, 1 - beta)

with ``I`` the regularized incomplete beta function; this module evaluates it with
:func:`scipy.special.betaincinv`, using the symmetry ``I_x(a, a) = 1 - I_{1-x}(a, a)`` so
that both ``xi`` and ``1 - xi`` keep full relative precision at either end.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ._validate import FloatArray, open_unit, positive_float, real_array, show
from .errors import SteepTimeBaseWarning, TBGInputError

#: The range of ``tf`` (s) the package accepts: a nanosecond to 30 years. Outside it the
#: commands (``r0 / tf``, ``r0 / tf^2``) over- or underflow for ordinary distances.
TF_MIN, TF_MAX = 1e-9, 1e9


def check_tf(value: object, name: str = "tf") -> float:
    """``value`` as a float in ``[TF_MIN, TF_MAX]`` s, or a :class:`TBGInputError` naming it.

    Parameters
    ----------
    value : object
        A convergence time, s: a number (not text or a bool).
    name : str
        The argument's name, for the message.

    Returns
    -------
    float
        ``value`` in s, in ``[1e-9, 1e9]``.

    Raises
    ------
    TBGInputError
        For a value that is not a finite number > 0, or outside ``[1e-9, 1e9]`` s.
    """
    tf = positive_float(value, name)
    if not TF_MIN <= tf <= TF_MAX:
        raise TBGInputError(f"{name} must lie in [{TF_MIN:g}, {TF_MAX:g}] s, got {tf!r}")
    return tf


def _times(t: ArrayLike) -> FloatArray:
    """Times (s) as a float array: numbers only, ``+-inf`` allowed (before 0, after tf), no NaN."""
    return real_array(t, "t", finite=False)


#: A peak ``|xi'|`` above this (in 1/tf; 1.4 at beta = 0.5, 50 at beta = 0.99) is warned of.
STEEP_PEAK = 100.0

#: Below this xi the asymptotic gain -1/((1-beta)(tf-t)) is exact to double precision.
XI_ASYMPTOTIC = 1e-200


def beta_constant(beta: float) -> float:
    """``B = Gamma(1-beta)^2 / Gamma(2-2beta) = B(a, a)`` with ``a = 1 - beta`` (dimensionless).

    ``gamma = B / tf`` (eq. 6). Computed in logs, so that ``beta`` close to 1 does not overflow.

    Parameters
    ----------
    beta : float
        TBG power parameter (dimensionless), in (0, 1) (not checked).

    Returns
    -------
    float
        ``B`` (dimensionless); ``gamma = B / tf`` in 1/s.
    """
    a = 1.0 - beta
    return math.exp(2.0 * math.lgamma(a) - math.lgamma(2.0 * a))


def asymptotic_gain(beta: float, time_to_go: ArrayLike) -> FloatArray:
    """``xi'/xi ~ -1 / ((1 - beta) (tf - t))`` in 1/s, exact once ``xi < 1e-200``.

    Parameters
    ----------
    beta : float
        TBG power parameter (dimensionless), in (0, 1).
    time_to_go : array_like
        ``tf - t`` in s (> 0).

    Returns
    -------
    ndarray
        The gain in 1/s, the shape of ``time_to_go`` (``-inf`` where it is 0).
    """
    with np.errstate(divide="ignore"):
        return np.asarray(-1.0 / ((1.0 - beta) * np.asarray(time_to_go, dtype=np.float64)))


def gain_from_pair(
    t: FloatArray, xi: FloatArray, om: FloatArray, tf: float, beta: float
) -> FloatArray:
    """The gain ``xi'/xi = -gamma xi^(beta-1) (1-xi)^beta`` (1/s) from ``xi`` and ``1 - xi``.

    Without 0/0: ``-1/((1 - beta)(tf - t))`` once ``xi < 1e-200``; 0 for ``t <= 0`` and
    ``-inf`` for ``t >= tf``. The one definition behind :meth:`TimeBaseGenerator.gain` and
    :meth:`tbgcontrol.clock.FastClock.gain_array`.

    Parameters
    ----------
    t : ndarray
        Times in s (checked by the caller: no NaN).
    xi, om : ndarray
        ``xi(t)`` and ``1 - xi(t)`` (dimensionless), the shape of ``t``.
    tf : float
        Convergence time, s.
    beta : float
        TBG power parameter (dimensionless), in (0, 1).

    Returns
    -------
    ndarray
        ``xi'/xi`` in 1/s, ``<= 0``, the shape of ``t``.
    """
    gamma = beta_constant(beta) / tf
    small = xi < XI_ASYMPTOTIC
    with np.errstate(divide="ignore", invalid="ignore"):
        g = -gamma * np.where(small, 1.0, xi) ** (beta - 1.0) * om**beta
        asym = asymptotic_gain(beta, tf - t)
    g = np.where(small, asym, g)
    return np.asarray(np.where(t >= tf, -np.inf, np.where(t <= 0.0, 0.0, g)), dtype=np.float64)


def profile(s: ArrayLike, beta: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The TBG as a function of ``s = ln xi`` at ``tf = 1 s``: ``(|xi'|, xi'/xi, d ln|xi'|/ds)``.

    ``|xi'| = B e^{beta s} (1 - e^s)^beta`` with ``B`` = :func:`beta_constant`; for another
    ``tf`` divide the first two by ``tf`` (1/s); the third is dimensionless.

    Parameters
    ----------
    s : array_like
        ``ln xi`` (dimensionless), ``<= 0``.
    beta : float
        TBG power parameter (dimensionless), in (0, 1).

    Returns
    -------
    bell, gain, shape : ndarray
        ``|xi'|`` and ``xi'/xi`` in 1/s at ``tf = 1 s``, and ``d ln|xi'|/ds``
        (dimensionless), each the shape of ``s``.
    """
    big_b = beta_constant(beta)
    e = np.exp(np.asarray(s, dtype=np.float64))
    with np.errstate(divide="ignore", invalid="ignore"):
        bell = big_b * e**beta * (1.0 - e) ** beta
        gain = -big_b * e ** (beta - 1.0) * (1.0 - e) ** beta
        shape = beta - beta * e / (1.0 - e)
    return bell, gain, shape


def inverse_ibeta_symmetric(a: float, u: ArrayLike) -> FloatArray:
    """``x`` with ``I_x(a, a) = u``: :func:`scipy.special.betaincinv` polished by Newton steps.

    scipy's inverse is off by up to ~1e-8 at sporadic points (seen with scipy 1.17 near
    ``u = 1/2``, e.g. ``a = 0.3559, u = 0.5 - 1e-16``); one Newton step on the forward
    :func:`scipy.special.betainc` (quadratic: 1e-8 to 1e-16) brings it back to rounding
    level.

    Parameters
    ----------
    a : float
        Shape parameter (dimensionless, > 0): ``1 - beta`` for the TBG.
    u : array_like
        Values of ``I_x(a, a)`` in [0, 1] (dimensionless).

    Returns
    -------
    ndarray
        ``x`` in [0, 1] (dimensionless), the shape of ``u``.
    """
    from scipy.special import betainc, betaincinv  # lazily: `import tbgcontrol` stays light

    uu = np.asarray(u, dtype=np.float64)
    x = np.asarray(betaincinv(a, a, uu), dtype=np.float64)
    log_b = math.log(beta_constant(1.0 - a))
    for _ in range(1):  # Newton is quadratic: one step takes 1e-8 to rounding
        inside = (x > 0.0) & (x < 1.0)
        xs = np.where(inside, x, 0.5)
        f = betainc(a, a, xs) - uu
        # dI/dx = (x (1 - x))^(a-1) / B(a, a), in logs for tiny x
        step = f * np.exp(log_b + (1.0 - a) * (np.log(xs) + np.log1p(-xs)))
        x = np.where(inside, np.clip(xs - step, 0.0, 1.0), x)
    return x


@dataclass(frozen=True)
class TimeBaseGenerator:
    """Time Base Generator ``xi(t)`` of eq. (4), exact closed form.

    Parameters
    ----------
    tf : float
        Convergence time in s; ``xi(tf) = 0``. In ``[1e-9, 1e9]`` s.
    beta : float
        Power parameter of eq. (4), dimensionless, in the open interval (0, 1).

    Attributes
    ----------
    gamma : float
        Rate constant of eq. (6), in 1/s: ``Gamma(1-beta)**2 / (tf Gamma(2-2beta))``.

    Notes
    -----
    ``xi = 1`` for ``t <= 0`` and ``xi = 0`` for ``t >= tf``. The gain ``xi_dot/xi`` of the
    feedback law behaves like ``-1 / ((1 - beta) (tf - t))`` as ``t -> tf``.

    Examples
    --------
    >>> tbg = TimeBaseGenerator(tf=1.0, beta=0.75)
    >>> float(tbg.xi(0.5))
    0.5
    >>> bool(abs(tbg.xi_dot(0.5) + tbg.gamma * 4 ** -0.75) < 1e-12)
    True
    """

    tf: float
    beta: float
    gamma: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "tf", check_tf(self.tf, "tf"))
        object.__setattr__(self, "beta", open_unit(self.beta, "beta"))
        object.__setattr__(self, "gamma", beta_constant(self.beta) / self.tf)
        steep = self.gamma * self.tf * 4.0**-self.beta  # peak |xi'| in units of 1/tf
        if steep > STEEP_PEAK:
            warnings.warn(
                f"beta = {self.beta!r} is close to 1: the TBG's peak rate is {steep:.3g}/tf, so "
                f"speeds peak near {steep:.3g} r0/tf (a 5 m run in 1 s: {5 * steep:.3g} m/s)",
                SteepTimeBaseWarning,
                stacklevel=3,
            )

    # -- the closed form ---------------------------------------------------------------

    @property
    def a(self) -> float:
        """Shape parameter ``1 - beta`` (dimensionless) of the incomplete beta function."""
        return 1.0 - self.beta

    def xi_pair(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Return ``(xi(t), 1 - xi(t))``, each with full relative precision.

        Parameters
        ----------
        t : array_like
            Time in s; ``+-inf`` allowed (``-inf``: before the run, ``+inf``: after it).

        Returns
        -------
        xi, one_minus_xi : ndarray
            ``xi`` and ``1 - xi`` (dimensionless), arrays of the shape of ``t``: ``(1, 0)``
            for ``t <= 0`` and ``(0, 1)`` for ``t >= tf``.

        Raises
        ------
        TBGInputError
            For NaN, text, bools or None in ``t``.
        """
        tt = _times(t)
        a = self.a
        with np.errstate(over="ignore"):  # (|t| near the float maximum: the clip's end)
            u = np.clip(tt / self.tf, 0.0, 1.0)
        early = u <= 0.5
        xi = np.empty_like(u)
        om = np.empty_like(u)
        # 1 - xi from the left end, xi from the right end: no cancellation either way.
        om_early = inverse_ibeta_symmetric(a, u[early])
        om[early] = om_early
        xi[early] = 1.0 - om_early
        with np.errstate(over="ignore"):
            tau = np.clip((self.tf - tt[~early]) / self.tf, 0.0, 1.0)
        xi_late = inverse_ibeta_symmetric(a, tau)
        xi[~early] = xi_late
        om[~early] = 1.0 - xi_late
        return xi, om

    def xi(self, t: ArrayLike) -> FloatArray:
        """TBG output ``xi(t)`` (dimensionless), 1 at ``t <= 0`` and 0 at ``t >= tf``.

        Parameters
        ----------
        t : array_like
            Time in s; ``+-inf`` allowed.

        Returns
        -------
        ndarray
            ``xi`` (dimensionless, in [0, 1]) with the shape of ``t``.

        Raises
        ------
        TBGInputError
            For NaN, text, bools or None in ``t``.
        """
        return self.xi_pair(t)[0]

    def xi_dot(self, t: ArrayLike) -> FloatArray:
        """Rate ``d xi/dt = -gamma (xi (1 - xi))**beta`` in 1/s (eq. 4); 0 outside (0, tf).

        Parameters
        ----------
        t : array_like
            Time in s; ``+-inf`` allowed.

        Returns
        -------
        ndarray
            ``xi'`` in 1/s, ``<= 0``, with the shape of ``t``; its smallest value,
            ``-peak_rate``, is at ``t = tf/2`` (:attr:`peak_rate`).

        Raises
        ------
        TBGInputError
            For NaN, text, bools or None in ``t``.
        """
        xi, om = self.xi_pair(t)
        return np.asarray(-self.gamma * (xi * om) ** self.beta, dtype=np.float64)

    def xi_ddot(self, t: ArrayLike) -> FloatArray:
        """Second derivative ``gamma**2 beta (xi(1-xi))**(2beta-1) (1 - 2 xi)`` in 1/s^2.

        It is 0 outside ``[0, tf]``; at ``t = 0`` and ``t = tf`` it is infinite for
        ``beta < 1/2`` (the TBG's acceleration is unbounded there).

        Parameters
        ----------
        t : array_like
            Time in s; ``+-inf`` allowed.

        Returns
        -------
        ndarray
            ``xi''`` in 1/s^2 with the shape of ``t``: negative before ``tf/2``, positive
            after it. At ``t = 0`` and ``t = tf``: ``-inf`` and ``+inf`` for ``beta < 1/2``,
            ``-gamma**2 / 2`` and ``gamma**2 / 2`` for ``beta = 1/2``, 0 for ``beta > 1/2``.

        Raises
        ------
        TBGInputError
            For NaN, text, bools or None in ``t``.
        """
        tt = _times(t)
        xi, om = self.xi_pair(tt)
        with np.errstate(divide="ignore"):
            out = (
                self.gamma**2 * self.beta * (xi * om) ** (2.0 * self.beta - 1.0) * (1.0 - 2.0 * xi)
            )
        return np.where((tt < 0.0) | (tt > self.tf), 0.0, out)

    def gain(self, t: ArrayLike) -> FloatArray:
        """Feedback gain ``xi_dot / xi`` in 1/s, evaluated without 0/0.

        Returns 0 for ``t <= 0`` and ``-inf`` for ``t >= tf``. Near ``tf`` it uses
        ``-1 / ((1 - beta) (tf - t))``, exact to double precision once ``xi < 1e-200``.

        Parameters
        ----------
        t : array_like
            Time in s; ``+-inf`` allowed.

        Returns
        -------
        ndarray
            ``xi'/xi`` in 1/s, ``<= 0`` (finite for every ``t < tf``), with the shape of
            ``t``.

        Raises
        ------
        TBGInputError
            For NaN, text, bools or None in ``t``.
        """
        tt = _times(t)
        xi, om = self.xi_pair(tt)
        return gain_from_pair(tt, xi, om, self.tf, self.beta)

    def time_at(self, xi: ArrayLike) -> FloatArray:
        """Inverse of :meth:`xi`: the time at which the TBG reaches ``xi``.

        Parameters
        ----------
        xi : array_like
            Values of the TBG in [0, 1] (dimensionless).

        Returns
        -------
        ndarray
            Times, s, in [0, tf].

        Raises
        ------
        TBGInputError
            For a value outside [0, 1] (the TBG never takes it), NaN or text.
        """
        from scipy.special import betainc

        x = real_array(xi, "xi", finite=False)
        bad = ~((x >= 0.0) & (x <= 1.0))
        if bad.any():
            raise TBGInputError(f"xi must lie in [0, 1], got {show(float(x[bad].flat[0]))}")
        a = self.a
        t = np.where(x >= 0.5, betainc(a, a, 1.0 - x), 1.0 - betainc(a, a, x))
        return np.asarray(self.tf * t, dtype=np.float64)

    def time_at_log(self, s: ArrayLike) -> FloatArray:
        """Time at which ``ln xi = s``, accurate near ``t = 0`` too.

        Parameters
        ----------
        s : array_like
            Logarithms of the TBG's value, ``<= 0`` (``-inf``: ``xi = 0``).

        Returns
        -------
        ndarray
            Times, s, in [0, tf].

        Raises
        ------
        TBGInputError
            For a value above 0 (``xi > 1``), NaN or text.
        """
        from scipy.special import betainc

        ss = real_array(s, "s", finite=False)
        bad = ~(ss <= 0.0)
        if bad.any():
            raise TBGInputError(f"s = ln xi must be <= 0, got {show(float(ss[bad].flat[0]))}")
        a = self.a
        x = np.exp(ss)
        om = -np.expm1(ss)
        t = np.where(x >= 0.5, betainc(a, a, om), 1.0 - betainc(a, a, x))
        return np.asarray(self.tf * t, dtype=np.float64)

    def log_xi(self, t: ArrayLike) -> FloatArray:
        """``ln xi(t)``, accurate near ``t = 0`` (via ``log1p(-(1 - xi))``); ``-inf`` at ``tf``.

        Parameters
        ----------
        t : array_like
            Time in s; ``+-inf`` allowed.

        Returns
        -------
        ndarray
            ``ln xi`` (dimensionless, ``<= 0``) with the shape of ``t``: 0 for ``t <= 0``,
            ``-inf`` for ``t >= tf``.

        Raises
        ------
        TBGInputError
            For NaN, text, bools or None in ``t``.
        """
        xi, om = self.xi_pair(t)
        with np.errstate(divide="ignore"):
            return np.asarray(np.where(xi > 0.5, np.log1p(-om), np.log(xi)), dtype=np.float64)

    @property
    def peak_rate(self) -> float:
        """Largest ``|xi_dot|``, ``gamma 4**-beta`` in 1/s, reached at ``t = tf/2``."""
        return float(self.gamma * 4.0**-self.beta)

    # -- the paper's own form ----------------------------------------------------------
    def xi_ode(self, t: ArrayLike, eps: float = 1e-9) -> FloatArray:
        """Eq. (4) integrated numerically from ``xi(0) = 1 - eps``, as in the paper.

        ``xi = 1`` is a non-Lipschitz equilibrium, so the paper starts just below it; the
        result is the closed form shifted earlier by ``time_at(1 - eps)`` (a few 1e-5 tf
        for ``eps = 1e-9``).

        Parameters
        ----------
        t : array_like
            Times in s, >= 0 (finite; a time ``<= 0`` gives ``1 - eps``).
        eps : float
            Initial offset from 1 (dimensionless), in (0, 1).

        Returns
        -------
        ndarray
            ``xi`` at ``t`` (dimensionless, in [0, 1]), with the shape of ``t``; 0 once the
            integration has reached 0.

        Raises
        ------
        TBGInputError
            For an ``eps`` outside (0, 1), or NaN, inf, text or bools in ``t``.
        """
        from scipy.integrate import solve_ivp

        eps = open_unit(eps, "eps")
        tt = real_array(t, "t")
        flat = tt.ravel()
        beta, gamma = self.beta, self.gamma
        t_max = float(max(flat.max(initial=0.0), 1e-300))

        # Eq. (4) is integrated for 1 - xi while xi > 1/2 and for xi after: the state that
        # is small keeps its relative precision (xi(0) = 1 - 1e-9 has 7 digits in 1 - xi).
        def rhs(_t: float, y: FloatArray) -> FloatArray:
            w = max(float(y[0]), 0.0)
            return np.array([gamma * (w * max(1.0 - w, 0.0)) ** beta])

        def at_half(_t: float, y: FloatArray) -> float:
            return float(y[0]) - 0.5

        def at_zero(_t: float, y: FloatArray) -> float:
            return float(y[0])

        at_half.terminal = True  # type: ignore[attr-defined]
        at_zero.terminal = True  # type: ignore[attr-defined]
        opts = {"method": "DOP853", "rtol": 1e-13, "atol": 1e-300, "dense_output": True}
        first = solve_ivp(rhs, (0.0, t_max), [eps], events=at_half, **opts)
        t_half = float(first.t[-1])
        out = np.full_like(flat, 1.0 - eps)
        one = (flat > 0.0) & (flat <= t_half)
        if np.any(one):
            out[one] = 1.0 - first.sol(flat[one])[0]
        if first.status == 1 and t_half < t_max:
            second = solve_ivp(
                lambda _t, y: -rhs(_t, y), (t_half, t_max), [0.5], events=at_zero, **opts
            )
            t_zero = float(second.t[-1])
            two = (flat > t_half) & (flat <= t_zero)
            if np.any(two):
                out[two] = second.sol(flat[two])[0]
            out[flat > t_zero] = 0.0
        return np.clip(out, 0.0, 1.0).reshape(tt.shape)
