"""The robot loop: the TBG controller for a real control loop, its law, estimator, limits and
planning."""

from .limits import Limits, LimitWarning
from .loop import TBGRobotController
from .planning import Peaks, Plan, plan, unit_peaks

__all__ = ["LimitWarning", "Limits", "Peaks", "Plan", "TBGRobotController", "plan", "unit_peaks"]
