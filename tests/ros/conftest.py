"""Fixtures for the ROS tests: a domain per test run, a namespace per test, node + sim processes.

Every test here that talks DDS needs rclpy (the ``ros`` extra); without it they are skipped
with that reason. ``TBG_TEST_ROS_DOMAIN_ID`` fixes the domain (else a random one in 1..100).
"""

from __future__ import annotations

import contextlib
import itertools
import os
import random
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

with warnings.catch_warnings():
    # rosidl_generator_py imports lark-parser 0.12 when it loads a message's type support,
    # and lark imports the deprecated sre_parse: silence that once, here, not project-wide
    warnings.simplefilter("ignore", DeprecationWarning)
    with contextlib.suppress(ImportError):
        import rosidl_generator_py  # noqa: F401

try:
    import rclpy  # noqa: F401

    HAVE_RCLPY = True
except ImportError:
    HAVE_RCLPY = False

needs_rclpy = pytest.mark.skipif(
    not HAVE_RCLPY, reason="rclpy is not installed (pip install 'tbgcontrol[ros]')"
)

_counter = itertools.count()


@pytest.fixture(scope="session")
def ros_domain() -> int:
    fixed = os.environ.get("TBG_TEST_ROS_DOMAIN_ID")
    return int(fixed) if fixed else random.SystemRandom().randint(1, 100)


@pytest.fixture
def ros_system(ros_domain: int, tmp_path: Path) -> Iterator[Callable[..., Any]]:
    """Start ``tbg_sim`` and ``tbg_controller`` in a fresh namespace with a probe watching.

    Call it as ``ros_system(node={...}, sim={...}, node_cmd=[...])``; it returns
    ``(probe, node_proc, sim_proc)`` once odometry flows and the node is up.
    """
    from ._probe import NODE_CMD, SIM_CMD, Probe, launch

    started: list[Any] = []
    probes: list[Any] = []

    def start(
        node: dict[str, Any] | None = None,
        sim: dict[str, Any] | None = None,
        node_cmd: list[str] | None = None,
        stamped: bool = False,
    ) -> tuple[Any, Any, Any]:
        ns = f"/tbgtest_{os.getpid()}_{next(_counter)}"
        # a loaded CI machine can starve a process for a few tenths of a second: only the
        # tests about stale odometry use a tight odom_timeout
        node_p = {"odom_timeout": 1.5, **(node or {})}
        sim_p = dict(sim or {})
        if stamped:
            node_p["stamped"] = sim_p["stamped"] = True
        s = launch(SIM_CMD, ns, sim_p, ros_domain, tmp_path / "sim.log")
        n = launch(node_cmd or NODE_CMD, ns, node_p, ros_domain, tmp_path / "node.log")
        started.extend([n, s])
        probe = Probe(ns, ros_domain, stamped=stamped)
        probes.append(probe)
        probe.wait_ready([n, s])
        return probe, n, s

    yield start
    for p in started:
        p.stop()
        print(f"--- {p.log.name} ---\n{p.text()}")  # shown by pytest when the test fails
    for pr in probes:
        pr.close()
