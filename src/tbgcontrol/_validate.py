"""Input checks shared by every module; each raises :class:`TBGInputError` naming the value.

Numbers are numbers: text (``"2"``), bytes and booleans are refused wherever a number or a
pose is wanted, so that a value read from a file or typed on a command line is converted
explicitly, where it is read (:func:`text_float`), never silently deep inside.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import TBGInputError

FloatArray = NDArray[np.float64]

#: What is never taken for a number (``float("2")`` and ``float(True)`` work, on purpose not).
_NOT_NUMBERS = (str, bytes, bytearray, bool, np.bool_, complex, np.complexfloating)
#: dtype kinds of arrays that are not real numbers: bool, complex, text, bytes, structured.
_BAD_KINDS = "bcUSV"
#: Longest text of a value quoted in a message.
_SHOW = 80


def show(value: Any) -> str:
    """``repr(value)`` cut to 80 characters, for messages that quote a bad value."""
    text = repr(value)
    return text if len(text) <= _SHOW else text[: _SHOW - 3] + "..."


def _refuse_non_numbers(value: Any, name: str, whole: Any) -> None:
    """Raise naming ``name`` if ``value`` holds text, bytes, a bool or None (nested too)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in _BAD_KINDS:
            raise TBGInputError(
                f"{name} must hold numbers, got an array of {value.dtype} in {show(whole)}"
            )
        if value.dtype.kind == "O":
            for item in value.flat:
                _refuse_non_numbers(item, name, whole)
    elif isinstance(value, list | tuple):
        for item in value:
            _refuse_non_numbers(item, name, whole)
    elif value is None or isinstance(value, _NOT_NUMBERS):
        where = "" if value is whole else f" in {show(whole)}"
        raise TBGInputError(
            f"{name} must hold numbers, got {type(value).__name__} {show(value)}{where}"
        )


def real_array(value: ArrayLike, name: str, *, finite: bool = True) -> FloatArray:
    """``value`` as a float array; text, bytes, bools, None and NaN refused, naming ``name``.

    Parameters
    ----------
    value : array_like
        Numbers, nested sequences of numbers or a numeric array.
    name : str
        The argument's name, for the message.
    finite : bool
        Refuse ``+-inf`` too (NaN is always refused).

    Returns
    -------
    ndarray
        ``float64``, the shape of ``value``.
    """
    _refuse_non_numbers(value, name, value)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise TBGInputError(f"{name} must be numeric, got {show(value)}") from None
    if not (np.isfinite(arr).all() if finite else not np.isnan(arr).any()):
        bad = ~np.isfinite(arr) if finite else np.isnan(arr)
        said = "be finite" if finite else "not be NaN"
        where = f" in {show(value)}" if arr.ndim else ""
        raise TBGInputError(f"{name} must {said}, got {float(arr[bad].flat[0])!r}{where}")
    return arr


def finite_float(value: Any, name: str) -> float:
    """Return ``value`` as a finite float or raise naming ``name``.

    A bool, text (``"2"``), bytes or an array with dimensions is not a number; text read from
    a file or a command line goes through :func:`text_float`.
    """
    if type(value) is float:  # the common case, first (the robot loop checks every tick)
        out = value
    elif isinstance(value, _NOT_NUMBERS) or (
        isinstance(value, np.ndarray) and (value.ndim > 0 or value.dtype.kind not in "iuf")
    ):
        raise TBGInputError(f"{name} must be a number, got {show(value)}")
    else:
        try:
            out = float(value)
        except (TypeError, ValueError, OverflowError):
            raise TBGInputError(f"{name} must be a number, got {show(value)}") from None
    if not math.isfinite(out):
        raise TBGInputError(f"{name} must be finite, got {out!r}")
    return out


def text_float(text: str, name: str) -> float:
    """A number written as text (a CSV cell, a command-line word) as a finite float.

    The one place text becomes a number: ``float(text)`` (spaces around it allowed), then
    :func:`finite_float`. Raises :class:`TBGInputError` naming ``name``.
    """
    if not isinstance(text, str):
        raise TBGInputError(f"{name} must be text, got {show(text)}")
    try:
        value = float(text)
    except ValueError:
        raise TBGInputError(f"{name} must be a number, got {show(text)}") from None
    return finite_float(value, name)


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


#: How the pose-taking checks describe what they take.
POSES_SHAPE = "one pose (x, y, theta) of shape (3,) or poses of shape (..., 3)"


def poses(value: ArrayLike, name: str = "pose") -> FloatArray:
    """Return poses as a float array of shape ``(3,)`` or ``(..., 3)``; reject NaN/inf/shape.

    Text, bytes and bools (``(True, 0, 0)``) are refused, naming ``name``.
    """
    arr = real_array(value, name)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise TBGInputError(f"{name} must be {POSES_SHAPE}, got shape {arr.shape}")
    return arr


def single_pose(value: ArrayLike, name: str = "pose", hint: str = "") -> FloatArray:
    """Return one pose ``(x, y, theta)`` as a float array of shape ``(3,)``.

    ``hint`` is added to the message for several poses (say what to do instead).
    """
    arr = poses(value, name)
    if arr.shape != (3,):
        more = f" ({hint})" if hint and arr.ndim > 1 else ""
        raise TBGInputError(
            f"{name} must be one pose (x, y, theta) of shape (3,), got shape {arr.shape}{more}"
        )
    return arr


def pose_rows(value: ArrayLike, name: str = "poses") -> FloatArray:
    """Return one pose ``(3,)`` or ``N`` poses ``(N, 3)`` as an array of shape ``(N, 3)``.

    For functions that take a list of starts (one result per row): more dimensions are
    refused, naming ``name``, rather than flattened.
    """
    arr = poses(value, name)
    if arr.ndim > 2:
        raise TBGInputError(
            f"{name} must be one pose of shape (3,) or N poses of shape (N, 3), got shape "
            f"{arr.shape}"
        )
    return arr.reshape(-1, 3)
