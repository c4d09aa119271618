"""plan(): the shortest feasible tf; the run at that tf reaches the binding limit, exceeds none."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tbgcontrol import DifferentialDrive, TBGController, TBGInputError, TimeBaseGenerator, simulate
from tbgcontrol.cli import main
from tbgcontrol.planning import plan


def _measured(start, goal, beta, tf, robot=None):  # type: ignore[no-untyped-def]
    t = np.linspace(0.0, tf, 40001)
    run = simulate(TBGController(TimeBaseGenerator(tf, beta), goal), start, t_eval=t)
    out = {
        "v_max": np.abs(run.v).max(),
        "omega_max": np.abs(run.omega).max(),
        "a_max": np.abs(np.gradient(run.v, t)).max(),
        "alpha_max": np.abs(np.gradient(run.omega, t)).max(),
    }
    if robot is not None:
        right, left = robot.wheel_speeds(run.v, run.omega)
        out["wheel_speed_max"] = max(np.abs(right).max(), np.abs(left).max())
    return out


@pytest.mark.parametrize(
    ("start", "goal", "beta", "limits"),
    [
        ((3.0, 4.0, 2.0), (0, 0, 0), 0.75, {"v_max": 1.0, "omega_max": 1.0}),
        ((-5.0, 1.0, 0.3), (1, 2, -1), 0.6, {"v_max": 2.0, "omega_max": 0.2}),
        ((2.0, -1.0, 2.5), (0, 0, 0), 0.5, {"a_max": 0.3, "v_max": 5.0}),
        ((8.0, 3.0, -2.0), (0, 0, 1), 0.9, {"alpha_max": 0.05, "v_max": 3.0}),
        (
            (1.0, 6.0, 0.0),
            (0, 0, 0),
            0.75,
            {"wheel_speed_max": 10.0, "wheel_radius": 0.05, "track": 0.4},
        ),
    ],
)
def test_plan_binds_one_limit_and_exceeds_none(start, goal, beta, limits) -> None:  # type: ignore[no-untyped-def]
    res = plan(start, goal, beta, **limits)
    robot = None
    if "wheel_speed_max" in limits:
        robot = DifferentialDrive(limits["wheel_radius"], limits["track"])
    got = _measured(start, goal, beta, res.tf, robot)
    given = {k: v for k, v in limits.items() if k.endswith("_max")}
    for k, lim in given.items():
        assert got[k] <= lim * (1 + 1e-4), (k, got[k], lim)
    assert got[res.binding] >= given[res.binding] * 0.99
    # and a slightly shorter tf breaks the binding limit
    faster = _measured(start, goal, beta, res.tf * 0.98, robot)
    assert faster[res.binding] > given[res.binding]


def test_plan_errors() -> None:
    with pytest.raises(TBGInputError, match="at least one limit"):
        plan((1, 1, 0), beta=0.5)
    with pytest.raises(TBGInputError, match="unbounded"):
        plan((1, 1, 0), beta=0.3, a_max=1.0)
    with pytest.raises(TBGInputError, match="wheel_radius"):
        plan((1, 1, 0), beta=0.5, wheel_speed_max=3.0)
    with pytest.raises(TBGInputError, match="v_max"):
        plan((1, 1, 0), beta=0.5, v_max=0.0)


def test_cli_plan(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    assert main(["plan", "--start", "3", "4", "2", "--beta", "0.75", "--v-max", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["binding"] == "v_max"
    assert doc["peak_v"] == pytest.approx(1.0)
    assert {"tf", "binding", "peak_v", "peak_omega"} <= set(doc)
    assert main(["plan", "--start", "3", "4", "2", "--beta", "0.75", "--w-max", "nan"]) == 2
    assert main(["plan", "--start", "3", "4", "2", "--beta", "0.75", "--wheel-max", "3"]) == 2
    assert math.isfinite(doc["tf"])
