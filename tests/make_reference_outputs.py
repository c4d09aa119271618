"""Regenerate ``tests/data/batch_atlas_ca2fa18.npz``: the batch and atlas outputs of commit
ca2fa18 (main on 2026-12-14, before the kernel of issue #14 was reworked) on a fixed input set.

``tests/test_kernel.py::test_outputs_unchanged_from_ca2fa18`` holds today's code against it
to 1e-12 relative (issue #14: "the atlas and batch outputs are unchanged to 1e-12 relative").

Run from the repository: ``python tests/make_reference_outputs.py``. It exports the tree of
``--commit`` (default ca2fa18) with ``git archive`` into a temporary directory and runs this
same file there with ``--emit`` (its numpy engine: at ca2fa18 it and the compiled kernel give
the same bits), so the numbers come from that commit's code, not from the working tree.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "data" / "batch_atlas_ca2fa18.npz"
#: (beta, tf, number of runs): the three modes of the acceleration peak (beta <, =, > 1/2).
CASES = ((0.75, 2.5, 2000), (0.5, 1.0, 600), (0.3, 0.7, 600))
GOAL = (1.0, -2.0, 0.5)
ATLAS_RES = 64
ATLAS_BETA = 0.65
BATCH_FIELDS = ("final_pose", "peak_v", "peak_omega", "peak_accel", "path_length",
                "min_abs_b1", "cusps")  # fmt: skip
ATLAS_FIELDS = ("peak_v", "peak_omega", "peak_accel", "path_length", "min_abs_b1", "cusps",
                "turn")  # fmt: skip


def reference_starts(n: int = 2000, seed: int = 14) -> np.ndarray:
    """World starts ``(n, 3)`` around :data:`GOAL`: random, 2% at the goal position, 2% exactly
    singular (heading across the line to the goal), and a few odd headings."""
    rng = np.random.default_rng(seed)
    p = np.column_stack([rng.uniform(-10, 10, n), rng.uniform(-10, 10, n), rng.uniform(-4, 4, n)])
    k = n // 50
    p[:k, :2] = GOAL[:2]  # a turn on the spot
    d = p[k : 2 * k, :2] - np.asarray(GOAL[:2])
    p[k : 2 * k, 2] = np.arctan2(d[:, 1], d[:, 0]) + rng.choice([-1.0, 1.0], k) * math.pi / 2
    p[2 * k : 2 * k + 4, 2] = [1e7, -3e8, 40.0, GOAL[2] + math.pi]  # huge and tie headings
    return p


def emit(path: Path) -> None:
    """Compute the outputs with the importable ``tbgcontrol`` and save them to ``path``."""
    from tbgcontrol.analysis.atlas import compute_atlas
    from tbgcontrol.analysis.batch import simulate_batch

    data: dict[str, np.ndarray] = {"goal": np.asarray(GOAL)}
    starts = reference_starts()
    data["starts"] = starts
    for beta, tf, n in CASES:
        res = simulate_batch(starts[:n], GOAL, tf, beta, engine="numpy")
        for f in BATCH_FIELDS:
            data[f"batch_{beta}_{f}"] = np.asarray(getattr(res, f))
    atlas = compute_atlas(ATLAS_BETA, ATLAS_RES, engine="numpy")
    for f in ATLAS_FIELDS:
        data[f"atlas_{f}"] = np.asarray(getattr(atlas, f))
    save: Any = np.savez_compressed  # (numpy's stub types **kwds as its options)
    save(path, **data)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--commit", default="ca2fa18")
    ap.add_argument("--emit", type=Path, help="(internal) write the outputs of this tree here")
    args = ap.parse_args()
    if args.emit:
        emit(args.emit)
        return
    repo = HERE.parent
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(
            ["git", "-C", str(repo), "archive", args.commit, "src"],
            check=True,
            capture_output=True,
        ).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        env = dict(os.environ, PYTHONPATH=str(Path(tmp) / "src"))
        script = Path(tmp) / "make_reference_outputs.py"
        script.write_text(Path(__file__).read_text())
        OUT.parent.mkdir(exist_ok=True)
        subprocess.run([sys.executable, str(script), "--emit", str(OUT)], check=True, env=env)
    print(f"wrote {OUT} from commit {args.commit}")


if __name__ == "__main__":
    main()
