"""The physics bench (extra ``physics``: ``pip install 'tbgcontrol[physics]'``).

A robot on a plane in PyBullet, physics at 1 kHz, torque-limited wheel motors, any
controller of the library in closed loop at a control rate, with actuator latency and pose
noise: :class:`~tbgcontrol.physics.bench.Bench`. PyBullet is imported only when a bench is
built, so importing this package never needs it.
"""

from .bench import COLUMNS, Bench, RunResult, require_pybullet
from .calibrate import calibrate_skid
from .robots import DIFFBOT, ROBOTS, RobotSpec, diffbot, diffbot_urdf, husky, robot_spec

__all__ = [
    "COLUMNS",
    "DIFFBOT",
    "ROBOTS",
    "Bench",
    "RobotSpec",
    "RunResult",
    "calibrate_skid",
    "diffbot",
    "diffbot_urdf",
    "husky",
    "require_pybullet",
    "robot_spec",
]
