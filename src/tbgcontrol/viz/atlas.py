"""The atlas figure (heatmaps of every field) and the atlas files (``tbg atlas``).

The figure is a plain :class:`~matplotlib.figure.Figure` (no pyplot, no global state) with a
fixed layout, so that each file format is rendered exactly once. It is made in three parts,
so that ``tbg atlas`` can spread them over its two processes and over the wait for the data:

- :func:`field_images`: each field colour-mapped to RGBA pixels, with its colour scale. It
  needs only :mod:`matplotlib.colors` (not the figure machinery), so the process that
  computed the atlas makes them.
- :func:`atlas_frame`: everything that does not depend on the data (axes, ticks, titles,
  labels, the singular lines), and :func:`draw_frame`, which renders that much of the PNG
  while the data is still being computed.
- :func:`plot_atlas` puts the images and colour bars in; :func:`write_atlas` writes the
  files, the PNG by drawing only what the frame held back onto the frame's pixels.

Nothing of matplotlib is imported by this module itself: each function imports what it uses.
"""

from __future__ import annotations

import math
import struct
import sys
import zlib
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..analysis.atlas import Atlas, save_npz, summary_markdown
from ..errors import TBGInputError
from ..io import atomic_write, atomic_write_bytes, atomic_write_text

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

#: Figure formats :func:`write_atlas` can write.
FORMATS = ("png", "svg", "pdf")
#: Resolution of the PNG (dots per inch; the figure is 14 x 8.5 in).
PNG_DPI = 110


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
#: Fields on a log colour scale (when all their finite values are > 0).
LOG_FIELDS = ("peak_v", "peak_omega", "peak_accel", "path_length")


@dataclass
class FieldImage:
    """One field of the atlas as the figure shows it (:func:`field_images`).

    ``rgba`` is ``(n_alpha0, n_psi0, 4)`` uint8, row 0 at ``alpha0 = -pi`` (drawn with
    ``origin="lower"``); non-finite values (and values <= 0 on a log scale) are transparent.
    The colour scale runs from ``vmin`` to ``vmax`` (log or linear) in colour map ``cmap``.
    """

    key: str
    rgba: np.ndarray
    log: bool
    vmin: float
    vmax: float
    cmap: str


def field_images(atlas: Atlas) -> list[FieldImage]:
    """Every field of :data:`TITLES` colour-mapped, with its colour scale.

    The log fields run from their smallest finite value to the 99.5th percentile (the
    singular set's peaks would squash the rest); the others over their finite range. The
    pixels are those ``imshow`` makes from the values with the same norm and colour map
    (nearest-neighbour sampling commutes with colour-mapping).
    """
    import matplotlib
    from matplotlib.colors import LogNorm, Normalize

    out = []
    for key in TITLES:
        data = np.asarray(getattr(atlas, key), dtype=np.float64).T  # rows: alpha0
        finite = data[np.isfinite(data)]
        masked = np.ma.masked_invalid(data)
        norm: Normalize
        if key in LOG_FIELDS and finite.size and np.all(finite > 0):
            lo, hi = float(np.min(finite)), float(np.percentile(finite, 99.5))
            norm, cmap = LogNorm(vmin=lo, vmax=max(hi, lo * 1.0001)), "viridis"
        else:
            norm, cmap = Normalize(), "twilight" if key == "turn" else "viridis"
            norm.autoscale_None(masked)  # as imshow does: (0, 0) if nothing is finite
        rgba = matplotlib.colormaps[cmap](norm(masked), bytes=True)
        vmin, vmax = float(norm.vmin or 0.0), float(norm.vmax or 0.0)
        out.append(FieldImage(key, rgba, isinstance(norm, LogNorm), vmin, vmax, cmap))
    return out


#: The figure's fixed layout (figure fractions; constrained layout would be solved again for
#: every file written): a 2 x 3 grid of cells; each cell holds a heatmap and, to its right, its
#: colour bar, as ``Figure.subplots_adjust`` and ``colorbar.make_axes(shrink=0.85)`` place them.
FIGSIZE = (14.0, 8.5)
GRID = {"left": 0.045, "right": 0.985, "bottom": 0.065, "top": 0.92, "wspace": 0.28, "hspace": 0.3}
COLORBAR = {"fraction": 0.15, "pad": 0.05, "shrink": 0.85, "aspect": 20.0}

Rect = tuple[float, float, float, float]


