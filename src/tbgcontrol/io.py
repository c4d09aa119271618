"""The one place files are read and written: CSV in, atomic files out, outputs checked first.

Every writer goes through :func:`atomic_write`: a temporary file beside the target, then a
rename, so a crash leaves the old file (or none), never a half-written one. A command with
several outputs stages them all with :class:`Outputs` and commits them together at the end,
so a failure or Ctrl-C leaves none of them. :func:`check_output_file` and
:func:`check_output_folder` check a destination *before* any work (it takes new files, is
not a folder where a file is wanted or the reverse, is not an input, and an existing file is
replaced only when asked). :func:`read_csv` reads a CSV with named columns the way
spreadsheets and shells write them: a UTF-8 BOM, gzip, CRLF, blank lines.
"""

from __future__ import annotations

import contextlib
import csv
import gzip
import io
import itertools
import os
import secrets
import shutil
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, TextIO, cast

import numpy as np
from numpy.typing import ArrayLike

from .errors import TBGInputError


def check_writable(path: str | Path) -> Path:
    """Return ``path`` as a Path if it can be a file in an existing folder; else raise.

    Parameters
    ----------
    path : str or Path
        The file to write.

    Returns
    -------
    Path

    Raises
    ------
    TBGInputError
        Naming the path: not a path, an existing folder, or in a folder that does not exist.
    """
    if not isinstance(path, str | os.PathLike):
        raise TBGInputError(f"path must be a str or Path, got {path!r}")
    p = Path(path)
    if p.is_dir():
        raise TBGInputError(f"output {str(p)!r} is a folder; a file is wanted")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise TBGInputError(f"output folder {str(folder)!r} does not exist (for {str(p)!r})")
    return p


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> None:
    """Call ``write(tmp)`` on a temporary file in the target's folder, then rename it over ``path``.

    A crash leaves the old file (or none), never a half-written one. A path that cannot be
    written (a folder, a folder that does not exist or takes no new files) raises
    :class:`TBGInputError` naming it.
    """
    p = check_writable(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=p.suffix or ".tmp", dir=p.parent)
    except OSError as exc:
        why = exc.strerror or str(exc)
        raise TBGInputError(f"output {str(p)!r}: cannot write in its folder ({why})") from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
    try:
        write(Path(tmp))
        try:
            os.replace(tmp, p)
        except IsADirectoryError:  # made a folder since it was checked
            raise TBGInputError(f"output {str(p)!r} is a folder; a file is wanted") from None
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


# -- reading CSV -------------------------------------------------------------------------
GZIP_MAGIC = b"\x1f\x8b"


def _describe(path: Path, flag: str) -> str:
    return f"{flag} {str(path)!r}" if flag else repr(str(path))


def input_file(path: str | Path, flag: str = "") -> Path:
    """``path`` as a Path if it is a readable regular file; else raise naming ``flag``.

    Parameters
    ----------
    path : str or Path
        The file.
    flag : str
        How the user named it (``"--starts"``), for the message.
    """
    p = Path(path)
    where = _describe(p, flag)
    if p.is_dir():
        raise TBGInputError(f"{where} is a folder, not a file")
    if not p.exists():
        raise TBGInputError(f"{where}: no such file")
    if not os.access(p, os.R_OK):
        raise TBGInputError(f"{where}: cannot read it (permission denied)")
    return p


def open_text(path: str | Path, flag: str = "") -> TextIO:
    """Open a text file for reading: UTF-8 with or without a BOM, gzip-compressed or not.

    A gzip file is recognised by its first two bytes, whatever its name; a UTF-8 byte-order
    mark (what spreadsheets write as "CSV UTF-8") is dropped. Undecodable bytes raise
    :class:`TBGInputError` when they are read (see :func:`read_csv`).
    """
    return io.TextIOWrapper(open_binary(path, flag), encoding="utf-8-sig", newline="")


#: The UTF-8 byte-order mark (dropped at the start of a text file).
UTF8_BOM = b"\xef\xbb\xbf"


