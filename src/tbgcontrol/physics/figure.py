"""The figure of one bench run: the path with the robot drawn, wheel commands, errors."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .bench import RunResult


def run_figure(res: RunResult, track: float, title: str = "") -> Any:
    """A matplotlib ``Figure`` of ``res`` (no pyplot, no backend change).

    Left: the path of the axle centre, the robot drawn as its axle and heading every
    tenth of the run, start and goal marked. Top right: commanded (solid) and measured
    (dotted) wheel speeds. Bottom right: position and heading errors (log scale), ``tf``
    marked.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 5.0), layout="constrained")
    gs = fig.add_gridspec(2, 2, width_ratios=(1.1, 1.0))
    ax = fig.add_subplot(gs[:, 0])
    x, y, th = res.pose[:, 0], res.pose[:, 1], res.pose[:, 2]
    ax.plot(x, y, color="tab:blue", lw=1.5, label="axle centre")
    n = res.t.size
    half = 0.5 * track
    for k in np.linspace(0, n - 1, 11).astype(int):
        c, s = math.cos(th[k]), math.sin(th[k])
        ax.plot([x[k] - half * s, x[k] + half * s], [y[k] + half * c, y[k] - half * c], "k-", lw=2)
        ax.annotate(
            "",
            xy=(x[k] + 1.2 * half * c, y[k] + 1.2 * half * s),
            xytext=(x[k], y[k]),
            arrowprops={"arrowstyle": "->", "color": "k", "lw": 1},
        )
    gx, gy, gth = res.goal
    ax.plot([gx], [gy], marker="*", ms=14, color="tab:red", ls="none", label="goal")
    ax.annotate(
        "",
        xy=(gx + 1.5 * half * math.cos(gth), gy + 1.5 * half * math.sin(gth)),
        xytext=(gx, gy),
        arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 1.5},
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or f"{res.extra.get('robot', '')} at {res.rate:g} Hz", fontsize=10)
    aw = fig.add_subplot(gs[0, 1])
    aw.plot(res.t, res.wheel_cmd[:, 0], color="tab:orange", label="right, commanded")
    aw.plot(res.t, res.wheel_cmd[:, 1], color="tab:green", label="left, commanded")
    aw.plot(res.t, res.wheel_meas[:, 0], ":", color="tab:orange", label="right, measured")
    aw.plot(res.t, res.wheel_meas[:, 1], ":", color="tab:green", label="left, measured")
    aw.axvline(res.tf, color="grey", lw=0.8)
    aw.set_ylabel("wheel speed [rad/s]")
    aw.legend(loc="best", fontsize=7, ncol=2)
    ae = fig.add_subplot(gs[1, 1], sharex=aw)
    e, h = res.errors()
    ae.semilogy(res.t, np.maximum(e, 1e-9), color="tab:blue", label="position [m]")
    ae.semilogy(res.t, np.maximum(h, 1e-9), color="tab:purple", label="heading [rad]")
    ae.axvline(res.tf, color="grey", lw=0.8)
    ae.axhline(0.005, color="tab:blue", lw=0.6, ls="--")
    ae.axhline(math.radians(0.5), color="tab:purple", lw=0.6, ls="--")
    ae.set_xlabel("t [s]")
    ae.set_ylabel("error")
    ae.legend(loc="best", fontsize=7)
    return fig
