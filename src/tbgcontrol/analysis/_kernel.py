r"""Compiled kernel of the reduced closed loop of law (19): one implementation, two ways to run.

The mathematics of a run is written once, as plain scalar functions of the ``math`` module
(:func:`rate`, :func:`rk4_update`, :func:`observe`, :func:`peak_value`) and one driver,
:func:`run_chunk`, that walks the fixed grid in ``s = ln xi`` for a chunk of runs. With numba
installed (extra ``fast``) they are compiled (``numba.njit``, on-disk cache: the compile happens
once per install) and :func:`integrate_many` (from ``(psi0, alpha0)``) and
:func:`simulate_many` (from world starts to final poses, the whole of
:func:`tbgcontrol.analysis.batch.simulate_batch`) spread work items over threads (``prange``).
Without numba the same source runs interpreted (slow: for a handful of runs, and for the tests
that check the compiled code against its own source).

The driver advances a block of ``BLOCK`` runs stage by stage: per grid point one loop over the
block for ``|cos psi|``, its reciprocal (the point's only division: ``tan psi``, ``v`` and the
path length all multiply by it) and RK4 stage 1; one loop for the samples of ``|v|``,
``|omega|``, ``|dv/dt|``; one loop per remaining RK4 stage, which also takes one sample each
into its running first argmax. Each loop is short and independent across runs, over the rows
of one fixed-width work array, so the compiler vectorises it (AVX2 here) without masked stores,
and the core is bound by the throughput of its vector ``sqrt`` and divide. Nothing of size
(grid x runs) is kept: the samples of a block stay in a (grid, 3, BLOCK) buffer, read back only
for the two neighbours of each maximum.

Conventions follow the numpy engine (:mod:`tbgcontrol.analysis.batch`): ``u = sin(psi)``,
``du/ds = u + alpha0 e^s cos psi`` with ``cos psi = cs sqrt(1 - u^2)``, ``cs = +-1`` fixed along
the run; classical RK4 on the grid; the peaks of ``|v| tf/r0``, ``|omega| tf``,
``|dv/dt| tf^2/r0`` are the largest grid value (the first of equal ones) refined by the
parabola through it and its neighbours; the path length is Simpson in ``w`` on the near grid
and ``e^s`` exact times the mean of ``1/|cos psi|`` on the long steps. Every operation is in
the engine's order, so both give the same numbers to the last bit on the same machine (the
tests check it).
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar, cast

import numpy as np

from ..geometry import _BIG_ANGLE as BIG_ANGLE
from ..geometry import B1_TIE_TOL, PI_TIE_TOL, TWO_PI

try:  # the extra "fast"; without it the same functions run interpreted
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised in environments without numba
    numba = None  # type: ignore[assignment]
    HAVE_NUMBA = False


F = TypeVar("F", bound=Callable[..., Any])


def _jit(parallel: bool = False) -> Callable[[F], F]:
    """``numba.njit`` with the kernel's options (on-disk cache, no fastmath), or nothing."""

    def deco(fn: F) -> F:
        if not HAVE_NUMBA:
            return fn
        jitted = numba.njit(
            cache=True, parallel=parallel, fastmath=False, nogil=True, error_model="numpy"
        )(fn)
        return cast(F, jitted)

    return deco


prange = numba.prange if HAVE_NUMBA else range

#: ``compiled_ran``: the compiled kernel has run in this process (numba's start-up is paid).
state = {"compiled_ran": False}


def python_source(fn: Callable[..., Any], **overrides: Any) -> Callable[..., Any]:
    """``fn`` as plain Python, and so every kernel function it calls (no compilation).

    ``overrides`` replace module constants in it (e.g. ``BLOCK=4``: narrower blocks, the same
    numbers, less interpreted work for a handful of runs).
    """
    py = getattr(fn, "py_func", fn)
    env = dict(py.__globals__)
    for name in py.__code__.co_names:  # the globals it uses
        obj = env.get(name)
        if obj is not None and obj is not fn and hasattr(obj, "py_func"):
            env[name] = python_source(obj, **overrides)
    env["prange"] = range
    env.update(overrides)
    return types.FunctionType(py.__code__, env, py.__name__, py.__defaults__, py.__closure__)


