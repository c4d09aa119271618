"""Regenerate every generated figure and Markdown file under docs/, and the README's numbers.

    python docs/build.py                  # everything (a few minutes on 2 cores)
    python docs/build.py --fast --out DIR # the fast form, into DIR (what the test runs)
    python docs/build.py --only checks,atlas

Steps: ``checks`` (tbg reproduce: docs/checks.md, fig3/5/8/9/11 PNGs, the README's checks
block), ``gif`` (Fig. 8 animated), ``compare`` (docs/compare-summary.md, paths figure, the
README's comparison block), ``atlas`` (docs/atlas-beta0.75.md and its figure), ``noise``
(examples/noise.py's figure), ``benchmarks`` (python benchmarks/run.py; not in --fast).
Steps other modules add: any ``docs/build_*.py`` with ``def build(out: Path, fast: bool)``.
The README's generated blocks sit between ``<!-- NAME -->`` and ``<!-- /NAME -->`` markers.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
STEPS = ("checks", "gif", "compare", "atlas", "noise", "benchmarks")

#: The claims the README shows (substrings of the check texts), in order.
README_CLAIMS = (
    ("fig3", "tf = 1 s: min xi_dot"),
    ("fig7", "tf = 1 s: max |x - x0 xi(t)|"),
    ("fig8", "start (10, 1e-05, 1.571): Cartesian integration: position error at tf"),
    ("fig8", "start (10, 1e-05, 1.571): reduced form vs Cartesian integration: max position"),
    ("fig8", "start (10, 1e-05, 1.571): forward/backward switches of v"),
    ("fig8", "start (7.071, 7.071, 1.571): max |dist to (0, R0) - R0|"),
    ("fig8", "start (7.071, 7.071, 1.571): max |b2 R0 + 1|"),
    ("fig11", "TBG: Cartesian integration: position error at tf"),
    ("fig11", "CdW-S: r(tf) / r0"),
    ("fig11", "CdW-S: time to stay within 1%"),
)


def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the block between ``<!-- name -->`` and ``<!-- /name -->`` replaced."""
    pat = re.compile(rf"(<!-- {name} -->\n).*?(<!-- /{name} -->)", re.S)
    if not pat.search(text):
        raise SystemExit(f"README.md has no <!-- {name} --> ... <!-- /{name} --> block")
    return pat.sub(lambda m: m.group(1) + body.rstrip() + "\n" + m.group(2), text)


def checks_block(checks: list) -> str:  # type: ignore[type-arg]
    """The README's selected checks and the per-figure counts."""
    from tbgcontrol.paper.reproduce import checks_markdown

    chosen = []
    for fig, claim in README_CLAIMS:
        hit = [c for c in checks if c.figure == fig and c.claim.startswith(claim)]
        if not hit:
            raise SystemExit(f"no check {fig}: {claim!r} (README_CLAIMS is out of date)")
        chosen.append(hit[0])
    table = checks_markdown(chosen).split("\n\n")[0]
    figs: dict[str, list[int]] = {}
    for c in checks:
        if c.kind == "check":
            ok, n = figs.setdefault(c.figure, [0, 0])
            figs[c.figure] = [ok + int(c.passed), n + 1]
    counts = " · ".join(f"{f}: {ok}/{n}" for f, (ok, n) in figs.items())
    n_facts = sum(c.kind == "fact" for c in checks)
    return (
        table + f"\n\nAll checks: {counts}, and {n_facts} facts that hold by construction (shown, "
        "not counted) (the full table: [docs/checks.md](docs/checks.md))."
    )


def step_checks(out: Path, fast: bool, readme: list[str]) -> None:
    from tbgcontrol.paper.reproduce import checks_markdown, reproduce

    with tempfile.TemporaryDirectory() as tmp:
        checks = reproduce(Path(tmp) / "reproduce", fast=fast)
        for name in ("fig3", "fig5", "fig8", "fig9", "fig11"):
            shutil.copyfile(Path(tmp) / "reproduce" / f"{name}.png", out / "img" / f"{name}.png")
    (out / "checks.md").write_text(
        "# The paper's claims, measured (`tbg reproduce`)\n\n" + checks_markdown(checks),
        encoding="utf-8",
    )
    readme[0] = replace_block(readme[0], "checks", checks_block(checks))
    failed = [c for c in checks if not c.passed]
    if failed:
        raise SystemExit(f"{len(failed)} checks fail: {failed[0]}")