def open_binary(path: str | Path, flag: str = "") -> IO[bytes]:
    """Open a file for reading its bytes, decompressed if it is gzip (whatever its name).

    The bytes :func:`open_text` decodes (a BOM is not dropped here: see :data:`UTF8_BOM`).
    """
    p = input_file(path, flag)
    try:
        with p.open("rb") as fh:
            magic = fh.read(2)
        # the stream outlives this function: the caller closes it
        return cast(IO[bytes], gzip.GzipFile(p, "rb") if magic == GZIP_MAGIC else p.open("rb"))
    except OSError as exc:
        raise TBGInputError(f"{_describe(p, flag)}: cannot read it ({exc.strerror})") from None


@dataclass
class CsvRows:
    """Rows of a CSV file with named columns, read lazily (see :func:`read_csv`).

    Attributes
    ----------
    header : list of str
        Column names as written (stripped of spaces).
    index : list of int
        Where each requested column is in a row.
    """

    header: list[str]
    index: list[int]
    _rows: Iterator[tuple[int, list[str]]]
    _close: Callable[[], None]

    def __iter__(self) -> Iterator[tuple[int, list[str]]]:
        """``(line number, the requested cells, stripped)`` for each non-blank row."""
        return self._rows

    def chunks(self, size: int) -> Iterator[list[tuple[int, list[str]]]]:
        """The rows in lists of up to ``size``."""
        while True:
            chunk = list(itertools.islice(self._rows, size))
            if not chunk:
                return
            yield chunk

    def close(self) -> None:
        """Close the file."""
        self._close()

    def __enter__(self) -> CsvRows:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_csv(path: str | Path, columns: Sequence[str], flag: str = "") -> CsvRows:
    """Open a CSV file whose header names ``columns`` (in any order, among others).

    Accepts a UTF-8 BOM, gzip compression, ``\\r\\n`` line ends, spaces around names and
    cells; skips blank lines (they are not rows). Raises :class:`TBGInputError` naming
    ``flag`` for a folder, a missing or unreadable file, bytes that are not UTF-8 text, or a
    header without every column.

    Parameters
    ----------
    path : str or Path
        The file.
    columns : sequence of str
        Column names wanted, e.g. ``("x", "y", "theta")``.
    flag : str
        How the user named the file, for messages.

    Returns
    -------
    CsvRows
        Iterate for ``(line number, [cells of columns])``; use as a context manager.
    """
    fh = open_text(path, flag)
    where = _describe(Path(path), flag)
    reader = csv.reader(fh)

    def rows() -> Iterator[list[str]]:
        try:
            yield from reader
        except UnicodeDecodeError:
            raise TBGInputError(f"{where}: not UTF-8 text (line {reader.line_num})") from None
        except (csv.Error, gzip.BadGzipFile, EOFError, OSError) as exc:
            raise TBGInputError(f"{where}, line {reader.line_num}: {exc}") from None

    it = rows()
    try:
        header: list[str] | None = None
        for row in it:
            if any(c.strip() for c in row):
                header = [c.strip() for c in row]
                break
        if header is None or not set(columns) <= set(header):
            fh.close()
            got = ",".join(header) if header else "an empty file"
            raise TBGInputError(f"{where}: needs a header with {','.join(columns)}, got {got!r}")
    except BaseException:
        fh.close()
        raise
    index = [header.index(c) for c in columns]

    def cells() -> Iterator[tuple[int, list[str]]]:
        for row in it:
            if not any(c.strip() for c in row):
                continue
            yield reader.line_num, [row[k].strip() if k < len(row) else "" for k in index]

    return CsvRows(header, index, cells(), fh.close)


def count_csv_rows(path: str | Path, flag: str = "") -> int:
    """Non-blank lines after the first non-blank one: the rows of a CSV file, for budgets.

    A quoted cell spanning lines would count twice; the count is an upper bound.
    """
    n = -1
    with open_text(path, flag) as fh:
        try:
            for line in fh:
                if line.strip():
                    n += 1
        except UnicodeDecodeError:
            raise TBGInputError(f"{_describe(Path(path), flag)}: not UTF-8 text") from None
        except (gzip.BadGzipFile, EOFError, OSError) as exc:
            raise TBGInputError(f"{_describe(Path(path), flag)}: {exc}") from None
    return max(n, 0)


