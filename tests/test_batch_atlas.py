"""The reduction to (psi0, alpha0), the batch engine against the single-run simulator, the atlas."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tbgcontrol import TBGController, TimeBaseGenerator, simulate, to_goal_frame, wrap_angle
from tbgcontrol.analysis.atlas import compute_atlas
from tbgcontrol.analysis.batch import integrate_reduced, simulate_batch
from tbgcontrol.analysis.metrics import run_metrics
from tbgcontrol.cli import main
from tbgcontrol.geometry import reduced_start
from tbgcontrol.viz.atlas import write_atlas

from .conftest import angles, finite, goals, starts


def _path(start: np.ndarray, tf: float, beta: float) -> np.ndarray:
    """The path (x, y) at equal values of xi, i.e. sampled in s, not t."""
    tbg = TimeBaseGenerator(tf, beta)
    xi = np.exp(-np.linspace(0, 12, 200))
    run = simulate(TBGController(tbg), start, t_eval=tbg.time_at(xi))
    return run.goal_frame()


@given(
    r1=st.floats(0.2, 20, **finite),
    r2=st.floats(0.2, 20, **finite),
    phi=angles,
    psi=angles.filter(lambda p: abs(math.cos(p)) > 0.05),
)
def test_same_psi0_alpha0_same_path_up_to_scale(
    r1: float, r2: float, phi: float, psi: float
) -> None:
    """Same (psi0, alpha0) from two radii: the paths agree once divided by r0."""
    a = np.array([r1 * math.cos(phi), r1 * math.sin(phi), phi + psi])
    b = np.array([r2 * math.cos(phi), r2 * math.sin(phi), phi + psi])
    pa, pb = _path(a, 1.0, 0.6), _path(b, 1.0, 0.6)
    np.testing.assert_allclose(pa[:, :2] / r1, pb[:, :2] / r2, atol=1e-7)
    np.testing.assert_allclose(pa[:, 2], pb[:, 2], atol=1e-7)


def test_same_pair_after_rotation_gives_rotated_path() -> None:
    """Rotating start and goal heading together keeps (psi0, alpha0); the path rotates."""
    from tbgcontrol import from_goal_frame

    start = np.array([4.0, 1.0, 2.0])
    tbg = TimeBaseGenerator(1.0, 0.6)
    xi = np.exp(-np.linspace(0, 12, 100))
    base = simulate(TBGController(tbg), start, t_eval=tbg.time_at(xi))
    for rot in (0.8, -2.4):
        goal = np.array([0.0, 0.0, rot])
        moved = from_goal_frame(start, goal)
        r_a = reduced_start(start)
        r_b = reduced_start(to_goal_frame(moved, goal))
        np.testing.assert_allclose([r_a[2], r_a[3]], [r_b[2], r_b[3]], atol=1e-12)
        rotd = simulate(TBGController(tbg, goal=goal), moved, t_eval=tbg.time_at(xi))
        np.testing.assert_allclose(from_goal_frame(base.pose, goal), rotd.pose, atol=1e-8)


@pytest.mark.parametrize(("tf2", "beta2"), [(3.0, 0.6), (0.2, 0.3), (1.0, 0.9)])
def test_path_does_not_depend_on_tf_or_beta(tf2: float, beta2: float) -> None:
    start = np.array([4.0, -2.5, 2.2])
    np.testing.assert_allclose(_path(start, 1.0, 0.6), _path(start, tf2, beta2), atol=1e-7)


@given(
    p=starts(r_min=0.1, r_max=30, b1_min=0.0),
    g=goals,
    tf=st.floats(0.2, 5, **finite),
    beta=st.floats(0.5, 0.9, **finite),
)
def test_batch_matches_single_run_simulator(p, g, tf, beta) -> None:  # type: ignore[no-untyped-def]
    from tbgcontrol import from_goal_frame

    world = from_goal_frame(p, g)
    res = simulate_batch(world[None, :], g, tf, beta)
    run = simulate(TBGController(TimeBaseGenerator(tf, beta), goal=g), world, dt=tf / 4000)
    r0 = float(np.hypot(p[0], p[1]))
    fin = res.final_pose[0]
    # the batch meets the same accuracy targets at tf
    assert math.hypot(fin[0] - g[0], fin[1] - g[1]) <= 1e-8 * r0 + 1e-12 * (1 + np.abs(g).max())
    assert abs(wrap_angle(fin[2] - g[2])) <= 1e-7
    assert abs(fin[2] - run.pose[-1, 2]) <= 1e-7  # same continuous heading as the simulator
    m = run_metrics(run)
    assert res.peak_v[0] == pytest.approx(m["peak_v"], rel=2e-3)
    assert res.peak_omega[0] == pytest.approx(m["peak_omega"], rel=2e-3)
    assert res.path_length[0] == pytest.approx(m["path_ratio"] * r0, rel=1e-4)
    assert res.cusps[0] == m["cusps"] == 0


def test_batch_edge_starts_and_analytic_peaks() -> None:
    beta, tf = 0.75, 2.0
    tbg = TimeBaseGenerator(tf, beta)
    s = math.sqrt(50)
    starts_ = np.array(
        [
            [-10.0, 0.0, 0.0],
            [10.0, 0.0, math.pi / 2],
            [0.0, 0.0, 2.0],
            [-s, s, math.pi / 2],
            [s, s, math.pi / 2],
        ]
    )
    res = simulate_batch(starts_, (0, 0, 0), tf, beta)
    # straight run: peak |v| = r0 gamma 4^-beta, path = r0, min |b1| = 1
    assert res.peak_v[0] == pytest.approx(10 * tbg.peak_rate, rel=1e-5)  # peak on the grid
    assert res.path_length[0] == pytest.approx(10.0, rel=1e-7)
    assert res.min_abs_b1[0] == pytest.approx(1.0)
    # exactly singular: finite, forward (tie-break), min |b1| = 0, no cusp, arrives
    assert np.isfinite(res.peak_v[1]) and res.min_abs_b1[1] == pytest.approx(0.0, abs=1e-12)
    single = simulate(TBGController(tbg), starts_[1], dt=tf / 4000)
    assert res.peak_v[1] == pytest.approx(np.abs(single.v).max(), rel=1e-3)
    # at the goal position: turn on the spot, peak omega = |alpha0| gamma 4^-beta
    assert res.peak_v[2] == 0.0
    assert res.peak_omega[2] == pytest.approx(2.0 * tbg.peak_rate, rel=1e-9)
    assert res.final_pose[2, 2] == pytest.approx(0.0, abs=1e-15)
    # circle start (alpha0 = 0): path length is the arc, R0 * (pi/2) ... for (s, s): quarter? the
    # arc from (s, s) to the origin on the circle of radius R0 = s through both: angle pi/2
    assert res.path_length[4] == pytest.approx(s * math.pi / 2, rel=1e-6)
    for k in range(5):
        pos = math.hypot(*res.final_pose[k, :2])
        assert pos <= 1e-8 * max(math.hypot(*starts_[k, :2]), 1e-300)


def test_integrate_reduced_chunking_and_workers() -> None:
    rng = np.random.default_rng(3)
    psi = rng.uniform(-math.pi, math.pi, 20000)
    alpha = rng.uniform(-math.pi, math.pi, 20000)
    one = integrate_reduced(psi, alpha, 0.7)
    two = integrate_reduced(psi, alpha, 0.7, workers=2)
    np.testing.assert_array_equal(one.peak_v, two.peak_v)
    np.testing.assert_array_equal(one.dpsi, two.dpsi)
    assert np.all(one.cusps == 0)


def test_peak_accel_infinite_below_half() -> None:
    res = integrate_reduced(np.array([0.3]), np.array([0.2]), 0.3)
    assert res.peak_accel[0] == math.inf
    assert np.isfinite(integrate_reduced(np.array([0.3]), np.array([0.2]), 0.5).peak_accel[0])


def test_atlas(tmp_path: Path) -> None:
    atlas = compute_atlas(0.75, res=32)
    assert atlas.peak_v.shape == (32, 32)
    assert atlas.psi0[0] == -math.pi and atlas.psi0[-1] < math.pi
    # straight runs psi0 = 0, alpha0 = 0: peak v = B 4^-beta r0/tf, path length 1
    i = int(np.argmin(np.abs(atlas.psi0)))
    j = int(np.argmin(np.abs(atlas.alpha0)))
    tbg = TimeBaseGenerator(1.0, 0.75)
    assert atlas.peak_v[i, j] == pytest.approx(tbg.peak_rate, rel=1e-5)
    assert atlas.path_length[i, j] == pytest.approx(1.0, rel=1e-7)
    assert np.all(atlas.clear)
    write_atlas(atlas, tmp_path, ("png", "svg"))
    with np.load(tmp_path / "atlas.npz") as data:  # closed: no ResourceWarning
        for k in (
            "psi0",
            "alpha0",
            "peak_v",
            "peak_omega",
            "peak_accel",
            "path_length",
            "min_abs_b1",
            "cusps",
        ):
            assert k in data
        assert data["peak_v"].shape == (32, 32)
    assert (tmp_path / "atlas.png").exists() and (tmp_path / "atlas.svg").exists()
    md = (tmp_path / "atlas.md").read_text()
    assert "never reached" in md and "alpha0 = +-pi" in md


def test_cli_batch(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "s.csv"
    src.write_text(
        "x,y,theta\n3,4,2\nnan,1,0\n10,0,1.5707963267948966\nabc,1,2\n0,0,2\n1e400,0,0\n"
    )
    out = tmp_path / "o.csv"
    assert (
        main(["batch", "--starts", str(src), "--tf", "1", "--beta", "0.75", "--out", str(out)]) == 0
    )
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == [
        "x0",
        "y0",
        "theta0",
        "x_f",
        "y_f",
        "theta_f",
        "peak_v",
        "peak_omega",
        "min_abs_b1",
        "cusps",
        "status",
    ]
    assert [r["status"] for r in rows] == ["ok", "invalid", "ok", "invalid", "ok", "invalid"]
    assert rows[1]["x_f"] == "" and rows[1]["peak_v"] == ""
    assert float(rows[0]["x0"]) == 3.0 and abs(float(rows[0]["x_f"])) < 1e-7
    assert (
        main(["batch", "--starts", str(src), "--tf", "0", "--beta", "0.75", "--out", str(out)]) == 2
    )
    assert (
        main(
            [
                "batch",
                "--starts",
                str(tmp_path / "none.csv"),
                "--tf",
                "1",
                "--beta",
                "0.5",
                "--out",
                str(out),
            ]
        )
        == 2
    )


def test_cli_atlas(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["atlas", "--beta", "0.6", "--res", "16", "--out", str(tmp_path / "a")]) == 0
    assert "Atlas" in capsys.readouterr().out
    assert (tmp_path / "a" / "atlas.png").exists() and not (tmp_path / "a" / "atlas.svg").exists()
    b = tmp_path / "b"
    assert main(["atlas", "--beta", "0.6", "--res", "8", "--svg", "--out", str(b)]) == 0
    assert (b / "atlas.svg").read_text().lstrip().startswith("<?xml")
    assert main(["atlas", "--beta", "0.6", "--res", "8", "--no-figure", "--out", str(b / "c")]) == 0
    assert sorted(p.name for p in (b / "c").iterdir()) == ["atlas.md", "atlas.npz"]
    assert main(["atlas", "--beta", "1.5", "--out", str(tmp_path / "a")]) == 2
    assert main(["atlas", "--beta", "0.5", "--res", "2", "--out", str(tmp_path / "a")]) == 2