def atlas_layout() -> list[tuple[Rect, Rect]]:
    """Per field, in :data:`TITLES` order (rows from the top), the rectangles
    ``(left, bottom, width, height)`` of its heatmap and of its colour bar."""
    g, c = GRID, COLORBAR
    cell_w = (g["right"] - g["left"]) / (3 + 2 * g["wspace"])
    cell_h = (g["top"] - g["bottom"]) / (2 + g["hspace"])
    out = []
    for i in range(6):
        row, col = divmod(i, 3)
        x0 = g["left"] + col * cell_w * (1 + g["wspace"])
        y0 = g["top"] - (row + 1) * cell_h - row * cell_h * g["hspace"]
        heatmap = (x0, y0, cell_w * (1 - c["fraction"] - c["pad"]), cell_h)
        bar_h = c["shrink"] * cell_h  # the bar: 1/aspect as wide as tall, on the page
        bar_w = bar_h * FIGSIZE[1] / (c["aspect"] * FIGSIZE[0])
        bar = (x0 + cell_w * (1 - c["fraction"]), y0 + (1 - c["shrink"]) / 2 * cell_h, bar_w, bar_h)
        out.append((heatmap, bar))
    return out


@dataclass
class AtlasFrame:
    """The atlas figure before its data (:func:`atlas_frame`): the heatmaps' axes with ticks,
    titles, labels and the singular lines, and the place of each colour bar.

    After :func:`draw_frame`, ``canvas`` holds the PNG's pixels of everything but the
    ``held`` artists (the singular lines and the axes' spines, which are drawn over the
    images); :func:`plot_atlas` adds the images and the colour bars (``bars``: their
    artists) and :func:`png_bytes` draws what is missing onto those pixels.
    """

    figure: Figure
    axes: list[Axes]
    colorbar_rects: list[Rect]
    canvas: FigureCanvasAgg | None = None
    held: list[Artist] = field(default_factory=list)
    bars: list[Artist] = field(default_factory=list)
    dpi: float = 0.0  # the figure's own, while draw_frame has set PNG_DPI


def atlas_frame(beta: float) -> AtlasFrame:
    """Everything of the figure that does not depend on the atlas's values (for ``beta``),
    so that it can be built while they are computed."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=FIGSIZE)
    fig.suppressComposite = True  # the colour ramps: one image each in a vector file too
    axes, rects = [], []
    for i, (key, (heatmap, bar)) in enumerate(zip(TITLES, atlas_layout(), strict=True)):
        ax = fig.add_axes(heatmap)
        axes.append(ax)
        rects.append(bar)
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
    return AtlasFrame(fig, axes, rects)


def draw_frame(frame: AtlasFrame) -> None:
    """Render the frame's part of the PNG now (into ``frame.canvas``): all but the artists
    that lie over the images, which wait for the data with the images and colour bars."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    held: list[Artist] = []
    for ax in frame.axes:
        held += [*ax.lines, *ax.spines.values()]
    for artist in held:
        artist.set_visible(False)
    dpi = frame.figure.dpi
    try:
        frame.figure.set_dpi(PNG_DPI)
        canvas = FigureCanvasAgg(frame.figure)
        canvas.draw()  # type: ignore[no-untyped-call]
    finally:
        for artist in held:
            artist.set_visible(True)
    frame.canvas, frame.held, frame.dpi = canvas, held, dpi


def plot_atlas(
    atlas: Atlas, frame: AtlasFrame | None = None, images: Sequence[FieldImage] | None = None
) -> Figure:
    """Heatmaps of every field with the singular set drawn (into ``frame`` if given, a frame
    of :func:`atlas_frame` for the same beta; ``images``: :func:`field_images` of ``atlas``
    if already made)."""
    from ._nearest import NearestImage

    frame = frame if frame is not None else atlas_frame(atlas.beta)
    images = images if images is not None else field_images(atlas)
    ext = (-math.pi, math.pi, -math.pi, math.pi)
    for ax, rect, img in zip(frame.axes, frame.colorbar_rects, images, strict=True):
        # imshow(img.rgba, origin="lower", extent=ext, interpolation="nearest"), drawn by
        # indexing rather than Agg's float resampler
        heatmap = NearestImage(ax, origin="lower", extent=ext, interpolation="nearest")
        heatmap.set_data(img.rgba)
        heatmap.set_clip_path(ax.patch)
        ax.add_image(heatmap)
        frame.bars += colorbar(frame.figure, rect, img)
    return frame.figure


