"""Compare the TBG law with the baselines over a set of starts: ``tbg compare``.

Every controller runs from every start (goal at the origin); :func:`run_metrics` measures
each run, and the tables and figures summarise them. With ``fair="peak-speed"`` each run is
repeated with the law sped up or slowed down (its gains, or the TBG's ``tf``, scaled by
``c = peak_speed / peak |v|``; see :meth:`Controller.scaled`) so that every run peaks at
the same speed, and the arrival times are compared at that speed.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from ._io import atomic_write_text
from ._validate import FloatArray, poses, positive_float
from .analysis import run_metrics
from .controllers import Controller, TBGController, make_controller
from .errors import TBGInputError
from .plotting import save_figure
from .reproduce import SQ50, circle_starts
from .simulation import simulate
from .timebase import TimeBaseGenerator

BASELINES = ("canudas", "aicardi", "polar", "samson")
METRICS = (
    "t_1pct",
    "t_01pct",
    "arrival",
    "pos_err",
    "heading_err",
    "path_ratio",
    "cusps",
    "peak_v",
    "peak_omega",
    "peak_accel",
    "int_v2",
    "int_omega2",
)
N_SAMPLES = 8000


def standard_starts(radius: float = 10.0) -> FloatArray:
    """64 starts: 8 positions at 45 deg on a circle of ``radius`` (m) x 8 headings at 45 deg.

    Positions on the axes are exact (``x`` or ``y`` = 0), so the exactly singular starts
    (``b1 = 0`` for the TBG law) are included.
    """
    out = []
    for i in range(8):
        phi = i * math.pi / 4
        x, y = radius * math.cos(phi), radius * math.sin(phi)
        x, y = (0.0 if abs(x) < 1e-12 else x), (0.0 if abs(y) < 1e-12 else y)
        out += [(x, y, j * math.pi / 4) for j in range(8)]
    return np.array(out)


def paper_starts() -> FloatArray:
    """The starts of the paper's Figs 7-11 (Fig. 11's start is one of Fig. 8's)."""
    rows = [
        (-10.0, 0.0, 0.0),
        *circle_starts(math.pi / 2),
        *circle_starts(0.0),
        (SQ50, SQ50, math.pi / 2),
    ]
    out: list[tuple[float, float, float]] = []
    for r in rows:  # Fig. 9 repeats Fig. 7's start, Fig. 11 one of Fig. 8's (up to rounding)
        if not any(np.allclose(r, o, rtol=0.0, atol=1e-12) for o in out):
            out.append(r)
    return np.array(out)


def load_starts(spec: str) -> FloatArray:
    """``"standard"``, ``"paper"``, or a CSV file with columns ``x,y,theta``."""
    if spec == "standard":
        return standard_starts()
    if spec == "paper":
        return paper_starts()
    path = Path(spec)
    if not path.is_file():
        raise TBGInputError(f"--set {spec!r} is neither 'standard', 'paper' nor a CSV file")
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames is None or not {"x", "y", "theta"} <= set(reader.fieldnames):
            raise TBGInputError(f"{spec}: the CSV needs columns x,y,theta, got {reader.fieldnames}")
        rows = []
        for k, row in enumerate(reader, start=2):
            try:
                rows.append([float(row["x"]), float(row["y"]), float(row["theta"])])
            except (TypeError, ValueError):
                raise TBGInputError(f"{spec}, line {k}: not a number in {row}") from None
    if not rows:
        raise TBGInputError(f"{spec}: no starts")
    return poses(np.array(rows), f"{spec} starts")


@dataclass(frozen=True)
class Job:
    """One run to make: controller name and parameters, start, horizon, fairness target."""

    name: str
    params: tuple[tuple[str, Any], ...]
    start: tuple[float, float, float]
    horizon: float
    peak_speed: float | None


def _controller(job: Job) -> Controller:
    p = dict(job.params)
    if job.name == "tbg":
        return TBGController(TimeBaseGenerator(p["tf"], p["beta"]))
    return make_controller(job.name, **p)


