"""The physics plant of ``tbg ros-sim`` (``plant:=physics``): can it keep real time?

``rows(quick)`` returns the rows for benchmarks/run.py. The value is the CPU time one
simulated second costs :class:`tbgcontrol.physics.live.LivePlant` driven as the simulated
robot node drives it (a command every 20 ms, odometry every 10 ms, physics at 1 kHz); real
time needs it well below 1 s per s on a shared core. The yardstick is PyBullet alone on the
same URDF, stepped and read with the same calls at the same rates, without tbgcontrol; the
ratio is the plant's overhead over the engine. CPU time (``time.process_time``), best of a
few repeats: the machine is shared.

Run alone: ``python benchmarks/bench_rosphys.py [--quick]``.
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

URDF = Path(__file__).resolve().parents[1] / "src" / "tbgcontrol" / "physics" / "robots"


def _live(robot: str, seconds: float) -> float:
    """CPU s per simulated s of the live plant under the node's pattern of calls."""
    from tbgcontrol.physics import diffbot, husky
    from tbgcontrol.physics.live import LivePlant

    spec = diffbot() if robot == "diffbot" else husky()
    with LivePlant(spec, (-1.0, 0.5, 0.3)) as plant:
        c0 = time.process_time()
        for k in range(round(seconds * 100)):
            t = k * 0.01
            if k % 2 == 0:
                plant.command(t, 0.4, 0.6 * math.sin(t))
            plant.advance(t)
            plant.odometry()
        return (time.process_time() - c0) / seconds


def _raw(robot: str, seconds: float) -> float:
    """The yardstick: PyBullet alone, the same world, calls and rates (no tbgcontrol)."""
    import pybullet as p  # type: ignore[import-not-found,import-untyped,unused-ignore]
    import pybullet_data  # type: ignore[import-untyped,unused-ignore]

    c = p.connect(p.DIRECT)
    try:
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setTimeStep(0.001, physicsClientId=c)
        data = pybullet_data.getDataPath()
        p.loadURDF(os.path.join(data, "plane.urdf"), physicsClientId=c)
        if robot == "diffbot":
            path, z, r, track, force = str(URDF / "diffbot.urdf"), 0.052, 0.05, 0.30, 2.0
        else:
            path, z, r, track, force = (
                os.path.join(data, "husky", "husky.urdf"), 0.02, 0.17775, 0.5708, 40.0
            )  # fmt: skip
        b = p.loadURDF(path, (-1.0, 0.5, z), physicsClientId=c)
        wheels = [
            j
            for j in range(p.getNumJoints(b, physicsClientId=c))
            if b"wheel" in p.getJointInfo(b, j, physicsClientId=c)[1]
        ]
        right = [j for j in wheels if b"right" in p.getJointInfo(b, j, physicsClientId=c)[1]]
        for _ in range(300):
            p.stepSimulation(physicsClientId=c)
        c0 = time.process_time()
        for k in range(round(seconds * 100)):
            t = k * 0.01
            if k % 2 == 0:
                w = 0.6 * math.sin(t)
                for j in wheels:
                    side = 1.0 if j in right else -1.0
                    p.setJointMotorControl2(
                        b, j, p.VELOCITY_CONTROL, targetVelocity=(0.4 + side * 0.5 * track * w) / r,
                        force=force, physicsClientId=c,
                    )  # fmt: skip
            for _ in range(10):
                p.stepSimulation(physicsClientId=c)
            p.getBasePositionAndOrientation(b, physicsClientId=c)
            p.getBaseVelocity(b, physicsClientId=c)
        return (time.process_time() - c0) / seconds
    finally:
        p.disconnect(c)


def rows(quick: bool) -> list[dict[str, object]]:
    """The benchmark rows (see the module docstring)."""
    seconds, repeat = (1.0, 2) if quick else (3.0, 3)
    out: list[dict[str, object]] = []
    for robot in ("diffbot", "husky"):
        live = min(_live(robot, seconds) for _ in range(repeat))
        raw = min(_raw(robot, seconds) for _ in range(repeat))
        out.append(
            {
                "name": f"ros-sim plant:=physics, {robot}: CPU per simulated second",
                "value": live,
                "unit": "s/s",
                "yardstick": "PyBullet alone, same URDF, calls and rates",
                "yardstick_value": raw,
                "ratio": live / raw,
                "target": "value < 0.3 (real time on a shared core); ratio < 1.5",
                "note": "1 kHz physics, cmd every 20 ms, odom every 10 ms; CPU time",
            }
        )
    return out


if __name__ == "__main__":
    for row in rows("--quick" in sys.argv):
        print(f"\n{row}")
