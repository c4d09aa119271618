"""The fast paths of the whole commands (issue #14): ``tbg batch``'s compiled columnar reader
and writer give what Python's ``float()`` and ``repr`` give, and the same file as the text
path on every odd input; ``tbg atlas`` renders each format once; ``tbg reproduce``'s checks
stay real."""

from __future__ import annotations

import gzip
import itertools
import math
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from tbgcontrol.analysis import batch as engine_mod
from tbgcontrol.analysis.batch import kernel_available
from tbgcontrol.cli import batch as cli_batch
from tbgcontrol.viz import _fork
from tbgcontrol.viz._fork import fork_is_safe

from ._clirun import run_cli
from ._same_numbers import assert_same_numbers

needs_numba = pytest.mark.skipif(not kernel_available(), reason="numba (extra 'fast') missing")

#: Lines the compiled reader must leave to the rule of record (and what that rule says).
ODD_LINES = [
    " 1.5 , -2 ,3e-3\n",  # spaces around numbers: plain
    "+1.,.5,-0\n",
    '"7","8","9"\n',  # quoted: Python's csv reader
    "1_000,2,3\n",  # float() reads it
    "\t4,5,6\n",  # a tab: float() strips it
    "nan,1,2\n",
    "1,inf,2\n",
    "1e400,0,0\n",  # overflows: not finite
    "abc,1,2\n",
    "1,2\n",  # short
    "1e,2,3\n",
    ".,2,3\n",
    "   \n",  # blank: not a row
    "\n",
    "-0.0,1e-300,-3.5\r\n",
    "123456789012345678901234,1,2\n",  # more digits than the compiled reader takes
    "1,2,3,4,5\n",  # more fields than the header: the wanted ones are there
    "0.1\u00a0,2,3\n",  # a no-break space: float() strips it
]


def _lines(n: int, seed: int) -> list[str]:
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-3, 3, (n, 3))
    fmt = ["{!r}", "{:.17g}", "{:.3f}", "{:.6e}"]
    out = []
    for i, row in enumerate(p.tolist()):
        f = fmt[i % len(fmt)]
        out.append(",".join(f.format(v) for v in row) + "\n")
    for i, odd in zip(rng.choice(n, len(ODD_LINES), replace=False), ODD_LINES, strict=True):
        out[i] = odd
    return out


def _run_both(
    tmp_path: Path, src: Path, monkeypatch: pytest.MonkeyPatch, chunk: int = 64
) -> tuple[bytes, bytes]:
    """``tbg batch`` on ``src`` by the text path (numpy engine) and the compiled path."""
    outs = []
    monkeypatch.setattr(cli_batch, "CHUNK_LINES", chunk)  # several chunks, cut anywhere
    monkeypatch.setattr(engine_mod, "_kernel_loaded", lambda: False)
    for fast in (False, True):
        monkeypatch.setattr(engine_mod, "AUTO_MIN_RUNS", 1 if fast else 10**12)
        out = tmp_path / f"o{fast}.csv"
        argv = ["batch", "--starts", str(src), "--tf", "1.5", "--beta", "0.8", "--out", str(out)]
        res = run_cli([*argv, "--force"], timeout=60)
        assert res.rc == 0, res.err
        outs.append(out.read_bytes())
    return outs[0], outs[1]


