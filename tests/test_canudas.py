"""Canudas de Wit-Sordalen against its closed-loop facts: alpha0 e^-kt, a' = -gamma b1^2 a."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given

from tbgcontrol import CanudasController, TBGInputError, from_goal_frame, simulate, unicycle_rates
from tbgcontrol.analysis.startsets import circle_starts
from tbgcontrol.controllers.canudas import _bfun, circle_coordinates, circle_sign

from .conftest import goals, starts


def test_convention() -> None:
    x = np.array([1.0, 0.0, 0.0, -1.0, 0.0])
    y = np.array([0.0, -1.0, 1.0, 0.0, 0.0])
    np.testing.assert_array_equal(circle_sign(x, y), [1, 1, -1, -1, -1])
    # a = x on the x axis, for both signs of x; theta_d = 0 there
    th_d, a, _, _ = circle_coordinates(np.array([[3.0, 0.0, 0.0], [-3.0, 0.0, 0.0], [0, 0, 0]]))
    np.testing.assert_allclose(a, [3.0, -3.0, 0.0])
    np.testing.assert_allclose(th_d, 0.0)
    # arc length on the circle of radius R through the goal: (0, 2R) is half a turn, a = -pi R
    th_d, a, _, _ = circle_coordinates(np.array([[0.0, 4.0, math.pi]]))
    assert a[0] == pytest.approx(-math.pi * 2.0)
    assert th_d[0] == pytest.approx(-math.pi)
    # theta_d agrees with the TBG's 2 atan2(y, x) modulo 2 pi
    p = np.array([[-1.0, 1.0, 0.0], [2.0, -3.0, 0.0], [-4.0, -0.5, 0.0]])
    td = circle_coordinates(p)[0]
    np.testing.assert_allclose(np.cos(td), np.cos(2 * np.arctan2(p[:, 1], p[:, 0])), atol=1e-12)


def test_b_series_matches_closed_form() -> None:
    h = np.array([1e-3 * 1.0001, 2e-3, 0.3, -0.3])
    exact = (np.sin(h) * np.cos(h) - h) / np.sin(h) ** 2
    np.testing.assert_allclose(_bfun(h), exact, rtol=1e-9)
    small = np.array([1e-5, -3e-4, 9.9e-4])
    np.testing.assert_allclose(_bfun(small), -2 * small / 3, rtol=1e-6)


def _check_closed_loop(run, ctrl: CanudasController) -> None:  # type: ignore[no-untyped-def]
    q = run.goal_frame()
    _, a, alpha, h = circle_coordinates(q)
    np.testing.assert_allclose(alpha, alpha[0] * np.exp(-ctrl.k * run.t), atol=1e-8)
    b1 = np.cos(alpha) + _bfun(h) * np.sin(alpha)
    # a' = -gamma b1^2 a: the rate of a along the commanded motion, by a central difference
    # in space (a jumps where the path crosses x = 0, where both signs name the same arc)
    rate = unicycle_rates(q, run.v, run.omega)
    eps = 1e-6
    da = (circle_coordinates(q + eps * rate)[1] - circle_coordinates(q - eps * rate)[1]) / (2 * eps)
    smooth = np.abs(q[:, 0]) > 1e-3 * np.abs(a[0])
    np.testing.assert_allclose(
        da[smooth], -ctrl.gamma * b1[smooth] ** 2 * a[smooth], rtol=1e-5, atol=1e-6 * abs(a[0])
    )


@given(p=starts(r_min=0.5, r_max=20.0, b1_min=0.0), g=goals)
def test_closed_loop_facts(p: np.ndarray, g: np.ndarray) -> None:
    # stay away from the discontinuity x = 0 of the circle convention
    if abs(p[0]) < 1e-3 * np.hypot(*p[:2]):
        p = p + np.array([1e-2, 0.0, 0.0])
    ctrl = CanudasController(goal=g)
    run = simulate(ctrl, from_goal_frame(p, g), t_end=3.0, dt=1e-3)
    _check_closed_loop(run, ctrl)


@pytest.mark.parametrize("theta0", [math.pi / 2, 0.0])
def test_paper_starts_converge(theta0: float) -> None:
    ctrl = CanudasController()
    for start in circle_starts(theta0):
        run = simulate(ctrl, start, t_end=8.0, dt=2e-3)
        _check_closed_loop(run, ctrl)
        r = run.polar().r
        assert r[-1] < 1e-3 * r[0]
        # exponential, not finite-time: still away from the goal at t = 1 s
        assert r[run.t == 1.0][0] > 0.01 * r[0]


def test_single_pose_output_and_goal_rotation() -> None:
    ctrl = CanudasController()
    v, w = ctrl(0.0, (-10.0, 0.0, 0.0))
    assert type(v) is float
    assert v == pytest.approx(1.35 * 10.0)
    assert w == 0.0
    assert ctrl(0.0, (0.0, 0.0, 0.5)) == (0.0, pytest.approx(-4.6 * 0.5))


def test_bad_gains() -> None:
    with pytest.raises(TBGInputError, match="gamma"):
        CanudasController(gamma=-1)
    with pytest.raises(TBGInputError, match="k"):
        CanudasController(k=math.nan)
