"""The pose estimate a robot loop feeds its law: commands sent, delay, slip gains, odometry.

The estimator keeps the commands already sent (each acts ``latency`` s after it was sent,
held until the next one acts), and from them

* predicts the pose forward through the commands still in flight (latency compensation);
* dead-reckons between measurements, with the commanded arcs or, when given, with measured
  odometry (wheel speeds, a yaw rate), and blends each measurement in (a complementary
  filter of gain ``filter_gain`` under declared noise; the measurement itself without);
* learns the robot's effective speed and turn gains ``kv``, ``kw`` (motion = gain x
  command) by recursive least squares with forgetting from the measured poses against the
  commands that produced them: slip of a skid-steer robot, a wrong wheel radius or track.

Everything is plain floats over the loop's state vector ``S`` (slots in :mod:`._slots`), its
command history ``H`` and its measurement ring ``R`` (flat sequences): it runs inside the
loop's tick, compiled with it (:mod:`._tick`).
"""

from __future__ import annotations

import math
from collections.abc import MutableSequence

from ..geometry import wrap
from ..plant import arc
from ._slots import (
    E_FG,
    E_HAS,
    E_LAGMAX,
    E_LAM,
    E_LEARN,
    E_T,
    E_THRV,
    E_THRW,
    E_WIN,
    ETH,
    EX,
    EY,
    H0,
    H_KEEP,
    H_ROW,
    HCAP,
    KV,
    KW,
    LAT,
    NAVG,
    NH,
    NOISY,
    O_HAS,
    O_T,
    O_V,
    O_W,
    R_ROW,
    RCAP,
    RN,
    RS,
    V11,
    VB1,
    W11,
    WB1,
)

Floats = MutableSequence[float]

#: bounds of the learned gains
KV_RANGE = (0.5, 1.5)
KW_RANGE = (0.15, 1.5)
#: the largest actuator lag the slip learning allows for by default, s (see :func:`_learn`)
LAG_MAX = 0.1
#: the speed gain is learned only on commands whose turning radius exceeds this, m (a skid
#: steer turning on the spot moves its reference point without driving, and the speed gain
#: fell to its bound 0.5 on the bench's Husky)
CURVE_RADIUS = 0.5


def setup(
    s: Floats,
    noise: tuple[float, float] | None,
    filter_gain: float,
    learn: bool,
    period: float,
    lag_max: float = 0.1,
) -> int:
    """Write the estimator's parameters into ``s``; return the learning window (samples).

    Parameters
    ----------
    s : sequence of float
        The loop's state vector (its ``LAT`` slot, the latency in s, is set already).
    noise : (float, float), optional
        Measurement standard deviations ``(sigma_xy [m], sigma_theta [rad])``.
    filter_gain : float
        Weight of a measurement under declared noise, in (0, 1].
    learn : bool
        Learn the effective gains ``kv``, ``kw``.
    period : float
        Nominal sample period, s (sets the learning window).
    lag_max : float
        Largest actuator lag the slip learning allows for, s (:func:`_learn`).
    """
    s[E_LAGMAX] = lag_max
    s[E_FG] = filter_gain if noise is not None else 1.0
    s[E_LEARN] = 1.0 if learn else 0.0
    sxy, sth = noise if noise is not None else (0.0, 0.0)
    # windows: one sample without noise; about 0.5 s with it, to average noise out.
    # Forgetting 0.95 per step (a memory of about 20 steps): a robot that lags its
    # commands (motor torque, inertia) moves less than commanded while a turn builds
    # up and more while it winds down; a shorter memory (0.8) read that lag as a gain
    # and swung kw over 0.15-1.5 on the physics bench's two-wheel robot
    win = 1 if noise is None else max(1, math.ceil(0.5 / period))
    s[E_WIN] = float(win)
    s[E_LAM] = 0.95
    s[E_THRW] = max(1e-3, 4.0 * sth)  # rad of commanded turn over the window
    s[E_THRV] = max(1e-3, 4.0 * sxy)  # m of commanded travel over the window
    s[RCAP] = float(2 * win + 1)  # two windows: the motion over the last one and the one before
    return win