# -- checking outputs before any work ----------------------------------------------------
def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether ``a`` and ``b`` are the same file (links and spellings resolved)."""
    pa, pb = Path(a), Path(b)
    try:
        if pa.exists() and pb.exists():
            return os.path.samefile(pa, pb)
    except OSError:
        pass
    return pa.resolve() == pb.resolve()


def probe_folder(folder: Path, where: str) -> None:
    """Raise unless a file can be created in ``folder`` (tried, not guessed from mode bits)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".tbg-probe-", dir=folder)
    except OSError as exc:
        why = exc.strerror or str(exc)
        raise TBGInputError(f"{where}: cannot write in {str(folder)!r} ({why})") from None
    os.close(fd)
    os.unlink(tmp)


def check_output_file(
    path: str | Path,
    flag: str = "",
    suffixes: Sequence[str] = (),
    force: bool = False,
    inputs: Sequence[str | Path] = (),
) -> Path:
    """Check, before any work, that ``path`` can be written as a file output.

    Its suffix is one of ``suffixes`` (if given); it is not a folder; its folder exists and
    takes new files; it is none of ``inputs``; and it does not exist unless ``force``.

    Returns
    -------
    Path
    """
    p = Path(path)
    where = _describe(p, flag)
    if suffixes and p.suffix.lower() not in suffixes:
        raise TBGInputError(f"{where}: the file must end in one of {', '.join(suffixes)}")
    for src in inputs:
        if same_file(p, src):
            raise TBGInputError(f"{where} is an input of this command; write elsewhere")
    if p.is_dir():
        raise TBGInputError(f"{where} is a folder; a file is wanted")
    folder = p.parent
    if not folder.is_dir():
        raise TBGInputError(f"{where}: folder {str(folder)!r} does not exist")
    if p.exists() and not force:
        raise TBGInputError(f"{where} exists; add --force to replace it")
    probe_folder(folder, where)
    return p


def check_output_folder(
    path: str | Path,
    flag: str = "",
    inputs: Sequence[str | Path] = (),
    names: Sequence[str] = (),
) -> Path:
    """Check, before any work, that ``path`` can be written as a folder output.

    It is not an existing file; it (or, if it does not exist yet, its parent) exists and
    takes new files; none of ``inputs`` is one of the files ``names`` it will hold, and none
    of those is a folder in it (a file cannot replace a folder).

    Returns
    -------
    Path
    """
    p = Path(path)
    where = _describe(p, flag)
    if p.exists() and not p.is_dir():
        raise TBGInputError(f"{where} is a file; a folder is wanted")
    folder = p if p.is_dir() else p.parent
    if not folder.is_dir():
        raise TBGInputError(f"{where}: folder {str(folder)!r} does not exist")
    for src in inputs:
        for name in names:
            if same_file(p / name, src):
                raise TBGInputError(f"{where}: it would overwrite the input {str(src)!r}")
    for name in names:
        entry = p / name
        if entry.is_dir():
            raise TBGInputError(
                f"{where}: {str(entry)!r} is a folder, where this command writes the file "
                f"{name}; move it away or write elsewhere"
            )
    probe_folder(folder, where)
    return p


# -- committing outputs together ----------------------------------------------------------
#: Random names :meth:`Outputs.folder` tries before it gives up (each one taken already).
_MKDIR_TRIES = 16


