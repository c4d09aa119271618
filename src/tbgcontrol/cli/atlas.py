"""``tbg atlas``: the singularity and feasibility atlas of law (19).

Like every subcommand (:mod:`tbgcontrol.cli._common`): the flags and ``--out`` are checked and
the grid (``--res`` squared points) held to the budget before any work; the files are written
into a staged folder and moved into ``--out`` together at the end (an error or Ctrl-C leaves
none; other files in an existing ``--out`` are left alone); a progress bar on a terminal.
"""

from __future__ import annotations

import argparse
import gc
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, cast

from .._validate import open_unit
from ..errors import TBGInputError
from ..io import Outputs
from ..viz._fork import Forked
from ._common import (
    add_budget_options,
    check_budget,
    output_folder,
    progress,
    wants_bar,
    workers,
)

if TYPE_CHECKING:
    from ..analysis.atlas import Atlas
    from ..viz.atlas import FieldImage

NAME = "atlas"
HELP = "the singularity and feasibility atlas of law (19)"
#: Files written into --out (an existing folder keeps its other files).
OUTPUTS = ("atlas.npz", "atlas.md", "atlas.png", "atlas.svg")
#: Budget estimates per grid point: seconds (numpy engine, one loaded core) and bytes held
#: (the engine's inputs and outputs, the atlas's fields, the figure's images).
SECONDS_PER_POINT = 2e-5
BYTES_PER_POINT = 400


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument(
        "--res",
        type=int,
        default=256,
        help="points per axis, >= 4 (256; `tbg plan --atlas` looks up one of 256 or more only)",
    )
    p.add_argument("--workers", type=int, default=2, help="threads (processes without numba) (2)")
    p.add_argument("--svg", action="store_true", help="also write atlas.svg (PNG only by default)")
    p.add_argument("--no-figure", dest="figure", action="store_false", help="no figure at all")
    p.add_argument(
        "--out",
        required=True,
        help="output folder (created; its parent must exist): "
        + ", ".join(OUTPUTS)
        + " (replaced there; other files are left alone)",
    )
    add_budget_options(p)


def run(args: argparse.Namespace) -> int:
    # The command makes about 1e5 objects that live to its end (matplotlib's modules, the
    # figure's artists) and next to no garbage cycles: the cyclic collector's passes over
    # them (~0.05 s of the 1.5 s at --res 256) find nothing, so it waits until the end.
    collecting = gc.isenabled()
    gc.disable()
    try:
        return _run(args)
    finally:
        if collecting:
            # what was made meanwhile goes to the oldest generation (freeze, then unfreeze):
            # collected at the next full collection, not all scanned at the next allocation
            gc.freeze()
            gc.unfreeze()
            gc.enable()


def _run(args: argparse.Namespace) -> int:
    beta = open_unit(args.beta, "--beta")
    if args.res < 4:
        raise TBGInputError(f"--res must be >= 4, got {args.res}")
    n_workers = workers(args)
    if args.svg and not args.figure:
        raise TBGInputError("--svg asks for a figure and --no-figure for none; give one of them")
    formats = (("png", "svg") if args.svg else ("png",)) if args.figure else ()
    names = ("atlas.npz", "atlas.md", *(f"atlas.{ext}" for ext in formats))
    out = output_folder(args, "--out", names=names)
    points = args.res * args.res
    check_budget(
        args,
        f"--res {args.res}",
        rows=points,
        memory=points * BYTES_PER_POINT,
        seconds=points * SECONDS_PER_POINT,
        unit="grid points",
    )
    child = _start_child(beta, args.res, n_workers) if formats and not wants_bar(args) else None
    frame = images = None
    if child is not None:
        # the other core computes the atlas and colour-maps it; this one imports matplotlib,
        # builds the figure's frame and draws as much of the PNG as needs no data
        try:
            from ..viz.atlas import atlas_frame, draw_frame

            frame = atlas_frame(beta)
            if "png" in formats:
                draw_frame(frame)
        except BaseException:
            child.kill()
            raise
        atlas, images = cast("tuple[Atlas, list[FieldImage]]", child.result())
    else:
        atlas = _compute_here(args, beta, points, n_workers, bool(formats))
    from ..viz.atlas import write_atlas

    with Outputs() as staged:
        folder = staged.folder(out)
        write_atlas(atlas, folder, formats, frame, images)
        summary = (folder / "atlas.md").read_text()
    sys.stdout.write(summary)
    return 0


def _start_child(beta: float, res: int, n_workers: int) -> Forked | None:
    """The atlas and its images (:func:`_atlas_and_images`) computed in a forked process
    (``None`` where that is not safe)."""
    from ..analysis import atlas as _  # noqa: F401  (imported once, here, for the child)

    return Forked.start(_atlas_and_images, beta, res, n_workers)


def _atlas_and_images(beta: float, res: int, n_workers: int) -> tuple[Atlas, list[FieldImage]]:
    """What the forked child computes: the atlas and its colour-mapped fields.

    numba, when it starts, probes for BLAS by importing ``scipy.linalg`` (a quarter of a
    second here, half of numba's start-up) for its ``np.dot`` and ``np.linalg``; the kernel
    uses neither. The child only runs the kernel and exits, so there the probe is answered
    "no BLAS" (``sys.modules[name] = None`` makes that import fail) when neither numba nor
    scipy.linalg is loaded yet.
    """
    if not any(m in sys.modules for m in ("numba", "scipy.linalg")):
        sys.modules.setdefault("scipy.linalg.cython_blas", None)  # type: ignore[arg-type]
    from ..analysis.atlas import compute_atlas
    from ..viz.atlas import field_images

    atlas = compute_atlas(beta, res, n_workers)
    return atlas, field_images(atlas)


def _compute_here(
    args: argparse.Namespace, beta: float, points: int, n_workers: int, figure: bool
) -> Atlas:
    """The atlas computed in this process (a progress bar on a terminal)."""
    from ..analysis.atlas import compute_atlas

    stop = threading.Event()
    with progress(args, points, "points", "atlas") as bar:

        def report(done: int, total: int) -> None:
            if stop.is_set():  # Ctrl-C or an error in the main thread: end the job early
                raise _Stopped
            if bar is not None:
                bar(done, total)

        # the engines release the GIL: import matplotlib while the atlas is computed
        with ThreadPoolExecutor(max_workers=1) as pool:
            job = pool.submit(compute_atlas, beta, args.res, n_workers, report)
            try:
                if figure:
                    from ..viz import atlas as _  # noqa: F401

                return job.result()
            except BaseException:
                stop.set()
                raise


class _Stopped(Exception):
    """Raised in the atlas job when the main thread has given up on it."""
