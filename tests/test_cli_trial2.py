"""Defects a new user's second trial of ``tbg`` found (budgets, output folders, starts at the
goal, messages naming the flag typed), each checked against what must hold.

Every refusal is one line on stderr naming the flag, exit 2, before any work (checked by the
run's wall time and by what it left on disk).
"""

from __future__ import annotations

import importlib.util
import itertools
import warnings
from pathlib import Path

import numpy as np
import pytest

from tbgcontrol import TBGInputError, simulate
from tbgcontrol.controllers import make_controller

from ._clirun import assert_clean, assert_usage_error, read_rows, run_cli

ROOT = Path(__file__).resolve().parents[1]
FLEET = ROOT / "examples" / "fleet_intersection.csv"
needs_pybullet = pytest.mark.skipif(
    importlib.util.find_spec("pybullet") is None, reason="needs the physics extra (pybullet)"
)
#: A refusal before any work takes well under this (s), in this process.
QUICK = 2.0


def fleet_args(tmp_path: Path, *extra: str) -> list[str]:
    return [
        "fleet", "--robots", FLEET, "--beta", "0.75", "--radius", "0.3", "--v-max", "1",
        "--w-max", "1.5", "--out", tmp_path / "fo", *extra,
    ]  # fmt: skip


def waypoints(tmp_path: Path) -> Path:
    """The trial's three waypoints (t, x, y, theta)."""
    wp = tmp_path / "wp.csv"
    wp.write_text("t,x,y,theta\n6,2,0,0\n12,2,2,1.57\n20,0,0,0\n")
    return wp


# -- 1. fleet: budgets before computing ---------------------------------------------------------
@pytest.mark.parametrize(
    ("extra", "flag"),
    [
        (("--duration", "1e6"), "--duration"),  # 2e7 frames (24 GB, OOM-killed before)
        (("--fps", "1000"), "--fps"),  # 5000 frames, > 120 s before
        (("--dt", "1e-9"), "--dt"),  # 3.8e11 rows ("out of memory", exit 1, before)
    ],
)
def test_fleet_budget_refuses_before_computing(
    tmp_path: Path, extra: tuple[str, str], flag: str
) -> None:
    res = run_cli(fleet_args(tmp_path, *extra), timeout=30)
    assert_usage_error(res, flag)
    assert res.seconds < QUICK
    assert not (tmp_path / "fo").exists()


def test_fleet_frames_budget_can_be_raised_and_counts_fps_times_duration(tmp_path: Path) -> None:
    # 50 fps x 100 s = 5000 frames: over the default 3000, the message says so exactly
    line = assert_usage_error(
        run_cli(fleet_args(tmp_path, "--fps", "50", "--duration", "100")), "--max-frames"
    )
    assert "5,000 frames" in line


# -- 2. schedule: budgets -----------------------------------------------------------------------
@pytest.mark.parametrize(("flag", "value"), [("--rate", "1e9"), ("--dt", "1e-9")])
def test_schedule_budget_refuses_before_computing(tmp_path: Path, flag: str, value: str) -> None:
    out = tmp_path / "s.csv"
    args = ["schedule", "--start", "0", "0", "0", "--waypoints", waypoints(tmp_path),
            "--beta", "0.75", "--v-max", "1", "--w-max", "2", flag, value,
            "--out", out]  # fmt: skip
    res = run_cli(args, timeout=30)
    line = assert_usage_error(res, flag, "--max-rows")
    # rows every 1e-9 s over the 20 s of the schedule: 2e10 (plus the waypoint rows)
    assert "20,000,000,0" in line
    assert res.seconds < QUICK
    assert not out.exists()


# -- 3. time estimates that count the simulated time ----------------------------------------
def test_compare_estimate_counts_the_horizon(tmp_path: Path) -> None:
    args = ["compare", "--out", tmp_path / "c", "--horizon", "1e9", "--controllers", "canudas",
            "--workers", "1"]  # fmt: skip
    res = run_cli(args, timeout=30)
    assert_usage_error(res, "--horizon", "--max-time")
    assert res.seconds < QUICK


