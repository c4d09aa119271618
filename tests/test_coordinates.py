"""Coordinates (eqs. 7-18) and the robot models."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tbgcontrol import (
    DifferentialDrive,
    TBGInputError,
    from_goal_frame,
    polar_state,
    to_goal_frame,
    unicycle_rates,
    wrap_angle,
)
from tbgcontrol.geometry import relative_heading

from .conftest import angles, finite, goals, starts


def test_wrap_range_and_tie() -> None:
    a = np.linspace(-20, 20, 10001)
    w = wrap_angle(a)
    assert np.all(w >= -math.pi)
    assert np.all(w < math.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    assert wrap_angle(math.pi) == -math.pi
    assert wrap_angle(-math.pi) == -math.pi
    assert wrap_angle(math.pi - 1e-15) == pytest.approx(-math.pi)
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)


@given(p=starts(r_min=0.01, b1_min=0.0))
def test_jacobian_matches_b1_b2(p: np.ndarray) -> None:
    """dr/dt = b1 v and dalpha/dt = b2 v + omega (eqs. 15-18), by finite differences."""
    v, w, h = 0.7, -0.3, 1e-7
    rate = unicycle_rates(p, v, w)
    ps0 = polar_state(p - h * rate)
    ps1 = polar_state(p + h * rate)
    ps = polar_state(p)
    assert (ps1.r - ps0.r) / (2 * h) == pytest.approx(ps.b1 * v, abs=1e-5 * (1 + abs(v)))
    da = wrap_angle(ps1.alpha - ps0.alpha) / (2 * h)
    assert da == pytest.approx(ps.b2 * v + w, rel=1e-4, abs=1e-4)
    assert ps.b1 == pytest.approx(math.cos(relative_heading(p)), abs=1e-12)


def test_polar_state_at_goal_and_vectorized() -> None:
    ps = polar_state([0.0, 0.0, 2.5])
    assert ps.r == 0 and ps.alpha == pytest.approx(2.5) and ps.b1 == 0 and ps.b2 == 0
    batch = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, math.pi]])
    ps = polar_state(batch)
    assert ps.r.shape == (3,)
    np.testing.assert_allclose(ps.theta_d, [0.0, math.pi, 2 * math.pi])
    np.testing.assert_allclose(ps.alpha, [0.0, -math.pi, -math.pi])
    single = [polar_state(row) for row in batch]
    np.testing.assert_allclose(ps.b2, [s.b2 for s in single])


@given(p=starts(b1_min=0.0), g=goals)
def test_goal_frame_round_trip(p: np.ndarray, g: np.ndarray) -> None:
    q = to_goal_frame(p, g)
    np.testing.assert_allclose(from_goal_frame(q, g), p, atol=1e-12)
    assert np.hypot(*q[:2]) == pytest.approx(np.hypot(p[0] - g[0], p[1] - g[1]), rel=1e-12)
    np.testing.assert_allclose(to_goal_frame(g, g), 0.0, atol=1e-12)


@pytest.mark.parametrize(
    "bad", [[1.0, 2.0], [[1.0, 2.0]], [1.0, math.nan, 0.0], [math.inf, 0, 0], "abc", 3.0]
)
def test_bad_poses(bad: object) -> None:
    with pytest.raises(TBGInputError):
        polar_state(bad)  # type: ignore[arg-type]


@given(
    v=st.floats(-5, 5, **finite),
    w=st.floats(-5, 5, **finite),
    radius=st.floats(0.01, 1, **finite),
    track=st.floats(0.05, 2, **finite),
)
def test_wheel_map_round_trip(v: float, w: float, radius: float, track: float) -> None:
    robot = DifferentialDrive(radius, track)
    right, left = robot.wheel_speeds(v, w)
    assert isinstance(right, float)
    v2, w2 = robot.body_velocity(right, left)
    assert v2 == pytest.approx(v, abs=1e-12)
    assert w2 == pytest.approx(w, abs=1e-12)
    # rim speeds differ by omega * track
    assert (right - left) * radius == pytest.approx(w * track, abs=1e-12)


def test_wheel_map_vectorized_and_checked() -> None:
    robot = DifferentialDrive(0.1, 0.5)
    right, left = robot.wheel_speeds(np.array([1.0, 0.0]), np.array([0.0, 2.0]))
    np.testing.assert_allclose(right, [10.0, 5.0])
    np.testing.assert_allclose(left, [10.0, -5.0])
    with pytest.raises(TBGInputError, match="track"):
        DifferentialDrive(0.1, 0.0)
    with pytest.raises(TBGInputError, match="wheel_radius"):
        DifferentialDrive(math.nan, 0.3)


@given(th=angles)
def test_unicycle_rolls_without_slipping(th: float) -> None:
    rate = unicycle_rates([0.0, 0.0, th], 2.0, 1.0)
    assert rate[0] * math.sin(th) - rate[1] * math.cos(th) == pytest.approx(0.0, abs=1e-15)
