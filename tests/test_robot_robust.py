"""The robot loop on a robot that is not its model: the sampled law's solve, branch latching,
bounded finish, latency, slip, odometry, limits, the safe fallback (issue 10).

Every plant here is written out in the test (exact arcs, a FIFO delay, gains on the
commands) and independent of the controller's own estimator.
"""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tbgcontrol import (
    DifferentialDrive,
    Limits,
    LimitWarning,
    TBGInputError,
    TBGRobotController,
    plan,
)
from tbgcontrol.geometry import wrap
from tbgcontrol.plant import arc
from tbgcontrol.robot.sampled_law import FAILED, final_arc, solve_arc

from .conftest import angles, finite

RATE = 50.0
H = 1.0 / RATE


def run_plant(
    ctl: TBGRobotController,
    start: tuple[float, float, float],
    t_after: float = 1.0,
    *,
    delay: int = 0,
    gains: tuple[float, float] = (1.0, 1.0),
    jitter: float = 0.0,
    odometry: bool = False,
    h: float = H,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unicycle that moves at ``gains`` times the command it got ``delay`` ticks ago.

    Returns the true poses and the commands at the ticks, and the tick times.
    """
    rng = np.random.default_rng(seed)
    ctl.start(0.0, start)
    n = round((ctl.tf + t_after) / h) + 1
    fifo = [(0.0, 0.0)] * delay
    x, y, th = start
    poses, cmds, times = [], [], []
    acting = (0.0, 0.0)
    for k in range(n):
        t = k * h
        meas = (x, y, th + jitter * rng.uniform(-1.0, 1.0))
        kw = {}
        if odometry:
            assert ctl.robot is not None
            kw["wheels"] = ctl.robot.wheel_speeds(gains[0] * acting[0], gains[0] * acting[1])
            kw["yaw_rate"] = gains[1] * acting[1]
        v, w = ctl.sample_command(t, meas, h, **kw)
        poses.append((x, y, th))
        cmds.append((v, w))
        times.append(t)
        fifo.append((v, w))
        acting = fifo.pop(0)
        x, y, th = arc(x, y, th, gains[0] * acting[0], gains[1] * acting[1], h)
    return np.array(poses), np.array(cmds), np.array(times)


def errors_at(poses: np.ndarray, times: np.ndarray, t: float) -> tuple[float, float]:
    k = int(np.searchsorted(times, t + 1e-9, side="right")) - 1
    x, y, th = poses[k]
    return math.hypot(x, y), abs(wrap(th))


# -- the inner solve --------------------------------------------------------------------------
@given(
    r=st.floats(1e-3, 20.0, **finite),
    phi=angles,
    psi=angles,
    lrho=st.floats(-8.0, -1e-12, **finite),
    a_frac=st.floats(-1.0, 1.0, **finite),
)
def test_solved_arc_ends_on_its_targets(r, phi, psi, lrho, a_frac) -> None:  # type: ignore[no-untyped-def]
    x, y, th = r * math.cos(phi), r * math.sin(phi), phi + psi
    rho1 = math.expm1(lrho)
    alpha = wrap(th - 2.0 * phi)
    a_t = a_frac * abs(alpha)
    want = -1.0 if math.cos(psi) > 0 else 1.0
    v, w, status = solve_arc(x, y, th, rho1, a_t, 0.02, lrho, want)
    assert status != FAILED
    x1, y1, th1 = arc(x, y, th, v, w, 0.02)  # the plant's arc, not the solver's chord
    assert math.hypot(x1, y1) == pytest.approx(r * (1.0 + rho1), rel=1e-9, abs=1e-12 * r)
    assert abs(wrap(th1 - 2.0 * math.atan2(y1, x1) - a_t)) < 1e-7
    assert math.copysign(1.0, v) == want or v == 0.0  # the latched direction


def test_first_arcs_of_a_run_are_exact() -> None:
    # rho - 1 = 1e-13: the end point differs from the start by 2e-13 m, yet it is on target
    x, y, th = -2.0, 1.0, 0.3
    v, w, _ = solve_arc(x, y, th, -1e-13, wrap(th - 2 * math.atan2(y, x)), 0.02, -1e-13, 1.0)
    x1, y1, _th1 = arc(x, y, th, v, w, 0.02)
    assert math.hypot(x1, y1) - math.hypot(x, y) == pytest.approx(
        -1e-13 * math.hypot(x, y), rel=1e-3
    )


def test_final_arc_enters_the_goal() -> None:
    for x, y, th in [(-0.1, 0.02, 0.3), (0.05, -0.01, 2.5), (0.0, 0.0, 0.4)]:
        v, w = final_arc(x, y, th, 0.02)
        x1, y1, _ = arc(x, y, th, v, w, 0.02)
        assert math.hypot(x1, y1) < 1e-12


def test_issue_example_no_longer_absurd() -> None:
    c = TBGRobotController(5, 0.75)
    c.start(0, (-2.000007152557373, 1.0000003576278687, -1.36235e-06))
    v, w = c.sample_command(
        4.96, (-0.014538085088133812, -0.017447922378778458, -0.9069443581382431), 0.02
    )
    assert math.isfinite(v) and math.isfinite(w)
    # the clean run's commands are below 1 m/s and 2 rad/s; this is a pose far off the design
    assert abs(v) < 2.0 and abs(w) < 60.0


# -- the finish on a plant that is not the model ----------------------------------------------
@pytest.mark.parametrize("start", [(-2.0, 1.0, 0.0), (0.0, 2.0, 0.0), (-0.3, 0.0, math.pi)])
def test_slow_turning_plant_arrives_without_blowing_up(start) -> None:  # type: ignore[no-untyped-def]
    # the plant turns at 0.97 of the command and drives at 1.02: law (19)'s gain would ask
    # for hundreds of rad/s in the last samples (issue 10); the terminal phase stays bounded
    ctl = TBGRobotController(5.0, 0.75, learn_slip=False)
    poses, cmds, t = run_plant(ctl, start, gains=(1.02, 0.97))
    clean = TBGRobotController(5.0, 0.75)
    _, clean_cmds, _ = run_plant(clean, start)
    assert np.all(np.isfinite(cmds))
    assert np.all(np.abs(cmds).max(axis=0) <= 1.5 * np.abs(clean_cmds).max(axis=0) + 1e-9)
    e2, h2 = errors_at(poses, t, ctl.tf + 2 * H)
    e1, h1 = errors_at(poses, t, ctl.tf + 1.0)
    assert e2 <= 5e-3 and h2 <= math.radians(0.5)
    assert e1 <= 5e-3 and h1 <= math.radians(0.5)


@pytest.mark.parametrize("delay", [1, 2])
def test_declared_latency_is_compensated(delay: int) -> None:
    start = (-2.0, 1.0, 0.0)
    blind = TBGRobotController(5.0, 0.75)
    pb, _, t = run_plant(blind, start, delay=delay)
    ctl = TBGRobotController(5.0, 0.75, latency=delay * H)
    pc, cmds, t = run_plant(ctl, start, delay=delay)
    eb, hb = errors_at(pb, t, ctl.tf + 2 * H)
    ec, hc = errors_at(pc, t, ctl.tf + 2 * H)
    assert ec <= 1e-6 and hc <= 1e-5  # predicted through the commands in flight: exact
    assert eb > 100 * ec or hb > 100 * hc
    assert np.all(np.isfinite(cmds))


def test_slip_gains_are_learned() -> None:
    # a skid steer: it turns at 0.4 of the geometric rate and drives at 0.9 of the speed
    start = (-2.0, 1.0, 0.0)
    ctl = TBGRobotController(6.0, 0.75)
    poses, _cmds, t = run_plant(ctl, start, gains=(0.9, 0.4))
    # to within the band an actuator lag of up to 0.1 s could explain (the bell-shaped run
    # is rarely steady: its commands change by up to ~80%/s, an allowance of up to 8%)
    assert ctl.kw == pytest.approx(0.4, rel=0.08)
    assert ctl.kv == pytest.approx(0.9, rel=0.08)
    e1, h1 = errors_at(poses, t, ctl.tf + 2 * H)
    assert e1 <= 5e-3 and h1 <= math.radians(0.5)
    naive = TBGRobotController(6.0, 0.75, learn_slip=False)
    pn, _, _ = run_plant(naive, start, gains=(0.9, 0.4))
    assert errors_at(pn, t, ctl.tf + 2 * H)[0] > 3 * e1


def run_lagging_plant(
    ctl: TBGRobotController, start: tuple[float, float, float], lag: float, sub: int = 20
) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """A unicycle whose speeds follow the commands through a first-order lag of ``lag`` s
    (integrated exactly over ``sub`` sub-steps a tick); no slip. Final pose, gains."""
    ctl.start(0.0, start)
    x, y, th = start
    va = wa = 0.0
    gains = []
    dt = H / sub
    decay = math.exp(-dt / lag)
    for k in range(round((ctl.tf + 1.0) / H) + 1):
        v, w = ctl.sample_command(k * H, (x, y, th), H)
        gains.append((ctl.kv, ctl.kw))
        for _ in range(sub):
            va = v + (va - v) * decay
            wa = w + (wa - w) * decay
            x, y, th = arc(x, y, th, va, wa, dt)
    return np.array((x, y, th)), gains


@pytest.mark.parametrize("start", [(-2.0, 1.0, 0.0), (1.5, -1.0, 2.0), (-0.3, 0.0, math.pi)])
def test_an_actuator_lag_is_not_learned_as_slip(start) -> None:  # type: ignore[no-untyped-def]
    # motors that follow a changing command 40 ms late move less than commanded while the
    # run speeds up (issue 10's bench: weak, heavy and narrow robots). Read as slip, that
    # lag had the turn gain drop to 0.7 and the loop, dividing by it, saturate its motors
    # and end 6-19 cm off. The robot does not slip: the gains must stay near 1.
    ctl = TBGRobotController(5.0, 0.75)
    end, gains = run_lagging_plant(ctl, start, lag=0.04)
    g = np.array(gains)
    assert np.abs(g - 1.0).max() <= 0.05, np.abs(g - 1.0).max(axis=0)
    assert math.hypot(end[0], end[1]) <= 5e-3 and abs(wrap(end[2])) <= math.radians(0.5)


def test_odometry_feeds_the_estimator() -> None:
    robot = DifferentialDrive(0.05, 0.3)
    start = (-2.0, 1.0, 0.0)
    noise = (0.01, math.radians(1.0))
    ctl = TBGRobotController(6.0, 0.75, robot=robot, noise=noise)
    poses, _cmds, t = run_plant(ctl, start, odometry=True)
    e1, h1 = errors_at(poses, t, ctl.tf + 1.0)
    assert e1 <= 1e-3 and h1 <= math.radians(0.1)  # clean poses, declared noise: no harm
    c = TBGRobotController(6.0, 0.75)
    c.start(0.0, start)
    with pytest.raises(TBGInputError, match="wheels"):
        c.sample_command(0.0, start, H, wheels=(1.0, 1.0))


def test_branch_is_latched_against_jitter() -> None:
    # from b1 = 0 and alpha0 = -pi at once, heading jitter of 1e-6 rad must not flip the
    # direction of motion mid-run (it did: 2.7 m/s instead of 1.25, issue 10)
    start = (0.0, 2.0, 0.0)
    ref = TBGRobotController(5.0, 0.75)
    _, clean, _ = run_plant(ref, start)
    ctl = TBGRobotController(5.0, 0.75)
    poses, cmds, t = run_plant(ctl, start, jitter=1e-6)
    moving = np.abs(clean[:, 0]) > 1e-3
    assert np.all(np.sign(cmds[moving, 0]) == np.sign(clean[moving, 0]))
    assert np.abs(cmds[:, 0]).max() <= 1.01 * np.abs(clean[:, 0]).max()
    assert errors_at(poses, t, ctl.tf + 2 * H)[0] <= 1e-3


def test_plan_is_continuous_at_the_tie() -> None:
    kw = dict(beta=0.75, wheel_speed_max=30.0, wheel_radius=0.05, track=0.3)
    tfs = [plan((0.0, 2.0, th), **kw).tf for th in (0.0, 1e-9, -1e-9, 1e-6)]
    assert max(tfs) - min(tfs) <= 1e-4 * tfs[0]


# -- limits on every command ------------------------------------------------------------------
LIM = Limits(
    v_max=0.8,
    omega_max=2.0,
    a_max=2.0,
    alpha_max=8.0,
    wheel_speed_max=15.0,
    lateral_accel_max=1.0,
    wheel_accel_max=60.0,
)
ROBOT = DifferentialDrive(0.05, 0.3)


def check_limits(cmds: np.ndarray, h: float, lim: Limits = LIM) -> None:
    v, w = cmds[:, 0], cmds[:, 1]
    eps = 1e-9
    assert np.all(np.abs(v) <= lim.v_max + eps) and np.all(np.abs(w) <= lim.omega_max + eps)  # type: ignore[operator]
    right, left = ROBOT.wheel_speeds(v, w)
    assert np.all(np.maximum(np.abs(right), np.abs(left)) <= lim.wheel_speed_max + eps)  # type: ignore[operator]
    assert np.all(np.abs(v * w) <= lim.lateral_accel_max + eps)  # type: ignore[operator]


@given(r=st.floats(0.3, 4.0, **finite), phi=angles, psi=angles, tf=st.floats(0.5, 8.0, **finite))
def test_every_command_within_the_limits(r, phi, psi, tf) -> None:  # type: ignore[no-untyped-def]
    start = (r * math.cos(phi), r * math.sin(phi), phi + psi)
    ctl = TBGRobotController(tf, 0.75, robot=ROBOT, limits=LIM)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        _poses, cmds, _t = run_plant(ctl, start, gains=(1.05, 0.9))
    check_limits(cmds, H)
    assert ctl.stats["fallback"] == 0


def test_a_new_run_started_mid_motion_keeps_the_rate_limits() -> None:
    # a re-plan (start() again, as a wrapper or a user does) while the robot still moves
    # under the last command: the rate limits hold against that command, not against rest
    # (they did against (0, 0): a wheel step of 2.3 rad/s in one tick on the bench's Husky)
    ctl = TBGRobotController(4.0, 0.75, robot=ROBOT, limits=LIM)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        ctl.start(0.0, (-2.0, 1.0, 0.0))
        x, y, th = -2.0, 1.0, 0.0
        cmds = []
        for k in range(250):
            if k == 150:
                ctl.start(k * H, (x, y, th), tf=3.0)  # a new run from where it is
            v, w = ctl.sample_command(k * H, (x, y, th), H)
            cmds.append((v, w))
            x, y, th = arc(x, y, th, v, w, H)
    c = np.array(cmds)
    assert abs(c[149, 0]) > 0.3  # moving when the new run starts
    right, left = ROBOT.wheel_speeds(c[:, 0], c[:, 1])
    eps = 1e-9
    assert np.abs(np.diff(c[:, 0])).max() <= LIM.a_max * H + eps  # type: ignore[operator]
    assert np.abs(np.diff(c[:, 1])).max() <= LIM.alpha_max * H + eps  # type: ignore[operator]
    steps = max(np.abs(np.diff(right)).max(), np.abs(np.diff(left)).max())
    assert steps <= LIM.wheel_accel_max * H + eps  # type: ignore[operator]


def test_plan_stretches_for_friction_and_wheel_acceleration() -> None:
    start = (-2.0, 1.0, 0.0)
    p = plan(
        start, beta=0.75, lateral_accel_max=0.5, wheel_accel_max=40.0, wheel_radius=0.05, track=0.3
    )
    assert p.binding in ("lateral_accel_max", "wheel_accel_max")
    # the run of law (19) at that tf, sampled finely (an independent integration)
    from tbgcontrol import TBGController, simulate

    run = simulate(TBGController(tf=p.tf, beta=0.75), start, dt=p.tf / 20000)
    v, w = run.u[:, 0], run.u[:, 1]
    lat = np.abs(v * w).max()
    dt = np.diff(run.t)
    right, left = ROBOT.wheel_speeds(v, w)
    acc = max(np.abs(np.diff(right) / dt).max(), np.abs(np.diff(left) / dt).max())
    assert lat <= 0.5 * (1 + 1e-3) and acc <= 40.0 * (1 + 1e-2)
    assert lat >= 0.5 * 0.99 or acc >= 40.0 * 0.99  # the binding one is reached


def test_wheel_speeds_are_the_sampled_commands() -> None:
    ctl = TBGRobotController(3.0, 0.75, robot=ROBOT)
    ctl.start(0.0, (-1.0, 0.5, 0.2))
    twin = TBGRobotController(3.0, 0.75, robot=ROBOT)
    twin.start(0.0, (-1.0, 0.5, 0.2))
    right, left = ctl.wheel_speeds(1.0, (-0.9, 0.45, 0.25), H)
    v, w = twin.sample_command(1.0, (-0.9, 0.45, 0.25), H)
    assert right == pytest.approx((v + 0.15 * w) / 0.05) and left == pytest.approx(
        (v - 0.15 * w) / 0.05
    )


def run_weak_plant(
    ctl: TBGRobotController,
    start: tuple[float, float, float],
    wheel_top: float,
    t_after: float = 1.0,
    weak: tuple[float, float] = (0.0, math.inf),
    tfs: list[float] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unicycle whose motors reach only ``wheel_top`` rad/s (each wheel clipped there,
    below what the controller was told) from ``weak[0]`` to ``weak[1]`` s: run until
    ``ctl.tf + t_after``, read every tick (a governed run arrives later); ``tfs`` gets the
    arrival the controller reports at each tick."""
    ctl.start(0.0, start)
    x, y, th = start
    poses, cmds, times = [], [], []
    k = 0
    while k * H <= ctl.tf + t_after + 1e-9:
        t = k * H
        v, w = ctl.sample_command(t, (x, y, th), H)
        poses.append((x, y, th))
        cmds.append((v, w))
        times.append(t)
        if tfs is not None:
            tfs.append(ctl.tf)
        right, left = ROBOT.wheel_speeds(v, w)
        if weak[0] <= t < weak[1]:
            right, left = np.clip((right, left), -wheel_top, wheel_top)
        va, wa = 0.05 * (right + left) / 2.0, 0.05 * (right - left) / 0.3
        x, y, th = arc(x, y, th, va, wa, H)
        k += 1
    return np.array(poses), np.array(cmds), np.array(times)


WEAK_LIM = Limits(wheel_speed_max=20.0)


@pytest.mark.parametrize("start", [(-2.0, 1.0, 0.0), (1.5, -1.0, 2.0), (0.0, 2.0, 0.0)])
def test_governor_brings_a_robot_that_cannot_follow_home_later(start) -> None:  # type: ignore[no-untyped-def]
    # the motors deliver half the declared wheel speed: the designed run (planned at the
    # declared limit) cannot be followed; the governor slows the rest of the run down, and
    # the robot arrives at the (later) arrival it reports, within the issue's targets
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        ctl = TBGRobotController(2.0, 0.75, robot=ROBOT, limits=WEAK_LIM)
        poses, cmds, times = run_weak_plant(ctl, start, 10.0)
        planned = ctl.limits.shortest_tf(start, (0, 0, 0), 0.75, ROBOT)  # type: ignore[union-attr]
        # (and without the re-plan: its heading falls more than 1 rad behind the
        # reference's, and a new run from there, stretched to the limits, arrives later)
        off = TBGRobotController(
            2.0, 0.75, robot=ROBOT, limits=WEAK_LIM, governor=None, replan=None
        )
        p_off, _c, t_off = run_weak_plant(off, start, 10.0)
    assert ctl.stats["governed"] > 0 and off.stats["governed"] == 0
    assert off.tf == pytest.approx(planned)
    assert planned < ctl.tf <= 3.0 * planned + 1e-9  # later, at most GOVERNOR_MAX times
    for t in (ctl.tf + 2 * H, ctl.tf + 1.0):
        pos, head = errors_at(poses, times, t)
        assert pos <= 5e-3 and head <= math.radians(0.5)
    pos_off, _h = errors_at(p_off, t_off, off.tf + 1.0)
    assert pos_off > 5e-3  # without it the same robot misses the target
    right, left = ROBOT.wheel_speeds(cmds[:, 0], cmds[:, 1])
    assert np.isfinite(cmds).all() and np.abs([right, left]).max() <= 20.0 + 1e-9


@pytest.mark.parametrize("start", [(-2.0, 1.0, 0.0), (0.0, 2.0, 0.0)])
def test_governor_gives_the_time_back_once_the_robot_follows_again(start) -> None:  # type: ignore[no-untyped-def]
    # the motors reach half the declared wheel speed for 1.5 s early in the run, then all
    # of it: the governor stretches the run while the robot cannot follow, and gives most
    # of that time back once it follows again (the arrival moves back towards the planned
    # one), arriving within the targets at the arrival it reports
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        ctl = TBGRobotController(2.0, 0.75, robot=ROBOT, limits=WEAK_LIM)
        planned = ctl.limits.shortest_tf(start, (0, 0, 0), 0.75, ROBOT)  # type: ignore[union-attr]
        tfs: list[float] = []
        poses, _cmds, times = run_weak_plant(ctl, start, 10.0, weak=(1.0, 2.5), tfs=tfs)
    longest = max(tfs)
    assert ctl.stats["governed"] > 0 and longest > planned + 0.5
    assert planned <= ctl.tf < planned + 0.5 * (longest - planned)  # most of it given back
    after = tfs[tfs.index(longest) :]
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(after))  # not governed again
    for t in (ctl.tf + 2 * H, ctl.tf + 1.0):
        pos, head = errors_at(poses, times, t)
        assert pos <= 5e-3 and head <= math.radians(0.5)


