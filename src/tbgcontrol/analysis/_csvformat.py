"""Double-double powers of ten for the compiled CSV I/O of ``tbg batch``
(:mod:`tbgcontrol.cli._columnar`, which reads and writes floats exactly as Python's
``float()`` and ``repr`` do).

``x * 10^q`` is formed in double-double arithmetic (relative error ~1e-32) from a table of
correctly rounded double-double powers of ten, ``q`` in ``[Q_MIN, Q_MAX]``.
"""

from __future__ import annotations

from fractions import Fraction
from functools import cache

import numpy as np

from ._kernel import _jit

Q_MIN, Q_MAX = -300, 300


@cache
def pow10_table() -> np.ndarray:
    """``10^q`` for ``q`` in ``[Q_MIN, Q_MAX]`` as double-doubles ``(hi, lo)``, exact to ~1e-32."""
    tab = np.empty((Q_MAX - Q_MIN + 1, 2))
    for q in range(Q_MIN, Q_MAX + 1):
        exact = Fraction(10) ** q
        hi = float(exact)
        lo = float(exact - Fraction(hi))
        tab[q - Q_MIN] = hi, lo
    return tab


@_jit()
def _split(a: float) -> tuple[float, float]:
    c = 134217729.0 * a
    hi = c - (c - a)
    return hi, a - hi


@_jit()
def _scaled(x: float, q: int, pow10: np.ndarray) -> tuple[float, float]:
    """``x * 10^q`` as a double-double ``(hi, lo)``, ``x > 0``."""
    ph = pow10[q - Q_MIN, 0]
    pl = pow10[q - Q_MIN, 1]
    p = x * ph
    xh, xl = _split(x)
    bh, bl = _split(ph)
    e = ((xh * bh - p) + xh * bl + xl * bh) + xl * bl
    e += x * pl
    s = p + e
    return s, e - (s - p)
