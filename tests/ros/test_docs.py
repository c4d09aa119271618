"""docs/ros.md says what the code does: its parameter tables, and its Python goal publisher."""

from __future__ import annotations

import itertools
import os
import re
import shlex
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


# -- the physics plant's lines ---------------------------------------------------------------
def _section(title: str) -> str:
    """The text of the doc's section ``## title``, to the next ``## ``."""
    text = DOC.read_text(encoding="utf-8").split(f"## {title}\n", 1)[1]
    return text.split("\n## ", 1)[0]


def _bash_lines(text: str) -> list[str]:
    """Each ```bash block of ``text`` as one command line (backslash continuations joined)."""
    blocks = [b.split("```", 1)[0] for b in text.split("```bash\n")[1:]]
    return [b.replace("\\\n", " ").strip() for b in blocks]


def _params(words: list[str]) -> dict[str, object]:
    """``-p NAME:=VALUE`` pairs of ``words``, each value parsed as YAML as rcl does."""
    import yaml

    out = {}
    for flag, pair in itertools.pairwise(words):
        if flag == "-p":
            name, value = pair.split(":=", 1)
            out[name] = yaml.safe_load(value)
    return out


def _physics_lines() -> tuple[list[str], list[str]]:
    sim, node = (
        shlex.split(line) for line in _bash_lines(_section("A physical robot: the physics plant"))
    )
    assert sim[:3] == ["tbg", "ros-sim", "--ros-args"] and node[:3] == ["tbg", "ros", "--ros-args"]
    return sim, node


def test_the_physics_lines_tell_the_controller_the_robot_s_geometry_and_limits() -> None:
    """The doc's two terminals for the physics plant (and the Husky's parameters in its
    prose) are valid parameters, and the controller is told the simulated robot's wheel
    radius and track, and its wheel speed and acceleration limits and the accelerations that
    would tip it with the bench's headroom;
    the earliest arrivals the doc quotes are the planner's."""
    pytest.importorskip(
        "pybullet_data", reason="the Husky's spec is pybullet_data's (pip install '.[physics]')"
    )
    from tbgcontrol.physics.laws import HEADROOM, time_budget
    from tbgcontrol.physics.robots import DIFFBOT, ROBOTS
    from tbgcontrol.ros._params import SIM_ROBOTS, controller_config, sim_config

    sim_words, node_words = _physics_lines()
    sim = sim_config(_params(sim_words[3:]))
    text = " ".join(_section("A physical robot: the physics plant").split())
    husky_words = shlex.split(re.search(r"for `tbg ros`: `(-p [^`]+)`", text)[1])  # type: ignore[index]
    cases = [
        (sim.robot, sim.robot_overrides(), _params(node_words[3:])),
        ("husky", {}, _params(husky_words)),
    ]
    assert sim.plant == "physics" and sim.robot == "diffbot"
    for robot, overrides, node in cases:
        spec = ROBOTS[robot](**overrides)
        ctl = controller_config(node)
        assert ctl.wheel_radius == spec.wheel_radius and ctl.track == spec.track, robot
        assert ctl.wheel_speed_max == pytest.approx(HEADROOM * spec.wheel_speed_max, rel=1e-3)
        assert ctl.wheel_accel_max == pytest.approx(HEADROOM * spec.wheel_accel_max, rel=1e-3)
        for name in ("a_max", "lateral_accel_max"):  # what would tip it (0: no limit)
            limit = getattr(spec, name)
            want = 0.0 if limit is None else HEADROOM * limit
            assert getattr(ctl, name) == pytest.approx(want, rel=1e-3), (robot, name)
    # the robots' own values the simulator's table quotes for its zero defaults
    table = _rows("`tbg_sim` (`tbg ros-sim --help`)")
    for name in ("max_torque", "wheel_speed_max"):
        values = ", ".join(f"{r} {getattr(ROBOTS[r](), name):g}" for r in SIM_ROBOTS)
        assert table[name][0] == f"0.0 (the robot's: {values})", name
    d = ROBOTS["diffbot"]()
    assert (
        table["mass"][0] == f"0.0 (diffbot: {DIFFBOT['mass']:g}, {d.wheel_radius:g}, {d.track:.2f})"
    )
    quoted = [
        float(m) for m in re.findall(r"(?:arrival from that start is|needs) ([0-9.]+) s", text)
    ]
    start, goal = (sim.x, sim.y, sim.theta), (0.0, 0.0, 0.0)
    for robot, t in zip(("diffbot", "husky"), quoted, strict=True):
        assert t == pytest.approx(time_budget(ROBOTS[robot](), start, goal, 1e-3, 0.75), abs=0.006)