def test_compare_long_horizon_of_the_tbg_law_alone_is_not_refused_for_time() -> None:
    from tbgcontrol.cli._common import integration_seconds

    # a law with a tf costs the same whatever the run's length; a baseline in proportion
    assert integration_seconds("tbg", 1e9) == 0.0
    assert integration_seconds("canudas", 1e9) == pytest.approx(
        2.0 * integration_seconds("canudas", 5e8)
    )


def test_simulate_baseline_estimate_counts_t_end() -> None:
    res = run_cli(["simulate", "--start", "1", "2", "0", "--controller", "canudas",
                   "--t-end", "1e9"], timeout=30)  # fmt: skip
    assert_usage_error(res, "--t-end", "--max-time")
    assert res.seconds < QUICK


def test_animate_baseline_estimate_counts_t_end(tmp_path: Path) -> None:
    res = run_cli(["animate", "--start", "1", "2", "0", "--controller", "samson", "--t-end",
                   "1e9", "--out", tmp_path / "a.gif"], timeout=30)  # fmt: skip
    assert_usage_error(res, "--t-end", "--max-time")


@needs_pybullet
def test_calibrate_skid_estimate_counts_physics_hz() -> None:
    res = run_cli(["calibrate-skid", "--robot", "husky", "--physics-hz", "1e7"], timeout=30)
    assert_usage_error(res, "--physics-hz", "--max-time")
    assert res.seconds < QUICK


# -- 4. a folder where a command writes a file ---------------------------------------------------
PHYSICS_ARGS = ["physics", "--robot", "diffbot", "--start", "0", "2", "0", "--tf", "4",
                "--beta", "0.75", "--rate", "50"]  # fmt: skip
FOLDER_CASES = [
    ("checks.md", ["reproduce", "--figure", "fig3", "--fast"]),
    ("atlas.png", ["atlas", "--beta", "0.75", "--res", "8"]),
    ("summary.md", ["compare", "--controllers", "tbg", "--horizon", "3"]),
    ("fleet.gif", [*fleet_args(Path("."))[:-2]]),
    ("run.png", PHYSICS_ARGS),
]


@pytest.mark.parametrize(("entry", "args"), FOLDER_CASES, ids=[c[1][0] for c in FOLDER_CASES])
def test_a_folder_named_like_an_output_is_refused_before_work(
    tmp_path: Path, entry: str, args: list[str]
) -> None:
    out = tmp_path / "rf"
    (out / entry).mkdir(parents=True)
    res = run_cli([*args, "--out", out], timeout=30)
    assert_usage_error(res, "--out", entry)
    assert res.seconds < QUICK
    assert [p.name for p in out.iterdir()] == [entry]  # nothing written, not half the files
    assert not any((out / entry).iterdir())


def test_outputs_commit_moves_nothing_when_one_target_is_a_folder(tmp_path: Path) -> None:
    from tbgcontrol.io import Outputs

    out = tmp_path / "o"
    (out / "b.txt").mkdir(parents=True)

    def write_both() -> None:
        with Outputs() as staged:
            folder = staged.folder(out)
            (folder / "a.txt").write_text("a")
            (folder / "b.txt").write_text("b")

    with pytest.raises(TBGInputError, match=r"b\.txt"):
        write_both()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]  # no staged folder left
    assert [p.name for p in out.iterdir()] == ["b.txt"]  # a.txt not moved in either


# -- 5. dock from the goal position, heading off --------------------------------------------
@pytest.mark.parametrize(
    ("start", "goal"), [((0.0, 0.0, 1.0), (0.0, 0.0, 0.0)), ((1.0, 2.0, 1.0), (1.0, 2.0, 0.5))]
)
def test_dock_from_the_goal_position_turns_on_the_spot_and_finishes(
    start: tuple[float, float, float], goal: tuple[float, float, float]
) -> None:
    args = ["simulate", "--start", *map(str, start), "--goal", *map(str, goal),
            "--controller", "dock", "--tf", "2", "--beta", "0.75"]  # fmt: skip
    res = run_cli(args, timeout=15)  # hung at 100% CPU before
    assert_clean(res)
    assert res.rc == 0
    head, rows = read_rows(res.out)
    col = {h: i for i, h in enumerate(head)}
    assert np.all(rows[:, col["v"]] == 0.0)  # on the spot: never a translation
    assert np.all(rows[:, col["x"]] == goal[0]) and np.all(rows[:, col["y"]] == goal[1])
    assert rows[-1, col["t"]] == 2.0
    assert abs(rows[-1, col["theta"]] - goal[2]) <= 1e-7  # the core accuracy


