"""Compare the TBG law with the baselines over a set of starts: ``tbg compare``.

Every controller runs from every start (goal at the origin); :func:`run_metrics` measures
each run, and the tables and figures summarise them. With ``fair="peak-speed"`` each run is
repeated with the law sped up or slowed down (its gains, or the TBG's ``tf``, scaled by
``c = peak_speed / peak |v|``; see :meth:`Controller.scaled`) so that every run peaks at
the same speed, and the arrival times are compared at that speed.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._progress import worker_initializer
from .._validate import FloatArray, pose_rows, positive_float
from ..controllers import Controller, TBGController, make_controller
from ..errors import TBGInputError
from ..robot.planning import unit_peaks
from ..simulation import simulate
from ..timebase import TimeBaseGenerator
from .metrics import run_metrics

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
        peak = _peak_speed(ctrl, job, run.v)
        if peak > 0.0:
            scale = job.peak_speed / peak
            ctrl = ctrl.scaled(scale)
            run = simulate(ctrl, job.start, t_end=job.horizon, dt=job.horizon / n)
            note = f"{_scaling_note(job.name)} x {scale:.4g}"
    m = run_metrics(run)
    if isinstance(ctrl, TBGController) and type(ctrl).law is TBGController.law:
        # law (19)'s peaks from the law itself (closed forms along the reduced path), not
        # from the output grid, whose spacing (horizon / N_SAMPLES) would move them
        base = ctrl.timebase
        exact = unit_peaks(job.start, ctrl.goal, base.beta).at(base.tf)
        m.update(peak_v=exact.v, peak_omega=exact.omega, peak_accel=exact.accel)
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


def _peak_speed(ctrl: Controller, job: Job, v: FloatArray) -> float:
    """Peak ``|v|`` (m/s): law (19)'s from the law, another's from the samples."""
    if isinstance(ctrl, TBGController) and type(ctrl).law is TBGController.law:
        tb = ctrl.timebase
        return float(unit_peaks(job.start, ctrl.goal, tb.beta).at(tb.tf).v)
    return float(np.max(np.abs(v)))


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

    Raises
    ------
    TBGInputError
        For bad starts, a ``horizon`` or ``peak_speed`` not > 0, a bad ``tf`` or ``beta``,
        a ``tf`` beyond ``horizon`` (with ``"tbg"`` among the controllers), or an unknown
        controller.
    """
    starts = pose_rows(starts, "starts")
    horizon = positive_float(horizon, "horizon")
    TimeBaseGenerator(tf, beta)  # validate
    if "tbg" in controllers and tf > horizon:
        raise TBGInputError(
            f"tf = {tf!r} s exceeds horizon = {horizon!r} s: the TBG runs would end before "
            "they arrive"
        )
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
        with ProcessPoolExecutor(max_workers=workers, initializer=worker_initializer) as pool:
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
