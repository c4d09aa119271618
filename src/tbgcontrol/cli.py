"""The ``tbg`` command line. Parsing and file output live here; the work is in the library.

Bad input of any kind ends with one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from ._io import check_writable
from ._validate import finite_float, nonnegative_float, positive_float
from .controllers import CONTROLLERS, Controller, TBGController, make_controller
from .errors import TBGInputError

if TYPE_CHECKING:
    from .simulation import SimulationResult

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line naming the bad value."""

    def error(self, message: str) -> NoReturn:
        raise TBGInputError(f"{self.prog}: {message}")


def _pose_arg(parser: argparse.ArgumentParser, flag: str, required: bool, help: str) -> None:
    parser.add_argument(
        flag, nargs=3, type=float, metavar=("X", "Y", "THETA"), required=required, help=help
    )


def _add_run_options(p: argparse.ArgumentParser) -> None:
    """Options shared by ``simulate`` and ``animate``."""
    _pose_arg(p, "--start", True, "start pose: x [m], y [m], theta [rad]")
    _pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--controller", default="tbg", help="law: " + ", ".join(sorted(CONTROLLERS)))
    p.add_argument("--tf", type=float, help="arrival time [s] (tbg)")
    p.add_argument("--beta", type=float, help="TBG power parameter in (0, 1) (tbg)")
    p.add_argument("--dt", type=float, help="output step [s] (default tf/1000)")
    p.add_argument("--t-end", type=float, dest="t_end", help="last output time [s] (default tf)")


