"""DockingController: no wrong-way motion, a straight final approach, no command in the deadband,
arrival at tf, in a sampled loop whose plant (exact arcs under a zero-order hold) is written
here, independently of the library's simulator."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tbgcontrol import (
    CONTROLLERS,
    DifferentialDrive,
    DockingController,
    Limits,
    LimitWarning,
    TBGInputError,
    make_controller,
    plan,
    plan_dock,
    to_goal_frame,
)
from tbgcontrol.robot.docking import ALIGN_TIME, ALIGN_TOL

from .conftest import angles, finite


def _arc(x: float, y: float, th: float, v: float, w: float, dt: float):  # type: ignore[no-untyped-def]
    """Exact unicycle motion under constant (v, w): the chord v dt sinc(w dt / 2) along the
    mean heading (not r (sin(th + w dt) - sin th) with r = v / w, which loses 1e-5 m to
    cancellation when w is 1e-12)."""
    half = 0.5 * w * dt
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
    d = v * dt * sinc
    return x + d * math.cos(th + half), y + d * math.sin(th + half), th + 2.0 * half


def _loop(ctl: DockingController, start, rate: float, overtime: float = 5.0, stuck=None):  # type: ignore[no-untyped-def]
    """Samples at k h from 0 and at t0 + tf; returns rows (t, x, y, theta, v, omega). With
    ``stuck = (t1, t2)`` the robot does not move over the holds that start in [t1, t2) (an
    obstacle)."""
    h = 1.0 / rate
    x, y, th = (float(c) for c in start)
    ctl.start(0.0, (x, y, th))
    tf = ctl.tf
    times = [k * h for k in range(math.floor(tf / h * (1 + 1e-12)) + 1)]
    if tf - times[-1] > 1e-9 * h:
        times.append(tf)
    rows = []
    k = 0
    t = 0.0
    while True:
        t = times[k] if k < len(times) else t + h
        v, w = ctl.sample_command(t, (x, y, th), h)
        rows.append((t, x, y, th, v, w))
        if k + 1 >= len(times) and (ctl.finished(t) or t > tf + overtime):
            break
        dt = times[k + 1] - t if k + 1 < len(times) else h
        if stuck is None or not stuck[0] <= t < stuck[1]:
            x, y, th = _arc(x, y, th, v, w, dt)
        k += 1
    return np.array(rows)


GOAL = (2.0, 1.0, 0.3)
LIM = Limits(v_max=0.6, omega_max=1.2)


def _final_error(rows: np.ndarray, goal) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    q = to_goal_frame(rows[-1, 1:4], goal)
    return math.hypot(q[0], q[1]), abs(math.remainder(q[2], 2 * math.pi))


def _arrival(rows: np.ndarray) -> float:
    moving = np.flatnonzero((rows[:, 4] != 0.0) | (rows[:, 5] != 0.0))
    return float(rows[moving[-1] + 1, 0]) if moving.size else 0.0


def test_registered_under_dock() -> None:
    assert CONTROLLERS["dock"] is DockingController
    ctl = make_controller("dock", tf=5.0, beta=0.75, goal=GOAL, direction="forward")
    assert isinstance(ctl, DockingController)


@pytest.mark.parametrize("direction", ["forward", "reverse"])
@pytest.mark.parametrize("start", [(0.0, 0.0, 0.3), (0.0, 0.0, math.pi), (4.0, 3.0, -2.0)])
def test_direction_is_kept_with_a_planned_turn_and_arrival_at_tf(direction, start) -> None:  # type: ignore[no-untyped-def]
    ctl = DockingController(tf=30.0, beta=0.75, goal=GOAL, direction=direction, limits=LIM)
    rows = _loop(ctl, start, 20.0)
    v = rows[:, 4]
    want = 1.0 if direction == "forward" else -1.0
    assert np.all(v * want >= 0.0)  # no wrong-way motion, ever
    assert ctl.fallbacks == 0
    turns = [p for p in ctl.phases if p.kind == "turn"]
    # law (19)'s sign is -sign(b1): a turn is planned exactly when the start drives the wrong way
    q = to_goal_frame(np.asarray(start), GOAL)
    b1 = (q[0] * math.cos(q[2]) + q[1] * math.sin(q[2])) / math.hypot(q[0], q[1])
    assert bool(turns) == ((b1 < 0) != (want > 0))
    for p in turns:  # the turn is on the spot: v = 0 and the position does not move
        inside = (rows[:, 0] >= p.t_start) & (rows[:, 0] < p.t_end)
        assert np.all(v[inside] == 0.0)
        assert np.all(rows[inside, 1:3] == rows[inside][0, 1:3])
    assert ctl.tf == 30.0
    pos, head = _final_error(rows, GOAL)
    assert pos < 1e-6 and head < 1e-3
    assert _arrival(rows) == pytest.approx(30.0, abs=1e-9)
    assert np.all(np.abs(v) <= 0.6 * (1 + 1e-9))
    assert np.all(np.abs(rows[:, 5]) <= 1.2 * (1 + 1e-9))


@pytest.mark.parametrize("direction", ["forward", "reverse"])
def test_straight_final_approach_along_the_goal_heading(direction: str) -> None:
    d = 0.5
    ctl = DockingController(
        tf=40.0, beta=0.75, goal=GOAL, direction=direction, approach=d, limits=LIM
    )
    rows = _loop(ctl, (0.0, -1.0, 1.0), 25.0)
    (appr,) = [p for p in ctl.phases if p.kind == "approach"]
    last = rows[rows[:, 0] >= appr.t_start]
    q = to_goal_frame(last[:, 1:4], GOAL)
    side = -1.0 if direction == "forward" else 1.0
    # the last d metres: on the goal's axis, heading along it, from x = -d (or +d) to 0. The
    # robot loop's terminal phase (always on, bounded feedback, last ~2 cm) follows the
    # design to ~1e-6 m and ~3e-4 rad on the ideal plant, then brings the heading home
    np.testing.assert_allclose(q[:, 1], 0.0, atol=d * 1e-4)
    np.testing.assert_allclose(np.remainder(q[:, 2] + math.pi, 2 * math.pi) - math.pi, 0, atol=1e-3)
    assert q[0, 0] == pytest.approx(side * d, abs=1e-9)
    assert np.all(np.diff(q[:, 0]) * -side >= -1e-12)  # monotone into the dock
    pos, head = _final_error(rows, GOAL)
    assert pos < 1e-5 and head < 1e-5  # the terminal phase's accuracy, as above
    assert _arrival(rows) == pytest.approx(40.0, abs=1e-9)


@pytest.mark.parametrize("approach", [0.0, 0.4])
@pytest.mark.parametrize("v_min", [0.03, 0.1])
def test_no_command_in_the_deadband_and_arrival_on_time(approach: float, v_min: float) -> None:
    rate = 20.0
    ctl = DockingController(
        tf=20.0,
        beta=0.75,
        goal=GOAL,
        direction="forward",
        approach=approach,
        v_min=v_min,
        limits=LIM,
    )
    rows = _loop(ctl, (0.0, 0.0, math.pi), rate)
    v = np.abs(rows[:, 4])
    assert not np.any((v > 0.0) & (v < v_min))  # nothing inside (0, v_min)
    assert np.all(rows[:, 4] >= 0.0)
    # on the design the creep ends exactly at tf: the arrival delay is 0, never positive
    assert _arrival(rows) <= 20.0 + 1e-9
    pos, head = _final_error(rows, GOAL)
    assert pos <= 0.5 * v_min / rate + 1e-9  # the stated deadband bound, v_min h / 2
    # on the straight approach the creep steers onto the goal line: its heading is closed
    # to far below the final alignment's tolerance (1 mrad), which then adds nothing
    assert head < (1e-5 if approach > 0 else 0.02)
    assert ctl.finished(rows[-1, 0])


@pytest.mark.parametrize(
    ("start", "direction"),
    [
        ((0.0, 0.0, 0.0), "reverse"),  # issue 12: landed with 1.6 mrad, aligned after tf
        ((2.0, 0.2793, -0.784), "reverse"),  # law (19)'s last arcs beyond omega_max: stalled
        ((2.7406, 0.6209, math.pi), "any"),  # its last arc cut by omega_max: 8 mrad left
        ((1.7550, 0.5944, -math.pi / 2), "any"),
    ],
)
def test_the_creep_lands_with_the_goal_heading_by_tf(start, direction) -> None:  # type: ignore[no-untyped-def]
    # tf the shortest feasible one (not a whole number of periods): the deadband adds no
    # time, and the heading at landing leaves nothing for the final alignment to do
    rate = 20.0
    ctl = DockingController(beta=0.75, goal=GOAL, direction=direction, v_min=0.04, limits=LIM)
    rows = _loop(ctl, start, rate)
    assert ctl.tf * rate % 1.0 > 1e-6  # tf is not on the sample grid
    v = np.abs(rows[:, 4])
    assert not np.any((v > 0.0) & (v < 0.04))
    assert np.all(v <= 0.6 * (1 + 1e-9)) and np.all(np.abs(rows[:, 5]) <= 1.2 * (1 + 1e-9))
    assert _arrival(rows) <= ctl.tf + 1e-9
    moving_after = (rows[:, 0] > ctl.tf - 1e-9) & ((rows[:, 4] != 0.0) | (rows[:, 5] != 0.0))
    assert not np.any(moving_after)  # no alignment sample after tf
    pos, head = _final_error(rows, GOAL)
    assert pos <= 0.5 * 0.04 / rate + 1e-9
    assert head <= ALIGN_TOL


def _circle_arc_length(pose, goal, sign: float) -> float:  # type: ignore[no-untyped-def]
    """Length of the circle arc from ``pose`` through the goal position, tangent to the
    direction of motion (``sign`` +1 forward, -1 backward): ``r delta / sin delta`` with
    ``delta`` the angle from that direction to the line to the goal."""
    q = to_goal_frame(np.asarray(pose, dtype=float), goal)
    r = math.hypot(q[0], q[1])
    heading = q[2] + (0.0 if sign > 0 else math.pi)
    delta = math.remainder(math.atan2(-q[1], -q[0]) - heading, 2 * math.pi)
    return r * (delta / math.sin(delta) if delta != 0.0 else 1.0)


@pytest.mark.parametrize("direction", ["forward", "reverse"])
def test_behind_the_design_the_delay_is_the_arc_left_at_tf_over_v_min(direction: str) -> None:
    # an obstacle holds the robot for the last second before tf: the creep continues past tf
    # at v_min (a little above: the landing is planned in whole samples at >= 1.02 v_min),
    # so the delay is the arc length left at tf over v_min, to within one period
    rate, v_min = 20.0, 0.05
    h = 1.0 / rate
    ctl = DockingController(
        tf=20.0, beta=0.75, goal=GOAL, direction=direction, v_min=v_min, limits=LIM
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)  # reverse: tf is stretched
        ctl.start(0.0, (0.0, 0.0, 0.3))
        tf = ctl.tf
        rows = _loop(ctl, (0.0, 0.0, 0.3), rate, stuck=(tf - 1.0, tf))
    at_tf = rows[np.flatnonzero(np.abs(rows[:, 0] - tf) < 1e-9)[0]]
    sign = 1.0 if direction == "forward" else -1.0
    length = _circle_arc_length(at_tf[1:4], GOAL, sign)
    assert length > 5 * v_min * h  # the obstacle did leave the robot behind
    delay = _arrival(rows) - tf
    assert length / (1.05 * v_min) - h <= delay <= length / v_min + 1e-9
    v = np.abs(rows[:, 4])
    assert not np.any((v > 0.0) & (v < v_min))
    assert np.all(rows[:, 4] * sign >= 0.0)
    pos, head = _final_error(rows, GOAL)
    assert pos <= 0.5 * v_min * h + 1e-9 and head <= ALIGN_TOL


def test_start_up_boost_keeps_the_curvature() -> None:
    ctl = DockingController(tf=20.0, beta=0.75, goal=GOAL, v_min=0.05)
    rows = _loop(ctl, (0.0, 0.0, 0.3), 20.0)
    moving = np.abs(rows[:, 4]) > 0
    assert np.abs(rows[moving, 4]).min() >= 0.05
    assert _final_error(rows, GOAL)[0] <= 0.5 * 0.05 / 20.0 + 1e-9


def test_too_short_tf_is_stretched_with_a_warning() -> None:
    ctl = DockingController(tf=1.0, beta=0.75, goal=GOAL, direction="forward", limits=LIM)
    with pytest.warns(LimitWarning, match="stretched"):
        ctl.start(0.0, (0.0, 0.0, math.pi))
    assert ctl.delay == pytest.approx(ctl.tf - 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        rows = _loop(ctl, (0.0, 0.0, math.pi), 20.0)
    assert np.all(np.abs(rows[:, 4]) <= 0.6 * (1 + 1e-9))
    assert _final_error(rows, GOAL)[0] < 1e-6


@pytest.mark.slow
@given(
    st.floats(-5.0, 5.0, **finite),
    st.floats(-5.0, 5.0, **finite),
    angles,
    st.sampled_from(["forward", "reverse", "any"]),
    st.sampled_from([0.0, 0.3]),
    st.sampled_from([0.0, 0.04]),
)
def test_random_docks(x, y, th, direction, approach, v_min) -> None:  # type: ignore[no-untyped-def]
    if math.hypot(x - GOAL[0], y - GOAL[1]) < 0.2:
        x += 1.0
    ctl = DockingController(
        beta=0.75, goal=GOAL, direction=direction, approach=approach, v_min=v_min, limits=LIM
    )
    rows = _loop(ctl, (x, y, th), 20.0)
    v = rows[:, 4]
    if direction != "any":
        want = 1.0 if direction == "forward" else -1.0
        assert np.all(v * want >= 0.0)
    else:  # law (19)'s own sign, fixed for the whole run
        assert np.all(v >= 0.0) or np.all(v <= 0.0)
    assert not np.any((np.abs(v) > 0) & (np.abs(v) < v_min))
    assert np.all(np.isfinite(rows))
    assert np.all(np.abs(v) <= 0.6 * (1 + 1e-9))
    assert np.all(np.abs(rows[:, 5]) <= 1.2 * (1 + 1e-9))
    pos, head = _final_error(rows, GOAL)
    assert pos <= 0.5 * v_min / 20.0 + 1e-9  # the deadband's bound; 0 without one
    assert head <= ALIGN_TOL
    if ctl.limited == 0:  # no creep arc beyond the limits: the deadband adds no time
        assert _arrival(rows) <= ctl.tf + 1e-9
    else:  # the landing may follow tf, the alignment runs within ALIGN_TIME past it
        assert _arrival(rows) <= ctl.tf + ALIGN_TIME + 1e-9


def test_plan_dock_sums_the_phases_shortest_times() -> None:
    start = (0.0, 0.0, math.pi)
    tf, phases = plan_dock(start, GOAL, 0.75, limits=LIM, direction="forward", approach=0.4)
    assert [k for k, _, _ in phases] == ["turn", "run", "approach"]
    # each phase's time is plan()'s for its own start and target, and they add up to tf
    a = start
    for _, target, dur in phases:
        assert dur == pytest.approx(plan(a, target, 0.75, v_max=0.6, omega_max=1.2).tf, rel=1e-9)
        a = target
    assert tf == pytest.approx(sum(d for _, _, d in phases), rel=1e-12)
    # the approach is 0.4 m straight along the dock heading
    assert phases[-1][2] == pytest.approx(plan(phases[1][1], GOAL, 0.75, v_max=0.6).tf)


def test_bad_parameters() -> None:
    with pytest.raises(TBGInputError, match="direction"):
        DockingController(tf=5.0, direction="sideways")
    with pytest.raises(TBGInputError, match="tf or limits"):
        DockingController()
    with pytest.raises(TBGInputError, match="v_min"):
        DockingController(tf=5.0, v_min=1.0, limits=Limits(v_max=0.5))
    with pytest.raises(TBGInputError, match="approach"):
        DockingController(tf=5.0, approach=-1.0)


@pytest.mark.parametrize("direction", ["forward", "reverse"])
@pytest.mark.parametrize(("gain_v", "gain_w"), [(1.0, 1.0), (1.2, 0.9), (0.85, 1.1)])
def test_docking_on_a_plant_that_lags_and_is_off_its_model(direction, gain_v, gain_w) -> None:  # type: ignore[no-untyped-def]
    # a plant acting one tick late at gain times the command (a robot's motors and slip):
    # the creep must stop where it passes the goal, not go round it and drive away (it
    # did: 0.1 m off at tf + 2 s), and close the heading on the straight approach
    h = 0.02
    ctl = DockingController(
        tf=15.0, beta=0.75, goal=GOAL, direction=direction, approach=0.3, v_min=0.05, limits=LIM
    )
    x, y, th = 0.0, 0.0, 0.3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)  # reverse: tf is stretched
        ctl.start(0.0, (x, y, th))
    acting = (0.0, 0.0)
    rows = []
    for k in range(round((ctl.tf + 2.0) / h) + 1):
        v, w = ctl.sample_command(k * h, (x, y, th), h)
        rows.append((k * h, x, y, th, v, w))
        x, y, th = _arc(x, y, th, gain_v * acting[0], gain_w * acting[1], h)
        acting = (v, w)
    arr = np.array(rows)
    sign = 1.0 if direction == "forward" else -1.0
    assert np.all(arr[:, 4] * sign >= 0.0)
    assert not np.any((np.abs(arr[:, 4]) > 0.0) & (np.abs(arr[:, 4]) < 0.05))
    for t in (ctl.tf + 2 * h, arr[-1, 0]):  # the bench's targets, and staying there
        k = int(np.searchsorted(arr[:, 0], t + 1e-9)) - 1
        q = to_goal_frame(arr[k, 1:4], GOAL)
        assert math.hypot(q[0], q[1]) <= 5e-3
        assert abs(math.remainder(q[2], 2 * math.pi)) <= math.radians(0.5)


@pytest.mark.slow
def test_docking_on_the_physics_bench_meets_the_bench_targets() -> None:
    """The two-wheel robot of the physics bench (torque-limited motors, a caster), docking
    forward, in reverse and either way with a straight approach and a motor deadband, ends
    within the bench's targets: 5 mm and 0.5 deg at tf + 2 periods and at tf + 1 s, within
    1 cm / 1 deg by tf + 0.1 s; never the wrong way, never in the deadband."""
    pytest.importorskip("pybullet", reason="the physics extra is not installed")
    physics = pytest.importorskip("tbgcontrol.physics", reason="the physics bench is not merged")
    Bench, diffbot = physics.Bench, physics.diffbot

    spec = diffbot()
    robot = DifferentialDrive(spec.wheel_radius, spec.track)
    goal = (1.0, 0.5, 0.4)
    lim = Limits(wheel_speed_max=0.8 * spec.wheel_speed_max, v_max=0.5, omega_max=2.0)
    runs = [
        ("forward", (0.0, 0.0, math.pi)),
        ("forward", (0.2, -0.4, 1.0)),
        ("reverse", (0.0, 0.0, math.pi)),  # a tf of 12 s is stretched for these two
        ("reverse", (0.2, -0.4, 1.0)),
        ("reverse", (2.0, 1.5, 0.0)),
        ("any", (-0.5, 1.0, -1.0)),
    ]
    for direction, start in runs:
        ctl = DockingController(
            tf=12.0,
            beta=0.75,
            goal=goal,
            direction=direction,
            approach=0.3,
            v_min=0.05,
            limits=lim,
            robot=robot,
        )
        with Bench(spec) as bench, warnings.catch_warnings():
            warnings.simplefilter("ignore", LimitWarning)
            res = bench.run(ctl, start, 50.0, 1.0, goal=goal)
        s = res.summary()
        assert s["finite"] == 1.0
        assert s["pos_tf2"] <= 5.0 and s["head_tf2"] <= 0.5, s
        assert s["pos_end"] <= 5.0 and s["head_end"] <= 0.5, s
        assert s["arrival"] <= 0.1, s
        assert s["peak_wheel"] <= spec.wheel_speed_max + 1e-9, s
        v = res.cmd[:, 0]
        if direction == "forward":
            assert np.all(v >= 0.0)
        elif direction == "reverse":
            assert np.all(v <= 0.0)
        assert not np.any((np.abs(v) > 0.0) & (np.abs(v) < 0.05))  # nothing in the deadband