def _tbg(words: list[str]) -> list[str]:
    """A doc's ``tbg ...`` command as this checkout runs it."""
    assert words[0] == "tbg"
    return [sys.executable, "-m", "tbgcontrol", *words[1:]]


@needs_rclpy
@pytest.mark.slow
def test_the_physics_lines_run_as_written(ros_domain, tmp_path) -> None:
    """The doc's two physics terminals, as written (in a namespace of their own), and a goal
    4 s ahead as the doc's Python publisher sends it: the robot is at the goal at the stamp
    within the tolerance the test of the plant asserts (2 mm, 0.2 deg)."""
    pytest.importorskip("pybullet")
    import math

    from ._probe import STATUS, Probe, launch, wrap

    sim_words, node_words = _physics_lines()
    ns = f"/tbgdoc_{os.getpid()}"
    # the words after the doc's --ros-args, then the namespace (launch appends --ros-args -r)
    sim = launch(_tbg(sim_words), ns, {}, ros_domain, tmp_path / "sim.log")
    node = launch(_tbg(node_words), ns, {}, ros_domain, tmp_path / "node.log")
    sim.is_controller, node.is_controller = False, True  # launch guesses from the command
    probe = Probe(ns, ros_domain)
    try:
        probe.wait_ready([node, sim])
        stamp = probe.node_now() + 4_000_000_000
        probe.send_goal(0.0, 0.0, 0.0, stamp)
        probe.wait(
            lambda: any(c == STATUS.SUCCEEDED and a >= stamp for _, c, a in probe.statuses()),
            10.0,
            "arrived",
        )
        assert [a for _, c, a in probe.statuses() if c == STATUS.EXECUTING][-1] == stamp
        x, y, th = probe.pose_at(stamp)
        assert math.hypot(x, y) < 2e-3 and abs(wrap(th)) < math.radians(0.2), (x, y, th)
    finally:
        for p in (node, sim):
            p.stop()
            print(f"--- {p.log.name} ---\n{p.text()}")
        probe.close()


# -- the ros2 topic pub line -----------------------------------------------------------------
ROS2_SHIM = Path(__file__).with_name("_ros2.py")


def _ros2_line() -> str:
    lines = [ln for ln in _bash_lines(_section("Run the node with the simulated robot"))]
    pubs = [ln for ln in lines if ln.startswith("ros2 topic pub")]
    assert len(pubs) == 1
    return pubs[0]


def _run_ros2_line(
    line: str, tmp_path: Path, env: dict[str, str]
) -> subprocess.CompletedProcess[str]:
    """``line`` through bash, with ``ros2`` the stand-in of ``_ros2.py`` (the pip wheels ship
    no ros2 CLI): the shell's expansions are bash's, the YAML and the fields the stand-in's."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    exe = bin_dir / "ros2"
    exe.write_text(f'#!/bin/sh\nexec "{sys.executable}" "{ROS2_SHIM}" "$@"\n', encoding="utf-8")
    exe.chmod(0o755)
    env = {**env, "PATH": f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"}
    return subprocess.run(["bash", "-c", line], env=env, capture_output=True, text=True, timeout=60)


@needs_rclpy
def test_the_ros2_topic_pub_line_makes_the_goal_the_doc_describes(tmp_path) -> None:
    """The doc's ``ros2 topic pub`` line, run by bash, parsed as the ros2 CLI parses it (YAML,
    the message's fields): a PoseStamped on /goal_pose in frame odom at the origin heading 0,
    stamped on a whole second 5 to 6 s after the line ran (6 after its ``date +%s``)."""
    import json
    import time

    before = int(time.time())
    r = _run_ros2_line(_ros2_line(), tmp_path, {**os.environ, "TBG_ROS2_DRY": "1"})
    after = int(time.time())
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["topic"] == "/goal_pose" and out["type"] == "geometry_msgs/msg/PoseStamped"
    msg = out["msg"]
    assert msg["header"]["frame_id"] == "odom"
    assert before + 6 <= msg["header"]["stamp"]["sec"] <= after + 6
    assert msg["header"]["stamp"]["nanosec"] == 0
    assert msg["pose"]["position"] == {"x": 0.0, "y": 0.0, "z": 0.0}
    assert msg["pose"]["orientation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _terminal_lines() -> tuple[list[str], list[str]]:
    """The doc's terminal 1 (simulated robot) and 2 (controller) lines, as words."""
    lines = _bash_lines(_section("Run the node with the simulated robot"))
    sim = next(shlex.split(ln) for ln in lines if ln.startswith("tbg ros-sim"))
    node = next(shlex.split(ln) for ln in lines if ln.startswith("tbg ros "))
    return sim, node


