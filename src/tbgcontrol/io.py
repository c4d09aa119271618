"""The one place files are written (atomically) and tables turned into CSV text.

Every writer goes through :func:`atomic_write`: a temporary file beside the target, then a
rename, so a crash leaves the old file (or none), never a half-written one.
"""

from __future__ import annotations

import csv
import io
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import TBGInputError


def check_writable(path: str | Path) -> Path:
    """Return ``path`` as a Path if its folder exists; else raise naming the folder."""
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise TBGInputError(f"output folder {str(folder)!r} does not exist (for {str(p)!r})")
    return p


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> None:
    """Call ``write(tmp)`` on a temporary file in the target's folder, then rename it over ``path``.

    A crash leaves the old file (or none), never a half-written one.
    """
    p = check_writable(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=p.suffix or ".tmp", dir=p.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
    try:
        write(Path(tmp))
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    atomic_write(path, lambda tmp: tmp.write_bytes(data))


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8); the one text writer of the package."""
    atomic_write_text(path, text)


def csv_text(columns: Sequence[str], table: ArrayLike) -> str:
    """CSV text: a header of ``columns`` and one row per row of ``table``, floats as ``repr``.

    ``repr`` keeps every digit (a float read back is the float written); NaN and inf are
    written as ``nan`` and ``inf``.
    """
    arr = np.asarray(table, dtype=np.float64).reshape(-1, len(columns))
    lines = [",".join(columns)]
    lines += [",".join(map(repr, row)) for row in arr.tolist()]
    return "\n".join(lines) + "\n"


def write_csv(path: str | Path, columns: Sequence[str], table: ArrayLike) -> None:
    """Write a numeric table as CSV to ``path``, atomically (see :func:`csv_text`)."""
    write_text(path, csv_text(columns, table))


def csv_rows_text(rows: Sequence[dict[str, Any]]) -> str:
    """CSV text of a list of dicts (header from the first one's keys; floats as ``repr``)."""
    if not rows:
        return ""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()
