"""One tick of the robot loop in plain floats over its state vector: compiled as one call.

:class:`~tbgcontrol.robot.loop.TBGRobotController` keeps its state in one flat float vector
``s`` (slots in :mod:`._slots`), its command history ``hist`` and its measurement ring
``ring``; :func:`tick` does everything a ``sample_command`` does after the argument checks:
the goal frame, the estimate (:mod:`.estimator`), the latency prediction, the phase (law,
reference tracking, final alignment), the safety bounds and the clamp
(:func:`~tbgcontrol.robot.limits.clamp_apply`), and records the command.

These functions are the only source: :func:`compiled_tick` compiles this same code with
numba (extra ``fast``; :func:`tbgcontrol._jit.compile_family`) together with what it calls
(the clock's table, the sampled-data law, the plant's arc, the estimator, the clamp), so a
tick is one compiled call; without numba the same functions run as Python over lists.
"""

from __future__ import annotations

import math
from collections.abc import Callable, MutableSequence, Sequence
from typing import Any

from .._jit import compile_family
from ..clock import table_gain, table_pair, table_w
from ..geometry import wrap
from ..law import law19_scalar
from ..plant import arc
from ._slots import (
    A0,
    ALIGNT,
    B1F,
    C1O,
    C1T,
    C1X,
    C2O,
    C2T,
    C2X,
    CA,
    CAB,
    CAPV,
    CAPW,
    CBETA,
    CGAM,
    CH,
    CINV,
    CL,
    DEVA,
    DEVP,
    DEVQ,
    ETH,
    EX,
    EY,
    FBT,
    GC,
    GOVE,
    GOVX,
    GS,
    GTH,
    GX,
    GY,
    HASCL,
    HASREF,
    HOLD,
    KH,
    KV,
    KW,
    LAT,
    LEARNREF,
    N_ALIGN,
    N_BOUNDED,
    N_CALLS,
    N_FALLBACK,
    N_GOV,
    N_SAT,
    N_SCANNED,
    N_TERM,
    N_YIELD,
    NAVG,
    NOISY,
    R0,
    RTAU,
    RTERM,
    RTH,
    RVC,
    RWC,
    RX,
    RY,
    SATT,
    STH,
    SXY,
    T0,
    TF,
    TIE,
    TRACK,
    VP,
    WANT,
    WP,
    K,
)
from .estimator import (
    _gain_step,
    _learn,
    _nearest,
    _rate,
    _ring_append,
    _travel,
    _trim,
    index,
    propagate,
    record,
    update,
)
from .limits import clamp_apply, clamp_scale
from .sampled_law import (
    FAILED,
    PI,
    SCANNED,
    _half,
    _newton,
    _residual,
    _scan,
    final_arc,
    law_step,
    solve_arc,
)

Floats = MutableSequence[float]

#: the terminal and alignment feedback's time constant is at least this many periods
FEEDBACK_PERIODS = 2.5
#: while the limits are far (the clamp held fewer than FREE_SATT of the recent commands) and
#: no noise is declared, the reference tracking's time constant is at least this many
#: periods ...
FEEDBACK_PERIODS_FREE = 1.5
#: ... and at least this fraction of ``feedback_time``: a robot that lags its commands
#: (inertia, tyre slip under a fast spin) is then held closer to the reference, so the
#: lateral offset a fast final spin leaves once the robot has almost stopped (which the
#: feedback can no longer close) stays small
FEEDBACK_TIME_FREE = 0.75
#: the fraction of recent commands the clamp held (the governor's average) below which
#: the faster tracking gain applies
FREE_SATT = 0.25
#: the governor stretches the rest of a run at up to this relative rate (1/s)
GOVERNOR_RATE = 1.0
#: ... and only while the clamp held more than half of the commands of about the last
#: this many seconds (an exponential average of the ticks it held a command: a robot that
#: meets a limit now and then is left to the feedback, on time), and only while the
#: deviation from the reference grows (above the one of the tick before and above its
#: exponential average over this window): a robot that leans on its limits while it
#: catches up (its deviation shrinking: after a push, a spin) is left on time. (Waiting
#: for a longer hold before governing was measured to come too late for robots that
#: cannot follow: docs/robot-loop.md, the governor.)
GOVERNOR_WINDOW = 0.25
#: the governor stretches a run to at most this many times its planned length
GOVERNOR_MAX = 3.0
#: a governed run gives its time back (its rest sped up at up to this relative rate, 1/s,
#: until it is as long as planned) while the robot is back within ``GIVEBACK_DEV`` of the
#: governor's deviation behind or aside the reference, that deviation not growing, the
#: clamp holding fewer than FREE_SATT of the recent commands, and the run is not yet in its
#: last ``1 - GIVEBACK_BEFORE`` (the turn onto the goal is left as it is)
GIVEBACK_RATE = 0.5
GIVEBACK_DEV = 0.5
GIVEBACK_BEFORE = 0.6


