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


@pytest.mark.slow
def test_cli_physics_skid_steer_learned_on_line(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import json

    out = tmp_path / "husky"
    argv = ["physics", "--robot", "husky", "--controller", "tbg-skid-learn", "--start", "-2"]
    argv += ["1", "0", "--tf", "6", "--beta", "0.75", "--rate", "50", "--out", str(out)]
    assert main(argv) == 0
    info = json.loads((out / "summary.json").read_text())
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
