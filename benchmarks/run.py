"""Benchmarks, each beside a baseline measured in the same run; prints a table of ratios.

Run: python benchmarks/run.py
Timing never enters the pass/fail tests.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable

import numpy as np

from tbgcontrol import TBGController, TimeBaseGenerator, simulate


def best_of(fn: Callable[[], object], repeat: int = 5, number: int = 1) -> float:
    """Median wall time (s) of ``number`` calls, over ``repeat`` rounds, per call."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times)


def polar_math(x: float, y: float, th: float) -> tuple[float, float]:
    """The yardstick step: the polar law written with the math module only."""
    rho = math.hypot(x, y)
    alpha = math.remainder(math.atan2(-y, -x) - th, 2 * math.pi)
    beta = math.remainder(-th - alpha, 2 * math.pi)
    return 3.0 * rho, 8.0 * alpha - 3.0 * beta


def rk4_tbg(ctrl: TBGController, start: np.ndarray, n: int) -> np.ndarray:
    """What a user writes first: fixed-step RK4 of law (19) in t, n steps to tf."""
    tf = ctrl.tbg.tf
    h = tf / n
    y = start.astype(float)

    def f(t: float, p: np.ndarray) -> np.ndarray:
        v, w = ctrl(t, p)
        return np.array([v * math.cos(p[2]), v * math.sin(p[2]), w])

    for k in range(n):
        t = k * h
        k1 = f(t, y)
        k2 = f(t + h / 2, y + h / 2 * k1)
        k3 = f(t + h / 2, y + h / 2 * k2)
        k4 = f(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def rk4_batch(starts: np.ndarray, tf: float, beta: float, n: int) -> np.ndarray:
    """The yardstick a user writes first for many starts: fixed-step numpy RK4 of law (19) in t."""
    ctrl = TBGController(TimeBaseGenerator(tf, beta))
    h = tf / n
    y = starts.copy()

    def f(t: float, p: np.ndarray) -> np.ndarray:
        v, w = ctrl.law(np.asarray(t), p)
        return np.stack([v * np.cos(p[:, 2]), v * np.sin(p[:, 2]), w], axis=-1)

    for k in range(n):
        t = k * h
        k1 = f(t, y)
        k2 = f(t + h / 2, y + h / 2 * k1)
        k3 = f(t + h / 2, y + h / 2 * k2)
        k4 = f(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def control_one_run(start: np.ndarray, tf: float, beta: float) -> tuple[float, np.ndarray]:
    """python-control's input_output_response for one run of the same closed loop."""
    import control as ct

    ctrl = TBGController(TimeBaseGenerator(tf, beta))

    def updfcn(t: float, x: np.ndarray, u: np.ndarray, params: dict) -> np.ndarray:
        v, w = ctrl(min(t, tf), x)
        return np.array([v * math.cos(x[2]), v * math.sin(x[2]), w])

    sys_ = ct.nlsys(updfcn, None, states=3, inputs=0, outputs=3, name="tbg")
    t = np.linspace(0, tf, 1001)
    t0 = time.perf_counter()
    try:
        resp = ct.input_output_response(
            sys_,
            t,
            0,
            start,
            solve_ivp_method="RK45",
            solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12},
        )
    except RuntimeError:  # the gain xi'/xi blows up at tf: solve_ivp gives up there
        return time.perf_counter() - t0, np.full(3, np.nan)
    return time.perf_counter() - t0, resp.states[:, -1]


def batch_rows() -> list[tuple[str, str, str, str, float]]:
    """Batch throughput and atlas time, each against its yardstick."""
    from tbgcontrol.analysis.atlas import compute_atlas
    from tbgcontrol.analysis.batch import simulate_batch

    rows = []
    rng = np.random.default_rng(0)
    n = 200_000
    starts = np.column_stack(
        [rng.uniform(-10, 10, n), rng.uniform(-10, 10, n), rng.uniform(-math.pi, math.pi, n)]
    )
    tf, beta = 1.0, 0.75
    t_b = best_of(lambda: simulate_batch(starts, (0, 0, 0), tf, beta, workers=2), repeat=3)
    res = simulate_batch(starts, (0, 0, 0), tf, beta, workers=2)
    r0 = np.hypot(starts[:, 0], starts[:, 1])
    pos = np.hypot(res.final_pose[:, 0], res.final_pose[:, 1]) / r0
    head = np.abs(np.remainder(res.final_pose[:, 2] + math.pi, 2 * math.pi) - math.pi)
    sub = starts[:20_000]
    steps = 1000
    t_rk = best_of(lambda: rk4_batch(sub, tf, beta, steps), repeat=1)
    fin = rk4_batch(sub, tf, beta, steps)
    pos_rk = np.hypot(fin[:, 0], fin[:, 1]) / r0[:20_000]
    head_rk = np.abs(np.remainder(fin[:, 2] + math.pi, 2 * math.pi) - math.pi)
    rate_b, rate_rk = n / t_b, sub.shape[0] / t_rk
    rows.append(
        (
            f"batch engine, runs/s (worst err {pos.max():.0e} r0, {head.max():.0e} rad)",
            f"{rate_b:,.0f}",
            f"numpy RK4 in t, {steps} steps (worst err {pos_rk.max():.0e} r0,"
            f" {head_rk.max():.1e} rad)",
            f"{rate_rk:,.0f}",
            rate_b / rate_rk,
        )
    )
    try:
        t_ct, x_ct = control_one_run(np.array([3.0, 4.0, 2.0]), tf, beta)
        err_ct = math.hypot(x_ct[0], x_ct[1])
        what = "failed near tf: step size" if math.isnan(err_ct) else f"err {err_ct:.0e} m"
        rows.append(
            (
                "batch engine, time per run",
                f"{1e6 / rate_b:.1f} us",
                f"python-control input_output_response, 1 run ({what})",
                f"{t_ct * 1e3:.0f} ms",
                (1 / rate_b) / t_ct,
            )
        )
    except ImportError:
        rows.append(
            (
                "batch engine, time per run",
                f"{1e6 / rate_b:.1f} us",
                "python-control (not installed: pip install control)",
                "-",
                math.nan,
            )
        )
    t_at = best_of(lambda: compute_atlas(0.75, 256, workers=2), repeat=3)
    rows.append(("atlas 256 x 256, one beta", f"{t_at:.2f} s", "target", "3 s", t_at / 3.0))
    return rows


def loop_rows() -> list[tuple[str, str, str, str, float]]:
    """Robot-loop command() latency, and the sampled-data error table."""
    from tbgcontrol import TBGRobotController

    loop = TBGRobotController(5.0, 0.75)
    pose = (2.0, 1.5, -0.5)
    loop.start(0.0, pose)
    n = 50_000
    samples = [best_of(lambda: loop.command(2.3, pose), repeat=1, number=n) for _ in range(7)]
    polar = [best_of(lambda: polar_math(*pose), repeat=1, number=n) for _ in range(7)]
    t_c, t_p = statistics.median(samples), statistics.median(polar)
    m = 2000
    t_s = best_of(lambda: loop.sample_command(2.3, pose, 0.02), repeat=5, number=m)
    return [
        (
            "robot loop command(), one tick (median)",
            f"{t_c * 1e6:.2f} us",
            "math-module polar law",
            f"{t_p * 1e6:.2f} us",
            t_c / t_p,
        ),
        (
            "robot loop sample_command(), one tick",
            f"{t_s * 1e6:.1f} us",
            "command() (law (19))",
            f"{t_c * 1e6:.2f} us",
            t_s / t_c,
        ),
    ]


def plan_rows() -> list[tuple[str, str, str, str, float]]:
    """plan(): reduced-coordinate peaks against a full simulation; atlas look-up against both."""
    from tbgcontrol.analysis.atlas import compute_atlas
    from tbgcontrol.robot.planning import plan

    start, beta = (3.0, 4.0, 2.0), 0.75
    ctrl = TBGController(TimeBaseGenerator(1.0, beta))
    t_grid = np.linspace(0.0, 1.0, 20001)

    def by_simulation() -> float:
        run = simulate(ctrl, start, t_eval=t_grid)
        return float(np.abs(run.v).max())

    t_plan = best_of(lambda: plan(start, beta=beta, v_max=1.0, omega_max=2.0), repeat=5)
    t_sim = best_of(by_simulation, repeat=3)
    atlas = compute_atlas(beta, 256)
    n = 200
    t_look = (
        best_of(
            lambda: [
                plan(start, beta=beta, v_max=1.0, omega_max=2.0, atlas=atlas) for _ in range(n)
            ],
            repeat=3,
        )
        / n
    )
    return [
        (
            "plan(): peaks in reduced coordinates",
            f"{t_plan * 1e3:.1f} ms",
            "peaks from a simulate() run on 20001 points",
            f"{t_sim * 1e3:.0f} ms",
            t_plan / t_sim,
        ),
        (
            "plan(atlas=...): table look-up",
            f"{t_look * 1e6:.0f} us",
            "plan() integrating",
            f"{t_plan * 1e3:.1f} ms",
            t_look / t_plan,
        ),
    ]


def sampled_table() -> str:
    """Worst and median final errors of both sampled laws at 10/20/50/100 samples per tf."""
    from tbgcontrol import simulate as sim

    rng = np.random.default_rng(2)
    starts = []
    while len(starts) < 200:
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
    ctrl = TBGController(TimeBaseGenerator(tf, beta))
    for law in ("exact", "naive"):
        for per in (10, 20, 50, 100):
            pos, head = [], []
            for s in starts:
                run = sim(ctrl, s, rate=per / tf, sampled_law=law)
                p, h = run.pose_error()
                pos.append(p / math.hypot(s[0], s[1]))
                head.append(h)
            lines.append(
                f"| {law} | {per} | {max(pos):.1e} | {statistics.median(pos):.1e} | "
                f"{max(head):.1e} | {statistics.median(head):.1e} |"
            )
    return "\n".join(lines)


def main() -> None:
    rows = loop_rows() + plan_rows()
    ctrl = TBGController(TimeBaseGenerator(5.0, 0.75))
    pose = (2.0, 1.5, -0.5)
    n = 20000
    t_tbg = best_of(lambda: ctrl(1.3, pose), number=n)
    t_polar = best_of(lambda: polar_math(*pose), number=n)
    rows.append(
        (
            "controller step, one pose",
            f"{t_tbg * 1e6:.1f} us",
            "math-module polar law",
            f"{t_polar * 1e6:.2f} us",
            t_tbg / t_polar,
        )
    )
    batch = np.random.default_rng(0).normal(size=(100_000, 3))
    t_batch = best_of(lambda: ctrl(1.3, batch), repeat=3)
    rows.append(
        (
            "controller step, 1e5 poses at once",
            f"{t_batch / 1e5 * 1e9:.0f} ns/pose",
            "one pose at a time",
            f"{t_tbg * 1e9:.0f} ns/pose",
            (t_batch / 1e5) / t_tbg,
        )
    )
    start = np.array([3.0, 4.0, 2.0])
    tb1 = TBGController(TimeBaseGenerator(1.0, 0.75))
    t_sim = best_of(lambda: simulate(tb1, start), repeat=3)
    err_sim = simulate(tb1, start).pose_error()
    for steps in (1000, 10000):
        t_rk = best_of(lambda s=steps: rk4_tbg(tb1, start, s), repeat=1)
        fin = rk4_tbg(tb1, start, steps)
        err_rk = math.hypot(fin[0], fin[1])
        head_rk = abs(math.remainder(fin[2], 2 * math.pi))
        rows.append(
            (
                f"single run to tf (pos err {err_sim[0]:.0e} m, heading {err_sim[1]:.0e})",
                f"{t_sim * 1e3:.0f} ms",
                f"RK4 in t, {steps} steps (pos err {err_rk:.0e} m, heading {head_rk:.0e})",
                f"{t_rk * 1e3:.0f} ms",
                t_sim / t_rk,
            )
        )
    rows += batch_rows()
    w = [max(len(str(r[i])) for r in rows) for i in range(4)]
    print(
        f"| {'measure':<{w[0]}} | {'time':<{w[1]}} | {'baseline':<{w[2]}} | "
        f"{'baseline time':<{w[3]}} | ratio |"
    )
    print(f"|{'-' * (w[0] + 2)}|{'-' * (w[1] + 2)}|{'-' * (w[2] + 2)}|{'-' * (w[3] + 2)}|-------|")
    for r in rows:
        print(
            f"| {r[0]:<{w[0]}} | {r[1]:<{w[1]}} | {r[2]:<{w[2]}} | {r[3]:<{w[3]}} | {r[4]:5.2f} |"
        )


def report() -> None:
    """Print both tables."""
    main()
    print()
    print(
        "Sampled-data TBG law against holding law (19) (200 random starts, |b1| >= 0.05, "
        "tf = 5 s, beta = 0.75):"
    )
    print()
    print(sampled_table())


if __name__ == "__main__":
    report()
