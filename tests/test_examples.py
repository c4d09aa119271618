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
    assert "final position error" in out.stdout
