"""The bench's table for ``docs/physics.md``: robot x start x tf x rate x latency x law.

:func:`build` runs every case on the bench, writes the Markdown table (final errors,
arrival time, peak wheel command, tip angle, and whether the issue's targets hold) and its
figures. ``python docs/physics_table.py`` regenerates the docs; ``quick=True`` is the
small form the tests run.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..io import write_text
from ..robot import LimitWarning
from .bench import Bench, RunResult
from .calibrate import calibrate_skid
from .figure import run_figure
from .laws import HEADROOM, bench_controller, reads_wheels, time_budget
from .robots import RobotSpec, diffbot, husky

PI = math.pi
#: the issue's targets (section 3)
POS_TOL_MM, HEAD_TOL_DEG = 5.0, 0.5
SKID_POS_TOL_MM, SKID_HEAD_TOL_DEG = 20.0, 2.0
STARTS = {
    "generic (-2, 1, 0)": (-2.0, 1.0, 0.0),
    "b1 = 0, alpha0 = -pi (0, 2, 0)": (0.0, 2.0, 0.0),
    "0.3 m behind, facing away (-0.3, 0, pi)": (-0.3, 0.0, PI),
    "(1.5, -1, 2)": (1.5, -1.0, 2.0),
}


@dataclass(frozen=True)
class Case:
    """One run of the table."""

    robot: str
    start: str
    tf: float
    rate: float
    latency: int
    law: str
    noise: tuple[float, float] | None = None
    seed: int | None = None


def meets(s: dict[str, float], wheel_max: float, skid: bool = False) -> bool:
    """Whether one noise-free run meets the issue's targets (``skid``: the skid steer's,
    2 cm and 2 deg at tf + 2 periods and at tf + 1 s, safe)."""
    if skid:
        return (
            max(s["pos_tf2"], s["pos_end"]) <= SKID_POS_TOL_MM
            and max(s["head_tf2"], s["head_end"]) <= SKID_HEAD_TOL_DEG
            and s["finite"] == 1.0
            and s["peak_wheel"] <= wheel_max + 1e-9
            and s["tip"] < 10.0
        )
    return (
        s["pos_tf2"] <= POS_TOL_MM
        and s["head_tf2"] <= HEAD_TOL_DEG
        and s["pos_end"] <= POS_TOL_MM
        and s["head_end"] <= HEAD_TOL_DEG
        and s["arrival"] <= 0.1
        and s["finite"] == 1.0
        and s["peak_wheel"] <= wheel_max + 1e-9
        and s["tip"] < 10.0
    )


def skid_model(bench: Bench) -> tuple[float, float]:
    """``(offset, turn_gain)`` of the bench's robot on its floor: calibrated once
    (:func:`~tbgcontrol.physics.calibrate.calibrate_skid`) and kept on the bench."""
    if bench.skid_model is None:
        bench.skid_model = calibrate_skid(bench)
    return bench.skid_model


def run_case(case: Case, spec: RobotSpec, bench: Bench) -> RunResult:
    """Run one case (``LimitWarning`` of a stretched ``tf`` is expected and silenced)."""
    start = STARTS[case.start]
    skid = skid_model(bench) if case.law == "tbg-skid" else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        ctl = bench_controller(
            case.law,
            spec,
            start,
            (0.0, 0.0, 0.0),
            case.tf,
            0.75,
            rate=case.rate,
            latency=case.latency,
            noise=case.noise,
            skid=skid,
        )
        return bench.run(
            ctl,
            start,
            case.rate,
            latency=case.latency,
            noise=case.noise,
            seed=case.seed,
            odometry=reads_wheels(case.law, spec),
            t_end=time_budget(spec, start, (0.0, 0.0, 0.0), case.tf, 0.75),
        )


def _robots(quick: bool) -> dict[str, RobotSpec]:
    robots = {"diffbot": diffbot()}
    if not quick:
        robots.update(
            {
                "diffbot heavy (20 kg, 4 N m)": diffbot(name="heavy", mass=20.0, max_torque=4.0),
                "diffbot big wheels (r 8 cm, track 0.4 m)": diffbot(
                    name="bigwheel", wheel_radius=0.08, track=0.4, wheel_speed_max=20.0
                ),
                "diffbot narrow (5 kg, track 0.2 m, 1 N m)": diffbot(
                    name="narrow", track=0.2, mass=5.0, max_torque=1.0
                ),
                "diffbot weak motors (0.6 N m)": diffbot(name="weak", max_torque=0.6),
                "husky": husky(),
                "husky-servo": husky(yaw_servo=True),
            }
        )
    return robots


def cases(quick: bool) -> list[Case]:
    """The table's runs."""
    s3 = list(STARTS)[:3]
    if quick:
        return [
            Case("diffbot", s3[0], 3.0, 50.0, 0, "tbg"),
            Case("diffbot", s3[0], 3.0, 50.0, 1, "tbg"),
            Case("diffbot", s3[0], 3.0, 50.0, 0, "aicardi"),
        ]
    out = [
        Case("diffbot", s, tf, rate, lat, "tbg")
        for s in s3
        for tf in (4.0, 10.0)
        for rate in (50.0, 20.0)
        for lat in (0, 1, 2)
    ]
    out += [
        Case("diffbot", s, tf, rate, 0, law)
        for law in ("aicardi", "polar")
        for s in s3
        for tf in (4.0, 10.0)
        for rate in (50.0, 20.0)
    ]
    for robot in list(_robots(False))[1:5]:
        out += [Case(robot, s, 4.0, 50.0, lat, "tbg") for s in s3 for lat in (0, 2)]
    out += [
        Case("husky", s, 8.0, 50.0, 0, law)
        for law in ("tbg", "aicardi", "polar")
        for s in (next(iter(STARTS)), list(STARTS)[3])
    ]
    # the skid steer as shipped and with a yaw-rate loop in its driver, SkidSteerController
    # calibrated on the same floor (calibrate_skid): every start
    out += [Case(r, s, 8.0, 50.0, 0, "tbg-skid") for r in ("husky", "husky-servo") for s in STARTS]
    # the skid steer told only its geometric radius and track: the model learned on-line
    # (the yaw-servo one from its measured wheel speeds: reads_wheels)
    out += [
        Case(r, s, 8.0, 50.0, 0, "tbg-skid-learn") for r in ("husky", "husky-servo") for s in STARTS
    ]
    return out


