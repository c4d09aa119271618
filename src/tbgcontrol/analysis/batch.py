r"""Batch engine: many TBG runs at once in the reduced coordinates of law (19).

Under law (19), with ``s = ln xi`` and ``psi = theta - phi`` (heading relative to the line
from the goal to the robot, ``phi = atan2(y, x)`` in the goal frame):

    r = r0 e^s,   alpha = alpha0 e^s,   d psi/ds = alpha0 e^s + tan(psi),
    phi = phi0 + (psi - psi0) - alpha0 (e^s - 1),
    theta = theta0 + 2 (psi - psi0) - alpha0 (e^s - 1).

So the path from any start is fixed, up to a rotation (``phi0``) and a scale (``r0``), by
``(psi0, alpha0)`` alone; ``tf`` and ``beta`` only time it. In ``u = sin(psi)`` the scalar ODE
is ``du/ds = u + alpha0 e^s cos(psi)``, with ``cos(psi) = c_sign sqrt(1 - u^2)`` and
``c_sign = sign(b1)`` fixed along the run (the singular set ``b1 = cos(psi) = 0`` repels: it
is never reached after ``t = 0``). It is smooth even from an exactly singular start.

The engine integrates it for all starts at once with classical RK4 on a fixed grid in ``s``
(``s = -6 w^2`` for ``w`` in [0, 1], fine near the start where it matters and where the
``sqrt`` of a singular start is regularised, then long steps to ``s = -40``), and reads off
the per-run peaks in dimensionless form:

* ``v tf / r0 = -B e^{beta s} (1 - e^s)^beta / cos(psi)``, ``B = Gamma(1-beta)^2/Gamma(2-2beta)``;
* ``omega tf = -B e^{beta s} (1 - e^s)^beta (alpha0 + 2 tan(psi) e^{-s})``;
* ``(dv/dt) tf^2 / r0 = (g tf) d(v tf / r0)/ds`` with ``g tf = -B e^{(beta-1) s} (1-e^s)^beta``;
* path length ``/ r0 = int e^s / |cos(psi)| ds``.

Two engines compute the same numbers (every floating-point operation in the same order; the
tests require them to agree to 1e-13 relative, and on one machine they agree to the bit):

* the compiled kernel, :mod:`tbgcontrol.analysis._kernel` (extra ``fast``: numba), threads;
  for :func:`simulate_batch` it also does the goal frame, the reduced start and the final
  pose, in one pass per work item;
* the numpy engine below, the fallback when numba is not installed, and the cheaper one in a
  fresh process for small calls (numba's own start-up is ~1 s, see :data:`AUTO_MIN_RUNS`).

Both divide once per grid point: ``1/|cos psi|``, which ``tan psi = u (cs/|cos psi|)``,
``v`` and the path length's density multiply (their last bits differ from dividing by
``cos psi`` three times, as commit ca2fa18 did, by ~1e-16 relative; the tests hold the
outputs to that commit's to 1e-12).
"""

from __future__ import annotations

import importlib.util
import math
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .._progress import worker_initializer
from .._validate import FloatArray, open_unit, pose_rows, positive_float, single_pose
from ..errors import TBGInputError
from ..geometry import B1_TIE_TOL, from_goal_frame, reduced_start, to_goal_frame
from ..law import reduced_rate
from ..timebase import beta_constant, profile

#: Grid: ``N_NEAR`` RK4 steps on s in [-6, 0] (s = -6 w^2), ``N_FAR`` steps on [-40, -6].
N_NEAR = 120
N_FAR = 20
S_NEAR = -6.0
S_END = -40.0
#: Limit of the path-length density ``e^s / |cos psi| ds/dw`` at ``w = 0`` for a start with
#: ``cos psi0 = 0`` (see :func:`_singular_density`).
SINGULAR_DENSITY = math.sqrt(-2.0 * S_NEAR)


def s_grid(n_near: int = N_NEAR, n_far: int = N_FAR) -> FloatArray:
    """The fixed integration grid in ``s = ln xi``, from 0 down to -40 (ascending in time)."""
    w = np.linspace(0.0, 1.0, n_near + 1)
    near = S_NEAR * w**2
    far = np.linspace(S_NEAR, S_END, n_far + 1)[1:]
    return np.concatenate([near, far])


