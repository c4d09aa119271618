"""The physics bench: a wheeled robot on a plane in PyBullet, a controller in closed loop.

Why PyBullet: it installs from the package index as one wheel with no system libraries,
ships ``pybullet_data`` with the Husky (a real 4-wheel skid steer) and a plane, runs
headless (``DIRECT``), and its velocity motors with a force limit are exactly a
torque-limited velocity servo. MuJoCo would serve as well but ships no such robot.

One run (:meth:`Bench.run`): physics at ``physics_hz`` (1 kHz by default); every
``1/rate`` s the bench reads the true pose of the axle centre (the base frame), adds
Gaussian noise if asked (seeded), asks the controller for a command, turns it into wheel
speeds with the geometric radius and track and sends them to the wheel motors through a
FIFO of ``latency`` ticks; the motor driver clips them to the robot's ``wheel_speed_max``
(for every law; the record keeps what was commanded). It records the true pose, the
measurement, the command, the commanded and measured wheel speeds and roll and pitch at
every tick.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._progress import Progress, report
from .._validate import FloatArray, nonnegative_float, positive_float, seed_value, single_pose
from ..errors import TBGInputError
from ..io import write_csv
from .robots import RobotSpec

#: Control samples between two progress reports of :meth:`Bench.run`.
_REPORT_EVERY = 10

#: the columns of :meth:`RunResult.write_csv`
COLUMNS = (
    "t", "x", "y", "theta", "x_meas", "y_meas", "theta_meas", "v", "omega",
    "wheel_right_cmd", "wheel_left_cmd", "wheel_right", "wheel_left", "roll_deg", "pitch_deg",
    "pos_error", "heading_error",
)  # fmt: skip


@contextlib.contextmanager
def quiet_c_output() -> Iterator[None]:
    """Send what C code prints on file descriptors 1 and 2 to the null device meanwhile.

    PyBullet prints its build time on stderr when imported and a line per link without
    inertia on stdout when loading the Husky; a command's output (and its one-line errors)
    must not carry them. Python's own streams are flushed first.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no such descriptors (an embedded interpreter): nothing to hide
        yield
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def require_pybullet() -> Any:
    """Import pybullet, or raise ImportError saying how to get it."""
    try:
        with quiet_c_output():
            import pybullet  # type: ignore[import-not-found,import-untyped,unused-ignore]
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the physics bench needs PyBullet: pip install 'tbgcontrol[physics]'"
        ) from exc
    return pybullet


