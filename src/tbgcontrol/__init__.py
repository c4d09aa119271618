"""tbgcontrol: prescribed-time feedback control of nonholonomic mobile robots.

The Time Base Generator law of Tsuji, Morasso and Kaneko (ICRA 1995) drives a unicycle
from any pose to a goal pose in exactly ``tf`` seconds with a bell-shaped speed profile.

Layers, imports running downward only (see docs/architecture.md):
``timebase``, ``clock``, ``geometry``, ``law``, ``plant`` (the mathematics) ->
``controllers`` -> ``robot`` (the loop controller, limits, planning) -> ``simulation`` ->
``analysis`` (batch, atlas, metrics, compare) -> ``paper``, ``viz``, ``cli``.
"""

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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
    from .errors import SingularPoseWarning, SteepTimeBaseWarning, TBGInputError, TBGWarning
    from .geometry import PolarState, from_goal_frame, polar_state, to_goal_frame, wrap_angle
    from .plant import DifferentialDrive, nonholonomic_residual, unicycle_rates
    from .robot import Limits, LimitWarning, Peaks, Plan, TBGRobotController, plan
    from .robot.docking import DockingController, plan_dock
    from .robot.skid import SkidSteerController, fit_skid_steer
    from .simulation import SimulationResult, simulate
    from .timebase import TimeBaseGenerator

#: Where each public name lives; loaded on first use (PEP 562), so that ``import tbgcontrol``
#: and the ``tbg`` command line start fast and import only what they use.
_EXPORTS = {
    "AicardiController": "tbgcontrol.controllers",
    "Atlas": "tbgcontrol.analysis.atlas",
    "BatchResult": "tbgcontrol.analysis.batch",
    "CONTROLLERS": "tbgcontrol.controllers",
    "CanudasController": "tbgcontrol.controllers",
    "Controller": "tbgcontrol.controllers",
    "DifferentialDrive": "tbgcontrol.plant",
    "DockingController": "tbgcontrol.robot.docking",
    "plan_dock": "tbgcontrol.robot.docking",
    "FleetPlan": "tbgcontrol.analysis.fleet",
    "Schedule": "tbgcontrol.analysis.schedule",
    "plan_fleet": "tbgcontrol.analysis.fleet",
    "plan_schedule": "tbgcontrol.analysis.schedule",
    "FastClock": "tbgcontrol.clock",
    "LimitWarning": "tbgcontrol.robot",
    "Limits": "tbgcontrol.robot",
    "Peaks": "tbgcontrol.robot",
    "Plan": "tbgcontrol.robot",
    "PolarController": "tbgcontrol.controllers",
    "PolarState": "tbgcontrol.geometry",
    "SamsonController": "tbgcontrol.controllers",
    "SimulationResult": "tbgcontrol.simulation",
    "SkidSteerController": "tbgcontrol.robot.skid",
    "fit_skid_steer": "tbgcontrol.robot.skid",
    "TBGController": "tbgcontrol.controllers",
    "TBGInputError": "tbgcontrol.errors",
    "TBGWarning": "tbgcontrol.errors",
    "SingularPoseWarning": "tbgcontrol.errors",
    "SteepTimeBaseWarning": "tbgcontrol.errors",
    "TBGRobotController": "tbgcontrol.robot",
    "TimeBaseGenerator": "tbgcontrol.timebase",
    "compute_atlas": "tbgcontrol.analysis.atlas",
    "from_goal_frame": "tbgcontrol.geometry",
    "load_npz": "tbgcontrol.analysis.atlas",
    "make_controller": "tbgcontrol.controllers",
    "nonholonomic_residual": "tbgcontrol.plant",
    "plan": "tbgcontrol.robot",
    "polar_state": "tbgcontrol.geometry",
    "simulate": "tbgcontrol.simulation",
    "simulate_batch": "tbgcontrol.analysis.batch",
    "to_goal_frame": "tbgcontrol.geometry",
    "unicycle_rates": "tbgcontrol.plant",
    "wrap_angle": "tbgcontrol.geometry",
}


#: Modules outside ``controllers/`` that register laws (``tbg-robot``, ``dock``).
_REGISTERING = ("tbgcontrol.robot", "tbgcontrol.robot.docking")


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'tbgcontrol' has no attribute {name!r}")
    if name in ("CONTROLLERS", "make_controller", "Controller"):
        for mod in _REGISTERING:  # every law in the registry, wherever it lives
            importlib.import_module(mod)
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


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
    "SingularPoseWarning",
    "SkidSteerController",
    "SteepTimeBaseWarning",
    "TBGController",
    "TBGInputError",
    "TBGRobotController",
    "TBGWarning",
    "TimeBaseGenerator",
    "__version__",
    "compute_atlas",
    "fit_skid_steer",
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