@contextmanager
def threads(n: int) -> Iterator[None]:
    """Run the compiled kernel on ``n`` threads (at most ``NUMBA_NUM_THREADS``) inside, the
    work items handed out :data:`ITEMS_PER_GRAB` at a time (dynamically: on a shared machine a
    thread that loses its core does not hold the others up at the end)."""
    if not HAVE_NUMBA:
        yield
        return
    prev = numba.get_num_threads()
    prev_chunk = numba.get_parallel_chunksize()
    numba.set_num_threads(max(1, min(n, int(getattr(numba.config, "NUMBA_NUM_THREADS", 1)))))
    numba.set_parallel_chunksize(ITEMS_PER_GRAB)
    try:
        yield
    finally:
        numba.set_parallel_chunksize(prev_chunk)
        numba.set_num_threads(prev)


#: Runs advanced together along the grid (their (grid, 3, BLOCK) samples stay in L2).
BLOCK = 64
#: Blocks per work item of a thread (its buffers are allocated once per item).
BLOCKS_PER_ITEM = 16
#: Work items a thread takes at a time (``numba.set_parallel_chunksize``).
ITEMS_PER_GRAB = 4

#: Rows of the grid table ``tab`` (one column per grid point k = 0 .. n-1).
T_H = 0  # s[k+1] - s[k]            (column n-1 unused)
T_E0 = 1  # e^{s[k]}
T_EM = 2  # e^{(s[k] + s[k+1]) / 2}  (column n-1 unused)
T_NB = 3  # -|xi'| tf = -B e^{beta s} (1 - e^s)^beta
T_G = 4  # (xi'/xi) tf
T_SH = 5  # d ln|xi'| / ds
T_WF = 6  # ds/dw on the near grid (-2 S_NEAR w), 0 on the far grid
T_DE = 7  # e^{s[k]} - e^{s[k+1]}     (column n-1 unused)
T_HW = 8  # column 0: the step in w of the near grid
T_EMS = 9  # e^{-s[k]}
N_TAB = 10

#: Rows of ``out`` (:data:`O_U` holds ``psi_end - psi0`` after :func:`integrate_many`).
O_U, O_V, O_W, O_A, O_LEN, O_B1 = range(6)
O_DPSI = O_U


@_jit()
def rate(e: float, u: float, coef: float) -> float:
    """``du/ds = u + coef e sqrt(1 - u^2)`` with ``coef = alpha0 cs`` and ``e = e^s``."""
    return math.sqrt(max(1.0 - u * u, 0.0)) * (coef * e) + u


@_jit()
def rk4_update(u: float, h: float, k1: float, k23: float, k4: float) -> float:
    """The RK4 step from ``u`` over ``h`` given the stages (``k23 = k2 + k3``)."""
    return u + (h / 6.0) * ((k1 + k23 * 2.0) + k4)


@_jit()
def observe(
    u: float,
    ic: float,
    a0: float,
    nb: float,
    g: float,
    sh: float,
    e: float,
    ems: float,
) -> tuple[float, float, float]:
    """``(|v| tf/r0, |omega| tf, (dv/dt) tf^2/r0)`` at one grid point, in the order of the
    numpy engine (:func:`tbgcontrol.analysis.batch._observe`).

    ``ic = 1/cos psi`` (the one division of the grid point), ``nb = -|xi'| tf``,
    ``g = (xi'/xi) tf``, ``sh = d ln|xi'|/ds``, ``e = e^s``, ``ems = e^-s``.
    """
    tan_psi = u * ic
    v = nb * ic
    w = nb * (a0 + 2.0 * tan_psi * ems)
    turn = a0 * e + tan_psi  # d psi / ds
    acc = g * v * (sh + tan_psi * turn)
    return abs(v), abs(w), acc


