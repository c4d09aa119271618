"""Input checks shared by every module; each raises :class:`TBGInputError` naming the value."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import TBGInputError

FloatArray = NDArray[np.float64]


def finite_float(value: Any, name: str) -> float:
    """Return ``value`` as a finite float or raise naming ``name`` (a bool is not a number)."""
    if isinstance(value, bool | np.bool_):
        raise TBGInputError(f"{name} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise TBGInputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise TBGInputError(f"{name} must be finite, got {out!r}")
    return out


def positive_float(value: Any, name: str) -> float:
    """Return ``value`` as a finite float > 0 or raise naming ``name``."""
    out = finite_float(value, name)
    if out <= 0.0:
        raise TBGInputError(f"{name} must be > 0, got {out!r}")
    return out


def nonnegative_float(value: Any, name: str) -> float:
    """Return ``value`` as a finite float >= 0 or raise naming ``name``."""
    out = finite_float(value, name)
    if out < 0.0:
        raise TBGInputError(f"{name} must be >= 0, got {out!r}")
    return out


def seed_value(value: Any, name: str = "seed") -> int | None:
    """Return ``value`` as a random seed (``None``, or an integer >= 0) or raise naming
    ``name``."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TBGInputError(f"{name} must be an integer >= 0, got {value!r}")
    if value < 0:
        raise TBGInputError(f"{name} must be >= 0, got {int(value)!r}")
    return int(value)


def open_unit(value: Any, name: str) -> float:
    """Return ``value`` as a float in the open interval (0, 1) or raise naming ``name``."""
    out = finite_float(value, name)
    if not 0.0 < out < 1.0:
        raise TBGInputError(f"{name} must lie in the open interval (0, 1), got {out!r}")
    return out


def poses(value: ArrayLike, name: str = "pose") -> FloatArray:
    """Return poses as a float array of shape ``(3,)`` or ``(..., 3)``; reject NaN/inf/shape."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TBGInputError(f"{name} must be numeric (x, y, theta), got {value!r}") from None
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise TBGInputError(
            f"{name} must have shape (3,) or (N, 3) as (x, y, theta), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        bad = float(arr[~np.isfinite(arr)].ravel()[0])
        raise TBGInputError(f"{name} must be finite, got {bad!r} in {value!r}")
    return arr


def single_pose(value: ArrayLike, name: str = "pose") -> FloatArray:
    """Return one pose ``(x, y, theta)`` as a float array of shape ``(3,)``."""
    arr = poses(value, name)
    if arr.shape != (3,):
        raise TBGInputError(f"{name} must be one pose (x, y, theta), got shape {arr.shape}")
    return arr