@needs_numba
@pytest.mark.parametrize("form", ["plain", "bom", "gzip", "crlf", "cr", "columns"])
def test_batch_compiled_path_writes_the_text_paths_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, form: str
) -> None:
    """The row-by-row path's file (its numbers to a few ulp: ``_same_numbers``), for each
    way a starts file can come."""
    lines = _lines(700, seed=len(form))
    header = "x,y,theta\n"
    if form == "columns":  # the wanted columns among others, in another order
        header = "id,theta,y,x,note\n"
        lines = [ln if ln.isspace() else f"{i},{ln.rstrip(chr(10) + chr(13))},z\n"
                 for i, ln in enumerate(lines)]  # fmt: skip
    data = (header + "".join(lines)).encode()
    if form == "crlf":
        data = data.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n")
    if form == "cr":  # old Mac line ends: lines end at a lone \r
        data = data.replace(b"\r\n", b"\n").replace(b"\n", b"\r")
    if form == "bom":
        data = b"\xef\xbb\xbf" + data
    if form == "gzip":
        data = gzip.compress(data)
    src = tmp_path / "s.csv"
    src.write_bytes(data)
    text_path, compiled = _run_both(tmp_path, src, monkeypatch)
    assert_same_numbers(compiled, text_path)
    body = text_path.decode().splitlines()[1:]
    rows = sum(1 for ln in lines if not ln.isspace())
    assert len(body) == rows
    invalid = [r for r in body if r.endswith(",invalid")]
    assert len(invalid) == 7  # nan, inf, 1e400, abc, a short row, 1e and .


