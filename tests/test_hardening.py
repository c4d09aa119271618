"""Issue #13: every case it lists, as a test. No hangs, no tracebacks, no silent wrong answers.

Each test is bounded in time: in-process runs by an interval timer (:func:`run_cli`), child
processes by a timeout (:func:`run_sub`). The expectations are analytic facts of law (19)
and the TBG (``r = r0 xi``, ``|xi'|max = gamma 4^-beta``, ...) or the documented CLI contract:

* exit 0: done; 2: refused, one line on stderr naming the flag typed; 130: interrupted
  (one line, no outputs); 1: an internal error (one line pointing to ``--debug``) or, for
  ``reproduce``, a failed check.
* budgets before work: ``--max-rows`` (default 1e7), ``--max-memory`` (GiB, default 2),
  ``--max-frames`` (``animate``); outputs checked before computing; an existing output file
  is replaced only with ``--force``; an output is never an input.
"""

from __future__ import annotations

import gzip
import io
import math
import os
import pty
import select
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from tbgcontrol import TBGController, TBGInputError, TimeBaseGenerator, simulate
from tbgcontrol.timebase import TF_MIN

from ._clirun import (
    INTERRUPTED,
    OK,
    USAGE,
    assert_at_goal,
    assert_clean,
    assert_usage_error,
    limit_child,
    no_temp_left,
    read_only_dir,
    read_rows,
    run_cli,
    run_sub,
    sub_env,
)

SIM = ["simulate", "--tf", "1", "--beta", "0.75"]


def gamma_tbg(tf: float, beta: float) -> float:
    """``gamma = Gamma(1-beta)^2 / (tf Gamma(2-2beta))`` (eq. 6), from math.lgamma."""
    return math.exp(2.0 * math.lgamma(1.0 - beta) - math.lgamma(2.0 - 2.0 * beta)) / tf


def final_row(text: str) -> np.ndarray:
    head, data = read_rows(text)
    assert head == ["t", "x", "y", "theta", "v", "omega"]
    return data[-1]


# -- wrong or hanging results -----------------------------------------------------------
@pytest.mark.parametrize("theta", ["1e10", "1e17", "-1e300"])
def test_simulate_huge_heading_ends_at_goal(theta: str) -> None:
    res = run_cli([*SIM, "--start", "3", "4", theta])
    assert res.rc == OK, res.err
    last = final_row(res.out)
    assert last[0] == 1.0
    assert_at_goal((3.0, 4.0, float(theta)), last[1:4])


@pytest.mark.parametrize(("law", "rate"), [("tbg-robot", ["--rate", "50"]), ("dock", [])])
def test_simulate_every_timed_law_of_the_registry(law: str, rate: list[str]) -> None:
    # every law --controller lists that takes --tf and --beta runs and arrives at --tf
    res = run_cli(["simulate", "--controller", law, "--tf", "4", "--beta", "0.75", *rate,
                   "--start", "-1", "0.5", "0.3"])  # fmt: skip
    assert res.rc == OK, res.err
    last = final_row(res.out)
    assert last[0] == 4.0
    assert math.hypot(last[1], last[2]) < 1e-6 and abs(last[3]) < 1e-6
    res = run_cli(["simulate", "--controller", law, "--t-end", "4", "--start", "1", "2", "0"])
    assert_usage_error(res, "--tf")


@pytest.mark.slow
@pytest.mark.parametrize("theta", ["1e10", "1e15", "1e16", "1e17", "1e18", "-1e300"])
def test_simulate_huge_heading_ends_at_goal_subprocess(theta: str) -> None:
    res = run_sub([*SIM, "--start", "3", "4", theta], timeout=20)
    assert res.rc == OK, res.err
    assert_at_goal((3.0, 4.0, float(theta)), final_row(res.out)[1:4])


def test_simulate_huge_heading_agrees_with_batch(tmp_path: Path) -> None:
    """``tbg batch`` and ``simulate`` end at the same pose, the goal, from theta0 = 1e17.

    (A heading column that carries 1e17 on cannot say where the robot points: a float there
    has a resolution of 16 rad. The final heading must be the goal's as a direction.)
    """
    starts = tmp_path / "s.csv"
    starts.write_text("x,y,theta\n3,4,1e17\n")
    out = tmp_path / "b.csv"
    res = run_cli(["batch", "--starts", starts, "--tf", "1", "--beta", "0.75", "--out", out])
    assert res.rc == OK, res.err
    row = [float(c) for c in out.read_text().splitlines()[1].split(",")[3:6]]
    sim = final_row(run_cli([*SIM, "--start", "3", "4", "1e17"]).out)[1:4]
    assert_at_goal((3.0, 4.0, 1e17), row)
    assert_at_goal((3.0, 4.0, 1e17), sim)


@pytest.mark.parametrize(
    "start", [("1e-300", "1e-300", "1"), ("1e-300", "0", "0"), ("1e300", "-1e300", "2")]
)
def test_simulate_extreme_distance(start: tuple[str, str, str]) -> None:
    """Any finite start runs as fast as an ordinary one and ends at the goal, or is refused."""
    res = run_cli([*SIM, "--start", *start], timeout=15)
    assert_clean(res)
    if res.rc == OK:
        assert_at_goal([float(s) for s in start], final_row(res.out)[1:4])


