"""Resolutions of fleet conflicts that keep the common arrival time (see :func:`plan_fleet`).

Two levers, tried in this order until the certified clearance check passes:

1. **Goal reassignment** (robots interchangeable, the set of goal poses kept): the assignment
   that minimises the sum (or the largest) of the robots' shortest ``tf``, restricted to
   assignments that every robot can still run within the arrival time ``T``
   (:func:`scipy.optimize.linear_sum_assignment`). For straight-ish paths the min-sum
   assignment also tends to uncross them.
2. **Timing** (paths kept): law (19)'s path does not depend on ``beta`` or ``tf``, only when a
   robot passes each point does. Each robot may take another ``beta`` and a start delay
   ``d`` (its run then lasts ``T - d``, never shorter than its shortest feasible ``tf`` for
   that ``beta``), so every robot still arrives at ``T``. A greedy repair takes the closest
   conflicting pair and gives one of its robots the timing that maximises its smallest
   distance to all others, while that improves.

The result is re-checked with the full certified clearance check; ``resolution["clear"]``
is that check's verdict, never the search's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..plant import DifferentialDrive
from .fleet import (
    FleetPlan,
    IntArray,
    ReducedPaths,
    _assemble,
    _bounds,
    _commands,
    _poses,
    _shortest,
    _Timing,
    reassign_goals,
)

BETAS = (0.5, 0.6, 0.7, 0.8, 0.9)
DELAY_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
SEARCH_INTERVALS = 256
#: Robots whose timing options are weighed in one round of the repair.
CANDIDATES = 6


def _coarse_cost(
    fp: FleetPlan, goals: np.ndarray, table: np.ndarray, robots: list[DifferentialDrive | None]
) -> np.ndarray:
    """Shortest tf of robot i to goal j, (N, N), on a coarser s grid (ranking only)."""
    n = fp.n
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    paths = ReducedPaths(fp.starts[ii.ravel()], goals[jj.ravel()], n_near=240, n_far=40)
    rob = [robots[i] for i in ii.ravel()]
    tf_min, _, _ = _shortest(paths, fp.beta[ii.ravel()], table[ii.ravel()], rob)
    return tf_min.reshape(n, n)


def _grid_min(xy: np.ndarray) -> np.ndarray:
    """Smallest grid distance of every pair, (N, N) (inf on the diagonal)."""
    d: np.ndarray = np.sqrt(((xy[:, :, None, :] - xy[:, None, :, :]) ** 2).sum(-1)).min(axis=0)
    np.fill_diagonal(d, np.inf)
    return d


def _repair(
    fp: FleetPlan, table: np.ndarray, robots: list[DifferentialDrive | None], max_rounds: int
) -> tuple[np.ndarray, np.ndarray, int]:
    assert fp._paths is not None
    paths = fp._paths
    n, big_t, thr = fp.n, fp.t_arrive, 2.0 * fp.radius
    beta, delay = fp.beta.copy(), fp.delay.copy()
    t = np.linspace(0.0, big_t, SEARCH_INTERVALS + 1)
    # each robot's options: (beta, delay) with T - delay >= its shortest tf for that beta
    opts: list[list[tuple[float, float]]] = []
    for i in range(n):
        bs = sorted({float(fp.beta[i]), *BETAS})
        sub = paths.take([i] * len(bs))
        tf_b, _, _ = _shortest_safe(sub, np.array(bs), table[[i] * len(bs)], [robots[i]] * len(bs))
        o = []
        for b, tmin in zip(bs, tf_b, strict=True):
            if not np.isfinite(tmin) or tmin > big_t:
                continue
            for f in DELAY_FRACTIONS:
                o.append((b, f * (big_t - tmin)))
        opts.append(o or [(float(fp.beta[i]), 0.0)])
    xy = _poses(paths, _Timing(beta, delay, big_t - delay), t)[..., :2]
    rounds = 0
    tried: set[tuple[int, int]] = set()
    while rounds < max_rounds:
        dmin = _grid_min(xy)
        count = (dmin < thr).sum(axis=1)
        if not count.any():
            break
        # the robots in most conflicts first (at most CANDIDATES of them a round)
        cand = [int(i) for i in np.argsort(-count, kind="stable")[:CANDIDATES] if count[i] > 0]
        best_gain, best = 0.0, None
        for i in cand:
            o = opts[i]
            ob = np.array([p[0] for p in o])
            od = np.array([p[1] for p in o])
            sub = paths.take([i] * len(o))
            pi = _poses(sub, _Timing(ob, od, big_t - od), t)[..., :2]  # (K, O, 2)
            others = np.delete(np.arange(n), i)
            d = np.sqrt(((pi[:, :, None, :] - xy[:, None, others, :]) ** 2).sum(-1)).min(axis=0)
            # score: the number of conflicts first, then the smallest clearance
            score = -(d < thr).sum(axis=1) * 1e9 + np.minimum(d, thr * 4).min(axis=1)
            cur_d = dmin[i, others]
            cur = -(cur_d < thr).sum() * 1e9 + np.minimum(cur_d, thr * 4).min()
            order = np.argsort(-score, kind="stable")
            k = next((int(k) for k in order if (i, int(k)) not in tried), None)
            if k is None:
                continue
            gain = float(score[k] - cur)
            if gain > best_gain:
                best_gain, best = gain, (i, k, pi[:, k])
        if best is None:
            break
        i, k, pk = best
        tried.add((i, k))
        beta[i], delay[i] = opts[i][k]
        xy[:, i] = pk
        rounds += 1
    return beta, delay, rounds


def _shortest_safe(
    paths: ReducedPaths, beta: np.ndarray, table: np.ndarray, robots: list[DifferentialDrive | None]
) -> tuple[np.ndarray, Any, Any]:
    """Like ``_shortest`` but an unbounded peak (beta < 1/2 with an acceleration limit) is an
    infinite tf instead of an error."""
    radius = np.array([np.nan if r is None else r.wheel_radius for r in robots])
    track = np.array([np.nan if r is None else r.track for r in robots])
    unit = paths.unit_peaks(beta, radius, track)
    b = _bounds(unit, table)
    with np.errstate(invalid="ignore"):
        tf = np.where(
            np.isfinite(b).any(axis=1) | np.isinf(b).any(axis=1),
            np.nanmax(np.where(np.isnan(b), -1.0, b), axis=1),
            0.0,
        )
    return tf, None, None


def resolve_fleet(
    fp: FleetPlan,
    table: np.ndarray,
    robots: list[DifferentialDrive | None],
    objective: str,
    levers: tuple[str, ...] = ("assign", "timing"),
) -> FleetPlan:
    """Try the resolutions in order; return the first plan that clears, else the best one."""
    big_t = fp.t_arrive
    tried: list[dict[str, Any]] = []
    candidates: list[tuple[str, FleetPlan]] = []
    base = fp
    goals_given = fp.goals
    assign = None
    if "assign" in levers:
        cost = _coarse_cost(fp, goals_given, table, robots)
        assign = reassign_goals(cost, objective, big_t * (1.0 + 1e-3))
    if assign is not None and not np.array_equal(assign, fp.assignment):
        re = _replan(fp, assign, goals_given, table, robots)
        if re is not None:
            tried.append(
                {
                    "step": f"reassign goals (min {objective})",
                    "clear": re.clear,
                    "conflicts": len(re.clearance.conflicts),
                }
            )
            candidates.append(("reassign", re))
            if re.clear:
                return _done(re, tried, "reassign")
            base = re
    for name, start in (("timing", fp), ("reassign + timing", base)):
        if "timing" not in levers or (name == "reassign + timing" and start is fp):
            continue
        beta, delay, rounds = _repair(start, table, robots, max_rounds=3 * start.n)
        assert start._paths is not None
        unit = _shortest(start._paths, beta, table, robots)
        tf_min, limiting, peaks_unit = unit
        cand = _assemble(
            start._paths,
            start.assignment,
            tf_min,
            limiting,
            peaks_unit,
            beta,
            delay,
            big_t,
            table,
            start.radius,
            start.t_requested,
            start.stretched,
        )
        tried.append(
            {
                "step": name,
                "rounds": rounds,
                "clear": cand.clear,
                "conflicts": len(cand.clearance.conflicts),
            }
        )
        candidates.append((name, cand))
        if cand.clear:
            return _done(cand, tried, name)
    best_name, best = min(
        candidates or [("none", fp)],
        key=lambda c: (len(c[1].clearance.conflicts), -c[1].clearance.smallest),
    )
    if len(best.clearance.conflicts) >= len(fp.clearance.conflicts):
        best_name, best = "none", fp
    return _done(best, tried, best_name, cleared=False)


def _replan(
    fp: FleetPlan,
    assign: IntArray,
    goals: np.ndarray,
    table: np.ndarray,
    robots: list[DifferentialDrive | None],
) -> FleetPlan | None:
    paths = ReducedPaths(fp.starts, goals[assign])
    tf_min, limiting, unit = _shortest(paths, fp.beta, table, robots)
    if tf_min.max() > fp.t_arrive * (1.0 + 1e-12):
        return None  # the coarse ranking let one through that does not fit: keep T
    return _assemble(
        paths,
        assign,
        tf_min,
        limiting,
        unit,
        fp.beta,
        np.zeros(fp.n),
        fp.t_arrive,
        table,
        fp.radius,
        fp.t_requested,
        fp.stretched,
    )


def _done(
    fp: FleetPlan, tried: list[dict[str, Any]], applied: str, cleared: bool | None = None
) -> FleetPlan:
    fp.resolution = {"tried": tried, "applied": applied, "clear": fp.clear}
    return fp


_ = _commands
