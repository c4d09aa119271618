"""Drive from (4 m, -1 m, 2 rad) to the goal (1 m, 2 m, 0.5 rad) in exactly 2 s.

Run: python examples/quickstart.py [OUTPUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from tbgcontrol import TBGController, TimeBaseGenerator, simulate


def main(out: Path) -> None:
    tbg = TimeBaseGenerator(tf=2.0, beta=0.75)
    ctrl = TBGController(tbg, goal=(1.0, 2.0, 0.5))
    run = simulate(ctrl, start=(4.0, -1.0, 2.0))
    pos, head = run.pose_error()
    print(f"at t = {run.t[-1]:g} s: position error {pos:.2e} m, heading error {head:.2e} rad")
    print(f"peak |v| = {abs(run.v).max():.3f} m/s, peak |omega| = {abs(run.omega).max():.3f} rad/s")
    run.to_csv(out / "quickstart.csv")
    run.plot(out / "quickstart.png")
    print(f"wrote {out / 'quickstart.csv'} and {out / 'quickstart.png'}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("."))
