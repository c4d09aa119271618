"""What a new user's trial of the library found (2026-12-15), each checked here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tbgcontrol import (
    DifferentialDrive,
    Limits,
    TBGController,
    TBGRobotController,
    TimeBaseGenerator,
    plan,
    plan_schedule,
    simulate,
)
from tbgcontrol.errors import TBGInputError
from tbgcontrol.geometry import wrap_angle
from tbgcontrol.plant import nonholonomic_residual
from tbgcontrol.timebase import TF_MIN


def test_a_latency_not_shorter_than_the_run_is_refused_naming_it() -> None:
    """20 (ms typed as s) against a 6 s run: no command would act before the arrival."""
    ctl = TBGRobotController(6.0, 0.75, latency=20.0)
    with pytest.raises(TBGInputError, match="latency = 20 s"):
        ctl.start(0.0, (1.0, 1.0, 0.0))
    ctl = TBGRobotController(6.0, 0.75, latency=0.04)
    ctl.start(0.0, (1.0, 1.0, 0.0))
    with pytest.raises(TBGInputError, match="latency"):
        ctl.start(0.0, (1.0, 1.0, 0.0), tf=0.04)


@pytest.mark.parametrize("xi", [-0.1, 1.5, math.nan, -math.inf])
def test_time_at_refuses_a_value_the_tbg_never_takes(xi: float) -> None:
    with pytest.raises(TBGInputError, match="xi"):
        TimeBaseGenerator(2.0, 0.75).time_at(xi)


@pytest.mark.parametrize("s", [1.0, 1e-300, math.nan, math.inf])
def test_time_at_log_refuses_a_log_above_zero(s: float) -> None:
    with pytest.raises(TBGInputError, match="s"):
        TimeBaseGenerator(2.0, 0.75).time_at_log(s)


def test_time_at_takes_the_whole_range_and_inverts_xi() -> None:
    tbg = TimeBaseGenerator(2.0, 0.75)
    np.testing.assert_array_equal(tbg.time_at([1.0, 0.0]), [0.0, 2.0])
    assert float(tbg.time_at_log(-math.inf)) == 2.0
    t = np.linspace(0.1, 1.9, 7)
    np.testing.assert_allclose(tbg.time_at(tbg.xi(t)), t, rtol=1e-9)


def test_a_loose_rtol_is_refused() -> None:
    ctl = TBGController(tf=2.0, beta=0.75)
    with pytest.raises(TBGInputError, match="rtol"):
        simulate(ctl, (1.0, 2.0, 0.3), method="cartesian", rtol=1.0)
    run = simulate(ctl, (1.0, 2.0, 0.3), method="cartesian", rtol=1e-3)
    assert run.pose_error()[0] < 1e-6


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda r: r.wheel_speeds(math.nan, 0.0), "v"),
        (lambda r: r.wheel_speeds("1", 0.0), "v"),
        (lambda r: r.wheel_speeds(0.0, math.inf), "omega"),
        (lambda r: r.wheel_speeds([1.0, 2.0], [1.0, 2.0, 3.0]), "v of shape"),
        (lambda r: r.body_velocity(math.nan, 0.0), "right"),
        (lambda r: r.body_velocity(0.0, "x"), "left"),
    ],
)
def test_wheel_conversions_refuse_bad_speeds_naming_them(call, name: str) -> None:
    with pytest.raises(TBGInputError, match=name):
        call(DifferentialDrive(0.05, 0.3))


def test_wheel_conversions_are_inverse_and_broadcast() -> None:
    robot = DifferentialDrive(0.05, 0.3)
    v, w = np.array([0.5, -1.0, 0.0]), np.array([1.0])
    right, left = robot.wheel_speeds(v, w)
    # rim speeds: v +- (track / 2) omega
    np.testing.assert_allclose(right * 0.05, v + 0.15 * w)
    np.testing.assert_allclose(left * 0.05, v - 0.15 * w)
    vv, ww = robot.body_velocity(right, left)
    np.testing.assert_allclose(vv, v)
    np.testing.assert_allclose(ww, np.broadcast_to(w, v.shape))


@pytest.mark.parametrize("rate", [(math.nan, 0.0, 0.0), (1.0, 2.0), "abc", np.zeros((5, 3))])
def test_nonholonomic_residual_refuses_a_bad_rate(rate) -> None:
    with pytest.raises(TBGInputError, match="pose_rate"):
        nonholonomic_residual(np.zeros((4, 3)), rate)


def test_nonholonomic_residual_is_the_sideways_speed() -> None:
    th = np.array([0.0, 0.7, -2.0])
    pose = np.column_stack([np.zeros(3), np.zeros(3), th])
    rolling = np.column_stack([np.cos(th), np.sin(th), np.ones(3)])  # along the heading
    np.testing.assert_allclose(nonholonomic_residual(pose, rolling), 0.0, atol=1e-15)
    sideways = np.column_stack([-np.sin(th), np.cos(th), np.zeros(3)])  # to the left, 1 m/s
    np.testing.assert_allclose(nonholonomic_residual(pose, sideways), -1.0)


def test_plan_gives_a_tf_a_time_base_accepts() -> None:
    p = plan((1e-300, 0.0, 0.1), beta=0.75, v_max=1.0)
    assert p.tf == TF_MIN
    TBGController(tf=p.tf, beta=0.75)  # usable


def test_an_infeasible_schedule_is_not_run() -> None:
    """README: an infeasible schedule is refused with the earliest feasible times."""
    sch = plan_schedule((0, 0, 0), [(5, 0, 0)], [0.1], limits=Limits(v_max=1.0))
    assert not sch.feasible
    with pytest.raises(TBGInputError, match="stretch=True"):
        sch.run(rate=50.0)
    sch = plan_schedule((0, 0, 0), [(5, 0, 0)], [0.1], limits=Limits(v_max=1.0), stretch=True)
    rows = sch.run(rate=50.0)
    assert rows[-1, 0] == pytest.approx(float(sch.earliest[-1]))
    np.testing.assert_allclose(rows[-1, 1:3], (5.0, 0.0), atol=1e-9)
    speed = np.abs(np.diff(rows[:, 1])) / np.diff(rows[:, 0])
    assert speed.max() <= 1.0 + 1e-9


def test_simulate_runs_a_governed_loop_to_its_later_arrival() -> None:
    """Undeclared noise (1 cm) under tight limits: the governor moves the arrival a few ms
    later; the default t_end is the run's arrival, not the tf it was given."""
    loop = TBGRobotController(tf=25.0, beta=0.75, limits=Limits(v_max=1.0, omega_max=2.0))
    held = simulate(loop, (4.0, -1.0, 2.0), rate=50.0, noise=(0.01, 0.01), seed=1)
    assert loop.tf > 25.0  # governed
    assert held.t[-1] == pytest.approx(loop.tf, rel=1e-12)


