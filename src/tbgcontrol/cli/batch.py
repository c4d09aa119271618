"""``tbg batch``: run many starts at once through the batch engine.

The starts CSV (UTF-8, with or without a BOM, gzip-compressed or not whatever its name, CRLF,
LF or CR line ends) is read in chunks of about :data:`CHUNK_LINES` lines; blank lines are not
rows. The rule of record for a row: it is valid if its ``x``, ``y`` and ``theta`` cells are
finite numbers by ``float()`` of the stripped cell. Output floats are Python's ``repr`` (the
shortest text that reads back to the same double). Invalid rows keep their place and their
cells, with ``status = invalid``; so does a start too far from the goal for its speeds to be
floats (its ``peak_v`` overflows, as ``tbg simulate`` and ``tbg plan`` refuse it), with its
start. A start at the goal position (a turn on the spot) has no
``b1``: its ``min_abs_b1`` cell is empty.

Two paths write the same file (the tests compare them): the same rows, cells and text; the
same numbers to the last bit where numpy's vectorised ``sin``, ``cos`` and ``arctan2`` are
libm's, and to a few units in the last place on CPUs (AVX-512) where they are not:

* with the compiled kernel (numba, for files from :data:`~tbgcontrol.analysis.batch.AUTO_MIN_RUNS`
  rows): the file's bytes go chunk by chunk to the compiled reader of
  :mod:`tbgcontrol.cli._columnar` (lines that are not plain numbers go to the rule of record),
  through the kernel, and out through the compiled writer, which formats a chunk in a thread
  of its own while the kernel integrates the next one;
* else text lines, numpy's columnar reader (a chunk it refuses goes row by row) and ``repr``.

Memory stays bounded whatever the number of rows: at most four chunks are in flight (one
parsed and integrated, two queued for the writer, one being written).

Like every subcommand (:mod:`tbgcontrol.cli._common`): the flags, ``--out`` and ``--starts``
are checked and the rows counted against the budget before any work; the output is staged
and renamed into place at the end (an error or Ctrl-C leaves none); a progress bar on a
terminal.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import gzip
import io
import math
import queue
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from .._validate import open_unit
from ..errors import TBGInputError
from ..io import (
    GZIP_MAGIC,
    UTF8_BOM,
    Outputs,
    count_csv_rows,
    input_file,
    open_binary,
    open_text,
    same_file,
)
from ._common import (
    add_budget_options,
    check_budget,
    output_file,
    pose_arg,
    pose_of,
    progress,
    tf_of,
    workers,
)

NAME = "batch"
HELP = "run many starts at once through the batch engine"

BATCH_COLUMNS = (
    "x0",
    "y0",
    "theta0",
    "x_f",
    "y_f",
    "theta_f",
    "peak_v",
    "peak_omega",
    "min_abs_b1",
    "cusps",
    "status",
)

#: Lines read, integrated and written together (bounded memory: ~50 MB a chunk).
CHUNK_LINES = 1 << 17
#: Bytes per line assumed when reading a chunk (``readlines`` size hint).
BYTES_PER_LINE = 48
#: Budget estimates, per row: seconds (numpy engine on one loaded core; the kernel is ~3x
#: faster) and bytes held while its chunk is in flight (text in and out, arrays).
SECONDS_PER_ROW = 2e-5
BYTES_PER_ROW = 600


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--starts",
        required=True,
        help="CSV with columns x,y,theta among others (UTF-8; a BOM, gzip and blank lines "
        "are fine)",
    )
    pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--tf", type=float, required=True, help="arrival time [s]")
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument(
        "--workers", type=int, default=2, help="threads (compiled kernel) or processes (2)"
    )
    p.add_argument(
        "--out",
        required=True,
        help="output CSV: " + ",".join(BATCH_COLUMNS) + " (an existing file needs --force)",
    )
    add_budget_options(p)


def run(args: argparse.Namespace) -> int:
    from ..analysis.batch import choose_engine, simulate_batch

    tf = tf_of(args)
    beta = open_unit(args.beta, "--beta")
    n_workers = workers(args)
    goal = pose_of(args, "--goal") or (0.0, 0.0, 0.0)
    src = input_file(args.starts, "--starts")
    if same_file(args.out, src):
        raise TBGInputError(f"--out {args.out!r} is the --starts file; write the results elsewhere")
    out = output_file(args, "--out", (".csv",), inputs=[src])
    assert out is not None
    rows = count_rows(src, "--starts")
    check_budget(
        args,
        f"--starts ({rows:,} data lines)",
        rows=rows,
        memory=min(rows, CHUNK_LINES) * BYTES_PER_ROW,
        seconds=rows * SECONDS_PER_ROW,
    )
    engine = choose_engine("auto", rows)
    with (
        progress(args, rows, "rows", "batch") as bar,
        Outputs() as staged,
        staged.file(out).open("wb") as fo,
        _threads(engine, n_workers),
    ):
        fo.write((",".join(BATCH_COLUMNS) + "\n").encode())
        compiled = engine == "kernel"
        done = 0
        with _Writer(fo, compiled) as writer:
            for vals, ok, raw, n_lines in _parsed_chunks(src, args.starts, compiled):
                res = None
                if ok.any():
                    res = simulate_batch(vals[ok], goal, tf, beta, workers=n_workers, engine=engine)
                writer.put(res, ok, raw)
                done += n_lines
                if bar is not None:
                    bar(done, max(rows, done))
        if bar is not None:
            bar(done, done)
    return 0


class _Writer:
    """Formats and writes the chunks in order; with the compiled formatter in a thread of its
    own (numba releases the GIL), beside the kernel integrating the next chunk."""

    def __init__(self, fo: IO[bytes], compiled: bool) -> None:
        self.fo, self.compiled = fo, compiled
        self.scratch: list[np.ndarray] = []  # the compiled writer's buffer, reused
        self.error: BaseException | None = None
        self.queue: queue.Queue[tuple[Any, np.ndarray, dict[int, str]] | None] = queue.Queue(2)
        self.thread: threading.Thread | None = None
        if compiled:
            self.thread = threading.Thread(target=self._work, name="tbg-batch-writer", daemon=True)
            self.thread.start()

    def _work(self) -> None:
        while (item := self.queue.get()) is not None:
            if self.error is None:
                try:
                    self.fo.write(format_chunk(*item, compiled=True, scratch=self.scratch))
                except BaseException as exc:  # raised in the main thread
                    self.error = exc

    def put(self, res: Any, ok: np.ndarray, raw: dict[int, str]) -> None:
        """The next chunk's results (``None`` if it has no valid row)."""
        if self.thread is None:
            self.fo.write(format_chunk(res, ok, raw, compiled=self.compiled))
            return
        if self.error is not None:
            raise self.error
        self.queue.put((res, ok, raw))

    def __enter__(self) -> _Writer:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.thread is None:
            return
        self.queue.put(None)
        self.thread.join()
        if self.error is not None and exc[0] is None:
            raise self.error