@needs_rclpy
@pytest.mark.slow
def test_the_ros2_topic_pub_line_works_as_written(ros_domain, tmp_path) -> None:
    """Terminals 1, 2 and 3 of the doc as written: the robot and the controller, then the
    ``ros2 topic pub`` line (its topic put in the test's namespace, its ``ros2`` the
    stand-in): the node takes the goal's whole-second stamp, 6 s after the line's
    ``date +%s``, as the arrival (or stretches it and says so, if the line took so long to
    start that it became infeasible) and the robot is there at the arrival."""
    import math
    import time

    from ._probe import STATUS, Probe, launch, ros_env, wrap

    sim_words, node_words = _terminal_lines()
    ns = f"/tbgdoc_pub_{os.getpid()}"
    sim = launch(_tbg(sim_words), ns, {}, ros_domain, tmp_path / "sim.log")
    node = launch(_tbg(node_words), ns, {}, ros_domain, tmp_path / "node.log")
    sim.is_controller, node.is_controller = False, True
    probe = Probe(ns, ros_domain)
    try:
        probe.wait_ready([node, sim])
        line = _ros2_line()
        assert line.count(" /goal_pose ") == 1
        before = int(time.time())
        r = _run_ros2_line(
            line.replace(" /goal_pose ", f" {ns}/goal_pose "),
            tmp_path,
            ros_env(ros_domain, tmp_path),
        )
        after = int(time.time())
        assert r.returncode == 0, r.stderr
        probe.wait(
            lambda: any(c == STATUS.SUCCEEDED for _, c, _ in probe.statuses()),
            20.0,
            "arrived",
        )
        arrival = next(a for _, c, a in probe.statuses() if c == STATUS.EXECUTING)
        if "stretched" in node.text():
            assert arrival > (before + 6) * 1_000_000_000
        else:
            assert arrival % 1_000_000_000 == 0 and before + 6 <= arrival // 10**9 <= after + 6
        x, y, th = probe.pose_at(arrival)
        assert math.hypot(x, y) < 0.01 and abs(wrap(th)) < math.radians(1.0)
    finally:
        for p in (node, sim):
            p.stop()
            print(f"--- {p.log.name} ---\n{p.text()}")
        probe.close()


# -- the skid steers' lines -------------------------------------------------------------------
def _skid_lines() -> tuple[list[str], list[str], list[str], list[str]]:
    """The section's calibration, terminal 1, terminal 2 and real-robot lines, as words."""
    cal, sim, node, drive = _bash_lines(_section("Skid steers"))
    return shlex.split(cal), shlex.split(sim), node.split(), shlex.split(drive)


def test_the_skid_lines_are_valid_and_calibrate_the_simulated_robot() -> None:
    """Terminal 2 runs the node with the very calibration line the section shows, of the
    robot terminal 1 simulates (the same robot, the simulator's default motors and floor);
    the real-robot line is a valid ``--drive`` call; and the parameter line the section
    quotes is one the node takes, a skid steer with the Husky's geometry."""
    pytest.importorskip(
        "pybullet_data", reason="the Husky's spec is pybullet_data's (pip install '.[physics]')"
    )
    from tbgcontrol.cli import build_parser
    from tbgcontrol.physics.robots import ROBOTS
    from tbgcontrol.ros._params import controller_config, sim_config

    cal, sim_words, node_words, drive = _skid_lines()
    assert cal[:2] == ["tbg", "calibrate-skid"] and drive[:2] == ["tbg", "calibrate-skid"]
    assert node_words[:3] == ["tbg", "ros", "--ros-args"]
    assert " ".join(node_words[3:]) == f"$({' '.join(cal)})"
    sim = sim_config(_params(sim_words[3:]))
    args = build_parser().parse_args(cal[1:])
    assert sim.plant == "physics" and args.robot == sim.robot == "husky"
    assert args.friction is None and sim.friction == 1.0 and sim.robot_overrides() == {}
    d = build_parser().parse_args(drive[1:])
    assert d.drive and d.wheel_radius > 0 and d.track > 0 and d.robot is None
    text = " ".join(_section("Skid steers").split())
    quoted = re.search(r"\(`(-p wheel_radius:=[^`]+)`", text)
    assert quoted is not None
    cfg = controller_config(_params(shlex.split(quoted[1])))
    spec = ROBOTS["husky"]()
    assert cfg.skid and (cfg.wheel_radius, cfg.track) == (spec.wheel_radius, spec.track)


