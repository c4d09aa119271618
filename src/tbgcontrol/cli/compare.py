"""``tbg compare``: compare the TBG law with the baselines."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .._validate import FloatArray, open_unit, poses, text_float
from ..controllers import CONTROLLERS
from ..errors import TBGInputError
from ..io import Outputs, input_file, read_csv
from ._common import (
    add_budget_options,
    check_budget,
    integration_seconds,
    output_folder,
    positive,
    progress,
    tf_of,
    workers,
)

NAME = "compare"
HELP = "compare the TBG law with the baselines"
PARAM_FLAGS = {"peak_speed": "--peak-speed", "starts": "--set"}
#: Files written into --out (an existing folder keeps its other files).
OUTPUTS = ("runs.csv", "summary.csv", "summary.md", "paths.png", "speeds.png", "metrics.png")
#: Estimated cost of one run (N_SAMPLES + 1 rows): seconds on one core of a loaded machine,
#: and the memory a worker holds while it runs it.
SECONDS_PER_RUN = 0.5
BYTES_PER_RUN = 8001 * 700
#: What a worker process holds of its own besides its run (an interpreter with numpy and
#: scipy imported, the pages it does not share with the parent).
BYTES_PER_WORKER = 50 * 2**20


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        default="standard",
        dest="start_set",
        help="starts: standard (64 on a 10 m circle), paper, or a CSV file with columns "
        "x,y,theta (UTF-8, a BOM, gzip and blank lines are fine)",
    )
    p.add_argument("--horizon", type=float, default=20.0, help="length of every run [s] (20)")
    p.add_argument("--fair", choices=("peak-speed",), help="compare at equal peak speed")
    p.add_argument(
        "--peak-speed",
        type=float,
        dest="peak_speed",
        help="with --fair peak-speed: the common peak |v| [m/s] (5)",
    )
    p.add_argument("--tf", type=float, default=2.0, help="TBG arrival time [s] (2)")
    p.add_argument("--beta", type=float, default=0.75, help="TBG beta (0.75)")
    p.add_argument(
        "--controllers",
        default="tbg,canudas,aicardi,polar,samson",
        help="comma-separated names (default: all five)",
    )
    p.add_argument("--workers", type=int, default=2, help="processes (2)")
    p.add_argument(
        "--out",
        required=True,
        help="output folder (created; its parent must exist): "
        + ", ".join(OUTPUTS)
        + " (replaced there; other files are left alone)",
    )
    add_budget_options(p)


def run(args: argparse.Namespace) -> int:
    from ..analysis.compare import N_SAMPLES, compare, summary_markdown
    from ..viz.compare import write_outputs

    names = _controllers(args.controllers)
    tf = tf_of(args)
    open_unit(args.beta, "--beta")
    horizon = positive(args, "horizon")
    n_workers = workers(args)
    if args.peak_speed is not None and args.fair is None:
        raise TBGInputError("--peak-speed applies with --fair peak-speed; give both")
    peak = positive(args, "peak_speed") if args.peak_speed is not None else 5.0
    src = None if args.start_set in ("standard", "paper") else Path(args.start_set)
    out = output_folder(args, "--out", inputs=[src], names=OUTPUTS)
    assert horizon is not None
    if "tbg" in names and tf > horizon:
        raise TBGInputError(
            f"--tf {tf:g} must not exceed --horizon {horizon:g}: every run ends at the horizon, "
            "before the TBG law would arrive; give a longer --horizon or a shorter --tf"
        )
    starts = _starts(args.start_set)
    sims = 2 if args.fair else 1  # --fair runs every law twice: as given, then rescaled
    runs = len(starts) * len(names) * sims
    parallel = min(n_workers, runs)
    # a law without a tf costs in proportion to the simulated horizon, one with a tf does not
    per_start = sum(SECONDS_PER_RUN + integration_seconds(n, horizon) for n in names) * sims
    sized = f"--set ({len(starts)} starts) x --controllers ({len(names)})"
    check_budget(
        args,
        f"{sized} x --horizon {horizon:g} s" if per_start > sims * len(names) else sized,
        rows=runs * (N_SAMPLES + 1),
        memory=runs * 40_000,
        seconds=len(starts) * per_start / parallel,
        unit="rows",
    )
    check_budget(
        args,
        f"--workers {n_workers} ({parallel} processes for {runs} runs, each holding a run)",
        memory=parallel * (BYTES_PER_WORKER + BYTES_PER_RUN) + runs * 40_000,
    )
    with progress(args, len(starts) * len(names), "runs", "compare") as bar:
        result = compare(
            starts,
            names,
            tf=tf,
            beta=args.beta,
            horizon=horizon,
            peak_speed=peak if args.fair else None,
            workers=n_workers,
            progress=bar,
        )
    with Outputs() as staged:
        write_outputs(result, staged.folder(out), args.fair)
    sys.stdout.write(summary_markdown(result.summary(), args.fair))
    return 0


def _controllers(spec: str) -> list[str]:
    names = [n.strip() for n in spec.split(",") if n.strip()]
    if not names:
        known = ",".join(sorted(CONTROLLERS))
        raise TBGInputError(f"--controllers names no controller; give some of {known}")
    for n in names:
        if n not in CONTROLLERS:
            known = ", ".join(sorted(CONTROLLERS))
            raise TBGInputError(f"--controllers: unknown controller {n!r}; choose from {known}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise TBGInputError(f"--controllers names {', '.join(dup)} more than once")
    return names


def _starts(spec: str) -> FloatArray:
    """``--set``: a named set, or a CSV file of starts (one line naming the flag if bad)."""
    from ..analysis.startsets import paper_starts, standard_starts

    if spec == "standard":
        return standard_starts()
    if spec == "paper":
        return paper_starts()
    path = Path(spec)
    if not path.exists():
        raise TBGInputError(f"--set {spec!r} is neither 'standard', 'paper' nor a CSV file")
    rows: list[list[float]] = []
    with read_csv(input_file(path, "--set"), ("x", "y", "theta"), "--set") as table:
        for line, cells in table:
            rows.append([text_float(c, f"--set {spec!r}, line {line}:") for c in cells])
    if not rows:
        raise TBGInputError(f"--set {spec!r}: no starts in it")
    return poses(np.array(rows), "--set")
