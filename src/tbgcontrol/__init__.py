"""tbgcontrol: prescribed-time feedback control of nonholonomic mobile robots.

The Time Base Generator law of Tsuji, Morasso and Kaneko (ICRA 1995) drives a unicycle
from any pose to a goal pose in exactly ``tf`` seconds with a bell-shaped speed profile.

Layers, imports running downward only (see docs/architecture.md):
``timebase``, ``clock``, ``geometry``, ``law``, ``plant`` (the mathematics) ->
``controllers`` -> ``robot`` (the loop controller, limits, planning) -> ``simulation`` ->
``analysis`` (batch, atlas, metrics, compare) -> ``paper``, ``viz``, ``cli``.
"""

from .analysis.atlas import Atlas, compute_atlas, load_npz
from .analysis.batch import BatchResult, simulate_batch
from .analysis.fleet import FleetPlan, plan_fleet
from .analysis.schedule import Schedule, plan_schedule
from .clock import FastClock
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
from .errors import TBGInputError
from .geometry import PolarState, from_goal_frame, polar_state, to_goal_frame, wrap_angle
from .plant import DifferentialDrive, nonholonomic_residual, unicycle_rates
from .robot import Limits, LimitWarning, Peaks, Plan, TBGRobotController, plan
from .robot.docking import DockingController, plan_dock
from .simulation import SimulationResult, simulate
from .timebase import TimeBaseGenerator

__version__ = "0.2.0"

__all__ = [
    "CONTROLLERS",
    "AicardiController",
    "Atlas",
    "BatchResult",
    "CanudasController",
    "Controller",
    "DifferentialDrive",
    "DockingController",
    "FastClock",
    "FleetPlan",
    "LimitWarning",
    "Limits",
    "Peaks",
    "Plan",
    "PolarController",
    "PolarState",
    "SamsonController",
    "Schedule",
    "SimulationResult",
    "TBGController",
    "TBGInputError",
    "TBGRobotController",
    "TimeBaseGenerator",
    "__version__",
    "compute_atlas",
    "from_goal_frame",
    "load_npz",
    "make_controller",
    "nonholonomic_residual",
    "plan",
    "plan_dock",
    "plan_fleet",
    "plan_schedule",
    "polar_state",
    "simulate",
    "simulate_batch",
    "to_goal_frame",
    "unicycle_rates",
    "wrap_angle",
]