def test_simulate_tiny_straight_start_stays_on_the_line() -> None:
    """From (x0, 0, 0) law (19) drives straight in: x = x0 xi(t), y = 0, never beyond x0."""
    res = run_cli([*SIM, "--start", "1e-300", "0", "0", "--dt", "0.125"])
    assert_clean(res)
    if res.rc != OK:
        return
    _, data = read_rows(res.out)
    np.testing.assert_array_equal(data[:, 0], np.arange(9) / 8.0)
    xi = TimeBaseGenerator(1.0, 0.75).xi(data[:-1, 0])
    np.testing.assert_allclose(data[:-1, 1], 1e-300 * xi, rtol=1e-9, atol=0.0)
    assert np.all(data[:, 2] == 0.0) and np.all(data[:, 3] == 0.0)
    assert 0.0 <= data[-1, 1] <= 1e-308


def test_plan_huge_start_no_warning_no_false_reason() -> None:
    """Straight start: peak |v| = r0 gamma 4^-beta, so tf = r0 gamma(1) 4^-beta / v_max;
    beyond the time base's 1e9 s it is refused (one line, no false b1 = 0 reason)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = run_cli(["plan", "--start", "1e8", "0", "0", "--beta", "0.75", "--v-max", "1"])
        huge = run_cli(["plan", "--start", "1e200", "0", "0", "--beta", "0.75", "--v-max", "1"])
    assert res.rc == OK, res.err
    assert "Warning" not in res.err and "b1 = 0" not in res.err
    tf = float(res.out.split("tf = ")[1].split()[0])
    assert tf == pytest.approx(1e8 * gamma_tbg(1.0, 0.75) * 4**-0.75, rel=1e-5)
    assert huge.rc == 2 and "Warning" not in huge.err and "b1 = 0" not in huge.err
    assert "1e+09 s" in huge.err and len(huge.err.strip().splitlines()) == 1


def test_plan_tiny_start_no_traceback() -> None:
    res = run_cli(["plan", "--start", "1e-300", "0", "0", "--beta", "0.75", "--v-max", "1"])
    assert_clean(res)
    if res.rc == OK:
        tf = float(res.out.split("tf = ")[1].split()[0])
        # the shortest tf for v_max (1e-300 gamma 4^-beta s), raised to the 1e-9 s a time
        # base accepts: a tf the rest of the library takes
        shortest = 1e-300 * gamma_tbg(1.0, 0.75) * 4**-0.75
        assert tf == pytest.approx(max(shortest, TF_MIN), rel=1e-5)


def test_plan_turn_on_the_spot_is_not_the_goal() -> None:
    """At the goal position 1 rad off: v = 0 throughout, so --v-max cannot set tf."""
    res = run_cli(["plan", "--start", "0", "0", "1", "--beta", "0.75", "--v-max", "1"])
    line = assert_usage_error(res, "--w-max")
    assert "start is the goal" not in line


def test_plan_turn_on_the_spot_with_turn_limit() -> None:
    """omega = alpha0 xi' on the spot: peak |omega| = |alpha0| gamma 4^-beta."""
    res = run_cli(["plan", "--start", "0", "0", "1", "--beta", "0.75", "--w-max", "2"])
    assert res.rc == OK, res.err
    tf = float(res.out.split("tf = ")[1].split()[0])
    assert tf == pytest.approx(1.0 * gamma_tbg(1.0, 0.75) * 4**-0.75 / 2.0, rel=1e-6)


def test_plan_start_is_goal() -> None:
    res = run_cli(["plan", "--start", "1", "2", "0.5", "--goal", "1", "2", "0.5", "--beta", "0.75",
                   "--v-max", "1"])  # fmt: skip
    assert_usage_error(res, "goal")


def test_controller_b1_floor_warns() -> None:
    """At b1 = 0 the command is the b1 floor's (12 527 m/s here): never without a warning."""
    ctrl = TBGController(TimeBaseGenerator(1.0, 0.75))
    with pytest.warns(Warning, match="b1"):
        v, w = ctrl(0.3, (1.0, 0.0, math.pi / 2))
    assert math.isfinite(v) and math.isfinite(w)


@pytest.mark.parametrize("floor", [0.0, -1e-4, 1.0, 2.0, math.nan, math.inf])
def test_b1_floor_outside_the_open_unit_interval_is_refused(floor: float) -> None:
    """|b1| <= 1 (a cosine): a floor of 1 or more would replace every b1, 0 or less none."""
    from tbgcontrol import TBGRobotController

    for make in (
        lambda: TBGController(TimeBaseGenerator(1.0, 0.75), b1_floor=floor),
        lambda: TBGRobotController(4.0, 0.75, b1_floor=floor),
    ):
        with pytest.raises(TBGInputError, match="b1_floor"):
            make()


