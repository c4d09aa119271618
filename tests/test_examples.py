"""The examples run as a user would run them."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_quickstart(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "quickstart.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "position error" in out.stdout
    assert (tmp_path / "quickstart.png").exists()
    err = float(out.stdout.split("position error ")[1].split()[0])
    assert err < 1e-8


def test_own_loop() -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "own_loop.py")],
        capture_output=True,
        text=True,
        check=True,
    )
    lines = {line.split(" final")[0].strip(): line for line in out.stdout.splitlines()}

    def errors(name: str) -> tuple[float, float]:
        line = lines[name]
        pos = float(line.split("position error ")[1].split()[0])
        head = float(line.split("heading ")[1].split()[0])
        return pos, head

    assert errors("10 Hz, naive (law 19 held)")[1] > 0.1
    assert max(errors("10 Hz, sampled-data TBG law")) < 1e-9
    assert errors("50 Hz, noisy pose, law 19 held")[1] > 0.1
    pos, head = errors("50 Hz, noisy pose, sampled-data law")
    assert pos < 5e-3 and head < 0.05  # bounded without declaring the noise (issue #10)
    pos, head = errors("50 Hz, noisy, limits, push at 7 s")
    assert pos < 5e-3 and head < 0.05
    assert "runs: 2" in out.stdout


def test_noise(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "noise.py"), str(tmp_path), "20"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert (tmp_path / "noise.png").exists()
    line = out.stdout.split("median final error: ")[1].splitlines()[0]
    pos = float(line.split("position ")[1].split()[0])
    head = float(line.split("heading ")[1].split()[0])
    assert pos <= 3.0 and head <= 3.0  # in units of sigma
    peaks = out.stdout.split("peak |omega|: ")[1]
    raw = float(peaks.split("raw ")[1].split(",")[0])
    robust = float(peaks.split("robust ")[1].split(",")[0])
    assert raw > 10 * robust