def noise_cases(quick: bool) -> list[list[Case]]:
    """Groups of seeds: pose noise 1 cm / 1 deg, declared."""
    noise = (0.01, math.radians(1.0))
    seeds = range(3) if quick else range(20)
    groups = [
        ("diffbot", s, tf, rate)
        for s in list(STARTS)[:3]
        for tf, rate in ((4.0, 50.0), (10.0, 20.0))
    ]
    if quick:
        groups = groups[:1]
    return [
        [Case(r, s, tf, rate, 0, "tbg", noise, seed) for seed in seeds] for r, s, tf, rate in groups
    ]


FIGURES = {
    ("diffbot", list(STARTS)[1], 4.0, 50.0, 2, "tbg"): "physics-diffbot-b1zero-tbg.png",
    ("diffbot", list(STARTS)[1], 4.0, 50.0, 0, "aicardi"): "physics-diffbot-b1zero-aicardi.png",
    ("diffbot", list(STARTS)[2], 4.0, 20.0, 2, "tbg"): "physics-diffbot-behind-tbg.png",
    ("husky", next(iter(STARTS)), 8.0, 50.0, 0, "tbg"): "physics-husky-tbg.png",
    ("diffbot", next(iter(STARTS)), 3.0, 50.0, 0, "tbg"): "physics-quick.png",
}


def _fmt(x: float, digits: int = 2) -> str:
    return "inf" if not math.isfinite(x) else f"{x:.{digits}f}"


