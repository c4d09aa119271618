"""The robot-loop API, the fast clock and the sampled-data TBG law."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tbgcontrol import (
    DifferentialDrive,
    TBGController,
    TBGInputError,
    TBGRobotController,
    TimeBaseGenerator,
    from_goal_frame,
    simulate,
    wrap_angle,
)
from tbgcontrol.clock import FastClock
from tbgcontrol.plant import arc

from .conftest import betas, finite, goals, starts, tfs


@given(tf=tfs, beta=st.floats(0.02, 0.98, **finite))
def test_fast_clock_matches_closed_form(tf: float, beta: float) -> None:
    clock = FastClock(tf, beta)
    tbg = TimeBaseGenerator(tf, beta)
    t = np.concatenate(
        [
            np.linspace(0, tf, 301),
            tf * np.logspace(-12, -1, 40),
            tf * (1 - np.logspace(-12, -1, 40)),
        ]
    )
    xi, om = tbg.xi_pair(t)
    g = tbg.gain(t)
    for k, tk in enumerate(t):
        fx, fo = clock.pair(float(tk))
        if xi[k] > 1e-290:
            assert fx == pytest.approx(xi[k], rel=1e-12)
        if om[k] > 1e-290:
            assert fo == pytest.approx(om[k], rel=1e-12)
        if np.isfinite(g[k]) and g[k] != 0 and xi[k] > 1e-290 and om[k] > 1e-290:
            assert clock.gain(float(tk)) == pytest.approx(g[k], rel=1e-12)


@given(p=starts(b1_min=0.0), g=goals, tf=tfs, beta=betas, t=st.floats(0, 1, **finite))
def test_command_equals_the_array_law(p, g, tf, beta, t) -> None:  # type: ignore[no-untyped-def]
    world = from_goal_frame(p, g)
    loop = TBGRobotController(tf, beta, goal=g)
    loop.start(0.0, world)
    ref = TBGController(TimeBaseGenerator(tf, beta), goal=g)
    v, w = loop.command(t * tf, world)
    assert type(v) is float and type(w) is float
    rv, rw = ref(t * tf, world)
    assert v == pytest.approx(rv, rel=1e-9, abs=1e-12 * (1 + abs(rv)))
    assert w == pytest.approx(rw, rel=1e-9, abs=1e-12 * (1 + abs(rw)))


def test_loop_api() -> None:
    robot = DifferentialDrive(0.05, 0.3)
    loop = TBGRobotController(2.0, 0.75, goal=(1.0, 0.0, 0.0), robot=robot)
    with pytest.raises(TBGInputError, match="start"):
        loop.command(0.1, (0.0, 0.0, 0.0))
    loop.start(10.0, (3.0, 2.0, 1.0))  # the clock starts at t0 = 10 s
    assert loop.r0 == pytest.approx(math.hypot(2.0, 2.0))
    assert not loop.finished(11.0)
    assert loop.finished(12.0)
    assert loop.command(10.0, (3.0, 2.0, 1.0)) == (0.0, 0.0)
    assert loop.command(12.5, (3.0, 2.0, 1.0)) == (0.0, 0.0)
    v, w = loop.command(11.0, (3.0, 2.0, 1.0))
    right, left = loop.wheel_speeds(11.0, (3.0, 2.0, 1.0))
    assert type(right) is float
    assert right == pytest.approx((v + 0.15 * w) / 0.05)
    assert left == pytest.approx((v - 0.15 * w) / 0.05)
    with pytest.raises(TBGInputError, match="finite"):
        loop.command(11.0, (math.nan, 0.0, 0.0))
    with pytest.raises(TBGInputError, match="beta"):
        TBGRobotController(1.0, 1.2)
    with pytest.raises(TBGInputError, match="robot"):
        TBGRobotController(1.0, 0.5).wheel_speeds(0.0, (0.0, 0.0, 0.0))


def _sampled_errors(start: np.ndarray, tf: float, beta: float, per_tf: int) -> tuple[float, float]:
    run = simulate(TBGController(TimeBaseGenerator(tf, beta)), start, rate=per_tf / tf)
    r0 = float(np.hypot(*start[:2]))
    pos, head = run.pose_error(int(np.flatnonzero(np.isclose(run.t, tf))[0]))
    return pos / r0, head


@pytest.mark.parametrize("beta", [0.25, 0.5, 0.75])
def test_sampled_law_targets_on_random_starts(beta: float) -> None:
    """200 random starts with |b1| >= 0.05: the issue's accuracy targets at 50, 20, 10 per tf."""
    rng = np.random.default_rng(11)
    tested = 0
    worst = {50: [0.0, 0.0], 20: [0.0, 0.0], 10: [0.0, 0.0]}
    while tested < 200:
        r0, phi, psi = (
            rng.uniform(0.1, 20),
            rng.uniform(-math.pi, math.pi),
            rng.uniform(-math.pi, math.pi),
        )
        if abs(math.cos(psi)) < 0.05:
            continue
        start = np.array([r0 * math.cos(phi), r0 * math.sin(phi), phi + psi])
        tested += 1
        for per_tf in worst:
            pos, head = _sampled_errors(start, 2.0, beta, per_tf)
            worst[per_tf] = [max(worst[per_tf][0], pos), max(worst[per_tf][1], head)]
    assert worst[50][0] <= 1e-9 and worst[50][1] <= 1e-4
    assert worst[20][1] <= 1e-3
    assert worst[10][0] <= 1e-6 and worst[10][1] <= 1e-2  # bounded (documented: exact too)


