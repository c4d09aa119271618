"""Reproduce the paper's Figs 3, 4, 7, 8, 9 and 11 and check each claim it makes of them.

:func:`reproduce` writes, for every figure, a PNG, an SVG and the CSV behind it, and
``checks.json`` / ``checks.md``: every claim with its measured value, tolerance and verdict.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, cast

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from scipy.optimize import minimize_scalar

from ..analysis.metrics import settle_time, sign_changes
from ..analysis.startsets import SQ50, circle_starts
from ..controllers import CanudasController, TBGController
from ..errors import TBGInputError
from ..io import atomic_write_text, write_csv
from ..simulation import SimulationResult, simulate
from ..timebase import TimeBaseGenerator
from ..viz._fork import Forked
from ..viz.plotting import draw_robot, mark_goal, save_figure

EPS = 1e-9
STYLES = ("-", "--", "-.", ":")
#: Fixed layouts (figure fractions) of the two kinds of figure: a layout engine would be
#: solved again in every render (~0.2 s a figure).
TWO_ROWS = {"left": 0.15, "right": 0.97, "bottom": 0.08, "top": 0.95, "hspace": 0.08}
SQUARE = {"left": 0.12, "right": 0.97, "bottom": 0.09, "top": 0.94}


@dataclass(frozen=True)
class Check:
    """One claim of the paper, measured.

    Attributes
    ----------
    figure : str
        ``"fig3"`` ...
    claim : str
        What is claimed, in words.
    value : float
        The measured quantity.
    tolerance : float
        The bound it is held to.
    relation : str
        ``"<="`` (value must not exceed tolerance) or ``">"`` (must exceed it).
    kind : str
        ``"check"`` (a measurement that could fail) or ``"fact"`` (holds by construction,
        e.g. a value the closed form clamps: reported, never counted as a passed check).
    """

    figure: str
    claim: str
    value: float
    tolerance: float
    relation: str = "<="
    kind: str = "check"

    @property
    def passed(self) -> bool:
        """Whether the claim holds."""
        if not math.isfinite(self.value):
            return False
        if self.relation == "<=":
            return bool(self.value <= self.tolerance)
        return bool(self.value > self.tolerance)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict, with ``passed``; an infinite value is written as a string."""
        d = asdict(self)
        d["value"] = float(self.value) if math.isfinite(self.value) else str(self.value)
        d["tolerance"] = float(self.tolerance)
        return {**d, "passed": self.passed}


@dataclass
class FigureResult:
    """A reproduced figure: the matplotlib figure, its data table and its checks."""

    name: str
    figure: Figure
    columns: list[str]
    rows: np.ndarray
    checks: list[Check] = field(default_factory=list)


def _cartesian_checks(
    name: str, lab: str, ctrl: TBGController, run: SimulationResult
) -> list[Check]:
    """The run against an independent integration of the Cartesian closed loop (DOP853 in s).

    The figures use the reduced form of law (19), in which ``r = r0 xi`` holds by
    construction; these checks integrate ``d pose/ds`` of law (19) in x, y, theta instead.
    """
    tf = ctrl.tbg.tf
    times = run.t[run.t <= tf]
    exact = TBGController(ctrl.tbg, ctrl.goal, b1_floor=1e-12)  # law (19) without its floor
    # rtol 1e-10 (not the default 1e-12): its own error stays far below what is checked
    # (the largest difference seen, 9% of the tolerance, is the same at 1e-12); 35% fewer steps
    cart = simulate(exact, run.start, t_eval=times, method="cartesian", rtol=1e-10)
    q = cart.goal_frame()
    r0 = max(math.hypot(*q[0, :2]), 1e-300)
    at_tf = int(np.argmin(np.abs(times - tf)))
    pos = math.hypot(q[at_tf, 0], q[at_tf, 1])
    head = abs(math.remainder(float(q[at_tf, 2]), 2 * math.pi))
    diff = np.abs(run.goal_frame()[: times.size] - q)
    return [
        Check(name, f"{lab}: Cartesian integration: position error at tf / r0", pos / r0, 1e-8),
        Check(name, f"{lab}: Cartesian integration: heading error at tf [rad]", head, 1e-7),
        Check(
            name,
            f"{lab}: reduced form vs Cartesian integration: max position difference / r0",
            float(np.max(np.hypot(diff[:, 0], diff[:, 1]))) / r0,
            1e-8,
        ),
        Check(
            name,
            f"{lab}: reduced form vs Cartesian integration: max heading difference [rad]",
            float(np.max(diff[:, 2])),
            1e-7,
        ),
    ]


