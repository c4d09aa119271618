"""tbgcontrol: prescribed-time feedback control of nonholonomic mobile robots.

The Time Base Generator law of Tsuji, Morasso and Kaneko (ICRA 1995) drives a unicycle
from any pose to a goal pose in exactly ``tf`` seconds with a bell-shaped speed profile.
"""

from .controllers import (
    CONTROLLERS,
    AicardiController,
    CanudasController,
    Controller,
    PolarController,
    SamsonController,
    TBGController,
    make_controller,
)
from .coordinates import PolarState, from_goal_frame, polar_state, to_goal_frame, wrap_angle
from .errors import TBGInputError
from .robot import DifferentialDrive, nonholonomic_residual, unicycle_rates
from .simulation import SimulationResult, simulate
from .timebase import TimeBaseGenerator

__version__ = "0.1.0"

__all__ = [
    "CONTROLLERS",
    "AicardiController",
    "CanudasController",
    "Controller",
    "DifferentialDrive",
    "PolarController",
    "PolarState",
    "SamsonController",
    "SimulationResult",
    "TBGController",
    "TBGInputError",
    "TimeBaseGenerator",
    "__version__",
    "from_goal_frame",
    "make_controller",
    "nonholonomic_residual",
    "polar_state",
    "simulate",
    "to_goal_frame",
    "unicycle_rates",
    "wrap_angle",
]
