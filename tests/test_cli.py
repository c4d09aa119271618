"""The ``tbg`` command line: the simulate contract and one-line errors with exit status 2."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tbgcontrol.cli import main


def test_simulate_csv_contract(tmp_path: Path) -> None:
    out = tmp_path / "traj.csv"
    assert (
        main(
            ["simulate", "--start", "3", "4", "2", "--tf", "1", "--beta", "0.75", "--out", str(out)]
        )
        == 0
    )
    lines = out.read_text().splitlines()
    assert lines[0] == "t,x,y,theta,v,omega"
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data[0, 0] == 0.0 and data[-1, 0] == 1.0
    assert data.shape == (1001, 6)
    np.testing.assert_allclose(np.diff(data[:, 0]), 1e-3, rtol=1e-9)
    np.testing.assert_array_equal(data[0, 1:4], [3.0, 4.0, 2.0])
    assert math.hypot(*data[-1, 1:3]) <= 1e-8 * 5.0
    assert abs(data[-1, 3]) <= 1e-7  # heading unwrapped from 2 rad to 0
    assert np.max(np.abs(np.diff(data[:, 3]))) < 0.1


def test_simulate_rows_with_t_end_goal_and_json(tmp_path: Path) -> None:
    out = tmp_path / "traj.json"
    argv = [
        "simulate",
        "--start",
        "-1",
        "2",
        "0",
        "--goal",
        "1",
        "1",
        "1.5",
        "--tf",
        "2",
        "--beta",
        "0.5",
        "--dt",
        "0.3",
        "--t-end",
        "3",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    doc = json.loads(out.read_text())
    t = np.array(doc["t"])
    assert t[0] == 0.0 and t[-1] == 3.0 and 2.0 in t
    assert set(doc) >= {"t", "x", "y", "theta", "v", "omega", "params"}
    k = list(t).index(2.0)
    assert math.hypot(doc["x"][k] - 1, doc["y"][k] - 1) < 1e-8 * math.hypot(2, 1)
    assert doc["params"]["goal"] == [1.0, 1.0, 1.5]
    assert doc["params"]["beta"] == 0.5


def test_simulate_to_stdout_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "run.png"
    assert (
        main(
            [
                "simulate",
                "--start",
                "1",
                "0",
                "0",
                "--tf",
                "1",
                "--beta",
                "0.5",
                "--dt",
                "0.5",
                "--plot",
                str(png),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert text.splitlines()[0] == "t,x,y,theta,v,omega"
    assert len(text.splitlines()) == 4
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--tf", "1", "--beta", "1.5"], "1.5"),
        (["--tf", "0", "--beta", "0.5"], "0"),
        (["--tf", "-1", "--beta", "0.5"], "-1"),
        (["--tf", "1", "--beta", "0.5", "--goal", "0", "nan", "0"], "nan"),
        (["--tf", "1", "--beta", "0.5", "--goal", "inf", "0", "0"], "inf"),
        (["--tf", "1", "--beta", "0.5", "--dt", "0"], "--dt"),
        (["--tf", "1", "--beta", "0.5", "--frobnicate"], "--frobnicate"),
        (["--tf", "1", "--beta", "0.5", "--out", "/no/such/dir/x.csv"], "/no/such/dir"),
        (["--tf", "1", "--beta", "0.5", "--out", "x.txt"], "x.txt"),
        (["--tf", "1"], "--beta"),
        (["--tf", "1", "--beta", "0.5", "--controller", "nope"], "nope"),
        (["--tf", "abc", "--beta", "0.5"], "abc"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    extra: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["simulate", "--start", "1", "2", "3", *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert needle in err
    assert "Traceback" not in err


@pytest.mark.parametrize("start", [["nan", "0", "0"], ["0", "inf", "0"], ["1", "2", "-inf"]])
def test_bad_start(start: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--start", *start, "--tf", "1", "--beta", "0.5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--start" in err


def test_console_script_and_module(tmp_path: Path) -> None:
    for cmd in (["tbg"], [sys.executable, "-m", "tbgcontrol"]):
        ok = subprocess.run(
            [
                *cmd,
                "simulate",
                "--start",
                "1",
                "1",
                "0",
                "--tf",
                "1",
                "--beta",
                "0.5",
                "--dt",
                "0.25",
            ],
            capture_output=True,
            text=True,
            check=False,
        )
        assert ok.returncode == 0, ok.stderr
        assert ok.stdout.splitlines()[0] == "t,x,y,theta,v,omega"
        bad = subprocess.run(
            [*cmd, "simulate", "--start", "1", "1", "0", "--tf", "1", "--beta", "2"],
            capture_output=True,
            text=True,
            check=False,
        )
        assert bad.returncode == 2
        assert bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr
