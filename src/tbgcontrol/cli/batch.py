"""``tbg batch``: run many starts at once through the batch engine."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TBGInputError
from ._common import check_out, pose_arg

NAME = "batch"
HELP = "run many starts at once through the batch engine"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--starts", required=True, help="CSV with columns x,y,theta")
    pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--tf", type=float, required=True, help="arrival time [s]")
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument("--workers", type=int, default=2, help="processes for large chunks (2)")
    p.add_argument("--out", required=True, help="output CSV")


def run(args: argparse.Namespace) -> int:
    import csv

    from ..analysis.batch import simulate_batch
    from ..io import atomic_write
    from ..timebase import TimeBaseGenerator

    TimeBaseGenerator(args.tf, args.beta)  # validates tf and beta
    out = check_out(args.out, (".csv",), "--out")
    assert out is not None
    src = Path(args.starts)
    if not src.is_file():
        raise TBGInputError(f"--starts {args.starts!r}: no such file")
    goal = tuple(args.goal) if args.goal is not None else (0.0, 0.0, 0.0)
    with src.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None or not {"x", "y", "theta"} <= {h.strip() for h in header}:
            raise TBGInputError(f"--starts {args.starts!r}: needs a header with x,y,theta")
        cols = [[h.strip() for h in header].index(c) for c in ("x", "y", "theta")]

        def write(tmp: Path) -> None:
            with tmp.open("w", newline="") as fo:
                fo.write(",".join(BATCH_COLUMNS) + "\n")
                while True:
                    chunk = [row for _, row in zip(range(65536), reader, strict=False)]
                    if not chunk:
                        break
                    _batch_chunk(chunk, cols, goal, args, fo, simulate_batch)

        atomic_write(out, write)
    return 0


BATCH_COLUMNS = (
    "x0",
    "y0",
    "theta0",
    "x_f",
    "y_f",
    "theta_f",
    "peak_v",
    "peak_omega",
    "min_abs_b1",
    "cusps",
    "status",
)


def _batch_chunk(
    chunk: list[list[str]],
    cols: list[int],
    goal: tuple[float, ...],
    args: argparse.Namespace,
    fo: Any,
    engine: Any,
) -> None:
    raw, vals, ok = [], [], []
    for row in chunk:
        cells = [row[c].strip() if c < len(row) else "" for c in cols]
        raw.append(cells)
        try:
            nums = [float(c) for c in cells]
            good = all(np.isfinite(nums))
        except ValueError:
            nums, good = [0.0, 0.0, 0.0], False
        vals.append(nums if good else [0.0, 0.0, 0.0])
        ok.append(good)
    mask = np.array(ok)
    res = None
    if mask.any():
        res = engine(np.array(vals)[mask], goal, args.tf, args.beta, workers=args.workers)
    k = 0
    lines = []
    for cells, good in zip(raw, ok, strict=True):
        if not good:
            lines.append(",".join(cells) + ",,,,,,,,invalid")
            continue
        assert res is not None
        f = res.final_pose[k]
        nums = [*res.start[k], *f, res.peak_v[k], res.peak_omega[k], res.min_abs_b1[k]]
        lines.append(",".join(repr(float(x)) for x in nums) + f",{int(res.cusps[k])},ok")
        k += 1
    fo.write("\n".join(lines) + "\n")
