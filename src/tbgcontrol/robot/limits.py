"""A robot's limits, and the per-command clamp that holds them on every tick.

:class:`Limits` is what the robot can do. :func:`~tbgcontrol.robot.planning.plan` stretches
``tf`` so the designed run respects all of them; :func:`clamp` then holds every command
inside them whatever the feedback asks (noise, slip, a push, the last arcs):

* magnitudes (``v_max``, ``omega_max``, ``wheel_speed_max``, ``lateral_accel_max`` on
  ``|v omega|``, the friction limit ``mu g``): ``v`` and ``omega`` are scaled down together,
  which keeps the curvature and so the path;
* rates (``a_max``, ``alpha_max``, ``wheel_accel_max``): each is clipped to within
  ``limit * period`` of the previous command;
* then the magnitudes again, so that they hold in every case (a rate clip can leave a
  wheel above its limit); where that last scaling breaks a rate limit it is counted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

from numpy.typing import ArrayLike

from .._validate import positive_float
from ..errors import TBGInputError
from ..plant import DifferentialDrive
from .planning import plan

__all__ = ["Clamp", "LimitWarning", "Limits", "clamp", "clamp_apply", "clamp_scale"]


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
        Largest wheel angular speed, rad/s (needs a :class:`DifferentialDrive`).
    lateral_accel_max : float, optional
        Largest centripetal acceleration ``|v omega|``, m/s^2: below the friction limit
        ``mu g``, so the robot neither skids sideways nor tips.
    wheel_accel_max : float, optional
        Largest wheel angular acceleration, rad/s^2 (needs a :class:`DifferentialDrive`).
    """

    v_max: float | None = None
    omega_max: float | None = None
    a_max: float | None = None
    alpha_max: float | None = None
    wheel_speed_max: float | None = None
    lateral_accel_max: float | None = None
    wheel_accel_max: float | None = None

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if value is not None:
                object.__setattr__(self, name, positive_float(value, name))

    def scaled(self, factor: float) -> Limits:
        """The same limits times ``factor`` (> 0): e.g. 0.9 to plan with 10% headroom.

        Parameters
        ----------
        factor : float
            Scale of every limit (dimensionless, > 0); ``None`` (no limit) stays ``None``.

        Returns
        -------
        Limits
            Each limit times ``factor``, in its own unit (m/s, rad/s, m/s^2, rad/s^2).

        Raises
        ------
        TBGInputError
            For a ``factor`` that is not a finite number > 0.
        """
        f = positive_float(factor, "factor")
        return Limits(**{k: None if v is None else v * f for k, v in asdict(self).items()})

    @property
    def needs_wheels(self) -> bool:
        """Whether a limit is on the wheels (and so needs a wheel geometry)."""
        return self.wheel_speed_max is not None or self.wheel_accel_max is not None

    def shortest_tf(
        self, start: ArrayLike, goal: ArrayLike, beta: float, robot: DifferentialDrive | None = None
    ) -> float:
        """Shortest feasible ``tf`` (s) from ``start`` to ``goal`` (see :func:`plan`).

        Parameters
        ----------
        start, goal : array_like, shape (3,)
            One start and one goal pose (m, m, rad), world frame.
        beta : float
            TBG power parameter (dimensionless), in (0, 1).
        robot : DifferentialDrive, optional
            Wheel radius and track (m); required by ``wheel_speed_max`` (rad/s) and
            ``wheel_accel_max`` (rad/s^2).

        Returns
        -------
        float
            The ``tf`` of :func:`plan` under these limits, s; 0.0 without any limit (every
            ``tf`` is feasible).

        Raises
        ------
        TBGInputError
            For a wheel limit without ``robot``, and whatever :func:`plan` refuses (a bad
            pose or ``beta``, a start at the goal, an acceleration limit with
            ``beta < 1/2``, a ``tf`` beyond 1e9 s, ...).
        """
        kw: dict[str, Any] = {k: v for k, v in asdict(self).items() if v is not None}
        if robot is not None:
            kw.update(wheel_radius=robot.wheel_radius, track=robot.track)
        elif self.needs_wheels:
            raise TBGInputError("a wheel limit needs a DifferentialDrive")
        if not {k for k in kw if k not in ("wheel_radius", "track")}:
            return 0.0
        return plan(start, goal, beta, **kw).tf


