"""Regenerate docs/physics.md and its figures from the physics bench (needs the physics extra).

python docs/physics_table.py            # the full table (a few minutes)
python docs/physics_table.py --quick    # three runs, to docs/physics-quick.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tbgcontrol.physics.table import build

HERE = Path(__file__).resolve().parent


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--quick", action="store_true", help="the small form the tests run")
    p.add_argument("--out", type=Path, help="Markdown file (default docs/physics.md)")
    args = p.parse_args()
    md = args.out or HERE / ("physics-quick.md" if args.quick else "physics.md")
    res = build(md, md.parent / "img", quick=args.quick)
    print(f"{md}: {res['runs']} runs; TBG met every target in {res['tbg_met']}/{res['tbg_runs']}")


if __name__ == "__main__":
    main()
