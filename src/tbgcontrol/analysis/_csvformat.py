"""Compiled CSV formatting of float tables (``tbg batch``): Python's ``repr`` of each float
(the shortest text that reads back to the same double), written by threads.

``repr(x)`` is the shortest decimal string that rounds to ``x``. For a double at most 17
significant digits are needed; the nearest 15-, 16- and 17-digit decimals of ``x`` are tried
in turn and the first that reads back to ``x`` is written (with ``d <= 15`` digits at most one
decimal of that length lies in the rounding interval of ``x``; for 16 and 17 the nearest one is
what ``repr`` picks). ``x * 10^q`` is formed in double-double arithmetic (error ~1e-32 relative)
from a table of correctly rounded double-double powers of ten, so the rounding and the
read-back decisions are exact unless ``x * 10^q`` lies within ~1e-16 of a tie, which for real
data does not happen; the tests compare the output with ``repr`` on millions of values. Values
outside ``[1e-280, 1e280]`` in magnitude (and subnormals) are left to Python's ``repr``.
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import cache

import numpy as np

from ._kernel import _jit, prange

Q_MIN, Q_MAX = -300, 300
#: Distance (in units of the last digit) from a tie or an interval edge below which the
#: double-double result is not trusted and Python's repr is used instead.
NEAR = 1e-6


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


#: Bytes reserved per row before compaction (9 floats of <= 24 characters, an int, ",ok\n").
ROW_WIDTH = 256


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


@_jit()
def _round_scaled(yh: float, yl: float) -> tuple[int, float]:
    """Nearest integer ``N`` to ``yh + yl`` (ties to even) and ``(yh + yl) - N``."""
    fl = math.floor(yh)
    r = (yh - fl) + yl
    fr = math.floor(r)
    n = np.int64(fl) + np.int64(fr)
    r -= fr
    if r > 0.5 or (r == 0.5 and n % 2 == 1):
        n += 1
        r -= 1.0
    return int(n), r


@_jit()
def _digits(x: float, pow10: np.ndarray, out: np.ndarray) -> tuple[int, int]:
    """Shortest round-trip digits of ``x > 0`` into ``out``: ``(n_digits, k)`` with
    ``x ~ 0.d1 d2 ... * 10^(k+1)`` (``k`` the exponent of the first digit)."""
    m, ex = math.frexp(x)
    half_up = math.ldexp(1.0, ex - 54)  # half an ulp above x
    half_dn = half_up * 0.5 if m == 0.5 else half_up
    k = math.floor(math.log10(x))
    # settle k: 10^14 <= x 10^(14-k) < 10^15 (log10 may be one off next to a power of ten)
    for _ in range(3):
        yh, yl = _scaled(x, 14 - k, pow10)
        if yh > 1e15 or (yh == 1e15 and yl >= 0.0):
            k += 1
        elif yh < 1e14 or (yh == 1e14 and yl < 0.0):
            k -= 1
        else:
            break
    n = 0
    nd = 17
    kk = k
    for d in (15, 16, 17):
        q = d - 1 - k
        yh, yl = _scaled(x, q, pow10)
        n, r = _round_scaled(yh, yl)  # r = y - n in (-1/2, 1/2]
        nd = d
        kk = k
        near_tie = abs(abs(r) - 0.5) < NEAR
        if d == 17:
            if near_tie:
                return -1, 0
            if n >= np.int64(10) ** 17:
                n //= 10
                kk = k + 1
            break
        # the rounding interval of x, scaled by 10^q, about y: (-hd, hu)
        hu = half_up * pow10[q - Q_MIN, 0] + half_up * pow10[q - Q_MIN, 1]
        hd = half_dn * pow10[q - Q_MIN, 0] + half_dn * pow10[q - Q_MIN, 1]
        diff = -r  # n - y
        if abs(diff - hu) < NEAR or abs(diff + hd) < NEAR:
            return -1, 0  # on the edge of the interval: exact arithmetic needed
        if not (-hd < diff < hu) and diff < 0.0 and half_dn < half_up:
            # x a power of two: its interval reaches twice as far up; the next decimal above
            diff += 1.0
            n += 1
            r -= 1.0
            near_tie = False
            if abs(diff - hu) < NEAR:
                return -1, 0
        if -hd < diff < hu:
            if near_tie and d == 16:
                return -1, 0
            if n >= np.int64(10) ** d:  # rounded up to the next power of ten
                n //= 10
                kk = k + 1
            break
    # strip trailing zeros
    while nd > 1 and n % 10 == 0:
        n //= 10
        nd -= 1
    for i in range(nd - 1, -1, -1):
        out[i] = 48 + n % 10
        n //= 10
    return nd, kk


@_jit()
def format_float(x: float, pow10: np.ndarray, buf: np.ndarray, pos: int, dig: np.ndarray) -> int:
    """Write ``repr(x)`` into ``buf`` at ``pos``; the new position, or -1 (left to Python)."""
    if x != x:
        buf[pos] = 110  # nan
        buf[pos + 1] = 97
        buf[pos + 2] = 110
        return pos + 3
    if x < 0.0 or (x == 0.0 and math.copysign(1.0, x) < 0.0):
        buf[pos] = 45
        pos += 1
        x = -x
    if x == math.inf:
        buf[pos] = 105
        buf[pos + 1] = 110
        buf[pos + 2] = 102
        return pos + 3
    if x == 0.0:
        buf[pos] = 48
        buf[pos + 1] = 46
        buf[pos + 2] = 48
        return pos + 3
    if x < 1e-280 or x > 1e280:
        return -1
    nd, k = _digits(x, pow10, dig)
    if nd < 0:
        return -1
    if -4 <= k < 16:  # fixed notation, at least one digit after the point
        if k < 0:
            buf[pos] = 48
            buf[pos + 1] = 46
            pos += 2
            for _ in range(-k - 1):
                buf[pos] = 48
                pos += 1
            for i in range(nd):
                buf[pos] = dig[i]
                pos += 1
        else:
            for i in range(k + 1):
                buf[pos] = dig[i] if i < nd else 48
                pos += 1
            buf[pos] = 46
            pos += 1
            if nd > k + 1:
                for i in range(k + 1, nd):
                    buf[pos] = dig[i]
                    pos += 1
            else:
                buf[pos] = 48
                pos += 1
        return pos
    buf[pos] = dig[0]
    pos += 1
    if nd > 1:
        buf[pos] = 46
        pos += 1
        for i in range(1, nd):
            buf[pos] = dig[i]
            pos += 1
    buf[pos] = 101  # e
    buf[pos + 1] = 43 if k >= 0 else 45
    pos += 2
    a = abs(k)
    if a >= 100:
        buf[pos] = 48 + a // 100
        pos += 1
    buf[pos] = 48 + (a // 10) % 10
    buf[pos + 1] = 48 + a % 10
    return pos + 2


@_jit(parallel=True)
def format_rows(
    table: np.ndarray, ints: np.ndarray, pow10: np.ndarray, buf: np.ndarray, lens: np.ndarray
) -> None:
    """Row ``i``: the floats of ``table[i]``, then ``ints[i]``, then ``ok``, comma separated and
    ended by a newline, at ``buf[i * ROW_WIDTH:]``; its length in ``lens[i]`` (-1: a float
    outside the compiled range, left to Python)."""
    n, m = table.shape
    for i in prange(n):
        dig = np.empty(20, dtype=np.uint8)
        pos = i * ROW_WIDTH
        for j in range(m):
            pos = format_float(table[i, j], pow10, buf, pos, dig)
            if pos < 0:
                break
            buf[pos] = 44
            pos += 1
        if pos < 0:
            lens[i] = -1
            continue
        v = ints[i]
        if v < 0:
            buf[pos] = 45
            pos += 1
            v = -v
        nd = 1
        t = v
        while t >= 10:
            t //= 10
            nd += 1
        for d in range(nd - 1, -1, -1):
            buf[pos + d] = 48 + v % 10
            v //= 10
        pos += nd
        buf[pos] = 44
        buf[pos + 1] = 111
        buf[pos + 2] = 107
        buf[pos + 3] = 10
        pos += 4
        lens[i] = pos - i * ROW_WIDTH


@_jit()
def compact(buf: np.ndarray, lens: np.ndarray, out: np.ndarray, offsets: np.ndarray) -> int:
    """Concatenate the rows of :func:`format_rows` (rows with ``lens < 0`` as empty) into
    ``out``; ``offsets[i]`` is where row ``i`` starts; returns the total length."""
    pos = 0
    for i in range(lens.size):
        offsets[i] = pos
        s = i * ROW_WIDTH
        for j in range(max(lens[i], 0)):
            out[pos + j] = buf[s + j]
        pos += max(lens[i], 0)
    offsets[lens.size] = pos
    return pos


def format_table(table: np.ndarray, ints: np.ndarray) -> tuple[bytes, np.ndarray]:
    """CSV rows ``repr(table[i, 0]),...,ints[i],ok`` for every row, and where each starts.

    Parameters
    ----------
    table : ndarray, shape (n, m)
        Floats, written as Python's ``repr`` writes them.
    ints : ndarray, shape (n,)
        One integer per row, written after the floats.

    Returns
    -------
    text : bytes
        The rows, each ended by a newline (ASCII).
    offsets : ndarray of int, shape (n + 1,)
        Row ``i`` is ``text[offsets[i]:offsets[i + 1]]``.
    """
    table = np.ascontiguousarray(table, dtype=np.float64)
    n = table.shape[0]
    buf = np.empty(n * ROW_WIDTH, dtype=np.uint8)
    lens = np.empty(n, dtype=np.int64)
    format_rows(table, np.ascontiguousarray(ints, dtype=np.int64), pow10_table(), buf, lens)
    out = np.empty(n * ROW_WIDTH, dtype=np.uint8)
    offsets = np.empty(n + 1, dtype=np.int64)
    total = compact(buf, lens, out, offsets)
    text = out[:total].tobytes()
    bad = np.flatnonzero(lens < 0)
    if bad.size:  # rare: splice Python's own repr in
        parts = []
        sizes = np.maximum(lens, 0)
        prev = 0
        for i in bad.tolist():
            parts.append(text[offsets[prev] : offsets[i]])
            row = (",".join(repr(float(v)) for v in table[i]) + f",{int(ints[i])},ok\n").encode()
            parts.append(row)
            sizes[i] = len(row)
            prev = i + 1
        parts.append(text[offsets[prev] :])
        text = b"".join(parts)
        offsets = np.concatenate([[0], np.cumsum(sizes)])
    return text, offsets
