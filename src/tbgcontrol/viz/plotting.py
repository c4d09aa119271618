"""Figures: a run's path with the robot drawn, and its speed, turn-rate and distance."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from ..io import atomic_write

if TYPE_CHECKING:
    from ..simulation import SimulationResult


def robot_outline(x: float, y: float, theta: float, size: float) -> dict[str, Any]:
    """Body, wheels and heading nose of a two-wheel robot of length ``size`` (m) at a pose.

    Returns
    -------
    dict
        ``body`` (4, 2) and ``nose`` (3, 2) polygons and ``wheels``: two (4, 2) polygons,
        all in m, world frame.
    """
    c, s = np.cos(theta), np.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    h = 0.5 * size

    def place(pts: list[tuple[float, float]]) -> np.ndarray:
        return np.asarray(np.asarray(pts) @ rot.T + np.array([x, y]), dtype=np.float64)

    body = place([(-h, -0.8 * h), (h, -0.8 * h), (h, 0.8 * h), (-h, 0.8 * h)])
    nose = place([(h, -0.35 * h), (1.6 * h, 0.0), (h, 0.35 * h)])
    wheels = [
        place(
            [
                (-0.45 * h, side * 0.8 * h - 0.15 * h),
                (0.45 * h, side * 0.8 * h - 0.15 * h),
                (0.45 * h, side * 0.8 * h + 0.15 * h),
                (-0.45 * h, side * 0.8 * h + 0.15 * h),
            ]
        )
        for side in (-1.0, 1.0)
    ]
    return {"body": body, "nose": nose, "wheels": wheels}


def draw_robot(
    ax: Axes, pose: Any, size: float, color: str = "C0", alpha: float = 1.0
) -> list[Any]:
    """Draw the two-wheel robot at ``pose`` (m, m, rad) on ``ax``; return the artists."""
    o = robot_outline(float(pose[0]), float(pose[1]), float(pose[2]), size)
    arts = [
        ax.add_patch(Polygon(w, closed=True, fc="0.15", ec="none", alpha=alpha))
        for w in o["wheels"]
    ]
    arts.append(
        ax.add_patch(Polygon(o["body"], closed=True, fc=color, ec="k", lw=0.6, alpha=alpha))
    )
    arts.append(ax.add_patch(Polygon(o["nose"], closed=True, fc="k", ec="none", alpha=alpha)))
    return arts


def mark_goal(ax: Axes, goal: Any, size: float) -> None:
    """Mark the goal pose with a cross and an arrow along its heading."""
    gx, gy, gt = (float(a) for a in goal)
    ax.plot(gx, gy, marker="x", color="k", ms=8, mew=2, zorder=5)
    ax.annotate(
        "",
        xy=(gx + size * np.cos(gt), gy + size * np.sin(gt)),
        xytext=(gx, gy),
        arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.5},
        zorder=5,
    )


def path_extent(xs: np.ndarray, ys: np.ndarray) -> float:
    """A length scale (m) of a drawing: the larger side of its bounding box, at least 1e-3."""
    return max(float(np.ptp(xs)), float(np.ptp(ys)), 1e-3)


def save_figure(fig: Figure, path: str | Path, **kw: Any) -> None:
    """Save ``fig`` atomically; the format follows the suffix (``.png``, ``.svg``, ``.pdf``)."""
    p = Path(path)
    fmt = p.suffix.lstrip(".") or "png"
    atomic_write(p, lambda tmp: fig.savefig(tmp, format=fmt, **kw))


def plot_run(
    run: SimulationResult, path: str | Path | None = None, n_robots: int = 6, dpi: int = 120
) -> Figure:
    """Plot a run: path with the robot at ``n_robots`` instants, and v(t), omega(t), r(t).

    Parameters
    ----------
    run : SimulationResult
        The run.
    path : str or Path, optional
        File to save to (PNG, SVG, PDF by suffix), atomically.
    n_robots : int
        How many robot drawings along the path.
    dpi : int
        Resolution of a raster file.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = plt.figure(figsize=(11, 5.5), layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=(1.2, 1))
    ax = fig.add_subplot(grid[:, 0])
    x, y = run.pose[:, 0], run.pose[:, 1]
    size = 0.06 * path_extent(np.append(x, run.goal[0]), np.append(y, run.goal[1]))
    ax.plot(x, y, color="C0", lw=1.8, label="path")
    for k in np.linspace(0, len(run.t) - 1, n_robots).round().astype(int):
        draw_robot(ax, run.pose[k], size, alpha=0.35 + 0.65 * (k == 0))
    ax.plot(x[0], y[0], "o", color="C2", ms=7, label="start", zorder=6)
    mark_goal(ax, run.goal, 1.5 * size)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    p = run.params
    title = f"{run.controller.name}"
    if "tf" in p:
        title += f": tf = {p['tf']:g} s, beta = {p['beta']:g}"
    ax.set_title(title)
    r = run.polar().r
    series = ((run.v, "v [m/s]"), (run.omega, "omega [rad/s]"), (r, "r [m]"))
    for i, (data, label) in enumerate(series):
        a = fig.add_subplot(grid[i, 1])
        a.plot(run.t, data, color=f"C{i + 1}")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
        if "tf" in p:
            a.axvline(p["tf"], color="0.5", ls=":", lw=1)
        if i == 2:
            a.set_xlabel("t [s]")
    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig
