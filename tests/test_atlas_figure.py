"""The atlas figure of ``tbg atlas``: its PNG writer, the frame drawn ahead of the data, the
colour-mapped fields, the heatmap artist and the plain colour bars against what matplotlib
draws for them, and the forked child's computation without scipy.linalg."""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys
import zlib
from typing import Literal

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.text import Text
from PIL import Image

from tbgcontrol.analysis.atlas import compute_atlas
from tbgcontrol.analysis.batch import integrate_reduced
from tbgcontrol.viz._nearest import NearestImage
from tbgcontrol.viz.atlas import (
    FIGSIZE,
    PNG_DPI,
    TITLES,
    FieldImage,
    _deflate,
    atlas_frame,
    atlas_layout,
    colorbar,
    draw_frame,
    encode_png,
    field_images,
    log_ticks,
    plot_atlas,
    png_bytes,
)

from ._clirun import sub_env


def _pixels(png: bytes) -> np.ndarray:
    with Image.open(io.BytesIO(png)) as im:
        return np.asarray(im.convert("RGBA"))


def _draw(fig: Figure) -> np.ndarray:
    canvas = FigureCanvasAgg(fig)
    canvas.draw()  # type: ignore[no-untyped-call]
    return np.asarray(canvas.buffer_rgba()).copy()  # type: ignore[no-untyped-call]


@pytest.mark.parametrize("shape", [(1, 1), (3, 7), (64, 101)])
def test_png_decodes_to_the_same_pixels(shape: tuple[int, int]) -> None:
    rgba = np.random.default_rng(7).integers(0, 256, size=(*shape, 4), dtype=np.uint8)
    png = encode_png(rgba, 110)
    np.testing.assert_array_equal(_pixels(png), rgba)  # PIL's decoder, not ours
    with Image.open(io.BytesIO(png)) as im:
        assert im.info["dpi"] == pytest.approx((110, 110), abs=0.01)
        assert im.info["Software"].startswith("Matplotlib")


@pytest.mark.parametrize("parts", [1, 2, 3, 5])
@pytest.mark.parametrize("size", [(1, 1), (2, 9), (97, 13)])
def test_deflate_in_parts_is_one_zlib_stream(parts: int, size: tuple[int, int]) -> None:
    rows = np.random.default_rng(parts).integers(0, 3, size=size).astype(np.uint8) * 80
    assert zlib.decompress(_deflate(rows, parts)) == rows.tobytes()


@pytest.mark.parametrize(
    ("origin", "extent"),
    [("lower", (-math.pi, math.pi, -math.pi, math.pi)), ("upper", (2.0, -1.0, 0.5, 7.0))],
)
def test_nearest_image_draws_what_axes_image_draws(
    origin: Literal["lower", "upper"], extent: tuple[float, float, float, float]
) -> None:
    """NearestImage against AxesImage (Agg's nearest filter) over sizes, resolutions and
    places, transparent pixels and a reversed axis included: the same pixels but where a
    screen pixel's centre falls on a data pixel's edge (Agg rounds it to 1/256 pixel)."""
    rng = np.random.default_rng(3)
    differ = total = 0
    for k in range(6):
        a = rng.integers(0, 256, size=(*rng.integers(2, 300, size=2), 4), dtype=np.uint8)
        a[..., 3] = np.where(rng.random(a.shape[:2]) < 0.1, 0, 255)
        drawn = []
        for kind in (AxesImage, NearestImage):
            fig = Figure(figsize=(3 + k % 5, 2 + k % 4), dpi=60 + 13 * k)
            ax = fig.add_axes((0.1 + 0.01 * k, 0.13, 0.7, 0.66))
            im = kind(ax, origin=origin, interpolation="nearest", extent=extent)
            im.set_data(a)
            im.set_clip_path(ax.patch)
            ax.add_image(im)
            ax.set_xlim(*extent[:2])
            ax.set_ylim(*extent[2:])
            drawn.append(_draw(fig).astype(int))
        diff = np.abs(drawn[0] - drawn[1]).max(axis=2)
        differ, total = differ + int(np.count_nonzero(diff)), total + diff.size
    assert differ <= 1e-3 * total


def test_frame_drawn_ahead_gives_the_whole_draw() -> None:
    """The PNG of a frame drawn before the data (the held-back artists drawn after) is the
    PNG of the finished figure drawn at once, pixel for pixel."""
    atlas = compute_atlas(0.6, 24)
    frame = atlas_frame(0.6)
    dpi = frame.figure.dpi
    draw_frame(frame)
    ahead = png_bytes(plot_atlas(atlas, frame, field_images(atlas)), frame)
    assert frame.figure.dpi == dpi  # back to the figure's own (for an SVG after)
    at_once = png_bytes(plot_atlas(atlas))
    a, b = _pixels(ahead), _pixels(at_once)
    assert a.shape == (round(FIGSIZE[1] * PNG_DPI), round(FIGSIZE[0] * PNG_DPI), 4)
    np.testing.assert_array_equal(a, b)
    assert np.unique(a.view(np.uint32)).size > 100  # the heatmaps are there