def test_sampled_law_is_exact_at_the_samples() -> None:
    tbg = TimeBaseGenerator(1.0, 0.6)
    run = simulate(TBGController(tbg), (4.0, -3.0, 2.5), rate=25.0)
    ps = run.polar()
    xi = tbg.xi(run.t)
    r0, a0 = ps.r[0], ps.alpha[0]
    np.testing.assert_allclose(ps.r, r0 * xi, atol=1e-10 * r0)
    inner = run.t < 1.0 - 2 / 25 + 1e-9  # the sample before last aims at alpha = 0
    np.testing.assert_allclose(ps.alpha[inner], a0 * xi[inner], atol=1e-10)
    assert run.pose_error(int(np.flatnonzero(run.t == 1.0)[0]))[1] < 1e-10


def test_naive_sampled_law_misses_the_heading() -> None:
    """The problem the sampled-data law solves: holding (19) at 50 samples per tf."""
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(30):
        r0, phi, psi = rng.uniform(1, 10), rng.uniform(-3, 3), rng.uniform(-1.3, 1.3)
        start = np.array([r0 * math.cos(phi), r0 * math.sin(phi), phi + psi])
        run = simulate(
            TBGController(TimeBaseGenerator(5.0, 0.75)), start, rate=10.0, sampled_law="naive"
        )
        worst = max(worst, run.pose_error()[1])
    assert worst > 0.1


def test_sampled_rows_and_goal() -> None:
    g = (1.0, -2.0, 0.7)
    run = simulate(
        TBGController(TimeBaseGenerator(1.0, 0.75), goal=g),
        (3.0, 1.0, -1.0),
        rate=8.0,
        t_end=1.5,
        dt=0.1,
    )
    assert run.t[0] == 0.0 and run.t[-1] == 1.5
    assert 1.0 in run.t and 0.125 in run.t and 0.1 in run.t
    k = int(np.flatnonzero(run.t == 1.0)[0])
    assert math.hypot(run.pose[k, 0] - 1.0, run.pose[k, 1] + 2.0) < 1e-12
    assert abs(wrap_angle(run.pose[k, 2] - 0.7)) < 1e-9
    assert np.all(run.u[k:] == 0.0)
    # between samples the command is held and the plant moves on the exact arc
    x, y, th = arc(3.0, 1.0, -1.0, run.u[0, 0], run.u[0, 1], 0.1)
    np.testing.assert_allclose(run.pose[1], [x, y, th], atol=1e-12)


def test_sampled_other_laws_and_bad_input() -> None:
    from tbgcontrol import PolarController

    run = simulate(PolarController(), (2.0, 1.0, 0.0), t_end=5.0, rate=50.0)
    assert run.pose_error()[0] < 0.05
    with pytest.raises(TBGInputError, match="naive"):
        simulate(PolarController(), (2.0, 1.0, 0.0), t_end=5.0, rate=50.0, sampled_law="exact")
    with pytest.raises(TBGInputError, match="rate"):
        simulate(TBGController(TimeBaseGenerator(1.0, 0.5)), (1, 1, 0), rate=0.0)
    with pytest.raises(TBGInputError, match="needs rate"):
        simulate(TBGController(TimeBaseGenerator(1.0, 0.5)), (1, 1, 0), sampled_law="naive")
