"""The compiled batch kernel against the numpy engine, and the columnar CSV of ``tbg batch``.

The numpy engine (``engine="numpy"``) is today's engine: every result of the kernel is held
against it on the same inputs, exactly singular starts (``cos psi0 = 0``) included. The default
run checks the kernel's own source run by the interpreter (no compilation); the compiled code
(numba, extra ``fast``) is checked in the slow tests, which pay its one-off compile.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tbgcontrol.analysis import batch as engine_mod
from tbgcontrol.analysis.atlas import compute_atlas
from tbgcontrol.analysis.batch import (
    Engine,
    ReducedRuns,
    choose_engine,
    integrate_interpreted,
    integrate_reduced,
    kernel_available,
    simulate_batch,
)
from tbgcontrol.cli import batch as cli_batch
from tbgcontrol.cli import main
from tbgcontrol.errors import TBGInputError

from ._same_numbers import assert_same_numbers

FIELDS = tuple(ReducedRuns.__dataclass_fields__)
needs_numba = pytest.mark.skipif(not kernel_available(), reason="numba (extra 'fast') missing")

#: Agreement required between the engines; on one machine they agree to the bit (same
#: operations in the same order), the margin is for other compilers and libms.
RTOL = 1e-13


def _assert_same(a: ReducedRuns, b: ReducedRuns) -> None:
    for f in FIELDS:
        x, y = np.asarray(getattr(a, f)), np.asarray(getattr(b, f))
        assert x.shape == y.shape, f
        if f == "cusps":
            np.testing.assert_array_equal(x, y, err_msg=f)
        else:
            np.testing.assert_allclose(x, y, rtol=RTOL, atol=0.0, err_msg=f)


def _starts(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random (psi0, alpha0), 1% exactly singular, plus the edge starts of the chart."""
    rng = np.random.default_rng(seed)
    psi = rng.uniform(-math.pi, math.pi, n)
    alpha = rng.uniform(-math.pi, math.pi, n)
    k = max(n // 100, 2)
    psi[:k] = rng.choice([math.pi / 2, -math.pi / 2], k)  # b1 = cos(psi0) = 0 (to rounding)
    edge_psi = [0.0, math.pi, -math.pi, 1e-9, math.pi - 1e-9, math.pi / 2 + 1e-13, 3.0]
    edge_alpha = [0.0, 0.0, -math.pi, math.pi - 1e-12, -math.pi, 2.5, -3.1]
    m = min(len(edge_psi), n - k)
    psi[k : k + m] = edge_psi[:m]
    alpha[k : k + m] = edge_alpha[:m]
    return psi, alpha


# -- default run: the kernel's source, interpreted --------------------------------------------
@pytest.mark.parametrize("beta", [0.3, 0.5, 0.75, 0.9])
def test_kernel_source_matches_numpy_engine(beta: float) -> None:
    """The kernel's mathematics (its Python source) gives the numpy engine's numbers."""
    psi, alpha = _starts(24, seed=int(beta * 100))
    ref = integrate_reduced(psi, alpha, beta, engine="numpy")
    got = integrate_interpreted(psi, alpha, beta)
    _assert_same(got, ref)
    assert np.all(got.min_abs_b1[:2] <= 1e-15)  # the singular starts start on b1 = 0
    assert np.all(np.isfinite(got.peak_v)) and np.all(got.cusps == 0)
    if beta < 0.5:
        assert np.all(got.peak_accel == math.inf)


def test_kernel_source_counts_cusps_as_numpy_engine() -> None:
    """Far outside the chart (alpha0 = 60) the runs reach |sin psi| = 1 again and again (cusps,
    inf samples): the kernel's count (points with |cos psi| = 0) is the engine's (steps that
    reached |u| >= 1), and every other output agrees too."""
    psi = np.linspace(-3.0, 3.0, 12)
    alpha = np.full(12, 60.0)
    ref = integrate_reduced(psi, alpha, 0.75, engine="numpy")
    assert np.all(ref.cusps > 10)
    _assert_same(integrate_interpreted(psi, alpha, 0.75), ref)


@settings(max_examples=25, deadline=None)
@given(
    psi=st.one_of(
        st.floats(-math.pi, math.pi), st.sampled_from([math.pi / 2, -math.pi / 2, 0.0, math.pi])
    ),
    alpha=st.floats(-math.pi, math.pi),
    beta=st.floats(0.05, 0.95),
)
def test_kernel_source_any_start(psi: float, alpha: float, beta: float) -> None:
    ref = integrate_reduced([psi], [alpha], beta, engine="numpy")
    _assert_same(integrate_interpreted([psi], [alpha], beta), ref)


def test_engine_choice(monkeypatch: pytest.MonkeyPatch) -> None:
    assert choose_engine("numpy", 10**9) == "numpy"
    with pytest.raises(TBGInputError, match="engine must be one of"):
        choose_engine("fortran", 1)
    monkeypatch.setattr(engine_mod, "kernel_available", lambda: False)
    assert choose_engine("auto", 10**9) == "numpy"  # the fallback without numba
    with pytest.raises(TBGInputError, match="needs numba"):
        integrate_reduced([0.1], [0.2], 0.75, engine="kernel")
    monkeypatch.setattr(engine_mod, "kernel_available", lambda: True)
    monkeypatch.setattr(engine_mod, "_kernel_loaded", lambda: False)
    assert choose_engine("auto", engine_mod.AUTO_MIN_RUNS - 1) == "numpy"
    assert choose_engine("auto", engine_mod.AUTO_MIN_RUNS) == "kernel"
    monkeypatch.setattr(engine_mod, "_kernel_loaded", lambda: True)
    assert choose_engine("auto", 1) == "kernel"


@pytest.mark.parametrize(
    ("psi", "alpha", "what"),
    [([math.nan], [0.0], "psi0"), ([0.0], [math.inf], "alpha0"), ([0.0, 1.0], [0.0], "shape")],
)
def test_integrate_reduced_rejects_bad_input(psi: list[float], alpha: list[float], what: str):  # type: ignore[no-untyped-def]
    with pytest.raises(TBGInputError, match=what):
        integrate_reduced(psi, alpha, 0.75)
    with pytest.raises(TBGInputError, match="workers"):
        integrate_reduced([0.0], [0.0], 0.75, workers=0)


# -- columnar CSV ----------------------------------------------------------------------------
ODD_LINES = [
    "1,2,3\n",
    " 4 , 5 ,6\n",
    '"7","8","9"\n',
    "1_000,2,3\n",  # float() reads it: valid, as it always was
    "nan,1,2\n",
    "1,inf,2\n",
    "1e400,0,0\n",
    "abc,1,2\n",
    "1,2\n",
    "\n",
    "-0.0,1e-300,-3.5\r\n",
]


def test_parse_chunk_is_the_row_rule() -> None:
    """The columnar reader and the row-by-row rule (``float()`` of each cell) agree."""
    rng = np.random.default_rng(4)
    clean = [f"{x!r},{y!r},{t!r}\n" for x, y, t in rng.normal(size=(300, 3)).tolist()]
    for lines in (clean, clean[:50] + ODD_LINES + clean[50:]):
        vals, ok, raw = cli_batch.parse_chunk(lines, [0, 1, 2])
        rvals, rok, rraw = cli_batch._parse_rows(list(csv.reader(lines)), [0, 1, 2])
        np.testing.assert_array_equal(ok, rok)
        np.testing.assert_array_equal(vals[ok], rvals[rok])
        assert raw == {i: rraw[i] for i in np.flatnonzero(~rok)}
    _, ok, _ = cli_batch.parse_chunk(ODD_LINES, [0, 1, 2])
    assert ok.tolist() == [True, True, True, True] + [False] * 6 + [True]


def test_python_format_is_repr() -> None:
    rng = np.random.default_rng(5)
    table = rng.normal(size=(40, 9)) * 10.0 ** rng.uniform(-30, 30, (40, 9))
    table[0, :4] = [math.nan, -0.0, 1e16, 1e-5]
    cusps = rng.integers(0, 3, 40)
    text = cli_batch._format_python(table, cusps).decode()
    expected = "".join(
        ",".join(repr(v) for v in row) + f",{c},ok\n"
        for row, c in zip(table.tolist(), cusps.tolist(), strict=True)
    )
    assert text == expected


def test_compiled_format_source_is_repr() -> None:
    """The compiled formatter's source (``tbg batch``'s rows), interpreted, writes what
    ``repr`` writes (numba need not be installed)."""
    from tbgcontrol.analysis._csvformat import pow10_table
    from tbgcontrol.analysis._kernel import python_source
    from tbgcontrol.cli import _columnar as F

    rng = np.random.default_rng(6)
    vals = np.concatenate(
        [
            rng.normal(size=60) * 10.0 ** rng.uniform(-20, 20, 60),
            [0.1, 1 / 3, 1e16, 9999999999999998.0, 1e-5, 2.0**-60, 5e-324, 1e300, 2.0**60],
            [-0.0, 0.0, math.nan, math.inf, -math.inf, 1.5, 123456789012345.6],
            np.nextafter([1e17, 1e15, 1e-10, 1.0, 10.0], 0.0),
        ]
    )
    table = vals[:, None]
    ints = np.arange(vals.size, dtype=np.int64)
    buf = np.zeros(vals.size * F.ROW_WIDTH, dtype=np.uint8)
    lens = np.zeros(vals.size, dtype=np.int64)
    total = python_source(F._format_rows)(table, ints, pow10_table(), buf, lens)
    pos = 0
    for i, v in enumerate(vals.tolist()):  # the rows one after the other, -1: left out
        if lens[i] >= 0:
            assert buf[pos : pos + lens[i]].tobytes().decode() == f"{v!r},{i},ok\n"
            pos += int(lens[i])
    assert pos == total
    # left to Python's repr: outside the compiled range, or a decision too close to a tie
    # or an interval edge (x = ...559.25 here, and a few more of 1e15-1e17), never many
    left = [v for v, n in zip(vals.tolist(), lens.tolist(), strict=True) if n < 0]
    assert 5e-324 in left and 1e300 in left and len(left) <= 8


def test_cli_batch_bom_and_invalid_rows(tmp_path: Path) -> None:
    src = tmp_path / "s.csv"
    src.write_text("\ufeffid,theta,y,x\na,2,4,3\nb,0,1,nan\nc,1.5,0,\n", encoding="utf-8")
    out = tmp_path / "o.csv"
    args = ["batch", "--starts", str(src), "--tf", "2", "--beta", "0.6", "--out", str(out)]
    assert main(args) == 0
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["status"] for r in rows] == ["ok", "invalid", "invalid"]
    assert rows[1]["x0"] == "nan" and rows[1]["theta0"] == "0" and rows[1]["peak_v"] == ""
    ref = simulate_batch([[3.0, 4.0, 2.0]], (0, 0, 0), 2.0, 0.6, engine="numpy")
    assert float(rows[0]["x_f"]) == ref.final_pose[0, 0]
    assert float(rows[0]["peak_v"]) == ref.peak_v[0]
    bad = tmp_path / "latin1.csv"
    bad.write_bytes("x,y,theta\n1,2,\xe9\n".encode("latin-1"))
    assert main([*args[:2], str(bad), *args[3:]]) == 2


