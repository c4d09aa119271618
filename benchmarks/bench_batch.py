"""Batch engine, atlas and ``tbg batch`` / ``tbg atlas`` throughput, each beside a yardstick
timed in the same run.

Run alone: ``python benchmarks/bench_batch.py [--quick]``; ``benchmarks/run.py`` collects
:func:`rows`. Times are the best of a few repeats (the machine is shared: the best is the
least disturbed); the floor is measured in the same run as the kernel.

The per-core floor: the kernel's own count of square roots and divisions per run (from its
grid: one ``sqrt`` per grid point and three per RK4 step; one division per grid point after
the start, ``1/|cos psi|``, shared by ``tan psi``, ``v`` and the path length, and one per
parabola refinement of the three peaks) times the time numpy's vector ``sqrt`` and divide
take per element on in-cache arrays on this core, now. The other ~7 000 flops per run are not
counted, so the fraction is an upper bound of how far the kernel could still go.
"""

from __future__ import annotations

import compileall
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np
from scipy.special import betaincinv

import tbgcontrol
from tbgcontrol.analysis.atlas import compute_atlas
from tbgcontrol.analysis.batch import N_FAR, N_NEAR, integrate_reduced, simulate_batch


def best(fn: Callable[[], object], repeat: int = 3) -> float:
    """Best wall time (s) of ``repeat`` calls."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def best_cpu(fn: Callable[[], object], repeat: int = 3) -> float:
    """Best CPU time (s, all threads of the process) of ``repeat`` calls: for a one-thread
    figure on a loaded machine, where wall time also counts the other sessions' turns."""
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return min(times)


def op_counts() -> tuple[int, int]:
    """``(sqrt, div)`` per run of the kernel, from its grid (``n`` points, ``n - 1`` steps)."""
    n = N_NEAR + N_FAR + 1
    return n + 3 * (n - 1), (n - 1) + 3


def vector_op_times() -> tuple[float, float]:
    """numpy's vector sqrt and divide on this core, s per element (4096 in cache)."""
    b = np.random.default_rng(0).uniform(0.1, 1.0, 4096)
    o = np.empty_like(b)
    reps = 400
    t_sqrt = best(lambda: [np.sqrt(b, out=o) for _ in range(reps)], 7) / reps / b.size
    t_div = best(lambda: [np.divide(1.0, b, out=o) for _ in range(reps)], 7) / reps / b.size
    return t_sqrt, t_div