@pytest.mark.parametrize("beta", [0.3, 0.75])
def test_field_images_are_what_imshow_draws_of_the_values(beta: float) -> None:
    """Each field's pixels drawn as RGBA are those imshow draws from its values with the
    field's norm and colour map (beta 0.3: the acceleration is infinite everywhere)."""
    atlas = compute_atlas(beta, 16)
    for img in field_images(atlas):
        values = np.asarray(getattr(atlas, img.key), dtype=np.float64).T
        norm = (LogNorm if img.log else Normalize)(img.vmin, img.vmax)
        drawn = []
        for data, scale in ((values, norm), (img.rgba, None)):
            fig = Figure(figsize=(2, 2), dpi=50)
            ax = fig.add_axes((0, 0, 1, 1))
            ax.imshow(data, origin="lower", aspect="auto", interpolation="nearest", norm=scale,
                      cmap=img.cmap if scale else None)  # fmt: skip
            drawn.append(_draw(fig))
        np.testing.assert_array_equal(drawn[0], drawn[1], err_msg=img.key)
        finite = values[np.isfinite(values)]
        if img.log:
            assert img.vmin == finite.min() and img.vmax <= finite.max()
        elif finite.size:
            assert (img.vmin, img.vmax) == (finite.min(), finite.max())
        else:  # nothing to show: transparent, the range matplotlib gives an empty one
            assert not img.rgba[..., 3].any() and img.vmin == img.vmax == 0.0


@pytest.mark.parametrize(
    ("log", "vmin", "vmax", "cmap"),
    [
        (False, 0.0, 1.0, "viridis"),
        (False, -2 * math.pi, 2 * math.pi, "twilight"),
        (False, 0.0, 0.0, "viridis"),  # nothing finite: matplotlib shows -0.1 .. 0.1
        (False, 3.0, 3.0, "viridis"),
        (True, 1.2706, 5.6144, "viridis"),
        (True, 0.0213, 13.7, "viridis"),
    ],
)
def test_colorbar_looks_as_matplotlibs(log: bool, vmin: float, vmax: float, cmap: str) -> None:
    """The plain colour bar against ``Figure.colorbar`` in the same place: the same tick
    marks and labels to the pixel; the colour ramp within one level of 255."""
    rect = atlas_layout()[4][1]
    ours = Figure(figsize=FIGSIZE, dpi=PNG_DPI)
    rgba = np.zeros((2, 2, 4), np.uint8)
    colorbar(ours, rect, FieldImage("f", rgba, log, vmin, vmax, cmap))
    theirs = Figure(figsize=FIGSIZE, dpi=PNG_DPI)
    norm = (LogNorm if log else Normalize)(vmin, vmax)
    cb = theirs.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=theirs.add_axes(rect))
    if log:  # the labels the atlas has always had on a log scale
        ticks = log_ticks(vmin, vmax)
        cb.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
        cb.ax.minorticks_off()
    a, b = _draw(ours).astype(int), _draw(theirs).astype(int)
    x, y, w, h = rect
    height, width = a.shape[:2]
    inside = np.zeros(a.shape[:2], bool)  # the ramp, up to and under its outline
    inside[math.floor(height * (1 - y - h)) - 1 : math.ceil(height * (1 - y)) + 1,
           math.floor(width * x) - 1 : math.ceil(width * (x + w)) + 1] = True  # fmt: skip
    diff = np.abs(a - b).max(axis=2)
    assert diff[~inside].max() == 0
    assert diff[inside].max() <= 1
    assert (a[~inside] != 255).any()  # labels were drawn


@pytest.mark.parametrize(("vmin", "vmax"), [(1e-9, 3e-8), (1e6, 1e6 + 5), (-7e7, 9e7)])
def test_colorbar_labels_stand_alone(vmin: float, vmax: float) -> None:
    """Where matplotlib's formatter would write an offset or a factor above the bar, the
    labels are whole values instead: distinct, in range, in order, read back as numbers."""
    fig = Figure(figsize=FIGSIZE, dpi=PNG_DPI)
    img = FieldImage("f", np.zeros((2, 2, 4), np.uint8), False, vmin, vmax, "viridis")
    texts = [a.get_text() for a in colorbar(fig, atlas_layout()[0][1], img) if isinstance(a, Text)]
    values = [float(t.replace("\u2212", "-")) for t in texts]
    assert len(values) >= 3 and values == sorted(set(values))
    assert vmin <= values[0] and values[-1] <= vmax


def test_the_childs_computation_needs_no_scipy_linalg() -> None:
    """What the forked child of ``tbg atlas`` computes, in a fresh interpreter: the kernel
    compiled (where numba is installed) and scipy.linalg never imported; the atlas the numpy
    engine gives here at sampled grid points, the images of all six fields."""
    code = (
        "import sys, json, numpy as np\n"
        "from tbgcontrol.cli.atlas import _atlas_and_images\n"
        "atlas, images = _atlas_and_images(0.7, 256, 1)\n"  # 256^2: numba by 'auto'
        "from tbgcontrol.analysis import _kernel as K\n"
        "print(json.dumps(['scipy.linalg' in sys.modules, K.HAVE_NUMBA == K.state['compiled_ran'],"
        " [i.key for i in images], atlas.peak_v.ravel()[::997].tolist()]))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=sub_env(), timeout=120, check=True)  # fmt: skip
    loaded, compiled, keys, peaks = json.loads(res.stdout)
    assert not loaded and compiled and keys == list(TITLES)
    axis = np.linspace(-np.pi, np.pi, 256, endpoint=False)
    psi, alpha = (g.ravel()[::997] for g in np.meshgrid(axis, axis, indexing="ij"))
    here = integrate_reduced(psi, alpha, 0.7, engine="numpy").peak_v
    np.testing.assert_allclose(peaks, here, rtol=1e-12)
