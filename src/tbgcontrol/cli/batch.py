"""``tbg batch``: run many starts at once through the batch engine.

The starts CSV is read in chunks of :data:`CHUNK_LINES` lines, each parsed by numpy's columnar
reader (a chunk it refuses is parsed row by row with ``float()``, the rule of record: a row is
valid if its ``x``, ``y`` and ``theta`` cells are finite numbers), integrated, and written at
once. Output floats are Python's ``repr`` (the shortest text that reads back to the same
double); with the compiled kernel the rows are formatted by compiled code on threads.
Invalid rows keep their place and their cells, with ``status = invalid``.
"""

from __future__ import annotations

import argparse
import csv
import math
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from .._validate import open_unit, positive_float
from ..errors import TBGInputError
from ._common import check_out, pose_arg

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
#: Bytes per line assumed when estimating a file's row count from its size.
BYTES_PER_LINE = 48


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--starts", required=True, help="CSV with columns x,y,theta (UTF-8)")
    pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--tf", type=float, required=True, help="arrival time [s]")
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument(
        "--workers", type=int, default=2, help="threads (compiled kernel) or processes (2)"
    )
    p.add_argument("--out", required=True, help="output CSV")


def run(args: argparse.Namespace) -> int:
    from ..analysis.batch import AUTO_MIN_RUNS, choose_engine, simulate_batch
    from ..io import atomic_write

    tf = positive_float(args.tf, "--tf")
    beta = open_unit(args.beta, "--beta")
    if args.workers < 1:
        raise TBGInputError(f"--workers must be >= 1, got {args.workers}")
    out = check_out(args.out, (".csv",), "--out")
    assert out is not None
    src = Path(args.starts)
    if not src.is_file():
        raise TBGInputError(f"--starts {args.starts!r}: no such file")
    goal = tuple(args.goal) if args.goal is not None else (0.0, 0.0, 0.0)
    rows_estimate = src.stat().st_size // BYTES_PER_LINE
    engine = choose_engine("auto", max(rows_estimate, 1) if rows_estimate >= AUTO_MIN_RUNS else 1)
    try:
        with src.open(encoding="utf-8-sig", newline="") as fh:
            cols = read_header(fh, args.starts)

            def write(tmp: Path) -> None:
                with tmp.open("wb") as fo:
                    fo.write((",".join(BATCH_COLUMNS) + "\n").encode())
                    for lines in _chunks(fh):
                        vals, ok, raw = parse_chunk(lines, cols)
                        res = None
                        if ok.any():
                            res = simulate_batch(
                                vals[ok], goal, tf, beta, workers=args.workers, engine=engine
                            )
                        fo.write(format_chunk(res, ok, raw, compiled=engine == "kernel"))

            atomic_write(out, write)
    except UnicodeDecodeError as exc:
        raise TBGInputError(f"--starts {args.starts!r}: not UTF-8 text ({exc.reason})") from None
    return 0


def read_header(fh: IO[str], name: str) -> list[int]:
    """Column indices of ``x``, ``y``, ``theta`` in the header line of ``fh``."""
    line = fh.readline()
    header = next(csv.reader([line]), None) if line else None
    names = [h.strip() for h in header] if header else []
    if not {"x", "y", "theta"} <= set(names):
        raise TBGInputError(f"--starts {name!r}: needs a header with x,y,theta")
    return [names.index(c) for c in ("x", "y", "theta")]


def _chunks(fh: IO[str]) -> Iterator[list[str]]:
    while True:
        lines = fh.readlines(CHUNK_LINES * BYTES_PER_LINE)
        if not lines:
            return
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


def format_chunk(res: Any, ok: np.ndarray, raw: dict[int, str], compiled: bool = False) -> bytes:
    """The output rows of one chunk, in input order (``res`` holds the valid rows only)."""
    n = ok.size
    if res is None:
        return b"".join((raw[i] + ",,,,,,,,invalid\n").encode() for i in range(n))
    table, cusps = _result_table(res)
    if compiled:
        from ..analysis._csvformat import format_table

        text, offsets = format_table(table, cusps)
    else:
        text = _format_python(table, cusps)
        offsets = None
    bad = np.flatnonzero(~ok).tolist()
    if not bad:
        return text
    if offsets is None:  # row starts of the Python text
        ends = np.flatnonzero(np.frombuffer(text, dtype=np.uint8) == 10) + 1
        offsets = np.concatenate([[0], ends])
    parts: list[bytes] = []
    done = 0  # valid rows written
    for k, i in enumerate(bad):
        upto = i - k  # valid rows before input row i
        parts.append(text[offsets[done] : offsets[upto]])
        parts.append((raw[i] + ",,,,,,,,invalid\n").encode())
        done = upto
    parts.append(text[offsets[done] :])
    return b"".join(parts)
