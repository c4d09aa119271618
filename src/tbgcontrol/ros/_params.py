"""The parameters of the ``tbg_controller`` and ``tbg_sim`` nodes: names, units, defaults, checks.

Plain Python, no rclpy: ``tbg ros --help`` and the documentation read these tables without
the ``ros`` extra installed, and the nodes validate what ``--ros-args -p NAME:=VALUE`` gave
them with :func:`controller_config` / :func:`sim_config` before they touch a topic.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import TBGInputError
from ..physics.robots import DIFFBOT

#: the robots of plant:=physics (the bench's husky-servo needs the bench's own stepping, which
#: the live plant does not do)
SIM_ROBOTS = ("diffbot", "husky")
#: The fastest rate (Hz) of a node's timer (``rate``): the physics plant steps at 1 kHz, and
#: a Python timer callback faster than that only queues up behind itself.
RATE_MAX = 1000.0


@dataclass(frozen=True)
class Param:
    """One node parameter.

    Attributes
    ----------
    name : str
        ROS parameter name.
    default : float or bool or int or str
        Value when not given; its Python type is the parameter's type.
    unit : str
        Unit shown in the help ("" for none).
    help : str
        One-line description.
    kind : str
        ``"positive"`` (> 0), ``"nonnegative"`` (>= 0; for limits 0 means "no limit"),
        ``"unit"`` (in (0, 1)), ``"fraction"`` (in (0, 1]), ``"real"`` (finite), ``"bool"``,
        ``"int"``, ``"str"``.
    maximum : float, optional
        Largest value accepted (a number's), in ``unit``; ``None`` for no bound.
    """

    name: str
    default: float | bool | int | str
    unit: str
    help: str
    kind: str
    maximum: float | None = None


CONTROLLER_PARAMS: tuple[Param, ...] = (
    Param("beta", 0.75, "", "TBG power parameter, in (0, 1)", "unit"),
    Param("tf", 5.0, "s", "run duration for a goal with a zero stamp", "positive"),
    Param(
        "rate",
        50.0,
        "Hz",
        f"control rate: cmd_vel published every 1/rate s, at most {RATE_MAX:g}",
        "positive",
        RATE_MAX,
    ),
    Param("v_max", 0.0, "m/s", "largest |v| (0: no limit)", "nonnegative"),
    Param("w_max", 0.0, "rad/s", "largest |omega| (0: no limit)", "nonnegative"),
    Param("a_max", 0.0, "m/s^2", "largest |dv/dt| (0: no limit)", "nonnegative"),
    Param("alpha_max", 0.0, "rad/s^2", "largest |d omega/dt| (0: no limit)", "nonnegative"),
    Param(
        "lateral_accel_max",
        0.0,
        "m/s^2",
        "largest |v omega|, centripetal (0: no limit)",
        "nonnegative",
    ),
    Param(
        "wheel_radius",
        0.0,
        "m",
        "wheel radius (0: unknown; needed by wheel_speed_max)",
        "nonnegative",
    ),
    Param("track", 0.0, "m", "distance between the wheels (0: unknown)", "nonnegative"),
    Param(
        "wheel_speed_max", 0.0, "rad/s", "largest wheel angular speed (0: no limit)", "nonnegative"
    ),
    Param(
        "wheel_accel_max",
        0.0,
        "rad/s^2",
        "largest wheel angular acceleration, torque limit (0: no limit)",
        "nonnegative",
    ),
    Param(
        "skid_offset",
        0.0,
        "m",
        "skid steer: its no-slip point is this far behind the axle centre (0: none)",
        "real",
    ),
    Param(
        "skid_turn_gain",
        1.0,
        "",
        "skid steer: real turn over the wheels' geometric turn, in (0, 1] (1: no scrub)",
        "fraction",
    ),
    Param(
        "skid_yaw_servo",
        False,
        "",
        "skid steer: its driver servoes the yaw rate to cmd_vel's angular.z (a gyro loop)",
        "bool",
    ),
    Param(
        "skid_learn",
        False,
        "",
        "skid steer: learn skid_offset and skid_turn_gain on-line (from the values set), "
        "kept from goal to goal",
        "bool",
    ),
    Param("latency", 0.0, "s", "delay from a cmd_vel to the wheels, compensated", "nonnegative"),
    Param("noise_xy", 0.0, "m", "std. dev. of the odometry position (0: exact)", "nonnegative"),
    Param("noise_theta", 0.0, "rad", "std. dev. of the odometry heading (0: exact)", "nonnegative"),
    Param(
        "goal_tolerance_xy",
        0.02,
        "m",
        "a push farther than this from the goal re-triggers",
        "positive",
    ),
    Param("goal_tolerance_theta", 0.05, "rad", "a turn by more than this re-triggers", "positive"),
    Param(
        "max_corrections",
        3,
        "",
        "corrective runs in a row that may end beyond the goal tolerance; past them "
        "correcting stops at the first end closer than all before it (at most 3x as many), "
        "and the robot holds",
        "int",
    ),
    Param(
        "odom_timeout",
        0.5,
        "s",
        "odometry older than this: zero velocity, status aborted",
        "positive",
    ),
    Param("stamped", False, "", "publish geometry_msgs/TwistStamped instead of Twist", "bool"),
)

SIM_PARAMS: tuple[Param, ...] = (
    Param("x", 0.0, "m", "start position x, odom frame", "real"),
    Param("y", 0.0, "m", "start position y, odom frame", "real"),
    Param("theta", 0.0, "rad", "start heading, odom frame", "real"),
    Param(
        "rate",
        100.0,
        "Hz",
        f"odometry publication rate, at most {RATE_MAX:g}",
        "positive",
        RATE_MAX,
    ),
    Param("latency", 0.0, "s", "a received cmd_vel acts this much later", "nonnegative"),
    Param(
        "noise_xy", 0.0, "m", "std. dev. of Gaussian noise on the published position", "nonnegative"
    ),
    Param(
        "noise_theta",
        0.0,
        "rad",
        "std. dev. of Gaussian noise on the published heading",
        "nonnegative",
    ),
    Param("seed", 0, "", "seed of the noise draws", "int"),
    Param("stamped", False, "", "subscribe geometry_msgs/TwistStamped instead of Twist", "bool"),
    Param("frame_id", "odom", "", "header.frame_id of the odometry", "str"),
    Param("child_frame_id", "base_link", "", "child_frame_id of the odometry", "str"),
    Param("plant", "unicycle", "", "unicycle (exact arcs) or physics (PyBullet bench)", "str"),
    Param("robot", "diffbot", "", "robot of plant:=physics: diffbot or husky", "str"),
    Param("physics_hz", 1000.0, "Hz", "physics rate of plant:=physics, >= 1000", "positive"),
    Param(
        "max_torque",
        0.0,
        "N*m",
        "torque limit of each wheel motor (0: the robot's own)",
        "nonnegative",
    ),
    Param(
        "wheel_speed_max",
        0.0,
        "rad/s",
        "wheel speed limit of the motor driver (0: the robot's own)",
        "nonnegative",
    ),
    Param("mass", 0.0, "kg", f"diffbot body mass (0: {DIFFBOT['mass']:g})", "nonnegative"),
    Param(
        "wheel_radius",
        0.0,
        "m",
        f"diffbot wheel radius (0: {DIFFBOT['wheel_radius']:g})",
        "nonnegative",
    ),
    Param("track", 0.0, "m", f"diffbot wheel track (0: {DIFFBOT['track']:g})", "nonnegative"),
    Param("friction", 1.0, "", "friction coefficient of the ground, plant:=physics", "positive"),
)

#: the plants of ``tbg_sim`` (parameter ``plant``)
PLANTS = ("unicycle", "physics")
#: parameters that only ``plant:=physics`` reads
PHYSICS_ONLY = (
    "robot", "physics_hz", "max_torque", "wheel_speed_max", "mass", "wheel_radius", "track",
    "friction",
)  # fmt: skip
#: parameters that only the ``diffbot`` robot reads (the Husky is used as shipped)
DIFFBOT_ONLY = ("mass", "wheel_radius", "track")

#: Parameters every rclpy node declares itself; never "unknown".
BUILTIN_PARAMS = frozenset({"use_sim_time", "start_type_description_service"})


def check_value(p: Param, value: Any) -> float | bool | int | str:
    """``value`` of parameter ``p`` converted to its type, or :class:`TBGInputError`."""
    where = f"parameter {p.name}" + (f" ({p.unit})" if p.unit else "")
    if p.kind == "bool":
        if isinstance(value, bool):
            return value
        raise TBGInputError(f"{where} must be true or false, got {value!r}")
    if p.kind == "str":
        if isinstance(value, str):
            return value
        raise TBGInputError(f"{where} must be a string, got {value!r}")
    if p.kind == "int":
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise TBGInputError(f"{where} must be an integer, got {value!r}")
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TBGInputError(f"{where} must be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise TBGInputError(f"{where} must be finite, got {value!r}")
    if p.kind == "positive" and out <= 0.0:
        raise TBGInputError(f"{where} must be > 0, got {value!r}")
    if p.kind == "nonnegative" and out < 0.0:
        raise TBGInputError(f"{where} must be >= 0 (0: none), got {value!r}")
    if p.kind == "unit" and not 0.0 < out < 1.0:
        raise TBGInputError(f"{where} must lie in the open interval (0, 1), got {value!r}")
    if p.kind == "fraction" and not 0.0 < out <= 1.0:
        raise TBGInputError(f"{where} must lie in (0, 1], got {value!r}")
    if p.maximum is not None and out > p.maximum:
        raise TBGInputError(f"{where} must be at most {p.maximum:g}, got {value!r}")
    return out


def check_values(
    params: tuple[Param, ...], values: Mapping[str, Any]
) -> dict[str, float | bool | int | str]:
    """Every parameter of ``params`` checked, defaults filled in; unknown names rejected."""
    known = {p.name for p in params}
    unknown = sorted(set(values) - known - BUILTIN_PARAMS)
    unknown = [n for n in unknown if not n.startswith("qos_overrides.")]
    if unknown:
        raise TBGInputError(f"unknown parameter {unknown[0]!r} (known: {', '.join(sorted(known))})")
    return {p.name: check_value(p, values.get(p.name, p.default)) for p in params}


@dataclass(frozen=True)
class ControllerConfig:
    """Checked parameters of ``tbg_controller`` (units as in :data:`CONTROLLER_PARAMS`)."""

    beta: float
    tf: float
    rate: float
    v_max: float
    w_max: float
    a_max: float
    alpha_max: float
    lateral_accel_max: float
    wheel_radius: float
    track: float
    wheel_speed_max: float
    wheel_accel_max: float
    skid_offset: float
    skid_turn_gain: float
    skid_yaw_servo: bool
    skid_learn: bool
    latency: float
    noise_xy: float
    noise_theta: float
    goal_tolerance_xy: float
    goal_tolerance_theta: float
    max_corrections: int
    odom_timeout: float
    stamped: bool

    @property
    def period(self) -> float:
        """Control period, s."""
        return 1.0 / self.rate

    def limits(self) -> dict[str, float]:
        """The limits set (> 0), as :class:`~tbgcontrol.Limits` keywords."""
        out = {}
        for param, keyword in LIMIT_KEYWORDS:
            value = getattr(self, param)
            if value > 0.0:
                out[keyword] = float(value)
        return out

    @property
    def has_limits(self) -> bool:
        """Whether any speed, acceleration or wheel limit is set."""
        return bool(self.limits())

    @property
    def skid_params(self) -> list[str]:
        """The skid-steer parameters set (away from their defaults), in table order."""
        out = []
        if self.skid_offset != 0.0:
            out.append("skid_offset")
        if self.skid_turn_gain != 1.0:
            out.append("skid_turn_gain")
        if self.skid_yaw_servo:
            out.append("skid_yaw_servo")
        if self.skid_learn:
            out.append("skid_learn")
        return out

    @property
    def skid(self) -> bool:
        """Whether the robot is a skid steer (a skid parameter is set): the node then runs
        :class:`~tbgcontrol.SkidSteerController` instead of
        :class:`~tbgcontrol.TBGRobotController`."""
        return bool(self.skid_params)


#: Limit parameters and the :class:`~tbgcontrol.Limits` keyword of each.
LIMIT_KEYWORDS = (
    ("v_max", "v_max"),
    ("w_max", "omega_max"),
    ("a_max", "a_max"),
    ("alpha_max", "alpha_max"),
    ("lateral_accel_max", "lateral_accel_max"),
    ("wheel_speed_max", "wheel_speed_max"),
    ("wheel_accel_max", "wheel_accel_max"),
)


def controller_config(values: Mapping[str, Any]) -> ControllerConfig:
    """Check the controller's parameters (``values`` by name; missing ones get defaults).

    Raises
    ------
    TBGInputError
        Naming the first bad or unknown parameter.
    """
    v = check_values(CONTROLLER_PARAMS, values)
    cfg = ControllerConfig(**v)  # type: ignore[arg-type]
    for name in ("wheel_speed_max", "wheel_accel_max"):
        if getattr(cfg, name) > 0.0 and (cfg.wheel_radius <= 0.0 or cfg.track <= 0.0):
            raise TBGInputError(
                f"parameter {name} needs wheel_radius and track (m) > 0, got "
                f"wheel_radius={cfg.wheel_radius!r}, track={cfg.track!r}"
            )
    for name in cfg.skid_params:
        if cfg.wheel_radius <= 0.0 or cfg.track <= 0.0:
            raise TBGInputError(
                f"parameter {name} needs wheel_radius and track (m) > 0 (the geometric ones: "
                f"the commands are in their terms), got wheel_radius={cfg.wheel_radius!r}, "
                f"track={cfg.track!r}"
            )
    if (cfg.wheel_radius > 0.0) != (cfg.track > 0.0):
        raise TBGInputError(
            "parameters wheel_radius and track (m) go together: set both or neither, got "
            f"wheel_radius={cfg.wheel_radius!r}, track={cfg.track!r}"
        )
    if cfg.max_corrections < 1:
        raise TBGInputError(f"parameter max_corrections must be >= 1, got {cfg.max_corrections!r}")
    if cfg.odom_timeout < cfg.period:
        raise TBGInputError(
            f"parameter odom_timeout (s) must be at least one control period 1/rate = "
            f"{cfg.period:g} s, got {cfg.odom_timeout!r}"
        )
    if cfg.latency >= cfg.odom_timeout:
        raise TBGInputError(
            f"parameter latency (s) must be below odom_timeout = {cfg.odom_timeout:g} s, "
            f"got {cfg.latency!r}"
        )
    return cfg


@dataclass(frozen=True)
class SimConfig:
    """Checked parameters of ``tbg_sim`` (units as in :data:`SIM_PARAMS`)."""

    x: float
    y: float
    theta: float
    rate: float
    latency: float
    noise_xy: float
    noise_theta: float
    seed: int
    stamped: bool
    frame_id: str
    child_frame_id: str
    plant: str
    robot: str
    physics_hz: float
    max_torque: float
    wheel_speed_max: float
    mass: float
    wheel_radius: float
    track: float
    friction: float

    def robot_overrides(self) -> dict[str, float]:
        """The robot's parameters set (> 0), as keywords of the bench's robot functions
        (:func:`tbgcontrol.physics.diffbot`, :func:`tbgcontrol.physics.husky`)."""
        names = ("max_torque", "wheel_speed_max", *DIFFBOT_ONLY)
        return {n: float(getattr(self, n)) for n in names if getattr(self, n) > 0.0}


#: the robots of plant:=physics that are skid steers (the node needs their calibration)
SKID_ROBOTS = ("husky",)


def calibrate_command(c: SimConfig) -> str | None:
    """The ``tbg calibrate-skid`` line for the robot ``c`` simulates (its motors, floor and
    physics rate), whose output is the node's parameters; ``None`` if it is no skid steer."""
    if c.plant != "physics" or c.robot not in SKID_ROBOTS:
        return None
    words = ["tbg", "calibrate-skid", "--robot", c.robot]
    for name, value in c.robot_overrides().items():
        words += [f"--{name.replace('_', '-')}", f"{value:g}"]
    if c.friction != 1.0:
        words += ["--friction", f"{c.friction:g}"]
    if c.physics_hz != 1000.0:
        words += ["--physics-hz", f"{c.physics_hz:g}"]
    return " ".join(words)


def sim_config(values: Mapping[str, Any]) -> SimConfig:
    """Check the simulated robot's parameters; see :func:`controller_config`."""
    v = check_values(SIM_PARAMS, values)
    if v["seed"] < 0:  # type: ignore[operator]
        raise TBGInputError(f"parameter seed must be >= 0, got {v['seed']!r}")
    for name in ("frame_id", "child_frame_id"):
        if not str(v[name]).strip("/"):
            raise TBGInputError(f"parameter {name} must not be empty")
    if v["plant"] not in PLANTS:
        raise TBGInputError(
            f"parameter plant must be one of {', '.join(PLANTS)}, got {v['plant']!r}"
        )
    if v["robot"] not in SIM_ROBOTS:
        raise TBGInputError(
            f"parameter robot must be one of {', '.join(SIM_ROBOTS)}, got {v['robot']!r}"
        )
    defaults = {p.name: p.default for p in SIM_PARAMS}
    given = [n for n in PHYSICS_ONLY if v[n] != defaults[n]]
    if v["plant"] != "physics" and given:
        raise TBGInputError(
            f"parameter {given[0]} is read by plant:=physics only, got plant:={v['plant']}"
        )
    if v["plant"] == "physics" and v["physics_hz"] < 1000.0:  # type: ignore[operator]
        raise TBGInputError(f"parameter physics_hz (Hz) must be >= 1000, got {v['physics_hz']!r}")
    shaped = [n for n in DIFFBOT_ONLY if v[n] != defaults[n]]
    if v["robot"] != "diffbot" and shaped:
        raise TBGInputError(
            f"parameter {shaped[0]} is read by robot:=diffbot only (the {v['robot']} is used "
            "as shipped)"
        )
    return SimConfig(**v)  # type: ignore[arg-type]


def help_table(params: tuple[Param, ...]) -> str:
    """The parameters as aligned text lines: name, default, unit, description."""
    rows = []
    for p in params:
        default = str(p.default).lower() if isinstance(p.default, bool) else str(p.default)
        unit = f"[{p.unit}]" if p.unit else ""
        rows.append((p.name, default, unit, p.help))
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    w2 = max(len(r[2]) for r in rows)
    return "\n".join(f"  {a:<{w0}}  {b:>{w1}}  {c:<{w2}}  {d}".rstrip() for a, b, c, d in rows)


CONTROLLER_USAGE = (
    "usage: tbg ros [--ros-args -p NAME:=VALUE ...]\n\n"
    "The tbg_controller ROS 2 node: subscribes odom (nav_msgs/Odometry) and goal_pose\n"
    "(geometry_msgs/PoseStamped, header.stamp = the arrival time, 0 = now + tf); publishes\n"
    "cmd_vel (Twist, or TwistStamped with stamped:=true), plan (nav_msgs/Path) and status\n"
    "(action_msgs/GoalStatus). See docs/ros.md."
)
SIM_USAGE = (
    "usage: tbg ros-sim [--ros-args -p NAME:=VALUE ...]\n\n"
    "The tbg_sim ROS 2 node: a unicycle that moves along the exact arc of each received\n"
    "cmd_vel (held until the next) and publishes odom (nav_msgs/Odometry) at its own rate;\n"
    "with plant:=physics (extra physics) a PyBullet robot, its wheels driven by cmd_vel.\n"
    "Topic ~/set_pose (geometry_msgs/PoseStamped) moves it at once (a push). See docs/ros.md."
)


def usage(params: tuple[Param, ...], head: str) -> str:
    """``head`` and the parameter table, for ``--help``."""
    return f"{head}\n\nparameters (name, default, unit, meaning):\n{help_table(params)}"


def wants_help(argv: list[str]) -> bool:
    """Whether ``-h``/``--help`` comes before any ``--ros-args``."""
    head = argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv
    return "-h" in head or "--help" in head
