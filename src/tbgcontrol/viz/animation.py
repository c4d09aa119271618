"""Animated GIFs of runs: the two-wheel robot with its heading, its trail, the goal and a clock.

Frames are rendered by matplotlib and encoded by Pillow (no external encoder).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from PIL import Image

from .._progress import Progress, report
from ..errors import TBGInputError
from ..io import atomic_write
from ..simulation import SimulationResult
from .plotting import draw_robot, mark_goal, path_extent


def animate_runs(
    runs: Sequence[SimulationResult],
    path: str | Path,
    fps: int = 25,
    duration: float = 4.0,
    title: str | None = None,
    dpi: int = 80,
    progress: Progress | None = None,
) -> Path:
    """Write a GIF of one or more runs sharing a time axis.

    Parameters
    ----------
    runs : sequence of SimulationResult
        The runs; each is sampled at the frame times (its last pose held after its end).
    path : str or Path
        Output ``.gif``, written atomically.
    fps : int
        Frames per second of the GIF.
    duration : float
        Length of the GIF in s (wall clock), whatever the runs' own duration.
    title : str, optional
        Figure title.
    dpi : int
        Resolution.
    progress : callable, optional
        Called as ``progress(frames done, frames)`` as the frames are drawn.

    Returns
    -------
    Path
        The written file.
    """
    if not runs:
        raise TBGInputError("animate_runs needs at least one run")
    p = Path(path)
    if p.suffix.lower() != ".gif":
        raise TBGInputError(f"animation output must end in .gif, got {str(p)!r}")
    t_end = max(float(r.t[-1]) for r in runs)
    n_frames = max(2, round(fps * duration))
    frame_t = np.linspace(0.0, t_end, n_frames)
    xs = np.concatenate([r.pose[:, 0] for r in runs] + [r.goal[:1] for r in runs])
    ys = np.concatenate([r.pose[:, 1] for r in runs] + [r.goal[1:2] for r in runs])
    size = 0.05 * path_extent(xs, ys)
    # a fixed layout: constrained layout would be re-solved on every frame
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.1, top=0.93)
    pad = 2.5 * size
    ax.set_xlim(xs.min() - pad, xs.max() + pad)
    ax.set_ylim(ys.min() - pad, ys.max() + pad)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title, fontsize=9)
    for r in runs:
        ax.plot(r.pose[:, 0], r.pose[:, 1], color="0.85", lw=1, zorder=1)
        mark_goal(ax, r.goal, 1.5 * size)
    trails = [ax.plot([], [], color=f"C{i % 10}", lw=1.6, zorder=2)[0] for i in range(len(runs))]
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", family="monospace")
    robots: list[list[Any]] = [[] for _ in runs]
    idx = [np.clip(np.searchsorted(r.t, frame_t, side="right") - 1, 0, r.t.size - 1) for r in runs]

    def draw(k: int) -> list[Any]:
        arts: list[Any] = [clock]
        for i, r in enumerate(runs):
            j = int(idx[i][k])
            trails[i].set_data(r.pose[: j + 1, 0], r.pose[: j + 1, 1])
            for a in robots[i]:
                a.remove()
            robots[i] = draw_robot(ax, r.pose[j], size, color=f"C{i % 10}")
            arts += [trails[i], *robots[i]]
        clock.set_text(f"t = {frame_t[k]:6.3f} s")
        return arts

    fig.set_dpi(dpi)
    frames = []
    for k in range(n_frames):  # one draw per frame (FuncAnimation + PillowWriter draw twice)
        draw(k)
        frames.append(gif_frame(fig))
        report(progress, k + 1, n_frames)
    plt.close(fig)
    write_gif(p, frames, fps)
    return p


def gif_frame(fig: Any) -> Image.Image:
    """The figure as drawn now, one 64-colour GIF frame."""
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    return Image.fromarray(rgba[..., :3].copy()).quantize(colors=64)


def write_gif(path: Path, frames: Sequence[Image.Image], fps: int) -> None:
    """Write ``frames`` as a looping GIF at ``fps`` frames per second, atomically."""

    def write(tmp: Path) -> None:
        frames[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=list(frames[1:]),
            duration=round(1000 / fps),
            loop=0,
            optimize=False,
        )

    atomic_write(path, write)
