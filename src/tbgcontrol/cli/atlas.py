"""``tbg atlas``: the singularity and feasibility atlas of law (19)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import TBGInputError

NAME = "atlas"
HELP = "the singularity and feasibility atlas of law (19)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument("--res", type=int, default=256, help="points per axis (256)")
    p.add_argument("--workers", type=int, default=2, help="processes (2)")
    p.add_argument("--out", required=True, help="output folder (created; its parent must exist)")


def run(args: argparse.Namespace) -> int:
    from ..analysis.atlas import compute_atlas
    from ..analysis.compare import progress_bar
    from ..viz.atlas import write_atlas

    out = Path(args.out)
    if not out.parent.is_dir():
        raise TBGInputError(f"parent folder of --out {str(out)!r} does not exist")
    big = args.res > 256
    atlas = compute_atlas(
        args.beta, args.res, workers=args.workers, progress=progress_bar if big else None
    )
    out.mkdir(exist_ok=True)
    write_atlas(atlas, out)
    sys.stdout.write((out / "atlas.md").read_text())
    return 0
