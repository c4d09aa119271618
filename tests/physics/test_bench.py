"""The physics bench in the default run: a few short runs of a real engine (seconds)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

pytest.importorskip(
    "pybullet", reason="the physics extra is not installed (pip install 'tbgcontrol[physics]')"
)

from tbgcontrol import TBGInputError
from tbgcontrol.cli import main
from tbgcontrol.physics import DIFFBOT, Bench, diffbot
from tbgcontrol.physics.laws import bench_controller
from tbgcontrol.physics.robots import shipped_urdf


def test_shipped_diffbot_has_the_inertia_of_its_solid_parts() -> None:
    root = ET.parse(shipped_urdf("diffbot")).getroot()
    links = {link.get("name"): link for link in root.iter("link")}
    base = links["base_link"]
    m = float(base.find("inertial/mass").get("value"))  # type: ignore[union-attr]
    lx, ly, lz = map(float, base.find("collision/geometry/box").get("size").split())  # type: ignore[union-attr]
    inertia = base.find("inertial/inertia").attrib  # type: ignore[union-attr]
    assert m == DIFFBOT["mass"]
    assert float(inertia["ixx"]) == pytest.approx(m * (ly**2 + lz**2) / 12)
    assert float(inertia["izz"]) == pytest.approx(m * (lx**2 + ly**2) / 12)
    wheel = links["left_wheel"]
    r = float(wheel.find("collision/geometry/cylinder").get("radius"))  # type: ignore[union-attr]
    mw = float(wheel.find("inertial/mass").get("value"))  # type: ignore[union-attr]
    assert r == DIFFBOT["wheel_radius"]
    assert float(wheel.find("inertial/inertia").get("izz")) == pytest.approx(0.5 * mw * r * r)  # type: ignore[union-attr]
    # the wheels sit at +-track/2 on the base frame's axis: the base frame is the axle centre
    ys = sorted(
        float(j.find("origin").get("xyz").split()[1])  # type: ignore[union-attr]
        for j in root.iter("joint")
        if j.get("type") == "continuous"
    )
    assert ys == pytest.approx([-0.5 * DIFFBOT["track"], 0.5 * DIFFBOT["track"]])


def test_rolling_wheels_move_the_axle_centre_as_the_kinematics_say() -> None:
    spec = diffbot()
    r, track = spec.wheel_radius, spec.track
    right, left = 12.0, 6.0
    v, w = r * (right + left) / 2, r * (right - left) / track

    def constant(t: float, pose: object) -> tuple[float, float]:
        return v, w

    with Bench(spec) as bench:
        res = bench.run(constant, (0.0, 0.0, 0.0), 50.0, t_after=0.0, t_end=2.0)
    k0, k1 = 25, res.t.size - 1  # after the start-up transient
    th = np.unwrap(res.pose[:, 2])
    rate = (th[k1] - th[k0]) / (res.t[k1] - res.t[k0])
    chord = math.hypot(*(res.pose[k1, :2] - res.pose[k0, :2]))
    turn = th[k1] - th[k0]
    speed = chord / (2 * math.sin(turn / 2) / turn) / (res.t[k1] - res.t[k0])
    # 3 cm wide wheels touch the plane over a patch, not at +-track/2: the turn slips by a
    # few percent (as on real robots); the speed is the rolling speed
    assert rate == pytest.approx(w, rel=0.05)
    assert speed == pytest.approx(v, rel=0.02)
    np.testing.assert_allclose(res.wheel_meas[k0:], [[right, left]] * (res.t.size - k0), rtol=0.01)
    assert np.abs(res.roll).max() < 2 and np.abs(res.pitch).max() < 2


def test_tbg_arrives_on_the_two_wheel_robot() -> None:
    spec = diffbot()
    start = (-1.0, 0.6, 0.3)
    ctl = bench_controller("tbg", spec, start, (0.0, 0.0, 0.0), 3.0, 0.75, rate=50.0)
    with Bench(spec) as bench:
        res = bench.run(ctl, start, 50.0, t_after=0.5)
    s = res.summary()
    assert s["pos_tf2"] <= 5.0 and s["head_tf2"] <= 0.5
    assert s["pos_end"] <= 5.0 and s["head_end"] <= 0.5
    assert s["arrival"] <= 0.1
    assert s["finite"] == 1.0 and s["peak_wheel"] <= spec.wheel_speed_max + 1e-9
    assert s["tip"] < 10.0
    assert res.extra["stats"]["fallback"] == 0


def test_which_laws_read_the_measured_wheel_speeds() -> None:
    from tbgcontrol.physics import husky
    from tbgcontrol.physics.laws import reads_wheels

    plain, servo = husky(), husky(yaw_servo=True)
    # asked for: the TBG loops take them, a baseline has no use for them
    for law in ("tbg", "tbg-skid", "tbg-skid-learn"):
        assert reads_wheels(law, plain, odometry=True)
        assert not reads_wheels(law, plain)
    assert not reads_wheels("aicardi", plain, odometry=True)
    # a yaw-servo skid steer learning its model always gets them (its driver changes the
    # wheel speeds sent); the calibrated controller only when asked
    assert reads_wheels("tbg-skid-learn", servo)
    assert not reads_wheels("tbg-skid", servo)


def test_bench_rejects_bad_input() -> None:
    with Bench(diffbot()) as bench:
        with pytest.raises(TBGInputError, match="rate"):
            bench.run(lambda t, p: (0.0, 0.0), (0, 0, 0), 33.0, t_end=1.0)
        with pytest.raises(TBGInputError, match="latency"):
            bench.run(lambda t, p: (0.0, 0.0), (0, 0, 0), 50.0, t_end=1.0, latency=-1)
        with pytest.raises(TBGInputError, match="t_end"):
            bench.run(lambda t, p: (0.0, 0.0), (0, 0, 0), 50.0)
    with pytest.raises(TBGInputError, match="unknown diffbot"):
        diffbot(wheels=3)


ARGV = ["physics", "--robot", "diffbot", "--start", "-0.5", "0.3", "0.0", "--tf", "2"]


@pytest.mark.slow
def test_cli_physics_run(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "run"
    assert main([*ARGV, "--beta", "0.75", "--rate", "50", "--out", str(out)]) == 0
    table = np.genfromtxt(out / "run.csv", delimiter=",", names=True)
    assert table["t"][-1] == pytest.approx(3.0)
    assert abs(table["pos_error"][-1]) <= 5e-3
    assert (out / "run.png").stat().st_size > 0 and (out / "summary.json").exists()
    import json

    assert json.loads((out / "summary.json").read_text())["controller"] == "tbg"  # the default


@pytest.mark.slow
def test_cli_physics_skid_steer_learned_on_line(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import json

    # no --controller: on a skid steer the default is the skid loop learning on-line
    out = tmp_path / "husky"
    argv = ["physics", "--robot", "husky", "--start", "-2"]
    argv += ["1", "0", "--tf", "6", "--beta", "0.75", "--rate", "50", "--out", str(out)]
    assert main(argv) == 0
    info = json.loads((out / "summary.json").read_text())
    assert info["controller"] == "tbg-skid-learn"
    m = info["skid_model"]
    assert m["learned"] and m["model_updates"] >= 1
    assert 0.0 < m["offset"] < 0.256 and 0.0 < m["turn_gain"] < 1.0  # inside the wheelbase
    assert 6.0 <= info["tf_planned"] <= info["tf"]
    assert info["pos_end"] <= 20.0 and info["head_end"] <= 2.0  # the skid target, mm / deg
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert "learned" in line and f"arrival {info['tf']:.2f} s" in line


def test_cli_physics_bad_input(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "run"
    argv = ARGV
    for bad, flag in [
        (["--robot", "nope"], "--robot"),
        (["--rate", "33"], "--rate"),
        (["--beta", "1.5"], "--beta"),
        (["--latency", "-1"], "--latency"),
        (["--rate", "1e-300"], "--rate"),  # (it divides 1000: 1e303 steps a tick)
        (["--rate", "2000"], "--rate"),
        (["--tf", "1e6"], "--max-time"),  # a run of 1e6 s: over the time budget
        (["--start", "1e6", "0", "0"], "--max-time"),  # stretched by the limits to 1.9e6 s
        (["--noise", "0.01", "0.01", "--seed", "-3"], "--seed"),
        (["--start", "0", "0", "0"], "--goal"),  # the start is the goal
        (["--out", "/proc/tbg-no-such-folder"], "--out"),  # not writable (even by root)
    ]:
        args = [*argv, "--beta", "0.75", "--rate", "50", "--out", str(out)]
        i = 0
        while i < len(bad):  # each flag with its values (up to the next flag)
            j = i + 1
            while j < len(bad) and not bad[j].startswith("--"):
                j += 1
            if bad[i] in args:
                k = args.index(bad[i])
                args[k + 1 : k + j - i] = bad[i + 1 : j]
            else:
                args += bad[i:j]
            i = j
        assert main(args) == 2
        cap = capsys.readouterr()
        err = cap.err.strip().splitlines()
        assert len(err) == 1 and flag in err[0], err
        assert cap.out == ""
    assert not out.exists()  # refused before any work: nothing written


@pytest.mark.slow
def test_cli_physics_prints_one_line_and_warnings_on_stderr(tmp_path, capfd) -> None:  # type: ignore[no-untyped-def]
    # the Husky (PyBullet prints a line per link without inertia while loading it, and its
    # build time on import) with a tf its limits stretch: the result on stdout, one line;
    # the warning on stderr, one line; nothing of PyBullet's
    argv = ["physics", "--robot", "husky", "--controller", "tbg-skid", "--start", "-0.5"]
    argv += ["0.2", "0", "--tf", "1", "--beta", "0.75", "--rate", "50"]
    assert main([*argv, "--out", str(tmp_path / "h")]) == 0
    cap = capfd.readouterr()
    out, err = cap.out.strip().splitlines(), cap.err.strip().splitlines()
    assert len(out) == 1 and out[0].startswith("husky tbg-skid: arrival"), out
    assert len(err) == 1 and err[0].startswith("tbg: warning: tf = 1 s violates"), err


@pytest.mark.slow
def test_quick_table_is_written(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from tbgcontrol.physics.table import build

    md = tmp_path / "physics.md"
    res = build(md, tmp_path / "img", quick=True)
    text = md.read_text(encoding="utf-8")
    assert res["runs"] == 3 and text.count("\n| diffbot |") == 3
    assert res["tbg_met"] == res["tbg_runs"] == 2  # the targets, checked per row
    assert "| aicardi |" in text and (tmp_path / "img" / "physics-quick.png").exists()


def _engine_dynamics(spec):  # type: ignore[no-untyped-def]
    """Mass, centre of mass (ahead of the axle centre, height above the floor) and yaw
    inertia about the axle centre's vertical of the robot as PyBullet loaded it."""
    with Bench(spec) as bench:  # the robot as loaded, level, its axle centre at the origin
        p, c = bench.p, bench.cid
        p.resetSimulation(physicsClientId=c)
        b = p.loadURDF(spec.urdf, (0.0, 0.0, 0.0), physicsClientId=c)
        pos, orn = p.getBasePositionAndOrientation(b, physicsClientId=c)
        local = p.getDynamicsInfo(b, -1, physicsClientId=c)[3]
        rot = np.asarray(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        axle = np.asarray(pos) - rot @ np.asarray(local)  # the base frame: the axle centre
        parts = []
        for link in range(-1, p.getNumJoints(b, physicsClientId=c)):
            info = p.getDynamicsInfo(b, link, physicsClientId=c)
            if link < 0:
                com, q = pos, orn
            else:
                st = p.getLinkState(b, link, physicsClientId=c)
                com, q = st[0], st[1]
            r = np.asarray(p.getMatrixFromQuaternion(q)).reshape(3, 3)
            izz = (r @ np.diag(info[2]) @ r.T)[2, 2]
            parts.append((info[0], np.asarray(com) - axle, izz))
    m = sum(pm for pm, _, _ in parts)
    com = sum(pm * pc for pm, pc, _ in parts) / m
    yaw = sum(iz + pm * (pc[0] ** 2 + pc[1] ** 2) for pm, pc, iz in parts)
    return m, float(com[0]), float(com[2] + spec.wheel_radius), float(yaw)


@pytest.mark.parametrize(
    "geometry",
    [{}, {"mass": 15.0, "wheel_radius": 0.08, "track": 0.22, "com_offset": -0.07, "height": 0.2}],
)
def test_robot_spec_dynamics_are_the_engines(geometry) -> None:  # type: ignore[no-untyped-def]
    # the spec's mass, yaw inertia and tipping accelerations against what PyBullet made of
    # the URDF (the support: the wheels' contact line and the caster's contact point)
    spec = diffbot(**geometry)
    m, x, z, yaw = _engine_dynamics(spec)
    assert spec.mass == pytest.approx(m, rel=1e-9)
    # (the engine gives the wheels its own inertia, from their collision shape: 1.5 times a
    # solid cylinder's, which the spec takes; the yaw inertia differs by that, < 0.5 %)
    assert spec.yaw_inertia == pytest.approx(yaw, rel=5e-3)
    c = {**DIFFBOT, **geometry}["caster_offset"]
    g = 9.80665
    assert spec.tip_accel == pytest.approx(g * min(-x, x + c) / z, rel=1e-3)
    assert spec.roll_accel == pytest.approx(g * 0.5 * spec.track * (1 + x / c) / z, rel=1e-3)
    lim = spec.limits()
    assert lim.a_max == pytest.approx(0.5 * spec.tip_accel)
    assert lim.lateral_accel_max == pytest.approx(0.5 * spec.roll_accel)
    assert lim.wheel_accel_max == spec.wheel_accel_max
    assert lim.wheel_speed_max == spec.wheel_speed_max


def test_a_narrow_heavy_robots_wheel_acceleration_is_bound_by_its_spin() -> None:
    # a spin on the spot needs tau = A (I_w + 2 R^2 I_z / b^2) per wheel: above m/4, the
    # yaw inertia sets the limit, else the straight push does
    wide, narrow = diffbot(track=0.5), diffbot(track=0.16, mass=20.0)
    for spec in (wide, narrow):
        r, b = spec.wheel_radius, spec.track
        push = 2.0 * spec.max_torque / (2 * spec.wheel_inertia + spec.mass * r * r)
        spin = spec.max_torque / (spec.wheel_inertia + 2 * r * r * spec.yaw_inertia / b**2)
        assert spec.wheel_accel_max == pytest.approx(0.5 * min(push, spin))
    assert narrow.yaw_inertia / narrow.track**2 > narrow.mass / 4  # the spin binds
    assert wide.yaw_inertia / wide.track**2 < wide.mass / 4  # the push binds


def test_a_robot_that_does_not_stand_is_refused() -> None:
    with pytest.raises(TBGInputError, match="com_offset"):
        diffbot(com_offset=0.05)  # its centre of mass ahead of the wheels: on its nose


@pytest.mark.slow
@pytest.mark.parametrize(("factor", "tips"), [(0.8, False), (1.2, True)])
def test_braking_beyond_the_tip_acceleration_tips_the_robot(factor, tips) -> None:  # type: ignore[no-untyped-def]
    # accelerating backwards at a constant rate (the body's inertia pushes it forwards,
    # over its wheels): below tip_accel it stays on its wheels and caster, above it pitches
    # onto its nose (20 % either side of it: 0.9 pitched 2.3 deg, 1.0 13 deg); strong
    # motors and a high wheel limit so that they follow the ramp
    spec = diffbot(max_torque=20.0, wheel_speed_max=200.0)
    a = factor * spec.tip_accel

    def ramp(t: float, pose: object) -> tuple[float, float]:
        return -a * min(t, 0.4), 0.0

    with Bench(spec) as bench:
        res = bench.run(ramp, (0.0, 0.0, 0.0), 1000.0, t_after=0.0, t_end=0.45)
    pitch = float(np.max(np.abs(res.pitch)))
    if not tips:  # the body did brake at that rate (tipping, it turns the push into pitch)
        v = np.gradient(res.pose[:, 0], res.t)
        assert -np.gradient(v, res.t)[50:350].mean() == pytest.approx(a, rel=0.15)
    assert (pitch > 10.0) if tips else (pitch < 2.0), pitch


@pytest.mark.slow
def test_a_corrective_run_within_half_the_limits_arrives_where_one_at_them_misses() -> None:
    # a corrective run (retrigger) is planned within CORRECTIVE_SHARE of each limit: the
    # shortest run at the declared limits themselves leaves the feedback nothing, and the
    # robot falls behind on the bench (from a push to (0.3, 0.2, 0): 19 cm, 52 deg off)
    import warnings

    from tbgcontrol import DifferentialDrive, LimitWarning, TBGRobotController
    from tbgcontrol.robot.loop import CORRECTIVE_SHARE

    spec = diffbot()
    lim = spec.limits()
    robot = DifferentialDrive(spec.wheel_radius, spec.track)
    start = (0.3, 0.2, 0.0)
    out = {}
    with Bench(spec) as bench:
        for share in (1.0, CORRECTIVE_SHARE):
            tf = lim.scaled(share).shortest_tf(start, (0.0, 0.0, 0.0), 0.75, robot)
            ctl = TBGRobotController(tf, 0.75, robot=robot, limits=lim, governor=None)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", LimitWarning)  # from the settled start
                res = bench.run(ctl, start, 50.0)
            assert ctl.delay < 0.01  # stretched by at most that (the start settles)
            out[share] = res.summary()
            assert out[share]["peak_wheel"] <= spec.wheel_speed_max + 1e-9
    assert out[1.0]["pos_tf2"] > 50.0  # mm
    s = out[CORRECTIVE_SHARE]
    assert s["pos_tf2"] <= 5.0 and s["head_tf2"] <= 0.5 and s["pos_end"] <= 5.0


@pytest.mark.slow
def test_a_push_after_the_arrival_is_corrected_on_the_engine() -> None:
    # the robot loop with retrigger on the live plant (the ROS simulator's): arrived, it is
    # moved to (0.3, 0.2, 0) (set_pose, at rest); the corrective run brings it back to
    # the goal (planned at the limits themselves it ended 13-16 cm and 50 deg off)
    from tbgcontrol import DifferentialDrive, TBGRobotController
    from tbgcontrol.physics.live import LivePlant

    spec = diffbot()
    robot = DifferentialDrive(spec.wheel_radius, spec.track)
    ctl = TBGRobotController(
        4.0, 0.75, robot=robot, limits=spec.limits(), retrigger=(0.005, 0.02), governor=None
    )
    h = 0.02
    with LivePlant(spec, (-1.0, 0.5, 0.3), 0.0) as plant:
        ctl.start(0.0, plant.pose())
        t, pushed, peak = 0.0, False, 0.0
        while t < 15.0:
            if not pushed and t >= 6.0:
                plant.set_pose(t, (0.3, 0.2, 0.0))
                pushed = True
            plant.advance(t)
            pose, _ = plant.odometry()
            v, w = ctl.sample_command(t, pose, h)
            right, left = robot.wheel_speeds(v, w)
            peak = max(peak, abs(float(right)), abs(float(left)))
            plant.command(t, v, w)
            t = round(t + h, 9)
        assert ctl.runs == 2  # the start and one corrective run
        x, y, th = plant.pose()
    assert math.hypot(x, y) < 5e-3 and abs(math.remainder(th, math.tau)) < math.radians(0.5)
    assert peak <= spec.wheel_speed_max + 1e-9


def test_the_skid_steer_names_are_the_skid_steer_specs() -> None:
    # the CLI tells a skid steer by name (the Husky's spec needs pybullet_data)
    from tbgcontrol.physics.robots import ROBOTS, SKID_STEER_ROBOTS, robot_spec

    assert set(SKID_STEER_ROBOTS) <= set(ROBOTS)
    assert {n for n in ROBOTS if robot_spec(n).skid_steer} == set(SKID_STEER_ROBOTS)
