"""plan_fleet: one arrival time, runs that are law (19)'s, a clearance check that is never wrong.

Independent computations: each robot's shortest tf from plan(); each run from simulate() with
a TBGController; the clearance by brute force over simulate() runs on a fine grid; analytic
passing distances of straight runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tbgcontrol import (
    DifferentialDrive,
    Limits,
    TBGController,
    TBGInputError,
    plan,
    plan_fleet,
    simulate,
)
from tbgcontrol.cli import main

from .conftest import angles, finite


def _runs(starts, goals, t_arrive, beta, t, delay=None):  # type: ignore[no-untyped-def]
    """World positions (K, N, 2) of every robot from simulate(), a start delay allowed."""
    out = np.empty((t.size, len(starts), 2))
    for i, (a, g) in enumerate(zip(starts, goals, strict=True)):
        d = 0.0 if delay is None else float(delay[i])
        b = beta if np.ndim(beta) == 0 else float(beta[i])
        ctl = TBGController(tf=t_arrive - d, beta=b, goal=g)
        local = np.clip(t - d, 0.0, t_arrive - d)
        run = simulate(ctl, a, t_eval=local)
        out[:, i] = run.pose[:, :2]
    return out


def _brute_min(xy):  # type: ignore[no-untyped-def]
    n = xy.shape[1]
    best = {}
    for a in range(n):
        for b in range(a + 1, n):
            d = np.hypot(*(xy[:, a] - xy[:, b]).T)
            best[(a, b)] = float(d.min())
    return best


def _random_fleet(n: int, seed: int, span: float = 6.0):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    s = np.column_stack(
        [rng.uniform(-span, span, n), rng.uniform(-span, span, n), rng.uniform(-3, 3, n)]
    )
    g = np.column_stack(
        [rng.uniform(-span, span, n), rng.uniform(-span, span, n), rng.uniform(-3, 3, n)]
    )
    return s, g


def test_common_arrival_is_the_largest_shortest_tf_per_robot_limits() -> None:
    starts, goals = _random_fleet(5, 1)
    robot = DifferentialDrive(0.05, 0.3)
    lims = [
        Limits(v_max=1.0, omega_max=2.0),
        Limits(v_max=0.5),
        Limits(a_max=0.4, v_max=2.0),
        Limits(wheel_speed_max=15.0),
        None,
    ]
    fp = plan_fleet(starts, goals, 0.8, limits=lims, robots=robot, radius=0.1)
    ref = []
    for a, g, lim in zip(starts, goals, lims, strict=True):
        if lim is None:
            ref.append(0.0)
            continue
        kw = {k: v for k, v in vars(lim).items() if v is not None}
        if "wheel_speed_max" in kw:
            kw.update(wheel_radius=0.05, track=0.3)
        ref.append(plan(a, g, 0.8, **kw).tf)
    np.testing.assert_allclose(fp.tf_min, ref, rtol=2e-5)
    assert fp.t_arrive == pytest.approx(max(ref), rel=2e-5)
    np.testing.assert_allclose(fp.delay + fp.tf, fp.t_arrive, rtol=0, atol=1e-12)
    # every robot is at its goal pose at the arrival time, and not before
    at_t = fp.poses([fp.t_arrive])[0]
    np.testing.assert_allclose(at_t[:, :2], goals[:, :2], atol=1e-9)
    head = np.remainder(at_t[:, 2] - goals[:, 2] + math.pi, 2 * math.pi) - math.pi
    np.testing.assert_allclose(head, 0.0, atol=1e-9)
    before = fp.poses([0.999 * fp.t_arrive])[0]
    assert np.all(np.hypot(*(before[:, :2] - goals[:, :2]).T) > 0)
    # the pacing robot's run reaches its limit, the others run slower than theirs
    k = int(np.argmax(ref))
    assert fp.binding[k] != "none"
    assert all(fp.binding[i] == "none" for i in range(5) if ref[i] < 0.999 * max(ref))


def test_runs_are_law_19_runs() -> None:
    starts, goals = _random_fleet(4, 2)
    fp = plan_fleet(starts, goals, 0.6, limits=Limits(v_max=0.8, omega_max=1.0), radius=0.2)
    t = np.linspace(0.0, fp.t_arrive, 97)
    ref = _runs(starts, goals, fp.t_arrive, 0.6, t)
    np.testing.assert_allclose(fp.poses(t)[..., :2], ref, atol=1e-6)
    v, w = fp.commands(t)
    for i in range(4):
        ctl = TBGController(tf=fp.t_arrive, beta=0.6, goal=goals[i])
        run = simulate(ctl, starts[i], t_eval=t)
        np.testing.assert_allclose(v[:, i], run.v, atol=1e-6)
        np.testing.assert_allclose(w[:, i], run.omega, atol=1e-5)


@pytest.mark.parametrize("offset", [0.5, 0.9, 1.3])
def test_passing_distance_of_opposite_straight_runs_is_the_lane_offset(offset: float) -> None:
    # A drives +x on y = 0, B drives -x on y = offset: by symmetry both are at x = 0 when
    # xi = 1/2, i.e. at t = T/2 for every beta, and that is their closest approach
    starts = np.array([[-4.0, 0.0, 0.0], [4.0, offset, math.pi]])
    goals = np.array([[4.0, 0.0, 0.0], [-4.0, offset, math.pi]])
    fp = plan_fleet(starts, goals, 0.7, t_arrive=10.0, radius=0.5)
    c = fp.clearance
    assert c.min_distance[0] == pytest.approx(offset, abs=1e-9)
    assert c.t_min[0] == pytest.approx(5.0, abs=1e-3)
    assert fp.clear == (offset >= 1.0)
    if offset < 1.0:
        (cf,) = c.conflicts
        # closer than 1 m while |x_A - x_B| < sqrt(1 - offset^2): bracket T/2
        assert cf["t_first"] < 5.0 < cf["t_last"]


def test_clearance_against_brute_force_and_never_clear_when_not() -> None:
    starts, goals = _random_fleet(7, 3, span=3.0)
    fp = plan_fleet(starts, goals, 0.75, limits=Limits(v_max=1.0, omega_max=1.5), radius=0.25)
    t = np.linspace(0.0, fp.t_arrive, 6001)
    brute = _brute_min(_runs(starts, goals, fp.t_arrive, 0.75, t))
    c = fp.clearance
    lip = 2.0 * fp.peaks["v_max"].max() * (t[1] - t[0])
    for a, b, d in zip(c.pair_a, c.pair_b, c.min_distance, strict=True):
        ref = brute[(int(a), int(b))]
        assert d <= ref + 1e-7  # the refined minimum is never above a sample of the run
        assert d >= ref - lip  # and the grid cannot have missed more than its slack
    conflicting = {(cf["a"], cf["b"]) for cf in c.conflicts}
    for (a, b), ref in brute.items():
        if ref < 0.5 - lip:
            assert (a, b) in conflicting
        if (a, b) not in conflicting and (a, b) not in c.undecided:
            assert ref >= 0.5 - 1e-9
    assert fp.clear == (not conflicting and not c.undecided)


@pytest.mark.slow
@given(
    st.floats(0.3, 3.0, **finite),
    st.floats(-1.5, 1.5, **finite),
    angles,
    st.floats(0.1, 1.2, **finite),
)
def test_a_crossing_pair_is_never_reported_clear_when_it_collides(
    lane: float, shift: float, heading: float, radius: float
) -> None:
    # A on the x axis, B crossing it; B's start shifted along its line
    starts = np.array([[-lane, 0.0, 0.0], [shift, -2.0, math.pi / 2 + 0.3 * heading]])
    goals = np.array([[lane, 0.0, 0.0], [shift, 2.0, math.pi / 2]])
    fp = plan_fleet(starts, goals, 0.75, limits=Limits(v_max=1.0), radius=radius)
    t = np.linspace(0.0, fp.t_arrive, 4001)
    ref = _brute_min(_runs(starts, goals, fp.t_arrive, 0.75, t))[(0, 1)]
    if ref < 2 * radius - 1e-6:
        assert not fp.clear
    if fp.clear:
        assert ref >= 2 * radius - 1e-9


def test_requested_arrival_time_is_kept_or_stretched() -> None:
    starts, goals = _random_fleet(3, 4)
    lim = Limits(v_max=1.0)
    need = max(plan(a, g, 0.75, v_max=1.0).tf for a, g in zip(starts, goals, strict=True))
    late = plan_fleet(starts, goals, 0.75, limits=lim, t_arrive=2 * need)
    assert late.t_arrive == 2 * need and not late.stretched
    early = plan_fleet(starts, goals, 0.75, limits=lim, t_arrive=0.5 * need)
    assert early.stretched and early.t_arrive == pytest.approx(need, rel=2e-5)
    assert np.all(early.peaks["v_max"] <= 1.0 * (1 + 1e-6))


def test_resolution_is_only_applied_when_asked_and_keeps_the_arrival_time() -> None:
    # perpendicular crossing through the same point at the same time
    starts = np.array([[-5.0, 0.0, 0.0], [0.0, -5.0, math.pi / 2]])
    goals = np.array([[5.0, 0.0, 0.0], [0.0, 5.0, math.pi / 2]])
    lim = Limits(v_max=1.0)
    fp = plan_fleet(starts, goals, 0.75, limits=lim, radius=0.4)
    assert not fp.clear and fp.resolution == {}
    np.testing.assert_array_equal(fp.assignment, [0, 1])
    fr = plan_fleet(starts, goals, 0.75, limits=lim, radius=0.4, resolve=True, levers=("timing",))
    assert fr.resolution["clear"] is True and fr.clear
    assert fr.t_arrive == fp.t_arrive
    np.testing.assert_allclose(fr.delay + fr.tf, fr.t_arrive, atol=1e-12)
    for i in range(2):  # each retimed run is feasible: its tf is at least plan()'s
        assert fr.tf[i] >= plan(starts[i], goals[i], float(fr.beta[i]), v_max=1.0).tf * (1 - 1e-6)
    # the resolved runs, simulated independently with their beta and start delay, clear
    t = np.linspace(0.0, fr.t_arrive, 8001)
    xy = _runs(starts, goals, fr.t_arrive, fr.beta, t, fr.delay)
    assert _brute_min(xy)[(0, 1)] >= 0.8
    fa = plan_fleet(starts, goals, 0.75, limits=lim, radius=0.4, resolve=True, levers=("assign",))
    assert fa.clear and sorted(fa.assignment.tolist()) == [0, 1]
    np.testing.assert_allclose(fa.goals, goals[fa.assignment])


def test_unresolvable_goal_conflict_is_reported_honestly() -> None:
    # two goals closer than 2 radius: no timing or assignment can clear the arrival
    starts = np.array([[-3.0, 0.0, 0.0], [3.0, 0.0, math.pi]])
    goals = np.array([[-0.2, 0.0, 0.0], [0.2, 0.0, math.pi]])
    fr = plan_fleet(starts, goals, 0.75, limits=Limits(v_max=1.0), radius=0.5, resolve=True)
    assert not fr.clear and fr.resolution["clear"] is False
    assert fr.clearance.smallest == pytest.approx(0.4, abs=1e-9)


def test_bad_input() -> None:
    s = np.zeros((2, 3))
    g = np.ones((2, 3))
    with pytest.raises(TBGInputError, match="differ in number"):
        plan_fleet(s, g[:1], 0.75, t_arrive=1.0)
    with pytest.raises(TBGInputError, match="radius"):
        plan_fleet(s, g, 0.75, t_arrive=1.0, radius=-1.0)
    with pytest.raises(TBGInputError, match="limits or t_arrive"):
        plan_fleet(s, g, 0.75)
    with pytest.raises(TBGInputError, match="limits"):
        plan_fleet(s, g, 0.75, limits=[Limits(v_max=1.0)])
    with pytest.raises(TBGInputError, match="beta"):
        plan_fleet(s, g, 1.5, t_arrive=1.0)
    with pytest.raises(TBGInputError, match="unbounded"):
        plan_fleet(s, g, 0.3, limits=Limits(a_max=1.0))


def _write_robots(path, rows) -> None:  # type: ignore[no-untyped-def]
    lines = ["id,x,y,theta,goal_x,goal_y,goal_theta"] + [",".join(map(str, r)) for r in rows]
    path.write_text("\n".join(lines) + "\n")


def test_cli_fleet_files(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    rows = [
        ["a", -4, 0, 0, 4, 0, 0],
        ["b", 4, 0.5, math.pi, -4, 0.5, math.pi],
        ["c", 0, 3, 0, 1, 4, 1],
    ]
    _write_robots(tmp_path / "r.csv", rows)
    out = tmp_path / "out"
    argv = ["fleet", "--robots", str(tmp_path / "r.csv"), "--beta", "0.75", "--radius", "0.3"]
    argv += ["--v-max", "1.0", "--out", str(out), "--fps", "4", "--duration", "0.5"]
    assert main(argv) == 0
    assert "NOT clear" in capsys.readouterr().out  # a and b pass 0.5 m apart, radius 0.3
    sched = (out / "schedule.csv").read_text().splitlines()
    assert sched[0] == "id,tf,peak_v,peak_omega,binding"
    t_arrive = float(sched[1].split(",")[1])
    runs = np.genfromtxt(out / "runs.csv", delimiter=",", names=True, dtype=None, encoding=None)
    assert runs.dtype.names == ("id", "t", "x", "y", "theta", "v", "omega")
    for rid in ("a", "b", "c"):
        rt = runs["t"][runs["id"] == rid]
        assert rt[-1] == t_arrive  # a row exactly at the arrival time
        assert np.allclose(np.diff(rt)[:-1], t_arrive / 200)
    clr = (out / "clearance.csv").read_text().splitlines()
    assert clr[0] == "id_a,id_b,min_distance,t_min"
    assert clr[1].startswith("a,b,") and float(clr[1].split(",")[2]) == pytest.approx(0.5)
    assert (out / "fleet.png").stat().st_size > 0 and (out / "fleet.gif").stat().st_size > 0


@pytest.mark.parametrize(
    ("row", "needle"),
    [
        (["b", 1, "x", 0, 0, 0, 0], "row 2: y"),
        (["b", 1, 2, 0, 0, 0], "row 2 has 6 fields"),
        (["a", 1, 2, 0, 0, 0, 0], "row 2 repeats id"),
        (["b", 1, 2, "inf", 0, 0, 0], "row 2: theta must be finite"),
    ],
)
def test_cli_fleet_bad_rows(tmp_path, capsys, row, needle) -> None:  # type: ignore[no-untyped-def]
    _write_robots(tmp_path / "r.csv", [["a", 0, 0, 0, 1, 1, 0], row])
    argv = ["fleet", "--robots", str(tmp_path / "r.csv"), "--beta", "0.75", "--radius", "0.3"]
    argv += ["--v-max", "1", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()  # nothing written on bad input