@dataclass
class ReducedRuns:
    """Dimensionless per-run results of :func:`integrate_reduced` (arrays of shape (N,)).

    Attributes
    ----------
    dpsi : ndarray
        ``psi(s_end) - psi0`` (rad): what the heading and the bearing turn by.
    peak_v : ndarray
        ``max |v| tf / r0``.
    peak_omega : ndarray
        ``max |omega| tf``.
    peak_accel : ndarray
        ``max |dv/dt| tf^2 / r0``; ``inf`` for ``beta < 1/2`` (the TBG's own acceleration
        is unbounded at ``t = 0`` and ``tf`` then).
    path_length : ndarray
        Path length / ``r0``.
    min_abs_b1 : ndarray
        Smallest ``|b1| = |cos(psi)|`` along the run (the start included).
    cusps : ndarray of int
        Forward/backward switches: steps at which ``|sin(psi)|`` reached 1 after the start.
    """

    dpsi: FloatArray
    peak_v: FloatArray
    peak_omega: FloatArray
    peak_accel: FloatArray
    path_length: FloatArray
    min_abs_b1: FloatArray
    cusps: NDArrayInt


NDArrayInt = np.ndarray


def _peak(values: FloatArray) -> FloatArray:
    """Max over axis 0 refined by a parabola through the largest sample and its neighbours."""
    n = values.shape[0]
    k = np.argmax(values, axis=0)
    cols = np.arange(values.shape[1])
    km = np.clip(k, 1, n - 2)
    y0, y1, y2 = values[km - 1, cols], values[km, cols], values[km + 1, cols]
    with np.errstate(divide="ignore", invalid="ignore"):  # inf samples (a cusp): kept as is
        den = y0 - 2.0 * y1 + y2
        vertex = y1 - 0.125 * (y2 - y0) ** 2 / den
    refined = np.where((k == km) & (den < 0.0) & np.isfinite(vertex), vertex, values[k, cols])
    return np.asarray(np.maximum(refined, values[k, cols]), dtype=np.float64)


#: Runs integrated together: small enough that a chunk's (grid x runs) arrays stay in cache.
CHUNK = 2048

#: ``engine="auto"`` starts numba in a process only for calls of at least this many runs: its
#: start-up (import and typing context, 0.5-1 s of CPU even with the compiled kernel cached on
#: disk) is about what the numpy engine needs for this many (measured: 65 536 runs take the
#: numpy engine 1.2 s and numba's start plus the kernel 0.75 s of CPU under load). Once numba
#: is loaded, auto always uses the kernel.
AUTO_MIN_RUNS = 1 << 16

#: Runs per call of the compiled kernel between two ``progress`` reports.
PROGRESS_SLICE = 1 << 16

Engine = Literal["auto", "kernel", "numpy"]
ENGINES = ("auto", "kernel", "numpy")


def kernel_available() -> bool:
    """True if the compiled kernel can run (numba is installed; extra ``fast``)."""
    if "numba" in sys.modules:
        return sys.modules["numba"] is not None
    return importlib.util.find_spec("numba") is not None


def choose_engine(engine: str, n_runs: int) -> Literal["kernel", "numpy"]:
    """``"kernel"`` or ``"numpy"``: the engine :func:`integrate_reduced` uses for ``n_runs``."""
    if engine not in ENGINES:
        raise TBGInputError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "numpy":
        return "numpy"
    if engine == "kernel":
        if not kernel_available():
            raise TBGInputError(
                "engine 'kernel' needs numba: pip install 'tbgcontrol[fast]' (or engine='auto')"
            )
        return "kernel"
    if not kernel_available():
        return "numpy"
    return "kernel" if (_kernel_loaded() or n_runs >= AUTO_MIN_RUNS) else "numpy"


def _kernel_loaded() -> bool:
    """True once the compiled kernel has run in this process (its start-up is paid)."""
    k = sys.modules.get(f"{__package__}._kernel")
    return bool(k is not None and k.state["compiled_ran"])