def _run_job(job: Job) -> tuple[dict[str, Any], dict[str, Any]]:
    """Metrics of one job, and the samples kept for the figures."""
    ctrl = _controller(job)
    n = N_SAMPLES
    run = simulate(ctrl, job.start, t_end=job.horizon, dt=job.horizon / n)
    scale = 1.0
    note = "as given"
    if job.peak_speed is not None:
        peak = float(np.max(np.abs(run.v)))
        if peak > 0.0:
            scale = job.peak_speed / peak
            ctrl = ctrl.scaled(scale)
            run = simulate(ctrl, job.start, t_end=job.horizon, dt=job.horizon / n)
            note = f"{_scaling_note(job.name)} x {scale:.4g}"
    m = run_metrics(run)
    row: dict[str, Any] = {
        "controller": job.name,
        "x0": job.start[0],
        "y0": job.start[1],
        "theta0": job.start[2],
        "scale": scale,
        "scaling": note,
        **m,
    }
    tb = ctrl.timebase
    row["tf"] = tb.tf if tb is not None else math.nan
    row["arrival_minus_tf"] = m["arrival"] - tb.tf if tb is not None else math.nan
    step = max(1, n // 800)
    keep = {
        "t": run.t[::step],
        "x": run.pose[::step, 0],
        "y": run.pose[::step, 1],
        "v": run.v[::step],
    }
    return row, keep


def _scaling_note(name: str) -> str:
    return {
        "tbg": "tf /",
        "canudas": "gamma, k",
        "aicardi": "gamma, k",
        "polar": "k_rho, k_alpha, k_beta",
        "samson": "r1, r2, nu",
    }.get(name, "gains")


@dataclass
class Comparison:
    """Result of :func:`compare`: one row per run and the kept samples for figures."""

    rows: list[dict[str, Any]]
    traces: list[dict[str, Any]]
    controllers: list[str]

    def summary(self) -> list[dict[str, Any]]:
        """Median and worst (largest) of each metric per controller."""
        out = []
        for c in self.controllers:
            mine = [r for r in self.rows if r["controller"] == c]
            row: dict[str, Any] = {"controller": c, "runs": len(mine)}
            for m in (*METRICS, "arrival_minus_tf"):
                vals = np.array([r[m] for r in mine], dtype=np.float64)
                if np.all(np.isnan(vals)):
                    row[f"{m}_median"] = row[f"{m}_worst"] = math.nan
                    continue
                vals = vals[~np.isnan(vals)]
                row[f"{m}_median"] = float(np.median(vals))
                row[f"{m}_worst"] = (
                    float(np.max(vals))
                    if m != "arrival_minus_tf"
                    else float(vals[np.argmax(np.abs(vals))])
                )
            out.append(row)
        return out


def compare(
    starts: FloatArray,
    controllers: Sequence[str] = ("tbg", *BASELINES),
    tf: float = 2.0,
    beta: float = 0.75,
    horizon: float = 20.0,
    peak_speed: float | None = None,
    workers: int = 2,
    progress: Callable[[int, int], None] | None = None,
) -> Comparison:
    """Run every controller from every start and measure each run.

    Parameters
    ----------
    starts : ndarray, shape (N, 3)
        Start poses (m, m, rad); the goal is the origin with heading 0.
    controllers : sequence of str
        Registered names; the TBG law uses ``tf`` and ``beta``, the others their defaults.
    tf : float
        TBG arrival time, s.
    beta : float
        TBG power parameter.
    horizon : float
        Length of every run, s.
    peak_speed : float, optional
        If given, every run is rescaled in time so that its peak ``|v|`` is this (m/s).
    workers : int
        Processes to use (1 runs in this process).
    progress : callable, optional
        Called as ``progress(done, total)``.
    """
    starts = poses(starts, "starts").reshape(-1, 3)
    horizon = positive_float(horizon, "horizon")
    TimeBaseGenerator(tf, beta)  # validate
    if peak_speed is not None:
        peak_speed = positive_float(peak_speed, "peak_speed")
    for c in controllers:
        make_controller(c) if c != "tbg" else None
    jobs = []
    for c in controllers:
        params: tuple[tuple[str, Any], ...] = (("tf", tf), ("beta", beta)) if c == "tbg" else ()
        for s in starts:
            jobs.append(
                Job(c, params, (float(s[0]), float(s[1]), float(s[2])), horizon, peak_speed)
            )
    results: list[tuple[dict[str, Any], dict[str, Any]]] = []
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for k, res in enumerate(pool.map(_run_job, jobs, chunksize=4), start=1):
                results.append(res)
                if progress:
                    progress(k, len(jobs))
    else:
        for k, job in enumerate(jobs, start=1):
            results.append(_run_job(job))
            if progress:
                progress(k, len(jobs))
    return Comparison(
        [r for r, _ in results],
        [dict(controller=r["controller"], **t) for r, t in results],
        list(controllers),
    )


def progress_bar(done: int, total: int, stream: Any = None) -> None:
    """A one-line text progress bar on stderr."""
    stream = stream or sys.stderr
    width = 30
    filled = round(width * done / total)
    if done != total and filled == round(width * (done - 1) / total):
        return  # redraw only when the bar grows
    stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} runs")
    if done == total:
        stream.write("\n")
    stream.flush()