def test_xi_nan_is_clean() -> None:
    tb = TimeBaseGenerator(1.0, 0.75)
    for t in (math.nan, np.nan, np.float64("nan")):
        try:
            out = tb.xi(t)
        except TBGInputError as exc:
            assert "t" in str(exc) and "integer" not in str(exc)  # noqa: PT017
        else:
            assert np.isnan(out)
    assert float(tb.xi(math.inf)) == 0.0 and float(tb.xi(-math.inf)) == 1.0
    scalar = [float(tb.xi(t)) for t in (0.1, 0.5, 0.9)]
    np.testing.assert_allclose(scalar, tb.xi(np.array([0.1, 0.5, 0.9])), rtol=1e-12)


@pytest.mark.parametrize(
    "t_eval", [[], [0.0, math.nan, 1.0], [0.0, math.inf], [-1.0, 0.0], [0.5, 0.2], [[0.0, 1.0]]]
)
def test_simulate_t_eval_errors_name_t_eval(t_eval: list[float]) -> None:
    ctrl = TBGController.from_params(1.0, 0.75)
    try:
        run = simulate(ctrl, (3.0, 4.0, 2.0), t_eval=t_eval)
    except TBGInputError as exc:
        assert "t_eval" in str(exc), exc  # noqa: PT017
        assert "t_end" not in str(exc), exc  # noqa: PT017
    else:  # accepted: then exactly those rows
        np.testing.assert_array_equal(run.t, np.ravel(t_eval))


def test_beta_near_one_cli_warns() -> None:
    """beta = 0.999999: peak |v| = r0 gamma 4^-beta = 2.7e6 m/s for 5 m in 1 s; say so."""
    res = run_cli([*SIM[:3], "--beta", "0.999999", "--start", "3", "4", "2"])
    if res.rc == USAGE:
        assert_usage_error(res, "--beta")
    else:
        assert res.rc == OK
        lines = res.err_lines
        assert len(lines) == 1 and "--beta" in lines[0] and "warning" in lines[0], res.err


def test_beta_near_one_api_warns() -> None:
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        try:
            simulate(TBGController.from_params(1.0, 0.999999), (3.0, 4.0, 2.0))
        except TBGInputError as exc:
            assert "beta" in str(exc)  # noqa: PT017
            return
    assert seen, "beta = 0.999999 ran without a warning"


# -- budgets: refused before any work, one line naming the flag and the budget -------------
@pytest.mark.parametrize(
    ("argv", "flag", "budget"),
    [
        ([*SIM, "--start", "3", "4", "2", "--t-end", "1e12"], "--t-end", "--max-rows"),
        ([*SIM, "--start", "3", "4", "2", "--dt", "1e-7"], "--dt", "--max-rows"),
        ([*SIM, "--start", "3", "4", "2", "--rate", "1e9"], "--rate", "--max-rows"),
        (["animate", *SIM[1:], "--start", "3", "4", "2", "--duration", "1e9"], "--duration",
         "--max-frames"),
        # a GIF counts delays in 1/100 s (and viewers slow frames under 2/100 s): fps <= 50
        (["animate", *SIM[1:], "--start", "3", "4", "2", "--fps", "1000000"], "--fps", "50"),
        (["animate", *SIM[1:], "--start", "3", "4", "2", "--fps", "50", "--duration", "3600"],
         "--duration", "--max-frames"),
        (["atlas", "--beta", "0.75", "--res", "100000"], "--res", "--max-rows"),
    ],
)  # fmt: skip
def test_budget_refused_before_work(
    tmp_path: Path, argv: list[str], flag: str, budget: str
) -> None:
    out = tmp_path / ("x.gif" if argv[0] == "animate" else "x" if argv[0] == "atlas" else "x.csv")
    res = run_cli([*argv, "--out", out], timeout=10)
    assert_usage_error(res, flag, budget)
    assert res.seconds < 5.0
    assert not out.exists()


def test_budget_can_be_raised(tmp_path: Path) -> None:
    """1001 rows: refused under --max-rows 100, written under --max-rows 2000."""
    argv = [*SIM, "--start", "3", "4", "2", "--out", tmp_path / "r.csv"]
    assert_usage_error(run_cli([*argv, "--max-rows", "100"]), "--max-rows")
    res = run_cli([*argv, "--max-rows", "2000"])
    assert res.rc == OK, res.err
    assert len((tmp_path / "r.csv").read_text().splitlines()) == 1002


def test_budget_flag_itself_checked() -> None:
    for bad in ("0", "-5", "nan", "x"):
        assert_usage_error(run_cli([*SIM, "--start", "3", "4", "2", "--max-rows", bad]),
                           "--max-rows")  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv",
    [
        [*SIM, "--start", "3", "4", "2", "--dt", "1e-7", "--out", "x.csv"],
        [*SIM, "--start", "3", "4", "2", "--rate", "1e9", "--out", "x.csv"],
        ["animate", *SIM[1:], "--start", "3", "4", "2", "--fps", "1000000", "--out", "x.gif"],
    ],
)
def test_budget_hangs_subprocess(tmp_path: Path, argv: list[str]) -> None:
    res = run_sub(argv, timeout=20, cwd=tmp_path)
    assert_usage_error(res)
    assert list(tmp_path.iterdir()) == []