@needs_numba
def test_batch_compiled_path_quoted_cell_across_lines(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    lines = _lines(300, seed=3)
    lines[100] = '1,2,"3\n4"\n'
    src = tmp_path / "s.csv"
    src.write_text("x,y,theta\n" + "".join(lines))
    text_path, compiled = _run_both(tmp_path, src, monkeypatch, chunk=1 << 17)
    assert_same_numbers(compiled, text_path)
    assert b"1,2,3\n4,,,,,,,,,invalid" not in compiled  # one record, not two


@needs_numba
def test_batch_compiled_path_refuses_bytes_that_are_not_utf8(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    src = tmp_path / "s.csv"
    src.write_bytes(b"x,y,theta\n" + b"1,2,3\n" * 500 + b"1,\xff2,3\n" + b"1,2,3\n" * 10)
    monkeypatch.setattr(engine_mod, "AUTO_MIN_RUNS", 1)
    res = run_cli(["batch", "--starts", str(src), "--tf", "1", "--beta", "0.8", "--out",
                   str(tmp_path / "o.csv")], timeout=60)  # fmt: skip
    assert res.rc == 2
    assert res.err.count("\n") == 1 and "--starts" in res.err and "not UTF-8" in res.err
    assert not (tmp_path / "o.csv").exists()


def _special_values(rng: np.random.Generator) -> np.ndarray:
    parts = [
        rng.normal(size=40_000) * 10.0 ** rng.uniform(-30, 30, 40_000),
        np.array(
            [
                float(f"{v:.{d}f}")
                for v, d in zip(rng.uniform(-10, 10, 5000), rng.integers(0, 16, 5000), strict=True)
            ]
        ),
        np.exp(rng.uniform(-690, 690, 5000)),
        rng.integers(-(10**17), 10**17, 5000).astype(np.float64),
        rng.integers(0, 2**63 - 1, 5000, dtype=np.int64).view(np.float64),
        2.0 ** np.arange(-1074, 1024),
        10.0 ** np.arange(-300, 300),
        np.nextafter(10.0 ** np.arange(-300, 300), 0.0),
        np.nextafter(10.0 ** np.arange(-300, 300), np.inf),
        np.nextafter(2.0 ** np.arange(-1000, 1000), 0.0),
        np.nextafter(2.0 ** np.arange(-1000, 1000), np.inf),
        [
            0.1,
            0.3,
            1 / 3,
            5e-324,
            1e16,
            1e17,
            9999999999999998.0,
            1e-5,
            1e-4,
            1e22,
            1e23,
            2.0**53,
            9007199254740993.0,
            -0.0,
            0.0,
            math.nan,
            123456789012345.6,
        ],
    ]
    v = np.concatenate(parts)
    return np.asarray(v[np.isfinite(v) | np.isnan(v)], dtype=np.float64)


@needs_numba
def test_compiled_formatter_is_repr() -> None:
    """Every float as Python's ``repr`` writes it (powers of two and ten, their neighbours,
    subnormals, integers, short decimals, random bit patterns)."""
    from tbgcontrol.cli._columnar import format_rows

    rng = np.random.default_rng(11)
    vals = _special_values(rng)
    vals = vals[: vals.size // 9 * 9]
    table = vals.reshape(-1, 9)
    ints = rng.integers(-5, 10**6, table.shape[0])
    expected = "".join(
        ",".join(repr(v) for v in row) + f",{c},ok\n"
        for row, c in zip(table.tolist(), ints.tolist(), strict=True)
    )
    scratch: list[np.ndarray] = []
    for buf in (None, scratch, scratch):
        got, offsets = format_rows(table, ints, buf)  # the second scratch: reused
        text = bytes(got)
        assert text.decode() == expected
        assert offsets[0] == 0 and offsets[-1] == len(text)
        rows = [text[a:b].count(b"\n") for a, b in itertools.pairwise(offsets.tolist())]
        assert rows == [1] * table.shape[0]


@needs_numba
def test_compiled_parser_is_float() -> None:
    """Each plain cell read as ``float()`` reads it; the rest left to Python."""
    from tbgcontrol.cli._columnar import parse_block

    rng = np.random.default_rng(12)
    vals = _special_values(rng)
    vals = vals[np.isfinite(vals)]
    texts = []
    for i, v in enumerate(vals.tolist()):
        texts.append(
            [repr(v), f"{v:.17g}", f"{v:.16e}", f"{v:.15g}", f"{v:.20e}", f"{v:.5g}"][i % 6]
        )
    texts += ["1e-310", "4.9406564584124654e-324", "1.7976931348623157e308", "1e309", "-1e-400"]
    texts += ["9007199254740993", "0.30000000000000004441", "2.2250738585072011e-308"]
    n = len(texts) // 3 * 3
    lines = [",".join(texts[i : i + 3]) + "\n" for i in range(0, n, 3)]
    got, plain, _ = parse_block("".join(lines).encode(), [0, 1, 2])
    want = np.array([float(t) for t in texts[:n]]).reshape(-1, 3)
    assert plain.mean() > 0.3  # the fast path takes most (not the 21-digit cells)
    np.testing.assert_array_equal(got[plain], want[plain])
    assert np.all(np.signbit(got[plain]) == np.signbit(want[plain]))


# -- tbg atlas ------------------------------------------------------------------------------------
def _atlas_files(out: Path) -> dict[str, np.ndarray]:
    with np.load(out / "atlas.npz") as z:
        return {k: z[k] for k in z.files}


def test_atlas_in_a_child_process_is_the_same_atlas(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Computed in a forked process (while matplotlib loads) or here: the same arrays, the
    same summary, one render per format."""
    import matplotlib.figure

    from tbgcontrol.cli import atlas as cli_atlas

    draws: list[int] = []
    real_draw = matplotlib.figure.Figure.draw

    def counted(self: matplotlib.figure.Figure, renderer: object) -> None:
        draws.append(1)
        real_draw(self, renderer)  # type: ignore[arg-type]

    monkeypatch.setattr(matplotlib.figure.Figure, "draw", counted)
    started: list[object] = []
    real_start = cli_atlas._start_child

    def start(*a: object) -> object:
        child = real_start(*a)  # type: ignore[arg-type]
        started.append(child)
        return child

    monkeypatch.setattr(cli_atlas, "_start_child", start)
    here, there = tmp_path / "here", tmp_path / "there"
    unsafe = sys.platform != "linux" or "numba" in sys.modules or threading.active_count() > 1
    argv = ["atlas", "--beta", "0.7", "--res", "24"]
    res = run_cli([*argv, "--svg", "--out", str(there)], timeout=60)
    assert res.rc == 0, res.err
    assert draws == [1, 1]  # PNG and SVG, each drawn once
    monkeypatch.setattr(cli_atlas, "_start_child", lambda *a: None)
    res2 = run_cli([*argv, "--out", str(here)], timeout=60)
    assert res2.rc == 0, res2.err
    assert res.out == res2.out
    a, b = _atlas_files(there), _atlas_files(here)
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    assert not (here / "atlas.svg").exists() and (there / "atlas.svg").exists()
    assert len(started) == 1 and (started[0] is None) == unsafe  # forked where it is safe
    assert unsafe == (not fork_is_safe())


def test_atlas_error_in_the_child_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An error while computing in the child comes back as the parent's one-line error."""
    from tbgcontrol.analysis import atlas as atlas_mod
    from tbgcontrol.errors import TBGInputError

    def broken(*a: object, **k: object) -> None:
        raise TBGInputError("--beta made the test's atlas fail")

    monkeypatch.setattr(atlas_mod, "compute_atlas", broken)
    res = run_cli(
        ["atlas", "--beta", "0.7", "--res", "8", "--out", str(tmp_path / "a")], timeout=60
    )
    assert res.rc == 2
    assert res.err.strip().endswith("--beta made the test's atlas fail")
    assert res.err.count("\n") == 1
    assert not (tmp_path / "a").exists()


# -- tbg reproduce --------------------------------------------------------------------------------
def test_reproduce_in_two_processes_is_the_same(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Half the figures in a forked process: the same checks, in order, and the same files."""
    from tbgcontrol.paper import reproduce as rep

    figs = ["fig7", "fig11"]
    started: list[object] = []
    real_start = _fork.Forked.start

    def start(*a: object, **k: bool) -> object:
        started.append(real_start(*a, **k))  # type: ignore[arg-type]
        return started[-1]

    monkeypatch.setattr(_fork.Forked, "start", start)
    both = rep.reproduce(tmp_path / "a", fast=True, figures=figs)
    assert len(started) == 1 and (started[0] is not None) == fork_is_safe(numba=False)
    monkeypatch.setattr(_fork.Forked, "start", lambda *a, **k: None)
    one = rep.reproduce(tmp_path / "b", fast=True, figures=figs)
    assert [c.as_dict() for c in both] == [c.as_dict() for c in one]
    assert [c.figure for c in both] == sorted((c.figure for c in both), key=figs.index)
    for name in ("fig7.csv", "fig11.csv", "checks.json", "checks.md"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    for name in ("fig5.png", "fig5.svg", "fig7.svg", "fig11.png"):
        assert (tmp_path / "a" / name).stat().st_size > 0
        assert (tmp_path / "b" / name).stat().st_size > 0


def test_reproduce_split_keeps_every_figure() -> None:
    from tbgcontrol.paper.reproduce import FIGURES, _split

    for names in (list(FIGURES), ["fig7"], ["fig3", "fig4"]):
        here, there = _split(names)
        assert sorted(here + there) == sorted([*names, "fig5"])
        assert not set(here) & set(there)


def test_cartesian_cross_check_catches_a_wrong_run() -> None:
    """The Cartesian checks (rtol 1e-10) fail for a run 1e-7 r0 off, and pass for the run."""
    import dataclasses

    from tbgcontrol import TBGController, TimeBaseGenerator, simulate
    from tbgcontrol.paper.reproduce import _cartesian_checks

    ctrl = TBGController(TimeBaseGenerator(1.0, 0.75))
    run = simulate(ctrl, (7.0, 7.0, math.pi / 2), dt=1e-3)
    good = _cartesian_checks("fig8", "s", ctrl, run)
    assert all(c.passed for c in good), good
    q = run.goal_frame().copy()
    q[len(q) // 2 :, 0] += 1e-7 * math.hypot(7.0, 7.0)
    bad = _cartesian_checks("fig8", "s", ctrl, dataclasses.replace(run, pose_goal=q))
    assert [c.passed for c in bad] == [True, True, False, True]
