"""The sampled-data TBG law in plain floats: one held arc per sample, solved exactly.

For a zero-order hold of period ``h`` the command is the constant ``(v, omega)`` whose arc,
driven for ``h`` from the pose at ``t_k``, ends where the continuous design puts the next
sample: ``r(t_k+1) = r(t_k) rho`` and ``alpha(t_k+1) = alpha(t_k) rho`` with
``rho = xi(t_k+1) / xi(t_k)``. The sample before last aims at ``alpha = 0`` (the circle
through the goal tangent to its heading) and the last one drives that circle's arc into the
goal, so the run arrives with the goal heading.

How the arc is found. An arc that starts with heading ``th`` and whose chord points along
``chi`` ends with heading ``2 chi - th`` (forward or backward alike). With the end point on
the circle ``|p| = r rho`` at polar angle ``phi + d``, the two conditions reduce to one
equation in ``d``,

    f(d) = wrap(2 (chi(d) - phi - d) - th - alpha_target) = 0,

solved by Newton with its analytic derivative from a first guess that is one Euler step of
the reduced ODE ``d phi / d s = tan(th - phi)`` in ``s = ln xi``. The chord is formed from
differences (``r (rho - 1)`` and ``2 r sin(d/2)``), never from two nearly equal points, so
the first arcs of a run (``rho - 1`` of 1e-12) are as exact as the last. If Newton does not
converge, or converges to an arc that drives against the direction latched at the start, a
bracketing scan of the whole circle picks the root in the latched direction with the least
turn. For ``rho < 1`` the start lies outside the target circle and ``f`` winds twice, so a
root always exists.

With numba installed (extra ``fast``), the robot loop's tick (:mod:`._tick`) compiles
:func:`law_step` and :func:`final_arc` from this same source with everything else a tick
does (:func:`tbgcontrol._jit.compile_family`); the tests check the compiled and the
interpreted functions against each other.
"""

from __future__ import annotations

import math

from ..geometry import wrap
from ..plant import arc

__all__ = [
    "FAILED",
    "OK",
    "SCANNED",
    "arc",
    "final_arc",
    "law_step",
    "solve_arc",
    "wrap",
]

PI = math.pi
TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi

#: status of :func:`solve_arc`
OK, SCANNED, FAILED = 0, 1, 2


def final_arc(x: float, y: float, th: float, h: float) -> tuple[float, float]:
    """``(v, omega)`` of the arc from ``(x, y, th)`` through the origin in ``h`` s.

    Forward if the goal is ahead, backward if it is behind; it ends with heading 0 exactly
    when the pose is on the circle family (``alpha = 0``).
    """
    r = math.hypot(x, y)
    if r == 0.0:
        return 0.0, -wrap(th) / h
    chi = math.atan2(-y, -x)
    delta = wrap(chi - th)
    sign = 1.0
    if delta > HALF_PI or delta < -HALF_PI:
        delta = wrap(chi - th - PI)
        sign = -1.0
    length = r * (delta / math.sin(delta) if abs(delta) > 1e-8 else 1.0 + delta * delta / 6.0)
    return sign * length / h, 2.0 * delta / h


def _half(chi: float, th: float) -> tuple[float, float]:
    """Half the turn of the arc whose chord points along ``chi``, and its direction (+-1)."""
    half = wrap(chi - th)
    if half > HALF_PI or half < -HALF_PI:
        return wrap(chi - th - PI), -1.0
    return half, 1.0


def _residual(
    d: float, cp: float, sp: float, r: float, dr: float, rt: float, target: float, phi: float
) -> tuple[float, float, float, float]:
    """``f(d)``, ``f'(d)``, the chord direction ``chi`` and the squared chord length.

    ``cp, sp`` are ``cos phi, sin phi``; the end ``p1 = phi + d`` and the mid-angle
    ``phi + d/2`` come from them by the addition formulas (two trig calls, not four).
    """
    sh = math.sin(0.5 * d)
    ch = math.cos(0.5 * d)
    cm = cp * ch - sp * sh
    sm = sp * ch + cp * sh
    c1 = cm * ch - sm * sh
    s1 = sm * ch + cm * sh
    sh *= 2.0 * r
    ex = dr * c1 - sm * sh
    ey = dr * s1 + cm * sh
    chi = math.atan2(ey, ex)
    d2 = ex * ex + ey * ey
    f = (2.0 * (chi - phi - d) - target + PI) % TWO_PI - PI
    fp = 2.0 * rt * (ex * c1 + ey * s1) / d2 - 2.0 if d2 > 0.0 else 0.0
    return f, fp, chi, d2


def _newton(
    d: float, phi: float, r: float, dr: float, rt: float, target: float
) -> tuple[bool, float, float, float]:
    """Newton on ``f``; a step below 1e-6 of ``|d|`` is taken without a new evaluation
    (its relative error is of the order of its square), ``chi`` moved to first order."""
    cp, sp = math.cos(phi), math.sin(phi)
    chi = d2 = 0.0
    for _ in range(8):
        f, fp, chi, d2 = _residual(d, cp, sp, r, dr, rt, target, phi)
        if d2 == 0.0:
            return False, d, chi, d2
        if -1e-12 < f < 1e-12:
            return True, d, chi, d2
        if fp == 0.0:
            return False, d, chi, d2
        step = f / fp
        tol = 1e-6 * (d if d >= 0.0 else -d)
        if -tol < step < tol:
            # chi' = (f' + 2) / 2; the chord length moves by rt sin(p1 - chi) per unit d
            chi -= 0.5 * (fp + 2.0) * step
            dd = rt * math.sin(phi + d - chi) * step
            dist = math.sqrt(d2) + dd
            return True, d - step, chi, dist * dist
        if step > 0.5:
            step = 0.5
        elif step < -0.5:
            step = -0.5
        d -= step
    return False, d, chi, d2


