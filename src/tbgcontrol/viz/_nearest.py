"""An image artist for colour-mapped pixels drawn nearest-neighbour (the atlas's heatmaps).

:class:`~matplotlib.image.AxesImage` resamples even RGBA bytes through floats: to float32,
premultiplied by alpha, resampled by Agg, divided back and converted to bytes again (7 ms a
heatmap of the atlas, a fifth of what its PNG draws after the data). Nearest-neighbour needs
none of that: each screen pixel takes the data pixel under its centre, which is indexing.
:class:`NearestImage` does that for raster output of an axis-aligned image at magnification
1 (the PNG) and leaves every other case (vector files, zoomed output) to ``AxesImage``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.image import AxesImage
from matplotlib.transforms import Bbox, BboxBase, IdentityTransform


class NearestImage(AxesImage):
    """``AxesImage`` of ``(rows, cols, 4)`` uint8 pixels, drawn nearest-neighbour by indexing
    on raster output (same pixels as Agg's nearest filter but where a screen pixel's centre
    lies on a data pixel's edge to within 1/256 of a pixel)."""

    def make_image(self, renderer: Any, magnification: float = 1.0, unsampled: bool = False) -> Any:
        a = self.get_array()
        trans = self.get_transform()
        if (
            unsampled
            or magnification != 1.0
            or a is None
            or a.dtype != np.uint8
            or a.ndim != 3
            or a.shape[2] != 4
            or np.ma.is_masked(a)
            or self.get_alpha() is not None
            or not trans.is_affine
        ):
            return super().make_image(renderer, magnification, unsampled)
        m = trans.get_matrix()
        if m[0, 1] != 0 or m[1, 0] != 0:  # rotated or skewed: Agg's general resampler
            return super().make_image(renderer, magnification, unsampled)
        left, right, bottom, top = self.get_extent()
        (x_a, y_a), (x_b, y_b) = trans.transform([[left, bottom], [right, top]])
        data = Bbox.from_extents(min(x_a, x_b), min(y_a, y_b), max(x_a, x_b), max(y_a, y_b))
        figure = self.get_figure(root=True)
        clip: BboxBase
        if self.get_clip_on():
            clip = self.get_clip_box() or self.axes.bbox
        elif figure is not None:
            clip = figure.bbox
        else:
            return super().make_image(renderer, magnification, unsampled)
        shown = Bbox.intersection(data, clip)
        if shown is None:
            return None, 0, 0, None
        # the screen pixels covered, rounded as AxesImage rounds them
        x0 = math.floor(shown.x0 + 0.5)
        y0 = math.ceil(shown.y0 - 0.5 - 1e-8)
        x1 = math.floor(shown.x1 + 0.5 + 1e-8)
        y1 = math.ceil(shown.y1 - 0.5)
        if x1 <= x0 or y1 <= y0:
            return None, 0, 0, None
        n_rows, n_cols = a.shape[:2]
        # the data pixel under each screen pixel's centre; data row 0 at the bottom
        # (origin "lower") or the top, data column 0 at the left unless the extent is reversed
        fx = (np.arange(x0, x1) + 0.5 - x_a) / (x_b - x_a)
        fy = (np.arange(y0, y1) + 0.5 - y_a) / (y_b - y_a)
        cols = np.clip(np.floor(fx * n_cols).astype(np.intp), 0, n_cols - 1)
        rows = np.clip(np.floor(fy * n_rows).astype(np.intp), 0, n_rows - 1)
        if self.origin == "upper":
            rows = n_rows - 1 - rows
        out = a[rows[:, None], cols[None, :]]  # screen rows from the bottom, as AxesImage's
        return np.ascontiguousarray(out), x0, y0, IdentityTransform()
