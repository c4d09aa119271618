"""The laws the bench compares, each with the same time budget.

:func:`bench_controller` builds the TBG robot loop (with the robot's geometry, its wheel
limit and the declared latency and noise) or a baseline. A baseline (Aicardi, polar, ...)
converges only asymptotically; its gains are scaled (:meth:`Controller.scaled`) so that on
the ideal unicycle, from the same start, it comes within 1% of ``r0`` of the goal at ``tf``
and stays there: the same time budget as the TBG run.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import positive_float, single_pose
from ..controllers import CONTROLLERS, Controller, make_controller
from ..errors import TBGInputError
from ..plant import DifferentialDrive
from ..robot import TBGRobotController
from ..robot.skid import SkidSteerController
from ..simulation import simulate
from .robots import RobotSpec

#: the fraction of r0 a baseline must reach at tf
BUDGET_FRACTION = 0.01
#: the bench's TBG controller plans with this fraction of the wheel limit (the rest is the
#: feedback's headroom)
HEADROOM = 0.9
#: tbg-skid: a robot still farther than 3/4 of the skid target (2 cm, 2 deg) from the goal
#: after the run starts a corrective run (the inner loop's ``retrigger``; at the target
#: itself a correction that ended 20.01 mm off was not corrected again); the record's
#: ``tf`` is then the corrected arrival and ``extra["tf_planned"]`` the planned one
SKID_RETRIGGER = (0.015, math.radians(1.5))


def time_to_fraction(ctl: Controller, start: ArrayLike, fraction: float = BUDGET_FRACTION) -> float:
    """First time (s) after which the ideal unicycle under ``ctl`` stays within
    ``fraction * r0`` of the goal (inf if not within 600 s)."""
    p0 = single_pose(start, "start")
    r0 = float(math.hypot(*(p0[:2] - ctl.goal[:2])))
    if r0 == 0.0:
        return 0.0
    t_end = 20.0
    while t_end <= 600.0:
        run = simulate(ctl, p0, t_end=t_end, dt=t_end / 4000.0)
        pg = run.pose_goal
        assert pg is not None
        r = np.hypot(pg[:, 0], pg[:, 1])
        out = np.flatnonzero(r > fraction * r0)
        if out.size == 0:
            return float(run.t[0])
        if out[-1] < r.size - 1:
            k = int(out[-1])  # linear interpolation of the crossing
            r1, r2 = r[k], r[k + 1]
            s = (r1 - fraction * r0) / (r1 - r2) if r1 != r2 else 1.0
            return float(run.t[k] + s * (run.t[k + 1] - run.t[k]))
        t_end *= 3.0
    return math.inf


def budgeted(name: str, start: ArrayLike, goal: ArrayLike, tf: float) -> Controller:
    """Baseline ``name`` with its gains scaled to reach 1% of ``r0`` at ``tf`` (s)."""
    tf = positive_float(tf, "tf")
    base = make_controller(name, goal=goal)
    t1 = time_to_fraction(base, start)
    if not math.isfinite(t1) or t1 <= 0.0:
        raise TBGInputError(f"{name!r} does not reach 1% of r0 from {tuple(start)!r}")  # type: ignore[arg-type]
    return base.scaled(t1 / tf)


def bench_controller(
    law: str,
    spec: RobotSpec,
    start: ArrayLike,
    goal: ArrayLike,
    tf: float,
    beta: float,
    *,
    rate: float,
    latency: int = 0,
    noise: tuple[float, float] | None = None,
    skid: tuple[float, float] | None = None,
    **tbg: Any,
) -> Controller | SkidSteerController:
    """The controller of one bench run.

    ``law`` ``"tbg"`` is :class:`TBGRobotController` told the robot's geometric radius and
    track, the robot's limits (:meth:`RobotSpec.limits`: its wheel speed limit, the wheel
    acceleration its motors give, the accelerations that would tip it, each of the latter
    halved) with ``headroom=HEADROOM``,
    ``latency`` (ticks) as seconds and the declared ``noise``; ``**tbg`` are further
    keywords of it. Any other name of :data:`~tbgcontrol.CONTROLLERS` is that baseline
    with the same time budget: the TBG run's ``tf`` (stretched as the TBG's would be).
    ``"tbg-skid"`` is :class:`~tbgcontrol.robot.skid.SkidSteerController` (the same limits,
    headroom, latency and noise) with ``skid = (offset, turn_gain)`` (from
    :func:`~tbgcontrol.physics.calibrate.calibrate_skid`), told whether the robot's driver
    servoes its yaw rate, and ``retrigger=SKID_RETRIGGER`` (a corrective run after ``tf``
    when the robot is still off by more than the skid target).
    ``"tbg-skid-learn"`` is the same told only the geometric radius and track: it learns
    ``(offset, turn_gain)`` on-line from the measured poses (``skid`` None).
    """
    # what every TBG loop of the bench is told: the geometry, the limits, latency and noise
    common: dict[str, Any] = {
        "goal": goal,
        "robot": DifferentialDrive(spec.wheel_radius, spec.track),
        "limits": spec.limits(),
        "latency": latency / positive_float(rate, "rate"),
        "noise": noise,
        "headroom": HEADROOM,
    }
    if law in ("tbg-skid", "tbg-skid-learn"):
        if (skid is None) != (law == "tbg-skid-learn"):
            raise TBGInputError(
                "law 'tbg-skid' needs skid=(offset, turn_gain); 'tbg-skid-learn' learns them"
            )
        return SkidSteerController(
            tf,
            beta,
            offset=None if skid is None else skid[0],
            turn_gain=None if skid is None else skid[1],
            yaw_servo=spec.yaw_servo is not None,
            **{**common, "retrigger": SKID_RETRIGGER, **tbg},
        )
    if law in ("tbg", "tbg-robot"):
        return TBGRobotController(tf, beta, **{**common, **tbg})
    if law not in CONTROLLERS:
        known = ", ".join(
            [
                "tbg",
                "tbg-skid",
                "tbg-skid-learn",
                *sorted(k for k in CONTROLLERS if k not in ("tbg", "tbg-robot")),
            ]
        )
        raise TBGInputError(f"--controller {law!r} is unknown; choose one of: {known}")
    return budgeted(law, start, goal, time_budget(spec, start, goal, tf, beta))


#: the laws that take measured wheel speeds (``wheels=``) when the bench gives them
READS_WHEELS = ("tbg", "tbg-robot", "tbg-skid", "tbg-skid-learn")


def reads_wheels(law: str, spec: RobotSpec, odometry: bool = False) -> bool:
    """Whether the bench gives ``law`` the measured wheel speeds on ``spec``.

    When asked (``odometry``) for the TBG loops; and always for ``"tbg-skid-learn"`` on a
    robot whose driver servoes its yaw rate: the driver changes the wheel speeds sent, so
    only the measured ones tell the turn gain (with the sent ones it stays 1: 2 of 16 runs
    of the yaw-servo Husky were within 2 cm and 2 deg at the planned arrival, 8 of 16 with
    the measured ones).
    """
    if law == "tbg-skid-learn" and spec.yaw_servo is not None:
        return True
    return bool(odometry) and law in READS_WHEELS


def time_budget(
    spec: RobotSpec, start: ArrayLike, goal: ArrayLike, tf: float, beta: float
) -> float:
    """The TBG run's ``tf`` (s): ``tf``, stretched by ``plan`` to the robot's limits
    (:meth:`RobotSpec.limits`, with the bench's headroom) as :class:`TBGRobotController`
    stretches it."""
    lim = spec.limits().scaled(HEADROOM)
    robot = DifferentialDrive(spec.wheel_radius, spec.track)
    return max(positive_float(tf, "tf"), lim.shortest_tf(start, goal, beta, robot))
