"""The result of a closed-loop run: :class:`SimulationResult`, and its output-time grid."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._validate import FloatArray
from ..controllers.base import Controller
from ..errors import TBGInputError
from ..geometry import PolarState, polar_state, to_goal_frame, wrap_angle
from ..io import csv_text, write_text

if TYPE_CHECKING:
    from matplotlib.figure import Figure

CSV_COLUMNS = ("t", "x", "y", "theta", "v", "omega")


@dataclass
class SimulationResult:
    """One closed-loop run, sampled at the output times.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Output times, s.
    pose : ndarray, shape (n, 3)
        World poses ``(x [m], y [m], theta [rad])``, theta continuous (unwrapped).
    u : ndarray, shape (n, 2)
        Commands ``(v [m/s], omega [rad/s])`` the controller gives at those poses.
    controller : Controller
        The law that ran.
    start, goal : ndarray, shape (3,)
        Start and goal poses, world frame.
    method : str
        How the run was integrated.
    success : bool
        Whether the integrator finished.
    message : str
        The integrator's message.
    nfev : int
        Number of right-hand-side evaluations of the integrator (0 for a sampled run).
    samples : int
        Number of samples of a sampled-data run (0 for a continuous one).
    extra : dict
        Further parameters of the run (rate, noise, seed, ...).
    """

    t: FloatArray
    pose: FloatArray
    u: FloatArray
    controller: Controller
    start: FloatArray
    goal: FloatArray
    method: str
    success: bool = True
    message: str = ""
    nfev: int = 0
    samples: int = 0
    extra: dict[str, Any] = field(default_factory=dict)
    pose_goal: FloatArray | None = None

    @property
    def v(self) -> FloatArray:
        """Linear speed column, m/s."""
        return self.u[:, 0]

    @property
    def omega(self) -> FloatArray:
        """Angular speed column, rad/s."""
        return self.u[:, 1]

    @property
    def params(self) -> dict[str, Any]:
        """Run parameters: controller name and parameters, start, goal, method."""
        return {
            "controller": self.controller.name,
            **self.controller.params,
            "start": [float(a) for a in self.start],
            "goal": [float(a) for a in self.goal],
            "method": self.method,
            **self.extra,
        }

    def goal_frame(self) -> FloatArray:
        """Poses in the goal frame, shape (n, 3), as integrated (full relative precision)."""
        if self.pose_goal is not None:
            return self.pose_goal
        return to_goal_frame(self.pose, self.goal)

    def polar(self) -> PolarState:
        """The paper's ``(r, theta_d, alpha, b1, b2)`` along the run (goal frame)."""
        return polar_state(self.goal_frame())

    def pose_error(self, index: int = -1) -> tuple[float, float]:
        """``(position error [m], |heading error| [rad])`` at row ``index`` (default: last)."""
        q = self.goal_frame()[index]
        return float(math.hypot(q[0], q[1])), float(abs(wrap_angle(q[2])))

    def at(self, t: float) -> FloatArray:
        """Pose at output time ``t`` (s), which must be one of the rows."""
        hits = np.flatnonzero(np.isclose(self.t, t, rtol=0.0, atol=1e-12 * max(1.0, abs(t))))
        if hits.size == 0:
            raise TBGInputError(f"t={t!r} is not an output time of this run")
        return np.asarray(self.pose[hits[0]], dtype=np.float64)

    # -- output ------------------------------------------------------------------------
    def table(self) -> FloatArray:
        """The run as one array with columns ``t, x, y, theta, v, omega``."""
        return np.column_stack([self.t, self.pose, self.u])

    def to_csv(self, path: str | Path | None = None) -> str:
        """CSV, header ``t,x,y,theta,v,omega`` (SI units, rad); written atomically if ``path``."""
        text = csv_text(CSV_COLUMNS, self.table())
        if path is not None:
            write_text(path, text)
        return text

    def to_json(self, path: str | Path | None = None) -> str:
        """JSON: the CSV's columns as arrays plus ``params``; written atomically if ``path``."""
        doc: dict[str, Any] = {
            name: col.tolist() for name, col in zip(CSV_COLUMNS, self.table().T, strict=True)
        }
        doc["params"] = self.params
        text = json.dumps(doc, indent=1) + "\n"
        if path is not None:
            write_text(path, text)
        return text

    def plot(self, path: str | Path | None = None, **kw: Any) -> Figure:
        """Path in the plane with the robot drawn, and ``v(t)``, ``omega(t)``, ``r(t)``.

        See :func:`tbgcontrol.viz.plotting.plot_run`; saved atomically when ``path`` is given.
        """
        from ..viz.plotting import plot_run

        return plot_run(self, path, **kw)


def _output_times(t_end: float, dt: float, tf: float | None = None) -> FloatArray:
    """Rows every ``dt`` from 0, with exact rows at ``tf`` (if ``<= t_end``) and ``t_end``.

    Parameters
    ----------
    t_end : float
        Last time, s.
    dt : float
        Spacing, s.
    tf : float, optional
        Arrival time that must have its own row, s.
    """
    n = math.floor(t_end / dt * (1.0 + 1e-12))
    grid = dt * np.arange(n + 1, dtype=np.float64)
    must = [0.0, t_end] + ([tf] if tf is not None and tf <= t_end else [])
    keep = np.ones(grid.shape, dtype=bool)
    for m in must:
        keep &= np.abs(grid - m) > 1e-9 * dt
    return np.unique(np.concatenate([grid[keep], must]))
