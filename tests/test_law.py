"""The one definition of law (19) and its fast copies: each copy cross-tested against the source
or against an independent computation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tbgcontrol import FastClock, TBGController, TimeBaseGenerator, simulate, wrap_angle
from tbgcontrol.geometry import wrap
from tbgcontrol.law import integrate_path, law19, law19_scalar, psi_of

from .conftest import angles, betas, finite, starts, tfs


@given(st.floats(-1e6, 1e6, **finite))
def test_scalar_wrap_is_wrap_angle(a: float) -> None:
    assert wrap(a) == pytest.approx(float(wrap_angle(a)), abs=1e-9)
    assert -math.pi <= wrap(a) < math.pi


def test_wrap_ties_to_minus_pi() -> None:
    assert wrap(math.pi) == -math.pi == float(wrap_angle(math.pi))
    assert wrap(-math.pi) == -math.pi


@given(starts(r_min=1e-3, b1_min=0.0), st.floats(-50.0, 0.0, **finite))
def test_law19_scalar_is_law19(q: np.ndarray, gain: float) -> None:
    v, w = law19(np.asarray(gain), q)
    vs, ws = law19_scalar(gain, float(q[0]), float(q[1]), float(q[2]))
    assert vs == pytest.approx(float(v), rel=1e-12, abs=1e-300)
    assert ws == pytest.approx(float(w), rel=1e-12, abs=1e-12)


def test_law19_edge_cases_agree() -> None:
    for q in ([0.0, 0.0, 0.7], [1.0, 0.0, math.pi / 2], [1.0, 0.0, -math.pi / 2], [0.0, 2.0, 0.0]):
        v, w = law19(np.asarray(-2.0), np.asarray(q))
        vs, ws = law19_scalar(-2.0, *q)
        assert (vs, ws) == pytest.approx((float(v), float(w)), rel=1e-12)


@given(tfs, betas)
def test_fast_clock_arrays_match_the_closed_form(tf: float, beta: float) -> None:
    tb = TimeBaseGenerator(tf, beta)
    clock = FastClock(tf, beta)
    t = np.concatenate([np.linspace(-0.1 * tf, 1.1 * tf, 501), tf * (1 - np.logspace(-12, -1, 40))])
    xi, om = clock.pair_array(t)
    xi_ref, om_ref = tb.xi_pair(t)
    np.testing.assert_allclose(xi, xi_ref, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(om, om_ref, rtol=1e-12, atol=1e-300)
    inside = (t > 0) & (t < tf)
    np.testing.assert_allclose(clock.gain_array(t[inside]), tb.gain(t[inside]), rtol=1e-11)
    scalar = np.array([clock.pair(float(a))[0] for a in t])
    np.testing.assert_allclose(scalar, xi, rtol=1e-15, atol=1e-300)


@given(angles, angles)
def test_reduced_path_matches_an_independent_integration(psi0: float, alpha0: float) -> None:
    """integrate_path against DOP853 of du/ds = u + alpha0 e^s cos(psi), in s, rtol 1e-13."""
    c = 1.0 if math.cos(psi0) > 1e-12 else -1.0
    k = alpha0 * c

    def rhs(s: float, y: np.ndarray) -> list[float]:
        return [y[0] + k * math.exp(s) * math.sqrt(max(1.0 - y[0] ** 2, 0.0))]

    s_eval = -np.concatenate([np.logspace(-8, 0, 40), np.linspace(1.5, 30.0, 30)])
    sol = solve_ivp(
        rhs,
        (0.0, -30.0),
        [math.sin(psi0)],
        method="DOP853",
        rtol=1e-13,
        atol=1e-20,
        dense_output=True,
    )
    ref = np.clip(sol.sol(s_eval)[0], -1, 1)
    path = integrate_path(psi0, alpha0)
    got = path.u_at(s_eval)
    if abs(math.cos(psi0)) > 1e-3:  # off the singular set the reference is accurate
        np.testing.assert_allclose(psi_of(got, c), psi_of(ref, c), atol=2e-8)
    np.testing.assert_allclose(got, ref, atol=2e-8)
    assert path.touched == 0  # the singular set repels: |u| never reaches 1 after t = 0


@given(starts(r_min=1e-2, r_max=30.0, b1_min=1e-3), tfs, betas)
def test_reduced_simulation_matches_the_cartesian_integration(
    q: np.ndarray, tf: float, beta: float
) -> None:
    ctrl = TBGController(tf=tf, beta=beta, b1_floor=1e-12)
    fast = simulate(ctrl, q, dt=tf / 200)
    cart = simulate(ctrl, q, dt=tf / 200, method="cartesian")
    r0 = math.hypot(q[0], q[1])
    d = fast.goal_frame() - cart.goal_frame()
    assert np.max(np.hypot(d[:, 0], d[:, 1])) <= 1e-7 * r0
    assert np.max(np.abs(d[:, 2])) <= 1e-7
    np.testing.assert_allclose(fast.u, cart.u, rtol=1e-5, atol=1e-7 * max(1.0, r0 / tf))
    # and r = r0 xi, alpha = alpha0 xi along the independent one (the design, eqs. 20-21)
    xi = ctrl.tbg.xi(cart.t)
    np.testing.assert_allclose(cart.polar().r, r0 * xi, rtol=1e-7, atol=1e-9 * r0)