def retime(s: Floats, tau: float, f: float) -> tuple[float, float]:
    """The rest of the run ``f`` times as long, its path kept (``tau / tf`` fixed, so ``xi``
    continuous): returns the new ``(tau, tf)`` (s) at the time of the run ``tau`` (s)."""
    tau_new = tau * f
    s[T0] += tau - tau_new
    s[RTAU] *= f
    tf = s[TF] * f
    s[TF] = tf
    s[CGAM] /= f
    s[TIE] *= f
    s[C1T] = s[C2T] = -1.0  # the xi cache is of the old clock
    return tau_new, tf


def fb_gain(s: Floats, h: float) -> float:
    """Gain (1/s) of the terminal and alignment feedback for period ``h`` (s)."""
    fb = FEEDBACK_PERIODS * h
    return 1.0 / (s[FBT] if s[FBT] > fb else fb)


def fb_gain_free(s: Floats, h: float) -> float:
    """Gain (1/s) of the reference tracking for period ``h`` (s) while the limits are far."""
    fb = FEEDBACK_PERIODS_FREE * h
    fbt = FEEDBACK_TIME_FREE * s[FBT]
    return 1.0 / (fbt if fbt > fb else fb)


def xi_pair(s: Floats, coef: Sequence[float], tau: float) -> tuple[float, float]:
    """``(xi, 1 - xi)`` at ``tau`` s into the run, cached for the one time asked twice."""
    tie = s[TIE]
    d = s[C1T] - tau
    if -tie < d < tie:
        return s[C1X], s[C1O]
    d = s[C2T] - tau
    if -tie < d < tie:
        return s[C2X], s[C2O]
    xi, om = table_pair(tau, s[TF], s[CAB], s[CINV], s[CH], coef)
    s[C2T], s[C2X], s[C2O] = s[C1T], s[C1X], s[C1O]
    s[C1T], s[C1X], s[C1O] = tau, xi, om
    return xi, om


def law_sample(
    s: Floats, coef: Sequence[float], tau: float, x: float, y: float, th: float, h: float
) -> tuple[float, float]:
    """The exact sampled-data law from goal-frame pose ``(x, y, th)`` at ``tau`` s."""
    tf = s[TF]
    if tau < 0.0:
        tau = 0.0
    t_next = tau + h
    if t_next >= tf * (1.0 - 1e-12):
        # the last arc: through the goal in the time it is held (a loop whose period does
        # not divide tf holds it past tf: it arrives at the first tick after tf, exactly,
        # instead of overshooting by the rest of the period, 3 cm and 50 deg at 2.5 ticks)
        left = tf - tau
        return final_arc(x, y, th, left if left > h else h)
    xi_now, om_now = xi_pair(s, coef, tau)
    xi_next, om_next = xi_pair(s, coef, t_next)
    v, w, status = law_step(
        x,
        y,
        th,
        s[A0] * xi_now,
        xi_next / xi_now,
        (om_now - om_next) / xi_now,
        t_next + h >= tf * (1.0 - 1e-12),
        h,
        s[WANT],
    )
    if status == SCANNED:
        s[N_SCANNED] += 1.0
    elif status == FAILED:  # no arc exists: law (19) itself (the limits then bound it)
        s[N_FALLBACK] += 1.0
        return law19_safe(s, coef, tau, x, y, th)
    return v, w


