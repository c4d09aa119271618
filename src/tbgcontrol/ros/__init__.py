"""A ROS 2 node that drives a robot to a goal pose at the goal's timestamp (extra ``ros``).

``tbg ros`` (or ``python -m tbgcontrol.ros``) starts the ``tbg_controller`` node of
:mod:`tbgcontrol.ros.node`; ``tbg ros-sim`` starts the simulated robot of
:mod:`tbgcontrol.ros.sim`. Nothing here imports rclpy at import time: the parameter tables
(:mod:`tbgcontrol.ros._params`), the geometry and the node's logic (:mod:`._core`) work
without the extra; only ``node`` and ``sim`` need it. See docs/ros.md.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from ..errors import TBGInputError

INSTALL_HINT = "pip install 'tbgcontrol[ros]'"


def _need_rclpy(what: str) -> None:
    try:
        import rclpy  # noqa: F401
    except ImportError as exc:
        raise TBGInputError(
            f"{what} needs the ros extra ({exc}); install it with {INSTALL_HINT}"
        ) from None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``tbg_controller`` node with ``argv`` (``--ros-args ...``); exit status.

    Raises
    ------
    TBGInputError
        When rclpy is not installed (the ``ros`` extra).
    """
    from ._params import CONTROLLER_PARAMS, CONTROLLER_USAGE, usage, wants_help

    if wants_help(list(sys.argv[1:] if argv is None else argv)):
        print(usage(CONTROLLER_PARAMS, CONTROLLER_USAGE))
        return 0
    _need_rclpy("tbg ros")
    from .node import main as node_main

    return node_main(argv)


def sim_main(argv: Sequence[str] | None = None) -> int:
    """Run the ``tbg_sim`` simulated robot with ``argv``; exit status (see :func:`main`)."""
    from ._params import SIM_PARAMS, SIM_USAGE, usage, wants_help

    if wants_help(list(sys.argv[1:] if argv is None else argv)):
        print(usage(SIM_PARAMS, SIM_USAGE))
        return 0
    _need_rclpy("tbg ros-sim")
    from .sim import main as sim_main_

    return sim_main_(argv)


def _console(entry: str) -> int:
    """``python -m`` entry: a missing extra is one line on stderr and exit status 2."""
    try:
        return main(sys.argv[1:]) if entry == "node" else sim_main(sys.argv[1:])
    except TBGInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
