"""``python -m tbgcontrol.ros``: the ``tbg_controller`` node (same as ``tbg ros``)."""

import sys

from . import _console

if __name__ == "__main__":
    sys.exit(_console("node"))
