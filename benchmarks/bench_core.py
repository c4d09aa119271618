"""Core speed: one simulate() run, one controller call, plan(); each beside a yardstick timed in
the same run that does not call tbgcontrol (a hand-written law (19) with the math module)."""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.special import betainc, betaincinv, gamma

from tbgcontrol import TBGController, plan, simulate


def best_of(fn: Callable[[], object], repeat: int = 5, number: int = 1) -> float:
    """Median wall time (s) per call of ``number`` calls, over ``repeat`` rounds."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times)


def law19_math(
    t: float, x: float, y: float, th: float, tf: float, beta: float
) -> tuple[float, float]:
    """Law (19) written by hand: the TBG from scipy's betaincinv, the law with the math module."""
    if t <= 0.0 or t >= tf:
        return 0.0, 0.0
    a = 1.0 - beta
    xi = float(betaincinv(a, a, 1.0 - t / tf))
    g = -(gamma(a) ** 2 / gamma(2 * a) / tf) * xi ** (beta - 1.0) * (1.0 - xi) ** beta
    r = math.hypot(x, y)
    if r == 0.0:
        return 0.0, g * th
    b1 = (x * math.cos(th) + y * math.sin(th)) / r
    q = (y * math.cos(th) - x * math.sin(th)) / r
    alpha = math.remainder(th - 2.0 * math.atan2(y, x), 2.0 * math.pi)
    return r * g / b1, g * (alpha - 2.0 * q / b1)


def yardstick_run(start: tuple[float, float, float], tf: float, beta: float) -> np.ndarray:
    """A hand-written solve_ivp RK45 (rtol 1e-8) of law (19) in t, 1000 output rows to tf."""

    def rhs(t: float, p: np.ndarray) -> list[float]:
        v, w = law19_math(t, p[0], p[1], p[2], tf, beta)
        return [v * math.cos(p[2]), v * math.sin(p[2]), w]

    t_eval = np.linspace(0.0, tf, 1001)
    sol = solve_ivp(rhs, (0.0, tf), start, method="RK45", rtol=1e-8, atol=1e-10, t_eval=t_eval)
    return np.asarray(sol.y[:, -1])


def polar_math(x: float, y: float, th: float) -> tuple[float, float]:
    """The yardstick step: the Astolfi polar law written with the math module only."""
    rho = math.hypot(x, y)
    alpha = math.remainder(math.atan2(-y, -x) - th, 2 * math.pi)
    b = math.remainder(-th - alpha, 2 * math.pi)
    return 3.0 * rho, 8.0 * alpha - 3.0 * b


def rows(quick: bool = False) -> list[dict[str, Any]]:
    """The core rows of docs/benchmarks.md."""
    out: list[dict[str, Any]] = []
    tf, beta, start, goal = 2.0, 0.75, (4.0, -1.0, 2.0), (1.0, 2.0, 0.5)
    ctrl = TBGController(tf=tf, beta=beta, goal=goal)
    local = tuple(
        float(c)
        for c in (
            math.cos(goal[2]) * (start[0] - goal[0]) + math.sin(goal[2]) * (start[1] - goal[1]),
            -math.sin(goal[2]) * (start[0] - goal[0]) + math.cos(goal[2]) * (start[1] - goal[1]),
            start[2] - goal[2],
        )
    )
    rep = 3 if quick else 7
    t_sim = best_of(lambda: simulate(ctrl, start), repeat=rep)
    run = simulate(ctrl, start)
    err = run.pose_error()
    t_yard = best_of(lambda: yardstick_run(local, tf, beta), repeat=max(2, rep // 2))
    fin = yardstick_run(local, tf, beta)
    err_y = math.hypot(fin[0], fin[1])
    head_y = abs(math.remainder(fin[2], 2 * math.pi))
    out.append(
        dict(
            name=f"simulate() of law (19) to tf, {run.t.size} rows "
            f"(error at tf {err[0]:.0e} m, {err[1]:.0e} rad)",
            value=t_sim * 1e3,
            unit="ms",
            yardstick=f"hand-written solve_ivp RK45 rtol 1e-8, 1001 rows "
            f"(error at tf {err_y:.0e} m, {head_y:.0e} rad)",
            yardstick_value=t_yard * 1e3,
            ratio=t_sim / t_yard,
            target="<= 5 ms and <= 0.5 x yardstick",
            note="",
        )
    )
    n = 5000 if quick else 50000
    pose = (2.0, 1.5, -0.5)
    t_one = statistics.median(best_of(lambda: ctrl(1.3, pose), 1, n) for _ in range(rep))
    t_pol = statistics.median(best_of(lambda: polar_math(*pose), 1, n) for _ in range(rep))
    out.append(
        dict(
            name="TBGController called with one pose",
            value=t_one * 1e6,
            unit="us",
            yardstick="the polar law written with the math module",
            yardstick_value=t_pol * 1e6,
            ratio=t_one / t_pol,
            target="<= 10 us",
            note="",
        )
    )
    pstart = (3.0, 4.0, 2.0)
    t_plan = best_of(lambda: plan(pstart, beta=beta, v_max=1.0, omega_max=2.0), repeat=rep)
    out.append(
        dict(
            name="plan() without an atlas (v_max, omega_max)",
            value=t_plan * 1e3,
            unit="ms",
            yardstick="the hand-written solve_ivp RK45 run above (peaks read off its rows)",
            yardstick_value=t_yard * 1e3,
            ratio=t_plan / t_yard,
            target="<= 2 ms",
            note="",
        )
    )
    _ = betainc  # the yardstick's TBG is betaincinv alone
    return out


def sampled_table(quick: bool = False) -> str:
    """Worst and median final errors of both sampled laws at 10/20/50/100 samples per tf."""
    rng = np.random.default_rng(2)
    starts = []
    while len(starts) < (30 if quick else 200):
        r0, phi, psi = (
            rng.uniform(0.5, 20),
            rng.uniform(-math.pi, math.pi),
            rng.uniform(-math.pi, math.pi),
        )
        if abs(math.cos(psi)) >= 0.05:
            starts.append((r0 * math.cos(phi), r0 * math.sin(phi), phi + psi))
    lines = [
        "| law | samples per tf | worst pos / r0 | median pos / r0 | worst heading [rad] | "
        "median heading [rad] |",
        "|---|---|---|---|---|---|",
    ]
    tf, beta = 5.0, 0.75
    ctrl = TBGController(tf=tf, beta=beta)
    for law in ("exact", "naive"):
        for per in (10, 20, 50, 100):
            pos, head = [], []
            for s in starts:
                run = simulate(ctrl, s, rate=per / tf, sampled_law=law)
                p, h = run.pose_error()
                pos.append(p / math.hypot(s[0], s[1]))
                head.append(h)
            lines.append(
                f"| {law} | {per} | {max(pos):.1e} | {statistics.median(pos):.1e} | "
                f"{max(head):.1e} | {statistics.median(head):.1e} |"
            )
    return "\n".join(lines)


def tables(quick: bool = False) -> list[str]:
    """Further sections of docs/benchmarks.md."""
    return [
        "## Sampled-data TBG law against holding law (19)\n\n"
        f"{30 if quick else 200} random starts, |b1| >= 0.05, tf = 5 s, beta = 0.75.\n\n"
        + sampled_table(quick)
    ]