class Outputs:
    """The outputs of one command: staged beside their targets, then committed together.

    ``with Outputs() as out: tmp = out.file(target) ...`` gives temporary names in the
    targets' folders; leaving the block normally renames every staged output over its
    target (with SIGINT held off for those few renames), leaving it by an exception or
    Ctrl-C deletes them. So a run that fails or is interrupted leaves no partial output.
    A staged folder is merged into an existing target folder: files of the same names are
    replaced, other files are left alone.
    """

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path]] = []

    def file(self, target: str | Path) -> Path:
        """A temporary path (not yet created) in ``target``'s folder, with its suffix.

        Raises :class:`TBGInputError` naming ``target`` if it cannot be a file (see
        :func:`check_writable`).
        """
        t = check_writable(target)
        tmp = t.parent / f".{t.name}.{secrets.token_hex(4)}.tmp{t.suffix}"
        self._staged.append((tmp, t))
        return tmp

    def folder(self, target: str | Path) -> Path:
        """A new, empty temporary folder beside ``target``.

        It is made by :func:`os.mkdir` with its default mode, so the folder committed as
        ``target`` has the mode a plain ``mkdir`` gives (``0o777 & ~umask``), not the
        0700 of :func:`tempfile.mkdtemp`.

        Raises :class:`TBGInputError` naming ``target`` if it is a file or its parent folder
        does not exist or takes no new files.
        """
        t = Path(target)
        if t.exists() and not t.is_dir():
            raise TBGInputError(f"output {str(t)!r} is a file; a folder is wanted")
        for attempt in range(_MKDIR_TRIES):
            tmp = t.parent / f".{t.name}.{secrets.token_hex(4)}.tmp"
            try:
                os.mkdir(tmp)  # mode 0o777 & ~umask, as the user's own mkdir
                break
            except FileExistsError:
                if attempt + 1 == _MKDIR_TRIES:
                    raise TBGInputError(
                        f"output {str(t)!r}: cannot create a temporary folder beside it"
                    ) from None
            except OSError as exc:
                why = exc.strerror or str(exc)
                raise TBGInputError(
                    f"output {str(t)!r}: cannot write in its folder ({why})"
                ) from None
        self._staged.append((tmp, t))
        return tmp

    def commit(self) -> None:
        """Move every staged output over its target.

        Every target is checked first (a staged file cannot replace a folder, nor a staged
        folder a file), so a clash moves nothing.
        """
        for tmp, target in self._staged:
            _check_replace(tmp, target)
        with _sigint_held():
            for tmp, target in self._staged:
                if tmp.is_dir():
                    _merge_folder(tmp, target)
                elif tmp.exists():
                    os.replace(tmp, target)
                else:
                    raise RuntimeError(f"output {str(target)!r} was never written")
            self._staged.clear()

    def discard(self) -> None:
        """Delete every staged output."""
        for tmp, _ in self._staged:
            if tmp.is_dir():
                shutil.rmtree(tmp, ignore_errors=True)
            else:
                tmp.unlink(missing_ok=True)
        self._staged.clear()

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, kind: type[BaseException] | None, *rest: object) -> None:
        if kind is None:
            try:
                self.commit()
            finally:
                self.discard()
        else:
            self.discard()


def _check_replace(src: Path, dst: Path) -> None:
    """Raise :class:`TBGInputError` naming ``dst`` (or the entry in it) if ``src`` cannot be
    moved over it: a file over a folder, or a folder over a file."""
    if src.is_dir():
        if dst.exists() and not dst.is_dir():
            raise TBGInputError(f"output {str(dst)!r} is a file; a folder is wanted")
        if dst.is_dir():
            for entry in src.iterdir():
                _check_replace(entry, dst / entry.name)
    elif dst.is_dir():
        raise TBGInputError(f"output {str(dst)!r} is a folder; a file is wanted")


def _merge_folder(src: Path, dst: Path) -> None:
    if not dst.exists():
        os.rename(src, dst)
        return
    for entry in src.iterdir():
        target = dst / entry.name
        if entry.is_dir() and target.is_dir():
            _merge_folder(entry, target)
        else:
            os.replace(entry, target)
    src.rmdir()


@contextlib.contextmanager
def _sigint_held() -> Iterator[None]:
    """Hold SIGINT off (delivered after the block) in the main thread, where it can be."""
    can = (
        hasattr(signal, "pthread_sigmask") and threading.current_thread() is threading.main_thread()
    )
    if can:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if can:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