# -- slow: the compiled kernel ---------------------------------------------------------------
@needs_numba
@pytest.mark.slow
@pytest.mark.parametrize("beta", [0.3, 0.5, 0.75, 0.9])
def test_compiled_kernel_matches_numpy_engine(beta: float) -> None:
    psi, alpha = _starts(20_000, seed=7)
    ref = integrate_reduced(psi, alpha, beta, engine="numpy")
    one = integrate_reduced(psi, alpha, beta, engine="kernel", workers=1)
    two = integrate_reduced(psi, alpha, beta, engine="kernel", workers=2)
    _assert_same(one, ref)
    for f in FIELDS:  # threads only split the runs: the same bits
        np.testing.assert_array_equal(getattr(one, f), getattr(two, f))


@needs_numba
@pytest.mark.slow
@pytest.mark.parametrize("n", [0, 1, 63, 64, 65, 1023, 1025, 3000])
def test_compiled_kernel_block_edges(n: int) -> None:
    from tbgcontrol.analysis import _kernel as K

    assert K.BLOCK == 64 and K.BLOCKS_PER_ITEM * K.BLOCK == 1024  # the edges tried here
    psi, alpha = _starts(max(n, 2), seed=n)
    psi, alpha = psi[:n], alpha[:n]
    ref = integrate_reduced(psi, alpha, 0.7, engine="numpy")
    seen: list[tuple[int, int]] = []
    got = integrate_reduced(
        psi, alpha, 0.7, engine="kernel", progress=lambda d, t: seen.append((d, t))
    )
    if n:
        _assert_same(got, ref)
        assert seen[-1] == (n, n)


