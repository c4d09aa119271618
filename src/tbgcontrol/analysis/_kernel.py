r"""Compiled kernel of the reduced closed loop of law (19): one implementation, two ways to run.

The mathematics of a run is written once, as plain scalar functions of the ``math`` module
(:func:`rate`, :func:`rk4_update`, :func:`observe`, :func:`peak_value`) and one driver,
:func:`run_chunk`, that walks the fixed grid in ``s = ln xi`` for a chunk of runs. With numba
installed (extra ``fast``) they are compiled (``numba.njit``, on-disk cache: the compile happens
once per install) and :func:`integrate_many` spreads the chunks over threads (``prange``).
Without numba the same source runs interpreted (slow: for a handful of runs, and for the tests
that check the compiled code against its own source).

The driver advances a block of runs stage by stage (k1 of every run, then k2, ...): each inner
loop is short and independent across runs, so the compiler vectorises it and the core is bound
by the throughput of its vector ``sqrt`` and divide, not by their latency.

Conventions follow the numpy engine (:mod:`tbgcontrol.analysis.batch`): ``u = sin(psi)``,
``du/ds = u + alpha0 e^s cos psi`` with ``cos psi = cs sqrt(1 - u^2)``, ``cs = +-1`` fixed along
the run; classical RK4 on the grid; the peaks of ``|v| tf/r0``, ``|omega| tf``,
``|dv/dt| tf^2/r0`` are the largest grid value refined by the parabola through it and its
neighbours; the path length is Simpson in ``w`` on the near grid and ``e^s`` exact times the
mean of ``1/|cos psi|`` on the long steps. Every operation is in the engine's order, so both
give the same numbers to the last bit on the same machine (the tests check it).
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar, cast

import numpy as np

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


def python_source(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` as plain Python, and so every kernel function it calls (no compilation)."""
    py = getattr(fn, "py_func", fn)
    env = dict(py.__globals__)
    for name in py.__code__.co_names:  # the globals it uses
        obj = env.get(name)
        if obj is not None and obj is not fn and hasattr(obj, "py_func"):
            env[name] = python_source(obj)
    env["prange"] = range
    return types.FunctionType(py.__code__, env, py.__name__, py.__defaults__, py.__closure__)


@contextmanager
def threads(n: int) -> Iterator[None]:
    """Run the compiled kernel on ``n`` threads (at most ``NUMBA_NUM_THREADS``) inside."""
    if not HAVE_NUMBA:
        yield
        return
    prev = numba.get_num_threads()
    numba.set_num_threads(max(1, min(n, int(getattr(numba.config, "NUMBA_NUM_THREADS", 1)))))
    try:
        yield
    finally:
        numba.set_num_threads(prev)


#: Runs advanced together along the grid (their per-point samples stay in L2).
BLOCK = 64
#: Blocks per work item of a thread (its buffers are allocated once per item).
BLOCKS_PER_ITEM = 16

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

#: Rows of ``out``.
O_U, O_V, O_W, O_A, O_LEN, O_B1 = range(6)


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
    root: float,
    cs: float,
    a0: float,
    nb: float,
    g: float,
    sh: float,
    e: float,
    ems: float,
) -> tuple[float, float, float]:
    """``(|v| tf/r0, |omega| tf, (dv/dt) tf^2/r0)`` at one grid point, as
    :func:`tbgcontrol.law.reduced_rates` computes them.

    ``root = |cos psi|``, ``nb = -|xi'| tf``, ``g = (xi'/xi) tf``, ``sh = d ln|xi'|/ds``,
    ``e = e^s``, ``ems = e^-s``.
    """
    c = cs * root
    tan_psi = u / c
    v = nb / c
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