@_jit()
def peak_value(yp: float, y: float, yn: float, kb: int, n: int) -> float:
    """The maximum ``y`` at index ``kb`` of ``n`` samples, refined by the parabola through it
    and its neighbours ``yp``, ``yn``; at the ends, or where the parabola is not concave or not
    finite, ``y`` itself; never below ``y``.
    """
    refined = y
    if 0 < kb < n - 1:
        den = yp - 2.0 * y + yn
        vertex = y - 0.125 * (yn - yp) ** 2 / den
        if den < 0.0 and math.isfinite(vertex):
            refined = vertex
    return max(refined, y)


#: Rows of a block's work array ``wk`` (``(N_WK, BLOCK)``: one column per run of the block).
W_U = 0  # u = sin psi at the current grid point
W_CS = 1  # sign of cos psi (+-1)
W_A0 = 2  # alpha0
W_COEF = 3  # alpha0 * cs
W_MINB = 4  # min |cos psi| so far
W_INV = 5  # 1 / |cos psi| at the current grid point
W_K1 = 6  # RK4 stages
W_K23 = 7
W_UT = 8
W_TOUCH = 9  # steps that reached |u| >= 1: points after the start with |cos psi| = 0
W_F0 = 10  # Simpson: the w = 0 and w = 1 densities, the odd and even sums
W_ODD = 11
W_EVEN = 12
W_FAR = 13  # the long steps' sum
W_INVP = 14  # 1 / |cos psi| at the previous grid point (long steps)
W_ACC1 = 15  # dv/dt at k = 1, 2 (for its value at t = 0)
W_ACC2 = 16
W_BV = 17  # the largest sample so far of |v|, |omega|, |dv/dt|
W_BW = 18
W_BA = 19
W_KV = 20  # their grid indices (floats)
W_KW = 21
W_KA = 22
N_WK = 23


@_jit()
def _refined(buf: np.ndarray, q: int, i: int, kb: int, y: float) -> float:
    """:func:`peak_value` of sample column ``(q, i)`` of ``buf`` at its argmax ``kb``."""
    n = buf.shape[0]
    yp = buf[kb - 1, q, i] if kb > 0 else 0.0
    yn = buf[kb + 1, q, i] if kb < n - 1 else 0.0
    return peak_value(yp, y, yn, kb, n)