def law19_safe(
    s: Floats, coef: Sequence[float], tau: float, x: float, y: float, th: float
) -> tuple[float, float]:
    """Law (19) itself at ``tau`` s (0 outside the run)."""
    if tau <= 0.0 or tau >= s[TF]:
        return 0.0, 0.0
    g = table_gain(tau, s[TF], s[CA], s[CGAM], s[CBETA], s[CAB], s[CINV], s[CH], coef)
    return law19_scalar(g, x, y, th, s[B1F])


def terminal(
    s: Floats,
    coef: Sequence[float],
    ex: float,
    ey: float,
    eth: float,
    tau: float,
    h: float,
    held: bool,
) -> tuple[float, float]:
    """The reference along the sampled-data law's own arcs, plus bounded feedback.

    ``held``: the clamp held most of the commands of the last ``GOVERNOR_WINDOW`` s (the
    robot may be unable to follow the design: if its deviation from the reference also
    grows, the governor slows it down).
    """
    rx, ry, rth = s[RX], s[RY], s[RTH]
    # the reference moves on by the time that really passed (a late tick holds the last
    # command longer, on the robot as on the reference), never beyond tf
    tf = s[TF]
    end = tau if tau < tf else tf
    dt = end - s[RTAU]
    if dt > 0.0:
        rx, ry, rth = arc(rx, ry, rth, s[RVC], s[RWC], dt)
        s[RX], s[RY], s[RTH] = rx, ry, rth
        s[RTAU] = end
    e0 = s[GOVE]
    dev = s[DEVP]
    if (
        held
        and dt > 0.0
        and e0 > 0.0
        and dev > e0
        and dev > s[DEVQ]
        and dev > s[DEVA]
        and tau + 2.0 * h < tf
        and tf < s[GOVX]
    ):
        # the governor: a robot that cannot follow (motors weaker than declared, its
        # commands held at a limit) is farther than e0 behind or aside the
        # reference and falling farther (a robot that recovers, its deviation shrinking,
        # is left on time): the rest of the run is slowed down (its path kept: xi is
        # continuous, tau / tf fixed), which leaves the feedback more of each limit, and
        # the robot arrives later
        over = dev / e0 - 1.0
        f = 1.0 + GOVERNOR_RATE * dt * (over if over < 1.0 else 1.0)
        if tf * f > s[GOVX]:
            f = s[GOVX] / tf
        tau, tf = retime(s, tau, f)
        s[N_GOV] += 1.0
    elif (
        e0 > 0.0
        and dt > 0.0
        and s[SATT] < FREE_SATT
        and dev < GIVEBACK_DEV * e0
        and dev <= s[DEVA]
        and tau < GIVEBACK_BEFORE * tf
        and tf * GOVERNOR_MAX > s[GOVX] * (1.0 + 1e-12)
    ):
        # a governed robot that caught up, its limits free again: the time the governor
        # took is given back (the arrival moves back towards the planned one)
        f = 1.0 - GIVEBACK_RATE * dt
        planned = s[GOVX] / GOVERNOR_MAX
        if tf * f < planned:
            f = planned / tf
        tau, tf = retime(s, tau, f)
    vr, wr = law_sample(s, coef, tau, rx, ry, rth, h)
    dx, dy = ex - rx, ey - ry
    c, sn = math.cos(rth), math.sin(rth)
    ax = c * dx + sn * dy  # ahead of the reference
    ay = -sn * dx + c * dy  # left of it
    ath = eth - rth
    if not -PI <= ath < PI:
        ath = wrap(ath)
    bx = ax if vr < 0.0 else -ax  # behind the reference, in its direction of motion
    if bx < 0.0:
        bx = 0.0
    dev = math.sqrt(bx * bx + ay * ay)  # behind or aside the reference, m
    s[DEVQ] = s[DEVP]
    s[DEVP] = dev
    g = h / GOVERNOR_WINDOW
    s[DEVA] += (dev - s[DEVA]) * (g if g < 1.0 else 1.0)
    if h != s[KH]:
        s[KH] = h
        s[K] = fb_gain(s, h)
    # tighter while the limits are far (and no noise is declared)
    k = fb_gain_free(s, h) if s[SATT] < FREE_SATT and s[NOISY] == 0.0 else s[K]
    vv = vr * vr
    # the speed the reference frame asks for, projected on the robot's own heading: past
    # 90 deg of heading error it drives the robot the other way along its heading, which
    # is the reference's way (unprojected, a heavy robot on the physics bench that had
    # swung round ran 9.8 m away backwards at its wheel limit); the projection of the
    # lateral offset as well (- k ay sin) cost the half turn from behind the goal 1-2 mm
    v = (vr - k * ax) * math.cos(ath)
    w = wr - k * ath - 0.25 * k * k * ay * vr / (vv if vv > 0.0025 else 0.0025)
    s[RVC], s[RWC] = vr, wr
    return v, w


