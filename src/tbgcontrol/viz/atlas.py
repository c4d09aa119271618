"""The atlas figure (heatmaps of every field) and the atlas files (``tbg atlas``)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from ..analysis.atlas import Atlas, save_npz, summary_markdown
from ..io import atomic_write_text
from .plotting import save_figure


def plot_atlas(atlas: Atlas) -> Figure:
    """Heatmaps of every field with the singular set drawn."""
    titles = {
        "peak_v": "peak |v|  [r0/tf]",
        "peak_omega": "peak |omega|  [1/tf]",
        "peak_accel": "peak |dv/dt|  [r0/tf^2]",
        "path_length": "path length  [r0]",
        "min_abs_b1": "min |b1| along the run",
        "turn": "heading turn theta_f - theta0  [rad]",
    }
    fig, axes = plt.subplots(2, 3, figsize=(14, 8.5), layout="constrained")
    ext = (-math.pi, math.pi, -math.pi, math.pi)
    for ax, key in zip(axes.ravel(), titles, strict=True):
        data = np.asarray(getattr(atlas, key), dtype=np.float64).T  # rows: alpha0
        finite = data[np.isfinite(data)]
        if (
            key in ("peak_v", "peak_omega", "peak_accel", "path_length")
            and finite.size
            and np.all(finite > 0)
        ):
            lo, hi = float(np.min(finite)), float(np.percentile(finite, 99.5))
            im = ax.imshow(
                data,
                origin="lower",
                extent=ext,
                aspect="auto",
                cmap="viridis",
                norm=LogNorm(vmin=lo, vmax=max(hi, lo * 1.0001)),
            )
        else:
            im = ax.imshow(
                data,
                origin="lower",
                extent=ext,
                aspect="auto",
                cmap="twilight" if key == "turn" else "viridis",
            )
        fig.colorbar(im, ax=ax, shrink=0.85)
        for x in (-math.pi / 2, math.pi / 2):
            ax.axvline(x, color="w", lw=1.2, ls="--")
        for y in (-math.pi, math.pi - 1e-9):
            ax.axhline(y, color="r", lw=2.0)
        ax.set_title(titles[key], fontsize=10)
        ax.set_xlabel("psi0 = theta0 - phi0 [rad]")
        ax.set_ylabel("alpha0 [rad]")
    fig.suptitle(
        f"Atlas of law (19), beta = {atlas.beta:g}: white dashed b1 = 0 "
        "(psi0 = +-pi/2), red alpha0 = +-pi",
        fontsize=11,
    )
    return fig


def write_atlas(atlas: Atlas, out: Path) -> None:
    """Write ``atlas.npz``, ``atlas.png``, ``atlas.svg`` and ``atlas.md`` into ``out``."""
    save_npz(atlas, out / "atlas.npz")
    fig = plot_atlas(atlas)
    save_figure(fig, out / "atlas.png", dpi=110)
    save_figure(fig, out / "atlas.svg")
    plt.close(fig)
    atomic_write_text(out / "atlas.md", summary_markdown(atlas))