# -- Figs 3 and 4: the TBG -------------------------------------------------------------
def _tbg_checks(
    name: str, tbg: TimeBaseGenerator, label: str, ode_at: Callable[[np.ndarray], np.ndarray]
) -> list[Check]:
    """The claims of Figs 3 and 4 for one TBG; ``ode_at(t)``: eq. (4) integrated from
    ``1 - EPS`` (:meth:`TimeBaseGenerator.xi_ode`) at the times ``t``."""
    tf, t_eps = tbg.tf, float(tbg.time_at(1.0 - EPS))
    t, t_end = _check_times(tbg)
    res = minimize_scalar(
        lambda t: float(tbg.xi_dot(t)),
        bounds=(0.0, tf),
        method="bounded",
        options={"xatol": 1e-12 * tf},
    )
    ode = ode_at(t)
    return [
        Check(name, f"{label}: xi(tf) = 0 (closed form)", float(tbg.xi(tf)), 0.0, kind="fact"),
        Check(
            name,
            f"{label}: xi(tf - t_eps) = 0 (ODE form from 1 - eps)",
            float(ode_at(t_end)[0]),
            1e-6,
        ),
        Check(name, f"{label}: |xi_dot(0)|", abs(float(tbg.xi_dot(0.0))), 0.0, kind="fact"),
        Check(name, f"{label}: |xi_dot(tf)|", abs(float(tbg.xi_dot(tf))), 0.0, kind="fact"),
        Check(
            name,
            f"{label}: |xi_dot| at tf (1 - 1e-9) against the asymptote (relative)",
            abs(
                float(tbg.xi_dot(tf * (1 - 1e-9)))
                / (float(tbg.xi(tf * (1 - 1e-9))) * float(tbg.gain(tf * (1 - 1e-9))))
                - 1.0
            ),
            1e-9,
        ),
        Check(
            name,
            f"{label}: min xi_dot = -gamma 4^-beta (relative error)",
            abs(res.fun / (-tbg.gamma * 4.0**-tbg.beta) - 1.0),
            1e-9,
        ),
        Check(name, f"{label}: argmin xi_dot = tf/2 (relative)", abs(res.x / (tf / 2) - 1), 1e-5),
        Check(
            name,
            f"{label}: ODE form = closed form shifted by t_eps = {t_eps:.3g} s (max diff)",
            float(np.max(np.abs(ode - tbg.xi(t + t_eps)))),
            1e-8,
        ),
    ]


def _check_times(tbg: TimeBaseGenerator) -> tuple[np.ndarray, np.ndarray]:
    """The times (s) at which :func:`_tbg_checks` reads eq. (4): a grid over ``[0, tf]``, and
    just after ``tf - t_eps`` (where the ODE form must have reached 0)."""
    tf = tbg.tf
    return np.linspace(0.0, tf, 2001), np.array([tf - float(tbg.time_at(1.0 - EPS)) + 1e-9 * tf])


#: The TBGs of Figs 3 and 4, ``(tf [s], beta)``; ``(1, 0.5)`` is in both.
TBG_SETS = {
    "fig3": ((1.0, 0.5), (1.5, 0.5), (2.0, 0.5)),
    "fig4": ((1.0, 0.25), (1.0, 0.5), (1.0, 0.75)),
}


def _tbg_grid(name: str, fast: bool) -> np.ndarray:
    """The output times (s) of Fig. 3 or 4: to 1.1 times its largest tf."""
    t_max = max(tf for tf, _ in TBG_SETS[name]) * 1.1
    return np.linspace(0.0, t_max, 201 if fast else 1001)


#: Eq. (4) integrated once per TBG for both figures and their checks (``(tf, beta, fast)``).
_ODE: dict[tuple[float, float, bool], Callable[[np.ndarray], np.ndarray]] = {}