Parsed = tuple[np.ndarray, np.ndarray, dict[int, str], int]


def _parsed_chunks(src: Path, name: str, compiled: bool) -> Iterator[Parsed]:
    """``(values, valid, cells of the invalid rows, lines read)`` of each chunk of rows.

    ``compiled``: the file's bytes go to the compiled parser (:mod:`._columnar`), else its
    text lines to :func:`parse_chunk`; the same rows and values either way.
    """
    where = f"--starts {name!r}"
    with open_text(src, "--starts") as fh:
        cols, head = _header(fh, name)
        if not compiled:
            for lines in _chunks(fh, where):
                yield (*parse_chunk(lines, cols), len(lines))
            return
    skip = len(head.encode("utf-8"))
    with open_binary(src, "--starts") as raw:
        with _reading(where):
            if raw.read(len(UTF8_BOM)) != UTF8_BOM:
                skip -= len(UTF8_BOM)
            raw.read(skip)
        for data in _byte_chunks(raw, where):
            with _reading(where):
                parsed = parse_bytes(data, cols)
            yield parsed


def _byte_chunks(raw: IO[bytes], where: str) -> Iterator[bytes]:
    """The bytes after the header in blocks of whole lines (cut after a ``\n`` or ``\r``)."""
    carry = b""
    while True:
        with _reading(where):
            block = raw.read(CHUNK_LINES * BYTES_PER_LINE)
        if not block:
            if carry:
                yield carry
            return
        data = carry + block if carry else block
        cut = max(data.rfind(b"\n"), data.rfind(b"\r")) + 1
        if cut == 0:
            carry = data
            continue
        carry = data[cut:]
        yield data[:cut]