def step_gif(out: Path, fast: bool, readme: list[str]) -> None:
    from tbgcontrol.paper.reproduce import figure_runs
    from tbgcontrol.viz.animation import animate_runs

    runs, title = figure_runs(8)
    animate_runs(runs, out / "img" / "fig8.gif", fps=10 if fast else 20, duration=2.0, title=title)


def step_compare(out: Path, fast: bool, readme: list[str]) -> None:
    from tbgcontrol.analysis.compare import compare, summary_markdown
    from tbgcontrol.analysis.startsets import paper_starts, standard_starts

    starts = paper_starts() if fast else standard_starts()
    cmp = compare(starts=starts, horizon=5.0 if fast else 20.0, workers=1 if fast else 2)
    md = summary_markdown(cmp.summary(), None)
    (out / "compare-summary.md").write_text(md, encoding="utf-8")
    from tbgcontrol.viz.compare import write_outputs

    with tempfile.TemporaryDirectory() as tmp:
        write_outputs(cmp, Path(tmp), None)
        shutil.copyfile(Path(tmp) / "paths.png", out / "img" / "compare-paths.png")
    table = md.split("\n\n")[0] if md.startswith("|") else md.split("\n\n")[1]
    readme[0] = replace_block(readme[0], "compare", table)


def step_atlas(out: Path, fast: bool, readme: list[str]) -> None:
    from tbgcontrol import compute_atlas
    from tbgcontrol.analysis.atlas import summary_markdown
    from tbgcontrol.viz.atlas import plot_atlas
    from tbgcontrol.viz.plotting import save_figure

    atlas = compute_atlas(0.75, 64 if fast else 256)
    (out / "atlas-beta0.75.md").write_text(summary_markdown(atlas), encoding="utf-8")
    save_figure(plot_atlas(atlas), out / "img" / "atlas.png", dpi=80)


def step_noise(out: Path, fast: bool, readme: list[str]) -> None:
    spec = importlib.util.spec_from_file_location("noise_example", ROOT / "examples" / "noise.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    with tempfile.TemporaryDirectory() as tmp:
        mod.main(Path(tmp), seeds=10 if fast else 200)
        shutil.copyfile(Path(tmp) / "noise.png", out / "img" / "noise.png")


def step_benchmarks(out: Path, fast: bool, readme: list[str]) -> None:
    cmd = [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--out", str(out / "benchmarks.md")]
    subprocess.run(cmd + (["--quick"] if fast else []), check=True, stdout=subprocess.DEVNULL)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--fast", action="store_true", help="coarse settings (for the test)")
    p.add_argument("--out", default=str(DOCS), help="folder for the docs (default docs/)")
    p.add_argument("--only", help="comma-separated steps: " + ",".join(STEPS))
    args = p.parse_args(argv)
    out = Path(args.out)
    (out / "img").mkdir(parents=True, exist_ok=True)
    steps = (
        args.only.split(",")
        if args.only
        else [s for s in STEPS if not (args.fast and s == "benchmarks")]
    )
    extra = {}
    for path in sorted(DOCS.glob("build_*.py")):
        spec = importlib.util.spec_from_file_location(path.stem, path)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        extra[path.stem[len("build_") :]] = mod.build
    if not args.only:
        steps += list(extra)
    readme_path = ROOT / "README.md"
    readme = [readme_path.read_text(encoding="utf-8")]
    for step in steps:
        print(f"docs/build.py: {step}", file=sys.stderr)
        if step in extra:
            extra[step](out, args.fast)
        elif step in STEPS:
            globals()[f"step_{step}"](out, args.fast, readme)
        else:
            raise SystemExit(f"unknown step {step!r}; choose from {STEPS + tuple(extra)}")
    target = out / "README.md" if args.out != str(DOCS) else readme_path
    target.write_text(readme[0], encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