@needs_numba
@pytest.mark.slow
def test_compiled_batch_and_atlas_unchanged() -> None:
    """simulate_batch and compute_atlas: the kernel gives today's (numpy) outputs."""
    rng = np.random.default_rng(8)
    starts = np.column_stack(
        [rng.uniform(-10, 10, 5000), rng.uniform(-10, 10, 5000), rng.uniform(-4, 4, 5000)]
    )
    goal = (1.0, -2.0, 0.5)
    starts[:50, :2] = goal[:2]  # at the goal position: a turn on the spot
    d = starts[50:100, :2] - goal[:2]  # exactly singular: heading across the line to the goal
    starts[50:100, 2] = np.arctan2(d[:, 1], d[:, 0]) + math.pi / 2
    a = simulate_batch(starts, goal, 3.0, 0.65, engine="numpy")
    b = simulate_batch(starts, goal, 3.0, 0.65, engine="kernel", workers=2)
    for f in ("final_pose", "peak_v", "peak_omega", "peak_accel", "path_length", "min_abs_b1"):
        x, y = getattr(a, f), getattr(b, f)
        # final poses are the goal plus ~1e-17 r0: relative to the goal's scale there
        scale = np.abs(x) + (10.0 if f == "final_pose" else 0.0)
        same = (np.abs(y - x) <= RTOL * scale) | (np.isnan(x) & np.isnan(y))
        assert same.all(), (f, x[~same][:3], y[~same][:3])
    np.testing.assert_array_equal(a.cusps, b.cusps)
    assert np.isnan(b.min_abs_b1[:50]).all() and np.all(b.min_abs_b1[50:100] < 1e-7)
    ref = compute_atlas(0.75, 48, engine="numpy")
    got = compute_atlas(0.75, 48, engine="kernel", workers=2)
    for f in ("peak_v", "peak_omega", "peak_accel", "path_length", "min_abs_b1", "cusps"):
        np.testing.assert_allclose(getattr(got, f), getattr(ref, f), rtol=RTOL, atol=0.0)
    np.testing.assert_allclose(got.turn, ref.turn, rtol=RTOL, atol=1e-14)


