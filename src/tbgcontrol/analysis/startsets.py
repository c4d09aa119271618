"""The standard start sets: the paper's starts (Figs 7-11) and the 64-start comparison set."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from .._validate import FloatArray, poses
from ..errors import TBGInputError

#: sqrt(50) m: the Fig. 8 / Fig. 11 start (sqrt 50, sqrt 50) lies on the 10 m circle.
SQ50 = math.sqrt(50.0)


def circle_starts(theta0: float) -> list[tuple[float, float, float]]:
    """The 8 starts of Figs 8-9: 45 deg steps on the 10 m circle, the singular two nudged."""
    out = []
    for k in range(8):
        phi = k * math.pi / 4
        x, y = 10 * math.cos(phi), 10 * math.sin(phi)
        if k % 4 == 0 and theta0 == math.pi / 2:  # on the x axis: b1 = 0
            x, y = (10.0, 1e-5) if k == 0 else (-10.0, -1e-5)
        if k % 4 == 2 and theta0 == 0.0:  # on the y axis: b1 = 0
            x, y = (1e-5, 10.0) if k == 2 else (-1e-5, -10.0)
        if abs(x) < 1e-12:
            x = 0.0
        if abs(y) < 1e-12:
            y = 0.0
        out.append((x, y, theta0))
    return out


def standard_starts(radius: float = 10.0) -> FloatArray:
    """64 starts: 8 positions at 45 deg on a circle of ``radius`` (m) x 8 headings at 45 deg.

    Positions on the axes are exact (``x`` or ``y`` = 0), so the exactly singular starts
    (``b1 = 0`` for the TBG law) are included.
    """
    out = []
    for i in range(8):
        phi = i * math.pi / 4
        x, y = radius * math.cos(phi), radius * math.sin(phi)
        x, y = (0.0 if abs(x) < 1e-12 else x), (0.0 if abs(y) < 1e-12 else y)
        out += [(x, y, j * math.pi / 4) for j in range(8)]
    return np.array(out)


def paper_starts() -> FloatArray:
    """The starts of the paper's Figs 7-11 (Fig. 11's start is one of Fig. 8's)."""
    rows = [
        (-10.0, 0.0, 0.0),
        *circle_starts(math.pi / 2),
        *circle_starts(0.0),
        (SQ50, SQ50, math.pi / 2),
    ]
    out: list[tuple[float, float, float]] = []
    for r in rows:  # Fig. 9 repeats Fig. 7's start, Fig. 11 one of Fig. 8's (up to rounding)
        if not any(np.allclose(r, o, rtol=0.0, atol=1e-12) for o in out):
            out.append(r)
    return np.array(out)


def load_starts(spec: str) -> FloatArray:
    """``"standard"``, ``"paper"``, or a CSV file with columns ``x,y,theta``."""
    if spec == "standard":
        return standard_starts()
    if spec == "paper":
        return paper_starts()
    path = Path(spec)
    if not path.is_file():
        raise TBGInputError(f"--set {spec!r} is neither 'standard', 'paper' nor a CSV file")
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames is None or not {"x", "y", "theta"} <= set(reader.fieldnames):
            raise TBGInputError(f"{spec}: the CSV needs columns x,y,theta, got {reader.fieldnames}")
        rows = []
        for k, row in enumerate(reader, start=2):
            try:
                rows.append([float(row["x"]), float(row["y"]), float(row["theta"])])
            except (TypeError, ValueError):
                raise TBGInputError(f"{spec}, line {k}: not a number in {row}") from None
    if not rows:
        raise TBGInputError(f"{spec}: no starts")
    return poses(np.array(rows), f"{spec} starts")
