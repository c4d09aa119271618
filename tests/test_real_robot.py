"""On a real robot: limits (stretch, saturation, delay), noise, disturbances, re-triggering."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from tbgcontrol import (
    DifferentialDrive,
    Limits,
    LimitWarning,
    TBGInputError,
    TBGRobotController,
    plan,
    wrap_angle,
)
from tbgcontrol.robot.limits import clamp
from tbgcontrol.simulation import simulate_loop

SIGMA_XY = 1e-3  # m
SIGMA_TH = math.radians(0.5)
RATE = 50.0  # Hz


def final_errors(res) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    p = res.pose_goal[-1]
    return math.hypot(p[0], p[1]), abs(float(wrap_angle(p[2])))


def noisy_errors(start, goal, tf: float, seeds: range, limits: Limits | None = None):  # type: ignore[no-untyped-def]
    pos, head, peaks = [], [], []
    for seed in seeds:
        loop = TBGRobotController(tf, 0.75, goal=goal, noise=(SIGMA_XY, SIGMA_TH), limits=limits)
        res = simulate_loop(loop, start, RATE, noise=(SIGMA_XY, SIGMA_TH), seed=seed)
        e_pos, e_head = final_errors(res)
        pos.append(e_pos)
        head.append(e_head)
        peaks.append(np.abs(res.u).max(axis=0))
    return np.array(pos), np.array(head), np.array(peaks)


def test_noise_final_error_is_of_the_order_of_the_noise() -> None:
    start, goal = (-1.0, 1.0, 0.0), (0.0, 0.0, 0.0)
    pos, head, peaks = noisy_errors(start, goal, 5.0, range(200))
    assert np.median(pos) <= 3 * SIGMA_XY
    assert np.median(head) <= 3 * SIGMA_TH
    # Commands stay near the noise-free ones: the terminal phase does not amplify noise.
    clean = simulate_loop(TBGRobotController(5.0, 0.75, goal=goal), start, RATE)
    clean_peak = np.abs(clean.u).max(axis=0)
    assert np.all(peaks.max(axis=0) <= 1.5 * clean_peak)


def test_undeclared_noise_is_not_amplified() -> None:
    # Fed raw noisy poses, law (19) near tf turned at more than 100 rad/s (its gain grows
    # without bound). The terminal phase is always on: the commands stay near the clean
    # run's and the run still arrives to the order of the noise.
    start = (-1.0, 1.0, 0.0)
    clean = np.abs(simulate_loop(TBGRobotController(5.0, 0.75), start, RATE).u).max(axis=0)
    for seed in range(5):
        res = simulate_loop(
            TBGRobotController(5.0, 0.75), start, RATE, noise=(SIGMA_XY, SIGMA_TH), seed=seed
        )
        assert np.all(np.isfinite(res.u))
        assert np.all(np.abs(res.u).max(axis=0) <= 3.0 * clean)  # was > 100 rad/s
        e_pos, e_head = final_errors(res)
        assert e_pos <= 5 * SIGMA_XY and e_head <= 5 * SIGMA_TH


@pytest.mark.slow
@pytest.mark.parametrize("case", range(4))
def test_noise_target_on_random_starts_and_goals(case: int) -> None:
    rng = np.random.default_rng(100 + case)
    goal = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-math.pi, math.pi)])
    r, phi, psi = rng.uniform(0.3, 3.0), rng.uniform(-math.pi, math.pi), rng.uniform(-1.3, 1.3)
    local = np.array([r * math.cos(phi), r * math.sin(phi), phi + psi])
    c, s = math.cos(goal[2]), math.sin(goal[2])
    start = goal + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1], local[2]])
    limits = Limits(v_max=2.0, omega_max=4.0)
    tf = max(5.0, plan(start, goal, 0.75, v_max=2.0, omega_max=4.0).tf)
    pos, head, peaks = noisy_errors(start, goal, tf, range(200), limits)
    assert np.median(pos) <= 3 * SIGMA_XY
    assert np.median(head) <= 3 * SIGMA_TH
    assert np.all(peaks[:, 0] <= 2.0 + 1e-12) and np.all(peaks[:, 1] <= 4.0 + 1e-12)


def test_too_short_tf_is_stretched_with_a_warning_and_delay() -> None:
    start = (-1.0, 1.0, 0.0)
    limits = Limits(v_max=0.5, omega_max=1.5)
    shortest = plan(start, beta=0.75, v_max=0.5, omega_max=1.5)
    loop = TBGRobotController(2.0, 0.75, limits=limits)
    with pytest.warns(LimitWarning, match="stretched"):
        res = simulate_loop(loop, start, RATE)
    assert loop.tf == pytest.approx(shortest.tf, rel=1e-12)
    assert loop.delay == pytest.approx(shortest.tf - 2.0, rel=1e-12)
    assert res.extra["delay"] == loop.delay
    e_pos, e_head = final_errors(res)
    assert e_pos <= 1e-9 and e_head <= 1e-4
    v_peak, w_peak = np.abs(res.u).max(axis=0)
    assert v_peak <= 0.5 + 1e-12 and w_peak <= 1.5 + 1e-12
    # The binding limit is reached (within the sampling's 1%).
    binding = {"v_max": (v_peak, 0.5), "omega_max": (w_peak, 1.5)}[shortest.binding]
    assert binding[0] >= 0.99 * binding[1]


def test_a_feasible_tf_is_left_alone() -> None:
    loop = TBGRobotController(20.0, 0.75, limits=Limits(v_max=0.5, omega_max=1.5))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loop.start(0.0, (-1.0, 1.0, 0.0))
    assert loop.tf == 20.0 and loop.delay == 0.0


def test_saturation_keeps_the_curvature() -> None:
    robot = DifferentialDrive(wheel_radius=0.05, track=0.3)
    limits = Limits(v_max=0.3, omega_max=0.8, wheel_speed_max=7.0)
    for v, w in [(1.0, 0.5), (0.1, 3.0), (2.0, -2.0), (0.2, 0.1), (-1.5, 0.4)]:
        sv, sw, _ = clamp(limits, 0.05, 0.3, v, w, 0.02, 0.0, 0.0, 1.0, 1.0)
        assert sv * w == pytest.approx(v * sw, abs=1e-15)  # same curvature
        assert 0 < sv / v <= 1.0
        right, left = robot.wheel_speeds(sv, sw)
        assert abs(sv) <= 0.3 + 1e-12 and abs(sw) <= 0.8 + 1e-12
        assert max(abs(float(right)), abs(float(left))) <= 7.0 + 1e-12
    assert clamp(limits, 0.05, 0.3, 0.2, 0.1, 0.02, 0.0, 0.0, 1.0, 1.0) == (0.2, 0.1, 0)


def test_wheel_limit_needs_a_robot() -> None:
    with pytest.raises(TBGInputError, match="DifferentialDrive"):
        TBGRobotController(2.0, 0.75, limits=Limits(wheel_speed_max=5.0))
    with pytest.raises(TBGInputError, match="v_max"):
        Limits(v_max=-1.0)


def test_push_after_arrival_starts_a_new_planned_run() -> None:
    limits = Limits(v_max=1.0, omega_max=2.0)
    loop = TBGRobotController(5.0, 0.75, limits=limits, retrigger=(0.01, 0.05))
    push = (6.0, 0.2, -0.1, 0.3)
    res = simulate_loop(loop, (-1.0, 1.0, 0.0), RATE, t_end=15.0, push=push)
    assert loop.runs == 2
    before = res.pose_goal[np.searchsorted(res.t, 5.0) : np.searchsorted(res.t, 6.0)]
    assert np.abs(before).max() <= 1e-6  # held at the goal until the push
    assert loop.t0 == pytest.approx(6.0)
    # the corrective run is the shortest one within a share of each limit (room for the
    # feedback: planned at the limits themselves a physical robot falls behind)
    from tbgcontrol.robot.loop import CORRECTIVE_SHARE

    share = CORRECTIVE_SHARE
    assert 0.0 < share < 1.0
    expected = plan(
        np.array([0.2, -0.1, 0.3]), beta=0.75, v_max=1.0 * share, omega_max=2.0 * share
    ).tf
    assert expected <= loop.tf < expected + 1.0 / RATE + 1e-9
    assert round(loop.tf * RATE) == pytest.approx(loop.tf * RATE, abs=1e-9)
    e_pos, e_head = final_errors(res)
    assert e_pos <= 1e-9 and e_head <= 1e-4
    assert np.abs(res.u[:, 0]).max() <= 1.0 + 1e-12
    assert np.abs(res.u[:, 1]).max() <= 2.0 + 1e-12


def test_a_small_push_is_ignored() -> None:
    loop = TBGRobotController(5.0, 0.75, retrigger=(0.01, 0.05))
    res = simulate_loop(loop, (-1.0, 1.0, 0.0), RATE, t_end=8.0, push=(6.0, 0.005, 0.0, 0.01))
    assert loop.runs == 1
    assert np.allclose(res.u[res.t > 5.0], 0.0)
    # Without retrigger the controller only holds, however far the push.
    loop = TBGRobotController(5.0, 0.75)
    res = simulate_loop(loop, (-1.0, 1.0, 0.0), RATE, t_end=8.0, push=(6.0, 1.0, 0.0, 0.0))
    assert loop.runs == 1 and np.allclose(res.u[res.t > 5.0], 0.0)


def test_velocity_disturbance_is_rejected_by_feedback() -> None:
    h = 1.0 / RATE
    start = (-1.0, 1.0, 0.0)
    k = 1.0 / max(0.1, 2.5 * h)
    for dv, dw in [(0.01, 0.0), (0.0, 0.02), (-0.02, 0.01)]:
        # Tracking the designed run (the default): the bounded feedback (gain k) leaves the
        # along-track steady state |dv| / k; its lateral loop (ey'' + k ey' + k^2/4 ey =
        # v dw, linearised) settles at 4 |dw| v / k^2, at most that of the peak speed v.
        # Open loop would be off by about |dv| tf.
        res = simulate_loop(TBGRobotController(5.0, 0.75), start, RATE, disturbance=(dv, dw))
        e_pos, e_head = final_errors(res)
        v_peak = float(np.abs(res.u[:, 0]).max())
        assert e_pos <= 1.1 * abs(dv) / k + 4.0 * abs(dw) * v_peak / k**2 + 1e-9
        assert e_head <= 0.1
        # The re-planning law until the terminal distance (track=False): the terminal phase
        # leaves |dv| / k and a small lateral offset (tens of um here: the slip learning reads
        # part of the turn disturbance as a gain). (Law (19)'s unbounded gain left only
        # |dv| h, and blew up on a physical robot: issue 10.)
        res = simulate_loop(
            TBGRobotController(5.0, 0.75, track=False), start, RATE, disturbance=(dv, dw)
        )
        e_pos, e_head = final_errors(res)
        assert e_pos <= 1.1 * abs(dv) / k + 2e-3 * abs(dw) + 1e-9
        assert e_head <= 0.1
    rng = np.random.default_rng(0)
    res = simulate_loop(
        TBGRobotController(5.0, 0.75),
        start,
        RATE,
        disturbance=lambda t: (rng.normal(0, 0.01), rng.normal(0, 0.01)),
    )
    assert final_errors(res)[0] <= 5 * 0.01 * h


def test_simulate_loop_rejects_bad_input() -> None:
    loop = TBGRobotController(5.0, 0.75)
    with pytest.raises(TBGInputError, match="sigma_xy"):
        simulate_loop(loop, (1.0, 0.0, 0.0), RATE, noise=(-1.0, 0.0))
    with pytest.raises(TBGInputError, match="disturbance"):
        simulate_loop(loop, (1.0, 0.0, 0.0), RATE, disturbance=(math.nan, 0.0))
    with pytest.raises(TBGInputError, match="push"):
        simulate_loop(loop, (1.0, 0.0, 0.0), RATE, push=(1.0, 2.0))
    with pytest.raises(TBGInputError, match="rate"):
        simulate_loop(loop, (1.0, 0.0, 0.0), 0.0)
    with pytest.raises(TBGInputError, match="TBGRobotController"):
        simulate_loop(object(), (1.0, 0.0, 0.0), RATE)
    with pytest.raises(TBGInputError, match="filter_gain"):
        TBGRobotController(5.0, 0.75, filter_gain=0.0)
    with pytest.raises(TBGInputError, match="retrigger"):
        TBGRobotController(5.0, 0.75, retrigger=(0.0, 0.1))


def test_cli_simulate_with_noise(capsys: pytest.CaptureFixture[str]) -> None:
    from tbgcontrol.cli import main

    base = ["simulate", "--start", "-1", "1", "0", "--tf", "5", "--beta", "0.75"]
    noisy = [*base, "--rate", "50", "--noise", "0.001", "0.0087", "--seed", "3"]
    assert main(noisy) == 0
    rows = capsys.readouterr().out.strip().splitlines()
    assert rows[0] == "t,x,y,theta,v,omega"
    last = [float(c) for c in rows[-1].split(",")]
    assert last[0] == pytest.approx(5.0)
    assert math.hypot(last[1], last[2]) < 5e-3 and abs(last[3]) < 0.05
    assert main(noisy) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == rows[-1]  # seeded
    for bad in (
        [*base, "--noise", "0.001", "0.01"],  # no --rate
        [*base, "--rate", "50", "--noise", "-1", "0.01"],
        [*base, "--rate", "50", "--seed", "2"],
        [*base, "--rate", "50", "--noise", "0.001", "0.01", "--sampled-law", "naive"],
    ):
        assert main(bad) == 2
        err = capsys.readouterr().err
        assert err.startswith("tbg: error:") and err.count("\n") == 1


def test_command_is_saturated_too() -> None:
    free = TBGRobotController(1.0, 0.75)
    free.start(0.0, (1.0, 1.0, 0.0))
    capped = TBGRobotController(1.0, 0.75, limits=Limits(v_max=0.1))
    with pytest.warns(LimitWarning):
        capped.start(0.0, (1.0, 1.0, 0.0))
    v, w = free.command(0.5, (1.0, 1.0, 0.0))
    capped.clock, capped.tf = free.clock, free.tf  # the same run, as if the stretch were off
    sv, sw = capped.command(0.5, (1.0, 1.0, 0.0))
    assert abs(sv) == pytest.approx(0.1) and abs(v) > 0.1
    assert sv / v == pytest.approx(sw / w)


def test_corrective_share_is_checked_and_the_skid_steer_keeps_its_limits() -> None:
    for bad in (0.0, -0.5, 1.5, math.nan):
        with pytest.raises(TBGInputError, match="corrective_share"):
            TBGRobotController(5.0, 0.75, corrective_share=bad)
    from tbgcontrol import SkidSteerController

    skid = SkidSteerController(5.0, 0.75, robot=DifferentialDrive(0.165, 0.571))
    assert skid.inner.corrective_share == 1.0
    assert TBGRobotController(5.0, 0.75).corrective_share == 0.5


@pytest.mark.parametrize(
    "noise", [0.01, (0.01,), (0.01, 0.01, 0.01), "0.01,0.01", (math.nan, 0.01), (0.01, -1.0)]
)
def test_a_noise_that_is_not_two_deviations_is_refused(noise: object) -> None:
    with pytest.raises(TBGInputError, match=r"noise|sigma"):
        TBGRobotController(5.0, 0.75, noise=noise)  # type: ignore[arg-type]


@pytest.mark.parametrize("radius", [-0.001, math.nan, math.inf, "5 mm"])
def test_a_spot_radius_that_is_not_a_distance_is_refused(radius: object) -> None:
    with pytest.raises(TBGInputError, match="spot_radius"):
        TBGRobotController(5.0, 0.75, spot_radius=radius)  # type: ignore[arg-type]
