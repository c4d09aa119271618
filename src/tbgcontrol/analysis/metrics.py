"""Metrics of a run: settling times, cusps, path length, peaks and effort."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..geometry import wrap_angle
from ..simulation import SimulationResult

HEADING_TOL = math.radians(1.0)
#: A run "arrives" once its pose error stays within these (the core accuracy targets).
ARRIVAL_POS = 1e-8
ARRIVAL_HEADING = 1e-7


def sign_changes(v: FloatArray, rel: float = 1e-9) -> int:
    """Sign changes (cusps, forward/backward switches) of ``v``; ``|v| <= rel max|v|`` ignored."""
    v = np.asarray(v, dtype=np.float64)
    big = np.abs(v) > rel * max(float(np.max(np.abs(v), initial=0.0)), 1e-300)
    s = np.sign(v[big])
    return int(np.count_nonzero(np.diff(s)))


def settle_time(t: FloatArray, excess: FloatArray) -> float:
    """First time (s) after which ``excess <= 0`` for good, linearly interpolated.

    Returns 0 if it always holds and ``inf`` if it does not hold at the last sample.
    """
    bad = np.flatnonzero(excess > 0.0)
    if bad.size == 0:
        return 0.0
    k = int(bad[-1])
    if k == t.size - 1:
        return math.inf
    e0, e1 = float(excess[k]), float(excess[k + 1])
    frac = e0 / (e0 - e1) if e0 != e1 else 1.0
    return float(t[k] + frac * (t[k + 1] - t[k]))


def tolerance_excess(run: SimulationResult, pos_tol: float, heading_tol: float) -> FloatArray:
    """``max(r / pos_tol, |heading error| / heading_tol) - 1``: <= 0 inside the tolerance."""
    q = run.goal_frame()
    r = np.hypot(q[:, 0], q[:, 1])
    he = np.abs(wrap_angle(q[:, 2]))
    return np.asarray(np.maximum(r / pos_tol, he / heading_tol) - 1.0, dtype=np.float64)


def run_metrics(run: SimulationResult) -> dict[str, Any]:
    """All comparison metrics of one run.

    Returns
    -------
    dict
        ``t_1pct``, ``t_01pct`` (s): time to enter and stay within 1 % / 0.1 % of ``r0`` with
        heading error <= 1 deg; ``pos_err`` (m), ``heading_err`` (rad) at the last sample;
        ``path_ratio``: path length / straight distance; ``cusps``: sign changes of v;
        ``peak_v`` (m/s), ``peak_omega`` (rad/s), ``peak_accel`` (m/s^2, |dv/dt| by
        differences of the samples); ``int_v2`` (m^2/s), ``int_omega2`` (rad^2/s);
        ``arrival`` (s): time after which the error stays within 1e-8 r0 and 1e-7 rad.
    """
    q = run.goal_frame()
    r0 = float(math.hypot(q[0, 0], q[0, 1]))
    scale = max(r0, 1e-12)
    t, v, w = run.t, run.v, run.omega
    seg = np.hypot(np.diff(run.pose[:, 0]), np.diff(run.pose[:, 1]))
    pos_err, head_err = run.pose_error()
    dv = np.diff(v) / np.diff(t)
    return {
        "r0": r0,
        "t_1pct": settle_time(t, tolerance_excess(run, 0.01 * scale, HEADING_TOL)),
        "t_01pct": settle_time(t, tolerance_excess(run, 0.001 * scale, HEADING_TOL)),
        "arrival": settle_time(t, tolerance_excess(run, ARRIVAL_POS * scale, ARRIVAL_HEADING)),
        "pos_err": pos_err,
        "heading_err": head_err,
        "path_ratio": float(np.sum(seg)) / scale,
        "cusps": sign_changes(v),
        "peak_v": float(np.max(np.abs(v))),
        "peak_omega": float(np.max(np.abs(w))),
        "peak_accel": float(np.max(np.abs(dv))) if dv.size else 0.0,
        "int_v2": float(np.trapezoid(v**2, t)),
        "int_omega2": float(np.trapezoid(w**2, t)),
    }
