"""``tbg``'s outputs are checked before any work, and a refusal is one line naming the flag.

Each test is a case users reproduced: an input overwritten (``schedule --out`` the
``--waypoints`` file; ``fleet --robots`` a file of ``--out``), an existing file replaced
without ``--force``, a crash after the work (``--out /proc/fx``), messages that named no flag
or the wrong cause, a skid-steer law accepted on a two-wheel robot, third-party deprecation
warnings printed at every start. Every refusal: exit 2, one line on stderr naming the flag,
the inputs unchanged byte for byte, nothing written.
"""

from __future__ import annotations

import shutil
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from ._clirun import OK, assert_usage_error, run_cli

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FLEET = ["--beta", "0.75", "--radius", "0.3", "--v-max", "1", "--w-max", "1.5"]
SIM = ["simulate", "--start", "1", "1", "0", "--tf", "2", "--beta", "0.75"]
has_proc = pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")


def _tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (hidden temporary files too) and its bytes."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _no_work(monkeypatch: pytest.MonkeyPatch, module: str, name: str) -> None:
    """Make ``module.name`` (the command's work) fail loudly if it is ever called."""
    import importlib

    def called(*_: object, **__: object) -> None:
        raise AssertionError(f"{module}.{name} ran: the output was not checked first")

    monkeypatch.setattr(importlib.import_module(module), name, called)


def _waypoints(path: Path) -> Path:
    path.write_bytes(b"t,x,y,theta\n2,1,1,0\n")
    return path


# -- 1. schedule: never its input, an existing file only with --force --------------------------
@pytest.mark.parametrize("force", [False, True])
@pytest.mark.parametrize("spelling", ["same", "dot", "link"])
def test_schedule_out_is_the_waypoints_file(tmp_path: Path, force: bool, spelling: str) -> None:
    wp = _waypoints(tmp_path / "wp2.csv")
    out = {"same": wp, "dot": tmp_path / "." / "wp2.csv", "link": tmp_path / "l.csv"}[spelling]
    if spelling == "link":
        out.symlink_to(wp)
    before = _tree(tmp_path)
    argv = ["schedule", "--start", "0", "0", "0", "--waypoints", wp, "--beta", "0.75"]
    res = run_cli([*argv, "--out", out, *(["--force"] if force else [])])
    assert_usage_error(res, "--out")
    assert _tree(tmp_path) == before  # the input byte for byte, and nothing else written


def test_schedule_existing_out_needs_force(tmp_path: Path) -> None:
    wp = _waypoints(tmp_path / "wp3.csv")
    existing = tmp_path / "existing.csv"
    existing.write_bytes(b"keep\n")
    before = _tree(tmp_path)
    argv = ["schedule", "--start", "0", "0", "0", "--waypoints", wp, "--beta", "0.75"]
    res = run_cli([*argv, "--out", existing])
    assert_usage_error(res, "--out", "--force")
    assert _tree(tmp_path) == before
    res = run_cli([*argv, "--out", existing, "--force"])  # asked: replaced
    assert res.rc == OK, res.err
    assert existing.read_text().startswith("t,x,y,theta,v,omega\n")
    assert wp.read_bytes() == before["wp3.csv"]