def align(s: Floats, x: float, y: float, th: float, h: float, late: float) -> tuple[float, float]:
    """After ``tf``: turn to the goal heading and close the error along the heading.

    A proportional step of gain :func:`fb_gain` on each error outside its dead band (0.1
    mm and 0.2 mrad; twice the averaged noise under declared noise). Once both are inside,
    or ``align_time`` s after ``tf``, the robot holds (latched: a later push is for
    ``retrigger``).
    """
    ex = math.cos(th) * x + math.sin(th) * y  # the goal lies -ex ahead
    eth = wrap(th)
    db_x, db_t = 1e-4, 2e-4
    if s[NOISY] != 0.0:
        n = math.sqrt(s[NAVG] + 1.0)
        db_x = max(db_x, 2.0 * s[SXY] / n)
        db_t = max(db_t, 2.0 * s[STH] / n)
    move_x = abs(ex) > db_x
    move_t = abs(eth) > db_t
    if not (move_x or move_t) or late >= s[ALIGNT]:
        s[HOLD] = 1.0
        return 0.0, 0.0
    k = fb_gain(s, h)
    return (-k * ex if move_x else 0.0), (-k * eth if move_t else 0.0)


def tick(
    s: Floats,
    hist: Floats,
    ring: Floats,
    coef: Sequence[float],
    t: float,
    px: float,
    py: float,
    pth: float,
    h: float,
    restarted: bool,
    has_odo: bool,
    odo_v: float,
    odo_w: float,
) -> tuple[float, float, int]:
    """One ``sample_command``: world pose ``(px, py, pth)`` measured at ``t`` (s), period ``h``.

    Returns ``(v [m/s], omega [rad/s], 0)``, or ``(nan, nan, 1)`` for a non-finite pose (the
    state untouched). ``restarted``: a new run began at ``t`` (re-triggered).
    """
    if (px - px) + (py - py) + (pth - pth) != 0.0:  # one test for NaN or inf in any
        return math.nan, math.nan, 1
    s[N_CALLS] += 1.0
    dx, dy = px - s[GX], py - s[GY]
    mx = s[GC] * dx + s[GS] * dy
    my = -s[GS] * dx + s[GC] * dy
    mth = pth - s[GTH]
    lat = s[LAT]
    tau = t - s[T0] + lat  # when this command starts acting
    tf = s[TF]
    after = tau >= tf - 1e-9 * tf and not restarted
    ref = s[HASREF] != 0.0
    learn_now = not ref or (s[LEARNREF] != 0.0 and not after)
    update(s, hist, ring, t, mx, my, mth, learn_now, after, has_odo, odo_v, odo_w)
    ex, ey, eth = s[EX], s[EY], s[ETH]
    if lat > 0.0:
        ex, ey, eth = propagate(s, hist, ex, ey, eth, t, t + lat)
    if after:
        if s[HOLD] != 0.0:
            v, w = 0.0, 0.0
        else:
            s[N_ALIGN] += 1.0
            v, w = align(s, ex, ey, eth, h, tau - tf)
    else:
        if not ref:
            begin = s[TRACK] != 0.0 or s[NOISY] != 0.0 or tau + 2.0 * h >= tf * (1.0 - 1e-12)
            if not begin:
                xi_now, _ = xi_pair(s, coef, tau)
                begin = s[R0] * xi_now < s[RTERM]
            if begin:  # the reference starts here (from the start when tracking)
                s[HASREF] = 1.0
                s[RX], s[RY], s[RTH] = ex, ey, eth
                if s[R0] == 0.0:
                    # a turn on the spot: its reference turns on the goal (from a position
                    # off it by noise the law would design a loop of that size, its turns
                    # set by the noise's direction)
                    s[RX] = s[RY] = 0.0
                s[RTAU] = tau
                s[RVC], s[RWC] = 0.0, 0.0
                s[N_TERM] = s[N_CALLS]
                ref = True
        if ref:
            v, w = terminal(s, coef, ex, ey, eth, tau, h, s[SATT] > 0.5)
        else:
            v, w = law_sample(s, coef, tau, ex, ey, eth, h)
    # safety: finite, within the design's scale, in the robot's units, inside the limits
    if not (-math.inf < v < math.inf and -math.inf < w < math.inf):
        s[N_FALLBACK] += 1.0
        v, w = 0.0, 0.0
    av, aw = abs(v), abs(w)
    if av > s[CAPV] or aw > s[CAPW]:
        s[N_BOUNDED] += 1.0
        sc = min(s[CAPV] / av if av > 0.0 else 1.0, s[CAPW] / aw if aw > 0.0 else 1.0)
        v *= sc
        w *= sc
    kv, kw = s[KV], s[KW]
    v /= kv
    w /= kw
    if s[HASCL] != 0.0:
        v, w, flag = clamp_apply(s, CL, v, w, h, s[VP], s[WP], kv, kw)
        # the fraction of recent commands the clamp held (the governor's gate)
        g = h / GOVERNOR_WINDOW
        s[SATT] += ((1.0 if flag != 0 else 0.0) - s[SATT]) * (g if g < 1.0 else 1.0)
        if flag != 0:
            s[N_SAT] += 1.0
            if flag == 2:
                s[N_YIELD] += 1.0
    s[VP], s[WP] = v, w
    record(s, hist, ring, t, v, w)
    return v, w, 0