def integrate_reduced(
    psi0: ArrayLike,
    alpha0: ArrayLike,
    beta: float,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
    engine: Engine = "auto",
) -> ReducedRuns:
    """Integrate ``du/ds = u + alpha0 e^s cos(psi)`` for many ``(psi0, alpha0)`` at once.

    Parameters
    ----------
    psi0 : array_like, shape (N,)
        Start heading relative to the goal-to-robot line, rad.
    alpha0 : array_like, shape (N,)
        Start ``alpha``, rad, in ``[-pi, pi)``.
    beta : float
        TBG power parameter (only the peaks depend on it).
    workers : int
        Threads of the compiled kernel; processes of the numpy engine (used there only for
        more than ``8 * CHUNK`` runs).
    progress : callable, optional
        Called as ``progress(done, total)`` as the runs complete.
    engine : {"auto", "kernel", "numpy"}
        ``"kernel"``: the compiled kernel (needs numba); ``"numpy"``: the numpy engine;
        ``"auto"``: the kernel if numba is installed and either the kernel already ran in this
        process or the call has at least :data:`AUTO_MIN_RUNS` runs, else numpy. Both give the
        same numbers.

    Returns
    -------
    ReducedRuns
    """
    beta = open_unit(beta, "beta")
    psi0 = np.ascontiguousarray(psi0, dtype=np.float64).ravel()
    a0 = np.ascontiguousarray(alpha0, dtype=np.float64).ravel()
    if psi0.shape != a0.shape:
        raise TBGInputError(f"psi0 and alpha0 differ in shape: {psi0.shape} vs {a0.shape}")
    for name, arr in (("psi0", psi0), ("alpha0", a0)):
        if not np.all(np.isfinite(arr)):
            raise TBGInputError(f"{name} must be finite, got {arr[~np.isfinite(arr)][0]!r}")
    workers = _workers(workers)
    if choose_engine(engine, psi0.size) == "kernel":
        return _integrate_compiled(psi0, a0, beta, workers, progress)
    bounds = [(i, min(i + CHUNK, psi0.size)) for i in range(0, psi0.size, CHUNK)] or [(0, 0)]
    jobs = [(psi0[i:j], a0[i:j], beta) for i, j in bounds]
    parts: list[ReducedRuns] = []
    if workers > 1 and psi0.size > 8 * CHUNK:
        with ProcessPoolExecutor(max_workers=workers, initializer=worker_initializer) as pool:
            for part in pool.map(_integrate_job, jobs, chunksize=4):
                parts.append(part)
                if progress:
                    progress(min(len(parts) * CHUNK, psi0.size), psi0.size)
    else:
        for job in jobs:
            parts.append(_integrate_job(job))
            if progress:
                progress(min(len(parts) * CHUNK, psi0.size), psi0.size)
    return ReducedRuns(
        *(np.concatenate([getattr(p, f) for p in parts]) for f in ReducedRuns.__dataclass_fields__)
    )


def _workers(workers: int) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise TBGInputError(f"workers must be an integer >= 1, got {workers!r}")
    return workers


def grid_table(beta: float) -> FloatArray:
    """The functions of ``s`` alone on the grid, rows as :mod:`._kernel` names them (``T_*``).

    Each entry is computed exactly as :func:`_integrate_chunk` computes it.
    """
    from . import _kernel as K

    s = s_grid()
    n = s.size
    tab = np.zeros((K.N_TAB, n))
    tab[K.T_H, :-1] = s[1:] - s[:-1]
    ex = np.exp(s)
    tab[K.T_E0] = ex
    tab[K.T_EM, :-1] = np.exp(0.5 * (s[1:] + s[:-1]))
    bell, g, shape = profile(s, beta)
    tab[K.T_NB] = -bell
    tab[K.T_G] = g
    tab[K.T_SH] = shape
    tab[K.T_EMS] = np.exp(-s)
    w = np.linspace(0.0, 1.0, N_NEAR + 1)
    tab[K.T_WF, : N_NEAR + 1] = -2.0 * S_NEAR * w
    tab[K.T_DE, :-1] = np.diff(-ex)
    tab[K.T_HW, 0] = w[1] - w[0]
    return tab


