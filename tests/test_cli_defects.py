"""Defects a new user found in ``tbg``, each with the case that showed it.

1. ``physics --controller dock`` was refused ("DockingController needs tf or limits") though
   ``--tf`` was given; ``--controller samson`` was refused without naming the flag or saying
   what to do.
2. ``physics --goal 1e300 0 0`` named ``wheel_speed_max`` (no flag of ``tbg physics``).
3. ``physics --latency 1000`` ran, and the robot never moved.
4. ``--out ""`` wrote into the current folder.
5. Output folders were made with mode 0700 (``tempfile.mkdtemp``), whatever the umask.
6. ``physics``' summary.json key ``arrival`` (relative to tf) read like stdout's "arrival"
   (tf itself); every JSON file the CLI writes ends in a newline.
7. The README's ``--robot`` line listed fewer robots than ``tbg physics --help``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from ._clirun import OK, assert_usage_error, run_cli

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
#: a short bench run: on time (no stretching), 3 s of physics
PHYSICS = ["physics", "--robot", "diffbot", "--start", "-0.5", "0.3", "0", "--tf", "2"]
PHYSICS += ["--beta", "0.75", "--rate", "20"]
#: the new user's start (its tf 2 s is stretched to about 4.5 s by the robot's limits)
FAR = ["physics", "--robot", "diffbot", "--start", "-2", "1", "0", "--tf", "2"]
FAR += ["--beta", "0.75", "--rate", "20"]
FLEET = ["--beta", "0.75", "--radius", "0.3", "--v-max", "1", "--w-max", "1.5"]
SIM = ["simulate", "--start", "1", "1", "0", "--tf", "2", "--beta", "0.75"]


def _no_bench(monkeypatch: pytest.MonkeyPatch) -> None:
    """With PyBullet: no bench may be built (the refusal comes before any run)."""
    try:
        import tbgcontrol.physics.bench as bench
    except ImportError:
        return

    def built(*_: object, **__: object) -> None:
        raise AssertionError("a bench was built: the input was not checked first")

    monkeypatch.setattr(bench, "Bench", built)


# -- 1. physics --controller dock / samson ------------------------------------------------------
@pytest.fixture(scope="module")
def dock_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    """One short ``--controller dock`` bench run under umask 022, into a new folder (shared
    by the tests that read it)."""
    pytest.importorskip("pybullet")
    out = tmp_path_factory.mktemp("dock") / "newdir"
    old = os.umask(0o022)
    try:
        res = run_cli([*PHYSICS, "--controller", "dock", "--out", out], timeout=60.0)
    finally:
        os.umask(old)
    return res, out


def test_physics_dock_runs_on_the_bench(dock_run: tuple[Any, Path]) -> None:
    res, out = dock_run
    assert res.rc == OK, res.err
    assert "Traceback" not in res.err and "needs tf or limits" not in res.err, res.err
    assert res.out.startswith("diffbot dock: arrival 2.00 s"), res.out
    info = json.loads((out / "summary.json").read_text())
    assert info["controller"] == "dock"
    assert info["pos_end"] <= 5.0 and info["head_end"] <= 1.0, info  # mm, deg


def test_physics_dock_is_told_the_limits_and_stretches_tf() -> None:
    """From the user's start the robot's limits need more than ``--tf 2``: the dock, given
    them, stretches tf as the TBG loop does (the run itself is stopped before the bench)."""
    pytest.importorskip("pybullet")
    from tbgcontrol.cli import physics
    from tbgcontrol.physics.laws import time_budget
    from tbgcontrol.physics.robots import robot_spec
    from tbgcontrol.robot.docking import DockingController

    spec = robot_spec("diffbot")
    args = argparse.Namespace(controller="dock", latency=0)
    ctl = physics._controller(args, spec, (-2.0, 1.0, 0.0), (0.0, 0.0, 0.0), 2.0, 0.75, 20.0, None)
    assert isinstance(ctl, DockingController) and ctl.limits is not None
    with pytest.warns(Warning, match="stretched"):
        ctl.start(0.0, (-2.0, 1.0, 0.0))
    budget = time_budget(spec, (-2.0, 1.0, 0.0), (0.0, 0.0, 0.0), 2.0, 0.75)
    assert ctl.tf == pytest.approx(budget, rel=1e-6)


def test_physics_baseline_without_a_budget_names_the_controller(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A baseline that does not settle within 1% of r0 (samson from (-2, 1, 0); here made
    so at once): one line naming --controller and what to do; no bench built."""
    import tbgcontrol.physics.laws as laws

    pytest.importorskip("pybullet")
    _no_bench(monkeypatch)
    monkeypatch.setattr(laws, "time_to_fraction", lambda *_a, **_k: math.inf)
    res = run_cli([*FAR, "--controller", "samson", "--out", tmp_path / "s"])
    line = assert_usage_error(res, "--controller samson", "another --controller", "--start")
    assert "r0" not in line, line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_physics_samson_from_the_users_start(tmp_path: Path) -> None:
    pytest.importorskip("pybullet")
    res = run_cli([*FAR, "--tf", "4", "--controller", "samson", "--out", tmp_path / "s"])
    assert_usage_error(res, "--controller samson", "another --controller")
    assert list(tmp_path.iterdir()) == []