@needs_numba
@pytest.mark.slow
def test_cli_batch_kernel_path_same_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled path (kernel + compiled formatter) writes numpy + repr's file (its numbers
    to a few ulp: ``_same_numbers``)."""
    rng = np.random.default_rng(10)
    lines = [f"{x!r},{y!r},{t!r}\n" for x, y, t in (rng.normal(size=(3000, 3)) * 5).tolist()]
    for i, odd in zip(rng.choice(3000, len(ODD_LINES), replace=False), ODD_LINES, strict=True):
        lines[i] = odd
    src = tmp_path / "s.csv"
    src.write_text("x,y,theta\n" + "".join(lines))
    outs = []
    for fast in (False, True):
        out = tmp_path / f"o{fast}.csv"
        monkeypatch.setattr(engine_mod, "AUTO_MIN_RUNS", 1 if fast else 10**12)
        monkeypatch.setattr(engine_mod, "_kernel_loaded", lambda: False)
        monkeypatch.setattr(cli_batch, "CHUNK_LINES", 512)  # several chunks
        assert main(["batch", "--starts", str(src), "--tf", "1.5", "--beta", "0.8",
                     "--out", str(out)]) == 0  # fmt: skip
        outs.append(out.read_bytes())
    assert_same_numbers(outs[0], outs[1])
    rows = sum(1 for line in lines if line.strip())  # blank lines are not rows (issue #13)
    assert outs[0].count(b"\n") == 1 + rows


# -- regression: today's outputs against those of commit ca2fa18 (issue #14) ------------------
REFERENCE = Path(__file__).parent / "data" / "batch_atlas_ca2fa18.npz"


def _check_against_reference(engine: Engine) -> None:
    """simulate_batch and compute_atlas on the fixed inputs of ``make_reference_outputs.py``
    give the outputs of commit ca2fa18 to 1e-12 relative (the kernel's rework changed how,
    not what, it computes)."""
    from . import make_reference_outputs as mk

    ref = np.load(REFERENCE)
    starts = ref["starts"]
    # the same inputs (to a unit in the last place: numpy's vectorised arctan2 on CPUs with
    # AVX-512 is not libm's); the runs below start from the stored ones
    np.testing.assert_allclose(starts, mk.reference_starts(), rtol=0.0, atol=1e-14)
    for beta, tf, n in mk.CASES:
        got = simulate_batch(starts[:n], ref["goal"], tf, beta, engine=engine, workers=2)
        for f in mk.BATCH_FIELDS:
            np.testing.assert_allclose(
                getattr(got, f), ref[f"batch_{beta}_{f}"], rtol=1e-12, atol=0.0,
                equal_nan=True, err_msg=f"beta={beta} {f}",
            )  # fmt: skip
    atlas = compute_atlas(mk.ATLAS_BETA, mk.ATLAS_RES, engine=engine, workers=2)
    for f in mk.ATLAS_FIELDS:
        # (atol: an entry that is a cancellation's residue, 3e-13 rad, moves by an ulp of pi)
        np.testing.assert_allclose(
            getattr(atlas, f), ref[f"atlas_{f}"], rtol=1e-12, atol=1e-15, err_msg=f"atlas {f}"
        )


def test_outputs_unchanged_from_ca2fa18_numpy() -> None:
    _check_against_reference("numpy")


@needs_numba
@pytest.mark.slow
def test_outputs_unchanged_from_ca2fa18_kernel() -> None:
    _check_against_reference("kernel")


# -- the compiled one-pass simulate_batch: its source, interpreted ---------------------------
def test_kernel_wrap_is_geometry_wrap() -> None:
    """The kernel's scalar wrap gives geometry.wrap_angle's bits (ties and huge angles too)."""
    from tbgcontrol.analysis import _kernel as K
    from tbgcontrol.geometry import PI_TIE_TOL, wrap_angle

    rng = np.random.default_rng(11)
    pi = math.pi
    a = np.concatenate(
        [
            rng.uniform(-20, 20, 300),
            rng.uniform(-1e9, 1e9, 50),
            [0.0, -0.0, pi, -pi, pi - PI_TIE_TOL, pi - 2 * PI_TIE_TOL, 3 * pi, -3 * pi],
            [2 * pi, -2 * pi, 1e6, -1e6, np.nextafter(1e6, 2e6), 1e17, -3e300],
        ]
    )
    wrap = K.python_source(K.wrap)
    got = np.array([wrap(float(x)) for x in a])
    np.testing.assert_array_equal(got, wrap_angle(a))


def test_kernel_simulate_source_matches_numpy_engine() -> None:
    """simulate_batch's compiled pass (its source, interpreted) gives the numpy path's numbers:
    at the goal, exactly singular, huge start and goal headings, three accel modes."""
    from tbgcontrol.analysis import _kernel as K
    from tbgcontrol.analysis.batch import _simulate_compiled

    rng = np.random.default_rng(12)
    p = np.column_stack([rng.uniform(-5, 5, 14), rng.uniform(-5, 5, 14), rng.uniform(-4, 4, 14)])
    many = K.python_source(K.simulate_many, BLOCK=4)
    for goal, beta in (((1.0, -2.0, 0.5), 0.75), ((0.0, 0.0, 0.0), 0.5), ((2.0, 1.0, 3e6), 0.3)):
        q = p.copy()
        q[0, :2] = goal[:2]  # at the goal position
        d = q[1, :2] - np.asarray(goal[:2])
        q[1, 2] = math.atan2(d[1], d[0]) + math.pi / 2  # exactly singular
        q[2, 2] = 5e7  # a huge heading
        ref = simulate_batch(q, goal, 1.7, beta, engine="numpy")
        got = _simulate_compiled(q, np.asarray(goal), 1.7, beta, 1, many=many)
        assert got is not None
        for f in ("final_pose", "peak_v", "peak_omega", "peak_accel", "path_length",
                  "min_abs_b1", "cusps"):  # fmt: skip
            np.testing.assert_allclose(
                getattr(got, f), getattr(ref, f), rtol=RTOL, atol=0.0, equal_nan=True, err_msg=f
            )
    huge = np.array([[1e308, -1e308, 0.0]])  # the goal frame overflows: left to numpy
    with np.errstate(over="ignore", invalid="ignore"):  # (numpy scalars, interpreted)
        far = np.array([-1e308, 1e308, 0.0])
        assert _simulate_compiled(huge, far, 1.0, 0.7, 1, many=many) is None
    with pytest.raises(TBGInputError, match="finite"), np.errstate(all="ignore"):
        simulate_batch(huge, (-1e308, 1e308, 0.0), 1.0, 0.7, engine="numpy")