@_jit()
def run_chunk(
    lo: int,
    hi: int,
    u0: np.ndarray,
    cs: np.ndarray,
    absc0: np.ndarray,
    a0: np.ndarray,
    tab: np.ndarray,
    n_near: int,
    accel_mode: int,
    singular_density: float,
    out: np.ndarray,
    cusps: np.ndarray,
) -> None:
    """Integrate runs ``lo:hi`` over the whole grid, ``BLOCK`` at a time; into ``out``, ``cusps``.

    ``accel_mode``: 0 no acceleration peak (``beta < 1/2``: it is infinite), 1 the limit at
    ``t = 0`` is 0 (``beta > 1/2``), 2 extrapolate it linearly (``beta = 1/2``).
    ``out`` rows (:data:`O_U` ...): ``u`` at the end, peak v, peak omega, peak accel, path
    length, min ``|b1|``.

    A block is always ``BLOCK`` runs wide (the last one padded with copies of its last run,
    whose results are dropped): every inner loop then has a fixed trip count over the rows of
    one ``(N_WK, BLOCK)`` work array, which the compiler vectorises. Per grid point: one loop
    computes ``|cos psi|``, its reciprocal (the point's one division) and the first RK4 stage;
    one the samples of ``|v|``, ``|omega|``, ``|dv/dt|`` into a ``(grid, 3, BLOCK)`` buffer;
    one the path length's term; then one loop per RK4 stage 2, 3, 4, each of which also takes
    one of the three samples into its running first argmax (value and grid index: a select on
    ``y > best``, written back whole, ``+ 0.0`` keeping the compiler from turning it into a
    masked store, slow on this core). At the end of the block each maximum is refined by the
    parabola through its neighbours in the buffer; the acceleration's value at ``t = 0`` (from
    its samples at k = 1, 2) goes in front of its argmax.
    """
    n = tab.shape[1]
    wk = np.empty((N_WK, BLOCK))
    buf = np.empty((n, 3, BLOCK))
    hw = tab[T_HW, 0]
    for b0 in range(lo, hi, BLOCK):
        m = min(BLOCK, hi - b0)
        for i in range(BLOCK):
            j = b0 + min(i, m - 1)
            wk[W_U, i] = u0[j]
            wk[W_CS, i] = cs[j]
            wk[W_A0, i] = a0[j]
            wk[W_COEF, i] = a0[j] * cs[j]
            wk[W_MINB, i] = absc0[j]
            wk[W_TOUCH, i] = 0.0
            wk[W_ODD, i] = 0.0
            wk[W_EVEN, i] = 0.0
            wk[W_FAR, i] = 0.0
            wk[W_BV, i] = 0.0  # xi' = 0 at t = 0: v(0) = omega(0) = 0, also from b1 = 0
            wk[W_BW, i] = 0.0
            wk[W_BA, i] = -1.0  # below any sample: its maximum is over k >= 1
            wk[W_KV, i] = 0.0
            wk[W_KW, i] = 0.0
            wk[W_KA, i] = 0.0
            buf[0, 0, i] = 0.0
            buf[0, 1, i] = 0.0
            buf[0, 2, i] = -1.0  # (set at the end of the block)
        for k in range(n):
            e0 = tab[T_E0, k]
            if k == 0:
                for i in range(BLOCK):
                    ui = wk[W_U, i]
                    r = math.sqrt(max(1.0 - ui * ui, 0.0))
                    mb = wk[W_MINB, i] + 0.0  # (+ 0.0: a select, not a masked store)
                    wk[W_MINB, i] = r if r < mb else mb
                    wk[W_F0, i] = 0.0 if r > 0.0 else singular_density
                    wk[W_K1, i] = r * (wk[W_COEF, i] * e0) + ui
            else:
                nb = tab[T_NB, k]
                g = tab[T_G, k]
                sh = tab[T_SH, k]
                ems = tab[T_EMS, k]
                for i in range(BLOCK):  # the divider's part: |cos psi|, its reciprocal
                    ui = wk[W_U, i]
                    r = math.sqrt(max(1.0 - ui * ui, 0.0))
                    mb = wk[W_MINB, i] + 0.0  # (+ 0.0: a select, not a masked store)
                    wk[W_MINB, i] = r if r < mb else mb
                    wk[W_INV, i] = r
                    wk[W_INV, i] = 1.0 / wk[W_INV, i]  # (a float64 division: inf at r = 0)
                    # u = +-1 exactly after the start iff the step before reached |u| >= 1
                    wk[W_TOUCH, i] += 1.0 if r == 0.0 else 0.0
                    wk[W_K1, i] = r * (wk[W_COEF, i] * e0) + ui
                for i in range(BLOCK):  # the samples
                    q = wk[W_INV, i]
                    yv, yw, a = observe(
                        wk[W_U, i], wk[W_CS, i] * q, wk[W_A0, i], nb, g, sh, e0, ems
                    )
                    ya = abs(a) if math.isfinite(a) else 0.0
                    buf[k, 0, i] = yv
                    buf[k, 1, i] = yw
                    buf[k, 2, i] = ya
                if k <= 2:  # dv/dt itself (signed, unfiltered) at k = 1, 2, again
                    row = W_ACC1 if k == 1 else W_ACC2
                    for i in range(BLOCK):
                        q = wk[W_INV, i]
                        a = observe(wk[W_U, i], wk[W_CS, i] * q, wk[W_A0, i], nb, g, sh, e0, ems)[2]
                        wk[row, i] = a
                if k <= n_near:
                    wf = tab[T_WF, k]
                    row = W_F0 if k == n_near else (W_ODD if k % 2 == 1 else W_EVEN)
                    for i in range(BLOCK):
                        wk[row, i] += e0 * wk[W_INV, i] * wf
                    if k == n_near:
                        for i in range(BLOCK):
                            wk[W_INVP, i] = wk[W_INV, i]
                else:
                    de = tab[T_DE, k - 1]
                    for i in range(BLOCK):
                        q = wk[W_INV, i]
                        wk[W_FAR, i] += de * (0.5 * (q + wk[W_INVP, i]))
                        wk[W_INVP, i] = q
            if k == n - 1:
                for i in range(BLOCK):
                    for q, row in ((0, W_BV), (1, W_BW), (2, W_BA)):
                        y = buf[k, q, i]
                        if y > wk[row, i]:
                            wk[row, i] = y
                            wk[row + 3, i] = float(k)
                break
            h = tab[T_H, k]
            em = tab[T_EM, k]
            e1 = tab[T_E0, k + 1]
            hh = 0.5 * h
            kf = float(k)
            # the three other stages, one sqrt-bound loop each; each also takes one of the
            # point's samples into its running maximum (work the divider leaves room for)
            for i in range(BLOCK):
                s2 = rate(em, wk[W_U, i] + hh * wk[W_K1, i], wk[W_COEF, i])
                wk[W_K23, i] = s2
                wk[W_UT, i] = wk[W_U, i] + hh * s2
                y = buf[k, 0, i]
                b = wk[W_BV, i] + 0.0  # (+ 0.0: a select, not a masked store)
                gt = y > b
                wk[W_BV, i] = y if gt else b
                kb = wk[W_KV, i] + 0.0
                wk[W_KV, i] = kf if gt else kb
            for i in range(BLOCK):
                s3 = rate(em, wk[W_UT, i], wk[W_COEF, i])
                wk[W_K23, i] += s3
                wk[W_UT, i] = wk[W_U, i] + h * s3
                y = buf[k, 1, i]
                b = wk[W_BW, i] + 0.0
                gt = y > b
                wk[W_BW, i] = y if gt else b
                kb = wk[W_KW, i] + 0.0
                wk[W_KW, i] = kf if gt else kb
            for i in range(BLOCK):
                ui = wk[W_U, i]
                k4 = rate(e1, wk[W_UT, i], wk[W_COEF, i])
                un = rk4_update(ui, h, wk[W_K1, i], wk[W_K23, i], k4)
                wk[W_U, i] = min(max(un, -1.0), 1.0)
                y = buf[k, 2, i]
                b = wk[W_BA, i] + 0.0
                gt = y > b
                wk[W_BA, i] = y if gt else b
                kb = wk[W_KA, i] + 0.0
                wk[W_KA, i] = kf if gt else kb
        for i in range(m):
            j = b0 + i
            out[O_U, j] = wk[W_U, i]
            out[O_LEN, j] = (
                hw / 3.0 * ((wk[W_F0, i] + 4.0 * wk[W_ODD, i]) + 2.0 * wk[W_EVEN, i]) + wk[W_FAR, i]
            )
            out[O_B1, j] = wk[W_MINB, i]
            cusps[j] = int(wk[W_TOUCH, i])
            y = wk[W_BV, i]
            out[O_V, j] = _refined(buf, 0, i, int(wk[W_KV, i]), y)
            y = wk[W_BW, i]
            out[O_W, j] = _refined(buf, 1, i, int(wk[W_KW, i]), y)
            if accel_mode == 0:
                out[O_A, j] = math.inf
                continue
            # the sample at t = 0 (index 0) in front of those of k >= 1
            a_0 = 2.0 * wk[W_ACC1, i] - wk[W_ACC2, i] if accel_mode == 2 else 0.0
            y0 = abs(a_0) if math.isfinite(a_0) else 0.0
            buf[0, 2, i] = y0
            y = wk[W_BA, i]
            if y0 >= y:  # the first of equal maxima: index 0, an end
                out[O_A, j] = y0
            else:
                out[O_A, j] = _refined(buf, 2, i, int(wk[W_KA, i]), y)