def rk4_world(starts: np.ndarray, tf: float, beta: float, steps: int) -> np.ndarray:
    """The yardstick: plain numpy RK4 in t of law (19) in world coordinates (goal at 0).

    ``xi(t)`` from ``I_xi(1-beta, 1-beta) = 1 - t/tf`` (scipy), ``g = xi'/xi``,
    ``v = r g / b1``, ``omega = -b2 v + alpha g``; no code of this project.
    """
    a = 1.0 - beta
    big_b = math.exp(2.0 * math.lgamma(a) - math.lgamma(2.0 * a))
    h = tf / steps

    def f(t: float, p: np.ndarray) -> np.ndarray:
        xi = float(betaincinv(a, a, 1.0 - min(t, tf * (1.0 - 1e-12)) / tf))
        g = -big_b / tf * xi ** (beta - 1.0) * (1.0 - xi) ** beta
        x, y, th = p[:, 0], p[:, 1], p[:, 2]
        r = np.hypot(x, y)
        c, s = np.cos(th), np.sin(th)
        b1 = (x * c + y * s) / r
        b2 = 2.0 * (y * c - x * s) / r**2
        alpha = np.remainder(th - 2.0 * np.arctan2(y, x) + math.pi, 2.0 * math.pi) - math.pi
        v = r * g / b1
        w = -b2 * v + alpha * g
        return np.stack([v * c, v * s, w], axis=-1)

    y = starts.copy()
    for k in range(steps):
        t = k * h
        k1 = f(t, y)
        k2 = f(t + h / 2, y + h / 2 * k1)
        k3 = f(t + h / 2, y + h / 2 * k2)
        k4 = f(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def _random_starts(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    p = np.column_stack(
        [rng.uniform(-10, 10, n), rng.uniform(-10, 10, n), rng.uniform(-math.pi, math.pi, n)]
    )
    k = n // 100  # 1% exactly singular: heading across the line to the goal
    p[:k, 2] = np.arctan2(p[:k, 1], p[:k, 0]) + math.pi / 2
    return p


def _errors(starts: np.ndarray, final: np.ndarray) -> tuple[float, float]:
    r0 = np.hypot(starts[:, 0], starts[:, 1])
    pos = np.hypot(final[:, 0], final[:, 1]) / r0
    head = np.abs(np.remainder(final[:, 2] + math.pi, 2 * math.pi) - math.pi)
    return float(np.nanmax(pos)), float(np.nanmax(head))


def _row(
    name: str, value: float, unit: str, yard: str, yard_value: float, target: str, note: str
) -> dict[str, object]:
    return {
        "name": name,
        "value": value,
        "unit": unit,
        "yardstick": yard,
        "yardstick_value": yard_value,
        "ratio": value / yard_value if yard_value else math.nan,
        "target": target,
        "note": note,
    }


def kernel_rows(quick: bool) -> list[dict[str, object]]:
    n = 100_000 if quick else 1_000_000
    starts = _random_starts(n)
    tf, beta = 1.0, 0.75
    simulate_batch(starts[:10], (0, 0, 0), tf, beta, engine="kernel")  # load / compile
    t1 = best(lambda: simulate_batch(starts, (0, 0, 0), tf, beta, workers=1, engine="kernel"))
    c1 = best_cpu(lambda: simulate_batch(starts, (0, 0, 0), tf, beta, workers=1, engine="kernel"))
    t2 = best(lambda: simulate_batch(starts, (0, 0, 0), tf, beta, workers=2, engine="kernel"))
    res = simulate_batch(starts, (0, 0, 0), tf, beta, workers=2, engine="kernel")
    err_p, err_h = _errors(starts, res.final_pose)
    sub = starts[: n // 10]
    t_np = best(lambda: simulate_batch(sub, (0, 0, 0), tf, beta, engine="numpy"), 2)
    n_sqrt, n_div = op_counts()
    t_sqrt, t_div = vector_op_times()
    floor = n_sqrt * t_sqrt + n_div * t_div  # s per run on one core
    rate1, rate2, rate_np = n / t1, n / t2, sub.shape[0] / t_np
    m, k0 = 2000, n // 100  # the RK4 yardstick: past the singular starts, it cannot take them
    regular = starts[k0 : k0 + m]
    t_rk = best(lambda: rk4_world(regular, tf, beta, 1000), 1)
    rk_p, rk_h = _errors(regular, rk4_world(regular, tf, beta, 1000))
    floor_note = (
        f"floor {floor * 1e9:.0f} ns/run = {n_sqrt} sqrt x {t_sqrt * 1e9:.2f} ns + {n_div} div x "
        f"{t_div * 1e9:.2f} ns (numpy vector ops, this run)"
    )
    acc = f"worst final error {err_p:.0e} r0, {err_h:.0e} rad, {n:,} runs, 1% exactly singular"
    return [
        _row(
            "batch kernel, 1 thread",
            rate1,
            "runs/s",
            "numpy engine (today's), 1 process",
            rate_np,
            ">= 600000 runs/s",
            f"{rate1 * floor:.0%} of the per-core floor; {n / c1:,.0f} runs/s in CPU time; "
            f"{floor_note}; {acc}",
        ),
        _row(
            "batch kernel, 2 threads",
            rate2,
            "runs/s",
            "numpy engine (today's), 1 process",
            rate_np,
            ">= 1000000 runs/s",
            f"{rate2 * floor / 2:.0%} of the floor of 2 cores; {acc}",
        ),
        _row(
            "batch kernel, 2 threads, against plain RK4",
            rate2,
            "runs/s",
            f"plain numpy RK4 of law (19) in t, world frame, 1000 steps (worst {rk_p:.0e} r0, "
            f"{rk_h:.0e} rad)",
            m / t_rk,
            "",
            acc,
        ),
    ]


def linearity_rows(quick: bool) -> list[dict[str, object]]:
    sizes = [1_000, 10_000, 100_000] if quick else [1_000, 100_000, 1_000_000, 10_000_000]
    rng = np.random.default_rng(1)
    psi = rng.uniform(-math.pi, math.pi, sizes[-1])
    alpha = rng.uniform(-math.pi, math.pi, sizes[-1])
    integrate_reduced(psi[:10], alpha[:10], 0.75, engine="kernel")
    per = {}
    for n in sizes:
        p, a = psi[:n], alpha[:n]
        t = best(partial(integrate_reduced, p, a, 0.75, workers=2, engine="kernel"), 3)
        per[n] = t / n
    big, mid = sizes[-1], sizes[-2]
    return [
        _row(
            f"kernel time per run at {big:.0e} runs",
            per[big] * 1e6,
            "us",
            f"the same at {mid:.0e} runs",
            per[mid] * 1e6,
            "ratio ~1 (linear in n)",
            ", ".join(f"{n:.0e}: {per[n] * 1e6:.2f} us" for n in sizes),
        )
    ]


def atlas_rows(quick: bool) -> list[dict[str, object]]:
    compute_atlas(0.75, 8, engine="kernel")
    t_k = best(lambda: compute_atlas(0.75, 1024, workers=2, engine="kernel"), 2)
    if quick:
        t_np = best(lambda: compute_atlas(0.75, 256, engine="numpy"), 1) * 16
        yard = "numpy engine (today's), 256^2 x 16"
    else:
        t_np = best(lambda: compute_atlas(0.75, 1024, engine="numpy"), 1)
        yard = "numpy engine (today's), 1024^2"
    return [_row("atlas 1024^2 computation, 2 threads", t_k, "s", yard, t_np, "<= 1 s", "")]


#: Run ``tbg ARGS`` and report the child's own peak memory (``VmHWM``: not the parent's pages
#: a fork would count in ``RUSAGE_CHILDREN``) on stderr's last line.
_CLI = (
    "import sys; from tbgcontrol.cli import main; rc = main(sys.argv[1:]); "
    "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')]; "
    "print(hwm[0].split()[1] if hwm else 0, file=sys.stderr); sys.exit(rc)"
)


def _run_cli(args: list[str]) -> tuple[float, float, float]:
    """Wall time (s), CPU time (s: the command, its threads and the processes it forked;
    ``os.wait4``) and peak memory (MB, the command's own ``VmHWM``) of ``tbg ARGS`` in a
    fresh interpreter."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-c", _CLI, *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    assert proc.stderr is not None
    err = proc.stderr.read().decode()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"tbg {' '.join(args)} failed: {err.strip()[-500:]}")
    return wall, usage.ru_utime + usage.ru_stime, float(err.split()[-1]) / 1024


def _best_cli(args: list[str], repeat: int = 2) -> tuple[float, float, float]:
    """The run with the least wall time of ``repeat``: (wall s, CPU s, peak MB)."""
    return min(_run_cli(args) for _ in range(repeat))


def _load() -> str:
    return f"load average {os.getloadavg()[0]:.1f}"


def cli_rows(quick: bool) -> list[dict[str, object]]:
    """Whole commands (issue #14): ``tbg batch`` of 1e6 rows (<= 4 s, <= 500 MB), ``tbg
    atlas --res 256`` (<= 1.5 s), ``tbg reproduce`` (<= 5 s), each beside a yardstick of
    plain numpy / matplotlib work timed in the same run (no code of this project)."""
    n = 100_000 if quick else 1_000_000
    rows = []
    # the package's bytecode compiled first, as pip compiles it at install: a checkout run with
    # PYTHONDONTWRITEBYTECODE set would otherwise compile every module it imports, every time
    compileall.compile_dir(str(Path(tbgcontrol.__file__).parent), quiet=1)
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        starts = _random_starts(n, seed=2)
        src = folder / "starts.csv"
        np.savetxt(src, starts, delimiter=",", header="x,y,theta", comments="", fmt="%.17g")
        t_np = best(lambda: np.loadtxt(src, delimiter=",", skiprows=1), 1)
        t_np += best(lambda: np.savetxt(folder / "np.csv", np.tile(starts, 3), fmt="%.17g"), 1)
        _run_cli(["atlas", "--beta", "0.75", "--res", "8", "--out", str(folder / "w")])
        batch = ["batch", "--starts", str(src), "--tf", "1", "--beta", "0.75"]
        wall, cpu, mem = _best_cli([*batch, "--out", str(folder / "out.csv"), "--force"])
        rows.append(
            _row(
                f"tbg batch, {n:,} rows",
                wall,
                "s wall",
                "numpy loadtxt + savetxt of the same rows (9 floats each)",
                t_np,
                "<= 4 s wall, <= 500 MB" if not quick else "(1e6 rows: <= 4 s)",
                f"CPU {cpu:.2f} s (all threads); peak memory {mem:.0f} MB; {_load()}",
            )
        )
        code = "import numpy, matplotlib.figure, matplotlib.backends.backend_agg"
        t_mpl = best(lambda: subprocess.run([sys.executable, "-c", code], check=True), 3)
        out = str(folder / "a")
        wall, cpu, mem = _best_cli(["atlas", "--beta", "0.75", "--res", "256", "--out", out,
                                    "--force"])  # fmt: skip
        rows.append(
            _row(
                "tbg atlas --res 256 (PNG)",
                wall,
                "s wall",
                "python -c 'import numpy, matplotlib.figure, ...backend_agg'",
                t_mpl,
                "<= 1.5 s wall",
                f"CPU {cpu:.2f} s (both processes); peak memory {mem:.0f} MB; {_load()}",
            )
        )
        code = "import numpy, scipy.integrate, matplotlib.pyplot"
        t_imp = best(lambda: subprocess.run([sys.executable, "-c", code], check=True), 3)
        rep = ["reproduce", "--out", str(folder / "r"), "--force"] + (["--fast"] if quick else [])
        wall, cpu, mem = _best_cli(rep, 1 if quick else 2)
        rows.append(
            _row(
                "tbg reproduce" + (" --fast" if quick else ""),
                wall,
                "s wall",
                "python -c 'import numpy, scipy.integrate, matplotlib.pyplot'",
                t_imp,
                "<= 5 s wall",
                f"CPU {cpu:.2f} s (both processes); peak memory {mem:.0f} MB; {_load()}",
            )
        )
    return rows


def rows(quick: bool) -> list[dict[str, object]]:
    """All rows of this area (``quick``: smaller sizes, same measures)."""
    return kernel_rows(quick) + linearity_rows(quick) + atlas_rows(quick) + cli_rows(quick)


if __name__ == "__main__":
    for r in rows("--quick" in sys.argv):
        print(
            f"{r['name']}: {r['value']:.4g} {r['unit']} | {r['yardstick']}: "
            f"{r['yardstick_value']:.4g} | ratio {r['ratio']:.3g} | target {r['target']} | "
            f"{r['note']}"
        )
