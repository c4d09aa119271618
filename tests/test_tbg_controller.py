"""Law (19) and its edge cases: every command finite, each choice as documented."""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest
from hypothesis import given

from tbgcontrol import (
    CONTROLLERS,
    SingularPoseWarning,
    TBGController,
    TBGInputError,
    TimeBaseGenerator,
    make_controller,
    polar_state,
    simulate,
)

from .conftest import starts

TBG = TimeBaseGenerator(1.0, 0.75)


@given(p=starts(b1_min=0.0))
def test_law_gives_r_and_alpha_rates(p: np.ndarray) -> None:
    """Under (19), dr/dt = r xi'/xi, dalpha/dt = alpha xi'/xi (eqs. 20-21) where |b1| >= floor."""
    ctrl = TBGController(TBG)
    t = 0.37
    v, w = ctrl(t, p)
    ps = polar_state(p)
    g = float(TBG.gain(t))
    if abs(ps.b1) >= ctrl.b1_floor:
        assert ps.b1 * v == pytest.approx(ps.r * g, rel=1e-9)
    assert ps.b2 * v + w == pytest.approx(ps.alpha * g, rel=1e-7, abs=1e-9 * abs(g))


def test_single_pose_gives_floats_batch_gives_arrays() -> None:
    ctrl = TBGController(TBG)
    v, w = ctrl(0.5, [1.0, 2.0, 0.3])
    assert type(v) is float and type(w) is float
    batch = np.array([[1.0, 2.0, 0.3], [-3.0, 0.5, 2.0], [0.0, 0.0, 1.0]])
    vb, wb = ctrl(0.5, batch)
    assert vb.shape == (3,) and wb.shape == (3,)
    assert vb[0] == pytest.approx(v) and wb[0] == pytest.approx(w)
    vt, _ = ctrl(np.array([0.1, 0.5, 0.9]), batch)
    assert vt[1] == pytest.approx(vb[1])


def test_after_tf_and_at_goal_the_command_is_zero() -> None:
    ctrl = TBGController(TBG, goal=(1.0, -2.0, 0.5))
    assert ctrl(1.0, [3.0, 4.0, 1.0]) == (0.0, 0.0)
    assert ctrl(7.0, [3.0, 4.0, 1.0]) == (0.0, 0.0)
    assert ctrl(0.0, [3.0, 4.0, 1.0]) == (0.0, 0.0)
    assert ctrl(0.5, [1.0, -2.0, 0.5]) == (0.0, 0.0)
    assert ctrl(0.5, [1.0, -2.0, 0.5 + 2 * math.pi]) == (0.0, 0.0)


def test_rotation_in_place_at_goal_position() -> None:
    ctrl = TBGController(TimeBaseGenerator(2.0, 0.5), goal=(1.0, 1.0, 0.3))
    v, w = ctrl(0.7, [1.0, 1.0, 2.3])
    assert v == 0.0
    assert w == pytest.approx(2.0 * float(ctrl.tbg.gain(0.7)))
    run = simulate(ctrl, (1.0, 1.0, 2.3))
    np.testing.assert_allclose(run.pose[:, :2], 1.0, atol=1e-15)
    np.testing.assert_allclose(run.pose[:, 2] - 0.3, 2.0 * ctrl.tbg.xi(run.t), atol=1e-9)
    assert run.pose_error()[1] < 1e-7


@pytest.mark.parametrize("beta", [0.25, 0.5, 0.75])
@pytest.mark.parametrize(
    "start", [(10.0, 0.0, math.pi / 2), (0.0, 10.0, 0.0), (-3.0, 0.0, -math.pi / 2)]
)
def test_exactly_singular_start_is_bounded_and_arrives(
    start: tuple[float, ...], beta: float
) -> None:
    tbg = TimeBaseGenerator(1.0, beta)
    ctrl = TBGController(tbg)
    assert abs(polar_state(start).b1) < 1e-12
    for t in [0.0, 1e-6, 0.3, 0.999999]:
        # a one-pose call at b1 = 0 with the law active says that it is the floor's command
        with pytest.warns(SingularPoseWarning) if t > 0 else contextlib.nullcontext():
            v, w = ctrl(t, start)
        assert math.isfinite(v) and math.isfinite(w)
        r0 = math.hypot(*start[:2])
        assert abs(v) <= r0 * abs(float(tbg.gain(t))) / ctrl.b1_floor * (1 + 1e-12)
    run = simulate(ctrl, start)
    r0 = math.hypot(*start[:2])
    pos, head = run.pose_error()
    assert pos <= 1e-8 * r0 and head <= 1e-7
    assert np.all(np.isfinite(run.u))
    # the tie goes forward (v > 0), as the nearby forward-side start does, on the same path
    assert np.all(run.v[1:-1] > 0)
    x, y, th = start
    nudge = 1e-7 * r0
    phi = math.atan2(y, x)
    near = (x - nudge * math.sin(phi - th + phi), y, th)  # any small nudge to b1 < 0
    near_ps = polar_state(near)
    if near_ps.b1 >= 0:
        near = (x + nudge * math.sin(phi - th + phi), y, th)
    other = simulate(ctrl, near)
    assert np.max(np.abs(other.pose - run.pose)) < 1e-4 * r0
    # r / xi stays constant to b1_floor^2/2 after leaving the singular set
    ps = run.polar()
    np.testing.assert_allclose(ps.r / r0, tbg.xi(run.t), atol=1e-8)