# -- 2. fleet: its input in --out under the name of one of its outputs ------------------------
def test_fleet_robots_file_inside_out_is_never_overwritten(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_work(monkeypatch, "tbgcontrol.analysis.fleet", "plan_fleet")
    fdir = tmp_path / "fdir"
    fdir.mkdir()
    shutil.copy(EXAMPLES / "fleet_intersection.csv", fdir / "schedule.csv")
    before = _tree(tmp_path)
    for out in (fdir, tmp_path / "." / "fdir"):
        res = run_cli(["fleet", "--robots", fdir / "schedule.csv", *FLEET, "--out", out, "--force"])
        line = assert_usage_error(res, "--out")
        assert "input" in line, line
        assert _tree(tmp_path) == before


def test_output_folder_must_name_its_files() -> None:
    """The shared check: a command cannot leave out the files it writes (then no input
    check would be made), so every folder command declares them."""
    import inspect

    from tbgcontrol.cli import _common

    names = inspect.signature(_common.output_folder).parameters["names"]
    assert names.default is inspect.Parameter.empty
    assert names.kind is inspect.Parameter.KEYWORD_ONLY


# -- 3. fleet: --out checked before the work ---------------------------------------------------
@has_proc
def test_fleet_out_in_proc_refused_before_computing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_work(monkeypatch, "tbgcontrol.analysis.fleet", "plan_fleet")
    robots = tmp_path / "r.csv"
    shutil.copy(EXAMPLES / "fleet_intersection.csv", robots)
    before = _tree(tmp_path)
    res = run_cli(["fleet", "--robots", robots, *FLEET, "--out", "/proc/fx"])
    line = assert_usage_error(res, "--out", "cannot create")
    assert "internal error" not in line and "No such file" not in line, line
    assert _tree(tmp_path) == before and not Path("/proc/fx").exists()


@pytest.mark.parametrize("cmd", ["fleet", "simulate", "atlas"])
def test_out_under_a_file_says_it_is_a_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, cmd: str
) -> None:
    _no_work(monkeypatch, "tbgcontrol.analysis.fleet", "plan_fleet")
    robots = tmp_path / "r.csv"
    shutil.copy(EXAMPLES / "fleet_intersection.csv", robots)
    existing = tmp_path / "existing.csv"
    existing.write_bytes(b"keep\n")
    before = _tree(tmp_path)
    argv, sub = {
        "fleet": (["fleet", "--robots", robots, *FLEET], "sub"),
        "simulate": (SIM, "x.csv"),
        "atlas": (["atlas", "--beta", "0.75", "--res", "16"], "sub"),
    }[cmd]
    res = run_cli([*argv, "--out", existing / sub])
    line = assert_usage_error(res, "--out", "is a file")
    assert "does not exist" not in line, line
    assert _tree(tmp_path) == before


# -- 4. physics: a skid-steer law only on a skid-steer robot -----------------------------------
@pytest.mark.parametrize("controller", ["tbg-skid", "tbg-skid-learn"])
def test_physics_skid_controller_on_the_two_wheel_robot(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, controller: str
) -> None:
    try:  # with PyBullet: no bench may be built (no calibration, no run)
        import tbgcontrol.physics.bench as bench
    except ImportError:
        pass
    else:
        _no_work(monkeypatch, bench.__name__, "Bench")
    argv = ["physics", "--robot", "diffbot", "--controller", controller, "--start", "1", "1"]
    argv += ["0", "--tf", "5", "--beta", "0.75", "--rate", "100", "--out", tmp_path / "px"]
    res = run_cli(argv, timeout=10.0)
    assert_usage_error(res, "--controller", "diffbot")
    assert res.seconds < 5.0
    assert list(tmp_path.iterdir()) == []


# -- 5. a folder that takes no new files is said to be one ------------------------------------
@has_proc
@pytest.mark.parametrize("cmd", ["simulate", "batch", "atlas", "physics"])
def test_out_in_proc_says_it_cannot_create_a_file(tmp_path: Path, cmd: str) -> None:
    starts = tmp_path / "s.csv"
    starts.write_bytes(b"x,y,theta\n1,1,0\n")
    argv = {
        "simulate": SIM,
        "batch": ["batch", "--starts", starts, "--tf", "2", "--beta", "0.75"],
        "atlas": ["atlas", "--beta", "0.75", "--res", "16"],
        "physics": ["physics", "--robot", "diffbot", "--start", "1", "1", "0", "--tf", "5",
                    "--beta", "0.75", "--rate", "100"],
    }[cmd]  # fmt: skip
    before = _tree(tmp_path)
    res = run_cli([*argv, "--out", "/proc/x.csv" if cmd in ("simulate", "batch") else "/proc/x"])
    line = assert_usage_error(res, "--out", "cannot create a", "'/proc'")
    assert "No such file or directory" not in line, line
    assert _tree(tmp_path) == before


# -- 6. plan --atlas: a file that is not an atlas ------------------------------------------------
def _npz_missing_fields(path: Path) -> None:
    np.savez(path, beta=np.array(0.75))


def _npz_of_objects(path: Path) -> None:
    np.savez(path, beta=np.array([{"a": 1}], dtype=object))