def build(md: Path, img: Path, quick: bool = False) -> dict[str, Any]:
    """Run the table's cases; write ``md`` and the figures into ``img``; return a summary."""
    t0 = time.perf_counter()
    robots = _robots(quick)
    img.mkdir(parents=True, exist_ok=True)
    benches = {name: Bench(spec) for name, spec in robots.items()}
    rows: list[tuple[Case, dict[str, float], bool]] = []
    try:
        for case in cases(quick):
            spec = robots[case.robot]
            res = run_case(case, spec, benches[case.robot])
            s = res.summary()
            s["tf_run"] = res.tf
            skid = case.law.startswith("tbg-skid")
            rows.append((case, s, meets(s, spec.wheel_speed_max, skid)))
            key = (case.robot, case.start, case.tf, case.rate, case.latency, case.law)
            if key in FIGURES:
                fig = run_figure(res, spec.track, f"{case.law} on {spec.name}: {case.start}")
                fig.savefig(img / FIGURES[key], dpi=90)
        noise_rows = []
        for group in noise_cases(quick):
            sums = [run_case(c, robots[c.robot], benches[c.robot]).summary() for c in group]
            pos = np.array([s["pos_end"] for s in sums])
            head = np.array([s["head_end"] for s in sums])
            noise_rows.append((group[0], len(group), pos, head))
    finally:
        for b in benches.values():
            b.close()
    text = _markdown(rows, noise_rows, time.perf_counter() - t0, quick)
    write_text(md, text)
    tbg = [ok for c, _, ok in rows if c.law == "tbg"]
    return {"runs": len(rows), "tbg_met": sum(tbg), "tbg_runs": len(tbg), "rows": rows}


