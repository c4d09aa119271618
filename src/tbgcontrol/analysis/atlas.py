"""The singularity and feasibility atlas of law (19) over every start, ``tbg atlas``.

By the reduction in :mod:`tbgcontrol.batch` a run is fixed, up to rotation and scale, by
``(psi0, alpha0)`` in ``[-pi, pi) x [-pi, pi)``; ``tf`` only times it (speeds scale as 1/tf,
accelerations as 1/tf^2) and ``beta`` only shapes its timing. So one chart per ``beta``
holds every start: peak speed in units of ``r0/tf``, peak turn rate in ``1/tf``, peak
acceleration in ``r0/tf^2``, path length in ``r0``, the smallest ``|b1|`` along the run and
whether it ever meets the singular set ``b1 = 0`` after ``t = 0``.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .._validate import FloatArray, open_unit
from ..errors import TBGInputError
from ..geometry import wrap_angle
from ..io import atomic_write
from ..robot.planning import LOOKUP_MIN_B1, LOOKUP_MIN_RES
from .batch import Engine, integrate_reduced

FIELDS = ("peak_v", "peak_omega", "peak_accel", "path_length", "min_abs_b1", "cusps")

__all__ = [
    "FIELDS",
    "LOOKUP_MIN_B1",
    "LOOKUP_MIN_RES",
    "Atlas",
    "compute_atlas",
    "load_npz",
    "save_npz",
]


@dataclass
class Atlas:
    """The chart: 1-D ``psi0``, ``alpha0`` (rad) and 2-D fields indexed ``[i_psi0, j_alpha0]``."""

    beta: float
    psi0: FloatArray
    alpha0: FloatArray
    peak_v: FloatArray
    peak_omega: FloatArray
    peak_accel: FloatArray
    path_length: FloatArray
    min_abs_b1: FloatArray
    cusps: FloatArray
    turn: FloatArray
    _log_tables: dict[str, FloatArray] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    @property
    def clear(self) -> np.ndarray:
        """True where the run never meets ``b1 = 0`` after ``t = 0``."""
        return np.asarray(self.cusps == 0)

    def lookup(self, field: str, psi0: ArrayLike, alpha0: ArrayLike) -> FloatArray:
        """``field`` at any ``(psi0, alpha0)`` (rad), bilinear in the field's logarithm.

        ``psi0`` is periodic; ``alpha0`` is not (law (19) jumps at ``alpha0 = +-pi``), so
        past the last column the table is extrapolated from its own side. Interpolating the
        logarithm follows the ``1/|b1|`` growth of the speeds near the singular set; the
        look-up agrees with :func:`~tbgcontrol.planning.unit_peaks` within 1% for
        ``|b1| = |cos(psi0)| >= LOOKUP_MIN_B1`` on an atlas of at least ``LOOKUP_MIN_RES``
        points per axis (see ``docs/robot-loop.md``); a coarser one is only a sketch.
        """
        if field not in FIELDS:
            raise TBGInputError(f"unknown atlas field {field!r}; one of {', '.join(FIELDS)}")
        table = self._log_tables.get(field)
        if table is None:  # once per field: a look-up is a hot path in plan()
            table = np.log(np.maximum(np.asarray(getattr(self, field), dtype=np.float64), 1e-300))
            self._log_tables[field] = table
        psi = np.asarray(psi0, dtype=np.float64)
        alp = np.asarray(alpha0, dtype=np.float64)
        n_psi, n_alpha = table.shape
        fi = (wrap_angle(psi) + np.pi) / (2.0 * np.pi / n_psi)
        i0 = np.floor(fi).astype(np.int64)
        ti = fi - i0
        i0 %= n_psi
        i1 = (i0 + 1) % n_psi
        fj = (wrap_angle(alp) + np.pi) / (2.0 * np.pi / n_alpha)
        j0 = np.clip(np.floor(fj).astype(np.int64), 0, n_alpha - 2)
        tj = fj - j0
        j1 = j0 + 1
        val = (1.0 - ti) * ((1.0 - tj) * table[i0, j0] + tj * table[i0, j1]) + ti * (
            (1.0 - tj) * table[i1, j0] + tj * table[i1, j1]
        )
        out: FloatArray = np.exp(val)
        return out


def compute_atlas(
    beta: float,
    res: int = 256,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
    engine: Engine = "auto",
) -> Atlas:
    """The atlas at ``beta`` on a ``res x res`` grid of ``[-pi, pi) x [-pi, pi)``.

    Parameters
    ----------
    beta : float
        TBG power parameter in (0, 1).
    res : int
        Points per axis (>= 4).
    workers : int
        Threads of the compiled kernel (processes of the numpy engine).
    progress : callable, optional
        ``progress(done, total)``.
    engine : {"auto", "kernel", "numpy"}
        See :func:`~tbgcontrol.analysis.batch.integrate_reduced`; the same numbers either way.
    """
    beta = open_unit(beta, "beta")
    if not isinstance(res, int) or res < 4:
        raise TBGInputError(f"res must be an integer >= 4, got {res!r}")
    axis = np.linspace(-np.pi, np.pi, res, endpoint=False)
    psi, alpha = np.meshgrid(axis, axis, indexing="ij")
    red = integrate_reduced(
        psi.ravel(), alpha.ravel(), beta, workers=workers, progress=progress, engine=engine
    )
    shape = (res, res)
    # total turn of the heading: theta_f - theta0 = 2 dpsi + alpha0 (eq. in batch)
    turn = 2.0 * red.dpsi + alpha.ravel()
    return Atlas(
        beta,
        axis,
        axis.copy(),
        red.peak_v.reshape(shape),
        red.peak_omega.reshape(shape),
        red.peak_accel.reshape(shape),
        red.path_length.reshape(shape),
        red.min_abs_b1.reshape(shape),
        red.cusps.reshape(shape).astype(np.float64),
        turn.reshape(shape),
    )


def save_npz(atlas: Atlas, path: Path) -> None:
    """``atlas.npz`` with ``psi0``, ``alpha0``, the fields of :data:`FIELDS`, ``turn``, ``beta``."""
    buf = io.BytesIO()
    np.savez(
        buf,
        beta=atlas.beta,
        psi0=atlas.psi0,
        alpha0=atlas.alpha0,
        turn=atlas.turn,
        clear=atlas.clear,
        **{f: getattr(atlas, f) for f in FIELDS},
    )
    atomic_write(path, lambda tmp: tmp.write_bytes(buf.getvalue()))


def load_npz(path: str | Path) -> Atlas:
    """An :class:`Atlas` from a file written by :func:`save_npz` (``tbg atlas``)."""
    try:
        with np.load(Path(path)) as f:
            data = {k: f[k] for k in f.files}
    except (OSError, ValueError) as exc:
        raise TBGInputError(f"cannot read atlas {str(path)!r}: {exc}") from None
    missing = {"beta", "psi0", "alpha0", "turn", *FIELDS} - set(data)
    if missing:
        raise TBGInputError(f"{str(path)!r} is not an atlas: no {', '.join(sorted(missing))}")
    fields = {f: np.asarray(data[f], dtype=np.float64) for f in (*FIELDS, "turn")}
    return Atlas(
        beta=float(data["beta"]),
        psi0=np.asarray(data["psi0"], dtype=np.float64),
        alpha0=np.asarray(data["alpha0"], dtype=np.float64),
        **fields,
    )


def summary_markdown(atlas: Atlas) -> str:
    """What the atlas shows, measured."""
    a = atlas
    i, j = np.unravel_index(
        np.nanargmax(np.where(np.isfinite(a.peak_v), a.peak_v, -1)), a.peak_v.shape
    )
    regular = np.abs(np.cos(a.psi0)) > 1e-12
    k, m = np.unravel_index(
        np.nanargmin(np.where(regular[:, None], a.peak_v, np.inf)), a.peak_v.shape
    )
    n_touch = int(np.count_nonzero(a.cusps))
    jump = np.abs(a.turn[:, 0] - a.turn[:, -1])
    step = 2 * math.pi / a.alpha0.size
    near_half = np.abs(np.abs(a.psi0) - math.pi / 2) < 3 * step
    # (on a coarse chart every column may lie within 3 steps of psi0 = +-pi/2)
    ratio = (
        float(np.median(a.peak_v[near_half])) / float(np.median(a.peak_v[~near_half]))
        if near_half.any() and not near_half.all()
        else math.nan
    )
    acc = (
        "infinite for beta < 1/2 (the TBG's own acceleration is unbounded at t = 0 and tf)"
        if not np.any(np.isfinite(a.peak_accel))
        else f"largest {np.nanmax(a.peak_accel[np.isfinite(a.peak_accel)]):.4g} r0/tf^2"
    )
    lines = [
        f"# Atlas of law (19), beta = {a.beta:g}, {a.psi0.size} x {a.alpha0.size} starts",
        "",
        "Chart: `psi0 = theta0 - phi0` (heading relative to the line from the goal to the "
        "robot) by `alpha0`; every start of the plane is one point of it, up to rotation and "
        "scale, whatever `tf`.",
        "",
        f"- **Peak speed** is largest, {a.peak_v[i, j]:.4g} r0/tf, at psi0 = {a.psi0[i]:.4f}, "
        f"alpha0 = {a.alpha0[j]:.4f} rad (psi0 = +-pi/2 is the singular set b1 = 0, where the "
        f"robot starts perpendicular to the line to the goal). Within 3 grid steps of "
        f"psi0 = +-pi/2 the median peak speed is {ratio:.3g} times that elsewhere. The smallest, "
        f"{a.peak_v[k, m]:.4g} r0/tf, is at psi0 = {a.psi0[k]:.4f}, "
        f"alpha0 = {a.alpha0[m]:.4f} "
        f"(the straight runs, psi0 = 0 or -pi with alpha0 = 0, peak at B 4^-beta).",
        f"- **Peak turn rate**: largest {np.nanmax(a.peak_omega):.4g} 1/tf. "
        f"**Peak acceleration**: {acc}.",
        f"- **Path length** from {np.nanmin(a.path_length):.4g} r0 (straight) to "
        f"{np.nanmax(a.path_length):.4g} r0.",
        (
            f"- **The singular set b1 = 0 is never reached after t = 0**: none of the "
            f"{a.cusps.size} runs touches it (cusps). "
            if n_touch == 0
            else f"- **The singular set b1 = 0 is reached after t = 0 by {n_touch} of the "
            f"{a.cusps.size} runs** (cusps: v changes sign there). "
        )
        + f"Along the runs from regular starts (psi0 != +-pi/2) |b1| stays above "
        f"{np.nanmin(a.min_abs_b1[regular]):.3g}; the lines psi0 = +-pi/2 start at b1 = 0 "
        "(d psi/ds = tan psi + alpha0 e^s pushes psi away from +-pi/2 when the singular set "
        "repels).",
        f"- **Across alpha0 = +-pi** the law is discontinuous: the total heading turn "
        f"theta_f - theta0 jumps by a median {np.median(jump):.4f} rad (2 pi = 6.2832) "
        "between alpha0 = -pi and alpha0 = pi - step: the two sides turn opposite ways round. "
        "alpha0 = +-pi itself is taken as -pi.",
        "",
        "Arrays in `atlas.npz` are indexed `[i_psi0, j_alpha0]`.",
    ]
    return "\n".join(lines) + "\n"
