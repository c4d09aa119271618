"""A start 0.3 m behind the goal facing away, at 20 Hz with declared latency (slow: the engine).

The run ends in a fast reverse spin on the spot; a robot that lags its commands (inertia,
tyre slip) drifts aside the reference in it, and once it has almost stopped the feedback
cannot close a lateral offset any more. The heavy, big-wheel, weak-motor and 12 kg robots
ended 5.8-7.6 mm off at tf + 2 periods (issue target 5 mm) until the reference tracking
was made tighter while the limits are far. These robots are none of those, nor any other
test's: the issue's targets on the corner where those missed.
"""

from __future__ import annotations

from typing import Any

import pytest

pytest.importorskip(
    "pybullet", reason="the physics extra is not installed (pip install 'tbgcontrol[physics]')"
)

from tbgcontrol.physics import Bench, diffbot
from tbgcontrol.physics.table import STARTS, Case, meets, run_case

pytestmark = pytest.mark.slow

BEHIND = "0.3 m behind, facing away (-0.3, 0, pi)"

#: two-wheel robots no other test drives (with the slower tracking everywhere they ended
#: 5.7-7.0 mm off at tf = 4 s with 2 ticks, big9 5.9 mm with 1 tick)
ROBOTS: dict[str, dict[str, Any]] = {
    "heavy16": dict(mass=16.0, max_torque=3.0),
    "big9": dict(mass=9.0, wheel_radius=0.075, track=0.42, wheel_speed_max=22.0),
    "weak07": dict(max_torque=0.7, track=0.34),
}


@pytest.mark.parametrize(("tf", "latency"), [(4.0, 1), (4.0, 2), (6.0, 2)])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_behind_the_goal_at_20_hz(name: str, tf: float, latency: int) -> None:
    assert BEHIND in STARTS
    spec = diffbot(name=name, **ROBOTS[name])
    with Bench(spec) as bench:
        res = run_case(Case(name, BEHIND, tf, 20.0, latency, "tbg"), spec, bench)
    s = res.summary()
    # 5 mm / 0.5 deg at tf + 2 periods and at tf + 1 s
    assert s["pos_tf2"] <= 5.0 and s["head_tf2"] <= 0.5, s
    assert s["pos_end"] <= 5.0 and s["head_end"] <= 0.5, s
    # within 1 cm / 1 deg for good by tf + 0.1 s
    e, hd = res.errors()
    after = res.t >= res.tf + 0.1 - 1e-9
    assert after.any()
    assert e[after].max() <= 0.01 and hd[after].max() <= 0.0174533, s
    # finite, inside the wheel limit, upright (the table's own check agrees)
    assert meets(s, spec.wheel_speed_max), s
    assert res.extra["stats"]["fallback"] == 0