# -- progress, Ctrl-C ---------------------------------------------------------------------
def _starts_csv(path: Path, n: int) -> Path:
    rng = np.random.default_rng(7)
    rows = np.column_stack([rng.uniform(-9, 9, n), rng.uniform(-9, 9, n), rng.uniform(-3, 3, n)])
    lines = (",".join(repr(float(c)) for c in r) for r in rows)
    path.write_text("x,y,theta\n" + "\n".join(lines) + "\n")
    return path


def _run_on_pty(argv: list[str], timeout: float = 60.0) -> tuple[int, str]:
    """Run tbg with stderr on a pseudo-terminal; return (exit status, what the terminal got)."""
    master, slave = pty.openpty()
    p = subprocess.Popen(
        [sys.executable, "-m", "tbgcontrol", *argv],
        stdout=subprocess.DEVNULL,
        stderr=slave,
        stdin=subprocess.DEVNULL,
        env=sub_env(COLUMNS="100"),
        preexec_fn=limit_child,
    )
    os.close(slave)
    got = b""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            got += chunk
        elif p.poll() is not None:
            break
    else:
        p.kill()
        pytest.fail(f"tbg {argv} hung on a terminal")
    os.close(master)
    return p.wait(timeout=10), got.decode("utf-8", "replace")


@pytest.mark.slow  # (4-6 s: the default run stays under 3 minutes with a cold numba cache)
def test_progress_bar_on_a_terminal(tmp_path: Path) -> None:
    """40 frames of about 50 ms: past the bar's half-second delay."""
    rc, tty = _run_on_pty(["animate", *SIM[1:], "--start", "3", "4", "2", "--fps", "20",
                           "--duration", "2", "--out", tmp_path / "a.gif"])  # fmt: skip
    assert rc == OK, tty
    assert "40/40" in tty and "Traceback" not in tty, tty


@pytest.mark.slow
def test_progress_bar_quiet_and_not_on_a_pipe(tmp_path: Path) -> None:
    starts = _starts_csv(tmp_path / "s.csv", 3)
    argv = ["compare", "--set", starts, "--controllers", "tbg", "--horizon", "2.5",
            "--workers", "1"]  # fmt: skip
    rc, quiet = _run_on_pty([*argv, "--out", tmp_path / "b", "--quiet"])
    assert rc == OK and "3/3" not in quiet and "\r" not in quiet.rstrip("\r\n"), quiet
    res = run_sub([*argv, "--out", tmp_path / "c"], timeout=60)  # stderr a pipe: no bar
    assert res.rc == OK and res.err == "", res.err


class _FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_helper(monkeypatch: pytest.MonkeyPatch) -> None:
    """The bar: drawn on a terminal, never with --quiet, never on a pipe or file."""
    import argparse

    from tbgcontrol.cli._common import progress

    for tty, quiet, drawn in ((True, False, True), (True, True, False), (False, False, False)):
        err = _FakeTerminal() if tty else io.StringIO()
        monkeypatch.setattr(sys, "stderr", err)
        with progress(argparse.Namespace(quiet=quiet), 3, "runs") as bar:
            assert (bar is not None) == drawn
            for k in range(1, 4):
                if bar is not None:
                    time.sleep(0.25)  # past the bar's half-second delay
                    bar(k, 3)
        assert ("3/3" in err.getvalue()) == drawn, err.getvalue()


