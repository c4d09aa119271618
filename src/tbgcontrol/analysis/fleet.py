r"""Fleets that arrive together: :func:`plan_fleet` and the space-time clearance check.

Every robot runs law (19) to its own goal, all with one arrival time ``T``: the largest of
the robots' shortest feasible ``tf`` (or a requested ``t_arrive``, stretched to that if it
is too short). Running a robot slower than its shortest ``tf`` is always feasible: on the
same path its speeds scale as ``1/tf`` and its accelerations as ``1/tf^2``.

Cheap for many robots because of the reduction of law (19) (``docs/reduction.md``): in
``s = ln xi`` the path of each robot is one scalar ODE in ``u = sin(psi)``,

    du/ds = u + alpha0 e^s cos(psi),    r = r0 e^s,
    phi = phi0 + (psi - psi0) + alpha0 (1 - e^s),
    theta = theta0 + 2 (psi - psi0) + alpha0 (1 - e^s),

which contains neither ``tf`` nor ``beta``. All robots are integrated at once (classical RK4,
vectorised over robots, on a fixed grid in ``s``); a pose at any time ``t`` is then the path at
``s = ln xi(t)``, the grid values joined by cubic Hermite interpolation in ``s`` (``du/ds``
known exactly at the nodes). The peaks at ``tf = 1 s`` are closed-form functions of ``s`` and
``psi`` on the grid (as in :func:`tbgcontrol.plan`), so each robot's shortest ``tf`` is one
division per limit. Starts within ``FALLBACK_B1`` of the singular set ``b1 = 0``, where the
path changes on the scale ``b1(0)^2`` near the start, are planned by :func:`tbgcontrol.plan`.

The clearance check works on the runs in space-time: all robots' positions on a common
uniform time grid of ``CLEAR_INTERVALS`` intervals, the distance of every pair at every grid
time, each pair's smallest one refined by cubic Hermite interpolation of both positions in
time (exact positions and velocities at the grid times). It is *certified* against the
threshold ``2 radius``: between two grid times ``d(t) >= (d_k + d_k+1 - L dt) / 2`` with
``L = peak_v_a + peak_v_b`` (a bound on the relative speed), and every interval where that
bound falls below ``2 radius`` while the grid distances do not is subdivided with exact
positions until the bound clears it or a sample conflicts. So "clear" is never reported
for a fleet that is not.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .._validate import open_unit, poses, positive_float
from ..errors import TBGInputError
from ..plant import DifferentialDrive
from ..robot.limits import Limits
from ._fleet_core import (
    Clearance,
    FleetPlan,
    ReducedPaths,
    _assemble,
    _limit_table,
    _per_robot,
    _shortest,
    check_clearance,
    reassign_goals,
)

__all__ = ["Clearance", "FleetPlan", "check_clearance", "plan_fleet", "reassign_goals"]


def plan_fleet(
    starts: ArrayLike,
    goals: ArrayLike,
    beta: float | ArrayLike = 0.75,
    *,
    limits: Limits | Sequence[Limits | None] | None = None,
    robots: DifferentialDrive | Sequence[DifferentialDrive | None] | None = None,
    radius: float = 0.0,
    t_arrive: float | None = None,
    resolve: bool = False,
    assignment: str = "sum",
    levers: tuple[str, ...] = ("assign", "timing"),
) -> FleetPlan:
    """Plan a fleet of law-(19) runs that all arrive at one time, and check their clearance.

    Parameters
    ----------
    starts, goals : array_like, shape (N, 3)
        Start and goal poses (m, m, rad), world frame; robot ``i`` goes to ``goals[i]``.
    beta : float or array_like, shape (N,)
        TBG power parameter(s) in (0, 1).
    limits : Limits or sequence of Limits, optional
        One for all robots or one per robot (``None``: no limit for that robot).
    robots : DifferentialDrive or sequence, optional
        Wheel geometry (needed for ``wheel_speed_max``).
    radius : float
        Robot radius, m (>= 0): a pair conflicts where its centres come closer than
        ``2 radius``.
    t_arrive : float, optional
        Requested common arrival time, s; stretched (``stretched=True``) to the largest
        shortest feasible ``tf`` if shorter. Default: that time. Needed without limits.
    resolve : bool
        If the runs conflict, search for a resolution that keeps the arrival time (a goal
        reassignment, then per-robot ``beta`` and start delays) and apply it if it clears
        (or, if none clears, the best found); ``resolution`` says what was tried.
    assignment : {"sum", "max"}
        Objective of the goal reassignment of ``resolve``: the sum of the shortest ``tf``,
        or the largest one (ties broken by the sum).
    levers : tuple of str
        What ``resolve`` may change: ``"assign"`` (goal reassignment, for interchangeable
        robots) and/or ``"timing"`` (per-robot ``beta`` and start delay, paths kept).

    Returns
    -------
    FleetPlan

    Raises
    ------
    TBGInputError
        For bad poses, shapes, limits, or neither limits nor ``t_arrive``.
    """
    p0 = poses(starts, "starts").reshape(-1, 3)
    g0 = poses(goals, "goals").reshape(-1, 3)
    n = p0.shape[0]
    if g0.shape[0] != n:
        raise TBGInputError(f"starts and goals differ in number: {n} vs {g0.shape[0]}")
    if n == 0:
        raise TBGInputError("plan_fleet needs at least one robot")
    betas = np.broadcast_to(np.asarray(beta, dtype=np.float64), (n,)).copy()
    for i, b in enumerate(betas):
        open_unit(b, f"beta[{i}]" if np.ndim(beta) else "beta")
    radius = float(radius)
    if not math.isfinite(radius) or radius < 0.0:
        raise TBGInputError(f"radius must be finite and >= 0, got {radius!r}")
    if assignment not in ("sum", "max"):
        raise TBGInputError(f"assignment must be 'sum' or 'max', got {assignment!r}")
    bad = set(levers) - {"assign", "timing"}
    if bad or not levers:
        raise TBGInputError(f"levers must be some of ('assign', 'timing'), got {levers!r}")
    lims = _per_robot(limits, n, Limits, "limits")
    robs = _per_robot(robots, n, DifferentialDrive, "robots")
    table = _limit_table(lims, robs)
    if t_arrive is not None:
        t_arrive = positive_float(t_arrive, "t_arrive")
    elif not np.isfinite(table).any():
        raise TBGInputError("plan_fleet needs limits or t_arrive")
    paths = ReducedPaths(p0, g0)
    tf_min, limiting, unit = _shortest(paths, betas, table, robs)
    t_need = float(tf_min.max())
    if t_need <= 0.0 and t_arrive is None:
        raise TBGInputError("every robot starts at its goal: nothing to plan")
    t_common = t_need if t_arrive is None else max(t_arrive, t_need)
    stretched = t_arrive is not None and t_need > t_arrive
    ident = np.arange(n)
    fp = _assemble(
        paths,
        ident,
        tf_min,
        limiting,
        unit,
        betas,
        np.zeros(n),
        t_common,
        table,
        radius,
        t_arrive,
        stretched,
    )
    if resolve and not fp.clear:
        from .fleet_resolve import resolve_fleet

        fp = resolve_fleet(fp, table, robs, assignment, levers)
    return fp
