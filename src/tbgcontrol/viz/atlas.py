"""The atlas figure (heatmaps of every field) and the atlas files (``tbg atlas``).

The figure is a plain :class:`~matplotlib.figure.Figure` (no pyplot, no global state) with a
fixed layout, so that each file format is rendered exactly once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from ..analysis.atlas import Atlas, save_npz, summary_markdown
from ..errors import TBGInputError
from ..io import atomic_write, atomic_write_text

#: Figure formats :func:`write_atlas` can write.
FORMATS = ("png", "svg", "pdf")


#: Ticks of the chart's axes (rad) and their labels: the singular set is at +-pi/2.
AXIS_TICKS = (-math.pi, -math.pi / 2, 0.0, math.pi / 2, math.pi)
AXIS_LABELS = ("-pi", "-pi/2", "0", "pi/2", "pi")


def log_ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    """About ``n`` ticks for a log colour scale on ``[lo, hi]`` (``0 < lo < hi``), rounded
    to two significant digits and kept inside."""
    out: list[float] = []
    for v in np.geomspace(lo, hi, n).tolist():
        t = float(f"{v:.2g}")
        if lo <= t <= hi and t not in out:
            out.append(t)
    return out or [lo]


#: The fields drawn, with their titles.
TITLES = {
    "peak_v": "peak |v|  [r0/tf]",
    "peak_omega": "peak |omega|  [1/tf]",
    "peak_accel": "peak |dv/dt|  [r0/tf^2]",
    "path_length": "path length  [r0]",
    "min_abs_b1": "min |b1| along the run",
    "turn": "heading turn theta_f - theta0  [rad]",
}


@dataclass
class AtlasFrame:
    """The atlas figure before its data: axes with ticks, titles, labels and the singular
    lines, and an axes for each colour bar (:func:`atlas_frame`)."""

    figure: Figure
    axes: list[Axes]
    colorbar_axes: list[Axes]


def atlas_frame(beta: float) -> AtlasFrame:
    """Everything of the figure that does not depend on the atlas's values (for ``beta``),
    so that it can be built while they are computed."""
    from matplotlib.colorbar import make_axes

    fig = Figure(figsize=(14, 8.5))
    axes = list(fig.subplots(2, 3).ravel())
    # a fixed layout: constrained layout would be solved again for every file written
    fig.subplots_adjust(left=0.045, right=0.985, bottom=0.065, top=0.92, wspace=0.28, hspace=0.3)
    caxes = []
    for i, (ax, key) in enumerate(zip(axes, TITLES, strict=True)):
        caxes.append(make_axes(ax, shrink=0.85)[0])
        for x in (-math.pi / 2, math.pi / 2):
            ax.axvline(x, color="w", lw=1.2, ls="--", zorder=3)
        for y in (-math.pi, math.pi - 1e-9):
            ax.axhline(y, color="r", lw=2.0, zorder=3)
        ax.set_xlim(-math.pi, math.pi)
        ax.set_ylim(-math.pi, math.pi)
        # fixed ticks, title and labels: nothing laid out again from the tick labels' boxes
        ax.set_xticks(AXIS_TICKS, AXIS_LABELS)
        ax.set_yticks(AXIS_TICKS, AXIS_LABELS)
        ax.set_title(TITLES[key], fontsize=10, y=1.01)
        ax.text(0.5, -0.09, "psi0 = theta0 - phi0 [rad]", transform=ax.transAxes,
                ha="center", va="top")  # fmt: skip
        if i % 3 == 0:
            ax.text(-0.13, 0.5, "alpha0 [rad]", transform=ax.transAxes, rotation=90,
                    ha="right", va="center")  # fmt: skip
    fig.suptitle(
        f"Atlas of law (19), beta = {beta:g}: white dashed b1 = 0 "
        "(psi0 = +-pi/2), red alpha0 = +-pi",
        fontsize=11,
    )
    return AtlasFrame(fig, axes, caxes)


def plot_atlas(atlas: Atlas, frame: AtlasFrame | None = None) -> Figure:
    """Heatmaps of every field with the singular set drawn (into ``frame`` if given, a frame
    of :func:`atlas_frame` for the same beta)."""
    frame = frame if frame is not None else atlas_frame(atlas.beta)
    fig = frame.figure
    ext = (-math.pi, math.pi, -math.pi, math.pi)
    for ax, cax, key in zip(frame.axes, frame.colorbar_axes, TITLES, strict=True):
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
                interpolation="nearest",
            )
        else:
            im = ax.imshow(
                data,
                origin="lower",
                extent=ext,
                aspect="auto",
                cmap="twilight" if key == "turn" else "viridis",
                interpolation="nearest",
            )
        cb = fig.colorbar(im, cax=cax)
        if isinstance(im.norm, LogNorm):  # a few plain labels: no mathtext, no minor ticks
            ticks = log_ticks(float(im.norm.vmin or 1.0), float(im.norm.vmax or 1.0))
            cb.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
            cb.ax.minorticks_off()
    return fig


def write_atlas(
    atlas: Atlas, out: Path, formats: Sequence[str] = ("png",), frame: AtlasFrame | None = None
) -> None:
    """Write ``atlas.npz``, ``atlas.md`` and the figure ``atlas.<fmt>`` for each of ``formats``.

    Parameters
    ----------
    atlas : Atlas
        The chart.
    out : Path
        Existing folder.
    formats : sequence of str
        Figure formats, of :data:`FORMATS` (PNG at 110 dpi); each is rendered once.
    frame : AtlasFrame, optional
        The figure's frame, built beforehand (:func:`atlas_frame` of the same beta).
    """
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise TBGInputError(f"figure format {bad[0]!r} unknown; one of {', '.join(FORMATS)}")
    save_npz(atlas, out / "atlas.npz")
    if formats:
        fig = plot_atlas(atlas, frame)
        for fmt in dict.fromkeys(formats):

            def render(tmp: Path, fmt: str = fmt) -> None:
                if fmt == "png":  # zlib level 1: a third of the encoding time, ~10% larger
                    fig.savefig(tmp, format=fmt, dpi=110, pil_kwargs={"compress_level": 1})
                else:
                    fig.savefig(tmp, format=fmt)

            atomic_write(out / f"atlas.{fmt}", render)
    atomic_write_text(out / "atlas.md", summary_markdown(atlas))
