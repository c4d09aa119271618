"""Fleet figures: the paths (:func:`plot_fleet`) and a GIF of it moving (:func:`animate_fleet`).

Robots are drawn as discs of the fleet's ``radius`` (what the clearance check is about), with
a tick along the heading; pairs that conflict are marked where they come closest.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..analysis.fleet import FleetPlan
from ..errors import TBGInputError
from .animation import gif_frame, write_gif
from .plotting import path_extent, save_figure


def _extent(fp: FleetPlan, xy: np.ndarray) -> tuple[float, float, float, float, float]:
    xs = np.concatenate([xy[..., 0].ravel(), fp.goals[:, 0]])
    ys = np.concatenate([xy[..., 1].ravel(), fp.goals[:, 1]])
    size = max(0.03 * path_extent(xs, ys), fp.radius)
    pad = 2.0 * size
    return xs.min() - pad, xs.max() + pad, ys.min() - pad, ys.max() + pad, size


def _discs(ax: Any, xy: np.ndarray, radius: float, colors: Any) -> EllipseCollection:
    d = 2.0 * radius
    coll = EllipseCollection(
        np.full(len(xy), d),
        np.full(len(xy), d),
        np.zeros(len(xy)),
        units="xy",
        offsets=xy,
        offset_transform=ax.transData,
        facecolors=colors,
        edgecolors="k",
        linewidths=0.4,
        alpha=0.85,
        zorder=4,
    )
    ax.add_collection(coll)
    return coll


def _ticks(pose: np.ndarray, length: float) -> list[np.ndarray]:
    head = pose[:, :2] + length * np.stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])], axis=-1)
    return list(np.stack([pose[:, :2], head], axis=1))


def plot_fleet(fp: FleetPlan, path: str | Path | None = None, dpi: int = 120) -> Figure:
    """The fleet's paths, starts (discs), goals (crosses) and conflicts (red rings).

    Parameters
    ----------
    fp : FleetPlan
        From :func:`~tbgcontrol.analysis.fleet.plan_fleet`.
    path : str or Path, optional
        Save the figure there (``.png``, ``.svg``, ``.pdf``), atomically.
    dpi : int
        Resolution of a saved raster figure.
    """
    t = np.linspace(0.0, fp.t_arrive, 400)
    pose = fp.poses(t)
    x0, x1, y0, y1, size = _extent(fp, pose[..., :2])
    fig, ax = plt.subplots(figsize=(6.5, 6.0), layout="constrained")
    colors = [f"C{i % 10}" for i in range(fp.n)]
    for i in range(fp.n):
        ax.plot(pose[:, i, 0], pose[:, i, 1], color=colors[i], lw=1.0, alpha=0.8)
    ax.plot(fp.goals[:, 0], fp.goals[:, 1], "kx", ms=5, mew=1.2, zorder=5)
    radius = fp.radius if fp.radius > 0 else 0.3 * size
    _discs(ax, fp.starts[:, :2], radius, colors)
    ax.add_collection(LineCollection(_ticks(fp.starts, 1.6 * radius), colors="k", lw=0.8))
    for c in fp.clearance.conflicts:
        p = fp.poses([c["t_min"]])[0]
        mid = 0.5 * (p[c["a"], :2] + p[c["b"], :2])
        ax.add_patch(Circle(tuple(mid), 2.0 * radius, fill=False, ec="red", lw=1.5, zorder=6))
    state = "clear" if fp.clear else f"{len(fp.clearance.conflicts)} conflicting pairs"
    ax.set_title(
        f"{fp.n} robots, arrival at T = {fp.t_arrive:.4g} s; smallest distance "
        f"{fp.clearance.smallest:.3g} m ({state})",
        fontsize=9,
    )
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig


def animate_fleet(
    fp: FleetPlan,
    path: str | Path,
    fps: int = 20,
    duration: float = 5.0,
    dpi: int = 70,
) -> Path:
    """Write a GIF of the fleet moving: discs of ``radius``, heading ticks, trails, a clock.

    Parameters
    ----------
    fp : FleetPlan
        The fleet.
    path : str or Path
        Output ``.gif``, written atomically.
    fps : int
        Frames per second.
    duration : float
        Length of the GIF, s (wall clock).
    dpi : int
        Resolution.
    """
    p = Path(path)
    if p.suffix.lower() != ".gif":
        raise TBGInputError(f"animation output must end in .gif, got {str(p)!r}")
    n_frames = max(2, round(fps * duration))
    t = np.linspace(0.0, fp.t_arrive, n_frames)
    pose = fp.poses(t)
    x0, x1, y0, y1, size = _extent(fp, pose[..., :2])
    radius = fp.radius if fp.radius > 0 else 0.3 * size
    fig, ax = plt.subplots(figsize=(5.5, 5.2))
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.1, top=0.93)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    state = "clear" if fp.clear else f"{len(fp.clearance.conflicts)} conflicts"
    ax.set_title(f"{fp.n} robots arriving together at {fp.t_arrive:.3g} s ({state})", fontsize=9)
    colors = [f"C{i % 10}" for i in range(fp.n)]
    ax.plot(fp.goals[:, 0], fp.goals[:, 1], "kx", ms=4, mew=1.0, zorder=3)
    trails = LineCollection([], colors=colors, lw=0.9, alpha=0.7, zorder=2)
    ax.add_collection(trails)
    discs = _discs(ax, pose[0, :, :2], radius, colors)
    ticks = LineCollection(_ticks(pose[0], 1.6 * radius), colors="k", lw=0.8, zorder=5)
    ax.add_collection(ticks)
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", family="monospace")
    frames = []
    for k in range(n_frames):
        trails.set_segments([pose[: k + 1, i, :2] for i in range(fp.n)])
        discs.set_offsets(pose[k, :, :2])
        ticks.set_segments(_ticks(pose[k], 1.6 * radius))
        clock.set_text(f"t = {t[k]:7.3f} s")
        frames.append(gif_frame(fig))
    plt.close(fig)
    write_gif(p, frames, fps)
    return p


__all__ = ["animate_fleet", "plot_fleet"]