def reset(s: Floats) -> None:
    """Forget everything (a new run): no command, no measurement, gains 1."""
    s[H0] = s[NH] = 0.0
    s[RS] = s[RN] = 0.0
    s[E_HAS] = 0.0
    s[E_T] = 0.0
    s[O_HAS] = 0.0
    s[KV] = s[KW] = 1.0
    # least-squares sums, started at the prior (gain 1, weight 1e-5, 1e-4 under noise); the
    # prior is forgotten like any other data as measurements come in
    prior = 1e-4 if s[NOISY] != 0.0 else 1e-5
    s[V11] = s[VB1] = s[W11] = s[WB1] = prior
    s[NAVG] = 0.0


# -- the commands -----------------------------------------------------------------------
def record(s: Floats, hist: Floats, ring: Floats, t: float, v_sent: float, w_sent: float) -> None:
    """The command ``(v_sent, w_sent)`` was sent at ``t`` (s).

    ``hist`` must have room for one more row (``NH < HCAP``): the loop grows it.
    """
    start = t + s[LAT]
    n = int(s[NH])
    h0 = int(s[H0])
    if h0 + n >= int(s[HCAP]):  # compact: the live rows to the front
        for k in range(n * H_ROW):
            hist[k] = hist[h0 * H_ROW + k]
        h0 = 0
        s[H0] = 0.0
    q = (h0 + n) * H_ROW
    hist[q] = start
    hist[q + 1] = v_sent * s[KV]
    hist[q + 2] = w_sent * s[KW]
    hist[q + 3] = v_sent
    hist[q + 4] = w_sent
    if n > 0:
        p = q - H_ROW
        dt = start - hist[p]
        hist[q + 5] = hist[p + 5] + hist[p + 3] * dt
        hist[q + 6] = hist[p + 6] + hist[p + 4] * dt
    else:
        hist[q + 5] = 0.0
        hist[q + 6] = 0.0
    s[NH] = float(n + 1)
    if n + 1 > H_KEEP:
        _trim(s, hist, ring[int(s[RS]) * R_ROW] if s[RN] > 0.0 else math.inf)


def _trim(s: Floats, hist: Floats, oldest: float) -> None:
    """Drop the commands no propagation or learning window can reach any more."""
    keep = s[E_T]
    if oldest < keep:
        keep = oldest
    n = int(s[NH])
    h0 = int(s[H0])
    j = 0
    while j < n - 2 and hist[(h0 + j + 1) * H_ROW] <= keep:
        j += 1
    if j:
        s[H0] = float(h0 + j)
        s[NH] = float(n - j)


def index(s: Floats, hist: Floats, t: float) -> int:
    """Row (from ``H0``) of the command acting at ``t`` (-1 before the first)."""
    h0 = int(s[H0])
    j = int(s[NH]) - 1
    while j >= 0 and hist[(h0 + j) * H_ROW] > t:
        j -= 1
    return j


def propagate(
    s: Floats, hist: Floats, x: float, y: float, th: float, ta: float, tb: float
) -> tuple[float, float, float]:
    """Dead-reckon pose ``(x, y, th)`` from ``ta`` to ``tb`` (s) through the effective commands."""
    h0 = int(s[H0])
    n = int(s[NH])
    j = index(s, hist, ta)
    if j < 0:
        j = 0
    while j < n:
        q = (h0 + j) * H_ROW
        s0 = hist[q]
        if s0 >= tb:
            break
        s1 = hist[q + H_ROW] if j + 1 < n else tb
        a = ta if ta > s0 else s0
        b = tb if tb < s1 else s1
        if b > a:
            x, y, th = arc(x, y, th, hist[q + 1], hist[q + 2], b - a)
        j += 1
    return x, y, th


# -- the measurements -----------------------------------------------------------------------
def update(
    s: Floats,
    hist: Floats,
    ring: Floats,
    t: float,
    mx: float,
    my: float,
    mth: float,
    learn_now: bool,
    average: bool,
    has_odo: bool,
    odo_v: float,
    odo_w: float,
) -> None:
    """Take the measurement ``(mx, my, mth)`` (goal frame) at ``t``; the estimate at ``t``
    is then in the slots ``EX, EY, ETH``.

    ``learn_now`` allows a gain update; ``average`` (after arrival, robot holding) turns
    the filter into a running mean of the measurements. With ``has_odo``, ``(odo_v [m/s],
    odo_w [rad/s])`` is measured odometry at ``t``.
    """
    iv = iw = cv = cw = 0.0
    if s[E_LEARN] != 0.0:  # the sent commands' integrals up to t, and those acting then
        j = index(s, hist, t)
        if j >= 0:
            q = (int(s[H0]) + j) * H_ROW
            dt = t - hist[q]
            iv, iw = hist[q + 5] + hist[q + 3] * dt, hist[q + 6] + hist[q + 4] * dt
            if dt <= 0.0 and j > 0:  # one that starts acting at t: the one before it
                q -= H_ROW
            cv, cw = hist[q + 3], hist[q + 4]
    win = int(s[E_WIN])
    if s[E_HAS] == 0.0:
        s[E_HAS] = 1.0
        s[EX], s[EY], s[ETH] = mx, my, mth
        s[E_T] = t
        _ring_append(s, ring, t, mx, my, mth, iv, iw, cv, cw)
        if has_odo:
            s[O_HAS], s[O_T], s[O_V], s[O_W] = 1.0, t, odo_v, odo_w
        return
    if learn_now and s[E_LEARN] != 0.0 and int(s[RN]) >= 2 * win:
        cap = int(s[RCAP])
        q = ((int(s[RS]) + int(s[RN]) - win) % cap) * R_ROW
        p = ((int(s[RS]) + int(s[RN]) - 2 * win) % cap) * R_ROW
        _learn(
            s,
            t - ring[q],
            mx,
            my,
            mth,
            ring[q + 1],
            ring[q + 2],
            ring[q + 3],
            ring[p + 1],
            ring[p + 2],
            ring[p + 3],
            iv - ring[q + 4],
            iw - ring[q + 5],
            cv - ring[q + 6],
            cw - ring[q + 7],
        )
    _ring_append(s, ring, t, mx, my, mth, iv, iw, cv, cw)
    k = s[E_FG]
    if average and s[NOISY] != 0.0:
        s[NAVG] += 1.0
        k = 1.0 / (1.0 / k + s[NAVG])
        if k < 0.02:
            k = 0.02
    if k >= 1.0:
        nx, ny, nth = mx, my, mth
    else:
        ex, ey, eth = s[EX], s[EY], s[ETH]
        if has_odo and s[O_HAS] != 0.0:
            dt = t - s[E_T]
            px, py, pth = arc(ex, ey, eth, 0.5 * (s[O_V] + odo_v), 0.5 * (s[O_W] + odo_w), dt)
        else:
            px, py, pth = propagate(s, hist, ex, ey, eth, s[E_T], t)
        nx = px + k * (mx - px)
        ny = py + k * (my - py)
        nth = pth + k * wrap(mth - pth)
    if has_odo:
        s[O_HAS], s[O_T], s[O_V], s[O_W] = 1.0, t, odo_v, odo_w
    s[EX], s[EY], s[ETH] = nx, ny, nth
    s[E_T] = t


def _ring_append(
    s: Floats,
    ring: Floats,
    t: float,
    x: float,
    y: float,
    th: float,
    iv: float,
    iw: float,
    cv: float,
    cw: float,
) -> None:
    """Append a measurement to the ring (the oldest one goes when it is full)."""
    cap = int(s[RCAP])
    n = int(s[RN])
    first = int(s[RS])
    if n < cap:
        q = ((first + n) % cap) * R_ROW
        s[RN] = float(n + 1)
    else:
        q = first * R_ROW
        s[RS] = float((first + 1) % cap)
    ring[q] = t
    ring[q + 1] = x
    ring[q + 2] = y
    ring[q + 3] = th
    ring[q + 4] = iv
    ring[q + 5] = iw
    ring[q + 6] = cv
    ring[q + 7] = cw


