"""``tbg atlas``: the singularity and feasibility atlas of law (19)."""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .._validate import open_unit
from ..errors import TBGInputError

NAME = "atlas"
HELP = "the singularity and feasibility atlas of law (19)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument("--res", type=int, default=256, help="points per axis (256)")
    p.add_argument("--workers", type=int, default=2, help="threads (processes without numba) (2)")
    p.add_argument("--svg", action="store_true", help="also write atlas.svg (PNG only by default)")
    p.add_argument("--no-figure", dest="figure", action="store_false", help="no figure at all")
    p.add_argument("--out", required=True, help="output folder (created; its parent must exist)")


def run(args: argparse.Namespace) -> int:
    from ..analysis.atlas import compute_atlas
    from ..analysis.compare import progress_bar

    beta = open_unit(args.beta, "--beta")
    if args.res < 4:
        raise TBGInputError(f"--res must be >= 4, got {args.res}")
    if args.workers < 1:
        raise TBGInputError(f"--workers must be >= 1, got {args.workers}")
    out = Path(args.out)
    if not out.parent.is_dir():
        raise TBGInputError(f"parent folder of --out {str(out)!r} does not exist")
    big = args.res > 256
    # the engines release the GIL: import matplotlib while the atlas is computed
    with ThreadPoolExecutor(max_workers=1) as pool:
        job = pool.submit(
            compute_atlas, beta, args.res, args.workers, progress_bar if big else None
        )
        from ..viz.atlas import write_atlas

        atlas = job.result()
    out.mkdir(exist_ok=True)
    formats = (("png", "svg") if args.svg else ("png",)) if args.figure else ()
    write_atlas(atlas, out, formats)
    sys.stdout.write((out / "atlas.md").read_text())
    return 0