def _markdown(
    rows: list[tuple[Case, dict[str, float], bool]],
    noise_rows: list[tuple[Case, int, Any, Any]],
    seconds: float,
    quick: bool,
) -> str:
    head = (
        "| robot | start | tf [s] (run) | rate [Hz] | latency [ticks] | law | pos @tf+2T [mm] "
        "| head @tf+2T [deg] | pos @tf+1s [mm] | head @tf+1s [deg] | within 1 cm/1 deg "
        "from tf + [s] | peak wheel [rad/s] | tip [deg] | targets |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    body = ""
    for c, s, ok in rows:
        body += (
            f"| {c.robot} | {c.start} | {c.tf:g} ({s['tf_run']:.2f}) | {c.rate:g} | {c.latency} "
            f"| {c.law} | {_fmt(s['pos_tf2'], 3)} | {_fmt(s['head_tf2'], 3)} "
            f"| {_fmt(s['pos_end'], 3)} | {_fmt(s['head_end'], 3)} | {_fmt(s['arrival'])} "
            f"| {_fmt(s['peak_wheel'], 1)} | {_fmt(s['tip'])} | {'yes' if ok else 'no'} |\n"
        )
    tbg = [(c, ok) for c, _, ok in rows if c.law in ("tbg", "tbg-skid", "tbg-skid-learn")]
    by_robot: dict[str, list[bool]] = {}
    for c, ok in tbg:
        by_robot.setdefault(c.robot, []).append(ok)
    met = "; ".join(f"{r}: {sum(v)}/{len(v)}" for r, v in by_robot.items())
    noise = (
        "| start | tf [s] | rate [Hz] | seeds | median pos [mm] | worst pos [mm] "
        "| median head [deg] | worst head [deg] | targets (median <= 1 sigma, worst <= 3) |\n"
        "|---|---|---|---|---|---|---|---|---|\n"
    )
    for c, n, pos, hd in noise_rows:
        ok = (
            np.median(pos) <= 10.0
            and pos.max() <= 30.0
            and np.median(hd) <= 1.0
            and hd.max() <= 3.0
        )
        noise += (
            f"| {c.start} | {c.tf:g} | {c.rate:g} | {n} | {np.median(pos):.2f} | {pos.max():.2f} "
            f"| {np.median(hd):.3f} | {hd.max():.3f} | {'yes' if ok else 'no'} |\n"
        )
    figs = "\n".join(
        f"![{name}](img/{name})" for key, name in FIGURES.items() if (key[2] == 3.0) == quick
    )
    return f"""# The physics bench

Generated by `python docs/physics_table.py`{" --quick" if quick else ""} ({len(rows)} runs and
{sum(n for _, n, _, _ in noise_rows)} noisy runs in {seconds:.0f} s). Do not edit by hand.

PyBullet, physics at 1 kHz, torque-limited velocity motors on every driven wheel, the
axle centre's true pose read at the control rate. The TBG controller
(`TBGRobotController.sample_command`, beta = 0.75) is told only the geometric wheel radius
and track and the limits a user would declare from the robot's data (`RobotSpec.limits()`):
its wheel speed limit, half the wheel acceleration its motors give every wheel at once
(`wheel_accel_max`: a straight push or, on a narrow heavy robot, a spin), and on the
two-wheel robots half the longitudinal and lateral accelerations that tip it over (`a_max`,
`lateral_accel_max`: its centre of mass over its wheels and caster), with `headroom={HEADROOM}`, the
latency in seconds and, in the noise rows, the noise. A `tf` too short for these limits is
stretched by `plan` ("tf (run)"). `tbg-skid` rows: `SkidSteerController` on the
Husky (as shipped, and with a gyro yaw-rate loop in its motor driver: husky-servo), given
the no-slip point and turn gain of a calibration drive on the same floor (`calibrate_skid`);
its plan stretches `tf` to the turn the robot makes, and its target is 2 cm / 2 deg.
`tbg-skid-learn` rows: the same controller told only the geometric radius and track, which
learns the no-slip point and turn gain on-line from the run's poses and wheel speeds (the
measured ones on husky-servo, whose driver changes the ones sent); a new turn gain is a
new run from where the robot is, to the same arrival unless the limits stretch it, a new
offset moves in place. "tf (run)" is the arrival after any corrective run (`retrigger`). The
motor driver clips wheel speeds at the limit for
every law; "peak wheel" is what the law commanded. Baselines (Aicardi et al., the polar
law) get the same time budget: their gains are scaled so that on the ideal unicycle they
reach 1% of r0 at the TBG run's tf; they are held over each period. "targets": at tf + 2
periods and at tf + 1 s within 5 mm and 0.5 deg, within 1 cm / 1 deg no later than tf + 0.1
s and staying, every command finite and within the wheel limit, roll and pitch below 10 deg
(issue 10, section 3).

TBG runs meeting every target (tbg-skid: the skid steer's): {met}.

## Your own robot on the bench

```python
from tbgcontrol.physics import Bench, diffbot
from tbgcontrol.physics.laws import bench_controller

# a robot of your own: body mass (kg, without the wheels and caster), wheels and motors
spec = diffbot(max_torque=3.0, wheel_speed_max=25.0, mass=12.0, wheel_radius=0.07, track=0.35)
start, goal = (-2.0, 1.0, 0.0), (0.5, 0.2, 0.3)
# the TBG loop as the bench runs it: the robot's limits, 1 tick of latency declared
ctl = bench_controller("tbg", spec, start, goal, 6.0, 0.75, rate=50.0, latency=1)
with Bench(spec) as bench:
    run = bench.run(ctl, start, 50.0, goal=goal, latency=1)  # 50 Hz, 1 tick late
print(run.summary())  # errors at tf + 2 periods and tf + 1 s (mm, deg), arrival, peaks
run.write_csv("run.csv")
```

Any controller of the library runs there (`bench.run` calls its `sample_command` every tick);
`husky()` is pybullet_data's Husky; `tbg physics` is the same from the command line.

## Noise-free runs

{head}{body}
## Pose noise sigma = 1 cm / 1 deg, declared (final errors at tf + 1 s)

{noise}
## Figures

{figs}
"""
