"""``tbg reproduce``: reproduce the paper's figures and check them."""

from __future__ import annotations

import argparse
import sys

NAME = "reproduce"
HELP = "reproduce the paper's figures and check them"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder (created; its parent must exist)")
    p.add_argument("--fast", action="store_true", help="coarser output grids, same checks")
    p.add_argument(
        "--figure",
        action="append",
        dest="figures",
        metavar="NAME",
        help="only this figure (fig3, fig4, fig7, fig8, fig9, fig11); repeatable",
    )


def run(args: argparse.Namespace) -> int:
    from ..paper.reproduce import checks_markdown, reproduce

    checks = reproduce(
        args.out, fast=args.fast, figures=args.figures, progress=lambda m: print(m, file=sys.stderr)
    )
    sys.stdout.write(checks_markdown(checks))
    print(f"wrote {args.out}/", file=sys.stderr)
    return 0 if all(c.passed for c in checks) else 1