def _learn(
    s: Floats,
    span: float,
    mx: float,
    my: float,
    mth: float,
    xa: float,
    ya: float,
    tha: float,
    xp: float,
    yp: float,
    thp: float,
    ivb: float,
    iwb: float,
    dvb: float,
    dwb: float,
) -> None:
    """One least-squares step: the measured motion over the last window (``span`` s, from
    ``(xa, ya, tha)`` to ``m``) against the sent commands' integrals over it (``ivb`` m,
    ``iwb`` rad), with the part an actuator lag can explain taken out.

    A robot that follows a changing command ``T`` s late moves less than commanded while it
    speeds up and more while it slows down, by about ``T`` times the command's relative
    rate of change; read as slip, that lag made the loop (dividing by the gain) ask ever
    more of motors already at their torque limit. So each window's ratio of motion to
    command stands for a band ``ratio +- LAG_MAX rate k``, ``rate`` the relative rate of
    change of the command across the window (``dvb`` m/s, ``dwb`` rad/s) plus that of the
    measured motion from the window before (from ``(xp, yp, thp)``): the point of the band
    nearest to the current gain is what the window says (a robot with no slip learns
    nothing from its lag; a skid steer turning at 0.3 of the command learns it at once, to
    within the band, and exactly in a steady state).
    """
    dth = mth - tha
    if not -3.0 < dth < 3.0:  # wrap is the identity there
        dth = wrap(dth)
    dth0 = tha - thp
    if not -3.0 < dth0 < 3.0:
        dth0 = wrap(dth0)
    thr = s[E_THRW]
    aiv = ivb if ivb >= 0.0 else -ivb
    aiw = iwb if iwb >= 0.0 else -iwb
    if aiw > thr:
        _gain_step(s, W11, WB1, KW, iwb, dth / iwb, _rate(dwb, aiw, dth, dth0, span), KW_RANGE)
    if aiv > s[E_THRV] and -0.05 < dth < 0.05 and -0.05 < dth0 < 0.05 and aiw * CURVE_RADIUS < aiv:
        # travel along the arc: its chord projected on the start heading, / sinc(dth)
        # (not while turning fast: a point off the turning centre then moves without
        # driving, and would pass for speed)
        dist = _travel(mx - xa, my - ya, tha, dth)
        dist0 = _travel(xa - xp, ya - yp, thp, dth0)
        _gain_step(s, V11, VB1, KV, ivb, dist / ivb, _rate(dvb, aiv, dist, dist0, span), KV_RANGE)


def _rate(dc: float, ic: float, m: float, m0: float, span: float) -> float:
    """Relative rate of change (1/s) across a window of ``span`` s: of the command (its
    change ``dc`` over its integral ``ic`` > 0) plus of the measured motion (``m`` over the
    window, ``m0`` over the one before)."""
    rate = (dc if dc >= 0.0 else -dc) / ic
    am = m if m >= 0.0 else -m
    if am > 0.0:
        rate += (m - m0 if m >= m0 else m0 - m) / (am * span)
    return rate


def _gain_step(
    s: Floats,
    a: int,
    b: int,
    k: int,
    x: float,
    ratio: float,
    rate: float,
    bounds: tuple[float, float],
) -> None:
    """One forgetting least-squares step of the gain in slot ``k`` (sums in ``a``, ``b``)
    on a window of commanded integral ``x`` whose motion over command is ``ratio``: the
    point of the lag's band (the lag allowed for times ``rate``) nearest to the gain."""
    lam = s[E_LAM]
    g = _nearest(s[k], ratio, s[E_LAGMAX] * rate)
    s[a] = lam * s[a] + x * x
    s[b] = lam * s[b] + x * x * g
    g = s[b] / s[a]
    s[k] = bounds[0] if g < bounds[0] else bounds[1] if g > bounds[1] else g


def _nearest(k: float, ratio: float, rel: float) -> float:
    """The point of the band ``ratio +- rel max(|ratio|, |k|)`` nearest to ``k`` (the lag's
    share is relative to the true gain, which is ``k`` or ``ratio`` or between)."""
    a = ratio if ratio >= 0.0 else -ratio
    b = k if k >= 0.0 else -k
    half = rel * (a if a > b else b)
    if k < ratio - half:
        return ratio - half
    if k > ratio + half:
        return ratio + half
    return k


def _travel(dx: float, dy: float, th: float, dth: float) -> float:
    """Length (m) of the arc whose chord is ``(dx, dy)`` from heading ``th``, turning
    ``dth`` (``|dth| < 0.05`` rad): the chord on the start heading, / sinc(dth)."""
    proj = dx * math.cos(th) + dy * math.sin(th)
    if -1e-4 < dth < 1e-4:
        return proj * (1.0 + dth * dth / 6.0)
    return proj * dth / math.sin(dth)