def build_parser() -> argparse.ArgumentParser:
    """The ``tbg`` argument parser with all its subcommands."""
    parser = _Parser(prog="tbg", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, (setup, _run, help_text) in COMMANDS.items():
        setup(sub.add_parser(name, help=help_text, description=help_text))
    return parser


# -- simulate ---------------------------------------------------------------------------
def _setup_simulate(p: argparse.ArgumentParser) -> None:
    _add_run_options(p)
    p.add_argument("--rate", type=float, help="sampled-data run: zero-order hold at RATE Hz")
    p.add_argument(
        "--sampled-law",
        dest="sampled_law",
        choices=("exact", "naive"),
        help="with --rate: exact (default for tbg) or naive (hold law (19))",
    )
    p.add_argument(
        "--noise",
        nargs=2,
        type=float,
        metavar=("SIGMA_XY", "SIGMA_THETA"),
        help="with --rate: Gaussian pose-measurement noise [m, rad]; the tbg law then filters "
        "and finishes on dead reckoning (docs/robot-loop.md). Rows are the true pose",
    )
    p.add_argument("--seed", type=int, help="seed of the --noise draws")
    p.add_argument("--out", help="trajectory file: .csv (default: CSV on stdout) or .json")
    p.add_argument("--plot", help="figure file: .png, .svg or .pdf")


def controller_from_args(args: argparse.Namespace) -> tuple[Controller, float]:
    """The controller and the run's last time (s) named by ``--controller`` and its options."""
    goal = tuple(args.goal) if args.goal is not None else (0.0, 0.0, 0.0)
    if args.controller not in CONTROLLERS:
        known = ", ".join(sorted(CONTROLLERS))
        raise TBGInputError(f"--controller {args.controller!r} is unknown; choose one of: {known}")
    if args.controller == "tbg":
        if args.tf is None or args.beta is None:
            raise TBGInputError("--controller tbg needs --tf and --beta")
        ctrl: Controller = TBGController.from_params(args.tf, args.beta, goal)
        t_end = args.tf if args.t_end is None else args.t_end
    else:
        if args.tf is not None or args.beta is not None:
            print(
                f"tbg: warning: --tf/--beta apply to --controller tbg only; ignored for "
                f"{args.controller!r}",
                file=sys.stderr,
            )
        if args.t_end is None:
            raise TBGInputError(f"--controller {args.controller} needs --t-end (it has no tf)")
        ctrl = make_controller(args.controller, goal=goal)
        t_end = args.t_end
    return ctrl, positive_float(t_end, "--t-end")


def _check_out(path: str | None, suffixes: Sequence[str], flag: str) -> Path | None:
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise TBGInputError(f"{flag} {path!r}: the file must end in one of {', '.join(suffixes)}")
    return check_writable(p)


def _run_simulate(args: argparse.Namespace) -> int:
    from .simulation import simulate

    out = _check_out(args.out, (".csv", ".json"), "--out")
    plot = _check_out(args.plot, (".png", ".svg", ".pdf"), "--plot")
    if args.dt is not None:
        positive_float(args.dt, "--dt")
    ctrl, t_end = controller_from_args(args)
    start = [finite_float(a, "--start") for a in args.start]
    if args.rate is not None:
        positive_float(args.rate, "--rate")
    elif args.sampled_law is not None:
        raise TBGInputError("--sampled-law needs --rate")
    if args.noise is not None or args.seed is not None:
        run = _simulate_noisy(args, ctrl, start, t_end)
    else:
        run = simulate(
            ctrl, start, t_end=t_end, dt=args.dt, rate=args.rate, sampled_law=args.sampled_law
        )
    if out is None:
        sys.stdout.write(run.to_csv())
    elif out.suffix.lower() == ".json":
        run.to_json(out)
    else:
        run.to_csv(out)
    if plot is not None:
        run.plot(plot)
    return 0


def _simulate_noisy(
    args: argparse.Namespace, ctrl: Controller, start: list[float], t_end: float
) -> SimulationResult:
    from .robot_loop import TBGRobotController
    from .simulation import simulate_loop

    if args.noise is None:
        raise TBGInputError("--seed needs --noise")
    if args.rate is None:
        raise TBGInputError("--noise needs --rate (measurements are taken at the samples)")
    if args.controller != "tbg" or args.sampled_law == "naive":
        raise TBGInputError("--noise runs the tbg controller's sampled-data law only")
    sigma = (
        nonnegative_float(args.noise[0], "--noise SIGMA_XY"),
        nonnegative_float(args.noise[1], "--noise SIGMA_THETA"),
    )
    tb = ctrl.timebase
    assert tb is not None
    loop = TBGRobotController(tb.tf, tb.beta, ctrl.goal, noise=sigma)
    return simulate_loop(loop, start, args.rate, t_end, dt=args.dt, noise=sigma, seed=args.seed)


# -- reproduce -------------------------------------------------------------------------
def _setup_reproduce(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder (created; its parent must exist)")
    p.add_argument("--fast", action="store_true", help="coarser output grids, same checks")
    p.add_argument(
        "--figure",
        action="append",
        dest="figures",
        metavar="NAME",
        help="only this figure (fig3, fig4, fig7, fig8, fig9, fig11); repeatable",
    )


def _run_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import checks_markdown, reproduce

    checks = reproduce(
        args.out, fast=args.fast, figures=args.figures, progress=lambda m: print(m, file=sys.stderr)
    )
    sys.stdout.write(checks_markdown(checks))
    print(f"wrote {args.out}/", file=sys.stderr)
    return 0 if all(c.passed for c in checks) else 1


# -- animate ---------------------------------------------------------------------------
def _setup_animate(p: argparse.ArgumentParser) -> None:
    _pose_arg(p, "--start", False, "start pose: x [m], y [m], theta [rad]")
    _pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--controller", default="tbg", help="law: " + ", ".join(sorted(CONTROLLERS)))
    p.add_argument("--tf", type=float, help="arrival time [s] (tbg)")
    p.add_argument("--beta", type=float, help="TBG power parameter in (0, 1) (tbg)")
    p.add_argument("--dt", type=float, help="simulation output step [s]")
    p.add_argument("--t-end", type=float, dest="t_end", help="last time [s] (default tf)")
    p.add_argument(
        "--figure",
        type=int,
        choices=(7, 8, 9, 11),
        help="animate all runs of a paper experiment instead of --start",
    )
    p.add_argument("--fps", type=int, default=25, help="frames per second (default 25)")
    p.add_argument("--duration", type=float, default=4.0, help="GIF length [s] (default 4)")
    p.add_argument("--out", required=True, help="output .gif")


def _run_animate(args: argparse.Namespace) -> int:
    from .animation import animate_runs
    from .simulation import simulate

    out = _check_out(args.out, (".gif",), "--out")
    assert out is not None
    if args.fps <= 0:
        raise TBGInputError(f"--fps must be > 0, got {args.fps}")
    positive_float(args.duration, "--duration")
    if (args.figure is None) == (args.start is None):
        raise TBGInputError("give exactly one of --start and --figure")
    if args.figure is not None:
        runs, title = _figure_runs(args.figure)
    else:
        ctrl, t_end = controller_from_args(args)
        runs = [simulate(ctrl, args.start, t_end=t_end, dt=args.dt)]
        title = f"{ctrl.name} from {tuple(args.start)}"
    animate_runs(runs, out, fps=args.fps, duration=args.duration, title=title)
    return 0


def _figure_runs(number: int) -> tuple[list[Any], str]:
    import math

    from .controllers import CanudasController
    from .reproduce import SQ50, circle_starts
    from .simulation import simulate
    from .timebase import TimeBaseGenerator

    if number == 7:
        runs = [
            simulate(TBGController(TimeBaseGenerator(tf, 0.75)), (-10.0, 0.0, 0.0), t_end=3.0)
            for tf in (1.0, 2.0, 3.0)
        ]
        return runs, "Fig. 7: straight runs, tf = 1, 2, 3 s"
    if number == 11:
        start = (SQ50, SQ50, math.pi / 2)
        runs = [
            simulate(TBGController(TimeBaseGenerator(1.0, 0.75)), start, t_end=3.0),
            simulate(CanudasController(), start, t_end=3.0),
        ]
        return runs, "Fig. 11: TBG (C0) vs Canudas de Wit-Sordalen (C1)"
    theta0 = math.pi / 2 if number == 8 else 0.0
    ctrl = TBGController(TimeBaseGenerator(1.0, 0.75))
    runs = [simulate(ctrl, s, dt=2e-3) for s in circle_starts(theta0)]
    return runs, f"Fig. {number}: TBG from the 10 m circle, tf = 1 s"


# -- compare ---------------------------------------------------------------------------
def _setup_compare(p: argparse.ArgumentParser) -> None:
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


def _run_compare(args: argparse.Namespace) -> int:
    from .compare import compare, load_starts, progress_bar, write_outputs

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


# -- batch -----------------------------------------------------------------------------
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


def _setup_batch(p: argparse.ArgumentParser) -> None:
    p.add_argument("--starts", required=True, help="CSV with columns x,y,theta")
    _pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--tf", type=float, required=True, help="arrival time [s]")
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument("--workers", type=int, default=2, help="processes for large chunks (2)")
    p.add_argument("--out", required=True, help="output CSV")


def _run_batch(args: argparse.Namespace) -> int:
    import csv

    from ._io import atomic_write
    from .batch import simulate_batch
    from .timebase import TimeBaseGenerator

    TimeBaseGenerator(args.tf, args.beta)  # validates tf and beta
    out = _check_out(args.out, (".csv",), "--out")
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


# -- atlas -----------------------------------------------------------------------------
def _setup_atlas(p: argparse.ArgumentParser) -> None:
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument("--res", type=int, default=256, help="points per axis (256)")
    p.add_argument("--workers", type=int, default=2, help="processes (2)")
    p.add_argument("--out", required=True, help="output folder (created; its parent must exist)")


def _run_atlas(args: argparse.Namespace) -> int:
    from .atlas import compute_atlas, write_atlas
    from .compare import progress_bar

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


# -- plan ------------------------------------------------------------------------------
def _setup_plan(p: argparse.ArgumentParser) -> None:
    _pose_arg(p, "--start", True, "start pose: x [m], y [m], theta [rad]")
    _pose_arg(p, "--goal", False, "goal pose (default 0 0 0)")
    p.add_argument("--beta", type=float, required=True, help="TBG power parameter in (0, 1)")
    p.add_argument("--v-max", type=float, dest="v_max", help="largest |v| [m/s]")
    p.add_argument("--w-max", type=float, dest="w_max", help="largest |omega| [rad/s]")
    p.add_argument("--a-max", type=float, dest="a_max", help="largest |dv/dt| [m/s^2]")
    p.add_argument(
        "--alpha-max", type=float, dest="alpha_max", help="largest |d omega/dt| [rad/s^2]"
    )
    p.add_argument("--wheel-max", type=float, dest="wheel_max", help="largest wheel speed [rad/s]")
    p.add_argument("--wheel-radius", type=float, dest="wheel_radius", help="wheel radius [m]")
    p.add_argument("--track", type=float, help="wheel track [m]")
    p.add_argument(
        "--atlas",
        metavar="FILE.npz",
        help="look the peaks up in an atlas from `tbg atlas` (same beta) where it is good to 1%%",
    )
    p.add_argument("--json", action="store_true", help="print a JSON object")


def _run_plan(args: argparse.Namespace) -> int:
    import json

    from .planning import plan

    goal = tuple(args.goal) if args.goal is not None else (0.0, 0.0, 0.0)
    atlas = None
    if args.atlas is not None:
        from .atlas import load_npz

        atlas = load_npz(args.atlas)
    res = plan(
        args.start,
        goal,
        args.beta,
        v_max=args.v_max,
        omega_max=args.w_max,
        a_max=args.a_max,
        alpha_max=args.alpha_max,
        wheel_speed_max=args.wheel_max,
        wheel_radius=args.wheel_radius,
        track=args.track,
        atlas=atlas,
    )
    if args.json:
        print(json.dumps(res.as_dict()))
    else:
        d = res.as_dict()
        src = "; peaks from the atlas" if res.method == "atlas" else ""
        print(f"tf = {res.tf:.6g} s (binding: {res.binding}{src})")
        for k in ("peak_v", "peak_omega", "peak_accel", "peak_alpha", "peak_wheel"):
            if d[k] is not None:
                print(f"  {k} = {d[k]:.6g}")
    return 0


Setup = Callable[[argparse.ArgumentParser], None]
Run = Callable[[argparse.Namespace], int]
COMMANDS: dict[str, tuple[Setup, Run, str]] = {
    "simulate": (_setup_simulate, _run_simulate, "simulate one closed-loop run"),
    "reproduce": (_setup_reproduce, _run_reproduce, "reproduce the paper's figures and check them"),
    "animate": (_setup_animate, _run_animate, "write an animated GIF of a run or a paper figure"),
    "compare": (_setup_compare, _run_compare, "compare the TBG law with the baselines"),
    "batch": (_setup_batch, _run_batch, "run many starts at once through the batch engine"),
    "atlas": (_setup_atlas, _run_atlas, "the singularity and feasibility atlas of law (19)"),
    "plan": (_setup_plan, _run_plan, "the shortest tf that respects speed and wheel limits"),
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tbg``; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        _check_finite_args(args)
        return COMMANDS[args.command][1](args)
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
