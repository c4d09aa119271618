"""The robots of the physics bench: a shipped two-wheel differential drive, and the Husky.

``diffbot`` is the project's own URDF (``robots/diffbot.urdf``): an 8 kg box on two 5 cm
wheels 0.30 m apart with a rear ball caster, inertias those of its solid parts, its base
frame on the axle centre. :func:`diffbot` makes variants of it (other masses, wheel radii,
tracks, torque limits) for the robots a controller was not tuned on. ``husky`` is
Clearpath's Husky as shipped in ``pybullet_data`` (4-wheel skid steer, 50 kg, geometric
track 0.5708 m), its base frame ``base_footprint`` between its axles.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources

from .._validate import nonnegative_float, positive_float
from ..errors import TBGInputError

#: defaults of the shipped diffbot (robots/diffbot.urdf is diffbot_urdf() of these)
DIFFBOT = {
    "mass": 8.0,
    "wheel_radius": 0.05,
    "track": 0.30,
    "wheel_mass": 0.4,
    "wheel_width": 0.03,
    "length": 0.40,
    "height": 0.10,
    "caster_offset": 0.16,
    "com_offset": -0.04,
}


@dataclass(frozen=True)
class RobotSpec:
    """A robot of the bench, and the geometry a controller is told about it.

    Attributes
    ----------
    name : str
    urdf : str
        Path of its URDF.
    right, left : tuple of str
        Names of the driven wheel joints on each side.
    wheel_radius, track : float
        Geometric wheel radius and track, m (what the controller is given).
    max_torque : float
        Torque limit of each wheel motor, N m.
    wheel_speed_max : float
        Largest wheel speed the motor driver accepts, rad/s (the controller's limit).
    spawn_z : float
        Height of the base frame when spawned, m.
    mass : float
        Total mass as the engine sees it, kg (for :attr:`wheel_accel_max`).
    frictionless : tuple of str
        Links given zero friction (a ball caster).
    yaw_servo : (float, float, float), optional
        The motor driver's own yaw-rate loop ``(kp, ki [1/s], rate [Hz])``: a gyro on the
        base and a PI loop at ``rate`` that adds to the commanded wheel-speed difference
        until the base turns at the commanded geometric rate ``r (w_R - w_L) / track``
        (what a skid steer's low-level driver does; None: wheel speeds as commanded).
    """

    name: str
    urdf: str
    right: tuple[str, ...]
    left: tuple[str, ...]
    wheel_radius: float
    track: float
    max_torque: float
    wheel_speed_max: float
    spawn_z: float
    mass: float
    frictionless: tuple[str, ...] = field(default=())
    yaw_servo: tuple[float, float, float] | None = None

    @property
    def wheel_accel_max(self) -> float:
        """Half the wheel acceleration the motors can give the robot, rad/s^2.

        ``n`` driven wheels at torque ``tau`` push the robot of mass ``m`` with ``n tau / R``
        (no slip): the wheels then accelerate at ``n tau / (m R^2)``. Half of it is left
        for turning and feedback: the limit a user would declare from the motor data.
        """
        n = len(self.right) + len(self.left)
        return 0.5 * n * self.max_torque / (self.mass * self.wheel_radius**2)


def diffbot_urdf(
    mass: float = 8.0,
    wheel_radius: float = 0.05,
    track: float = 0.30,
    wheel_mass: float = 0.4,
    wheel_width: float = 0.03,
    length: float = 0.40,
    height: float = 0.10,
    caster_offset: float = 0.16,
    com_offset: float = -0.04,
) -> str:
    """URDF text of a two-wheel differential drive with a rear ball caster.

    Parameters
    ----------
    mass : float
        Body mass, kg (a solid box ``length x (track - wheel_width - 0.01) x height``).
    wheel_radius, track, wheel_width : float
        Wheels (solid cylinders of ``wheel_mass`` kg), m.
    length, height : float
        Body size, m.
    caster_offset : float
        Distance of the ball caster (radius ``wheel_radius / 2``) behind the axle, m.
    com_offset : float
        Body centre ahead of the axle, m (negative: towards the caster).

    The base link's origin is the axle centre, at wheel height.
    """
    width = track - wheel_width - 0.01
    box_z = 0.5 * height
    ixx = mass * (width**2 + height**2) / 12.0
    iyy = mass * (length**2 + height**2) / 12.0
    izz = mass * (length**2 + width**2) / 12.0
    wr, ww = wheel_radius, wheel_width
    wi_a = wheel_mass * (3 * wr**2 + ww**2) / 12.0
    wi_c = 0.5 * wheel_mass * wr**2
    caster_r = 0.5 * wr
    caster_z = -(wr - caster_r)
    cm = 0.2
    ci = 0.4 * cm * caster_r**2

    def wheel(side: str, y: float) -> str:
        return f"""
  <link name="{side}_wheel">
    <inertial><origin xyz="0 0 0" rpy="1.5707963 0 0"/><mass value="{wheel_mass}"/>
      <inertia ixx="{wi_a}" ixy="0" ixz="0" iyy="{wi_a}" iyz="0" izz="{wi_c}"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="{wr}" length="{ww}"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="{wr}" length="{ww}"/></geometry></collision>
  </link>
  <joint name="{side}_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="{side}_wheel"/>
    <origin xyz="0 {y} 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
  </joint>"""

    return f"""<?xml version="1.0"?>
<!-- two-wheel differential drive with a ball caster; base origin = axle centre -->
<robot name="diffbot">
  <link name="base_link">
    <inertial><origin xyz="{com_offset} 0 {box_z}"/><mass value="{mass}"/>
      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>
    <visual><origin xyz="{com_offset} 0 {box_z}"/>
      <geometry><box size="{length} {width} {height}"/></geometry></visual>
    <collision><origin xyz="{com_offset} 0 {box_z}"/>
      <geometry><box size="{length} {width} {height}"/></geometry></collision>
  </link>{wheel("left", 0.5 * track)}{wheel("right", -0.5 * track)}
  <link name="caster">
    <inertial><origin xyz="0 0 0"/><mass value="{cm}"/>
      <inertia ixx="{ci}" ixy="0" ixz="0" iyy="{ci}" iyz="0" izz="{ci}"/></inertial>
    <visual><geometry><sphere radius="{caster_r}"/></geometry></visual>
    <collision><geometry><sphere radius="{caster_r}"/></geometry></collision>
  </link>
  <joint name="caster_joint" type="fixed">
    <parent link="base_link"/><child link="caster"/>
    <origin xyz="{-caster_offset} 0 {caster_z}"/>
  </joint>
</robot>
"""


def shipped_urdf(name: str) -> str:
    """Path of a URDF shipped in ``tbgcontrol/physics/robots``."""
    return str(resources.files("tbgcontrol.physics") / "robots" / f"{name}.urdf")


def diffbot(
    max_torque: float = 2.0,
    wheel_speed_max: float = 30.0,
    name: str = "diffbot",
    **geometry: float,
) -> RobotSpec:
    """The two-wheel robot: the shipped URDF, or a variant written to a temporary file.

    Parameters
    ----------
    max_torque : float
        Motor torque limit per wheel, N m.
    wheel_speed_max : float
        Wheel speed limit, rad/s.
    name : str
        Name of the variant (in tables).
    **geometry
        Any of :data:`DIFFBOT` (``mass``, ``wheel_radius``, ``track``, ...).
    """
    unknown = set(geometry) - set(DIFFBOT)
    if unknown:
        raise TBGInputError(
            f"unknown diffbot parameter(s) {sorted(unknown)}; known: {sorted(DIFFBOT)}"
        )
    geo = {k: positive_float(v, k) if k != "com_offset" else float(v) for k, v in geometry.items()}
    full = {**DIFFBOT, **geo}
    if geo and any(geo[k] != DIFFBOT[k] for k in geo):
        fd, path = tempfile.mkstemp(prefix="tbg-diffbot-", suffix=".urdf")
        with os.fdopen(fd, "w") as fh:
            fh.write(diffbot_urdf(**full))
    else:
        path = shipped_urdf("diffbot")
    wr = full["wheel_radius"]
    return RobotSpec(
        name=name,
        urdf=path,
        right=("right_wheel_joint",),
        left=("left_wheel_joint",),
        wheel_radius=wr,
        track=full["track"],
        max_torque=positive_float(max_torque, "max_torque"),
        wheel_speed_max=positive_float(wheel_speed_max, "wheel_speed_max"),
        spawn_z=wr + 0.002,
        mass=full["mass"] + 2 * full["wheel_mass"] + 0.2,
        frictionless=("caster",),
    )


#: the yaw-rate loop of :func:`husky` with ``yaw_servo=True``: (kp, ki [1/s], rate [Hz])
HUSKY_YAW_SERVO = (20.0, 100.0, 1000.0)


def husky(
    max_torque: float = 40.0,
    wheel_speed_max: float = 6.0,
    yaw_servo: bool | tuple[float, float, float] = False,
) -> RobotSpec:
    """Clearpath's Husky from ``pybullet_data``, as shipped (needs pybullet).

    ``yaw_servo``: give its motor driver a gyro yaw-rate loop (True: :data:`HUSKY_YAW_SERVO`,
    or ``(kp, ki, rate)``; see :class:`RobotSpec`).
    """
    import pybullet_data  # type: ignore[import-untyped,unused-ignore]

    servo: tuple[float, float, float] | None = None
    if yaw_servo is True:
        servo = HUSKY_YAW_SERVO
    elif yaw_servo is not False:
        try:
            kp, ki, hz = (float(c) for c in yaw_servo)
        except (TypeError, ValueError):
            raise TBGInputError(
                f"yaw_servo must be a bool or (kp, ki, rate), got {yaw_servo!r}"
            ) from None
        servo = (
            positive_float(kp, "yaw_servo kp"),
            nonnegative_float(ki, "yaw_servo ki"),
            positive_float(hz, "yaw_servo rate"),
        )

    return RobotSpec(
        name="husky" if servo is None else "husky-servo",
        urdf=os.path.join(pybullet_data.getDataPath(), "husky", "husky.urdf"),
        right=("front_right_wheel", "rear_right_wheel"),
        left=("front_left_wheel", "rear_left_wheel"),
        wheel_radius=0.17775,
        track=0.5708,
        max_torque=positive_float(max_torque, "max_torque"),
        wheel_speed_max=positive_float(wheel_speed_max, "wheel_speed_max"),
        spawn_z=0.02,
        mass=50.0,  # 33.5 kg chassis, 4 x 2.6 kg wheels, 6 links without inertia (1 kg each)
        yaw_servo=servo,
    )


#: the bench's robots by name (CLI ``--robot``)
ROBOTS: dict[str, Callable[[], RobotSpec]] = {
    "diffbot": diffbot,
    "husky": husky,
    "husky-servo": lambda: husky(yaw_servo=True),
}


def robot_spec(name: str) -> RobotSpec:
    """The robot called ``name`` (one of :data:`ROBOTS`)."""
    if name not in ROBOTS:
        raise TBGInputError(f"--robot {name!r} is unknown; choose one of: {', '.join(ROBOTS)}")
    return ROBOTS[name]()