def test_governor_leaves_a_robot_that_follows_on_time() -> None:
    # the exact unicycle (and one with 10% slip, learned) follows the design: never governed
    for gains in ((1.0, 1.0), (0.9, 1.1)):
        ctl = TBGRobotController(4.0, 0.75, robot=ROBOT, limits=LIM)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LimitWarning)
            run_plant(ctl, (-0.3, 0.0, math.pi), gains=gains)
        assert ctl.stats["governed"] == 0
        assert ctl.tf == ctl.timebase.tf  # the arrival is the planned one


def run_pushed(
    ctl: TBGRobotController, start: tuple[float, float, float], t_push: float, push: float
) -> tuple[np.ndarray, np.ndarray, list[tuple[float, float]]]:
    """The exact unicycle (limits LIM) pushed ``push`` m back along its heading at
    ``t_push`` s; also, at each tick, the deviation from the reference and the fraction of
    recent commands the clamp held (the governor's inputs)."""
    from tbgcontrol.robot import _slots as sl

    ctl.start(0.0, start)
    x, y, th = start
    poses, times, gate = [], [], []
    k = 0
    while k * H <= ctl.tf + 1.0 + 1e-9:
        t = k * H
        if abs(t - t_push) < H / 2:
            x, y = x - push * math.cos(th), y - push * math.sin(th)
        v, w = ctl.sample_command(t, (x, y, th), H)
        gate.append((float(ctl._st[sl.DEVP]), float(ctl._st[sl.SATT])))
        poses.append((x, y, th))
        times.append(t)
        x, y, th = arc(x, y, th, v, w, H)
        k += 1
    return np.array(poses), np.array(times), gate


