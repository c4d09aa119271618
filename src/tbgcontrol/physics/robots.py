"""The robots of the physics bench: a shipped two-wheel differential drive, and the Husky.

``diffbot`` is the project's own URDF (``robots/diffbot.urdf``): an 8 kg box on two 5 cm
wheels 0.30 m apart with a rear ball caster, inertias those of its solid parts (PyBullet
replaces the wheels' with its own, 1.5 times a solid cylinder's spin inertia), its base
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

from .._validate import finite_float, nonnegative_float, positive_float
from ..errors import TBGInputError
from ..robot.limits import Limits

#: standard gravity, m/s^2
G = 9.80665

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
    yaw_inertia : float, optional
        Moment of inertia of the whole robot about the vertical through the axle centre,
        kg m^2 (for :attr:`wheel_accel_max`; None: not known, the push alone counts).
    wheel_inertia : float
        Spin inertia of each driven wheel about its axle, kg m^2.
    tip_accel : float, optional
        Longitudinal acceleration at which the robot tips over (pitches onto its nose or
        lifts its wheels), m/s^2 (None: beyond what it can do).
    roll_accel : float, optional
        Lateral (centripetal) acceleration at which it rolls over, m/s^2 (None: likewise).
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
    yaw_inertia: float | None = None
    wheel_inertia: float = 0.0
    tip_accel: float | None = None
    roll_accel: float | None = None

    @property
    def skid_steer(self) -> bool:
        """Whether the robot is a skid steer (more than one driven wheel a side)."""
        return len(self.right) > 1 or len(self.left) > 1

    @property
    def wheel_accel_max(self) -> float:
        """Half the wheel acceleration the motors can give every wheel at once, rad/s^2.

        With ``k`` wheels a side at torque ``tau``, radius ``R``, spin inertia ``I_w``, the
        sides' ground forces ``F_R, F_L`` push the robot of mass ``m`` (``m a = F_R +
        F_L``) and turn it (yaw inertia ``I_z``: ``I_z alpha = (F_R - F_L) b / 2``). A wheel
        accelerating at ``A`` while the other side accelerates at ``+-A`` then needs
        ``tau >= A (I_w + 2 R^2 max(m/4, I_z/b^2) / k)``: the largest ``A`` every
        combination of the two wheel accelerations can have (a straight push, or a spin
        on a narrow heavy robot, whichever needs more). Half of it is left for friction,
        the caster and feedback: the limit a user would declare from the motor data.
        Without ``yaw_inertia`` (a skid steer: its turn is bounded by scrub, not inertia)
        the push alone: ``2 k tau / (m R^2)``, halved.
        """
        k = 0.5 * (len(self.right) + len(self.left))
        r = self.wheel_radius
        per_side = 0.25 * self.mass
        if self.yaw_inertia is not None:
            per_side = max(per_side, self.yaw_inertia / self.track**2)
        return 0.5 * self.max_torque / (self.wheel_inertia + 2.0 * r * r * per_side / k)

    @property
    def a_max(self) -> float | None:
        """Half the longitudinal acceleration that tips the robot, m/s^2 (None: it cannot
        tip within its limits): the ``a_max`` a user would declare."""
        return None if self.tip_accel is None else 0.5 * self.tip_accel

    @property
    def lateral_accel_max(self) -> float | None:
        """Half the lateral acceleration that rolls the robot over, m/s^2 (None: likewise)."""
        return None if self.roll_accel is None else 0.5 * self.roll_accel

    def limits(self) -> Limits:
        """What a user would declare for this robot: its wheel speed limit, and
        :attr:`wheel_accel_max`, :attr:`a_max` and :attr:`lateral_accel_max`.

        Returns
        -------
        Limits
            ``wheel_speed_max`` (rad/s), ``wheel_accel_max`` (rad/s^2), ``a_max`` and
            ``lateral_accel_max`` (m/s^2; None where the robot cannot tip or roll over).
        """
        return Limits(
            wheel_speed_max=self.wheel_speed_max,
            wheel_accel_max=self.wheel_accel_max,
            a_max=self.a_max,
            lateral_accel_max=self.lateral_accel_max,
        )


def _diffbot_parts(
    mass: float,
    wheel_radius: float,
    track: float,
    wheel_mass: float,
    wheel_width: float,
    length: float,
    height: float,
) -> tuple[float, float, float, float, float, float, float, float]:
    """The solid parts of :func:`diffbot_urdf`'s robot: the body's width (m) and its
    inertias ``ixx, iyy, izz`` about its centre (a box), a wheel's inertia about a
    diameter and about its axle (a cylinder), the caster's radius (m) and inertia (a
    sphere of :data:`CASTER_MASS`); inertias in kg m^2."""
    width = track - wheel_width - 0.01
    ixx = mass * (width**2 + height**2) / 12.0
    iyy = mass * (length**2 + height**2) / 12.0
    izz = mass * (length**2 + width**2) / 12.0
    wi_a = wheel_mass * (3 * wheel_radius**2 + wheel_width**2) / 12.0
    wi_c = 0.5 * wheel_mass * wheel_radius**2
    caster_r = 0.5 * wheel_radius
    return width, ixx, iyy, izz, wi_a, wi_c, caster_r, 0.4 * CASTER_MASS * caster_r**2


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

    The base link's origin is the axle centre, at wheel height.

    Parameters
    ----------
    mass : float
        Body mass, kg (a solid box ``length x (track - wheel_width - 0.01) x height``),
        without the wheels and the caster.
    wheel_radius, track, wheel_width : float
        Wheels (solid cylinders of ``wheel_mass`` kg), m.
    wheel_mass : float
        Mass of each wheel, kg.
    length, height : float
        Body size, m.
    caster_offset : float
        Distance of the ball caster (radius ``wheel_radius / 2``, :data:`CASTER_MASS` kg)
        behind the axle, m.
    com_offset : float
        Body centre ahead of the axle, m (negative: towards the caster).

    Returns
    -------
    str
        The URDF (XML) text; the robot weighs ``mass + 2 wheel_mass + CASTER_MASS`` kg.
    """
    width, ixx, iyy, izz, wi_a, wi_c, caster_r, ci = _diffbot_parts(
        mass, wheel_radius, track, wheel_mass, wheel_width, length, height
    )
    box_z = 0.5 * height
    wr, ww = wheel_radius, wheel_width
    caster_z = -(wr - caster_r)
    cm = CASTER_MASS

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
    """Path of a URDF shipped in ``tbgcontrol/physics/robots``.

    Parameters
    ----------
    name : str
        File name without ``.urdf`` (``"diffbot"``).

    Returns
    -------
    str
        The file's path (not checked to exist).
    """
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
        Any of :data:`DIFFBOT` (``mass``, ``wheel_radius``, ``track``, ...), as for
        :func:`diffbot_urdf`; those left out keep the shipped robot's values (in
        brackets). All but ``com_offset`` must be > 0.

        ``mass``
            Body mass, kg [8.0]: the box alone, without the wheels and the caster. The
            robot weighs ``mass + 2 wheel_mass + CASTER_MASS`` kg, ``mass + 1.0`` kg with
            the default wheels (``mass=4``: 5 kg; the shipped robot 9 kg).
        ``wheel_radius``
            Wheel radius, m [0.05].
        ``track``
            Distance between the wheels, m [0.30].
        ``wheel_mass``
            Mass of each wheel, kg [0.4].
        ``wheel_width``
            Wheel width, m [0.03].
        ``length``, ``height``
            Body length and height, m [0.40, 0.10].
        ``caster_offset``
            Distance of the ball caster behind the axle, m [0.16].
        ``com_offset``
            Body centre ahead of the axle, m [-0.04] (negative: towards the caster).

    Returns
    -------
    RobotSpec
        The shipped URDF if every value given is the default, else a new URDF written to a
        temporary file (``tbg-diffbot-*.urdf``, left in place); its ``mass`` is the total
        (kg), with the yaw and wheel inertias (kg m^2) and the tipping and rolling
        accelerations (m/s^2) computed from the geometry.

    Raises
    ------
    TBGInputError
        For an unknown keyword, a ``max_torque``, ``wheel_speed_max`` or geometry value
        (``com_offset`` aside) that is not a finite number > 0, or a ``com_offset`` that
        puts the robot's centre of mass (wheels and caster included) outside the support
        between the axle and the caster.
    """
    unknown = set(geometry) - set(DIFFBOT)
    if unknown:
        raise TBGInputError(
            f"unknown diffbot parameter(s) {sorted(unknown)}; known: {sorted(DIFFBOT)}"
        )
    geo = {
        k: positive_float(v, k) if k != "com_offset" else finite_float(v, k)
        for k, v in geometry.items()
    }
    full = {**DIFFBOT, **geo}
    if geo and any(geo[k] != DIFFBOT[k] for k in geo):
        fd, path = tempfile.mkstemp(prefix="tbg-diffbot-", suffix=".urdf")
        with os.fdopen(fd, "w") as fh:
            fh.write(diffbot_urdf(**full))
    else:
        path = shipped_urdf("diffbot")
    wr = full["wheel_radius"]
    mass, yaw, wheel_inertia, tip, roll = _diffbot_dynamics(full)
    return RobotSpec(
        mass=mass,
        yaw_inertia=yaw,
        wheel_inertia=wheel_inertia,
        tip_accel=tip,
        roll_accel=roll,
        name=name,
        urdf=path,
        right=("right_wheel_joint",),
        left=("left_wheel_joint",),
        wheel_radius=wr,
        track=full["track"],
        max_torque=positive_float(max_torque, "max_torque"),
        wheel_speed_max=positive_float(wheel_speed_max, "wheel_speed_max"),
        spawn_z=wr + 0.002,
        frictionless=("caster",),
    )


#: mass of the diffbot's ball caster, kg (as in :func:`diffbot_urdf`)
CASTER_MASS = 0.2


def _diffbot_dynamics(g: dict[str, float]) -> tuple[float, float, float, float, float]:
    """Mass (kg), yaw and wheel inertia (kg m^2) and the tipping and rolling accelerations
    (m/s^2) of :func:`diffbot_urdf`'s
    robot of parameters ``g``.

    Tipping: the robot stands on its two wheels (contact at the axle's ``x = 0``) and its
    caster (``x = -caster_offset``); an acceleration ``a`` moves the point where the
    resultant of gravity and inertia meets the floor by ``a z / g`` from below the centre
    of mass (height ``z``); it tips when that point leaves the support triangle: pitching
    onto its nose at ``g |x| / z``, lifting its wheels at ``g (x + caster_offset) / z``,
    rolling over at ``g w / z`` (``w`` the triangle's half-width at ``x``).
    """
    m, r, b = g["mass"], g["wheel_radius"], g["track"]
    wm, c = g["wheel_mass"], g["caster_offset"]
    height, d = g["height"], g["com_offset"]
    _, _, _, izz, wi_a, wi_c, cr, ci = _diffbot_parts(
        m, r, b, wm, g["wheel_width"], g["length"], height
    )
    total = m + 2.0 * wm + CASTER_MASS
    x = (m * d - CASTER_MASS * c) / total
    z = (m * (r + 0.5 * height) + 2.0 * wm * r + CASTER_MASS * cr) / total
    if not -c < x < 0.0:
        raise TBGInputError(
            f"com_offset {d!r} puts the centre of mass at {x:.3f} m, outside the wheels "
            f"and the caster (in (-{c!r}, 0)): the robot does not stand"
        )
    yaw = izz + m * d * d + 2.0 * (wi_a + wm * (0.5 * b) ** 2) + ci + CASTER_MASS * c * c
    tip = G * min(-x, x + c) / z
    return total, yaw, wi_c, tip, G * 0.5 * b * (1.0 + x / c) / z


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

    Parameters
    ----------
    max_torque : float
        Motor torque limit per wheel, N m (> 0).
    wheel_speed_max : float
        Wheel speed limit, rad/s (> 0).
    yaw_servo : bool or (float, float, float)
        False: wheel speeds as commanded; True: :data:`HUSKY_YAW_SERVO`; or ``(kp, ki
        [1/s], rate [Hz])`` with ``kp > 0``, ``ki >= 0``, ``rate > 0``.

    Returns
    -------
    RobotSpec
        Named ``"husky"`` (``"husky-servo"`` with a yaw servo): wheel radius 0.17775 m,
        geometric track 0.5708 m, two driven wheels a side, mass 50 kg (as the engine
        sees it).

    Raises
    ------
    TBGInputError
        For a ``max_torque`` or ``wheel_speed_max`` not > 0, or a ``yaw_servo`` that is
        neither a bool nor three numbers in range.
    ModuleNotFoundError
        Without pybullet (its ``pybullet_data``).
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


#: the names in :data:`ROBOTS` that are skid steers (their spec's ``skid_steer``), known
#: without building a spec (the Husky's needs pybullet_data; a test checks they agree)
SKID_STEER_ROBOTS = ("husky", "husky-servo")


def check_robot_name(name: str) -> str:
    """``name`` if it is one of :data:`ROBOTS`, else raise naming ``--robot``.

    Parameters
    ----------
    name : str
        A robot's name: ``"diffbot"``, ``"husky"`` or ``"husky-servo"``.

    Returns
    -------
    str
        ``name``.

    Raises
    ------
    TBGInputError
        For a name not in :data:`ROBOTS`.
    """
    if name not in ROBOTS:
        raise TBGInputError(f"--robot {name!r} is unknown; choose one of: {', '.join(ROBOTS)}")
    return name


def robot_spec(name: str) -> RobotSpec:
    """The robot called ``name`` (one of :data:`ROBOTS`).

    Parameters
    ----------
    name : str
        ``"diffbot"``, ``"husky"`` or ``"husky-servo"``.

    Returns
    -------
    RobotSpec
        The robot with its default motor limits.

    Raises
    ------
    TBGInputError
        For a name not in :data:`ROBOTS`.
    """
    return ROBOTS[check_robot_name(name)]()