def parse_bytes(data: bytes, cols: list[int]) -> Parsed:
    """:func:`parse_chunk` of the lines in ``data`` (UTF-8), by the compiled parser.

    The lines it leaves (anything but plain numbers, see :mod:`._columnar`) get the rule of
    record; blank lines are dropped; a chunk with a line end other than ``\n`` or ``\r\n``,
    or a quoted cell across lines, is parsed as text lines by :func:`parse_chunk`.
    """
    n_cr = data.count(b"\r")
    if n_cr and n_cr != data.count(b"\r\n") + data.endswith(b"\r"):
        return _text_chunk(data, cols)
    from ._columnar import parse_block

    vals, ok, ends = parse_block(data, cols)
    rest = np.flatnonzero(~ok)
    if not rest.size:
        return vals, ok, {}, int(ok.size)
    starts = np.concatenate([[0], ends[:-1] + 1])
    texts = [data[a : b + 1].decode("utf-8") for a, b in zip(starts[rest], ends[rest], strict=True)]
    blank = np.array([t.isspace() for t in texts], dtype=bool)
    odd = rest[~blank]
    rows = list(csv.reader([t for t, b in zip(texts, blank, strict=True) if not b]))
    if len(rows) != odd.size:  # a quoted cell spans lines
        return _text_chunk(data, cols)
    v, good, cells = _parse_rows(rows, cols)
    vals[odd] = v
    ok[odd] = good
    raw = {int(i): cells[j] for j, i in enumerate(odd.tolist()) if not good[j]}
    if blank.any():
        keep = np.ones(ok.size, dtype=bool)
        keep[rest[blank]] = False
        index = np.cumsum(keep) - 1  # row of each kept line
        raw = {int(index[i]): c for i, c in raw.items()}
        vals, ok = vals[keep], ok[keep]
    return vals, ok, raw, int(ends.size)


def _text_chunk(data: bytes, cols: list[int]) -> Parsed:
    lines = [ln for ln in io.StringIO(data.decode("utf-8"), newline="") if not ln.isspace()]
    return (*parse_chunk(lines, cols), len(lines)) if lines else (*_empty(cols), 0)


def _empty(cols: list[int]) -> tuple[np.ndarray, np.ndarray, dict[int, str]]:
    return np.zeros((0, len(cols))), np.zeros(0, dtype=bool), {}


def _threads(engine: str, n: int) -> contextlib.AbstractContextManager[None]:
    """The compiled parser and formatter on ``n`` threads, as the kernel."""
    if engine != "kernel":
        return contextlib.nullcontext()
    from ..analysis._kernel import threads

    return threads(n)


def count_rows(path: Path, flag: str) -> int:
    """Rows of the CSV file at ``path`` for the budget, before any work (an upper bound).

    A plain file's line ends are counted in its bytes (fast; blank lines count too); a gzip
    file is decompressed and its non-blank lines counted (a bad one is refused here).
    """
    try:
        with path.open("rb") as fh:
            if fh.read(2) == GZIP_MAGIC:
                return count_csv_rows(path, flag)
            fh.seek(0)
            n, last = 0, b"\n"
            while block := fh.read(1 << 20):
                n += block.count(b"\n")
                last = block[-1:]
    except OSError as exc:
        raise TBGInputError(f"{flag} {str(path)!r}: cannot read it ({exc.strerror})") from None
    return max(n + (last != b"\n") - 1, 0)