def colorbar(fig: Figure, rect: Rect, img: FieldImage) -> list[Artist]:
    """The colour bar of ``img`` in ``rect`` (figure fractions), added to ``fig``; returns its
    artists.

    It looks as ``Figure.colorbar`` draws one, but is made of four plain artists (the colour
    ramp, its outline, the tick marks, a text per label) instead of an axes with its axis
    machinery (the atlas's six: 0.06 s to make and draw here, against 0.20 s). Ticks: on a
    log scale a few round values (:func:`log_ticks`, plain labels); on a linear one
    matplotlib's default locator and formatter for an axis of the bar's length (whole values,
    ``%.12g``, where that formatter would need an offset or a factor written above the bar).
    """
    import matplotlib as mpl
    from matplotlib.image import BboxImage
    from matplotlib.lines import Line2D
    from matplotlib.markers import TICKRIGHT
    from matplotlib.patches import Rectangle
    from matplotlib.ticker import MaxNLocator, ScalarFormatter
    from matplotlib.transforms import Bbox, TransformedBbox, offset_copy

    rc = mpl.rcParams
    x, y, w, h = rect
    cmap = mpl.colormaps[img.cmap]
    ramp = BboxImage(
        TransformedBbox(Bbox.from_bounds(x, y, w, h), fig.transFigure),
        interpolation="nearest",
        origin="lower",
    )
    ramp.set_data(cmap(np.arange(cmap.N), bytes=True)[:, None, :])  # one band per colour
    outline = Rectangle(
        (x, y), w, h, transform=fig.transFigure, fill=False,
        linewidth=rc["axes.linewidth"], edgecolor=rc["axes.edgecolor"],
    )  # fmt: skip
    if img.log:
        values = log_ticks(img.vmin, img.vmax)
        lo, hi = math.log10(img.vmin), math.log10(img.vmax)
        where = [(math.log10(v) - lo) / (hi - lo) for v in values]
        labels = [f"{v:g}" for v in values]
    else:
        lo, hi = _nonsingular(img.vmin, img.vmax)
        size = mpl.font_manager.FontProperties(size=rc["ytick.labelsize"]).get_size_in_points()
        space = max(int(h * FIGSIZE[1] * 72 / (2 * size)), 1)  # YAxis.get_tick_space
        ticks = MaxNLocator(nbins=space, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
        tol = 1e-10 * (hi - lo)
        values = [float(v) for v in ticks if lo - tol <= v <= hi + tol]
        fmt = ScalarFormatter()
        fmt.create_dummy_axis()
        assert fmt.axis is not None
        fmt.axis.set_view_interval(lo, hi)  # the formatter's offset and digits see the range
        labels = fmt.format_ticks(values)
        if fmt.get_offset():  # no offset or factor text above the bar: whole labels instead
            labels = [f"{v:.12g}" for v in values]
        where = [(v - lo) / (hi - lo) for v in values]
    ys = [y + f * h for f in where]
    color = rc["ytick.color"]
    label_color = color if rc["ytick.labelcolor"] == "inherit" else rc["ytick.labelcolor"]
    tick: Any = TICKRIGHT  # a tick mark to the right: matplotlib's marker 1
    marks = Line2D(
        [x + w] * len(ys), ys, transform=fig.transFigure, linestyle="none", marker=tick,
        markersize=rc["ytick.major.size"], markeredgewidth=rc["ytick.major.width"], color=color,
    )  # fmt: skip
    beside = offset_copy(
        fig.transFigure, fig=fig, x=rc["ytick.major.size"] + rc["ytick.major.pad"], units="points"
    )
    artists: list[Artist] = [ramp, outline, marks]
    for f, text in zip(ys, labels, strict=True):
        label = fig.text(x + w, f, text, transform=beside, ha="left", va="center_baseline",
                         fontsize=rc["ytick.labelsize"], color=label_color)  # fmt: skip
        artists.append(label)
    for artist in artists[:3]:
        fig.add_artist(artist)
    return artists


def _nonsingular(lo: float, hi: float, expander: float = 0.1) -> tuple[float, float]:
    """The range a colour bar shows for ``[lo, hi]``: widened by ``expander`` (of the
    values, or absolute around 0) when empty, as ``Figure.colorbar`` widens it."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return -expander, expander
    lo, hi = min(lo, hi), max(lo, hi)
    big = max(abs(lo), abs(hi))
    if big < 1e6 / 1e-15 * sys.float_info.min or (hi - lo <= big * 1e-15 and big == 0):
        return -expander, expander
    if hi - lo <= big * 1e-15:
        return lo - expander * abs(lo), hi + expander * abs(hi)
    return lo, hi


def png_bytes(fig: Figure, frame: AtlasFrame | None = None) -> bytes:
    """The PNG of ``fig`` at :data:`PNG_DPI`.

    With ``frame`` drawn by :func:`draw_frame` (and the data plotted into it since), only
    what it lacks is drawn, onto its pixels: per axes the image, singular lines and spines
    in the order ``Axes.draw`` takes them (by zorder), then the colour bars. Nothing the
    frame drew overlaps these, so the pixels are those of a whole draw.
    """
    dpi = fig.dpi
    try:
        if frame is not None and frame.canvas is not None:
            canvas = frame.canvas
            renderer = canvas.get_renderer()  # type: ignore[no-untyped-call]
            for ax in frame.axes:
                over = [*ax.images, *ax.lines, *ax.spines.values()]
                for artist in sorted(over, key=lambda a: a.get_zorder()):
                    artist.draw(renderer)
            for artist in frame.bars:
                artist.draw(renderer)
            frame.canvas = None  # its pixels are now the whole figure's
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            fig.set_dpi(PNG_DPI)
            canvas = FigureCanvasAgg(fig)
            canvas.draw()  # type: ignore[no-untyped-call]
        pixels = np.asarray(canvas.buffer_rgba())  # type: ignore[no-untyped-call]
        return encode_png(pixels, PNG_DPI)
    finally:
        fig.set_dpi(frame.dpi if frame is not None and frame.dpi else dpi)


def _deflate(rows: np.ndarray, parts: int = 2) -> bytes:
    """``zlib.compress(rows, 1)``'s format, compressed in ``parts`` threads (zlib releases the
    GIL): each part a raw deflate stream ending on a byte boundary (a full flush), joined
    under one zlib header and the Adler-32 of the whole."""
    data = memoryview(rows.tobytes())
    cuts = [len(data) * k // parts for k in range(parts + 1)]

    def part(k: int) -> bytes:
        z = zlib.compressobj(1, zlib.DEFLATED, -15)
        last = k == parts - 1
        return z.compress(data[cuts[k] : cuts[k + 1]]) + z.flush(
            zlib.Z_FINISH if last else zlib.Z_FULL_FLUSH
        )

    with ThreadPoolExecutor(max_workers=parts) as pool:
        body = b"".join(pool.map(part, range(parts)))
    return b"\x78\x01" + body + struct.pack(">I", zlib.adler32(data))


def encode_png(rgba: np.ndarray, dpi: float) -> bytes:
    """A PNG file of 8-bit RGBA pixels (rows top first), zlib level 1 without row filters
    (a figure's flat colours compress about as well that way, in a third of the time)."""
    import matplotlib

    h, w, _ = rgba.shape
    rows = np.empty((h, 1 + 4 * w), dtype=np.uint8)
    rows[:, 0] = 0  # filter type None
    rows[:, 1:] = rgba.reshape(h, 4 * w)

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    ppm = int(dpi / 0.0254 + 0.5)  # pixels per metre, as PIL writes it
    software = f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"
    return b"".join(
        [
            b"\x89PNG\r\n\x1a\n",
            chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)),
            chunk(b"tEXt", b"Software\0" + software.encode("latin-1")),
            chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1)),
            chunk(b"IDAT", _deflate(rows)),
            chunk(b"IEND", b""),
        ]
    )