def test_discontinuity_alpha_pi_is_resolved_to_minus_pi() -> None:
    ctrl = TBGController(TBG)
    s = math.sqrt(50.0)
    start = (-s, s, math.pi / 2)
    assert polar_state(start).alpha == -math.pi
    # a start one rounding away is resolved the same way
    assert polar_state((-s, s, math.pi / 2 + 1e-15)).alpha == pytest.approx(-math.pi)
    v1, w1 = ctrl(0.4, start)
    v2, w2 = ctrl(0.4, (-s, s, math.pi / 2 + 1e-15))
    assert v1 == pytest.approx(v2, rel=1e-9) and w1 == pytest.approx(w2, rel=1e-9)
    run = simulate(ctrl, start)
    np.testing.assert_allclose(run.polar().alpha, -math.pi * TBG.xi(run.t), atol=1e-8)
    assert run.pose_error()[0] < 1e-8 * 10 and run.pose_error()[1] < 1e-7


def test_near_tf_no_zero_over_zero() -> None:
    ctrl = TBGController(TimeBaseGenerator(1.0, 0.25))
    for t in [1 - 1e-6, 1 - 1e-12, 1 - 2e-16, np.nextafter(1.0, 0.0)]:
        for pose in [
            (1e-30, 1e-31, 1e-30),
            (2.0, 1.0, 0.5),
            (1e-300, 0.0, 1e-300),
            (0.0, 0.0, 0.0),
        ]:
            v, w = ctrl(t, pose)
            assert math.isfinite(v) and math.isfinite(w), (t, pose)
    steep = TBGController(TimeBaseGenerator(1.0, 0.99))
    v, w = steep(1 - 1e-9, (1e-5, 1e-6, 1e-5))
    assert math.isfinite(v) and math.isfinite(w)


def test_bad_inputs() -> None:
    ctrl = TBGController(TBG)
    with pytest.raises(TBGInputError, match="nan"):
        ctrl(0.5, [math.nan, 0.0, 0.0])
    with pytest.raises(TBGInputError, match="shape"):
        ctrl(0.5, [[1.0, 2.0]])
    with pytest.raises(TBGInputError, match="t must be finite"):
        ctrl(math.nan, [1.0, 0.0, 0.0])
    with pytest.raises(TBGInputError, match="goal"):
        TBGController(TBG, goal=(0.0, math.inf, 0.0))
    with pytest.raises(TBGInputError, match="unknown controller 'nope'"):
        make_controller("nope")
    with pytest.raises(TBGInputError, match="bad parameters"):
        make_controller("tbg", tbg=TBG, bogus=1)
    with pytest.raises(TypeError):
        TBGController(0.5)  # type: ignore[arg-type]


def test_registry_builds_the_tbg_law() -> None:
    ctrl = make_controller("tbg", tbg=TBG, goal=(1, 2, 3))
    assert isinstance(ctrl, TBGController)
    assert make_controller(ctrl) is ctrl
    text = repr(ctrl)
    assert text.startswith("TBGController(goal=(1.0, 2.0, 3.0), ")
    assert f"tf={TBG.tf!r}" in text and f"beta={TBG.beta!r}" in text


def test_registry_builds_the_tbg_law_from_tf_and_beta() -> None:
    """make_controller("tbg", tf=..., beta=...) works like every other name (no special case)."""
    ctrl = make_controller("tbg", tf=2.0, beta=0.75, goal=(1, 2, 0.5))
    assert isinstance(ctrl, TBGController)
    assert (ctrl.tbg.tf, ctrl.tbg.beta) == (2.0, 0.75)
    with pytest.raises(TBGInputError, match="tf and beta"):
        make_controller("tbg", tf=2.0)
    with pytest.raises(TBGInputError, match="not both"):
        make_controller("tbg", tbg=TBG, tf=2.0, beta=0.5)


def test_every_registered_name_builds_and_follows_the_protocol() -> None:
    """Every law in the registry: start, one-pose call, command, sample_command, finished."""
    for name in CONTROLLERS:
        kw = {"tf": 2.0, "beta": 0.75} if name in ("tbg", "tbg-robot", "dock") else {}
        ctrl = make_controller(name, goal=(1.0, 2.0, 0.5), **kw)
        ctrl.start(0.0, (4.0, -1.0, 2.0))
        v, w = ctrl.command(0.3, (4.0, -1.0, 2.0))
        assert isinstance(v, float) and isinstance(w, float)
        assert math.isfinite(v) and math.isfinite(w)
        hv, hw = ctrl.sample_command(0.3, (4.0, -1.0, 2.0), 0.02)
        assert math.isfinite(hv) and math.isfinite(hw)
        if name != "dock":  # docking finishes after its final alignment (samples after tf)
            assert ctrl.finished(10.0) == (name in ("tbg", "tbg-robot"))  # prescribed time
