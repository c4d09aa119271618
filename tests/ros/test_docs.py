"""docs/ros.md says what the code does: its parameter tables, and its Python goal publisher."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from tbgcontrol.ros._params import CONTROLLER_PARAMS, SIM_PARAMS

from .conftest import needs_rclpy

DOC = Path(__file__).resolve().parents[2] / "docs" / "ros.md"


def _rows(section: str) -> dict[str, tuple[str, str]]:
    """``name -> (default, unit)`` from the first table after ``section``."""
    text = DOC.read_text(encoding="utf-8").split(section, 1)[1]
    rows: dict[str, tuple[str, str]] = {}
    for line in text.splitlines():
        if not line.startswith("| `"):
            if rows:
                break
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        for name in re.findall(r"`([a-z_]+)`", cells[0]):
            rows[name] = (cells[1], cells[2])
    return rows


def _fmt(default: object) -> str:
    return str(default).lower() if isinstance(default, bool) else str(default)


def test_the_controller_parameter_table_is_the_code_s() -> None:
    rows = _rows("## Parameters")
    assert list(rows) == [p.name for p in CONTROLLER_PARAMS]
    for p in CONTROLLER_PARAMS:
        assert rows[p.name] == (_fmt(p.default), p.unit), p.name


def test_the_simulator_parameter_table_names_every_parameter() -> None:
    rows = _rows("`tbg_sim` (`tbg ros-sim --help`)")
    assert set(rows) == {p.name for p in SIM_PARAMS}
    for p in SIM_PARAMS:
        assert _fmt(p.default) in rows[p.name][0], p.name


@needs_rclpy
@pytest.mark.slow
def test_the_python_goal_publisher_works_as_written(ros_system, tmp_path) -> None:
    from ._probe import STATUS, ros_env

    code = DOC.read_text(encoding="utf-8").split("```python\n", 1)[1].split("```", 1)[0]
    script = tmp_path / "send_goal.py"
    script.write_text(code, encoding="utf-8")
    probe, _, _ = ros_system(
        node={"v_max": 2.0, "w_max": 2.0, "a_max": 2.0}, sim={"x": -2.0, "y": 1.0, "theta": 0.3}
    )
    sent = probe.node_now()
    # in the probe's namespace, as if the doc's lines ran inside the robot's namespace
    r = subprocess.run(
        [sys.executable, str(script), "--ros-args", "-r", f"__ns:={probe.ns}"],
        env=ros_env(probe.domain, tmp_path),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    probe.wait(
        lambda: any(c == STATUS.SUCCEEDED for t, c, _ in probe.statuses() if t > sent),
        15.0,
        "arrived",
    )
    arrival = next(a for t, c, a in probe.statuses() if c == STATUS.EXECUTING and t > sent)
    assert sent + 3_900_000_000 <= arrival  # 4 s after the script ran (stretched if need be)
    x, y, th = probe.pose_at(arrival)
    assert abs(x) < 0.01 and abs(y) < 0.01 and abs(th) < 0.0175
