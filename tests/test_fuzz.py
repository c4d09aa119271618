"""Property-based fuzzing of the ``tbg`` parsers and the public API (issue #13).

Invariants, whatever the input (finite or not, 1e-300 to 1e300, odd CSVs, folders as files):

* the CLI exits 0 or 2, never with a traceback, on 2 with exactly one line on stderr, and in
  a bounded time (an interval timer aborts a run past its bound);
* the API returns or raises :class:`TBGInputError`, never another exception or a numpy
  floating-point warning;
* whatever exits 0 (returns) ends at the goal to the core accuracy: position within
  1e-8 r0 and heading within 1e-7 rad, the heading compared as a direction;
* ``tbg plan``'s run respects every limit it was given.

The default run is derandomised and small (CI); ``-m slow`` runs the same properties on
many more examples.
"""

from __future__ import annotations

import contextlib
import csv
import gzip
import json
import math
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, example, given, settings
from hypothesis import strategies as st

from tbgcontrol import TBGController, TBGInputError, TimeBaseGenerator, simulate

from ._clirun import OK, USAGE, assert_at_goal, assert_clean, heading_error, read_rows, run_cli

#: CI: few derandomised examples and no shrinking (a failure is reported as drawn, at once:
#: shrinking re-runs runs that may each take seconds).
FAST = settings(
    max_examples=12,
    derandomize=True,
    deadline=None,
    database=None,
    phases=[Phase.explicit, Phase.generate],
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
LONG = settings(
    max_examples=300,
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

# -- numbers ----------------------------------------------------------------------------
extreme = st.builds(
    lambda m, e, s: s * m * 10.0**e,
    st.floats(1.0, 9.999),
    st.integers(-300, 300),
    st.sampled_from([-1.0, 1.0]),
)
ordinary = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)
any_float = st.floats(allow_nan=True, allow_infinity=True)
numbers = st.one_of(ordinary, extreme, any_float, st.sampled_from([0.0, -0.0, 1e-320, 5e-324]))
finite_numbers = st.one_of(ordinary, extreme, st.sampled_from([0.0, -0.0, 1e-320, 5e-324]))
#: what a user may type where a number is wanted
number_text = st.one_of(
    numbers.map(repr),
    st.sampled_from(["nan", "-inf", "1e400", "-1e-400", "0x10", "", " 3 ", "1_000", "1,5", "pi"]),
)
# mostly valid, so that most examples run; the rest anything at all
tfs = st.one_of(st.floats(1e-3, 100.0), st.floats(1e-3, 100.0), numbers)
betas = st.one_of(
    st.floats(0.05, 0.95), st.floats(0.05, 0.95), numbers, st.sampled_from([1e-9, 0.5, 1 - 1e-9])
)


@contextlib.contextmanager
def no_fp_warnings() -> Iterator[None]:
    """numpy's floating-point warnings are bugs here; deliberate library warnings are not."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        warnings.filterwarnings(
            "error", message=".*(overflow|invalid value|divide by zero|underflow).*"
        )
        yield


# -- CLI: simulate ------------------------------------------------------------------------
def _simulate_property(start: list[str], tf: str, beta: str, goal: list[str] | None) -> None:
    argv = ["simulate", "--start", *start, "--tf", tf, "--beta", beta]
    if goal is not None:
        argv += ["--goal", *goal]
    with no_fp_warnings():
        res = run_cli(argv, timeout=30)
    assert_clean(res)
    if res.rc == OK:
        head, data = read_rows(res.out)
        assert head == ["t", "x", "y", "theta", "v", "omega"]
        assert np.all(np.isfinite(data)), "non-finite cell in an exit-0 run"
        assert data[-1, 0] == pytest.approx(float(tf), rel=1e-12)
        g = [float(c) for c in goal] if goal is not None else [0.0, 0.0, 0.0]
        assert_at_goal([float(c) for c in start], data[-1, 1:4], g)


start_text = st.lists(number_text, min_size=3, max_size=3)
goal_text = st.none() | st.lists(st.one_of(ordinary, extreme).map(repr), min_size=3, max_size=3)


@FAST
@given(start=start_text, tf=tfs.map(repr), beta=betas.map(repr), goal=goal_text)
@example(start=["3", "4", "1e17"], tf="1.0", beta="0.75", goal=None)
@example(start=["1e-300", "1e-300", "1"], tf="1.0", beta="0.75", goal=None)
@example(start=["1e300", "-1e300", "-2"], tf="1.0", beta="0.75", goal=["1", "2", "3"])
def test_fuzz_cli_simulate(start: list[str], tf: str, beta: str, goal: list[str] | None) -> None:
    _simulate_property(start, tf, beta, goal)


@pytest.mark.slow
@LONG
@given(start=start_text, tf=tfs.map(repr), beta=betas.map(repr), goal=goal_text)
def test_fuzz_cli_simulate_long(
    start: list[str], tf: str, beta: str, goal: list[str] | None
) -> None:
    _simulate_property(start, tf, beta, goal)


# options that shape the rows: whatever they are, refused or the rows are right
def _rows_property(dt: str | None, t_end: str | None, rate: str | None) -> None:
    argv = ["simulate", "--start", "3", "4", "2", "--tf", "1", "--beta", "0.75"]
    for flag, val in (("--dt", dt), ("--t-end", t_end), ("--rate", rate)):
        if val is not None:
            argv += [flag, val]
    res = run_cli(argv, timeout=30)
    assert_clean(res)
    if res.rc != OK:
        return
    _, data = read_rows(res.out)
    t = data[:, 0]
    assert t[0] == 0.0 and np.all(np.diff(t) > 0.0)
    end = float(t_end) if t_end is not None else 1.0
    assert t[-1] == pytest.approx(end, rel=1e-12)
    np.testing.assert_array_equal(data[0, 1:4], [3.0, 4.0, 2.0])
    if end >= 1.0:
        assert np.any(np.abs(t - 1.0) <= 1e-12)  # a row at tf
        if rate is None:
            assert_at_goal((3.0, 4.0, 2.0), data[-1, 1:4])


steps = st.one_of(st.floats(1e-3, 5.0), numbers, st.sampled_from([1e-9, 1e9, 1e-7]))


@FAST
@given(
    dt=st.none() | steps.map(repr),
    t_end=st.none() | st.one_of(st.floats(0.01, 5.0), numbers).map(repr),
    rate=st.none() | st.one_of(st.floats(1.0, 500.0), numbers).map(repr),
)
def test_fuzz_cli_rows(dt: str | None, t_end: str | None, rate: str | None) -> None:
    _rows_property(dt, t_end, rate)


@pytest.mark.slow
@LONG
@given(
    dt=st.none() | steps.map(repr),
    t_end=st.none() | st.one_of(st.floats(0.01, 5.0), numbers).map(repr),
    rate=st.none() | st.one_of(st.floats(1.0, 500.0), numbers).map(repr),
)
def test_fuzz_cli_rows_long(dt: str | None, t_end: str | None, rate: str | None) -> None:
    _rows_property(dt, t_end, rate)


# -- CLI: plan --------------------------------------------------------------------------
LIMITS = {
    "--v-max": "peak_v",
    "--w-max": "peak_omega",
    "--a-max": "peak_accel",
    "--alpha-max": "peak_alpha",
}


def _plan_property(start: list[str], beta: str, limits: dict[str, str], wheels: bool) -> None:
    argv = ["plan", "--start", *start, "--beta", beta, "--json"]
    for flag, val in limits.items():
        argv += [flag, val]
    if wheels:
        argv += ["--wheel-max", "20", "--wheel-radius", "0.05", "--track", "0.3"]
    with no_fp_warnings():
        res = run_cli(argv, timeout=30)
    assert_clean(res)
    if res.rc != OK:
        return
    doc = json.loads(res.out)
    assert math.isfinite(doc["tf"]) and doc["tf"] > 0.0
    for flag, key in LIMITS.items():
        if flag in limits and doc[key] is not None:
            assert doc[key] <= float(limits[flag]) * (1 + 1e-6), (flag, doc)
    if wheels and doc["peak_wheel"] is not None:
        assert doc["peak_wheel"] <= 20.0 * (1 + 1e-6)
    assert doc["binding"] in {"v_max", "omega_max", "a_max", "alpha_max", "wheel_speed_max"}


plan_limits = st.dictionaries(
    st.sampled_from(sorted(LIMITS)), st.one_of(st.floats(1e-3, 1e3), numbers).map(repr)
)


@FAST
@given(start=start_text, beta=betas.map(repr), limits=plan_limits, wheels=st.booleans())
@example(start=["1e200", "0", "0"], beta="0.75", limits={"--v-max": "1"}, wheels=False)
@example(start=["1e-300", "0", "0"], beta="0.75", limits={"--v-max": "1"}, wheels=False)
def test_fuzz_cli_plan(start: list[str], beta: str, limits: dict[str, str], wheels: bool) -> None:
    _plan_property(start, beta, limits, wheels)


@pytest.mark.slow
@LONG
@given(start=start_text, beta=betas.map(repr), limits=plan_limits, wheels=st.booleans())
def test_fuzz_cli_plan_long(
    start: list[str], beta: str, limits: dict[str, str], wheels: bool
) -> None:
    _plan_property(start, beta, limits, wheels)


# -- CLI: odd CSVs for batch ------------------------------------------------------------
cell = st.one_of(
    finite_numbers.map(repr),
    st.sampled_from(["nan", "inf", "", " ", "abc", "1e999", "-0", " 2.5 ", '"3"', "1;2"]),
)


@st.composite
def odd_csv(draw: st.DrawFn) -> tuple[bytes, int, list[list[str]]]:
    """CSV bytes with x,y,theta among other columns, plus the data rows it holds."""
    extra = draw(st.lists(st.sampled_from(["id", "note", "z"]), max_size=2, unique=True))
    cols = draw(st.permutations(["x", "y", "theta", *extra]))
    pad = draw(st.sampled_from(["", " "]))
    nl = draw(st.sampled_from(["\n", "\r\n"]))
    lines = [",".join(pad + c + pad for c in cols)]
    rows = []
    for _ in range(draw(st.integers(0, 6))):
        if draw(st.booleans()) and draw(st.booleans()):
            lines.append(draw(st.sampled_from(["", "   "])))  # a blank line
            continue
        vals = {c: draw(cell) for c in cols}
        lines.append(",".join(vals[c] for c in cols))
        rows.append([vals["x"], vals["y"], vals["theta"]])
    text = nl.join(lines) + (nl if draw(st.booleans()) else "")
    data = text.encode()
    if draw(st.booleans()):
        data = b"\xef\xbb\xbf" + data  # "CSV UTF-8" as spreadsheets write it
    kind = draw(st.sampled_from(["plain", "plain", "gzip"]))
    if kind == "gzip":
        data = gzip.compress(data)
    return data, len(rows), rows


def _csv_property(tmp: Path, doc: tuple[bytes, int, list[list[str]]], name: str) -> None:
    data, n_rows, rows = doc
    src = tmp / name
    src.write_bytes(data)
    out = tmp / "out.csv"
    with no_fp_warnings():
        res = run_cli(["batch", "--starts", src, "--tf", "1", "--beta", "0.75", "--out", out,
                       "--force"], timeout=30)  # fmt: skip
    assert_clean(res)
    if res.rc != OK:
        assert not out.exists() or out.stat().st_mtime_ns <= src.stat().st_mtime_ns
        return
    got = [ln.split(",") for ln in out.read_text().splitlines()[1:]]
    assert len(got) == n_rows, (got, rows)
    for raw, row in zip(rows, got, strict=True):
        try:  # a cell as CSV reads it: "3" (quoted) is the number 3
            start = [float(c) for c in next(csv.reader([",".join(raw)]))]
        except (ValueError, StopIteration, csv.Error):
            start = [math.nan]
        if all(math.isfinite(c) for c in start) and len(start) == 3:
            assert row[-1] != "invalid", (raw, row)
            assert_at_goal(start, [float(c) for c in row[3:6]])
        else:
            assert row[-1] == "invalid", (raw, row)


@FAST
@given(doc=odd_csv(), name=st.sampled_from(["s.csv", "s.csv.gz", "s.txt"]))
def test_fuzz_cli_batch_csv(
    tmp_path_factory: pytest.TempPathFactory, doc: tuple[bytes, int, list[list[str]]], name: str
) -> None:
    _csv_property(tmp_path_factory.mktemp("csv"), doc, name)


@pytest.mark.slow
@LONG
@given(doc=odd_csv(), name=st.sampled_from(["s.csv", "s.csv.gz", "s.txt"]))
def test_fuzz_cli_batch_csv_long(
    tmp_path_factory: pytest.TempPathFactory, doc: tuple[bytes, int, list[list[str]]], name: str
) -> None:
    _csv_property(tmp_path_factory.mktemp("csv"), doc, name)


@pytest.mark.parametrize("what", ["folder", "missing", "devnull", "empty", "header-only", "binary"])
def test_cli_batch_odd_files(tmp_path: Path, what: str) -> None:
    src = {
        "folder": tmp_path,
        "missing": tmp_path / "nope.csv",
        "devnull": Path("/dev/null"),
        "empty": tmp_path / "e.csv",
        "header-only": tmp_path / "h.csv",
        "binary": tmp_path / "b.csv",
    }[what]
    if what == "empty":
        src.write_bytes(b"")
    elif what == "header-only":
        src.write_text("x,y,theta\n")
    elif what == "binary":
        src.write_bytes(bytes(range(256)) * 4)
    out = tmp_path / "o.csv"
    res = run_cli(["batch", "--starts", src, "--tf", "1", "--beta", "0.75", "--out", out])
    assert_clean(res)
    if res.rc == USAGE:
        assert "--starts" in res.err
    else:  # header only: a valid, empty batch
        assert what == "header-only"
        assert len(out.read_text().splitlines()) == 1


# -- public API --------------------------------------------------------------------------
poses_any = st.lists(numbers, min_size=3, max_size=3)
poses_finite = st.lists(finite_numbers, min_size=3, max_size=3)
goals = st.lists(st.one_of(ordinary, extreme), min_size=3, max_size=3)


def _api(call: Callable[[], Any]) -> Any:
    """Call; a TBGInputError is a clean refusal (returns None), anything else fails."""
    with no_fp_warnings():
        try:
            return call()
        except TBGInputError:
            return None


def _simulate_api_property(start: list[float], goal: list[float], tf: float, beta: float) -> None:
    def run() -> Any:
        return simulate(TBGController.from_params(tf, beta, goal), start)

    res = _api(run)
    if res is None:
        return
    assert res.t[-1] == pytest.approx(tf, rel=1e-12)
    assert np.all(np.isfinite(res.pose)) and np.all(np.isfinite(res.u))
    assert_at_goal(start, res.pose[-1], goal)


api_tfs = st.one_of(st.floats(1e-3, 100.0), st.sampled_from([1e-300, 1e300, 5e-324]))
api_betas = st.one_of(st.floats(0.05, 0.95), st.sampled_from([1e-9, 0.5, 1 - 1e-9]))


@FAST
@given(start=poses_finite, goal=goals, tf=api_tfs, beta=api_betas)
@example(start=[3.0, 4.0, 1e17], goal=[0.0, 0.0, 0.0], tf=1.0, beta=0.75)
@example(start=[1e-300, 0.0, 0.0], goal=[0.0, 0.0, 0.0], tf=1.0, beta=0.75)
# singular start 1e22 m out: b1 from the poses cancels to 0 (found by the long form)
@example(start=[0.0, 0.0, 0.0], goal=[0.0, -1e22, 0.0], tf=1.0, beta=0.875)
def test_fuzz_api_simulate(start: list[float], goal: list[float], tf: float, beta: float) -> None:
    _simulate_api_property(start, goal, tf, beta)


@pytest.mark.slow
@LONG
@given(start=poses_finite, goal=goals, tf=api_tfs, beta=api_betas)
def test_fuzz_api_simulate_long(
    start: list[float], goal: list[float], tf: float, beta: float
) -> None:
    _simulate_api_property(start, goal, tf, beta)


def _controller_property(pose: list[float], t: float, tf: float, beta: float) -> None:
    def call() -> Any:
        return TBGController.from_params(tf, beta)(t, pose)

    out = _api(call)
    if out is None:
        return
    v, w = (float(c) for c in out)
    assert math.isfinite(v) and math.isfinite(w), (pose, t, v, w)
    if not 0.0 < t < tf:
        assert (v, w) == (0.0, 0.0)


@FAST
@given(pose=poses_any, t=numbers, tf=api_tfs, beta=api_betas)
def test_fuzz_api_controller(pose: list[float], t: float, tf: float, beta: float) -> None:
    _controller_property(pose, t, tf, beta)


@pytest.mark.slow
@LONG
@given(pose=poses_any, t=numbers, tf=api_tfs, beta=api_betas)
def test_fuzz_api_controller_long(pose: list[float], t: float, tf: float, beta: float) -> None:
    _controller_property(pose, t, tf, beta)


def _timebase_property(t: list[float], tf: float, beta: float) -> None:
    tb = _api(lambda: TimeBaseGenerator(tf, beta))
    if tb is None:
        return
    for arg in (np.array(t), *t[:2]):
        xi = _api(lambda a=arg: tb.xi(a))
        if xi is None:
            continue
        xi = np.atleast_1d(np.asarray(xi, dtype=np.float64))
        tt = np.atleast_1d(np.asarray(arg, dtype=np.float64))
        fin = np.isfinite(tt)
        assert np.all((xi[fin] >= 0.0) & (xi[fin] <= 1.0))
        assert np.all(xi[tt <= 0.0] == 1.0) and np.all(xi[tt >= tf] == 0.0)
        gain = _api(lambda a=arg: tb.gain(a))
        if gain is not None:
            g = np.atleast_1d(np.asarray(gain))
            inside = fin & (tt > 0.0) & (tt < tf)
            assert np.all(np.isfinite(g[inside]) & (g[inside] <= 0.0))


@FAST
@given(t=st.lists(numbers, min_size=1, max_size=6), tf=api_tfs, beta=api_betas)
def test_fuzz_api_timebase(t: list[float], tf: float, beta: float) -> None:
    _timebase_property(t, tf, beta)


@pytest.mark.slow
@LONG
@given(t=st.lists(numbers, min_size=1, max_size=6), tf=api_tfs, beta=api_betas)
def test_fuzz_api_timebase_long(t: list[float], tf: float, beta: float) -> None:
    _timebase_property(t, tf, beta)


def _t_eval_property(t_eval: list[float]) -> None:
    ctrl = TBGController.from_params(1.0, 0.75)
    run = _api(lambda: simulate(ctrl, (3.0, 4.0, 2.0), t_eval=t_eval))
    if run is None:
        return
    np.testing.assert_array_equal(run.t, np.asarray(t_eval, dtype=np.float64))
    late = run.t >= 1.0
    for pose in run.pose[late]:
        assert_at_goal((3.0, 4.0, 2.0), pose)
    assert heading_error(run.pose[0, 2], 2.0) <= 1e-12 or run.t[0] > 0.0


@FAST
@given(t_eval=st.lists(st.one_of(st.floats(0.0, 3.0), numbers), max_size=6))
def test_fuzz_api_t_eval(t_eval: list[float]) -> None:
    _t_eval_property(t_eval)


@pytest.mark.slow
@LONG
@given(t_eval=st.lists(st.one_of(st.floats(0.0, 3.0), numbers), max_size=6))
def test_fuzz_api_t_eval_long(t_eval: list[float]) -> None:
    _t_eval_property(t_eval)