def test_huge_angles_wrap_through_libm() -> None:
    """Beyond 1e6 rad a heading is reduced as a direction: atan2(sin, cos) of libm, in
    any array shape (numpy's vectorised trig can differ from libm's by an ulp)."""
    rng = np.random.default_rng(3)
    a = rng.uniform(-1e9, 1e9, (4, 5))
    want = np.vectorize(lambda x: math.atan2(math.sin(x), math.cos(x)))(a)
    got = wrap_angle(a)
    assert got.shape == a.shape
    np.testing.assert_array_equal(got, np.where(want >= math.pi - 1e-12, want - 2 * math.pi, want))
    assert float(wrap_angle(1e9)) == math.atan2(math.sin(1e9), math.cos(1e9))


@pytest.mark.parametrize("period", [2.0, 0.3, 0.07, 0.05])
@pytest.mark.parametrize("start", [(1.0, 2.0, 0.3), (-0.3, 0.0, math.pi), (0.0, 2.0, 0.0)])
def test_an_own_loop_arrives_exactly_at_the_first_tick_after_tf(period, start) -> None:
    """A fixed-period loop whose period does not divide tf (5 s: 2.5 ticks at 2 s) holds the
    last arc past tf: it is designed for the time it is held, so the exact plant is on the
    goal at the first tick after tf (it overshot by the rest of the period: 3 cm, 50 deg)."""
    from tbgcontrol.plant import arc

    tf = 5.0
    ctl = TBGRobotController(tf, 0.75)
    pose = start
    ctl.start(0.0, pose)
    n_after = math.ceil(tf / period * (1 - 1e-12))  # the first tick at or after tf
    for k in range(n_after):
        v, w = ctl.sample_command(k * period, pose, period)
        pose = arc(*pose, v, w, period)
    assert math.hypot(pose[0], pose[1]) < 1e-12
    assert abs(float(wrap_angle(pose[2]))) < 1e-9


def test_a_loop_below_two_samples_per_tf_warns() -> None:
    from tbgcontrol.errors import TBGWarning

    ctl = TBGRobotController(5.0, 0.75)
    ctl.start(0.0, (1.0, 2.0, 0.3))
    with pytest.warns(TBGWarning, match="samples over tf"):
        ctl.sample_command(0.0, (1.0, 2.0, 0.3), 3.0)


@pytest.mark.parametrize(
    "pose", [("1", "2", "3"), (True, 0.0, 0.0), (1.0, None, 0.0), (b"1", 2, 3)]
)
def test_the_plain_float_paths_take_no_text_for_a_number(pose) -> None:
    """The package's rule (text, bytes, bools and None are not numbers) on the fast paths,
    which convert with float() ("1" and True would pass)."""
    with pytest.raises(TBGInputError, match="pose must be three numbers"):
        TBGController(tf=2.0, beta=0.75).command(0.5, pose)
    ctl = TBGRobotController(2.0, 0.75)
    ctl.start(0.0, (1.0, 2.0, 0.3))
    with pytest.raises(TBGInputError, match="pose must be three numbers"):
        ctl.sample_command(0.0, pose, 0.02)
    with pytest.raises(TBGInputError, match="t must be a number"):
        TBGController(tf=2.0, beta=0.75).command("0.5", (1.0, 2.0, 0.3))


def test_ints_and_numpy_scalars_are_numbers_on_the_fast_paths() -> None:
    c = TBGController(tf=2.0, beta=0.75)
    want = c.command(0.5, (1.0, 2.0, 3.0))
    assert c.command(0.5, (1, 2, 3)) == want
    assert c.command(0.5, (np.float64(1.0), np.int64(2), 3.0)) == want
    assert c.command(0.5, np.array([1.0, 2.0, 3.0])) == want


def test_bench_and_skid_arguments_are_checked() -> None:
    pytest.importorskip("pybullet")
    from tbgcontrol.physics import diffbot
    from tbgcontrol.robot.skid import SkidSteerController

    with pytest.raises(TBGInputError, match="com_offset"):
        diffbot(com_offset="x")
    with pytest.raises(TBGInputError, match="com_offset"):
        diffbot(com_offset=math.nan)
    skid = SkidSteerController(5.0, 0.75, robot=DifferentialDrive(0.1, 0.5))
    with pytest.raises(TBGInputError, match="t must be"):
        skid.finished("x")
