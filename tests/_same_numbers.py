"""Two CSV outputs of two engines: the same rows, the same text, the same numbers.

The numpy engine's vectorised ``sin``, ``cos`` and ``arctan2`` are not libm's on CPUs with
AVX-512 (they differ by a unit in the last place), so the compiled path (libm's, one value at
a time) and the numpy path agree to the last bit on some machines only; elsewhere to a few
units in the last place. Every non-numeric cell (headers, status words, empty cells) must be
the same text.
"""

from __future__ import annotations

import math

#: relative and absolute tolerance of a numeric cell (absolute: a residue of a cancellation,
#: 1e-15 m or rad, is round-off on either path)
RTOL = 1e-12
ATOL = 1e-13


def _number(cell: str) -> float | None:
    try:
        return float(cell)
    except ValueError:
        return None


def assert_same_numbers(a: bytes, b: bytes) -> None:
    """``a`` and ``b`` have the same lines and cells, numbers within :data:`RTOL`/:data:`ATOL`
    (NaN matching NaN), and any other cell the same text."""
    la, lb = a.decode().split("\n"), b.decode().split("\n")
    assert len(la) == len(lb), (len(la), len(lb))
    for i, (ra, rb) in enumerate(zip(la, lb, strict=True)):
        if ra == rb:
            continue
        ca, cb = ra.split(","), rb.split(",")
        assert len(ca) == len(cb), (i, ra, rb)
        for x, y in zip(ca, cb, strict=True):
            if x == y:
                continue
            fx, fy = _number(x), _number(y)
            assert fx is not None and fy is not None, (i, x, y)
            assert math.isclose(fx, fy, rel_tol=RTOL, abs_tol=ATOL), (i, x, y)