@_jit()
def wrap(a: float) -> float:
    """:func:`tbgcontrol.geometry.wrap_angle` of one angle (rad), in its order of operations:
    ``fmod`` by ``2 pi`` (a direction by ``atan2(sin, cos)`` beyond ``BIG_ANGLE``), into
    ``[-pi, pi)``, within ``PI_TIE_TOL`` of ``+pi`` to ``-pi``."""
    w = math.atan2(math.sin(a), math.cos(a)) if abs(a) > BIG_ANGLE else np.fmod(a, TWO_PI)
    if w < -math.pi:
        w += TWO_PI
    return w - TWO_PI if w >= math.pi - PI_TIE_TOL else w


@_jit()
def branch(psi0: float) -> tuple[float, float, float]:
    """``(u0, cs, |cos psi0|)`` of a start: ``u0 = sin psi0``, ``cs`` the sign of
    ``b1 = cos psi0`` with the tie ``|b1| <= B1_TIE_TOL`` forward (-1)."""
    c = math.cos(psi0)
    return math.sin(psi0), (1.0 if c > B1_TIE_TOL else -1.0), abs(c)


@_jit()
def turn_of(u_end: float, u0: float, cs: float) -> float:
    """``psi_end - psi0`` on the branch ``cs`` from ``u = sin psi`` at both ends."""
    if cs > 0.0:
        return math.asin(u_end) - math.asin(u0)
    return (math.pi - math.asin(u_end)) - (math.pi - math.asin(u0))


