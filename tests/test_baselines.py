"""Aicardi, polar (Astolfi) and Samson laws against their own analytic facts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given

from tbgcontrol import (
    CONTROLLERS,
    AicardiController,
    PolarController,
    SamsonController,
    TBGInputError,
    from_goal_frame,
    make_controller,
    simulate,
    unicycle_rates,
    wrap_angle,
)
from tbgcontrol.analysis.startsets import standard_starts

from .conftest import goals, starts


@given(p=starts(r_min=0.5, r_max=20.0, b1_min=0.0), g=goals)
def test_aicardi_distance_rate(p: np.ndarray, g: np.ndarray) -> None:
    """e' = -gamma cos(alpha)^2 e along the run (the law's Lyapunov design)."""
    ctrl = AicardiController(goal=g)
    run = simulate(ctrl, from_goal_frame(p, g), t_end=3.0, dt=1e-2)
    q = run.goal_frame()
    e = np.hypot(q[:, 0], q[:, 1])
    alpha = wrap_angle(np.arctan2(-q[:, 1], -q[:, 0]) - q[:, 2])
    rate = unicycle_rates(q, run.v, run.omega)
    de = (q[:, 0] * rate[:, 0] + q[:, 1] * rate[:, 1]) / np.where(e > 0, e, 1.0)
    live = e > 1e-9 * e[0]
    np.testing.assert_allclose(
        de[live], -ctrl.gamma * np.cos(alpha[live]) ** 2 * e[live], rtol=1e-9, atol=1e-12 * e[0]
    )
    assert np.all(np.diff(e) <= 1e-12 * e[0])


def test_aicardi_at_goal_position_turns_in_place() -> None:
    ctrl = AicardiController()
    v, w = ctrl(0.0, (0.0, 0.0, 0.4))
    assert v == 0.0
    assert math.isfinite(w)


@pytest.mark.parametrize("reverse", ["never", "auto"])
def test_polar_converges_for_stable_gains(reverse: str) -> None:
    """Local convergence: small starts around the goal reach it exponentially."""
    for start in [(0.3, 0.2, 0.1), (-0.2, 0.1, -0.3), (0.1, -0.3, 0.5), (-0.4, 0.0, 0.0)]:
        ctrl = PolarController(reverse=reverse)
        run = simulate(ctrl, start, t_end=10.0, dt=1e-2)
        pos, head = run.pose_error()
        assert pos < 1e-8
        assert head < 1e-7


def test_polar_reverse_drives_backwards_when_goal_behind() -> None:
    ctrl = PolarController(reverse="auto")
    run = simulate(ctrl, (5.0, 0.0, 0.0), t_end=10.0)  # facing away: goal behind
    assert ctrl.direction == -1.0
    assert np.all(run.v[:-1] <= 0.0)
    assert run.pose_error()[0] < 1e-6
    fwd = PolarController(reverse="auto")
    simulate(fwd, (-5.0, 0.0, 0.0), t_end=1.0)
    assert fwd.direction == 1.0


@pytest.mark.parametrize(
    ("k_rho", "k_alpha", "k_beta"), [(-1.0, 8.0, -3.0), (3.0, 8.0, 1.0), (3.0, 2.0, -3.0)]
)
def test_polar_rejects_unstable_gains(k_rho: float, k_alpha: float, k_beta: float) -> None:
    with pytest.raises(TBGInputError, match="k_rho > 0, k_beta < 0"):
        PolarController(k_rho=k_rho, k_alpha=k_alpha, k_beta=k_beta)
    with pytest.raises(TBGInputError, match="reverse"):
        PolarController(reverse="sometimes")


@given(p=starts(r_min=0.2, r_max=10.0, b1_min=0.0), g=goals)
def test_samson_lyapunov_never_increases(p: np.ndarray, g: np.ndarray) -> None:
    p = p.copy()
    p[2] = wrap_angle(p[2])
    ctrl = SamsonController(goal=g)
    run = simulate(ctrl, from_goal_frame(p, g), t_end=15.0, dt=1e-2)
    V = ctrl.lyapunov(run.t, run.goal_frame())
    assert np.all(np.diff(V) <= 1e-9 * V[0])
    assert V[-1] < V[0]


def test_samson_lyapunov_derivative_formula() -> None:
    """V' = -2 r1 x^2 - 2 r2 z^2 (body-frame x), by a central difference in time."""
    ctrl = SamsonController()
    run = simulate(ctrl, (2.0, -1.0, 0.7), t_end=5.0, dt=1e-3)
    V = ctrl.lyapunov(run.t, run.goal_frame())
    dV = (V[2:] - V[:-2]) / (2e-3)
    q = run.goal_frame()[1:-1]
    bx = q[:, 0] * np.cos(q[:, 2]) + q[:, 1] * np.sin(q[:, 2])
    by = -q[:, 0] * np.sin(q[:, 2]) + q[:, 1] * np.cos(q[:, 2])
    z = q[:, 2] + by * np.sin(run.t[1:-1])
    np.testing.assert_allclose(dV, -2 * 0.5 * bx**2 - 2 * 1.0 * z**2, atol=1e-4 * V[0])


@pytest.mark.parametrize("name", ["canudas", "aicardi", "polar", "samson", "tbg"])
def test_time_scaling_is_exact(name: str) -> None:
    """controller.scaled(c) runs the same path c times faster: pose_c(t) = pose(c t)."""
    from tbgcontrol import TBGController, TimeBaseGenerator

    ctrl = TBGController(TimeBaseGenerator(2.0, 0.6)) if name == "tbg" else make_controller(name)
    start = (3.0, -2.0, 0.4)
    c = 2.5
    base = simulate(ctrl, start, t_end=4.0, dt=0.01)
    fast = simulate(ctrl.scaled(c), start, t_eval=base.t / c)
    np.testing.assert_allclose(fast.pose, base.pose, atol=1e-7)
    np.testing.assert_allclose(fast.v, c * base.v, atol=1e-6 * np.abs(base.v).max())


def _reach_goal(every: int) -> None:
    tol = {"canudas": 1e-4, "aicardi": 1e-6, "polar": 1e-6}
    for name, bound in tol.items():
        ctrl = make_controller(name)
        for s in standard_starts()[::every]:
            run = simulate(ctrl, s, t_end=20.0, dt=0.1)
            assert run.pose_error()[0] < bound * 10, (name, s)
    assert set(CONTROLLERS) >= {"tbg", "canudas", "aicardi", "polar", "samson"}


@pytest.mark.slow
def test_laws_reach_the_goal_from_part_of_the_standard_set() -> None:
    """Every 13th standard start, goal at the origin: each asymptotic law gets close in 20 s
    (all of them: the slow test below)."""
    _reach_goal(13)


@pytest.mark.slow
def test_every_law_reaches_the_goal_from_the_standard_set() -> None:
    """All 64 standard starts."""
    _reach_goal(1)
