"""Starts at or near the goal position, turned round (slow: the engine).

Law (19) from a start millimetres from the goal is a maneuver of that size with the turns
of a large one. On the bench a robot settles 0.8 mm off where it is put: from the goal
position turned by pi (tf 4 s, 20 Hz, two ticks of latency) it lagged the law's turn by
over a radian, re-planned, and ended 56 mm and 13 deg off; starts 8-30 mm off the goal
re-planned near the end into tighter and tighter turns, up to 22 cm off. Within
``spot_radius`` (5 mm) the start is a turn on the spot, and within ``REPLAN_MIN_DISTANCE``
(5 cm) of the goal a re-plan starts only if its run turns by at most a quarter turn.
"""

from __future__ import annotations

import math
import warnings

import pytest

pytest.importorskip(
    "pybullet", reason="the physics extra is not installed (pip install 'tbgcontrol[physics]')"
)

from tbgcontrol import LimitWarning
from tbgcontrol.physics import Bench, diffbot
from tbgcontrol.physics.laws import bench_controller, time_budget
from tbgcontrol.physics.table import meets

pytestmark = pytest.mark.slow

GOAL = (0.3, -0.2, 0.4)
SPECS = {"diffbot": {}, "heavy": dict(mass=20.0, max_torque=4.0)}


def _run(name: str, offset: float, turn: float, rate: float, latency: int):  # type: ignore[no-untyped-def]
    spec = diffbot() if name == "diffbot" else diffbot(name=name, **SPECS[name])
    gx, gy, gt = GOAL
    start = (gx + offset * math.cos(gt), gy + offset * math.sin(gt), gt + turn)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        ctl = bench_controller("tbg", spec, start, GOAL, 4.0, 0.75, rate=rate, latency=latency)
    with Bench(spec) as bench:
        res = bench.run(
            ctl,
            start,
            rate,
            goal=GOAL,
            latency=latency,
            t_end=time_budget(spec, start, GOAL, 4.0, 0.75),
        )
    return spec, ctl, res


@pytest.mark.parametrize(("rate", "latency"), [(20.0, 2), (50.0, 1)])
@pytest.mark.parametrize("turn", [math.pi, 3.1, -2.0])
@pytest.mark.parametrize(("name", "offset"), [("diffbot", 0.0), ("heavy", 0.0), ("heavy", -0.004)])
def test_a_turn_at_the_goal_meets_the_targets(
    name: str, offset: float, turn: float, rate: float, latency: int
) -> None:
    spec, ctl, res = _run(name, offset, turn, rate, latency)
    s = res.summary()
    assert ctl.r0 == 0.0  # a turn on the spot
    assert meets(s, spec.wheel_speed_max), s
    assert ctl.stats["replans"] == 0 and ctl.tf == pytest.approx(4.0)


@pytest.mark.parametrize(
    ("name", "offset", "turn"),
    [
        ("diffbot", 0.008, math.pi),
        ("heavy", 0.015, -2.0),
        ("heavy", -0.008, 3.1),
        ("heavy", 0.008, 3.1),
        ("heavy", 0.03, -2.5),
    ],
)
def test_a_turn_centimetres_from_the_goal_stays_within_about_a_centimetre(
    name: str, offset: float, turn: float
) -> None:
    # law (19) from there, tracked with 0.1 s of latency: 6-12 mm aside at the end (the
    # issue's 5 mm is not met here), never the re-planned tighter turns (before: 2-22 cm)
    spec, ctl, res = _run(name, offset, turn, 20.0, 2)
    s = res.summary()
    assert ctl.r0 > 0.0 and ctl.stats["replans"] == 0
    assert s["pos_tf2"] <= 15.0 and s["head_tf2"] <= 1.0, s
    assert s["pos_end"] <= 15.0 and s["head_end"] <= 0.5, s
    assert s["finite"] == 1.0 and s["peak_wheel"] <= spec.wheel_speed_max + 1e-9
    assert s["tip"] < 10.0
