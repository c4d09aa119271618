"""Closed-loop simulation: :func:`simulate` and its :class:`SimulationResult`."""

from .result import CSV_COLUMNS, SimulationResult
from .simulate import METHODS, SAMPLED_LAWS, simulate, simulate_loop

__all__ = [
    "CSV_COLUMNS",
    "METHODS",
    "SAMPLED_LAWS",
    "SimulationResult",
    "simulate",
    "simulate_loop",
]