def _kernel_inputs(
    psi0: FloatArray, beta: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, int]:
    """``(u0, cs, |cos psi0|, grid table, accel mode)`` for :func:`._kernel.run_chunk` (what
    :func:`._kernel.integrate_many` computes per work item with :func:`._kernel.branch`)."""
    cos0 = np.cos(psi0)
    cs = np.where(cos0 > B1_TIE_TOL, 1.0, -1.0)  # the documented tie: b1 = 0 drives forward
    return np.sin(psi0), cs, np.abs(cos0), grid_table(beta), _accel_mode(beta)


def _accel_mode(beta: float) -> int:
    """The kernel's ``accel_mode``: 0 for ``beta < 1/2``, 2 at ``1/2``, 1 above."""
    return 0 if beta < 0.5 else (2 if beta == 0.5 else 1)


def _reduced_from_kernel(
    out: FloatArray, cusps: NDArrayInt, u0: FloatArray, cs: FloatArray
) -> ReducedRuns:
    from . import _kernel as K

    u_end = out[K.O_U]
    psi_end = np.where(cs > 0, np.arcsin(u_end), np.pi - np.arcsin(u_end))
    psi_start = np.where(cs > 0, np.arcsin(u0), np.pi - np.arcsin(u0))
    return ReducedRuns(
        dpsi=psi_end - psi_start,
        peak_v=out[K.O_V],
        peak_omega=out[K.O_W],
        peak_accel=out[K.O_A],
        path_length=out[K.O_LEN],
        min_abs_b1=out[K.O_B1],
        cusps=cusps,
    )


def _integrate_compiled(
    psi0: FloatArray,
    a0: FloatArray,
    beta: float,
    workers: int,
    progress: Callable[[int, int], None] | None,
) -> ReducedRuns:
    from . import _kernel as K

    tab, mode = grid_table(beta), _accel_mode(beta)
    n = psi0.size
    out = np.empty((6, n))
    cusps = np.zeros(n, dtype=np.int64)
    step = PROGRESS_SLICE if progress else max(n, 1)
    with K.threads(workers):
        for i in range(0, n, step):
            j = min(i + step, n)
            K.integrate_many(
                psi0[i:j], a0[i:j], tab, N_NEAR, mode, SINGULAR_DENSITY, out[:, i:j], cusps[i:j]
            )
            K.state["compiled_ran"] = K.HAVE_NUMBA
            if progress:
                progress(j, n)
    return ReducedRuns(
        dpsi=out[K.O_DPSI],
        peak_v=out[K.O_V],
        peak_omega=out[K.O_W],
        peak_accel=out[K.O_A],
        path_length=out[K.O_LEN],
        min_abs_b1=out[K.O_B1],
        cusps=cusps,
    )


#: Block width of :func:`integrate_interpreted` (the compiled kernel's is ``_kernel.BLOCK``;
#: the width only groups the runs, every run's numbers are the same).
INTERPRETED_BLOCK = 4


def integrate_interpreted(psi0: ArrayLike, alpha0: ArrayLike, beta: float) -> ReducedRuns:
    """The kernel's own source run by the Python interpreter (no numba): for a few runs.

    The same functions the compiler translates (blocks of :data:`INTERPRETED_BLOCK` runs);
    the tests hold both against the numpy engine.
    """
    from . import _kernel as K

    beta = open_unit(beta, "beta")
    psi = np.ascontiguousarray(psi0, dtype=np.float64).ravel()
    a0 = np.ascontiguousarray(alpha0, dtype=np.float64).ravel()
    u0, cs, absc0, tab, mode = _kernel_inputs(psi, beta)
    out = np.empty((6, psi.size))
    cusps = np.zeros(psi.size, dtype=np.int64)
    with np.errstate(all="ignore"):  # numpy scalars: 1/0 = inf as in the compiled code
        K.python_source(K.run_chunk, BLOCK=INTERPRETED_BLOCK)(
            0, psi.size, u0, cs, absc0, a0, tab, N_NEAR, mode, SINGULAR_DENSITY, out, cusps
        )
    return _reduced_from_kernel(out, cusps, u0, cs)


def _integrate_job(job: tuple[FloatArray, FloatArray, float]) -> ReducedRuns:
    return _integrate_chunk(*job)