@pytest.mark.slow
def test_the_skid_numbers_the_doc_quotes_are_the_calibration_s() -> None:
    """The quoted calibration line is what ``calibrate_skid`` gives for the Husky (to the
    printed digits), and the stretched arrival it quotes (8 s asked from ``(-2, 1, 0)``) is
    the skid steer controller's plan with those numbers."""
    pytest.importorskip("pybullet")
    import warnings

    from tbgcontrol import DifferentialDrive, Limits, LimitWarning, SkidSteerController
    from tbgcontrol.physics import Bench, husky
    from tbgcontrol.physics.calibrate import calibrate_skid
    from tbgcontrol.ros._params import controller_config

    text = " ".join(_section("Skid steers").split())
    quoted = re.search(r"\(`(-p wheel_radius:=[^`]+)`", text)
    assert quoted is not None
    cfg = controller_config(_params(shlex.split(quoted[1])))
    spec = husky()
    with Bench(spec) as bench:
        offset, gain = calibrate_skid(bench)
    assert cfg.skid_offset == pytest.approx(offset, rel=1e-5)
    assert cfg.skid_turn_gain == pytest.approx(gain, rel=1e-5)
    m = re.search(
        r"A goal ([0-9.]+) s ahead \(the Python publisher above, with `Duration\(seconds="
        r"([0-9.]+)\)`\) is stretched to ([0-9.]+) s",
        text,
    )
    assert m is not None and float(m[1]) == float(m[2])
    asked, stretched = float(m[1]), float(m[3])
    ctl = SkidSteerController(
        asked,
        0.75,
        (0.0, 0.0, 0.0),
        robot=DifferentialDrive(cfg.wheel_radius, cfg.track),
        limits=Limits(wheel_speed_max=cfg.wheel_speed_max, wheel_accel_max=cfg.wheel_accel_max),
        offset=cfg.skid_offset,
        turn_gain=cfg.skid_turn_gain,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)
        ctl.start(0.0, (-2.0, 1.0, 0.0))
    assert ctl.tf == pytest.approx(stretched, abs=0.05)


@needs_rclpy
@pytest.mark.slow
def test_the_skid_lines_run_as_written(ros_domain, tmp_path) -> None:
    """The section's terminals as written (terminal 2's ``$(...)`` expanded by running the
    calibration line), in a namespace of their own, and a goal 8 s ahead: the arrival is
    stretched to the time the section quotes, and the Husky is at the goal then (+ 2
    periods) within the skid target, 2 cm and 2 deg."""
    pytest.importorskip("pybullet")
    import math

    from ._probe import STATUS, Probe, launch, ros_env, wrap

    cal, sim_words, node_words, _ = _skid_lines()
    r = subprocess.run(
        _tbg(cal), capture_output=True, text=True, env=ros_env(ros_domain, tmp_path), timeout=120
    )
    assert r.returncode == 0 and r.stdout.count("\n") == 1, r.stderr
    node_cmd = _tbg([*node_words[:3], *r.stdout.split()])
    text = " ".join(_section("Skid steers").split())
    m = re.search(r"A goal ([0-9.]+) s ahead .*? is stretched to ([0-9.]+) s", text)
    assert m is not None
    ahead, stretched = float(m[1]), float(m[2])
    ns = f"/tbgdoc_skid_{os.getpid()}"
    sim = launch(_tbg(sim_words), ns, {}, ros_domain, tmp_path / "sim.log")
    node = launch(node_cmd, ns, {}, ros_domain, tmp_path / "node.log")
    sim.is_controller, node.is_controller = False, True
    probe = Probe(ns, ros_domain)
    try:
        probe.wait_ready([node, sim])
        sent = probe.node_now()
        probe.send_goal(0.0, 0.0, 0.0, sent + int(ahead * 1e9))
        probe.wait(
            lambda: any(c == STATUS.SUCCEEDED for _, c, _ in probe.statuses()),
            stretched + 20.0,
            "arrived",
        )
        codes = list(probe.statuses())
        done = next(i for i, (_, c, _) in enumerate(codes) if c == STATUS.SUCCEEDED)
        arrival = [a for _, c, a in codes[:done] if c == STATUS.EXECUTING][-1]
        assert (arrival - sent) * 1e-9 == pytest.approx(stretched, abs=0.1)
        x, y, th = probe.pose_at(arrival + 40_000_000, timeout=5.0)
        assert math.hypot(x, y) < 0.02 and abs(wrap(th)) < math.radians(2.0), (x, y, th)
    finally:
        for p in (node, sim):
            p.stop()
            print(f"--- {p.log.name} ---\n{p.text()}")
        probe.close()