# -- 6. the baselines at the goal ---------------------------------------------------------------
BASELINES = ("aicardi", "polar", "samson", "canudas")


@pytest.mark.parametrize("name", BASELINES)
def test_baseline_at_the_goal_pose_commands_nothing(name: str) -> None:
    ctrl = make_controller(name)
    ctrl.start(0.0, (0.0, 0.0, 0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        v, w = ctrl.law(np.array(0.3), np.array([0.0, 0.0, 0.0]))
        run = simulate(make_controller(name), (0.0, 0.0, 0.0), t_end=5.0)
    assert (float(v), float(w)) == (0.0, 0.0)
    assert np.all(run.pose == 0.0) and np.all(run.u == 0.0)


@pytest.mark.parametrize("name", ["aicardi", "polar"])
def test_aicardi_and_polar_from_the_goal_position_turn_onto_the_goal_heading(name: str) -> None:
    # atan2(-0, -0) = -pi had them turn 2.4 / 4.3 rad away, or fail with an IndexError
    for theta0 in (1.0, 3.0, -3.0):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            run = simulate(make_controller(name), (0.0, 0.0, theta0), t_end=5.0)
        assert np.all(run.pose[:, :2] == 0.0) and np.all(run.v == 0.0)
        assert abs(run.pose[-1, 2]) < 1e-6
        assert np.all(np.diff(np.abs(run.pose[:, 2])) <= 1e-12)  # straight onto it


@pytest.mark.parametrize("name", ["aicardi", "polar", "samson"])
def test_simulate_a_baseline_from_the_goal_is_clean(name: str) -> None:
    for start in (("0", "0", "0"), ("0", "0", "1")):
        res = run_cli(["simulate", "--start", *start, "--controller", name, "--t-end", "5"])
        assert_clean(res)  # no "overflow encountered in divide", no IndexError
        assert res.rc == 0


def test_compare_with_a_start_at_the_goal() -> None:
    from tbgcontrol.analysis.compare import compare

    cmp = compare(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]]), ["aicardi", "polar"],
                  horizon=3.0, workers=1)  # fmt: skip
    at_goal = [r for r in cmp.rows if r["x0"] == 0.0]
    assert len(at_goal) == 2
    for r in at_goal:
        assert r["pos_err"] == 0.0 and r["peak_v"] == 0.0 and r["peak_omega"] == 0.0


# -- 7. compare's tf beyond its horizon ---------------------------------------------------------
def test_compare_tf_beyond_horizon_is_refused(tmp_path: Path) -> None:
    res = run_cli(["compare", "--out", tmp_path / "c", "--tf", "100", "--controllers", "tbg"])
    assert_usage_error(res, "--tf", "--horizon")
    assert not (tmp_path / "c").exists()
    from tbgcontrol.analysis.compare import compare

    with pytest.raises(TBGInputError, match="horizon"):
        compare(np.array([[1.0, 1.0, 0.0]]), ["tbg"], tf=100.0, horizon=20.0, workers=1)


# -- 8. a start too far out ---------------------------------------------------------------------
def test_simulate_refuses_a_start_whose_speeds_overflow() -> None:
    res = run_cli(["simulate", "--start", "1e308", "1e308", "0", "--tf", "1", "--beta", "0.75"])
    assert_usage_error(res, "--start", "too far")
    # as plan does
    res = run_cli(["plan", "--start", "1e308", "1e308", "0", "--beta", "0.75", "--v-max", "1"])
    assert_usage_error(res, "--start", "too far")


