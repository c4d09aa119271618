"""The ``tbg`` command line: one small module per subcommand, each a thin shell over the library.

Bad input of any kind ends with one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import numpy as np

from ..errors import TBGInputError
from ._common import EXIT_USAGE, Parser

#: The subcommand modules of this package, in ``tbg --help`` order.
SUBCOMMANDS = ("simulate", "reproduce", "animate", "compare", "batch", "atlas", "plan", "physics")


def _module(name: str) -> ModuleType:
    return importlib.import_module(f"{__name__}.{name}")


def build_parser() -> argparse.ArgumentParser:
    """The ``tbg`` argument parser with all its subcommands."""
    parser = Parser(prog="tbg", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name in SUBCOMMANDS:
        mod = _module(name)
        mod.add_arguments(sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tbg``; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        _check_finite_args(args)
        return int(_module(args.command).run(args))
    except TBGInputError as exc:
        print(f"tbg: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        return 0


def _check_finite_args(args: argparse.Namespace) -> None:
    """Reject NaN/inf in any numeric option, naming the flag."""
    for key, value in vars(args).items():
        vals: list[Any] = value if isinstance(value, list) else [value]
        for v in vals:
            if isinstance(v, float) and not np.isfinite(v):
                flag = "--" + key.replace("_", "-")
                raise TBGInputError(f"{flag} must be finite, got {value!r}")