def _interrupt(argv: list[str], cwd: Path, after: float) -> tuple[int, str]:
    p = subprocess.Popen(
        [sys.executable, "-m", "tbgcontrol", *map(str, argv)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=sub_env(),
        cwd=cwd,
        start_new_session=True,  # its own process group, like a shell job
        preexec_fn=limit_child,
    )
    time.sleep(after)
    if p.poll() is not None:
        p.communicate()  # (closes the pipes)
        pytest.fail(f"finished before it could be interrupted (after {after} s)")
    os.killpg(p.pid, signal.SIGINT)  # Ctrl-C: the whole foreground group, workers too
    try:
        _, err = p.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        pytest.fail("Ctrl-C did not stop tbg within 20 s")
    return p.returncode, err


@pytest.mark.slow  # (4-6 s: the default run stays under 3 minutes with a cold numba cache)
def test_ctrl_c_compare_one_line_130_no_outputs(tmp_path: Path) -> None:
    argv = ["compare", "--set", "paper", "--horizon", "20", "--workers", "2", "--out", "cmp"]
    rc, err = _interrupt(argv, tmp_path, after=4.0)
    assert rc == INTERRUPTED, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "interrupt" in lines[0].lower() and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []  # no folder, no temp files


@pytest.mark.slow
@pytest.mark.parametrize("cmd", ["batch", "atlas", "reproduce", "animate", "simulate"])
def test_ctrl_c_every_command(tmp_path: Path, cmd: str) -> None:
    argv = {
        "batch": ["batch", "--starts", "s.csv", "--tf", "1", "--beta", "0.75", "--out", "o.csv"],
        "atlas": ["atlas", "--beta", "0.75", "--res", "1024", "--out", "o"],
        "reproduce": ["reproduce", "--out", "o"],
        "animate": ["animate", "--figure", "8", "--fps", "50", "--duration", "8", "--out", "o.gif"],
        "simulate": [*SIM, "--start", "3", "4", "2", "--rate", "2e5", "--out", "o.csv",
                     "--max-rows", "1e8"],
    }[cmd]  # fmt: skip
    if cmd == "batch":
        _starts_csv(tmp_path / "s.csv", 1_500_000)
    # mid-work: batch of 1.5e6 rows, atlas --res 1024 and reproduce take 4-5 s on a quiet
    # machine, the interpreter and the CLI start in well under a second
    after = 1.5 if cmd in ("batch", "atlas", "reproduce") else 4.0
    rc, err = _interrupt(argv, tmp_path, after=after)
    assert rc == INTERRUPTED, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == (["s.csv"] if cmd == "batch" else []), left


# -- outputs: checked before computing ---------------------------------------------------
@pytest.mark.parametrize(
    "argv",
    [
        ["reproduce", "--fast", "--figure", "fig3"],
        ["atlas", "--beta", "0.75", "--res", "16"],
        ["compare", "--set", "paper", "--controllers", "tbg", "--horizon", "3", "--workers", "1"],
    ],
)
def test_folder_output_is_an_existing_file(tmp_path: Path, argv: list[str]) -> None:
    f = tmp_path / "taken"
    f.write_text("keep me\n")
    res = run_cli([*argv, "--out", f])
    assert_usage_error(res, "--out")
    assert res.seconds < 3.0  # refused before computing
    assert f.read_text() == "keep me\n"


OUTPUT_CASES = {
    "simulate": ([*SIM, "--start", "3", "4", "2"], "x.csv"),
    "simulate-plot": ([*SIM, "--start", "3", "4", "2", "--plot"], "x.png"),
    "animate": (["animate", *SIM[1:], "--start", "3", "4", "2"], "x.gif"),
    "batch": (["batch", "--starts", "STARTS", "--tf", "1", "--beta", "0.75"], "x.csv"),
    "reproduce": (["reproduce", "--fast", "--figure", "fig3"], "r"),
    "atlas": (["atlas", "--beta", "0.75", "--res", "16"], "a"),
    "compare": (["compare", "--set", "paper", "--controllers", "tbg", "--workers", "1"], "c"),
}


@pytest.mark.parametrize("case", sorted(OUTPUT_CASES))
def test_read_only_destination(tmp_path: Path, case: str) -> None:
    argv, name = OUTPUT_CASES[case]
    argv = [str(_starts_csv(tmp_path / "s.csv", 3)) if a == "STARTS" else a for a in argv]
    with read_only_dir(tmp_path / "ro") as ro:
        flag = [] if argv[-1] == "--plot" else ["--out"]
        res = run_cli([*argv, *flag, ro / name])
        assert_usage_error(res, "--plot" if not flag else "--out")
        assert res.seconds < 3.0
        assert not (ro / name).exists()


def test_no_partial_output_when_a_later_output_is_bad(tmp_path: Path) -> None:
    with read_only_dir(tmp_path / "ro") as ro:
        res = run_cli([*SIM, "--start", "3", "4", "2", "--out", tmp_path / "ok.csv",
                       "--plot", ro / "x.png"])  # fmt: skip
        assert_usage_error(res, "--plot")
    assert not (tmp_path / "ok.csv").exists()


def test_batch_out_equal_to_starts(tmp_path: Path) -> None:
    starts = _starts_csv(tmp_path / "s.csv", 4)
    before = starts.read_bytes()
    (tmp_path / "link.csv").symlink_to(starts)
    for same in (starts, tmp_path / "." / "s.csv", tmp_path / "link.csv"):
        res = run_cli(["batch", "--starts", starts, "--tf", "1", "--beta", "0.75", "--out", same,
                       "--force"])  # fmt: skip
        assert_usage_error(res, "--out", "--starts")
        assert starts.read_bytes() == before


def test_existing_output_file_needs_force(tmp_path: Path) -> None:
    out = tmp_path / "x.csv"
    out.write_text("old\n")
    argv = [*SIM, "--start", "3", "4", "2", "--out", out]
    assert_usage_error(run_cli(argv), "--force")
    assert out.read_text() == "old\n"
    res = run_cli([*argv, "--force"])
    assert res.rc == OK, res.err
    assert out.read_text().startswith("t,x,y,theta,v,omega\n")


def test_existing_output_folder_rule(tmp_path: Path) -> None:
    """A folder output may exist: its own files are replaced, other files are left alone."""
    out = tmp_path / "c"
    out.mkdir()
    (out / "mine.txt").write_text("keep\n")
    (out / "summary.md").write_text("old\n")
    starts = tmp_path / "s.csv"
    starts.write_text("x,y,theta\n-10,0,0\n")
    for _ in range(2):
        res = run_cli(["compare", "--set", starts, "--controllers", "tbg", "--horizon", "2.5",
                       "--workers", "1", "--out", out])  # fmt: skip
        assert res.rc == OK, res.err
        assert (out / "summary.md").read_text() == res.out
    assert (out / "mine.txt").read_text() == "keep\n"
    assert no_temp_left(out) == [] and no_temp_left(tmp_path) == []


# -- rows and options --------------------------------------------------------------------
def test_dt_longer_than_the_run_keeps_t0_and_tf() -> None:
    res = run_cli([*SIM, "--start", "3", "4", "2", "--dt", "1e9"])
    assert res.rc == OK, res.err
    _, data = read_rows(res.out)
    np.testing.assert_array_equal(data[:, 0], [0.0, 1.0])
    np.testing.assert_array_equal(data[0, 1:4], [3.0, 4.0, 2.0])


def test_rate_and_dt_rows_not_duplicated() -> None:
    res = run_cli([*SIM, "--start", "3", "4", "2", "--rate", "50", "--dt", "0.1"])
    assert res.rc == OK, res.err
    t = read_rows(res.out)[1][:, 0]
    assert np.all(np.diff(t) > 1e-9), t[np.argmin(np.diff(t)) : np.argmin(np.diff(t)) + 2]
    expected = np.union1d(np.arange(51) / 50.0, np.arange(11) / 10.0)
    assert t.size == np.unique(np.round(expected, 12)).size


def test_rate_rows_match_help() -> None:
    """Without --dt a sampled run has one row per sample instant, as --help says."""
    res = run_cli([*SIM, "--start", "3", "4", "2", "--rate", "50"])
    assert res.rc == OK, res.err
    t = read_rows(res.out)[1][:, 0]
    np.testing.assert_allclose(t, np.arange(51) / 50.0, rtol=0, atol=1e-12)
    helptext = run_cli(["simulate", "--help"]).out
    dt_help = helptext.split("--dt DT")[1].split("\n  --")[0]
    assert "sample" in dt_help, dt_help


def test_compare_empty_controllers(tmp_path: Path) -> None:
    for bad in ("", ",", " , "):
        assert_usage_error(run_cli(["compare", "--controllers", bad, "--out", tmp_path / "c"]),
                           "--controllers")  # fmt: skip


@pytest.mark.parametrize("cmd", ["batch", "atlas", "compare"])
@pytest.mark.parametrize("workers", ["0", "-3"])
def test_workers_checked_alike(tmp_path: Path, cmd: str, workers: str) -> None:
    argv = {
        "batch": ["batch", "--starts", _starts_csv(tmp_path / "s.csv", 2), "--tf", "1",
                  "--beta", "0.75", "--out", tmp_path / "o.csv"],
        "atlas": ["atlas", "--beta", "0.75", "--res", "16", "--out", tmp_path / "o"],
        "compare": ["compare", "--out", tmp_path / "o"],
    }[cmd]  # fmt: skip
    assert_usage_error(run_cli([*argv, "--workers", workers]), "--workers")


def test_options_that_do_not_apply_are_refused(tmp_path: Path) -> None:
    res = run_cli(["animate", "--figure", "8", "--tf", "5", "--out", tmp_path / "x.gif"])
    assert_usage_error(res, "--tf", "--figure")
    res = run_cli(["compare", "--peak-speed", "3", "--out", tmp_path / "c"])
    assert_usage_error(res, "--peak-speed", "--fair")
    assert not (tmp_path / "c").exists()


def _batch(tmp_path: Path, starts: Path) -> tuple[object, list[list[str]]]:
    out = tmp_path / "o.csv"
    res = run_cli(["batch", "--starts", starts, "--tf", "1", "--beta", "0.75", "--out", out,
                   "--force"])  # fmt: skip
    rows = [ln.split(",") for ln in out.read_text().splitlines()] if res.rc == OK else []
    return res, rows


def test_batch_csv_with_bom(tmp_path: Path) -> None:
    f = tmp_path / "bom.csv"
    f.write_bytes(b"\xef\xbb\xbfx,y,theta\r\n1,2,0\r\n")
    res, rows = _batch(tmp_path, f)
    assert res.rc == OK, res.err  # type: ignore[attr-defined]
    assert rows[1][-1] == "ok"
    assert_at_goal((1.0, 2.0, 0.0), [float(c) for c in rows[1][3:6]])


def test_batch_csv_gzip(tmp_path: Path) -> None:
    f = tmp_path / "s.csv.gz"
    f.write_bytes(gzip.compress(b"x,y,theta\n1,2,0\n3,4,1\n"))
    g = tmp_path / "renamed.csv"  # gzip bytes under a .csv name: found by its magic bytes
    g.write_bytes(f.read_bytes())
    for src in (f, g):
        res, rows = _batch(tmp_path, src)
        assert res.rc == OK, res.err  # type: ignore[attr-defined]
        assert [r[-1] for r in rows[1:]] == ["ok", "ok"]
        assert_at_goal((3.0, 4.0, 1.0), [float(c) for c in rows[2][3:6]])


def test_batch_csv_blank_lines_are_not_rows(tmp_path: Path) -> None:
    f = tmp_path / "blank.csv"
    f.write_text("x,y,theta\n1,2,0\n\n   \n3,4,1\n\n")
    res, rows = _batch(tmp_path, f)
    assert res.rc == OK, res.err  # type: ignore[attr-defined]
    assert [r[-1] for r in rows[1:]] == ["ok", "ok"]


def test_batch_starts_is_a_folder(tmp_path: Path) -> None:
    res = run_cli(["batch", "--starts", tmp_path, "--tf", "1", "--beta", "0.75",
                   "--out", tmp_path / "o.csv"])  # fmt: skip
    said = assert_usage_error(res, "--starts").split(str(tmp_path))[-1]
    assert "folder" in said or "directory" in said, said


def test_batch_start_at_goal_has_no_nan(tmp_path: Path) -> None:
    """r0 = 0: b1 is undefined; not reported as NaN in an 'ok' row."""
    f = tmp_path / "g.csv"
    f.write_text("x,y,theta\n0,0,0\n0,0,1\n")
    res, rows = _batch(tmp_path, f)
    assert res.rc == OK, res.err  # type: ignore[attr-defined]
    for r in rows[1:]:
        assert not (r[-1] == "ok" and "nan" in [c.lower() for c in r]), r
        assert_at_goal((0.0, 0.0, float(r[2])), [float(c) for c in r[3:6]])


def _summary(out: Path) -> dict[str, float]:
    head, *rows = (ln.split(",") for ln in (out / "summary.csv").read_text().splitlines())
    tbg = next(r for r in rows if r[0] == "tbg")
    return {k: float(v) for k, v in zip(head, tbg, strict=True) if k != "controller"}


def test_compare_peaks_from_the_law_not_the_grid(tmp_path: Path) -> None:
    """Straight start (-10, 0, 0): v = r0 xi', peak r0 gamma 4^-beta; dv/dt = r0 xi'',
    peak r0 gamma^2 beta max |(x(1-x))^(2beta-1) (1-2x)|; neither moves with --horizon."""
    starts = tmp_path / "s.csv"
    starts.write_text("x,y,theta\n-10,0,0\n")
    sums = []
    for h in ("3", "20"):
        res = run_cli(["compare", "--set", starts, "--controllers", "tbg", "--horizon", h,
                       "--workers", "1", "--out", tmp_path / h, "--quiet"])  # fmt: skip
        assert res.rc == OK, res.err
        sums.append(_summary(tmp_path / h))
    tf, beta = 2.0, 0.75
    g = gamma_tbg(tf, beta)
    x = np.linspace(0.0, 0.5, 2_000_001)[1:]
    accel = 10.0 * g**2 * beta * float(np.max((x * (1 - x)) ** (2 * beta - 1) * (1 - 2 * x)))
    for s in sums:
        assert s["peak_v_worst"] == pytest.approx(10.0 * g * 4**-beta, rel=1e-6)
        assert s["peak_accel_worst"] == pytest.approx(accel, rel=1e-6)


ERROR_CASES = [
    (["plan", "--start", "1", "2", "0", "--beta", "0.75", "--v-max", "-1"], "--v-max", "v_max"),
    (["plan", "--start", "1", "2", "0", "--beta", "0.75", "--w-max", "0"], "--w-max", "omega_max"),
    (["plan", "--start", "1", "2", "0", "--beta", "0.75", "--wheel-max", "3"], "--wheel-radius",
     "wheel_speed_max"),
    (["plan", "--start", "1", "2", "0", "--beta", "0.3", "--a-max", "1"], "--a-max", "a_max"),
    (["plan", "--start", "1", "2", "0", "--beta", "1.5", "--v-max", "1"], "--beta", "beta"),
    (["plan", "--start", "1", "2", "0", "--beta", "0.75"], "--v-max", "v_max"),
    ([*SIM[:1], "--start", "1", "2", "0", "--tf", "-1", "--beta", "0.5"], "--tf", "tf"),
    ([*SIM[:3], "--beta", "1.5", "--start", "1", "2", "0"], "--beta", "beta"),
    ([*SIM, "--start", "1", "2", "0", "--t-end", "-1"], "--t-end", "t_end"),
    ([*SIM, "--start", "1", "2", "0", "--dt", "0"], "--dt", "dt"),
    ([*SIM, "--start", "1", "2", "0", "--rate", "-5"], "--rate", "rate"),
    ([*SIM, "--start", "1", "2", "0", "--seed", "3"], "--noise", "noise"),
    ([*SIM, "--start", "1", "2", "0", "--rate", "50", "--noise", "-1", "0"], "--noise", "sigma_xy"),
    ([*SIM, "--start", "1", "2", "0", "--rate", "50", "--noise", "0.01", "0.01", "--seed", "-1"],
     "--seed", "expected non-negative"),
    (["simulate", "--start", "1", "2", "0", "--controller", "canudas"], "--t-end", "t_end"),
    (["compare", "--tf", "-1", "--out", "X"], "--tf", "tf"),
    (["compare", "--horizon", "-1", "--out", "X"], "--horizon", "horizon"),
    (["compare", "--beta", "2", "--out", "X"], "--beta", "beta"),
    (["compare", "--fair", "peak-speed", "--peak-speed", "0", "--out", "X"], "--peak-speed",
     "peak_speed"),
    (["atlas", "--beta", "2", "--out", "X"], "--beta", "beta"),
    (["atlas", "--beta", "0.5", "--res", "0", "--out", "X"], "--res", "res"),
    (["batch", "--starts", "S", "--tf", "-1", "--beta", "0.5", "--out", "X.csv"], "--tf", "tf"),
    (["animate", *SIM[1:], "--start", "1", "2", "0", "--fps", "0", "--out", "X.gif"], "--fps",
     "fps"),
    (["animate", *SIM[1:], "--start", "1", "2", "0", "--duration", "-1", "--out", "X.gif"],
     "--duration", "duration"),
    (["reproduce", "--figure", "fig99", "--out", "X"], "--figure", "figures"),
]  # fmt: skip


@pytest.mark.parametrize(("argv", "flag", "pyname"), ERROR_CASES, ids=lambda a: str(a)[:40])
def test_errors_name_the_flag_typed(
    tmp_path: Path, argv: list[str], flag: str, pyname: str
) -> None:
    s = _starts_csv(tmp_path / "s.csv", 2)
    argv = [str(s) if a == "S" else str(tmp_path / a) if a.startswith("X") else a for a in argv]
    assert_usage_error(run_cli(argv), flag, forbid=[pyname])
    assert [p.name for p in tmp_path.iterdir()] == ["s.csv"]


def test_internal_error_one_line_and_debug(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(self: TimeBaseGenerator) -> None:
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(TimeBaseGenerator, "__post_init__", boom)
    res = run_cli([*SIM, "--start", "1", "2", "0"])
    assert res.rc == 1 and "Traceback" not in res.err, res.err
    assert len(res.err_lines) == 1 and "--debug" in res.err, res.err
    res = run_cli([*SIM, "--start", "1", "2", "0", "--debug"])
    assert res.rc == 1 and "Traceback" in res.err and "boom" in res.err, res.err


@pytest.mark.slow
def test_reproduce_stdout_is_a_summary(tmp_path: Path) -> None:
    res = run_cli(["reproduce", "--fast", "--figure", "fig3", "--out", tmp_path / "r"])
    assert res.rc == OK, res.err
    assert len(res.out.splitlines()) <= 3, res.out
    assert "checks.md" in res.out
    table = (tmp_path / "r" / "checks.md").read_text()
    n_pass = table.count("| pass |")
    assert f"{n_pass} of {n_pass}" in res.out


def test_simulate_api_takes_what_readme_says() -> None:
    """README: what simulate takes. A plain callable and an (N, 3) array of starts either
    work or are refused with TBGInputError naming the argument, never a raw error."""
    ctrl = TBGController.from_params(1.0, 0.75)
    for start in (np.array([[3.0, 4.0, 2.0], [1.0, 0.0, 0.0]]),):
        try:
            runs = simulate(ctrl, start)
        except TBGInputError as exc:
            assert "start" in str(exc)  # noqa: PT017
        else:
            for s, run in zip(start, runs if isinstance(runs, list) else [runs], strict=False):
                assert_at_goal(s, run.pose[-1])
    try:
        run = simulate(lambda t, pose: (0.0, 0.0), (3.0, 4.0, 2.0), t_end=1.0)  # type: ignore[arg-type]
    except TBGInputError as exc:
        assert "controller" in str(exc)  # noqa: PT017
    else:
        np.testing.assert_array_equal(run.pose[-1], [3.0, 4.0, 2.0])  # (0, 0): it stays put


# -- the CSV reader every command uses (tbgcontrol.io.read_csv) ----------------------------
def _read(path: Path) -> list[tuple[int, list[str]]]:
    from tbgcontrol.io import read_csv

    with read_csv(path, ("x", "y", "theta"), "--starts") as rows:
        return list(rows)


def test_read_csv_bom_gzip_crlf_blank_lines(tmp_path: Path) -> None:
    body = "id, theta ,x,y\r\n\r\n7,0.5,1,2\r\n   \r\n8,1.5,3,4\r\n\r\n"
    expected = [(3, ["1", "2", "0.5"]), (5, ["3", "4", "1.5"])]
    for name, data in (
        ("plain.csv", body.encode()),
        ("bom.csv", b"\xef\xbb\xbf" + body.encode()),
        ("g.csv.gz", gzip.compress(b"\xef\xbb\xbf" + body.encode())),
        ("gz-named.csv", gzip.compress(body.encode())),
    ):
        (tmp_path / name).write_bytes(data)
        assert _read(tmp_path / name) == expected, name


@pytest.mark.parametrize(
    ("what", "said"),
    [
        ("folder", "is a folder"),
        ("missing", "no such file"),
        ("binary", "not UTF-8"),
        ("no-header", "needs a header with x,y,theta"),
        ("empty", "needs a header"),
        ("bad-gzip", "--starts"),
    ],
)
def test_read_csv_refuses_in_one_line(tmp_path: Path, what: str, said: str) -> None:
    path = tmp_path / "f.csv"
    if what == "folder":
        path.mkdir()
    elif what == "binary":
        path.write_bytes(b"x,y,theta\n" + bytes(range(128, 256)) * 8)
    elif what == "no-header":
        path.write_text("a,b,c\n1,2,3\n")
    elif what == "empty":
        path.write_text("\n\n")
    elif what == "bad-gzip":
        path.write_bytes(gzip.compress(b"x,y,theta\n1,2,3\n" * 100)[:40])
    with pytest.raises(TBGInputError, match=said) as info:
        _read(path)
    assert "--starts" in str(info.value) and "\n" not in str(info.value)