def _scan(
    phi: float, r: float, dr: float, rt: float, target: float, th: float, want: float
) -> tuple[bool, float, float, float]:
    """Bracket every root on the target circle, refine by bisection, keep the best one."""
    cp, sp = math.cos(phi), math.sin(phi)
    n = 48
    ds = [-PI + TWO_PI * (k + 0.5) / n for k in range(n + 1)]
    fs = [_residual(x, cp, sp, r, dr, rt, target, phi)[0] for x in ds]
    found = False
    best_key = best_d = best_chi = best_d2 = 0.0
    for k in range(n):
        fa, fb = fs[k], fs[k + 1]
        if (fa > 0.0) == (fb > 0.0) or abs(fa - fb) > PI:
            continue  # no sign change, or only the wrap's jump
        lo, hi = ds[k], ds[k + 1]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            fm = _residual(mid, cp, sp, r, dr, rt, target, phi)[0]
            if (fm > 0.0) == (fa > 0.0):
                lo, fa = mid, fm
            else:
                hi = mid
        d = 0.5 * (lo + hi)
        f, _, chi, d2 = _residual(d, cp, sp, r, dr, rt, target, phi)
        if not abs(f) < 1e-9 or d2 == 0.0:
            continue
        half, sign = _half(chi, th)
        key = (0.0 if sign == want else 10.0) + abs(half)
        if not found or key < best_key:
            found = True
            best_key, best_d, best_chi, best_d2 = key, d, chi, d2
    return found, best_d, best_chi, best_d2


def solve_arc(
    x: float,
    y: float,
    th: float,
    rho1: float,
    a_t: float,
    h: float,
    ds: float,
    want: float,
) -> tuple[float, float, int]:
    """The held ``(v, omega)`` that ends, after ``h`` s, at ``r (1 + rho1)`` with ``alpha = a_t``.

    Parameters
    ----------
    x, y, th : float
        Pose in the goal frame (m, m, rad), not at the goal.
    rho1 : float
        ``rho - 1`` (> -1, <= 0), given directly so that it is exact when tiny.
    a_t : float
        Target ``alpha`` at the end (rad).
    h : float
        Hold time, s.
    ds : float
        ``ln rho`` (for the first guess).
    want : float
        Direction of motion latched at the start, +1 forward, -1 backward.

    Returns
    -------
    (float, float, int)
        ``v`` (m/s), ``omega`` (rad/s) and :data:`OK`, :data:`SCANNED` (the Newton step
        failed and the scan found the arc) or :data:`FAILED` (``v``, ``omega`` are NaN).
    """
    r = math.hypot(x, y)
    phi = math.atan2(y, x)
    b1 = math.cos(th - phi)
    bb = -want * b1  # |b1| on the latched branch (b1 < 0 drives forward)
    fl = math.sqrt(-2.0 * ds) if ds < 0.0 else 0.0
    if bb < fl:
        bb = fl  # from b1 = 0, b1 grows like sqrt(2 |s|)
    if bb < 1e-9:
        bb = 1e-9
    d = -want * math.sin(th - phi) / bb * ds  # Euler step: d phi / ds = tan(th - phi)
    if d > 1.0:
        d = 1.0
    elif d < -1.0:
        d = -1.0
    dr = r * rho1
    rt = r + dr
    target = th + a_t
    status = OK
    ok, d, chi, d2 = _newton(d, phi, r, dr, rt, target)
    if ok:
        half, sign = _half(chi, th)
        ok = sign == want
    if not ok:
        status = SCANNED
        ok, d, chi, d2 = _scan(phi, r, dr, rt, target, th, want)
        if not ok:
            return math.nan, math.nan, FAILED
        half, sign = _half(chi, th)
    sinc = 1.0 - half * half / 6.0 if -1e-4 < half < 1e-4 else math.sin(half) / half
    return sign * math.sqrt(d2) / (h * sinc), 2.0 * half / h, status


def law_step(
    x: float,
    y: float,
    th: float,
    ad: float,
    rho: float,
    rho1: float,
    last_but_one: bool,
    h: float,
    want: float,
) -> tuple[float, float, int]:
    """One sample of the sampled-data law from goal-frame pose ``(x, y, th)`` (m, m, rad).

    Parameters
    ----------
    x, y, th : float
        Pose in the goal frame.
    ad : float
        Designed ``alpha`` now, ``alpha0 xi(t_k)`` (rad): the measured ``alpha`` is taken on
        the branch nearest to it (so a start on ``alpha0 = +-pi`` never flips branch).
    rho, rho1 : float
        ``xi(t_k+1) / xi(t_k)`` and ``rho - 1`` (given apart: exact when tiny).
    last_but_one : bool
        The next sample is the last one: aim at ``alpha = 0``.
    h : float
        Hold time, s.
    want : float
        Direction latched at the start, +1 forward, -1 backward.

    Returns
    -------
    (float, float, int)
        ``v`` (m/s), ``omega`` (rad/s), and the status of :func:`solve_arc`.
    """
    if x == 0.0 and y == 0.0:
        alpha = ad + wrap(th - ad)
        return 0.0, (alpha * rho - alpha) / h, OK
    alpha = ad + wrap(th - 2.0 * math.atan2(y, x) - ad)  # relative to the design
    a_t = 0.0 if last_but_one else alpha * rho
    return solve_arc(x, y, th, rho1, a_t, h, math.log(rho), want)
