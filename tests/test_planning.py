"""plan(): the shortest feasible tf; the run at that tf reaches the binding limit, exceeds none."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tbgcontrol import DifferentialDrive, TBGController, TBGInputError, TimeBaseGenerator, simulate
from tbgcontrol.cli import main
from tbgcontrol.robot.planning import plan


def _measured(start, goal, beta, tf, robot=None):  # type: ignore[no-untyped-def]
    t = np.linspace(0.0, tf, 40001)
    run = simulate(TBGController(TimeBaseGenerator(tf, beta), goal), start, t_eval=t)
    out = {
        "v_max": np.abs(run.v).max(),
        "omega_max": np.abs(run.omega).max(),
        "a_max": np.abs(np.gradient(run.v, t)).max(),
        "alpha_max": np.abs(np.gradient(run.omega, t)).max(),
    }
    if robot is not None:
        right, left = robot.wheel_speeds(run.v, run.omega)
        out["wheel_speed_max"] = max(np.abs(right).max(), np.abs(left).max())
    return out


@pytest.mark.parametrize(
    ("start", "goal", "beta", "limits"),
    [
        ((3.0, 4.0, 2.0), (0, 0, 0), 0.75, {"v_max": 1.0, "omega_max": 1.0}),
        ((-5.0, 1.0, 0.3), (1, 2, -1), 0.6, {"v_max": 2.0, "omega_max": 0.2}),
        ((2.0, -1.0, 2.5), (0, 0, 0), 0.5, {"a_max": 0.3, "v_max": 5.0}),
        ((8.0, 3.0, -2.0), (0, 0, 1), 0.9, {"alpha_max": 0.05, "v_max": 3.0}),
        (
            (1.0, 6.0, 0.0),
            (0, 0, 0),
            0.75,
            {"wheel_speed_max": 10.0, "wheel_radius": 0.05, "track": 0.4},
        ),
    ],
)
def test_plan_binds_one_limit_and_exceeds_none(start, goal, beta, limits) -> None:  # type: ignore[no-untyped-def]
    res = plan(start, goal, beta, **limits)
    robot = None
    if "wheel_speed_max" in limits:
        robot = DifferentialDrive(limits["wheel_radius"], limits["track"])
    got = _measured(start, goal, beta, res.tf, robot)
    given = {k: v for k, v in limits.items() if k.endswith("_max")}
    for k, lim in given.items():
        assert got[k] <= lim * (1 + 1e-4), (k, got[k], lim)
    assert got[res.binding] >= given[res.binding] * 0.99
    # and a slightly shorter tf breaks the binding limit
    faster = _measured(start, goal, beta, res.tf * 0.98, robot)
    assert faster[res.binding] > given[res.binding]


def test_plan_errors() -> None:
    with pytest.raises(TBGInputError, match="at least one limit"):
        plan((1, 1, 0), beta=0.5)
    with pytest.raises(TBGInputError, match="unbounded"):
        plan((1, 1, 0), beta=0.3, a_max=1.0)
    with pytest.raises(TBGInputError, match="wheel_radius"):
        plan((1, 1, 0), beta=0.5, wheel_speed_max=3.0)
    with pytest.raises(TBGInputError, match="v_max"):
        plan((1, 1, 0), beta=0.5, v_max=0.0)


def test_cli_plan(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    assert main(["plan", "--start", "3", "4", "2", "--beta", "0.75", "--v-max", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["binding"] == "v_max"
    assert doc["peak_v"] == pytest.approx(1.0)
    assert {"tf", "binding", "peak_v", "peak_omega"} <= set(doc)
    assert main(["plan", "--start", "3", "4", "2", "--beta", "0.75", "--w-max", "nan"]) == 2
    assert main(["plan", "--start", "3", "4", "2", "--beta", "0.75", "--wheel-max", "3"]) == 2
    assert math.isfinite(doc["tf"])


def test_unit_peaks_match_a_measured_run_on_random_starts() -> None:
    from tbgcontrol.robot.planning import unit_peaks

    rng = np.random.default_rng(7)
    robot = DifferentialDrive(0.05, 0.3)
    for _ in range(6):
        start = rng.uniform(-3, 3, 3)
        beta = float(rng.uniform(0.55, 0.95))
        peaks = unit_peaks(start, (0, 0, 0), beta, robot)
        got = _measured(start, (0, 0, 0), beta, 1.0, robot)
        assert peaks.v == pytest.approx(got["v_max"], rel=1e-6)
        assert peaks.omega == pytest.approx(got["omega_max"], rel=1e-6)
        assert peaks.wheel == pytest.approx(got["wheel_speed_max"], rel=1e-6)
        # finite differences in time can only underestimate a peak
        assert got["a_max"] <= peaks.accel * (1 + 1e-4)
        assert peaks.accel == pytest.approx(got["a_max"], rel=1e-2)
        assert got["alpha_max"] <= peaks.alpha * (1 + 1e-4)


def test_singular_start_peaks() -> None:
    from tbgcontrol.robot.planning import unit_peaks

    start = (0.0, 1.0, 0.0)  # heading perpendicular to the line to the goal: b1 = 0
    assert math.isinf(unit_peaks(start, (0, 0, 0), 0.4).v)
    low = unit_peaks(start, (0, 0, 0), 0.6)
    assert math.isfinite(low.v) and math.isinf(low.accel)
    assert math.isfinite(unit_peaks(start, (0, 0, 0), 0.8).accel)
    with pytest.raises(TBGInputError, match="b1 = 0"):
        plan(start, beta=0.6, a_max=1.0)
    # in place: omega = alpha0 xi', its peak is alpha0 times the TBG's peak rate
    spin = unit_peaks((0.0, 0.0, 2.0), (0, 0, 0), 0.75)
    assert spin.v == 0.0
    assert spin.omega == pytest.approx(2.0 * TimeBaseGenerator(1.0, 0.75).peak_rate, rel=1e-9)


def test_plan_from_the_atlas_agrees_with_a_simulation(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from tbgcontrol.analysis.atlas import LOOKUP_MIN_B1, compute_atlas, load_npz, save_npz
    from tbgcontrol.geometry import reduced_start

    beta = 0.75
    save_npz(compute_atlas(beta, 256), tmp_path / "atlas.npz")
    atlas = load_npz(tmp_path / "atlas.npz")
    rng = np.random.default_rng(11)
    checked = 0
    while checked < 8:
        start = rng.uniform(-4, 4, 3)
        goal = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-math.pi, math.pi)])
        _, _, psi0, _ = reduced_start(from_goal(start, goal))
        if abs(math.cos(float(psi0))) < LOOKUP_MIN_B1:
            continue
        checked += 1
        limits = {"v_max": 1.0, "omega_max": float(rng.uniform(0.5, 3)), "a_max": 0.8}
        fast = plan(start, goal, beta, atlas=atlas, **limits)
        assert fast.method == "atlas"
        got = _measured(start, goal, beta, fast.tf)
        assert got[fast.binding] == pytest.approx(limits[fast.binding], rel=0.01)
        for k, lim in limits.items():
            assert got[k] <= lim * 1.01
        assert fast.tf == pytest.approx(plan(start, goal, beta, **limits).tf, rel=0.01)
    # Where the look-up is not good to 1% the run is integrated instead.
    assert plan((0.0, 1.0, 0.05), beta=beta, v_max=1.0, atlas=atlas).method == "integrated"
    assert plan((1.0, 1.0, 0.0), beta=beta, alpha_max=1.0, atlas=atlas).method == "integrated"
    with pytest.raises(TBGInputError, match="beta"):
        plan((1.0, 1.0, 0.0), beta=0.6, v_max=1.0, atlas=atlas)
    # and from the command line
    assert main(["plan", "--start", "3", "4", "2", "--beta", "0.75", "--v-max", "1"]) == 0
    args = ["plan", "--start", "3", "4", "2", "--beta", "0.75", "--v-max", "1", "--json"]
    assert main([*args, "--atlas", str(tmp_path / "atlas.npz")]) == 0
    assert main([*args, "--atlas", str(tmp_path / "nothing.npz")]) == 2


def from_goal(start, goal):  # type: ignore[no-untyped-def]
    from tbgcontrol import to_goal_frame

    return to_goal_frame(np.asarray(start, dtype=float), goal)