#: layout of a clamp's parameters (:meth:`Clamp.params`): offsets from its first slot
(C_V, C_W, C_A, C_AL, C_WS, C_LAT, C_WA, C_R, C_HALF, C_TRACK, C_RATES) = range(11)
#: number of parameters of a clamp
C_SIZE = 11


class Clamp:
    """:func:`clamp` for one robot: the limits as floats (``inf`` for none).

    Its parameters (:attr:`params`, laid out as ``C_V .. C_RATES``) are what the plain-float
    functions :func:`clamp_apply` and :func:`clamp_scale` read; the robot loop's compiled
    tick holds a copy of them.
    """

    __slots__ = ("params",)

    def __init__(self, lim: Limits, radius: float, track: float) -> None:
        inf = math.inf

        def f(x: float | None) -> float:
            return inf if x is None else float(x)

        rates = lim.a_max is not None or lim.alpha_max is not None
        rates = rates or lim.wheel_accel_max is not None
        self.params = (
            f(lim.v_max),
            f(lim.omega_max),
            f(lim.a_max),
            f(lim.alpha_max),
            f(lim.wheel_speed_max),
            f(lim.lateral_accel_max),
            f(lim.wheel_accel_max),
            float(radius),
            0.5 * float(track),
            float(track),
            1.0 if rates else 0.0,
        )

    def __call__(
        self, v: float, w: float, h: float, vp: float, wp: float, kv: float, kw: float
    ) -> tuple[float, float, int]:
        """See :func:`clamp`: ``(v, omega)`` held inside the limits, and a flag.

        Parameters
        ----------
        v, w : float
            Requested command, m/s and rad/s.
        h : float
            Period, s (for the rate limits).
        vp, wp : float
            The previous command, m/s and rad/s.
        kv, kw : float
            Effective speed and turn gains (dimensionless).

        Returns
        -------
        (float, float, int)
            The command (m/s, rad/s) and 0 (untouched), 1 (clamped) or 2 (clamped, and a
            rate limit had to yield to a magnitude limit).
        """
        return clamp_apply(self.params, 0, v, w, h, vp, wp, kv, kw)

    def _scale(self, v: float, w: float, kv: float, kw: float) -> tuple[float, float]:
        return clamp_scale(self.params, 0, v, w, kv, kw)


