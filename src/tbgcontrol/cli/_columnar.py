"""Compiled columnar CSV I/O of ``tbg batch``: numbers in (on threads), rows out.

Loaded only with the compiled kernel (numba is running then anyway). Both halves give
exactly what Python gives, or leave the value to Python:

**Parsing** (:func:`parse_block`). A line is parsed here only if it is *plain*: comma-separated
fields, each wanted field a decimal number (``[+-]digits[.digits][e[+-]digits]``, at most 18
significant digits, spaces around it allowed) whose value is a normal double. Its value is
then exactly ``float()`` of the cell: ``m * 10^e`` (``m`` the integer of its digits) is
formed in double-double arithmetic (relative error ~1e-32) from correctly rounded
double-double powers of ten and rounded to the nearest double; when the exact value lies
within 1e-9 of a half-ulp of a tie between two doubles (never for real data), or anything
else is in the line (quotes, ``nan``, ``inf``, text, a missing field, a lone ``\\r``, ...),
the line is marked for Python, which applies the rule of record to it.

**Formatting** (:func:`format_rows`). Each float is written as ``repr`` writes it: the
shortest decimal that reads back to the same double (the nearest such if several).
``y = x 10^q`` is formed once, with ``10^16 <= y < 10^17``, as a double-double; with the
rounding interval of ``x`` scaled the same way, ``(y - hd, y + hu)`` with ``hu, hd`` between
0.555 and 11.1 units, the text keeps ``17 - j`` digits for the largest ``j`` such that a
multiple of ``10^j`` lies in the interval (the nearest one to ``y``). ``j = 0`` always
succeeds: the nearest integer is within 0.5 + 1e-15 of ``y`` and every half-width is at
least 0.555, so even where the rounding would be in doubt the 17 digits read back to ``x``.
A decision within 1e-6 units of an interval edge or of a tie between two candidates (only
for constructed values) is left to Python's ``repr``, as are magnitudes outside
``[1e-280, 1e280]``.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis._csvformat import Q_MIN, _scaled, pow10_table
from ..analysis._kernel import _jit, prange

#: Distance (in units of the 17th digit) from an interval edge or a tie below which the
#: double-double value is not trusted to decide and Python's ``repr`` is used instead.
NEAR = 1e-6
#: Bytes reserved per output row (9 floats of <= 24 characters, an int, ",ok\n").
ROW_WIDTH = 256
#: By the biased binary exponent ``e`` of a double: half its ulp, ``2^(e - 1076)``, and the
#: decimal exponent of its first digit or one less, ``floor((e - 1023) log10 2)``.
HALF_ULP = np.array([math.ldexp(1.0, e - 1076) for e in range(2048)])
K_LOW = np.array([math.floor((e - 1023) * math.log10(2.0)) for e in range(2048)], dtype=np.int64)
#: Largest decimal exponent parsed here (beyond it: Python).
E_MAX = 280


# -- formatting ---------------------------------------------------------------------------------
@_jit()
def _shortest(x: float, bits: np.uint64, pow10: np.ndarray) -> tuple[np.uint64, int, int]:
    """Shortest round-trip digits of ``x > 0`` (normal, within [1e-280, 1e280]; ``bits``
    its IEEE-754 bits): ``(digits as an integer, their number, k)``, ``k`` the decimal
    exponent of the first digit; a number of -1: undecided (left to Python)."""
    e = np.int64(bits >> np.uint64(52))  # the biased exponent (x > 0: no sign bit)
    half_up = HALF_ULP[e]  # half an ulp above x
    # below a power of two (no mantissa bits) the next double down is half as far
    half_dn = half_up * 0.5 if (bits & np.uint64(0xFFFFFFFFFFFFF)) == 0 else half_up
    # k, the exponent of the first digit: from the binary exponent (maybe one too small),
    # then against the power of ten above; the scaled value settles it next to that power
    k = K_LOW[e]
    k += 1 if x >= pow10[k + 1 - Q_MIN, 0] else 0
    yh, yl = _scaled(x, 16 - k, pow10)
    if yh > 1e17 or (yh == 1e17 and yl >= 0.0):
        k += 1
        yh, yl = _scaled(x, 16 - k, pow10)
    elif yh < 1e16 or (yh == 1e16 and yl < 0.0):
        k -= 1
        yh, yl = _scaled(x, 16 - k, pow10)
    q = 16 - k
    fl = math.floor(yh)
    r = (yh - fl) + yl
    fr = math.floor(r)
    y_int = np.uint64(np.int64(fl) + np.int64(fr))  # unsigned: divisions by 10 are cheap
    f = r - fr  # y = y_int + f, 0 <= f < 1
    hu = half_up * pow10[q - Q_MIN, 0]
    hd = half_dn * pow10[q - Q_MIN, 0]
    ten = np.uint64(10)
    best = y_int if f <= 0.5 else y_int + np.uint64(1)
    decided = abs(f - 0.5) >= NEAR  # a tie at 17 digits: only a shorter text decides it
    p = np.uint64(1)
    top = y_int  # y_int // 10^j
    for _ in range(16):
        p *= ten
        top //= ten
        low = top * p  # the multiple of 10^j below y
        dd = float(y_int - low) + f  # distance down to it
        du = float(p) - dd  # distance up to the next one
        if abs(dd - hd) < NEAR or abs(du - hu) < NEAR:
            return np.uint64(0), -1, 0
        down = dd < hd
        up = du < hu
        if not (down or up):
            break
        if down and up:
            if abs(dd - du) < NEAR:
                return np.uint64(0), -1, 0
            best = low if dd < du else low + p
        elif down:
            best = low
        else:
            best = low + p
        decided = True
    if not decided:
        return np.uint64(0), -1, 0
    n = best
    nd = 17
    if n >= np.uint64(100000000000000000):  # rounded up to 10^17
        n //= ten
        k += 1
    t = n // ten
    while nd > 1 and n - t * ten == 0:
        n = t
        t = n // ten
        nd -= 1
    return n, nd, k


@_jit()
def _put_digits(buf: np.ndarray, pos: int, n: np.uint64, nd: int) -> None:
    """The ``nd`` decimal digits of ``n`` at ``buf[pos:pos + nd]``."""
    ten = np.uint64(10)
    for i in range(pos + nd - 1, pos - 1, -1):
        t = n // ten
        buf[i] = np.uint8(n - t * ten) + np.uint8(48)
        n = t


@_jit()
def _put_float(x: float, bits: np.uint64, pow10: np.ndarray, buf: np.ndarray, pos: int) -> int:
    """Write ``repr(x)`` (``bits``: its IEEE-754 bits) into ``buf`` at ``pos``; the new
    position, or -1 (left to Python)."""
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
    n, nd, k = _shortest(x, bits & np.uint64(0x7FFFFFFFFFFFFFFF), pow10)
    if nd < 0:
        return -1
    if 0 <= k < 16:  # fixed notation, at least one digit after the point
        if nd <= k + 1:
            _put_digits(buf, pos, n, nd)
            pos += nd
            for _ in range(k + 1 - nd):
                buf[pos] = 48
                pos += 1
            buf[pos] = 46
            buf[pos + 1] = 48
            return pos + 2
        _put_digits(buf, pos + 1, n, nd)  # then the first k + 1 move left, the point after
        for i in range(k + 1):
            buf[pos + i] = buf[pos + 1 + i]
        buf[pos + k + 1] = 46
        return pos + nd + 1
    if -4 <= k < 0:
        buf[pos] = 48
        buf[pos + 1] = 46
        pos += 2
        for _ in range(-k - 1):
            buf[pos] = 48
            pos += 1
        _put_digits(buf, pos, n, nd)
        return pos + nd
    _put_digits(buf, pos + 1, n, nd)
    buf[pos] = buf[pos + 1]
    if nd > 1:
        buf[pos + 1] = 46
        pos += nd + 1
    else:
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


@_jit()
def _put_row(
    table: np.ndarray,
    bits: np.ndarray,
    i: int,
    ints: np.ndarray,
    pow10: np.ndarray,
    buf: np.ndarray,
    pos: int,
) -> int:
    """Row ``i`` (``repr`` of each float of ``table[i]``, ``ints[i]``, ``ok``, comma separated,
    a newline) at ``buf[pos:]``; the position after it, or -1 (a float left to Python)."""
    for j in range(table.shape[1]):
        pos = _put_float(table[i, j], bits[i, j], pow10, buf, pos)
        if pos < 0:
            return -1
        buf[pos] = 44
        pos += 1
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
    return pos + 4


@_jit()
def _format_rows(
    table: np.ndarray, ints: np.ndarray, pow10: np.ndarray, buf: np.ndarray, lens: np.ndarray
) -> int:
    """The rows one after the other in ``buf``, their lengths in ``lens`` (-1: left to
    Python, written as nothing); the total length. In the calling thread only: ``tbg batch``
    runs it in a thread of its own beside the kernel's (numba's parallel regions must not
    be entered from two threads at once)."""
    pos = 0
    bits = table.view(np.uint64)
    for i in range(table.shape[0]):
        end = _put_row(table, bits, i, ints, pow10, buf, pos)
        if end < 0:
            lens[i] = -1
        else:
            lens[i] = end - pos
            pos = end
    return pos


def format_rows(
    table: np.ndarray, ints: np.ndarray, scratch: list[np.ndarray] | None = None
) -> tuple[bytes | memoryview, np.ndarray]:
    """CSV rows ``repr(table[i, 0]),...,ints[i],ok`` and where each starts.

    Parameters
    ----------
    table : ndarray, shape (n, m), m <= 9
        Floats, written as Python's ``repr`` writes them.
    ints : ndarray, shape (n,)
        One integer per row, written after the floats.
    scratch : list, optional
        A list holding a buffer that is reused from call to call (fresh pages cost a fault
        each); the text is then a view of it, valid until the next call with the same list.

    Returns
    -------
    text : bytes or memoryview
        The rows, each ended by a newline (ASCII).
    offsets : ndarray of int, shape (n + 1,)
        Row ``i`` is ``text[offsets[i]:offsets[i + 1]]``.
    """
    table = np.ascontiguousarray(table, dtype=np.float64)
    ints = np.ascontiguousarray(ints, dtype=np.int64)
    n = table.shape[0]
    if scratch is not None:
        if not scratch or scratch[0].size < n * ROW_WIDTH:
            scratch[:] = [np.empty(n * ROW_WIDTH, dtype=np.uint8)]
        buf = scratch[0]
    else:
        buf = np.empty(n * ROW_WIDTH, dtype=np.uint8)
    lens = np.empty(n, dtype=np.int64)
    offsets = np.zeros(n + 1, dtype=np.int64)
    total = _format_rows(table, ints, pow10_table(), buf, lens)
    bad = np.flatnonzero(lens < 0)
    rows: dict[int, bytes] = {}
    for i in bad.tolist():  # rare: Python's own repr
        rows[i] = (",".join(repr(float(v)) for v in table[i]) + f",{int(ints[i])},ok\n").encode()
        lens[i] = 0
    np.cumsum(lens, out=offsets[1:])
    text: bytes | memoryview = buf[:total].data if scratch is not None else buf[:total].tobytes()
    if not rows:
        return text, offsets
    parts = []
    prev = 0
    sizes = lens.copy()
    for i, row in rows.items():
        parts += [text[offsets[prev] : offsets[i]], row]
        sizes[i] = len(row)
        prev = i + 1
    parts.append(text[offsets[prev] :])
    offsets[1:] = np.cumsum(sizes)
    return b"".join(parts), offsets


# -- parsing ------------------------------------------------------------------------------------
@_jit()
def _two_sum(a: float, b: float) -> tuple[float, float]:
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@_jit()
def _value(m: int, e: int, pow10: np.ndarray) -> tuple[float, bool]:
    """``m * 10^e`` (``0 <= m < 10^18``) rounded to the nearest double, and whether that is
    certain."""
    if m == 0:
        return 0.0, True
    if m < 9007199254740992 and -22 <= e <= 22:  # one correctly rounded operation
        if e >= 0:
            return float(m) * pow10[e - Q_MIN, 0], True
        return float(m) / pow10[-e - Q_MIN, 0], True
    if not (-E_MAX - 20 <= e <= E_MAX):
        return 0.0, False
    mh = float(m)  # m as a double-double: exact
    ml = float(m - np.int64(mh))
    ph, pl = _scaled(mh, e, pow10)
    qh, ql = (0.0, 0.0)
    if ml != 0.0:
        qh, ql = _scaled(abs(ml), e, pow10)
        if ml < 0.0:
            qh, ql = -qh, -ql
    s, t = _two_sum(ph, qh)
    t += pl + ql
    yh, yl = _two_sum(s, t)
    if not (2.2250738585072014e-308 < yh < 1.7976931348623157e308):
        return 0.0, False
    fm, fe = math.frexp(yh)
    half = math.ldexp(1.0, fe - 54)  # half the gap above yh
    if abs(abs(yl) - half) < 1e-9 * half or abs(yl) > half:
        return 0.0, False  # next to a tie: leave it to float()
    if fm == 0.5 and yl < 0.0 and abs(-yl - 0.5 * half) < 1e-9 * half:
        return 0.0, False  # below a power of two the gap is half as wide: its tie
    return yh, True


@_jit()
def _parse_field(buf: np.ndarray, i: int, end: int, pow10: np.ndarray) -> tuple[float, bool]:
    """The number in ``buf[i:end]`` (spaces around it allowed); ``ok`` False if not plain."""
    while i < end and buf[i] == 32:
        i += 1
    while end > i and buf[end - 1] == 32:
        end -= 1
    if i >= end:
        return 0.0, False
    neg = False
    c = buf[i]
    if c == 43 or c == 45:  # + -
        neg = c == 45
        i += 1
    m = 0
    nsig = 0
    e = 0
    digits = 0
    while i < end and 48 <= buf[i] <= 57:
        d = int(buf[i]) - 48
        if nsig > 0 or d != 0:
            nsig += 1
            if nsig > 18:
                return 0.0, False
            m = m * 10 + d
        digits += 1
        i += 1
    if i < end and buf[i] == 46:  # .
        i += 1
        while i < end and 48 <= buf[i] <= 57:
            d = int(buf[i]) - 48
            if nsig > 0 or d != 0:
                nsig += 1
                if nsig > 18:
                    return 0.0, False
                m = m * 10 + d
            e -= 1
            digits += 1
            i += 1
    if digits == 0:
        return 0.0, False
    if i < end and (buf[i] == 101 or buf[i] == 69):  # e E
        i += 1
        eneg = False
        if i < end and (buf[i] == 43 or buf[i] == 45):
            eneg = buf[i] == 45
            i += 1
        ed = 0
        ev = 0
        while i < end and 48 <= buf[i] <= 57:
            if ev < 100000:
                ev = ev * 10 + (int(buf[i]) - 48)
            ed += 1
            i += 1
        if ed == 0:
            return 0.0, False
        e += -ev if eneg else ev
    if i != end:
        return 0.0, False
    if m != 0 and abs(e + nsig) > E_MAX:
        return 0.0, False
    v, ok = _value(m, e, pow10)
    return (-v if neg else v), ok


@_jit(parallel=True)
def _parse_lines(
    buf: np.ndarray,
    ends: np.ndarray,
    cols: np.ndarray,
    pow10: np.ndarray,
    vals: np.ndarray,
    plain: np.ndarray,
) -> None:
    """Fields ``cols`` of line ``i`` (``buf[ends[i-1]+1 : ends[i]]``) into ``vals[i]``;
    ``plain[i]`` False where the line is left to Python."""
    ncol = cols.size
    for li in prange(ends.size):
        a = ends[li - 1] + 1 if li > 0 else 0
        b = ends[li]
        if b > a and buf[b - 1] == 13:  # \r\n
            b -= 1
        ok = b > a
        field = 0
        fa = a
        for j in range(a, b + 1):
            if j == b or buf[j] == 44:
                for c in range(ncol):
                    if cols[c] == field and ok:
                        v, good = _parse_field(buf, fa, j, pow10)
                        vals[li, c] = v
                        ok = good
                field += 1
                fa = j + 1
            elif buf[j] == 34 or buf[j] == 13 or buf[j] > 127:  # quote, lone \r, not ASCII
                ok = False
        for c in range(ncol):
            if cols[c] >= field:
                ok = False
        plain[li] = ok


def parse_block(data: bytes, cols: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The lines of ``data`` (ended by ``\\n``, the last one maybe not).

    Returns
    -------
    values : ndarray, shape (n, len(cols))
        The wanted fields of the plain lines (0 elsewhere).
    plain : ndarray of bool, shape (n,)
        Lines parsed here; the others are for Python.
    ends : ndarray of int, shape (n,)
        Where each line's ``\\n`` is (``len(data)`` for a last line without one).
    """
    buf = np.frombuffer(data, dtype=np.uint8)
    ends = np.flatnonzero(buf == 10)
    if buf.size and buf[-1] != 10:
        ends = np.append(ends, buf.size)
    ends = ends.astype(np.int64)
    vals = np.zeros((ends.size, len(cols)))
    plain = np.zeros(ends.size, dtype=np.bool_)
    _parse_lines(buf, ends, np.asarray(cols, dtype=np.int64), pow10_table(), vals, plain)
    return vals, plain, ends