@contextlib.contextmanager
def _reading(where: str) -> Iterator[None]:
    """Errors of reading the starts file as one line naming the flag."""
    try:
        yield
    except UnicodeDecodeError as exc:
        raise TBGInputError(f"{where}: not UTF-8 text ({exc.reason})") from None
    except (csv.Error, EOFError, gzip.BadGzipFile, OSError) as exc:
        raise TBGInputError(f"{where}: cannot read it ({exc})") from None


def read_header(fh: IO[str], name: str) -> list[int]:
    """Column indices of ``x``, ``y``, ``theta`` in the header (the first non-blank line)."""
    return _header(fh, name)[0]


def _header(fh: IO[str], name: str) -> tuple[list[int], str]:
    """:func:`read_header` and the text read up to the end of the header line."""
    read = []
    with _reading(f"--starts {name!r}"):
        line = fh.readline()
        read.append(line)
        while line and line.isspace():
            line = fh.readline()
            read.append(line)
        header = next(csv.reader([line]), None) if line else None
    names = [h.strip() for h in header] if header else []
    if not {"x", "y", "theta"} <= set(names):
        got = ",".join(names) if line else "an empty file"
        raise TBGInputError(f"--starts {name!r}: needs a header with x,y,theta, got {got!r}")
    return [names.index(c) for c in ("x", "y", "theta")], "".join(read)


def _chunks(fh: IO[str], where: str) -> Iterator[list[str]]:
    """The lines after the header, in chunks, blank lines left out (they are not rows)."""
    while True:
        with _reading(where):
            lines = fh.readlines(CHUNK_LINES * BYTES_PER_LINE)
        if not lines:
            return
        if any(map(str.isspace, lines)):
            lines = [ln for ln in lines if not ln.isspace()]
            if not lines:
                continue
        yield lines