@pytest.mark.parametrize("kind", ["csv", "missing-fields", "objects"])
def test_plan_atlas_that_is_not_an_atlas(tmp_path: Path, kind: str) -> None:
    if kind == "csv":
        path = tmp_path / "fleet.csv"
        shutil.copy(EXAMPLES / "fleet_intersection.csv", path)
    else:
        path = tmp_path / "a.npz"
        (_npz_missing_fields if kind == "missing-fields" else _npz_of_objects)(path)
    before = _tree(tmp_path)
    res = run_cli(["plan", "--start", "1", "1", "0", "--beta", "0.75", "--v-max", "1",
                   "--atlas", path])  # fmt: skip
    line = assert_usage_error(res, "--atlas", "not an atlas file")
    assert "pickle" not in line.lower() and "unsafe" not in line.lower(), line
    assert _tree(tmp_path) == before


# -- 7. warnings: the project's shown, third parties' deprecations not --------------------------
def _warn_from(module: str, category: type[Warning], text: str) -> None:
    """``warnings.warn`` as a line of ``module`` would raise it (stacklevel 1)."""
    code = compile(f"warnings.warn({text!r}, category, stacklevel=1)", f"<{module}>", "exec")
    exec(code, {"__name__": module, "warnings": warnings, "category": category})


def test_third_party_deprecation_warnings_are_not_shown(capsys: pytest.CaptureFixture[str]) -> None:
    from tbgcontrol.cli import _one_line_warnings
    from tbgcontrol.errors import SteepTimeBaseWarning

    with _one_line_warnings():
        _warn_from("lark.utils", DeprecationWarning, "module 'sre_parse' is deprecated")
        _warn_from("lark.utils", PendingDeprecationWarning, "pending in lark")
        _warn_from("tbgcontrol.law", DeprecationWarning, "an old tbgcontrol call")
        _warn_from("tbgcontrol.timebase", SteepTimeBaseWarning, "a steep time base")
        _warn_from("numpy.core", RuntimeWarning, "overflow encountered in exp")
        _warn_from("somepkg", UserWarning, "a third party's user warning")
    err = capsys.readouterr().err.splitlines()
    assert err == [
        "tbg: warning: an old tbgcontrol call",
        "tbg: warning: a steep time base",
        "tbg: warning: overflow encountered in exp",
        "tbg: warning: a third party's user warning",
    ], err


def test_importing_lark_under_tbg_is_quiet() -> None:
    """What ``tbg ros`` did at every start: lark (a ROS dependency) imports the deprecated
    sre_parse; imported in a fresh interpreter under the CLI's warning filters."""
    pytest.importorskip("lark")
    import subprocess

    code = (
        "import warnings\n"
        "from tbgcontrol.cli import _one_line_warnings\n"
        "with _one_line_warnings():\n"
        "    import lark\n"
        "    warnings.warn('still shown', UserWarning)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert "deprecated" not in res.stderr
    assert "tbg: warning: still shown" in res.stderr  # the filters are the CLI's


# -- without the physics extra: one line, exit 2, for every robot ------------------------------
_NO_PYBULLET = """
import importlib.abc, importlib.util, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in ("pybullet", "pybullet_data"):
            raise ModuleNotFoundError(name)
sys.meta_path.insert(0, Block())
find = importlib.util.find_spec
importlib.util.find_spec = lambda n, *a: None if n.split(".")[0] in ("pybullet",) else find(n, *a)
from tbgcontrol.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("robot", ["diffbot", "husky", "husky-servo"])
def test_physics_without_pybullet_is_one_line_for_every_robot(tmp_path: Path, robot: str) -> None:
    import subprocess

    argv = ["physics", "--robot", robot, "--start", "1", "1", "0", "--tf", "5", "--beta"]
    argv += ["0.75", "--rate", "100", "--out", str(tmp_path / "px")]
    res = subprocess.run(
        [sys.executable, "-c", _NO_PYBULLET, *argv], capture_output=True, text=True, timeout=60
    )
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'tbgcontrol[physics]'" in lines[0], lines
    assert list(tmp_path.iterdir()) == []