def write_atlas(
    atlas: Atlas,
    out: Path,
    formats: Sequence[str] = ("png",),
    frame: AtlasFrame | None = None,
    images: Sequence[FieldImage] | None = None,
) -> None:
    """Write ``atlas.npz``, ``atlas.md`` and the figure ``atlas.<fmt>`` for each of ``formats``.

    Parameters
    ----------
    atlas : Atlas
        The chart.
    out : Path
        Existing folder.
    formats : sequence of str
        Figure formats, of :data:`FORMATS` (PNG at :data:`PNG_DPI`); each is rendered once.
    frame : AtlasFrame, optional
        The figure's frame, built beforehand (:func:`atlas_frame` of the same beta), maybe
        drawn (:func:`draw_frame`).
    images : sequence of FieldImage, optional
        :func:`field_images` of ``atlas``, if made beforehand.
    """
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise TBGInputError(f"figure format {bad[0]!r} unknown; one of {', '.join(FORMATS)}")
    save_npz(atlas, out / "atlas.npz")
    if formats:
        fig = plot_atlas(atlas, frame, images)
        # the PNG first: a drawn frame holds its pixels (at PNG_DPI)
        for fmt in sorted(dict.fromkeys(formats), key=lambda f: f != "png"):
            if fmt == "png":
                atomic_write_bytes(out / "atlas.png", png_bytes(fig, frame))
            else:

                def render(tmp: Path, fmt: str = fmt) -> None:
                    fig.savefig(tmp, format=fmt)

                atomic_write(out / f"atlas.{fmt}", render)
    atomic_write_text(out / "atlas.md", summary_markdown(atlas))
