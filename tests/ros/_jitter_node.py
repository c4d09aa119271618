"""The tbg_controller node with every tick delayed at random by up to half a period.

Run as a script (``python _jitter_node.py --ros-args ...``): the delay comes before the tick
reads the clock, as a late timer or a busy executor would make it.
"""

from __future__ import annotations

import random
import sys
import time

from tbgcontrol.ros import node

_tick = node.TBGControllerNode._on_timer
_rng = random.Random(12345)


def _late_tick(self: node.TBGControllerNode) -> None:
    time.sleep(_rng.uniform(0.0, 0.5 * self.period))
    _tick(self)


node.TBGControllerNode._on_timer = _late_tick  # type: ignore[method-assign]

if __name__ == "__main__":
    sys.exit(node.main(sys.argv[1:]))
