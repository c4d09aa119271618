"""``tbg reproduce``: reproduce the paper's figures and check them."""

from __future__ import annotations

import argparse
import sys

from ..errors import TBGInputError
from ..io import Outputs
from ._common import output_folder, progress

NAME = "reproduce"
HELP = "reproduce the paper's figures and check them"
PARAM_FLAGS = {"figures": "--figure"}
FIGURE_NAMES = ("fig3", "fig4", "fig7", "fig8", "fig9", "fig11")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--out",
        required=True,
        help="output folder (created; its parent must exist): figN.png/.svg/.csv, fig5 (a "
        "schematic), checks.json, checks.md (replaced there; other files are left alone)",
    )
    p.add_argument("--fast", action="store_true", help="coarser output grids, same checks")
    p.add_argument(
        "--figure",
        action="append",
        dest="figures",
        metavar="NAME",
        help="only this figure (" + ", ".join(FIGURE_NAMES) + "); repeatable",
    )


def run(args: argparse.Namespace) -> int:
    names = list(dict.fromkeys(args.figures or FIGURE_NAMES))
    for n in names:
        if n not in FIGURE_NAMES:
            raise TBGInputError(f"--figure {n!r} is unknown; choose from {', '.join(FIGURE_NAMES)}")
    written = [f"{n}.{ext}" for n in [*names, "fig5"] for ext in ("png", "svg", "csv")]
    out = output_folder(args, "--out", names=[*written, "checks.json", "checks.md"])
    from ..paper.reproduce import reproduce

    with progress(args, len(names), "figures", "reproduce") as bar, Outputs() as staged:
        done = 0

        def step(_message: str) -> None:
            nonlocal done
            done += 1
            if bar is not None:
                bar(done, len(names))

        checks = reproduce(staged.folder(out), fast=args.fast, figures=names, progress=step)
    failed = [c for c in checks if not c.passed]
    real = [c for c in checks if c.kind == "check"]
    facts = len(checks) - len(real)
    print(
        f"{sum(c.passed for c in real)} of {len(real)} checks pass"
        + (f" ({facts} facts that hold by construction shown apart)" if facts else "")
        + f"; the table: {out}/checks.md"
    )
    for c in failed:
        print(f"FAIL {c.figure}: {c.claim}: {c.value:.3g} (must be {c.relation} {c.tolerance:.3g})")
    sys.stdout.flush()
    return 0 if not failed else 1
