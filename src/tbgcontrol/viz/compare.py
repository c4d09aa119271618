"""Figures and files of a comparison (``tbg compare``): paths, speeds, metrics."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt

from ..analysis.compare import Comparison, summary_markdown
from ..io import atomic_write_text, csv_rows_text
from .plotting import save_figure


def write_outputs(cmp: Comparison, out: Path, fair: str | None) -> None:
    """Write runs.csv, summary.csv, summary.md and the figures into folder ``out``."""
    atomic_write_text(out / "runs.csv", csv_rows_text(cmp.rows))
    summ = cmp.summary()
    atomic_write_text(out / "summary.csv", csv_rows_text(summ))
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