def test_governor_leaves_a_robot_that_leans_on_its_limits_and_catches_up() -> None:
    # pushed 10 cm back mid-run, the robot is far behind the reference and the clamp holds
    # most of its commands while the feedback closes the gap: without the governor it meets
    # the targets on time, so the governor must not make it late (its deviation shrinks)
    start = (-2.0, 1.0, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        off = TBGRobotController(4.0, 0.75, robot=ROBOT, limits=LIM, governor=None)
        p_off, t_off, gate = run_pushed(off, start, 2.0, 0.1)
        on = TBGRobotController(4.0, 0.75, robot=ROBOT, limits=LIM, governor=0.01)
        p_on, _t, _g = run_pushed(on, start, 2.0, 0.1)
    # the premise: held (more than half of the recent commands) while more than the
    # governor's 1 cm behind, for several ticks
    assert sum(1 for d, held in gate if d > 0.01 and held > 0.5) >= 5
    for t in (off.tf + 2 * H, off.tf + 1.0):  # on time and within the targets without it
        pos, head = errors_at(p_off, t_off, t)
        assert pos <= 5e-3 and head <= math.radians(0.5)
    assert on.stats["governed"] == 0
    assert on.tf == off.tf
    np.testing.assert_array_equal(p_on, p_off)


def test_governor_argument_is_checked() -> None:
    with pytest.raises(TBGInputError, match="governor"):
        TBGRobotController(4.0, 0.75, governor=-1.0)
    ctl = TBGRobotController(4.0, 0.75, governor=0.01, noise=(0.01, 0.01))
    assert ctl.governor == pytest.approx(0.03)  # at least 3 sigma under declared noise


def test_hand_over_makes_the_rate_limits_step_from_the_robots_motion() -> None:
    # a controller taking over a robot that drives at (v, omega) steps its wheels from
    # there: its first command is within one period's wheel acceleration of it
    robot = DifferentialDrive(0.05, 0.3)
    acc, h = 20.0, 0.02
    lim = Limits(wheel_speed_max=30.0, wheel_accel_max=acc)
    ctl = TBGRobotController(6.0, 0.75, robot=robot, limits=lim)
    v0, w0 = 0.6, -1.5
    ctl.hand_over(v0, w0)
    ctl.start(0.0, (-2.0, 1.0, 0.0))
    v, w = ctl.sample_command(0.0, (-2.0, 1.0, 0.0), h)
    half = 0.5 * robot.track
    for a, b in (((v + half * w), (v0 + half * w0)), ((v - half * w), (v0 - half * w0))):
        assert abs(a - b) / robot.wheel_radius <= acc * h * (1 + 1e-9)
    # the design starts from rest: without the hand-over the first command is near zero
    fresh = TBGRobotController(6.0, 0.75, robot=robot, limits=lim)
    fresh.start(0.0, (-2.0, 1.0, 0.0))
    vf, _ = fresh.sample_command(0.0, (-2.0, 1.0, 0.0), h)
    assert abs(vf) < 0.1 * v0 < abs(v)
    with pytest.raises(TBGInputError, match="omega"):
        ctl.hand_over(0.0, math.nan)


@pytest.mark.parametrize("sanity", [3.0, 10.0])
def test_no_command_beyond_sanity_times_the_designs_peaks(sanity: float) -> None:
    # the designed run's peak speeds, from the continuous law (19) on the ideal unicycle
    # (an independent computation of the design), bound every command by `sanity` times
    # them, however far off the design the robot is late in the run
    from tbgcontrol import TBGController, simulate

    tf, start = 4.0, (-1.0, 0.5, 0.3)
    design = simulate(TBGController(tf=tf, beta=0.75), start, t_end=tf, dt=1e-4)
    r0 = math.hypot(start[0], start[1])
    peak_v = max(float(np.max(np.abs(design.v))), r0 / tf)
    # (the cap is on the motion asked for: without slip learning, since a robot that does
    # not move as commanded, as this one, is given that motion over its learned gains)
    ctl = TBGRobotController(tf, 0.75, sanity=sanity, learn_slip=False)
    ctl.start(0.0, start)
    h = 0.02
    v_max = 0.0
    for k in range(int(0.9 * tf / h), int(tf / h)):
        # a pose 1 m to the side of the goal, late in the run
        v, w = ctl.sample_command(k * h, (0.2, 1.0, 0.0), h)
        assert math.isfinite(v) and math.isfinite(w)
        v_max = max(v_max, abs(v))
    assert ctl.stats["bounded"] > 0
    # the cap, up to the design's peak sampled at 1e-4 s
    assert v_max <= sanity * peak_v * (1 + 1e-3), (v_max, sanity * peak_v)
    assert v_max >= 0.5 * sanity * peak_v  # and it is that cap that bounds them


def test_sanity_below_one_is_refused() -> None:
    with pytest.raises(TBGInputError, match="sanity"):
        TBGRobotController(4.0, 0.75, sanity=0.5)


@pytest.mark.parametrize(("delay", "turn"), [(1, 1.5), (2, -1.5), (2, 2.8)])
def test_a_replan_under_latency_is_designed_from_where_its_first_command_acts(
    delay: int, turn: float
) -> None:
    # the robot is turned mid-run; the new run's first command acts `delay` ticks later,
    # after the commands in flight: the design (r0, alpha0) is that of the pose they lead
    # to (the test's own FIFO and exact arcs), not of the pose measured
    ctl = TBGRobotController(6.0, 0.75, latency=delay * H)
    ctl.start(0.0, (-2.0, 1.0, 0.0))
    fifo = [(0.0, 0.0)] * delay
    x, y, th = -2.0, 1.0, 0.0
    k_push = round(2.5 / H)
    n = round((ctl.tf + 1.0) / H) + 1
    seen = None
    for k in range(n):
        t = k * H
        if k == k_push:
            th += turn
            xp, yp, thp = x, y, th
            for v_f, w_f in fifo:
                xp, yp, thp = arc(xp, yp, thp, v_f, w_f, H)
            phi_m, phi_p = math.atan2(y, x), math.atan2(yp, xp)
            measured = (math.hypot(x, y), wrap(th - 2.0 * phi_m))
            predicted = (math.hypot(xp, yp), wrap(thp - 2.0 * phi_p))
        v, w = ctl.sample_command(t, (x, y, th), H)
        if k == k_push:
            seen = (ctl.r0, ctl.alpha0)
            assert ctl.stats["replans"] == 1
        fifo.append((v, w))
        x, y, th = arc(x, y, th, *fifo.pop(0), H)
        if abs(t - (ctl.tf + 2 * H)) < 0.5 * H:
            assert math.hypot(x, y) < 1e-4 and abs(wrap(th)) < 1e-4, (x, y, th)
    assert seen is not None
    assert seen == pytest.approx(predicted, abs=1e-6)
    assert abs(measured[0] - predicted[0]) > 1e-3 or abs(measured[1] - predicted[1]) > 1e-2
    assert ctl.tf == pytest.approx(6.0)


def test_a_refused_finish_replan_is_not_planned_again_on_every_tick(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # pushed 6 cm aside a reference that has nearly arrived, with 1 s left: a new run
    # within the wheels' acceleration would need far longer, so the near-the-end re-plan
    # is refused; a plan with limits costs milliseconds, and it is tried again at most
    # every FINISH_RETRY s (at 50 Hz, 25 ticks of the half second it may start in)
    from tbgcontrol.robot import limits as limits_module
    from tbgcontrol.robot.loop import FINISH_RETRY, REPLAN_MIN_TIME

    calls: list[float] = []
    real = limits_module.Limits.shortest_tf

    def counted(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(1.0)
        return real(self, *args, **kwargs)

    robot = DifferentialDrive(0.05, 0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        ctl = TBGRobotController(
            10.0, 0.75, limits=Limits(wheel_speed_max=20.0, wheel_accel_max=5.0), robot=robot
        )
        ctl.start(0.0, (-2.0, 1.0, 0.0))
    monkeypatch.setattr(limits_module.Limits, "shortest_tf", counted)
    x, y, th = -2.0, 1.0, 0.0
    t_push, pushed = ctl.tf - 1.0, False
    for k in range(round((ctl.tf - REPLAN_MIN_TIME) / H) + 2):
        t = k * H
        if not pushed and t >= t_push:
            y, pushed = y + 0.06, True
        v, w = ctl.sample_command(t, (x, y, th), H)
        x, y, th = arc(x, y, th, v, w, H)
    assert ctl.stats["replans"] == 0
    window = 1.0 - REPLAN_MIN_TIME
    assert 2 <= len(calls) <= math.ceil(window / FINISH_RETRY) + 2