def _csv_text(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def summary_markdown(summary: list[dict[str, Any]], fair: str | None) -> str:
    """The per-controller summary as a Markdown table (median / worst)."""
    cols = [
        ("t_1pct", "time to 1% [s]"),
        ("t_01pct", "time to 0.1% [s]"),
        ("pos_err", "pos. error at horizon [m]"),
        ("path_ratio", "path / distance"),
        ("cusps", "cusps"),
        ("peak_v", "peak abs(v) [m/s]"),
        ("peak_omega", "peak abs(omega) [rad/s]"),
        ("peak_accel", "peak abs(dv/dt) [m/s^2]"),
        ("int_v2", "int v^2 dt"),
        ("arrival_minus_tf", "TBG arrival - tf [s]"),
    ]
    head = "| controller | " + " | ".join(label for _, label in cols) + " |"
    lines = [head, "|" + "---|" * (len(cols) + 1)]
    for row in summary:
        cells = []
        for key, _ in cols:
            med, worst = row[f"{key}_median"], row[f"{key}_worst"]
            cells.append("n/a" if math.isnan(med) else f"{med:.3g} / {worst:.3g}")
        lines.append(f"| {row['controller']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Each cell: median / worst over the starts (worst = largest; `inf`: not reached "
        "within the horizon).",
        "TBG arrival: the time after which the pose error stays within 1e-8 r0 and 1e-7 rad "
        "(the core accuracy); as `r = r0 xi`, that is slightly before tf, so a small negative "
        "value is on time. Its worst is the largest in magnitude.",
    ]
    if fair:
        lines.append(
            "Runs compared at equal peak speed: each law's time scaled (its gains, or "
            "the TBG's tf) so that its peak |v| is the common value; see the `scaling` "
            "column of runs.csv."
        )
    return "\n".join(lines) + "\n"


def write_outputs(cmp: Comparison, out: Path, fair: str | None) -> None:
    """Write runs.csv, summary.csv, summary.md and the figures into folder ``out``."""
    atomic_write_text(out / "runs.csv", _csv_text(cmp.rows))
    summ = cmp.summary()
    atomic_write_text(out / "summary.csv", _csv_text(summ))
    atomic_write_text(out / "summary.md", summary_markdown(summ, fair))
    names = cmp.controllers
    n = len(names)
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.6), layout="constrained", squeeze=False)
    for ax, c in zip(axes[0], names, strict=True):
        for tr in (t for t in cmp.traces if t["controller"] == c):
            ax.plot(tr["x"], tr["y"], lw=0.7, color="C0", alpha=0.7)
        ax.plot(0, 0, "kx", ms=8, mew=2)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(c)
        ax.set_xlabel("x [m]")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("y [m]")
    save_figure(fig, out / "paths.png", dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(
        n, 1, figsize=(7, 1.9 * n), layout="constrained", sharex=True, squeeze=False
    )
    for ax, c in zip(axes[:, 0], names, strict=True):
        for tr in (t for t in cmp.traces if t["controller"] == c):
            ax.plot(tr["t"], tr["v"], lw=0.6, color="C1", alpha=0.6)
        ax.set_ylabel(f"{c}\nv [m/s]")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    save_figure(fig, out / "speeds.png", dpi=110)
    plt.close(fig)
    keys = [
        ("t_1pct", "time to 1% [s]"),
        ("path_ratio", "path / distance"),
        ("peak_v", "peak |v| [m/s]"),
        ("cusps", "cusps"),
    ]
    fig, axes = plt.subplots(1, len(keys), figsize=(3.2 * len(keys), 3.2), layout="constrained")
    for ax, (k, label) in zip(axes, keys, strict=True):
        med = [row[f"{k}_median"] for row in summ]
        worst = [row[f"{k}_worst"] for row in summ]
        shown = [i for i, w in enumerate(worst) if math.isfinite(w)]
        ax.bar(names, [m if math.isfinite(m) else 0.0 for m in med], color="C0", label="median")
        ax.scatter(
            [names[i] for i in shown],
            [worst[i] for i in shown],
            color="C3",
            marker="v",
            zorder=3,
            label="worst",
        )
        for i, m in enumerate(med):
            if not math.isfinite(m):
                ax.text(i, 0, "never", ha="center", va="bottom", fontsize=7, rotation=90)
        ax.set_title(label, fontsize=9)
        ax.tick_params(axis="x", rotation=45, labelsize=8)
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=8)
    save_figure(fig, out / "metrics.png", dpi=110)
    plt.close(fig)
