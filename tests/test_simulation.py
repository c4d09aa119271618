"""Closed-loop runs of law (19) against the paper's analytic results (eqs. 23-30)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given

from tbgcontrol import (
    TBGController,
    TBGInputError,
    TimeBaseGenerator,
    from_goal_frame,
    simulate,
    wrap_angle,
)
from tbgcontrol.simulation.result import _output_times as output_times

from .conftest import betas, goals, starts, tfs


@given(p=starts(), tf=tfs, beta=betas)
def test_r_and_alpha_follow_xi(p: np.ndarray, tf: float, beta: float) -> None:
    """Eqs. (23)-(24): r = r0 xi(t), alpha = alpha0 xi(t); arrival at tf."""
    ctrl = TBGController(TimeBaseGenerator(tf, beta))
    run = simulate(ctrl, p)
    ps = run.polar()
    xi = ctrl.tbg.xi(run.t)
    r0, a0 = ps.r[0], ps.alpha[0]
    np.testing.assert_allclose(ps.r / r0, xi, atol=1e-8)
    np.testing.assert_allclose(ps.alpha, a0 * xi, atol=1e-8 * max(abs(a0), 1e-3))
    assert run.t[-1] == tf
    pos, head = run.pose_error()
    assert pos <= 1e-8 * r0
    assert head <= 1e-7


@given(p=starts(), g=goals, tf=tfs, beta=betas)
def test_any_goal_pose(p: np.ndarray, g: np.ndarray, tf: float, beta: float) -> None:
    """Start given in the goal frame, mapped to the world: arrival at the goal at tf."""
    world = from_goal_frame(p, g)
    run = simulate(TBGController(TimeBaseGenerator(tf, beta), goal=g), world)
    r0 = float(np.hypot(*p[:2]))
    pos, head = run.pose_error()
    assert pos <= 1e-8 * r0 + 1e-13 * (1 + np.abs(g[:2]).max())  # world-frame rounding
    assert head <= 1e-7
    fin = run.pose[run.t == tf][0]
    assert math.hypot(fin[0] - g[0], fin[1] - g[1]) <= 1e-8 * r0 + 1e-12
    assert abs(wrap_angle(fin[2] - g[2])) <= 1e-7


def test_equivariance_under_rigid_motion() -> None:
    """Translating and rotating start and goal together moves the trajectory the same way."""
    tbg = TimeBaseGenerator(2.0, 0.6)
    start, goal = np.array([4.0, -1.0, 2.5]), np.array([0.5, 0.7, -0.4])
    base = simulate(TBGController(tbg, goal=goal), start)
    for tx, ty, rot in [(3.0, -7.0, 0.9), (-100.0, 20.0, -2.8), (0.0, 0.0, math.pi)]:
        c, s = math.cos(rot), math.sin(rot)

        def move(
            p: np.ndarray,
            c: float = c,
            s: float = s,
            tx: float = tx,
            ty: float = ty,
            rot: float = rot,
        ) -> np.ndarray:
            return np.stack(
                [
                    c * p[..., 0] - s * p[..., 1] + tx,
                    s * p[..., 0] + c * p[..., 1] + ty,
                    p[..., 2] + rot,
                ],
                axis=-1,
            )

        moved = simulate(TBGController(tbg, goal=move(goal)), move(start))
        np.testing.assert_allclose(moved.pose, move(base.pose), atol=1e-9 * (1 + abs(tx) + abs(ty)))
        np.testing.assert_allclose(moved.u, base.u, rtol=1e-7, atol=1e-7 * np.abs(base.u).max())


@pytest.mark.parametrize("x0", [-10.0, -0.3, 2.0, 50.0])
@pytest.mark.parametrize(("tf", "beta"), [(1.0, 0.75), (3.0, 0.5), (0.5, 0.2)])
def test_straight_case(x0: float, tf: float, beta: float) -> None:
    """Section 4.1: from (x0, 0, 0), x(t) = x0 xi(t) and y = theta = 0 (eq. 27)."""
    tbg = TimeBaseGenerator(tf, beta)
    run = simulate(TBGController(tbg), (x0, 0.0, 0.0))
    np.testing.assert_allclose(run.pose[:, 0], x0 * tbg.xi(run.t), atol=1e-9 * abs(x0))
    assert np.all(run.pose[:, 1:] == 0.0)
    np.testing.assert_allclose(run.v, x0 * tbg.xi_dot(run.t), rtol=1e-8, atol=1e-9 * abs(x0) / tf)


@pytest.mark.parametrize(
    "start",
    [
        (math.sqrt(50), math.sqrt(50), math.pi / 2),
        (-math.sqrt(50), -math.sqrt(50), math.pi / 2),
        (3.0, 1.0, 2 * math.atan2(1.0, 3.0)),
        (-2.0, 5.0, 2 * math.atan2(5.0, -2.0)),
    ],
)
def test_circle_case(start: tuple[float, float, float]) -> None:
    """Section 4.2: alpha0 = 0 keeps the robot on the circle through the goal, b2 = -1/R0."""
    x0, y0, _ = start
    r_circle = (x0**2 + y0**2) / (2 * y0)
    run = simulate(TBGController(TimeBaseGenerator(1.0, 0.75)), start)
    ps = run.polar()
    assert abs(ps.alpha[0]) < 1e-12
    dist = np.hypot(run.pose[:, 0], run.pose[:, 1] - r_circle)
    np.testing.assert_allclose(dist, abs(r_circle), rtol=1e-9)
    # b2 = 2 (y cos th - x sin th) / r^2 is a ratio of vanishing quantities: measured from
    # the pose it keeps 1e-7 while r > 1e-3 r0 (heading resolved to ~1e-14 rad).
    inside = ps.r > 1e-3 * ps.r[0]
    np.testing.assert_allclose(ps.b2[inside], -1 / r_circle, rtol=1e-7)
    assert np.all(np.sign(run.v[1:-1]) == np.sign(run.v[len(run.v) // 2]))


def test_nonholonomic_constraint_along_the_path() -> None:
    """Eq. (3) on the integrated path itself, by central differences of the positions."""
    tbg = TimeBaseGenerator(1.0, 0.75)
    run = simulate(TBGController(tbg), (3.0, -4.0, 1.0), dt=1e-4)
    x, y, th = run.pose.T
    dt = np.diff(run.t)[0]
    xd = (x[2:] - x[:-2]) / (2 * dt)
    yd = (y[2:] - y[:-2]) / (2 * dt)
    res = xd * np.sin(th[1:-1]) - yd * np.cos(th[1:-1])
    assert np.max(np.abs(res)) < 1e-5 * np.max(np.abs(run.v))
    # and the speed along the heading matches the command
    along = xd * np.cos(th[1:-1]) + yd * np.sin(th[1:-1])
    np.testing.assert_allclose(along, run.v[1:-1], atol=1e-5 * np.max(np.abs(run.v)))


def test_output_rows() -> None:
    t = output_times(2.5, 0.3, tf=1.0)
    assert t[0] == 0.0 and t[-1] == 2.5
    assert 1.0 in t
    assert np.all(np.diff(t) > 0)
    assert output_times(1.0, 1e-3, 1.0).size == 1001
    tbg = TimeBaseGenerator(1.0, 0.5)
    run = simulate(TBGController(tbg), (1.0, 1.0, 0.0), t_end=1.7, dt=0.25)
    assert list(run.t) == [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.7]
    np.testing.assert_array_equal(run.pose[-1], run.pose[4])
    assert np.all(run.u[4:] == 0.0)


def test_theta_is_unwrapped() -> None:
    run = simulate(TBGController(TimeBaseGenerator(1.0, 0.5), goal=(0, 0, 3.0)), (1.0, 1.0, -3.0))
    assert np.max(np.abs(np.diff(run.pose[:, 2]))) < 0.5
    assert abs(wrap_angle(run.pose[-1, 2] - 3.0)) < 1e-7


def test_outputs(tmp_path) -> None:  # type: ignore[no-untyped-def]
    run = simulate(TBGController(TimeBaseGenerator(1.0, 0.75)), (3.0, 4.0, 2.0), dt=0.1)
    text = run.to_csv(tmp_path / "a.csv")
    assert text.splitlines()[0] == "t,x,y,theta,v,omega"
    assert (tmp_path / "a.csv").read_text() == text
    data = np.loadtxt(tmp_path / "a.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data, run.table())
    import json

    doc = json.loads(run.to_json(tmp_path / "a.json"))
    assert doc["params"]["tf"] == 1.0 and doc["params"]["beta"] == 0.75
    assert doc["t"] == list(run.t)
    run.plot(tmp_path / "a.png")
    assert (tmp_path / "a.png").read_bytes()[:4] == b"\x89PNG"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_simulate_checks_its_input() -> None:
    ctrl = TBGController(TimeBaseGenerator(1.0, 0.5))
    with pytest.raises(TBGInputError, match="start"):
        simulate(ctrl, (math.nan, 0, 0))
    with pytest.raises(TBGInputError, match="dt"):
        simulate(ctrl, (1, 0, 0), dt=0.0)
    with pytest.raises(TBGInputError, match="t_end"):
        simulate(ctrl, (1, 0, 0), t_end=-1.0)
    with pytest.raises(TBGInputError, match="controller"):
        simulate(lambda t, p: (0, 0), (1, 0, 0))  # type: ignore[arg-type]


def test_sampled_run_uses_the_controllers_own_sample_command() -> None:
    """simulate(rate=...) holds what the controller's sample_command says (docking here: its
    deadband rule), and takes a multi-phase controller's tf as the default t_end."""
    from tbgcontrol import DockingController

    v_min = 0.05
    dock = DockingController(goal=(1.0, 0.5, 0.2), tf=8.0, beta=0.75, approach=0.3, v_min=v_min)
    run = simulate(dock, (-2.0, 1.0, 0.3), rate=20.0)
    assert "own sampled law" in run.method and run.controller is dock
    assert run.t[-1] == 8.0
    v = np.abs(run.u[:-1, 0])
    assert not np.any((v > 0.0) & (v < v_min * (1 - 1e-12)))  # never inside the deadband
    pos, head = run.pose_error()
    assert pos < 1e-6 and head < 1e-5