# -- 2. physics: a goal too far for the robot ------------------------------------------------------
@pytest.mark.parametrize("flag", ["--goal", "--start"])
def test_physics_goal_too_far_names_the_pose_flags(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, flag: str
) -> None:
    pytest.importorskip("pybullet")
    _no_bench(monkeypatch)
    argv = [*FAR, flag, "1e300", "0", "0", "--out", tmp_path / "g"]
    line = assert_usage_error(
        run_cli(argv), "--goal", "--start", "too far", forbid=["wheel_speed_max"]
    )
    assert "wheel_speed_max" not in line and "raise" not in line, line
    assert list(tmp_path.iterdir()) == []


# -- 3. physics: a latency of at least the run's tf ------------------------------------------------
def test_physics_latency_beyond_tf_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("pybullet")
    _no_bench(monkeypatch)
    res = run_cli([*PHYSICS, "--latency", "1000", "--out", tmp_path / "l"])
    line = assert_usage_error(res, "--latency 1000", "--rate", "at most 39 ticks")
    assert list(tmp_path.iterdir()) == [], line


def test_physics_latency_bound_is_the_runs_tf() -> None:
    """The bound: latency / rate < the run's tf (the stretched one when the limits stretch
    --tf); the largest accepted latency is the one the message states."""
    from tbgcontrol.cli.physics import _check_latency
    from tbgcontrol.errors import TBGInputError

    ok = argparse.Namespace(latency=39)
    _check_latency(ok, 20.0, 2.0, 2.0)  # 1.95 s < 2 s
    with pytest.raises(TBGInputError, match=r"^--latency 40 .*--tf\).* at most 39 ticks"):
        _check_latency(argparse.Namespace(latency=40), 20.0, 2.0, 2.0)
    _check_latency(argparse.Namespace(latency=90), 20.0, 2.0, 4.537)  # stretched: 4.5 s
    with pytest.raises(TBGInputError, match=r"--tf 2 stretched .* at most 90 ticks"):
        _check_latency(argparse.Namespace(latency=91), 20.0, 2.0, 4.537)


# -- 4. --out "" -------------------------------------------------------------------------------
def _argv(cmd: str, tmp_path: Path) -> list[Any]:
    starts = tmp_path / "in" / "s.csv"
    starts.parent.mkdir(exist_ok=True)
    starts.write_bytes(b"x,y,theta\n1,1,0\n")
    robots = tmp_path / "in" / "r.csv"
    shutil.copy(EXAMPLES / "fleet_intersection.csv", robots)
    wp = tmp_path / "in" / "wp.csv"
    wp.write_bytes(b"t,x,y,theta\n2,1,1,0\n")
    return {
        "simulate": SIM,
        "animate": ["animate", *SIM[1:]],
        "batch": ["batch", "--starts", starts, "--tf", "2", "--beta", "0.75"],
        "schedule": ["schedule", "--start", "0", "0", "0", "--waypoints", wp, "--beta", "0.75"],
        "atlas": ["atlas", "--beta", "0.75", "--res", "16"],
        "compare": ["compare", "--set", "paper", "--controllers", "tbg", "--workers", "1"],
        "fleet": ["fleet", "--robots", robots, *FLEET],
        "reproduce": ["reproduce", "--fast", "--figure", "fig3"],
        "physics": PHYSICS,
    }[cmd]