@_jit()
def _argmax_rows(buf: np.ndarray, m: int, first: int, best: np.ndarray, kb: np.ndarray) -> None:
    """First argmax over rows ``first..`` of ``buf[:, :m]`` into ``best``, ``kb``."""
    for i in range(m):
        best[i] = buf[first, i]
        kb[i] = first
    for k in range(first + 1, buf.shape[0]):
        row = buf[k]
        for i in range(m):
            r = row[i]
            bi = best[i]
            gt = r > bi
            best[i] = r if gt else bi
            kb[i] = k if gt else kb[i]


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
    """
    n = tab.shape[1]
    bs = min(BLOCK, hi - lo)
    u = np.empty(bs)
    coef = np.empty(bs)
    root = np.empty(bs)
    k1 = np.empty(bs)
    k23 = np.empty(bs)
    ut = np.empty(bs)
    touched = np.empty(bs, dtype=np.int64)
    minb = np.empty(bs)
    f0 = np.empty(bs)
    odd = np.empty(bs)
    even = np.empty(bs)
    far = np.empty(bs)
    inv_prev = np.empty(bs)
    vbuf = np.empty((n, bs))
    wbuf = np.empty((n, bs))
    abuf = np.empty((n, bs))
    best = np.empty(bs)
    kb = np.empty(bs, dtype=np.int64)
    hw = tab[T_HW, 0]
    for b0 in range(lo, hi, BLOCK):
        m = min(BLOCK, hi - b0)
        csb = cs[b0 : b0 + m]
        a0b = a0[b0 : b0 + m]
        for i in range(m):
            u[i] = u0[b0 + i]
            coef[i] = a0b[i] * csb[i]
            minb[i] = absc0[b0 + i]
            touched[i] = 0
            odd[i] = 0.0
            even[i] = 0.0
            far[i] = 0.0
            vbuf[0, i] = 0.0  # xi' = 0 at t = 0: v(0) = omega(0) = 0, also from b1 = 0
            wbuf[0, i] = 0.0
            abuf[0, i] = 0.0
        for k in range(n):
            e0 = tab[T_E0, k]
            for i in range(m):
                r = math.sqrt(max(1.0 - u[i] * u[i], 0.0))
                root[i] = r
                minb[i] = min(minb[i], r)
            if k == 0:
                for i in range(m):
                    f0[i] = 0.0 if root[i] > 0.0 else singular_density
            else:
                nb = tab[T_NB, k]
                g = tab[T_G, k]
                sh = tab[T_SH, k]
                ems = tab[T_EMS, k]
                vrow = vbuf[k]
                wrow = wbuf[k]
                arow = abuf[k]
                for i in range(m):
                    vrow[i], wrow[i], arow[i] = observe(
                        u[i], root[i], csb[i], a0b[i], nb, g, sh, e0, ems
                    )
                if k <= n_near:
                    wf = tab[T_WF, k]
                    tgt = f0 if k == n_near else (odd if k % 2 == 1 else even)
                    for i in range(m):
                        tgt[i] += e0 / root[i] * wf
                    if k == n_near:
                        for i in range(m):
                            inv_prev[i] = 1.0 / root[i]
                else:
                    de = tab[T_DE, k - 1]
                    for i in range(m):
                        inv = 1.0 / root[i]
                        far[i] += de * (0.5 * (inv + inv_prev[i]))
                        inv_prev[i] = inv
            if k == n - 1:
                break
            h = tab[T_H, k]
            em = tab[T_EM, k]
            e1 = tab[T_E0, k + 1]
            hh = 0.5 * h
            for i in range(m):
                s1 = root[i] * (coef[i] * e0) + u[i]
                k1[i] = s1
                ut[i] = u[i] + hh * s1
            for i in range(m):
                s2 = rate(em, ut[i], coef[i])
                k23[i] = s2
                ut[i] = u[i] + hh * s2
            for i in range(m):
                s3 = rate(em, ut[i], coef[i])
                k23[i] += s3
                ut[i] = u[i] + h * s3
            for i in range(m):
                un = rk4_update(u[i], h, k1[i], k23[i], rate(e1, ut[i], coef[i]))
                touched[i] += abs(un) >= 1.0
                u[i] = min(max(un, -1.0), 1.0)
        for i in range(m):
            j = b0 + i
            out[O_U, j] = u[i]
            out[O_LEN, j] = hw / 3.0 * ((f0[i] + 4.0 * odd[i]) + 2.0 * even[i]) + far[i]
            out[O_B1, j] = minb[i]
            cusps[j] = touched[i]
        for buf, row in ((vbuf, O_V), (wbuf, O_W)):
            _argmax_rows(buf, m, 0, best, kb)
            for i in range(m):
                kk = kb[i]
                yp = buf[kk - 1, i] if kk > 0 else 0.0
                yn = buf[kk + 1, i] if kk < n - 1 else 0.0
                out[row, b0 + i] = peak_value(yp, best[i], yn, kk, n)
        if accel_mode == 0:
            for i in range(m):
                out[O_A, b0 + i] = math.inf
        else:
            for i in range(m):
                a1 = abuf[1, i]
                a2 = abuf[2, i]
                a_0 = 2.0 * a1 - a2 if accel_mode == 2 else 0.0
                abuf[0, i] = abs(a_0) if math.isfinite(a_0) else 0.0
            for k in range(1, n):
                arow = abuf[k]
                for i in range(m):
                    a = arow[i]
                    arow[i] = abs(a) if math.isfinite(a) else 0.0
            _argmax_rows(abuf, m, 0, best, kb)
            for i in range(m):
                kk = kb[i]
                yp = abuf[kk - 1, i] if kk > 0 else 0.0
                yn = abuf[kk + 1, i] if kk < n - 1 else 0.0
                out[O_A, b0 + i] = peak_value(yp, best[i], yn, kk, n)


@_jit(parallel=True)
def integrate_many(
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
    """:func:`run_chunk` over all runs, work items of ``BLOCKS_PER_ITEM`` blocks on the threads."""
    n = u0.size
    item = BLOCK * BLOCKS_PER_ITEM
    n_items = (n + item - 1) // item
    for b in prange(n_items):
        lo = b * item
        hi = min(lo + item, n)
        run_chunk(lo, hi, u0, cs, absc0, a0, tab, n_near, accel_mode, singular_density, out, cusps)