def _parse_rows(rows: list[list[str]], cols: list[int]) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Row by row: ``float()`` of each stripped cell; a row is valid if all three are finite."""
    vals = np.zeros((len(rows), 3))
    ok = np.zeros(len(rows), dtype=bool)
    raw: list[str] = []
    for r, row in enumerate(rows):
        cells = [row[c].strip() if c < len(row) else "" for c in cols]
        raw.append(",".join(cells))
        try:
            nums = [float(c) for c in cells]
        except ValueError:
            continue
        if all(math.isfinite(x) for x in nums):
            vals[r] = nums
            ok[r] = True
    return vals, ok, raw


def parse_chunk(lines: list[str], cols: list[int]) -> tuple[np.ndarray, np.ndarray, dict[int, str]]:
    """Parse CSV lines: ``(values (n, 3), valid (n,), cells of each invalid row by index)``.

    numpy's columnar reader first; if it refuses the chunk (a cell that is not a number, a
    short or blank row, ...) the chunk is parsed row by row with the same rule.
    """
    try:
        vals = np.loadtxt(
            lines,
            delimiter=",",
            usecols=cols,
            comments=None,
            quotechar='"',
            ndmin=2,
            dtype=np.float64,
        )
        if vals.shape != (len(lines), 3):
            raise ValueError("rows were skipped")
    except ValueError:
        v, ok, raw = _parse_rows(list(csv.reader(lines)), cols)
        return v, ok, {i: raw[i] for i in np.flatnonzero(~ok).tolist()}
    ok = np.asarray(np.isfinite(vals).all(axis=1), dtype=bool)
    bad = np.flatnonzero(~ok).tolist()
    cells: dict[int, str] = {}
    if bad:  # nan, inf or out of range: keep their text
        _, _, raw = _parse_rows(list(csv.reader([lines[i] for i in bad])), cols)
        cells = dict(zip(bad, raw, strict=True))
        vals[bad] = 0.0
    return vals, ok, cells


def _result_table(res: Any) -> tuple[np.ndarray, np.ndarray]:
    table = np.column_stack([res.start, res.final_pose, res.peak_v, res.peak_omega, res.min_abs_b1])
    return table, np.asarray(res.cusps, dtype=np.int64)


def _format_python(table: np.ndarray, cusps: np.ndarray) -> bytes:
    if table.shape[0] == 0:
        return b""
    rows = table.tolist()
    for row, c in zip(rows, cusps.tolist(), strict=True):
        row.append(c)
    text = repr(rows)[2:-2].replace("], [", ",ok\n").replace(", ", ",")
    return (text + ",ok\n").encode()


def _undefined_b1_row(row: list[float], cusps: int) -> bytes:
    """A valid row whose ``min_abs_b1`` is undefined (start at the goal position): cell empty."""
    cells = [repr(v) for v in row[:8]]
    return (",".join(cells) + f",,{cusps},ok\n").encode()


def format_chunk(
    res: Any,
    ok: np.ndarray,
    raw: dict[int, str],
    compiled: bool = False,
    scratch: list[np.ndarray] | None = None,
) -> bytes | memoryview:
    """The output rows of one chunk, in input order (``res`` holds the valid rows only).

    ``compiled``: by :func:`._columnar.format_rows` (``scratch``: its reused buffer, see
    there), else by Python's ``repr``.

    Invalid rows get their cells and ``invalid``; valid rows whose ``min_abs_b1`` is NaN
    (a start at the goal position, where ``b1`` is undefined) get that cell empty; a row
    too far from the goal for its speeds to be floats (``peak_v`` overflowed where ``b1``
    keeps away from 0) gets its start and ``invalid``.
    """
    n = ok.size
    if res is None:
        return b"".join((raw[i] + ",,,,,,,,invalid\n").encode() for i in range(n))
    table, cusps = _result_table(res)
    if compiled:
        from ._columnar import format_rows

        text, offsets = format_rows(table, cusps, scratch)
    else:
        text = _format_python(table, cusps)
        offsets = None
    undefined = np.flatnonzero(np.isnan(table[:, 8]))  # indices among the valid rows
    # a peak speed that is not finite although b1 stays away from 0 (v = r g / b1 is
    # bounded there): r0 / tf times it overflowed, the start is too far out (as simulate
    # and plan refuse it): the row is invalid, not ok with peak_v = inf
    with np.errstate(invalid="ignore"):
        too_far = ~np.isfinite(table[:, 6]) & (table[:, 8] > 0.0)
    undefined = np.union1d(undefined, np.flatnonzero(too_far))
    bad = np.flatnonzero(~ok)
    if not bad.size and not undefined.size:
        return text
    if offsets is None:  # row starts of the Python text
        ends = np.flatnonzero(np.frombuffer(text, dtype=np.uint8) == 10) + 1
        offsets = np.concatenate([[0], ends])
    valid_before = np.cumsum(ok) - ok  # valid rows before each input row
    special = np.union1d(bad, np.flatnonzero(ok)[undefined]).tolist()
    parts: list[bytes | memoryview] = []
    done = 0  # valid rows written
    for i in special:
        upto = int(valid_before[i])
        parts.append(text[offsets[done] : offsets[upto]])
        if ok[i] and too_far[upto]:
            start = ",".join(repr(c) for c in table[upto, :3].tolist())
            parts.append((start + ",,,,,,,,invalid\n").encode())
            done = upto + 1
        elif ok[i]:
            parts.append(_undefined_b1_row(table[upto].tolist(), int(cusps[upto])))
            done = upto + 1
        else:
            parts.append((raw[i] + ",,,,,,,,invalid\n").encode())
            done = upto
    parts.append(text[offsets[done] :])
    return b"".join(parts)
