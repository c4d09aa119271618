"""``tbg compare``: compare the TBG law with the baselines."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .._validate import positive_float
from ..controllers import CONTROLLERS
from ..errors import TBGInputError

NAME = "compare"
HELP = "compare the TBG law with the baselines"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        default="standard",
        dest="start_set",
        help="starts: standard (64 on a 10 m circle), paper, or a CSV x,y,theta",
    )
    p.add_argument("--horizon", type=float, default=20.0, help="length of every run [s] (20)")
    p.add_argument("--fair", choices=("peak-speed",), help="compare at equal peak speed")
    p.add_argument(
        "--peak-speed",
        type=float,
        default=5.0,
        dest="peak_speed",
        help="the common peak |v| for --fair peak-speed [m/s] (5)",
    )
    p.add_argument("--tf", type=float, default=2.0, help="TBG arrival time [s] (2)")
    p.add_argument("--beta", type=float, default=0.75, help="TBG beta (0.75)")
    p.add_argument(
        "--controllers",
        default="tbg,canudas,aicardi,polar,samson",
        help="comma-separated names (default: all five)",
    )
    p.add_argument("--workers", type=int, default=2, help="processes (2)")
    p.add_argument("--out", required=True, help="output folder (created; its parent must exist)")


def run(args: argparse.Namespace) -> int:
    from ..analysis.compare import compare, progress_bar
    from ..analysis.startsets import load_starts
    from ..viz.compare import write_outputs

    out = Path(args.out)
    if not out.parent.is_dir():
        raise TBGInputError(f"parent folder of --out {str(out)!r} does not exist")
    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    for n in names:
        if n not in CONTROLLERS:
            raise TBGInputError(f"--controllers: unknown controller {n!r}")
    if args.workers < 1:
        raise TBGInputError(f"--workers must be >= 1, got {args.workers}")
    starts = load_starts(args.start_set)
    peak = positive_float(args.peak_speed, "--peak-speed") if args.fair else None
    result = compare(
        starts,
        names,
        tf=args.tf,
        beta=args.beta,
        horizon=args.horizon,
        peak_speed=peak,
        workers=args.workers,
        progress=progress_bar,
    )
    out.mkdir(exist_ok=True)
    write_outputs(result, out, args.fair)
    sys.stdout.write((out / "summary.md").read_text())
    return 0