@_jit(parallel=True)
def integrate_many(
    psi0: np.ndarray,
    a0: np.ndarray,
    tab: np.ndarray,
    n_near: int,
    accel_mode: int,
    singular_density: float,
    out: np.ndarray,
    cusps: np.ndarray,
) -> None:
    """:func:`run_chunk` over all runs given ``(psi0, alpha0)``, work items of
    ``BLOCKS_PER_ITEM`` blocks on the threads; row :data:`O_U` of ``out`` ends as
    ``psi_end - psi0`` (:data:`O_DPSI`)."""
    n = psi0.size
    item = BLOCK * BLOCKS_PER_ITEM
    n_items = (n + item - 1) // item
    for b in prange(n_items):
        lo = b * item
        hi = min(lo + item, n)
        u0 = np.empty(hi - lo)
        cs = np.empty(hi - lo)
        absc0 = np.empty(hi - lo)
        for j in range(lo, hi):
            u0[j - lo], cs[j - lo], absc0[j - lo] = branch(psi0[j])
        o = out[:, lo:hi]
        run_chunk(
            0, hi - lo, u0, cs, absc0, a0[lo:hi], tab, n_near, accel_mode,
            singular_density, o, cusps[lo:hi],
        )  # fmt: skip
        for j in range(hi - lo):
            o[O_DPSI, j] = turn_of(o[O_U, j], u0[j], cs[j])


