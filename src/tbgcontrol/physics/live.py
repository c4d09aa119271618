"""The bench robot driven by someone else's clock: commands in, pose and twist out.

:class:`LivePlant` is the physics bench as a plant for an outside loop (the ROS 2 simulated
robot, ``tbg ros-sim`` with ``plant:=physics``): a caller hands it ``(v, omega)`` commands
at the times they arrive and asks for the robot's state at any later time. It keeps a
physics clock of its own, ``t0 + k / physics_hz`` after ``k`` steps, and steps PyBullet
(:meth:`Bench.step`) up to the time asked for. A command given at ``t`` acts from the first
physics step at or after ``t + latency``, turned into wheel speeds by the robot's geometric
radius and track and sent through the bench's motor driver (:meth:`Bench.wheel_speeds`,
:meth:`Bench.drive`: clipped to ``wheel_speed_max``, torque-limited to ``max_torque``), as
:meth:`Bench.run` does. Nothing here waits: real time is the caller's business.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from .._validate import finite_float, nonnegative_float, positive_float, single_pose
from ..errors import TBGInputError
from .bench import Bench
from .robots import RobotSpec

#: slack on the physics clock's grid, in steps: a time within this of a step boundary is on it
_EPS = 1e-6


class LivePlant:
    """A bench robot stepped on demand; see the module docstring.

    Parameters
    ----------
    spec : RobotSpec
        The robot.
    start : array_like
        Start pose of the axle centre (m, m, rad).
    t0 : float
        Time of the start on the caller's clock, s.
    physics_hz : float
        Physics rate, Hz.
    latency : float
        A command given at ``t`` acts from ``t + latency``, s.
    lateral_friction : float
        Friction coefficient of the plane.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        spec: RobotSpec,
        start: Any,
        t0: float = 0.0,
        *,
        physics_hz: float = 1000.0,
        latency: float = 0.0,
        lateral_friction: float = 1.0,
    ) -> None:
        s0 = single_pose(start, "start")
        t0 = finite_float(t0, "t0")
        self.latency = nonnegative_float(latency, "latency")
        self.bench = Bench(spec, positive_float(physics_hz, "physics_hz"), lateral_friction)
        try:
            self.bench.reset((float(s0[0]), float(s0[1]), float(s0[2])))
        except BaseException:
            self.bench.close()
            raise
        self.dt = 1.0 / self.bench.physics_hz
        self.t0 = t0
        self.steps = 0
        #: the command acting now, ``(v, omega)`` as given (m/s, rad/s)
        self.cmd = (0.0, 0.0)
        #: the wheel speeds the driver sends now, ``(right, left)`` (rad/s)
        self.wheels = (0.0, 0.0)
        self._queue: deque[tuple[float, float, float]] = deque()
        p, c, b = self.bench.p, self.bench.cid, self.bench.body
        info = p.getDynamicsInfo(b, -1, physicsClientId=c)
        self._inertial = (info[3], info[4])  # the base frame -> centre of mass
        self._inv_inertial = p.invertTransform(info[3], info[4])

    def __enter__(self) -> LivePlant:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect the physics server."""
        self.bench.close()

    @property
    def spec(self) -> RobotSpec:
        """The robot."""
        return self.bench.spec

    @property
    def t(self) -> float:
        """Time of the physics state, s (on the caller's clock: ``t0 + steps / physics_hz``)."""
        return self.t0 + self.steps * self.dt

    def _step_of(self, t: float) -> int:
        """The first step boundary at or after ``t`` (s), as a step count."""
        return max(0, math.ceil((t - self.t0) / self.dt - _EPS))

    def command(self, t: float, v: float, w: float) -> None:
        """Take the command ``(v [m/s], omega [rad/s])`` given at ``t`` (s).

        It acts from the first physics step at or after ``t + latency`` until the next
        command acts. A non-finite one is refused with :class:`TBGInputError`.
        """
        v, w = float(v), float(w)
        if not (math.isfinite(v) and math.isfinite(w)):
            raise TBGInputError(f"command (v, omega) must be finite, got ({v!r}, {w!r})")
        self.advance(t)
        self._queue.append((t + self.latency, v, w))

    def _apply_due(self) -> None:
        while self._queue and self._step_of(self._queue[0][0]) <= self.steps:
            _, v, w = self._queue.popleft()
            self.cmd = (v, w)
            self.wheels = self.bench.drive(*self.bench.wheel_speeds(v, w))

    def advance(self, t: float) -> float:
        """Step the physics to the last step boundary at or before ``t`` (s); returns its
        time (:attr:`t`). A time before :attr:`t` steps nothing."""
        t = float(t)
        if not math.isfinite(t):
            raise TBGInputError(f"time t must be finite, got {t!r}")
        target = math.floor((t - self.t0) / self.dt + _EPS)
        while self.steps < target:
            self._apply_due()
            n = target - self.steps
            if self._queue:  # stop at the next command's step
                n = min(n, max(1, self._step_of(self._queue[0][0]) - self.steps))
            self.bench.step(n)
            self.steps += n
        self._apply_due()
        return self.t

    def pose(self) -> tuple[float, float, float]:
        """True pose of the axle centre now (at :attr:`t`): ``(x [m], y [m], theta [rad])``."""
        return self.bench.state()[0]

    def odometry(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """The pose of the axle centre (as :meth:`pose`) and its twist in the robot's frame:
        ``(v_x [m/s], v_y [m/s], omega_z [rad/s])``, ``v_y`` the sideways slip."""
        p, c, b = self.bench.p, self.bench.cid, self.bench.body
        pos, orn = p.getBasePositionAndOrientation(b, physicsClientId=c)
        lin, ang = p.getBaseVelocity(b, physicsClientId=c)  # of the centre of mass, world
        axle, lorn = p.multiplyTransforms(pos, orn, *self._inv_inertial)
        # the axle centre moves at v_com + omega x (p_axle - p_com)
        rx, ry, rz = axle[0] - pos[0], axle[1] - pos[1], axle[2] - pos[2]
        vw = (
            lin[0] + ang[1] * rz - ang[2] * ry,
            lin[1] + ang[2] * rx - ang[0] * rz,
            lin[2] + ang[0] * ry - ang[1] * rx,
        )
        m = p.getMatrixFromQuaternion(lorn)  # row-major R: body -> world
        vb = tuple(m[0 + i] * vw[0] + m[3 + i] * vw[1] + m[6 + i] * vw[2] for i in range(3))
        wz = m[2] * ang[0] + m[5] * ang[1] + m[8] * ang[2]
        _, _, yaw = p.getEulerFromQuaternion(lorn)
        pose = (float(axle[0]), float(axle[1]), float(yaw))
        return pose, (float(vb[0]), float(vb[1]), float(wz))

    def set_pose(self, t: float, pose: Any) -> None:
        """Move the robot at ``t`` (s) to ``pose`` (m, m, rad) at its current height, at rest
        (a push); the wheel motors keep their command."""
        x, y, th = (float(a) for a in single_pose(pose, "pose"))
        self.advance(t)
        p, c, b = self.bench.p, self.bench.cid, self.bench.body
        pos, orn = p.getBasePositionAndOrientation(b, physicsClientId=c)
        axle, _ = p.multiplyTransforms(pos, orn, *self._inv_inertial)
        q = p.getQuaternionFromEuler((0.0, 0.0, th))
        com, com_orn = p.multiplyTransforms((x, y, axle[2]), q, *self._inertial)
        p.resetBasePositionAndOrientation(b, com, com_orn, physicsClientId=c)
        p.resetBaseVelocity(b, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=c)