#: the tick and everything it calls, compiled together (one source: these functions)
FAMILY: list[Callable[..., Any]] = [
    wrap,
    arc,
    table_w,
    table_pair,
    table_gain,
    law19_scalar,
    _half,
    _residual,
    _newton,
    _scan,
    solve_arc,
    law_step,
    final_arc,
    clamp_scale,
    clamp_apply,
    index,
    propagate,
    _ring_append,
    _travel,
    _nearest,
    _rate,
    _gain_step,
    _learn,
    update,
    _trim,
    record,
    retime,
    fb_gain,
    fb_gain_free,
    xi_pair,
    law_sample,
    law19_safe,
    terminal,
    align,
    tick,
]


def compiled_tick() -> tuple[Callable[..., tuple[float, float, int]], bool]:
    """``(tick, compiled)``: :func:`tick` compiled with numba if it is installed.

    Without numba (or with ``TBGCONTROL_NO_JIT`` set) the Python function itself, for state
    held in lists. The compile (or numba's cache load) happens at the first call in a
    process, with one call on the argument types the loop passes, so no control tick ever
    waits for it.
    """
    fam = compile_family(FAMILY)
    fn = fam["tick"]
    if fn is tick:
        return tick, False
    if not getattr(fn, "signatures", None):
        import numpy as np

        from . import _slots as sl

        s = np.zeros(sl.SIZE)
        s[sl.TF] = s[sl.CAPV] = s[sl.CAPW] = s[sl.KV] = s[sl.KW] = 1.0
        s[sl.HCAP] = s[sl.RCAP] = s[sl.E_WIN] = 2.0
        s[sl.CH] = s[sl.CAB] = s[sl.CINV] = 1.0
        z = np.zeros
        fn(s, z(14), z(40), z(288), 0.0, 0.0, 0.0, 0.0, 0.02, False, False, 0.0, 0.0)
    return fn, True
