"""Why the TBG law needs a terminal phase under pose noise, in one figure.

50 Hz, tf = 5 s, pose noise sigma_xy = 1 mm and sigma_theta = 0.5 deg. Left: the turn rate
commanded by law (19) held over each sample and fed raw measurements (its gain xi'/xi grows
without bound, and so do the commands), and by the sampled-data law of TBGRobotController with
the noise declared (``noise=``), whose terminal phase adapts to it. Right: final errors over
200 seeds, in units of sigma.

Run: python examples/noise.py [OUTPUT_DIR [SEEDS]]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from tbgcontrol import TBGController, TBGRobotController, simulate, wrap_angle
from tbgcontrol.viz.plotting import save_figure

SIGMA = (1e-3, math.radians(0.5))
START, TF, RATE = (-1.0, 1.0, 0.0), 5.0, 50.0


def main(out: Path, seeds: int = 200) -> None:
    clean = simulate(TBGRobotController(TF, 0.75), START, rate=RATE)
    held = TBGController(tf=TF, beta=0.75)  # law (19) held: its gain xi'/xi amplifies noise
    raw = simulate(held, START, rate=RATE, sampled_law="naive", noise=SIGMA, seed=0)
    robust = simulate(
        TBGRobotController(TF, 0.75, noise=SIGMA), START, rate=RATE, noise=SIGMA, seed=0
    )
    pos, head = [], []
    for seed in range(seeds):
        run = simulate(
            TBGRobotController(TF, 0.75, noise=SIGMA), START, rate=RATE, noise=SIGMA, seed=seed
        )
        p = run.pose_goal[-1]
        pos.append(math.hypot(p[0], p[1]) / SIGMA[0])
        head.append(abs(float(wrap_angle(p[2]))) / SIGMA[1])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for run, label, style in (
        (raw, "law (19) held, raw measurements", "C3"),
        (robust, "sampled-data law with its terminal phase", "C0"),
        (clean, "no noise", "k--"),
    ):
        ax1.semilogy(run.t, np.abs(run.u[:, 1]) + 1e-6, style, label=label, lw=1.2)
    ax1.set(xlabel="t [s]", ylabel="|omega| commanded [rad/s]", title="turn rate, seed 0")
    ax1.legend()
    bins = np.linspace(0, 3, 31)
    ax2.hist(pos, bins, alpha=0.6, label=f"position / sigma_xy (median {np.median(pos):.2f})")
    ax2.hist(head, bins, alpha=0.6, label=f"heading / sigma_theta (median {np.median(head):.2f})")
    ax2.set(xlabel="final error / sigma", ylabel="runs", title=f"{seeds} seeds at tf")
    ax2.legend()
    fig.tight_layout()
    save_figure(fig, out / "noise.png", dpi=100)
    plt.close(fig)
    mp, mh = np.median(pos), np.median(head)
    print(f"median final error: position {mp:.2f} sigma, heading {mh:.2f} sigma")
    peaks = [np.abs(r.u[:, 1]).max() for r in (raw, robust, clean)]
    print("peak |omega|: raw {:.3g}, robust {:.3g}, noise-free {:.3g} rad/s".format(*peaks))
    print(f"wrote {out / 'noise.png'}")


if __name__ == "__main__":
    main(
        Path(sys.argv[1]) if len(sys.argv) > 1 else Path("."),
        int(sys.argv[2]) if len(sys.argv) > 2 else 200,
    )