@_jit(parallel=True)
def simulate_many(
    p: np.ndarray,
    g: np.ndarray,
    tab: np.ndarray,
    n_near: int,
    accel_mode: int,
    singular_density: float,
    consts: np.ndarray,
    final: np.ndarray,
    res: np.ndarray,
    cusps: np.ndarray,
) -> int:
    """:func:`tbgcontrol.analysis.batch.simulate_batch` from world starts ``p`` ``(N, 3)`` to
    the goal ``g``: goal frame, reduced start, :func:`run_chunk`, final pose and the peaks in
    units, in the numpy engine's order of operations (the same bits).

    ``consts = (xi_end, bell_peak, tf, tf**2, heading_reduce)``; ``res`` rows: peak v, peak
    omega, peak accel, path length, min ``|b1|``. Returns the number of starts whose
    goal-frame pose is not finite (overflow; the caller then lets the numpy engine raise).
    """
    n = p.shape[0]
    xi_end, bell_peak, tf, tf2 = consts[0], consts[1], consts[2], consts[3]
    heading_reduce = consts[4]
    om = 1.0 - xi_end
    g0, g1, g2 = g[0], g[1], g[2]
    cg = math.cos(g2)
    sg = math.sin(g2)
    big_goal = abs(g2) > heading_reduce
    item = BLOCK * BLOCKS_PER_ITEM
    n_items = (n + item - 1) // item
    bad = np.zeros(n_items, dtype=np.int64)
    for b in prange(n_items):
        lo = b * item
        hi = min(lo + item, n)
        m = hi - lo
        u0 = np.empty(m)
        cs = np.empty(m)
        absc0 = np.empty(m)
        a0 = np.empty(m)
        r0 = np.empty(m)
        phi0 = np.empty(m)
        q2 = np.empty(m)
        for j in range(m):
            x, y, th = p[lo + j, 0], p[lo + j, 1], p[lo + j, 2]
            dx = x - g0
            dy = y - g1
            qx = cg * dx + sg * dy
            qy = (-sg) * dx + cg * dy
            if big_goal or abs(th) > heading_reduce:  # the heading as a direction
                c = math.cos(th)
                s = math.sin(th)
                qt = math.atan2(s * cg - c * sg, c * cg + s * sg)
            else:
                qt = th - g2
            if not (math.isfinite(qx) and math.isfinite(qy) and math.isfinite(qt)):
                bad[b] += 1
                qx, qy, qt = 1.0, 0.0, 0.0
            r = math.hypot(qx, qy)
            ph = math.atan2(qy, qx)
            r0[j] = r
            phi0[j] = ph
            q2[j] = qt
            a0[j] = wrap(qt - 2.0 * ph) if r > 0.0 else wrap(qt)
            u0[j], cs[j], absc0[j] = branch(wrap(qt - ph))
        o = np.empty((6, m))
        cu = np.empty(m, dtype=np.int64)
        run_chunk(0, m, u0, cs, absc0, a0, tab, n_near, accel_mode, singular_density, o, cu)
        for j in range(m):
            k = lo + j
            dpsi = turn_of(o[O_U, j], u0[j], cs[j])
            r = r0[j]
            at_goal = r == 0.0
            # at the goal position: a turn on the spot, theta = theta0 - alpha0 (1 - xi)
            turn = (-a0[j]) * om if at_goal else 2.0 * dpsi + a0[j] * om
            phi_f = phi0[j] + dpsi + a0[j] * om
            r_f = r * xi_end
            fx = r_f * math.cos(phi_f)
            fy = r_f * math.sin(phi_f)
            final[k, 0] = g0 + cg * fx - sg * fy
            final[k, 1] = g1 + sg * fx + cg * fy
            final[k, 2] = (q2[j] + turn) + g2
            if at_goal:
                res[0, k] = 0.0
                res[1, k] = abs(a0[j]) * bell_peak / tf
                res[2, k] = 0.0
                res[4, k] = math.nan
                cusps[k] = 0
            else:
                res[0, k] = o[O_V, j] * r / tf
                res[1, k] = o[O_W, j] / tf
                res[2, k] = o[O_A, j] * r / tf2
                res[4, k] = o[O_B1, j]
                cusps[k] = cu[j]
            res[3, k] = o[O_LEN, j] * r
    return int(bad.sum())
