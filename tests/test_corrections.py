"""After ``tf``: corrective runs on a push, and their end when the robot keeps missing."""

from __future__ import annotations

import itertools
import math

import pytest

from tbgcontrol import TBGInputError, TBGRobotController
from tbgcontrol.plant import arc

H = 0.02  # s
TOL = (0.01, 0.05)  # m, rad


def drive(loop, pose, t0: float, t1: float, gain: float = 1.0):  # type: ignore[no-untyped-def]
    """Ticks from ``t0`` to ``t1`` (s) on the exact unicycle that makes ``gain`` times each
    command (0: a robot that does not move); returns the last pose."""
    t = t0
    while t < t1 - 1e-9:
        v, w = loop.sample_command(t, pose, H)
        assert math.isfinite(v) and math.isfinite(w)
        pose = arc(*pose, gain * v, gain * w, H)
        t += H
    return pose


def scaled(pose) -> float:  # type: ignore[no-untyped-def]
    return max(math.hypot(pose[0], pose[1]) / TOL[0], abs(pose[2]) / TOL[1])


def test_a_robot_that_does_not_move_is_corrected_max_corrections_times() -> None:
    # motors dead: every corrective run ends where it began, 0.3 m off
    loop = TBGRobotController(1.0, 0.75, retrigger=TOL)
    stuck = (-0.3, 0.0, 0.0)
    loop.start(0.0, stuck)
    drive(loop, stuck, 0.0, 30.0, gain=0.0)
    assert loop.runs == 1 + 3 and loop.corrections == 3  # MAX_CORRECTIONS
    assert loop.stats["corrections_stopped"] == 1
    # it holds: found a little farther off (not twice as far) it is not corrected
    drive(loop, (-0.5, 0.0, 0.0), 30.0, 40.0, gain=0.0)
    assert loop.runs == 4
    # pushed more than twice as far as where it stopped, and moving again: corrected, and
    # it arrives (on gains it learned while stuck: within the tolerance, not exactly)
    pose = drive(loop, (-0.7, 0.2, 0.0), 40.0, 60.0)
    assert loop.runs == 5 and scaled(pose) < 0.5 and loop.corrections == 0
    # found on target, the count starts again
    drive(loop, (-0.3, 0.1, 0.0), 60.0, 90.0, gain=0.0)
    assert loop.runs == 5 + 3 and loop.stats["corrections_stopped"] == 2


def test_a_robot_that_keeps_missing_is_corrected_max_corrections_times() -> None:
    # a robot that makes a tenth of each command (nothing learned): every run ends
    # closer, none within the tolerance
    for n in (1, 2, 3):
        loop = TBGRobotController(1.0, 0.75, retrigger=TOL, max_corrections=n, learn_slip=False)
        pose = (-0.5, 0.2, 0.0)
        loop.start(0.0, pose)
        ends = []
        t = 0.0
        while t < 30.0:
            runs = loop.runs
            pose = drive(loop, pose, t, t + H, gain=0.1)
            t += H
            if loop.runs != runs:
                ends.append(scaled(pose))
        assert loop.runs == 1 + n and loop.stats["corrections_stopped"] == 1
        ends.append(scaled(pose))  # where it holds
        assert all(b < a for a, b in itertools.pairwise(ends))  # each run ended closer
        assert ends[-1] > 1.0


def test_pushes_that_are_corrected_on_target_never_run_out() -> None:
    loop = TBGRobotController(2.0, 0.75, retrigger=TOL, max_corrections=1)
    pose = (-0.5, 0.3, 0.2)
    loop.start(0.0, pose)
    t = 0.0
    for k in range(6):  # more pushes than max_corrections: each one ends on target
        pose = drive(loop, pose, t, t + 6.0)
        assert math.hypot(pose[0], pose[1]) < 1e-6 and abs(pose[2]) < 1e-6
        assert loop.runs == 1 + k
        pose = (pose[0] + 0.05, pose[1] - 0.04, pose[2] + 0.1)  # pushed
        t += 6.0
    assert loop.stats["corrections_stopped"] == 0


def test_the_count_is_per_start() -> None:
    loop = TBGRobotController(1.0, 0.75, retrigger=TOL)
    loop.start(0.0, (-0.3, 0.0, 0.0))
    drive(loop, (-0.3, 0.0, 0.0), 0.0, 20.0, gain=0.0)
    assert loop.runs == 1 + 3 and loop.stats["corrections_stopped"] == 1
    loop.start(20.0, (-0.3, 0.0, 0.0))
    assert loop.stats["corrections_stopped"] == 0 and loop.corrections == 0
    drive(loop, (-0.3, 0.0, 0.0), 20.0, 40.0, gain=0.0)
    assert loop.runs == 4 + 1 + 3 and loop.stats["corrections_stopped"] == 1


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "3", None])
def test_max_corrections_must_be_a_positive_integer(bad: object) -> None:
    with pytest.raises(TBGInputError, match="max_corrections"):
        TBGRobotController(1.0, 0.75, retrigger=TOL, max_corrections=bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad_t", [None, [0.0], float("nan"), "x", float("inf")])
def test_sample_command_names_a_bad_time(bad_t: object) -> None:
    loop = TBGRobotController(1.0, 0.75)
    loop.start(0.0, (-0.3, 0.0, 0.0))
    with pytest.raises(TBGInputError, match=r"^t must"):
        loop.sample_command(bad_t, (-0.3, 0.0, 0.0), H)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"robot": "x"}, "robot"),
        ({"retrigger": (1.0,)}, "retrigger"),
        ({"retrigger": 5}, "retrigger"),
    ],
)
def test_constructor_names_a_bad_argument(kwargs: dict, name: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(TBGInputError, match=name):
        TBGRobotController(1.0, 0.75, **kwargs)


def run_scripted(loop, pose, ends, t_end: float = 60.0):  # type: ignore[no-untyped-def]
    """A robot that stays where it is put: each corrective run "ends" at the next of
    ``ends`` (m behind the goal); returns the last pose."""
    loop.start(0.0, pose)
    t, runs = 0.0, loop.runs
    while t < t_end:
        loop.sample_command(t, pose, H)
        if loop.runs != runs:  # a corrective run began: where it will end
            runs = loop.runs
            pose = (-next(ends), 0.0, 0.0)
        t += H
    return pose


def test_past_max_corrections_it_stops_at_the_closest_end() -> None:
    # a robot that stays where it is put; each run "ends" where the test puts it: the run
    # at 5 cm, then its corrections at 6, 4, 7, 3, 8 cm. After 3 (6, 4, 7) the end is not
    # the closest so far (4): one more, which ends at 3 cm, the closest: it stops there
    ends = iter([0.06, 0.04, 0.07, 0.03, 0.08, 0.02])
    loop = TBGRobotController(1.0, 0.75, retrigger=TOL, learn_slip=False)
    pose = run_scripted(loop, (-0.05, 0.0, 0.0), ends)
    assert loop.runs == 1 + 4 and loop.stats["corrections_stopped"] == 1
    assert pose == (-0.03, 0.0, 0.0)


def test_corrections_stop_after_three_times_max_corrections() -> None:
    # every end farther than the one before: never the closest, so at most 3 x 2 of them
    ends = iter(0.05 + 0.01 * k for k in range(1, 20))
    loop = TBGRobotController(1.0, 0.75, retrigger=TOL, max_corrections=2, learn_slip=False)
    run_scripted(loop, (-0.05, 0.0, 0.0), ends)
    assert loop.runs == 1 + 6 and loop.stats["corrections_stopped"] == 1