@dataclass
class RunResult:
    """One bench run, sampled at the control ticks.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Tick times, s (0 at the start).
    pose : ndarray, shape (n, 3)
        True world pose of the axle centre at each tick (m, m, rad).
    meas : ndarray, shape (n, 3)
        The pose the controller was given.
    cmd : ndarray, shape (n, 2)
        ``(v, omega)`` the controller returned (m/s, rad/s).
    wheel_cmd : ndarray, shape (n, 2)
        ``(right, left)`` wheel speeds of that command, rad/s (sent ``latency`` ticks later).
    wheel_meas : ndarray, shape (n, 2)
        Measured wheel speeds at the tick, rad/s.
    roll, pitch : ndarray, shape (n,)
        Tip angles, degrees.
    goal : tuple
    tf : float
        Arrival time of the run (the controller's, after any stretch or re-plan), s.
    rate : float
        Control rate, Hz.
    """

    t: FloatArray
    pose: FloatArray
    meas: FloatArray
    cmd: FloatArray
    wheel_cmd: FloatArray
    wheel_meas: FloatArray
    roll: FloatArray
    pitch: FloatArray
    goal: tuple[float, float, float]
    tf: float
    rate: float
    extra: dict[str, Any] = field(default_factory=dict)

    def errors(self) -> tuple[FloatArray, FloatArray]:
        """Position (m) and absolute heading (rad) errors at every tick."""
        dx = self.pose[:, 0] - self.goal[0]
        dy = self.pose[:, 1] - self.goal[1]
        dth = (self.pose[:, 2] - self.goal[2] + math.pi) % (2 * math.pi) - math.pi
        return np.hypot(dx, dy), np.abs(dth)

    def at(self, time: float) -> tuple[float, float]:
        """Errors (m, rad) at the last tick at or before ``time`` (s)."""
        e, h = self.errors()
        k = int(np.searchsorted(self.t, time + 1e-9, side="right")) - 1
        k = min(max(k, 0), self.t.size - 1)
        return float(e[k]), float(h[k])

    def arrival(self, pos_tol: float = 0.01, head_tol: float = math.radians(1.0)) -> float:
        """First time (s) from which the robot stays within both tolerances (inf: never)."""
        e, h = self.errors()
        bad = np.flatnonzero((e > pos_tol) | (h > head_tol))
        if bad.size == 0:
            return float(self.t[0])
        if bad[-1] == self.t.size - 1:
            return math.inf
        return float(self.t[bad[-1] + 1])

    def summary(self) -> dict[str, float]:
        """The bench's figures of merit.

        ``pos_tf2`` / ``head_tf2``: errors (mm, deg) at ``tf`` + 2 periods; ``pos_end`` /
        ``head_end``: at ``tf`` + 1 s (or the last tick); ``arrival``: time within 1 cm
        and 1 deg for good, minus ``tf`` (s); ``peak_wheel``: largest commanded wheel
        speed (rad/s); ``tip``: largest roll or pitch (deg); ``finite``: 1 if every command
        was finite.
        """
        h = 1.0 / self.rate
        e2, h2 = self.at(self.tf + 2 * h)
        e1, h1 = self.at(min(self.tf + 1.0, float(self.t[-1])))
        finite = bool(np.all(np.isfinite(self.cmd)))
        peak = float(np.max(np.abs(self.wheel_cmd))) if finite else math.inf
        return {
            "pos_tf2": 1e3 * e2,
            "head_tf2": math.degrees(h2),
            "pos_end": 1e3 * e1,
            "head_end": math.degrees(h1),
            "arrival": self.arrival() - self.tf,
            "peak_wheel": peak,
            "tip": float(np.max(np.maximum(np.abs(self.roll), np.abs(self.pitch)))),
            "finite": 1.0 if finite else 0.0,
        }

    def table(self) -> FloatArray:
        """The run as one row per tick, columns :data:`COLUMNS`."""
        e, h = self.errors()
        cols = [
            self.t[:, None], self.pose, self.meas, self.cmd, self.wheel_cmd, self.wheel_meas,
            self.roll[:, None], self.pitch[:, None], e[:, None], h[:, None],
        ]  # fmt: skip
        return np.hstack(cols)

    def write_csv(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`table` as CSV, atomically."""
        write_csv(Path(path), COLUMNS, self.table())


class Bench:
    """A PyBullet world with one robot on a plane, headless.

    Parameters
    ----------
    spec : RobotSpec
        The robot.
    physics_hz : float
        Physics rate, Hz (>= 1000 recommended).
    lateral_friction : float
        Friction coefficient of the plane.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self, spec: RobotSpec, physics_hz: float = 1000.0, lateral_friction: float = 1.0
    ) -> None:
        p = require_pybullet()
        import pybullet_data  # type: ignore[import-untyped,unused-ignore]

        self.p = p
        self.spec = spec
        self.physics_hz = positive_float(physics_hz, "physics_hz")
        self.lateral_friction = positive_float(lateral_friction, "lateral_friction")
        self.cid = p.connect(p.DIRECT)
        self._target = (0.0, 0.0)  # the wheel speeds of the last drive(), rad/s
        self._yaw_i = 0.0  # the yaw servo's integral, rad
        #: a skid steer's calibrated (offset, turn_gain) on this bench (table.skid_model)
        self.skid_model: tuple[float, float] | None = None
        self._data = pybullet_data.getDataPath()
        self.body = -1

    def __enter__(self) -> Bench:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect from the physics server."""
        if self.cid >= 0:
            self.p.disconnect(self.cid)
            self.cid = -1

    def reset(self, start: tuple[float, float, float]) -> None:
        """A fresh world: the plane, the robot at ``start`` (m, m, rad), motors at rest, 0.3 s
        of settling on the ground."""
        p, c, s = self.p, self.cid, self.spec
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setTimeStep(1.0 / self.physics_hz, physicsClientId=c)
        with quiet_c_output():
            plane = p.loadURDF(os.path.join(self._data, "plane.urdf"), physicsClientId=c)
            q = p.getQuaternionFromEuler((0.0, 0.0, start[2]))
            b = p.loadURDF(s.urdf, (start[0], start[1], s.spawn_z), q, physicsClientId=c)
        p.changeDynamics(plane, -1, lateralFriction=self.lateral_friction, physicsClientId=c)
        self.body = b
        joints: dict[str, int] = {}
        links: dict[str, int] = {}
        for j in range(p.getNumJoints(b, physicsClientId=c)):
            info = p.getJointInfo(b, j, physicsClientId=c)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
            p.setJointMotorControl2(b, j, p.VELOCITY_CONTROL, force=0.0, physicsClientId=c)
        for link in s.frictionless:
            p.changeDynamics(
                b, links[link], lateralFriction=0.0, rollingFriction=0.0, spinningFriction=0.0,
                physicsClientId=c,
            )  # fmt: skip
        try:
            self._right = [joints[n] for n in s.right]
            self._left = [joints[n] for n in s.left]
        except KeyError as exc:
            raise TBGInputError(f"robot {s.name!r} has no wheel joint {exc.args[0]!r}") from None
        info = p.getDynamicsInfo(b, -1, physicsClientId=c)
        self._inv_inertial = p.invertTransform(info[3], info[4])
        self._target = (0.0, 0.0)
        self._yaw_i = 0.0
        self._drive(0.0, 0.0)
        self.step(int(0.3 * self.physics_hz))  # settle on the ground

    def wheel_speeds(self, v: float, w: float) -> tuple[float, float]:
        """``(right, left)`` wheel speeds (rad/s) of ``(v [m/s], omega [rad/s])``, by the
        robot's geometric radius and track."""
        radius, track = self.spec.wheel_radius, self.spec.track
        return (v + 0.5 * track * w) / radius, (v - 0.5 * track * w) / radius

    def drive(self, right: float, left: float) -> tuple[float, float]:
        """Send wheel speeds (rad/s) to the motors through the driver, which turns a
        non-finite pair into zero and clips each to ``wheel_speed_max``; returns what it sent.
        The motors hold them, torque-limited, until the next call."""
        if not (math.isfinite(right) and math.isfinite(left)):
            right = left = 0.0  # the bench never sends NaN
        top = self.spec.wheel_speed_max  # the motor driver's own limit, for every law
        right = -top if right < -top else top if right > top else right
        left = -top if left < -top else top if left > top else left
        self._target = (right, left)
        self._drive(right, left)
        return right, left

    def advance(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps with the motor driver running.

        Without a yaw servo (:attr:`RobotSpec.yaw_servo`) the motors hold the last wheel
        speeds of :meth:`drive`. With one, every ``1 / rate`` s the driver reads the base's
        yaw rate (a gyro) and adds to the commanded wheel-speed difference a PI term on
        ``omega_c - omega_gyro``, ``omega_c = r (w_R - w_L) / track`` the geometric turn of
        the command: turning first (the difference is held within ``wheel_speed_max``,
        the mean speed yields), the integral frozen while saturated (anti-windup).
        """
        servo = self.spec.yaw_servo
        if servo is None:
            self.step(n)
            return
        p, c, b = self.p, self.cid, self.body
        kp, ki, hz = servo
        m = max(1, round(self.physics_hz / hz))
        dt = m / self.physics_hz
        r, track, top = self.spec.wheel_radius, self.spec.track, self.spec.wheel_speed_max
        right, left = self._target
        mean = 0.5 * (right + left)  # rad/s
        w_c = r * (right - left) / track  # rad/s of geometric turn
        done = 0
        while done < n:
            wz = float(p.getBaseVelocity(b, physicsClientId=c)[1][2])
            e = w_c - wz
            u = w_c + kp * e + ki * self._yaw_i
            half = 0.5 * track * u / r
            sat = abs(half) > top
            if sat:
                half = math.copysign(top, half)
            else:
                self._yaw_i += e * dt
            room = top - abs(half)
            vw = max(-room, min(room, mean))
            self._drive(vw + half, vw - half)
            k = min(m, n - done)
            self.step(k)
            done += k

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps of ``1 / physics_hz`` s."""
        p, c = self.p, self.cid
        for _ in range(n):
            p.stepSimulation(physicsClientId=c)

    def _drive(self, right: float, left: float) -> None:
        p, c, b, f = self.p, self.cid, self.body, self.spec.max_torque
        for j in self._right:
            p.setJointMotorControl2(
                b, j, p.VELOCITY_CONTROL, targetVelocity=right, force=f, physicsClientId=c
            )
        for j in self._left:
            p.setJointMotorControl2(
                b, j, p.VELOCITY_CONTROL, targetVelocity=left, force=f, physicsClientId=c
            )

    def state(self) -> tuple[tuple[float, float, float], float, float, tuple[float, float]]:
        """True pose of the base frame (the axle centre), roll, pitch (rad), wheel speeds."""
        p, c, b = self.p, self.cid, self.body
        pos, orn = p.getBasePositionAndOrientation(b, physicsClientId=c)
        lpos, lorn = p.multiplyTransforms(pos, orn, *self._inv_inertial)
        roll, pitch, yaw = p.getEulerFromQuaternion(lorn)
        wr = sum(p.getJointState(b, j, physicsClientId=c)[1] for j in self._right)
        wl = sum(p.getJointState(b, j, physicsClientId=c)[1] for j in self._left)
        return (
            (float(lpos[0]), float(lpos[1]), float(yaw)),
            float(roll),
            float(pitch),
            (wr / len(self._right), wl / len(self._left)),
        )

    def run(
        self,
        controller: Any,
        start: Any,
        rate: float,
        t_after: float = 1.0,
        *,
        goal: Any = (0.0, 0.0, 0.0),
        latency: int = 0,
        noise: tuple[float, float] | None = None,
        seed: int | None = None,
        odometry: bool = False,
        t_end: float | None = None,
        progress: Progress | None = None,
    ) -> RunResult:
        """Run ``controller`` in closed loop from ``start`` and return the record.

        Parameters
        ----------
        controller
            A :class:`~tbgcontrol.robot.TBGRobotController` (its ``sample_command`` is
            called each tick, with measured wheel speeds if ``odometry``), or any law of
            the library (held over each tick: ``sample_command`` if it has one, else
            ``controller(t, pose)``). It is started here, at ``t = 0``, on the measured
            start pose.
        start : array_like
            Start pose of the axle centre (m, m, rad).
        rate : float
            Control rate, Hz.
        t_after : float
            How long to run after the controller's ``tf`` (or, for laws without one,
            after ``t_end``), s.
        goal : array_like
            Goal pose (for the errors).
        latency : int
            Actuator delay in whole ticks (>= 0).
        noise : (float, float), optional
            ``(sigma_xy [m], sigma_theta [rad])`` of Gaussian pose noise.
        seed : int, optional
            Seed of the noise.
        odometry : bool
            Give a TBG controller the measured wheel speeds (``wheels=``).
        t_end : float, optional
            Length of the run before ``t_after`` for laws without ``tf`` (their time
            budget), s; a TBG controller's own ``tf`` takes precedence (read again every
            tick: a controller that re-plans to a later arrival is run until then).
        progress : callable, optional
            Called as ``progress(done, total)`` in control samples (:mod:`tbgcontrol._progress`;
            ``total`` grows if the controller re-plans to a later arrival).
        """
        s0 = single_pose(start, "start")
        g = single_pose(goal, "goal")
        rate = positive_float(rate, "rate")
        t_after = nonnegative_float(t_after, "t_after")
        if isinstance(latency, bool) or not isinstance(latency, (int, np.integer)) or latency < 0:
            raise TBGInputError(f"latency must be a whole number of ticks >= 0, got {latency!r}")
        if noise is not None:
            noise = (
                nonnegative_float(noise[0], "sigma_xy"),
                nonnegative_float(noise[1], "sigma_theta"),
            )
        if not 1.0 <= rate <= self.physics_hz:
            raise TBGInputError(
                f"rate must lie in [1, {self.physics_hz:g}] Hz (the physics rate), got {rate!r}"
            )
        h = 1.0 / rate
        sub = round(self.physics_hz * h)
        if sub < 1 or abs(sub - self.physics_hz * h) > 1e-6 * sub:
            raise TBGInputError(
                f"rate {rate:g} Hz must divide the physics rate {self.physics_hz:g} Hz"
            )
        self.reset((float(s0[0]), float(s0[1]), float(s0[2])))
        rng = np.random.default_rng(seed_value(seed))
        pose0 = self.state()[0]
        m0 = self._measure(pose0, noise, rng)
        starter = getattr(controller, "start", None) or getattr(controller, "reset", None)
        if starter is not None:
            starter(0.0, m0)
        tf = float(getattr(controller, "tf", math.nan))
        if not math.isfinite(tf):
            if t_end is None:
                raise TBGInputError("a law without tf needs t_end=")
            tf = positive_float(t_end, "t_end")
        n = math.floor((tf + t_after) * rate + 1e-9) + 1
        sampled = getattr(controller, "sample_command", None)
        tbg = hasattr(controller, "finished")
        fifo: list[tuple[float, float]] = [(0.0, 0.0)] * latency
        rec: dict[str, list[Any]] = {k: [] for k in ("t", "p", "m", "u", "wc", "wm", "r", "pi")}
        meas = m0
        k = -1
        report(progress, 0, n)
        while k + 1 < n:
            k += 1
            t = k * h
            pose, roll, pitch, wheels = self.state()
            if k > 0:
                meas = self._measure(pose, noise, rng)
            if tbg and sampled is not None:
                kw = {"wheels": wheels} if odometry else {}
                v, w = sampled(t, meas, h, **kw)
            elif sampled is not None:
                v, w = sampled(t, meas, h)
            else:
                v, w = controller(t, meas)
            v, w = float(v), float(w)
            right, left = self.wheel_speeds(v, w)
            fifo.append((right, left))
            self.drive(*fifo.pop(0))  # the record keeps what was asked
            rec["t"].append(t)
            rec["p"].append(pose)
            rec["m"].append(meas)
            rec["u"].append((v, w))
            rec["wc"].append((right, left))
            rec["wm"].append(wheels)
            rec["r"].append(roll)
            rec["pi"].append(pitch)
            self.advance(sub)
            if tbg:
                # a controller that re-plans may arrive later (a governed run that follows
                # again, earlier again): run until the arrival it reports now
                tf_now = float(getattr(controller, "tf", tf))
                if tf_now != tf:
                    tf = tf_now
                    n = max(math.floor((tf + t_after) * rate + 1e-9) + 1, k + 2)
            if (k + 1) % _REPORT_EVERY == 0 or k + 1 == n:
                report(progress, k + 1, n)
        res = RunResult(
            t=np.array(rec["t"]),
            pose=np.array(rec["p"]),
            meas=np.array(rec["m"]),
            cmd=np.array(rec["u"]),
            wheel_cmd=np.array(rec["wc"]),
            wheel_meas=np.array(rec["wm"]),
            roll=np.degrees(np.array(rec["r"])),
            pitch=np.degrees(np.array(rec["pi"])),
            goal=(float(g[0]), float(g[1]), float(g[2])),
            tf=tf,
            rate=rate,
        )
        res.extra.update(robot=self.spec.name, latency=latency, noise=noise, seed=seed)
        planned = getattr(controller, "planned_tf", None)
        if planned is not None:
            res.extra["tf_planned"] = float(planned)
        replans = getattr(controller, "replans", None)
        if isinstance(replans, int):
            res.extra["replans"] = replans
        stats = getattr(controller, "stats", None)
        if isinstance(stats, dict):
            res.extra["stats"] = dict(stats)
        return res

    @staticmethod
    def _measure(
        pose: tuple[float, float, float],
        noise: tuple[float, float] | None,
        rng: np.random.Generator,
    ) -> tuple[float, float, float]:
        if noise is None:
            return pose
        e = rng.normal(0.0, 1.0, 3)
        return (
            pose[0] + noise[0] * float(e[0]),
            pose[1] + noise[0] * float(e[1]),
            pose[2] + noise[1] * float(e[2]),
        )