def _integrate_chunk(psi0: FloatArray, a0: FloatArray, beta: float) -> ReducedRuns:
    # b1 = cos(psi0) = 0 up to rounding is the documented tie: drive forward (b1 < 0)
    cs = np.where(np.cos(psi0) > B1_TIE_TOL, 1.0, -1.0)
    u = np.sin(psi0)
    s = s_grid()

    n = s.size
    us = np.empty((n, u.size))
    us[0] = u
    touched = np.zeros(u.size, dtype=np.int64)
    ex = np.exp(s)
    ex_mid = np.exp(0.5 * (s[1:] + s[:-1]))
    coef = a0 * cs  # du/ds = u + alpha0 e^s cs sqrt(1 - u^2)

    def rate(e: float, uk: FloatArray) -> FloatArray:
        return reduced_rate(uk, coef * e)

    for k in range(n - 1):
        h = s[k + 1] - s[k]
        k1 = rate(ex[k], u)
        k2 = rate(ex_mid[k], u + (0.5 * h) * k1)
        k3 = rate(ex_mid[k], u + (0.5 * h) * k2)
        k4 = rate(ex[k + 1], u + h * k3)
        k2 += k3
        k2 *= 2.0
        k1 += k2
        k1 += k4
        u = u + (h / 6.0) * k1
        over = np.abs(u) >= 1.0
        if over.any():
            touched += over
            u = np.clip(u, -1.0, 1.0)
        us[k + 1] = u
    es = ex[:, None]
    abs_c = np.sqrt(np.maximum(1.0 - us * us, 0.0))
    with np.errstate(divide="ignore"):  # 1/0 only at a singular start (row 0, replaced)
        inv = 1.0 / abs_c  # the one division per grid point, shared below
    vhat, what, ahat = _observe(s, us, cs * inv, a0, beta)
    vhat[0] = 0.0  # xi' = 0 at t = 0: v(0) = 0 and omega(0) = 0, also for a singular start
    what[0] = 0.0
    # dv/dt at t = 0 is 0/0 on the grid: its limit is 0 for beta > 1/2, infinite for beta < 1/2
    # and finite at beta = 1/2, where the first interior points are extrapolated (linear in w)
    ahat[0] = 2.0 * ahat[1] - ahat[2] if beta == 0.5 else 0.0
    finite = np.isfinite(ahat)
    peak_accel = _peak(np.where(finite, np.abs(ahat), 0.0))
    if beta < 0.5:
        peak_accel = np.full(u.size, math.inf)
    # path length int e^s / |cos psi| ds, Simpson in w on the near grid (smooth there even
    # for a singular start, whose integrand ~ 1/sqrt(-s)), trapezoid on the far grid
    w = np.linspace(0.0, 1.0, N_NEAR + 1)
    with np.errstate(invalid="ignore"):
        dens = es[: N_NEAR + 1] * inv[: N_NEAR + 1] * (-2.0 * S_NEAR * w)[:, None]
    dens[0] = np.where(abs_c[0] > 0.0, 0.0, _singular_density(a0))
    near = _simpson(dens, w[1] - w[0])
    # long steps: e^s integrated exactly over each, times the mean of 1/|cos psi|
    far_inv = inv[N_NEAR:]
    far = np.sum(np.diff(-es[N_NEAR:], axis=0) * 0.5 * (far_inv[1:] + far_inv[:-1]), axis=0)
    psi_end = np.where(cs > 0, np.arcsin(us[-1]), np.pi - np.arcsin(us[-1]))
    psi_start = np.where(cs > 0, np.arcsin(us[0]), np.pi - np.arcsin(us[0]))
    return ReducedRuns(
        dpsi=psi_end - psi_start,
        peak_v=_peak(vhat),
        peak_omega=_peak(what),
        peak_accel=peak_accel,
        path_length=near + far,
        min_abs_b1=np.minimum(np.min(abs_c, axis=0), np.abs(np.cos(psi0))),
        cusps=touched,
    )


