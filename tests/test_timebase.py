"""The TBG against its analytic properties (eqs. 4-6) and the paper's ODE form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from scipy.special import gamma as G

from tbgcontrol import TBGInputError, TimeBaseGenerator

from .conftest import betas, tfs


@given(tf=tfs, beta=betas)
def test_gamma_is_eq6(tf: float, beta: float) -> None:
    tbg = TimeBaseGenerator(tf, beta)
    assert tbg.gamma == pytest.approx(G(1 - beta) ** 2 / (tf * G(2 - 2 * beta)), rel=1e-12)


@given(tf=tfs, beta=betas)
def test_endpoints_and_clamping(tf: float, beta: float) -> None:
    tbg = TimeBaseGenerator(tf, beta)
    assert tbg.xi(0.0) == 1.0
    assert tbg.xi(tf) == 0.0
    assert tbg.xi(-1.0) == 1.0
    assert tbg.xi(2 * tf) == 0.0
    assert tbg.xi_dot(0.0) == 0.0
    assert tbg.xi_dot(tf) == 0.0
    assert tbg.xi_dot(-tf) == 0.0
    assert tbg.xi_dot(3 * tf) == 0.0


@given(tf=tfs, beta=betas)
def test_satisfies_eq4(tf: float, beta: float) -> None:
    """d xi/dt from a central difference of the closed form equals -gamma (xi(1-xi))^beta."""
    tbg = TimeBaseGenerator(tf, beta)
    t = tf * np.linspace(0.05, 0.95, 19)
    h = 1e-6 * tf
    fd = (tbg.xi(t + h) - tbg.xi(t - h)) / (2 * h)
    xi = tbg.xi(t)
    np.testing.assert_allclose(fd, -tbg.gamma * (xi * (1 - xi)) ** beta, rtol=2e-6, atol=1e-9 / tf)
    fd2 = (tbg.xi_dot(t + h) - tbg.xi_dot(t - h)) / (2 * h)
    np.testing.assert_allclose(tbg.xi_ddot(t), fd2, rtol=1e-5, atol=1e-7 / tf**2)


@given(tf=tfs, beta=betas)
def test_monotone_and_symmetric(tf: float, beta: float) -> None:
    """xi decreases; eq. (4) is symmetric under xi -> 1 - xi, so xi(t) + xi(tf - t) = 1."""
    tbg = TimeBaseGenerator(tf, beta)
    t = np.linspace(0, tf, 401)
    assert np.all(np.diff(tbg.xi(t)) <= 0)
    np.testing.assert_allclose(tbg.xi(t) + tbg.xi(tf - t), 1.0, atol=1e-14)
    xi, om = tbg.xi_pair(t)
    np.testing.assert_allclose(xi + om, 1.0, atol=1e-15)


@given(tf=tfs, beta=betas)
def test_minimum_rate_at_half_time(tf: float, beta: float) -> None:
    tbg = TimeBaseGenerator(tf, beta)
    assert tbg.xi(tf / 2) == pytest.approx(0.5, abs=1e-14)
    assert tbg.xi_dot(tf / 2) == pytest.approx(-tbg.gamma * 4**-beta, rel=1e-12)
    t = np.linspace(0, tf, 2001)
    assert np.min(tbg.xi_dot(t)) >= -tbg.peak_rate * (1 + 1e-12)


@given(tf=tfs, beta=betas)
def test_time_at_inverts_xi(tf: float, beta: float) -> None:
    tbg = TimeBaseGenerator(tf, beta)
    xi = np.linspace(0, 1, 101)
    np.testing.assert_allclose(tbg.xi(tbg.time_at(xi)), xi, atol=1e-9)
    s = np.log(np.linspace(1e-6, 1, 50))
    np.testing.assert_allclose(np.exp(s), tbg.xi(tbg.time_at_log(s)), rtol=1e-8, atol=1e-14)


@pytest.mark.parametrize("beta", [0.25, 0.5, 0.75])
@pytest.mark.parametrize("tf", [1.0, 1.5, 2.0])
def test_ode_form_matches_closed_form_up_to_eps_shift(tf: float, beta: float) -> None:
    """Eq. (4) from xi(0) = 1 - eps is the closed form shifted by t_eps = time_at(1 - eps)."""
    tbg = TimeBaseGenerator(tf, beta)
    eps = 1e-9
    t_eps = float(tbg.time_at(1 - eps))
    # t_eps = tf I_eps(a, a) ~ tf eps^a / (a B(a, a)) for small eps
    a = 1 - beta
    assert t_eps == pytest.approx(tf * eps**a / (a * tbg.gamma * tf), rel=1e-6)
    t = np.linspace(0, 1.2 * tf, 600)
    np.testing.assert_allclose(tbg.xi_ode(t, eps), tbg.xi(t + t_eps), atol=1e-9)
    assert tbg.xi_ode(np.array([tf]), eps)[0] < 1e-6


def test_gain_near_tf_is_asymptotic_and_finite() -> None:
    tbg = TimeBaseGenerator(2.0, 0.75)
    for d in [1e-3, 1e-8, 1e-12, 1e-15]:
        t = 2.0 - d * 2.0
        g = float(tbg.gain(t))
        assert math.isfinite(g)
        assert g == pytest.approx(-1 / (0.25 * (2.0 - t)), rel=2e-3)
    assert tbg.gain(0.0) == 0.0
    assert tbg.gain(2.0) == -math.inf
    # where xi underflows the asymptotic form takes over, still finite
    steep = TimeBaseGenerator(1.0, 0.99)
    assert steep.xi(1 - 1e-9) < 1e-200
    assert math.isfinite(float(steep.gain(1 - 1e-9)))


@pytest.mark.parametrize(
    ("tf", "beta", "needle"),
    [
        (1.0, 1.5, "beta"),
        (1.0, 0.0, "beta"),
        (1.0, 1.0, "beta"),
        (0.0, 0.5, "tf"),
        (-1.0, 0.5, "tf"),
        (math.nan, 0.5, "tf"),
        (math.inf, 0.5, "tf"),
        (1.0, math.nan, "beta"),
        ("x", 0.5, "tf"),
    ],
)
def test_bad_parameters(tf: object, beta: object, needle: str) -> None:
    with pytest.raises(TBGInputError, match=needle):
        TimeBaseGenerator(tf, beta)  # type: ignore[arg-type]
    assert issubclass(TBGInputError, ValueError)


@pytest.mark.parametrize("tf", [1e-9, 0.5, 1e9])
@pytest.mark.parametrize("t", [8.98846567e307, 1.7976931348623157e308, -1.7976931348623157e308])
def test_times_near_the_float_maximum_are_the_ends(tf: float, t: float) -> None:
    # t / tf overflows there (a fuzz example: tf 0.5, t 9e307): no warning, the clip's end
    tb = TimeBaseGenerator(tf, 0.5)
    for arg in (t, np.array([t, 0.25 * tf])):
        xi = np.atleast_1d(tb.xi(arg))
        assert xi[0] == (0.0 if t > 0 else 1.0)
        assert np.atleast_1d(tb.gain(arg))[0] == (-np.inf if t > 0 else 0.0)
