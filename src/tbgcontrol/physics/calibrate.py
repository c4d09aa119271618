"""A skid steer's calibration drive on the bench: its no-slip point and the turn it makes.

:func:`calibrate_skid` drives the robot through a short fixed pattern (no controller, as
a user would before the first run on a new floor), records the measured poses and wheel
speeds and fits :func:`~tbgcontrol.robot.skid.fit_skid_steer` to them: the
``(offset, turn_gain)`` a :class:`~tbgcontrol.robot.skid.SkidSteerController` is given.
Only what a robot's own sensors give is used (pose, wheel encoders).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import positive_float
from ..robot.skid import fit_skid_steer
from .bench import Bench

#: the pattern: (duration [s], v [fraction of the top speed], turn [fraction of the top
#: geometric turn]); the first two turn on the spot at the wheel limit (the turn gain),
#: the rest drive on moderate curves both ways (the no-slip point)
PATTERN = (
    (3.0, 0.0, 1.0),
    (3.0, 0.0, -1.0),
    (2.5, 0.3, 0.15),
    (2.5, 0.3, -0.15),
    (2.5, -0.3, 0.15),
)
#: seconds of each segment left out of the fit (the turn building up)
SETTLE = 1.0
#: the turn gain planned with is this fraction of the fitted one: where a design ends in
#: a hard turn at low speed (the turn on the spot that brings the heading home), the
#: Husky creeps sideways and along while turning near its limit; with the fitted gain
#: itself it ended 18.5 cm off from (1.5, -1, 2) on friction 0.6 (50 Hz), with 3/4 of it
#: 4 mm (the other starts: 1-21 mm either way)
TURN_MARGIN = 0.75


def calibrate_skid(bench: Bench, rate: float = 50.0) -> tuple[float, float]:
    """``(offset [m], turn_gain)`` of the bench's robot, from :data:`PATTERN`.

    The turn gain is fitted on the on-the-spot turns at the wheel limit (what the robot
    turns at least when its wheels are at their limit), times :data:`TURN_MARGIN`; the
    offset on the curves.
    """
    h = 1.0 / positive_float(rate, "rate")
    sub = max(1, round(bench.physics_hz * h))
    spec = bench.spec
    top = spec.wheel_speed_max
    v_top = top * spec.wheel_radius
    w_top = 2.0 * top * spec.wheel_radius / spec.track
    bench.reset((0.0, 0.0, 0.0))
    segs: list[dict[str, Any]] = []
    t = 0.0
    for dur, fv, fw in PATTERN:
        rec: dict[str, list[Any]] = {"t": [], "p": [], "w": []}
        n = round(dur / h)
        for k in range(n):
            pose, _, _, wheels = bench.state()
            if k * h >= SETTLE:
                rec["t"].append(t)
                rec["p"].append(pose)
                rec["w"].append(wheels)
            bench.drive(*bench.wheel_speeds(fv * v_top, fw * w_top))
            bench.advance(sub)
            t += h
        segs.append({k: np.array(v) for k, v in rec.items()})
    r, b = spec.wheel_radius, spec.track
    gains = [fit_skid_steer(s["t"], s["p"], s["w"], r, b)[1] for s in segs[:2]]
    offsets = [fit_skid_steer(s["t"], s["p"], s["w"], r, b)[0] for s in segs[2:]]
    return float(np.mean(offsets)), TURN_MARGIN * float(min(gains))
