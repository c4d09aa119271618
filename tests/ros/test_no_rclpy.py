"""The core package never imports rclpy: it must work where the ros extra is not installed."""

from __future__ import annotations

import os
import subprocess
import sys

CODE = """
import importlib, pkgutil, sys
import tbgcontrol
from tbgcontrol.cli import main as tbg
NODES = ("tbgcontrol.ros.node", "tbgcontrol.ros.sim", "tbgcontrol.__main__",
         "tbgcontrol.ros.__main__")
for m in pkgutil.walk_packages(tbgcontrol.__path__, "tbgcontrol."):
    if m.name not in NODES:
        importlib.import_module(m.name)
assert "rclpy" not in sys.modules, "rclpy was imported"
assert "pybullet" not in sys.modules, "pybullet was imported"
sys.modules["rclpy"] = None  # from here on, as if the extra were not installed
sys.modules["pybullet"] = None  # and the physics extra neither
for argv in (["--help"], ["ros", "--help"], ["ros-sim", "--help"]):
    try:
        tbg(argv)
    except SystemExit as e:
        assert e.code == 0, (argv, e.code)
assert tbg(["ros"]) == 2
"""


def test_the_core_and_the_cli_work_without_rclpy() -> None:
    """Every module but the two nodes imports without loading rclpy or pybullet; with both
    blocked, ``tbg --help``, ``tbg ros --help`` and ``tbg ros-sim --help`` (which lists the
    physics plant's parameters) work and ``tbg ros`` says in one line what to install."""
    r = subprocess.run(
        [sys.executable, "-c", CODE],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert r.returncode == 0, r.stderr
    assert "odom_timeout" in r.stdout and "[m/s]" in r.stdout and "ros-sim" in r.stdout
    assert "physics_hz" in r.stdout and "plant" in r.stdout
    err = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(err) == 1 and "tbgcontrol[ros]" in err[0], err