def test_simulate_a_far_start_that_fits_still_runs() -> None:
    # r0 = 1.4e300: the peak speed (about 4e300 m/s) is a float; the run ends at the goal
    res = run_cli(["simulate", "--start", "1e300", "1e300", "0", "--tf", "1", "--beta", "0.75"])
    assert_clean(res)
    _, rows = read_rows(res.out)
    assert np.all(np.isfinite(rows))
    assert np.all(np.abs(rows[1:-1, 4]) > 0.0)  # v never 0 while the robot moves


def test_batch_marks_a_start_too_far_out_invalid(tmp_path: Path) -> None:
    src = tmp_path / "s.csv"
    src.write_text("x,y,theta\n1e308,1e308,0\n1,2,0\n1e308,-1e308,2\n")
    out = tmp_path / "o.csv"
    res = run_cli(["batch", "--starts", src, "--tf", "1", "--beta", "0.75", "--out", out])
    assert_clean(res)
    assert res.rc == 0
    lines = out.read_text().splitlines()[1:]
    status = [ln.rsplit(",", 1)[1] for ln in lines]
    assert status == ["invalid", "ok", "invalid"]
    assert lines[0] == "1e+308,1e+308,0.0,,,,,,,,invalid"


# -- 9. a coarse atlas is not looked up -------------------------------------------------------
def test_plan_uses_a_coarse_atlas_nowhere(tmp_path: Path) -> None:
    from tbgcontrol.analysis.atlas import LOOKUP_MIN_RES, compute_atlas, save_npz
    from tbgcontrol.robot.planning import plan

    coarse = compute_atlas(0.75, 4)
    exact = plan((3.0, 4.0, 2.0), beta=0.75, v_max=1.0)
    got = plan((3.0, 4.0, 2.0), beta=0.75, v_max=1.0, atlas=coarse)
    assert got.method == "integrated" and got.tf == exact.tf  # 15.47 s, not 14.63, before
    assert LOOKUP_MIN_RES >= 256
    save_npz(coarse, tmp_path / "atlas.npz")
    res = run_cli(["plan", "--start", "3", "4", "2", "--beta", "0.75", "--v-max", "1",
                   "--atlas", tmp_path / "atlas.npz"])  # fmt: skip
    assert res.rc == 0
    assert [ln for ln in res.err_lines if "--atlas" in ln and "warning" in ln]
    assert f"tf = {exact.tf:.6g} s" in res.out
    assert "e-87" not in res.out


# -- 10. physics: a progress bar -------------------------------------------------------------
@needs_pybullet
@pytest.mark.slow
def test_bench_run_reports_progress() -> None:
    from tbgcontrol.physics.bench import Bench
    from tbgcontrol.physics.robots import robot_spec
    from tbgcontrol.robot.loop import TBGRobotController

    calls: list[tuple[int, int]] = []
    with Bench(robot_spec("diffbot")) as bench:
        ctl = TBGRobotController(3.0, 0.75)
        bench.run(ctl, (0.0, 1.0, 0.0), 50.0, progress=lambda d, n: calls.append((d, n)))
    assert calls[0][0] == 0 and calls[-1][0] == calls[-1][1]
    assert calls[-1][1] >= (3 + 1) * 50  # every control sample up to tf + 1 s
    assert all(b[0] >= a[0] for a, b in itertools.pairwise(calls))


# -- 11. messages naming the flag typed -------------------------------------------------------
def test_start_with_four_values_names_start() -> None:
    res = run_cli(["simulate", "--start", "1", "2", "3", "4"])
    line = assert_usage_error(res, "--start", "3 values")
    assert "unrecognized" not in line
    res = run_cli(["plan", "--start", "1", "2", "3", "--goal", "1", "2", "3", "-4", "--beta",
                   "0.5", "--v-max", "1"])  # fmt: skip
    assert_usage_error(res, "--goal", "3 values")