def _observe(
    s: FloatArray, us: FloatArray, ic: FloatArray, a0: FloatArray, beta: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``|v| tf/r0``, ``|omega| tf``, ``(dv/dt) tf^2/r0`` on the grid ``s`` (rows) for the runs
    (columns) with ``u = sin psi`` = ``us`` and ``ic = 1/cos psi``.

    :func:`tbgcontrol.law.reduced_rates` with its two divisions by ``cos psi`` replaced by
    products with ``ic``, in the order of :func:`._kernel.observe` (the same bits). Row 0
    (``s = 0``) is inf or NaN: the caller sets it.
    """
    bell, g, shape = profile(s, beta)
    nb, g, shape = (-bell)[:, None], g[:, None], shape[:, None]
    ems = np.exp(-s)[:, None]
    with np.errstate(invalid="ignore", over="ignore"):
        tan = us * ic
        v = nb * ic
        w = nb * (a0 + 2.0 * tan * ems)
        turn = a0 * np.exp(s)[:, None] + tan  # d psi/ds
        acc = g * v * (shape + tan * turn)
    return np.abs(v), np.abs(w), acc


def _singular_density(a0: FloatArray) -> FloatArray:
    """Limit of e^s/|cos psi| * 12 w at w = 0 for a start with cos(psi0) = 0.

    There ``1 - u^2 ~ -2 s`` so ``|cos psi| ~ sqrt(12) w`` and the density tends to
    ``12 / sqrt(12) = sqrt(12)`` (the alpha0 term is of higher order).
    """
    return np.full(a0.shape, math.sqrt(-2.0 * S_NEAR))


def _simpson(f: FloatArray, h: float) -> FloatArray:
    n = f.shape[0] - 1
    if n % 2:
        raise ValueError("Simpson needs an even number of intervals")
    return np.asarray(
        h / 3.0 * (f[0] + f[-1] + 4.0 * f[1:-1:2].sum(axis=0) + 2.0 * f[2:-1:2].sum(axis=0)),
        dtype=np.float64,
    )


@dataclass
class BatchResult:
    """Per-start results of :func:`simulate_batch` (arrays of shape (N,) or (N, 3)).

    ``final_pose`` is the pose at ``tf`` (world frame, heading continuous from the start;
    where the start or goal heading exceeds :data:`HEADING_REDUCE` rad, the goal heading plus
    the run's turn, as a direction); ``peak_v`` in m/s, ``peak_omega`` in rad/s,
    ``peak_accel`` in m/s^2, ``path_length`` in m. ``min_abs_b1`` is NaN for a start at the
    goal position: ``b1`` is undefined there (the run is a turn on the spot, ``v = 0``).
    """

    start: FloatArray
    final_pose: FloatArray
    peak_v: FloatArray
    peak_omega: FloatArray
    peak_accel: FloatArray
    path_length: FloatArray
    min_abs_b1: FloatArray
    cusps: NDArrayInt


#: Headings (start or goal, rad) beyond this are used as directions: the start heading is
#: reduced relative to the goal's with ``atan2(sin, cos)`` (libm reduces exactly), and the final
#: heading is the goal's plus the run's turn. Below it ``theta_f`` is continuous from
#: ``theta0`` (a float of 1e6 rad still resolves 1e-10 rad; one of 1e17 rad only 16 rad).
HEADING_REDUCE = 1e6


def _goal_frame_starts(p: FloatArray, g: FloatArray) -> FloatArray:
    """Starts ``(N, 3)`` in the goal frame; a huge heading is reduced as a direction first.

    ``theta0 - goal_theta`` is kept as it is where both are within :data:`HEADING_REDUCE`
    (the heading column stays continuous from the start); otherwise it is replaced by the
    angle from the goal heading to the start heading in ``[-pi, pi]``, computed from their
    sines and cosines (exact for any finite floats, where a difference or ``fmod`` of 1e17
    is not).
    """
    th = p[:, 2]
    big = np.abs(th) > HEADING_REDUCE
    if abs(g[2]) > HEADING_REDUCE:
        big[:] = True
    if not big.any():
        return to_goal_frame(p, g)
    flat = p.copy()
    flat[:, 2] = g[2]  # the headings are set below, without a difference of huge numbers
    q = to_goal_frame(flat, g)
    q[~big, 2] = th[~big] - g[2]
    tb = th[big]
    c, s = np.cos(tb), np.sin(tb)
    cg, sg = math.cos(g[2]), math.sin(g[2])
    q[big, 2] = np.arctan2(s * cg - c * sg, c * cg + s * sg)
    return q


def simulate_batch(
    starts: ArrayLike,
    goal: ArrayLike = (0.0, 0.0, 0.0),
    tf: float = 1.0,
    beta: float = 0.75,
    workers: int = 1,
    engine: Engine = "auto",
) -> BatchResult:
    """Run law (19) from every start to ``tf``, vectorized; the final poses and per-run peaks.

    Parameters
    ----------
    starts : array_like, shape (N, 3)
        Start poses (m, m, rad), world frame.
    goal : array_like, shape (3,)
        Goal pose, world frame.
    tf : float
        Arrival time, s.
    beta : float
        TBG power parameter.
    workers : int
        Threads (compiled kernel) or processes (numpy engine), see :func:`integrate_reduced`.
    engine : {"auto", "kernel", "numpy"}
        See :func:`integrate_reduced`.

    Returns
    -------
    BatchResult
    """
    p = pose_rows(starts, "starts")
    g = single_pose(goal, "goal")
    tf = positive_float(tf, "tf")
    if choose_engine(engine, p.shape[0]) == "kernel":
        compiled = _simulate_compiled(p, g, tf, open_unit(beta, "beta"), _workers(workers))
        if compiled is not None:
            return compiled
    q = _goal_frame_starts(p, g)
    r0, phi0, psi0, a0 = reduced_start(q)
    red = integrate_reduced(psi0, a0, beta, workers=workers, engine=engine)
    xi_end = math.exp(S_END)
    at_goal = r0 == 0.0
    # at the goal position: a turn on the spot, theta = theta0 - alpha0 (1 - xi)
    turn = np.where(at_goal, -a0 * (1.0 - xi_end), 2.0 * red.dpsi + a0 * (1.0 - xi_end))
    phi_f = phi0 + red.dpsi + a0 * (1.0 - xi_end)
    r_f = r0 * xi_end
    qf = np.stack([r_f * np.cos(phi_f), r_f * np.sin(phi_f), q[:, 2] + turn], axis=-1)
    final = from_goal_frame(qf, g)
    bell_peak = beta_constant(beta) * 4.0**-beta
    peak_omega = np.where(at_goal, np.abs(a0) * bell_peak / tf, red.peak_omega / tf)
    # inf (beta < 1/2) times r0 = 0 at the goal: set to 0; a start too far out overflows
    # to inf (the caller says what it makes of it)
    with np.errstate(invalid="ignore", over="ignore"):
        peak_accel = np.where(at_goal, 0.0, red.peak_accel * r0 / tf**2)
        peak_v = np.where(at_goal, 0.0, red.peak_v * r0 / tf)
    return BatchResult(
        start=p,
        final_pose=final,
        peak_v=peak_v,
        peak_omega=peak_omega,
        peak_accel=peak_accel,
        path_length=red.path_length * r0,
        min_abs_b1=np.where(at_goal, np.nan, red.min_abs_b1),
        cusps=np.where(at_goal, 0, red.cusps),
    )


def _simulate_compiled(
    p: FloatArray,
    g: FloatArray,
    tf: float,
    beta: float,
    workers: int,
    many: Callable[..., int] | None = None,
) -> BatchResult | None:
    """:func:`simulate_batch` on the compiled kernel, start to final pose in one pass
    (:func:`._kernel.simulate_many`, the operations of the numpy path above in its order);
    ``None`` if a goal-frame pose overflows (the numpy path then reports it). ``many``
    replaces ``simulate_many`` (the tests pass its interpreted source)."""
    from . import _kernel as K

    many = many or K.simulate_many

    n = p.shape[0]
    final = np.empty((n, 3))
    res = np.empty((5, n))
    cusps = np.empty(n, dtype=np.int64)
    consts = np.array(
        [math.exp(S_END), beta_constant(beta) * 4.0**-beta, tf, tf**2, HEADING_REDUCE]
    )
    with K.threads(workers):
        bad = many(
            np.ascontiguousarray(p), g, grid_table(beta), N_NEAR, _accel_mode(beta),
            SINGULAR_DENSITY, consts, final, res, cusps,
        )  # fmt: skip
    K.state["compiled_ran"] = K.HAVE_NUMBA
    if bad:
        return None
    return BatchResult(
        start=p,
        final_pose=final,
        peak_v=res[0],
        peak_omega=res[1],
        peak_accel=res[2],
        path_length=res[3],
        min_abs_b1=res[4],
        cusps=cusps,
    )
