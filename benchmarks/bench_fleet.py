"""Fleet benchmark: 100 robots, plan (shortest common tf) + the certified clearance check.

Yardstick, timed in the same run and calling none of tbgcontrol: what one writes first for
the same answer, a fixed-step numpy RK4 of law (19) in t for all robots at once (1000 steps,
the TBG from scipy's closed form) and the pairwise distances on that grid.

Run alone: ``python benchmarks/bench_fleet.py``; ``benchmarks/run.py`` collects :func:`rows`.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.special import betaincinv, gammaln

from tbgcontrol import Limits, plan_fleet


def _best(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def fleet(n: int = 100, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A 10 x 10 grid of robots on the left re-forming as a ring on the right."""
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(n))
    gx, gy = np.meshgrid(np.arange(side) * 1.5, np.arange(side) * 1.5)
    starts = np.column_stack(
        [gx.ravel()[:n] - 20.0, gy.ravel()[:n] - 7.0, rng.uniform(-0.5, 0.5, n)]
    )
    ang = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    goals = np.column_stack([12.0 + 12.0 * np.cos(ang), 12.0 * np.sin(ang), ang + math.pi / 2])
    return starts, goals


def yardstick(starts: np.ndarray, goals: np.ndarray, tf: float, beta: float) -> float:
    """Fixed-step RK4 of law (19) in t, all robots at once, then the grid clearance."""
    steps = 1000
    h = tf / steps
    a = 1.0 - beta
    gamma = math.exp(2 * gammaln(a) - gammaln(2 * a)) / tf
    c, s = np.cos(goals[:, 2]), np.sin(goals[:, 2])

    def law(t: float, p: np.ndarray) -> np.ndarray:
        u = min(max(t / tf, 0.0), 1.0 - 1e-15)
        xi = 1.0 - float(betaincinv(a, a, u)) if u <= 0.5 else float(betaincinv(a, a, 1 - u))
        g = -gamma * xi ** (beta - 1.0) * (1.0 - xi) ** beta if xi > 0 else 0.0
        dx, dy = p[:, 0] - goals[:, 0], p[:, 1] - goals[:, 1]
        x, y, th = c * dx + s * dy, -s * dx + c * dy, p[:, 2] - goals[:, 2]
        r = np.hypot(x, y)
        safe = np.where(r > 0, r, 1.0)
        b1 = (x * np.cos(th) + y * np.sin(th)) / safe
        b1 = np.where(np.abs(b1) < 1e-4, np.where(b1 >= 0, 1e-4, -1e-4), b1)
        q = (y * np.cos(th) - x * np.sin(th)) / safe
        alpha = np.remainder(th - 2 * np.arctan2(y, x) + math.pi, 2 * math.pi) - math.pi
        v = r * g / b1
        w = g * (alpha - 2 * q / b1)
        return np.stack([v * np.cos(p[:, 2]), v * np.sin(p[:, 2]), w], axis=-1)

    p = starts.copy()
    xy = np.empty((steps + 1, len(p), 2))
    xy[0] = p[:, :2]
    for k in range(steps):
        t = k * h
        k1 = law(t, p)
        k2 = law(t + h / 2, p + h / 2 * k1)
        k3 = law(t + h / 2, p + h / 2 * k2)
        k4 = law(t + h, p + h * k3)
        p = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        xy[k + 1] = p[:, :2]
    ia, ib = np.triu_indices(len(p), 1)
    d = np.hypot(xy[:, ia, 0] - xy[:, ib, 0], xy[:, ia, 1] - xy[:, ib, 1])
    return float(d.min())


def rows(quick: bool) -> list[dict[str, Any]]:
    """One row: 100-robot plan + clearance, against the RK4 yardstick."""
    starts, goals = fleet(100)
    lim = Limits(v_max=1.0, omega_max=1.5, a_max=0.8)
    repeat = 1 if quick else 3
    fp = plan_fleet(starts, goals, 0.75, limits=lim, radius=0.3)  # warm-up (and the answer)
    ours = _best(lambda: plan_fleet(starts, goals, 0.75, limits=lim, radius=0.3), repeat)
    yard = _best(lambda: yardstick(starts, goals, fp.t_arrive, 0.75), 1)
    return [
        {
            "name": "fleet: 100 robots, plan + certified clearance (plan_fleet)",
            "value": ours,
            "unit": "s",
            "yardstick": "numpy RK4 of law (19) in t, 1000 steps, all robots + grid distances",
            "yardstick_value": yard,
            "ratio": ours / yard,
            "target": "<= 2 s",
            "note": (
                f"T = {fp.t_arrive:.4g} s, smallest distance {fp.clearance.smallest:.3g} m, "
                f"{len(fp.clearance.conflicts)} conflicts; "
                f"{'meets' if ours <= 2.0 else 'MISSES'} the 2 s target"
            ),
        }
    ]


if __name__ == "__main__":
    for row in rows(quick=False):
        print(
            f"{row['name']}: {row['value']:.3f} {row['unit']} vs {row['yardstick_value']:.3f} s "
            f"(ratio {row['ratio']:.3f}; target {row['target']}); {row['note']}"
        )