def clamp_apply(
    c: Sequence[float],
    o: int,
    v: float,
    w: float,
    h: float,
    vp: float,
    wp: float,
    kv: float,
    kw: float,
) -> tuple[float, float, int]:
    """:func:`clamp` in plain floats: the clamp's parameters are ``c[o + C_V ..]``.

    Parameters
    ----------
    c : sequence of float
        Holds a :attr:`Clamp.params` at offset ``o``: limits in m/s, rad/s, m/s^2, rad/s^2,
        rad/s, m/s^2, rad/s^2 (``inf``: none), wheel radius, half track and track (m), and
        1.0 if a rate limit is set (else 0.0).
    o : int
        Offset of the clamp's first parameter in ``c``.
    v, w : float
        Requested command, m/s and rad/s.
    h : float
        Period, s (for the rate limits).
    vp, wp : float
        The previous command, m/s and rad/s.
    kv, kw : float
        Effective speed and turn gains (dimensionless).

    Returns
    -------
    (float, float, int)
        As :func:`clamp`.
    """
    v1, w1 = clamp_scale(c, o, v, w, kv, kw)
    v2, w2 = v1, w1
    if c[o + C_RATES] != 0.0:
        wa = c[o + C_WA]
        if wa < math.inf:
            dmax = wa * h
            r, half = c[o + C_R], c[o + C_HALF]
            rr, ll = (v2 + half * w2) / r, (v2 - half * w2) / r
            rp, lp = (vp + half * wp) / r, (vp - half * wp) / r
            rc = rp - dmax if rr < rp - dmax else rp + dmax if rr > rp + dmax else rr
            lc = lp - dmax if ll < lp - dmax else lp + dmax if ll > lp + dmax else ll
            if rc != rr or lc != ll:  # only a real clip moves the command
                v2, w2 = 0.5 * r * (rc + lc), r * (rc - lc) / c[o + C_TRACK]
        d = c[o + C_A] * h
        v2 = vp - d if v2 < vp - d else vp + d if v2 > vp + d else v2
        d = c[o + C_AL] * h
        w2 = wp - d if w2 < wp - d else wp + d if w2 > wp + d else w2
        v3, w3 = clamp_scale(c, o, v2, w2, kv, kw)
    else:
        v3, w3 = v2, w2
    if v3 == v and w3 == w:
        return v, w, 0
    return v3, w3, 2 if (v3 != v2 or w3 != w2) else 1


def clamp_scale(
    c: Sequence[float], o: int, v: float, w: float, kv: float, kw: float
) -> tuple[float, float]:
    """``(v, omega)`` scaled into the magnitude limits ``c[o + C_V ..]`` (curvature kept).

    Parameters
    ----------
    c : sequence of float
        Holds a :attr:`Clamp.params` at offset ``o`` (see :func:`clamp_apply`).
    o : int
        Offset of the clamp's first parameter in ``c``.
    v, w : float
        Requested command, m/s and rad/s.
    kv, kw : float
        Effective speed and turn gains (dimensionless): the lateral acceleration limit holds
        on ``|kv v kw omega|`` (m/s^2).

    Returns
    -------
    (float, float)
        ``(v, omega)`` (m/s, rad/s) times one factor in (0, 1]: unchanged if within every
        magnitude limit.
    """
    av = v if v >= 0.0 else -v
    aw = w if w >= 0.0 else -w
    scale = 1.0
    if av > c[o + C_V]:
        scale = c[o + C_V] / av
    if aw * scale > c[o + C_W]:
        scale = c[o + C_W] / aw
    peak = (av + c[o + C_HALF] * aw) / c[o + C_R]
    if peak * scale > c[o + C_WS]:
        scale = c[o + C_WS] / peak
    lat = av * aw * kv * kw
    if lat * scale * scale > c[o + C_LAT]:
        scale = math.sqrt(c[o + C_LAT] / lat)
    if scale == 1.0:
        return v, w
    return v * scale, w * scale


def clamp(
    lim: Limits,
    radius: float,
    track: float,
    v: float,
    w: float,
    h: float,
    vp: float,
    wp: float,
    kv: float,
    kw: float,
) -> tuple[float, float, int]:
    """``(v, omega)`` held inside ``lim``: returns the clamped pair and a flag.

    Parameters
    ----------
    lim : Limits
        The limits to hold.
    radius, track : float
        Wheel radius and track, m (any positive value without wheel limits).
    v, w : float
        Requested command, m/s and rad/s.
    h : float
        Period, s (for the rate limits).
    vp, wp : float
        The previous command, m/s and rad/s.
    kv, kw : float
        Effective gains (dimensionless): the robot moves at ``(kv v, kw omega)`` (the
        lateral acceleration is that of the real motion).

    Returns
    -------
    (float, float, int)
        The command (m/s, rad/s), and 0 (untouched), 1 (clamped) or 2 (clamped, and a
        rate limit had to yield to a magnitude limit).
    """
    return Clamp(lim, radius, track)(v, w, h, vp, wp, kv, kw)