def _ode_once(tbg: TimeBaseGenerator, fast: bool) -> Callable[[np.ndarray], np.ndarray]:
    """Eq. (4) integrated once (from ``1 - EPS``) for all the times Figs 3 and 4 and the
    checks ask of this TBG: ``ode_at(t)`` for ``t`` among those, or else a solve of its own."""
    key = (tbg.tf, tbg.beta, fast)
    if key in _ODE:
        return _ODE[key]
    grids = [_tbg_grid(n, fast) for n, tbgs in TBG_SETS.items() if (tbg.tf, tbg.beta) in tbgs]
    times = np.unique(np.concatenate([*grids, *_check_times(tbg)]))
    values = tbg.xi_ode(times, EPS)

    def ode_at(t: np.ndarray) -> np.ndarray:
        i = np.searchsorted(times, t).clip(0, times.size - 1)
        if np.array_equal(times[i], t):
            return np.asarray(values[i], dtype=np.float64)
        return tbg.xi_ode(t, EPS)

    _ODE[key] = ode_at
    return ode_at


def _figure_tbg(
    name: str, label: Callable[[TimeBaseGenerator], str], title: str, fast: bool
) -> FigureResult:
    tbgs = [TimeBaseGenerator(tf, beta) for tf, beta in TBG_SETS[name]]
    labels = [label(g) for g in tbgs]
    t = _tbg_grid(name, fast)
    n = t.size
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(5.5, 6.2), sharex=True, gridspec_kw=TWO_ROWS)
    cols, data, checks = ["t"], [t], []
    for i, (g, lab) in enumerate(zip(tbgs, labels, strict=True)):
        ode_at = _ode_once(g, fast)
        xi, xid, ode = g.xi(t), g.xi_dot(t), ode_at(t)
        ax1.plot(t, xi, "k", ls=STYLES[i], label=lab)
        ax1.plot(
            t[:: max(1, n // 25)],
            ode[:: max(1, n // 25)],
            "o",
            ms=3,
            mfc="none",
            mec="0.4",
            label="eq. (4) from 1 - eps" if i == 0 else None,
        )
        ax2.plot(t, xid, "k", ls=STYLES[i], label=lab)
        cols += [f"xi[{lab}]", f"xi_dot[{lab}]", f"xi_ode[{lab}]"]
        data += [xi, xid, ode]
        checks += _tbg_checks(name, g, lab, ode_at)
    ax1.set_ylabel(r"$\xi$")
    ax2.set_ylabel(r"$\dot\xi$ [1/s]")
    ax2.set_xlabel("time [s]")
    ax1.legend(fontsize=8)
    ax2.legend(fontsize=8)
    ax1.set_title(title, fontsize=10)
    for a in (ax1, ax2):
        a.grid(alpha=0.3)
    return FigureResult(name, fig, cols, np.column_stack(data), checks)


def figure3(fast: bool = False) -> FigureResult:
    """Fig. 3: xi and xi_dot for tf = 1, 1.5, 2 s at beta = 0.5, eps = 1e-9."""
    return _figure_tbg(
        "fig3", lambda g: f"tf = {g.tf:g} s", "Fig. 3: xi for different tf (beta = 0.5)", fast
    )


def figure4(fast: bool = False) -> FigureResult:
    """Fig. 4: xi and xi_dot for beta = 0.25, 0.5, 0.75 at tf = 1 s, eps = 1e-9."""
    return _figure_tbg(
        "fig4", lambda g: f"beta = {g.beta:g}", "Fig. 4: xi for different beta (tf = 1 s)", fast
    )


# -- Fig 7: straight trajectories ------------------------------------------------------
def figure7(fast: bool = False) -> FigureResult:
    """Fig. 7: x(t), x_dot(t) from (-10 m, 0, 0) for tf = 1, 2, 3 s, beta = 0.75."""
    x0, n = -10.0, 200 if fast else 1000
    t = np.linspace(0.0, 3.3, 3 * n + 1)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(5.5, 6.2), sharex=True, gridspec_kw=TWO_ROWS)
    cols, data, checks = ["t"], [t], []
    for i, tf in enumerate((1.0, 2.0, 3.0)):
        ctrl = TBGController(TimeBaseGenerator(tf, 0.75))
        run = simulate(ctrl, (x0, 0.0, 0.0), t_eval=np.union1d(t, [tf]))
        keep = np.isin(run.t, t)
        x, v = run.pose[keep, 0], run.v[keep]
        ax1.plot(t, x, "k", ls=STYLES[i], label=f"tf = {tf:g} s")
        ax2.plot(t, v, "k", ls=STYLES[i], label=f"tf = {tf:g} s")
        cols += [f"x[tf={tf:g}]", f"x_dot[tf={tf:g}]"]
        data += [x, v]
        lab = f"tf = {tf:g} s"
        checks += [
            Check(
                "fig7",
                f"{lab}: max |x - x0 xi(t)| / |x0|",
                float(np.max(np.abs(run.pose[:, 0] - x0 * ctrl.tbg.xi(run.t)))) / abs(x0),
                1e-9,
            ),
            Check(
                "fig7",
                f"{lab}: max |y|, |theta| (straight line)",
                float(np.max(np.abs(run.pose[:, 1:]))),
                0.0,
                kind="fact",
            ),
            *_cartesian_checks("fig7", lab, ctrl, run),
            Check(
                "fig7",
                f"{lab}: |x(tf)| / |x0| (arrival at tf)",
                abs(float(run.at(tf)[0])) / abs(x0),
                1e-8,
            ),
        ]
    ax1.set_ylabel("x [m]")
    ax2.set_ylabel(r"$\dot x$ [m/s]")
    ax2.set_xlabel("time [s]")
    ax1.set_title("Fig. 7: straight trajectories (beta = 0.75)", fontsize=10)
    for a in (ax1, ax2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    return FigureResult("fig7", fig, cols, np.column_stack(data), checks)


# -- Figs 8 and 9: curved trajectories -------------------------------------------------
def _figure_circle(name: str, theta0: float, fast: bool) -> FigureResult:
    tbg = TimeBaseGenerator(1.0, 0.75)
    ctrl = TBGController(tbg)
    dt = 5e-3 if fast else 1e-3
    fig, ax = plt.subplots(figsize=(6.2, 6.2), gridspec_kw=SQUARE)
    phi = np.linspace(0, 2 * np.pi, 400)
    ax.plot(10 * np.cos(phi), 10 * np.sin(phi), color="0.6", ls=":", lw=1)
    rows, checks = [], []
    for i, start in enumerate(circle_starts(theta0)):
        run = simulate(ctrl, start, dt=dt)
        ax.plot(run.pose[:, 0], run.pose[:, 1], "k", lw=1.2)
        draw_robot(ax, run.pose[0], 1.2, color="0.8")
        rows.append(np.column_stack([np.full(run.t.size, i), run.t, run.pose, run.u]))
        r0 = math.hypot(start[0], start[1])
        pos, head = run.pose_error()
        lab = f"start ({start[0]:.4g}, {start[1]:.4g}, {start[2]:.4g})"
        checks += [
            Check(name, f"{lab}: position error at tf / r0", pos / r0, 1e-8, kind="fact"),
            Check(name, f"{lab}: heading error at tf [rad]", head, 1e-7, kind="fact"),
            *_cartesian_checks(name, lab, ctrl, run),
            Check(name, f"{lab}: forward/backward switches of v", sign_changes(run.v), 0),
        ]
        if theta0 == math.pi / 2 and abs(abs(start[0]) - SQ50) < 1e-9 and start[0] * start[1] > 0:
            checks += _circle_checks(name, lab, run)
    mark_goal(ax, (0.0, 0.0, 0.0), 2.0)
    ax.set_aspect("equal")
    ax.set_xlim(-12, 12)
    ax.set_ylim(-12, 12)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    deg = "pi/2" if theta0 else "0"
    ax.set_title(
        f"Fig. {name[3:]}: paths from the 10 m circle, theta0 = {deg} rad (beta = 0.75, tf = 1 s)",
        fontsize=9,
    )
    return FigureResult(
        name, fig, ["run", "t", "x", "y", "theta", "v", "omega"], np.vstack(rows), checks
    )


def _circle_checks(name: str, lab: str, run: SimulationResult) -> list[Check]:
    x0, y0 = run.start[0], run.start[1]
    big_r = (x0**2 + y0**2) / (2 * y0)  # eq. (29)
    dist = np.hypot(run.pose[:, 0], run.pose[:, 1] - big_r)
    ps = run.polar()
    inside = ps.r > 1e-3 * ps.r[0]  # b2 from the pose is a ratio of vanishing terms
    return [
        Check(name, f"{lab}: alpha0 (on the circle family)", abs(float(ps.alpha[0])), 1e-12),
        Check(
            name,
            f"{lab}: max |dist to (0, R0) - R0| / R0 (circle, R0 = {big_r:.4g} m)",
            float(np.max(np.abs(dist - abs(big_r)))) / abs(big_r),
            1e-9,
        ),
        Check(
            name,
            f"{lab}: max |b2 R0 + 1| while r > 1e-3 r0 (eq. 30)",
            float(np.max(np.abs(ps.b2[inside] * big_r + 1.0))),
            1e-7,
        ),
    ]


def figure8(fast: bool = False) -> FigureResult:
    """Fig. 8: paths from 8 starts on the 10 m circle with theta0 = pi/2."""
    return _figure_circle("fig8", math.pi / 2, fast)


def figure9(fast: bool = False) -> FigureResult:
    """Fig. 9: paths from 8 starts on the 10 m circle with theta0 = 0."""
    return _figure_circle("fig9", 0.0, fast)


# -- Fig 11: against Canudas de Wit - Sordalen -----------------------------------------
def figure11(fast: bool = False) -> FigureResult:
    """Fig. 11: x(t) and v(t) from (sqrt 50, sqrt 50, pi/2), TBG against CdW-S."""
    start = (SQ50, SQ50, math.pi / 2)
    dt = 5e-3 if fast else 1e-3
    horizon = 10.0
    tbg_ctrl = TBGController(TimeBaseGenerator(1.0, 0.75))
    tbg_run = simulate(tbg_ctrl, start, t_end=horizon, dt=dt)
    cdw = CanudasController()
    cdw_run = simulate(cdw, start, t_end=horizon, dt=dt)
    t_show = 3.0
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(5.5, 6.2), sharex=True, gridspec_kw=TWO_ROWS)
    for run, ls, lab in (
        (tbg_run, "-", "TBG (tf = 1 s, beta = 0.75)"),
        (cdw_run, "--", "Canudas de Wit-Sordalen"),
    ):
        m = run.t <= t_show
        ax1.plot(run.t[m], run.pose[m, 0], "k", ls=ls, label=lab)
        ax2.plot(run.t[m], run.v[m], "k", ls=ls, label=lab)
    ax1.set_ylabel("x [m]")
    ax2.set_ylabel("v [m/s]")
    ax2.set_xlabel("time [s]")
    ax1.set_title("Fig. 11: start (sqrt 50, sqrt 50, pi/2)", fontsize=10)
    for a in (ax1, ax2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    r0 = 10.0
    pos, head = tbg_run.pose_error(int(np.flatnonzero(tbg_run.t == 1.0)[0]))
    r_cdw_tf = float(cdw_run.polar().r[np.flatnonzero(cdw_run.t == 1.0)[0]])
    r = cdw_run.polar().r
    t1 = settle_time(cdw_run.t, r - 0.01 * r[0])
    checks = [
        Check("fig11", "TBG: position error at tf / r0", pos / r0, 1e-8, kind="fact"),
        Check("fig11", "TBG: heading error at tf [rad]", head, 1e-7, kind="fact"),
        *_cartesian_checks("fig11", "TBG", tbg_ctrl, tbg_run),
        Check(
            "fig11",
            "CdW-S: r(tf) / r0 at tf = 1 s (reported; must be > 1%)",
            r_cdw_tf / r0,
            0.01,
            ">",
        ),
        Check(
            "fig11",
            "CdW-S: time to stay within 1% of r0 [s] (must be later than tf = 1 s)",
            t1,
            1.0,
            ">",
        ),
        Check(
            "fig11",
            "CdW-S: alpha = alpha0 exp(-k t) (max deviation)",
            _canudas_alpha_dev(cdw, cdw_run),
            1e-8,
        ),
    ]
    rows = np.column_stack(
        [tbg_run.t, tbg_run.pose[:, 0], tbg_run.v, cdw_run.pose[:, 0], cdw_run.v]
    )
    return FigureResult("fig11", fig, ["t", "x_tbg", "v_tbg", "x_cdws", "v_cdws"], rows, checks)


def _canudas_alpha_dev(ctrl: CanudasController, run: SimulationResult) -> float:
    from ..controllers.canudas import circle_coordinates

    alpha = circle_coordinates(run.goal_frame())[2]
    return float(np.max(np.abs(alpha - alpha[0] * np.exp(-ctrl.k * run.t))))


# -- Fig 5: the coordinate schematic ---------------------------------------------------
def figure5_schematic() -> Figure:
    """A schematic like Fig. 5: circles through the goal tangent to x, theta_d and alpha."""
    fig, ax = plt.subplots(figsize=(5.5, 5.0), gridspec_kw=SQUARE)
    for big_r in (-6, -3, -1.5, 1.5, 3, 6):
        phi = np.linspace(0, 2 * np.pi, 300)
        ax.plot(big_r * np.sin(phi), big_r - big_r * np.cos(phi), color="0.75", lw=0.8)
    x, y = 2.4, 1.8
    big_r = (x * x + y * y) / (2 * y)
    phi = np.linspace(0, 2 * np.pi, 300)
    ax.plot(big_r * np.sin(phi), big_r - big_r * np.cos(phi), "k", lw=1.2)
    theta_d = 2 * math.atan2(y, x)
    theta = theta_d - 0.7
    L = 1.3
    ax.annotate(
        "",
        xy=(x + L * math.cos(theta_d), y + L * math.sin(theta_d)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "->", "color": "C0", "lw": 1.5},
    )
    ax.text(x + L * math.cos(theta_d), y + L * math.sin(theta_d) + 0.15, r"$\theta_d$", color="C0")
    draw_robot(ax, (x, y, theta), 0.6, color="C1")
    ax.annotate(
        "",
        xy=(x + L * math.cos(theta), y + L * math.sin(theta)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "->", "color": "C1", "lw": 1.5},
    )
    ax.text(x + L * math.cos(theta) + 0.1, y + L * math.sin(theta), r"$\theta$", color="C1")
    arc = np.linspace(theta, theta_d, 30)
    ax.plot(x + 0.8 * np.cos(arc), y + 0.8 * np.sin(arc), color="C3")
    ax.text(
        x + 0.95 * math.cos((theta + theta_d) / 2),
        y + 0.95 * math.sin((theta + theta_d) / 2),
        r"$\alpha$",
        color="C3",
    )
    ax.plot([0, x], [0, y], "k:", lw=1)
    ax.text(x / 2 + 0.1, y / 2 - 0.3, "r", fontsize=11)
    ax.plot([0, 0], [0, big_r], color="0.5", lw=0.8, ls="--")
    ax.text(0.1, big_r / 2, r"$R_0$", color="0.3")
    mark_goal(ax, (0, 0, 0), 1.0)
    ax.axhline(0, color="0.3", lw=0.6)
    ax.set_aspect("equal")
    ax.set_xlim(-4.5, 5)
    ax.set_ylim(-4, 5.5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Fig. 5: the circle family through the goal, theta_d and alpha", fontsize=9)
    return fig


FIGURES: dict[str, Callable[[bool], FigureResult]] = {
    "fig3": figure3,
    "fig4": figure4,
    "fig7": figure7,
    "fig8": figure8,
    "fig9": figure9,
    "fig11": figure11,
}


def checks_markdown(checks: list[Check]) -> str:
    """The checks as a Markdown table."""
    lines = ["| figure | claim | value | tolerance | result |", "|---|---|---|---|---|"]
    for c in checks:
        rel = "<=" if c.relation == "<=" else ">"
        verdict = (
            ("fact" if c.passed else "**FAIL**")
            if c.kind == "fact"
            else ("pass" if c.passed else "**FAIL**")
        )
        claim = c.claim.replace("|", "\\|")  # a bare pipe would split the cell
        lines.append(
            f"| {c.figure} | {claim} | {c.value:.3g} | {rel} {c.tolerance:.3g} | {verdict} |"
        )
    real = [c for c in checks if c.kind == "check"]
    facts = [c for c in checks if c.kind == "fact"]
    n_ok = sum(c.passed for c in real)
    n_facts = sum(c.passed for c in facts)
    lines += [
        "",
        f"{n_ok} of {len(real)} checks pass; {n_facts} of {len(facts)} facts that hold by "
        "construction (reported, not counted) hold.",
    ]
    return "\n".join(lines) + "\n"


def reproduce(
    out: str | Path,
    fast: bool = False,
    figures: list[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[Check]:
    """Write every figure (PNG, SVG, CSV) and the checks into folder ``out``.

    Parameters
    ----------
    out : str or Path
        Output folder, created if missing (its parent must exist).
    fast : bool
        Coarser output grids (the checks are the same).
    figures : list of str, optional
        Subset of ``fig3, fig4, fig7, fig8, fig9, fig11``.
    progress : callable, optional
        Called with a short message as each figure is done.

    Returns
    -------
    list of Check
    """
    folder = Path(out)
    if not folder.parent.is_dir():
        raise TBGInputError(f"parent folder of --out {str(folder)!r} does not exist")
    names = figures or list(FIGURES)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise TBGInputError(f"unknown figure(s) {unknown}; choose from {list(FIGURES)}")
    folder.mkdir(exist_ok=True)
    here, there = _split(names)
    child = Forked.start(_write_figures, folder, fast, there, None, numba=False) if there else None
    if child is None:  # all here
        here, there = [*here, *there], []
    try:
        done = _write_figures(folder, fast, here, progress)
        if child is not None:
            theirs = cast(dict[str, list[Check]], child.result())
            for n in there:
                _report(n, theirs[n], progress)
            done.update(theirs)
    except BaseException:
        if child is not None:
            child.kill()
        raise
    checks = [c for n in names for c in done[n]]
    atomic_write_text(
        folder / "checks.json", json.dumps([c.as_dict() for c in checks], indent=1) + "\n"
    )
    atomic_write_text(folder / "checks.md", checks_markdown(checks))
    return checks


#: CPU seconds each figure takes to compute and save (PNG and SVG), for splitting the work
#: in two; ``fig5`` is the schematic.
COST = {"fig3": 1.3, "fig4": 0.9, "fig7": 0.4, "fig8": 0.8, "fig9": 0.8, "fig11": 0.6, "fig5": 0.3}


def _split(names: list[str]) -> tuple[list[str], list[str]]:
    """Two groups of figures (``fig5`` among them) of about equal cost: here and forked.

    Figs 3 and 4 stay together: they share a TBG (its eq. (4) is integrated once).
    """
    units = [[n] for n in [*names, "fig5"] if n not in ("fig3", "fig4")]
    units.append([n for n in names if n in ("fig3", "fig4")])
    here: list[str] = []
    there: list[str] = []
    for unit in sorted((u for u in units if u), key=lambda u: -sum(COST[k] for k in u)):
        (here if sum(COST[k] for k in here) <= sum(COST[k] for k in there) else there).extend(unit)
    return here, there


def _report(name: str, checks: list[Check], progress: Callable[[str], None] | None) -> None:
    if progress is not None and name != "fig5":
        real = [c for c in checks if c.kind == "check"]
        progress(f"{name}: {sum(c.passed for c in real)}/{len(real)} checks pass")


def _save(fig: Figure, folder: Path, name: str) -> None:
    """``name.png`` and ``name.svg``, each rendered once."""
    save_figure(fig, folder / f"{name}.png", dpi=130, pil_kwargs={"compress_level": 1})
    fig.set_layout_engine("none")  # a layout engine, if any, is solved once (PNG) and kept
    save_figure(fig, folder / f"{name}.svg")
    plt.close(fig)


def _write_figures(
    folder: Path, fast: bool, names: list[str], progress: Callable[[str], None] | None
) -> dict[str, list[Check]]:
    """Compute and write each of ``names`` (``fig5``: the schematic); their checks."""
    done: dict[str, list[Check]] = {}
    for n in names:
        if n == "fig5":
            _save(figure5_schematic(), folder, "fig5")
            done[n] = []
            continue
        res = FIGURES[n](fast)
        _save(res.figure, folder, n)
        write_csv(folder / f"{n}.csv", res.columns, res.rows)
        done[n] = res.checks
        _report(n, res.checks, progress)
    return done


def figure_runs(number: int) -> tuple[list[SimulationResult], str]:
    """The runs of the paper's Fig. ``number`` (7, 8, 9 or 11) for an animation, and a title."""

    if number == 7:
        runs = [
            simulate(TBGController(TimeBaseGenerator(tf, 0.75)), (-10.0, 0.0, 0.0), t_end=3.0)
            for tf in (1.0, 2.0, 3.0)
        ]
        return runs, "Fig. 7: straight runs, tf = 1, 2, 3 s"
    if number == 11:
        start = (SQ50, SQ50, math.pi / 2)
        runs = [
            simulate(TBGController(TimeBaseGenerator(1.0, 0.75)), start, t_end=3.0),
            simulate(CanudasController(), start, t_end=3.0),
        ]
        return runs, "Fig. 11: TBG (C0) vs Canudas de Wit-Sordalen (C1)"
    theta0 = math.pi / 2 if number == 8 else 0.0
    ctrl = TBGController(TimeBaseGenerator(1.0, 0.75))
    runs = [simulate(ctrl, s, dt=2e-3) for s in circle_starts(theta0)]
    return runs, f"Fig. {number}: TBG from the 10 m circle, tf = 1 s"