@pytest.mark.parametrize(
    "cmd",
    ["simulate", "animate", "batch", "schedule", "atlas", "compare", "fleet", "reproduce",
     "physics"],
)  # fmt: skip
def test_empty_out_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, cmd: str) -> None:
    argv = _argv(cmd, tmp_path)
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    _no_bench(monkeypatch)
    res = run_cli([*argv, "--out", ""])
    assert_usage_error(res, "--out", "empty")
    assert list(work.iterdir()) == []


def test_empty_plot_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert_usage_error(run_cli([*SIM, "--out", "x.csv", "--plot", ""]), "--plot", "empty")
    assert list(tmp_path.iterdir()) == []


# -- 5. output folders get the mode of a plain mkdir -----------------------------------------------
@pytest.fixture
def umask022() -> Iterator[None]:
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_staged_folder_gets_the_umask_mode(tmp_path: Path) -> None:
    from tbgcontrol.io import Outputs

    old = os.umask(0o022)
    try:
        with Outputs() as staged:
            (staged.folder(tmp_path / "a") / "f.txt").write_text("x\n")
        os.umask(0o027)
        with Outputs() as staged:
            (staged.folder(tmp_path / "b") / "f.txt").write_text("x\n")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "a") == 0o755
    assert _mode(tmp_path / "b") == 0o750
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.usefixtures("umask022")
@pytest.mark.parametrize("cmd", ["atlas", "reproduce"])
def test_cli_output_folder_mode_0755(tmp_path: Path, cmd: str) -> None:
    out = tmp_path / "newdir"
    res = run_cli([*_argv(cmd, tmp_path), "--out", out, "--quiet"], timeout=60.0)
    assert res.rc in (OK, 1), res.err  # reproduce: 1 is a failed check, still written
    assert _mode(out) == 0o755, oct(_mode(out))


def test_physics_output_folder_mode_0755(dock_run: tuple[Any, Path]) -> None:
    res, out = dock_run  # made by `tbg physics --out newdir` under umask 022
    assert res.rc == OK, res.err
    assert _mode(out) == 0o755, oct(_mode(out))


# -- 6. JSON files: a trailing newline; summary.json's settling key --------------------------------
def test_physics_summary_json_ends_in_a_newline_and_names_its_key(
    dock_run: tuple[Any, Path],
) -> None:
    res, out = dock_run
    assert res.rc == OK, res.err
    text = (out / "summary.json").read_text()
    assert text.endswith("}\n") and not text.endswith("\n\n")
    info = json.loads(text)
    assert "arrival" not in info, sorted(info)
    settled = info["within_1cm_1deg_from_tf_s"]
    assert settled is not None and -info["tf"] <= settled <= 1.0
    assert any("within_1cm_1deg_from_tf_s" in k for k in info["units"]), info["units"]
    # stdout keeps "arrival" for tf and says "from tf" for the settling time
    m = re.search(r"arrival (\S+) s;.*within 1 cm/1 deg from tf([-+]\S+) s", res.out)
    assert m is not None, res.out
    assert float(m[1]) == pytest.approx(info["tf"], abs=0.006)
    assert float(m[2]) == pytest.approx(settled, abs=0.006)


def test_simulate_json_ends_in_a_newline(tmp_path: Path) -> None:
    out = tmp_path / "run.json"
    assert run_cli([*SIM, "--dt", "0.1", "--out", out]).rc == OK
    text = out.read_text()
    assert text.endswith("\n") and not text.endswith("\n\n")
    json.loads(text)


def test_reproduce_checks_json_ends_in_a_newline(tmp_path: Path) -> None:
    out = tmp_path / "r"
    res = run_cli(["reproduce", "--fast", "--figure", "fig3", "--out", out, "--quiet"], 60.0)
    assert res.rc in (OK, 1), res.err
    text = (out / "checks.json").read_text()
    assert text.endswith("\n") and not text.endswith("\n\n")
    json.loads(text)


# -- 7. README: the robots of tbg physics ----------------------------------------------------------
def test_readme_lists_every_physics_robot() -> None:
    from tbgcontrol.cli import build_parser
    from tbgcontrol.physics.robots import ROBOTS

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    robot = next(a for a in sub.choices["physics"]._actions if "--robot" in a.option_strings)
    assert robot.help is not None
    assert all(name in robot.help for name in ROBOTS), robot.help
    readme = (ROOT / "README.md").read_text()
    assert f"tbg physics --robot {'|'.join(ROBOTS)} " in readme