def test_infeasible_schedule_names_waypoints(tmp_path: Path) -> None:
    args = ["schedule", "--start", "0", "0", "0", "--waypoints", waypoints(tmp_path),
            "--beta", "0.75", "--v-max", "0.1", "--out", tmp_path / "s.csv"]  # fmt: skip
    assert_usage_error(run_cli(args), "--waypoints", "--v-max", "--stretch")


def test_fleet_t_arrive_out_of_range_names_t_arrive(tmp_path: Path) -> None:
    assert_usage_error(run_cli(fleet_args(tmp_path, "--t-arrive", "1e12")), "--t-arrive")


def test_plan_atlas_of_another_beta_names_atlas(tmp_path: Path) -> None:
    from tbgcontrol.analysis.atlas import compute_atlas, save_npz

    save_npz(compute_atlas(0.5, 4), tmp_path / "atlas.npz")
    res = run_cli(["plan", "--start", "3", "4", "2", "--beta", "0.75", "--v-max", "1",
                   "--atlas", tmp_path / "atlas.npz"])  # fmt: skip
    assert_usage_error(res, "--atlas", "0.5", "--beta")


@needs_pybullet
@pytest.mark.slow
def test_calibrate_skid_motors_too_weak_names_max_torque() -> None:
    res = run_cli(["calibrate-skid", "--robot", "husky", "--max-torque", "1e-6"], timeout=60)
    assert_usage_error(res, "--max-torque")


def test_compare_too_many_workers_names_workers(tmp_path: Path) -> None:
    res = run_cli(["compare", "--out", tmp_path / "c", "--workers", "1000"])
    line = assert_usage_error(res, "--workers", "--max-memory")
    assert "--set" not in line
    assert not (tmp_path / "c").exists()


# -- 12. ROS rate parameters ---------------------------------------------------------------------
@pytest.mark.parametrize("value", [1e9, 1e4, 1000.5])
def test_ros_rate_above_the_maximum_is_refused(value: float) -> None:
    from tbgcontrol.ros._params import RATE_MAX, controller_config, sim_config

    assert RATE_MAX == 1000.0
    for check in (controller_config, sim_config):
        with pytest.raises(TBGInputError, match=r"parameter rate \(Hz\) must be at most 1000"):
            check({"rate": value})
        check({"rate": RATE_MAX})  # the 1 kHz of the physics plant itself is fine


# -- 13. minor ---------------------------------------------------------------------------------
def test_version() -> None:
    import tbgcontrol

    res = run_cli(["--version"])
    assert res.rc == 0
    assert res.out.strip() == f"tbg {tbgcontrol.__version__}"


def test_atlas_svg_with_no_figure_is_refused(tmp_path: Path) -> None:
    res = run_cli(["atlas", "--beta", "0.75", "--svg", "--no-figure", "--out", tmp_path / "a"])
    assert_usage_error(res, "--svg", "--no-figure")
    assert not (tmp_path / "a").exists()


@pytest.mark.parametrize("cmd", ["animate", "fleet"])
def test_a_gif_of_fewer_than_two_frames_is_refused(tmp_path: Path, cmd: str) -> None:
    if cmd == "animate":
        args = ["animate", "--start", "1", "2", "0", "--tf", "1", "--beta", "0.75",
                "--duration", "0.001", "--out", tmp_path / "a.gif"]  # fmt: skip
    else:
        args = fleet_args(tmp_path, "--duration", "0.001")
    line = assert_usage_error(run_cli(args), "--duration", "--fps")
    assert "0.025 frames" in line or "0.02 frames" in line
    assert not any(tmp_path.iterdir())


@pytest.mark.skipif(importlib.util.find_spec("pybullet") is None, reason="needs the physics extra")
@pytest.mark.parametrize("robot", ["diffbot"])
def test_calibrate_skid_refuses_a_two_wheel_robot(robot: str) -> None:
    """Its wheels roll in a turn: no no-slip point or turn gain (it printed a turn gain of
    0.53 for the diffbot, whose recorded drive fits 0.96)."""
    res = run_cli(["calibrate-skid", "--robot", robot], timeout=60)
    line = assert_usage_error(res, f"--robot {robot}")
    assert "not a skid steer" in line
