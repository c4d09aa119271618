"""`tbg reproduce` writes every figure and its checks, and they pass; `tbg animate` writes GIFs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from PIL import Image

from tbgcontrol.cli import main
from tbgcontrol.paper.reproduce import Check, reproduce


def test_reproduce_fast_writes_everything_and_passes(tmp_path: Path) -> None:
    out = tmp_path / "rep"
    checks = reproduce(out, fast=True)
    assert checks
    failed = [c for c in checks if not c.passed]
    assert not failed, failed
    for n in ("fig3", "fig4", "fig7", "fig8", "fig9", "fig11"):
        for ext in ("png", "svg", "csv"):
            assert (out / f"{n}.{ext}").stat().st_size > 0
        assert (out / f"{n}.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "fig5.png").exists()
    doc = json.loads((out / "checks.json").read_text())
    assert len(doc) == len(checks)
    assert all(d["passed"] for d in doc)
    assert {d["figure"] for d in doc} == {"fig3", "fig4", "fig7", "fig8", "fig9", "fig11"}
    assert "| figure | claim |" in (out / "checks.md").read_text()
    # the paper's claims are all there
    claims = " ".join(c.claim for c in checks)
    for needle in ("min xi_dot", "x0 xi(t)", "switches", "dist to (0, R0)", "b2", "1% of r0"):
        assert needle in claims


def test_check_verdicts() -> None:
    assert Check("f", "c", 1e-9, 1e-8).passed
    assert not Check("f", "c", 1e-7, 1e-8).passed
    assert not Check("f", "c", float("nan"), 1.0).passed
    assert Check("f", "c", float("inf"), 1.0, ">").passed is False
    assert Check("f", "c", 3.0, 1.0, ">").passed


def test_cli_reproduce_subset(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--fast", "--figure", "fig7"]) == 0
    table = (tmp_path / "r" / "checks.md").read_text()
    assert "| fig7 |" in table
    n = table.count("| pass |")
    facts = table.count("| fact |")
    assert n > 0 and facts > 0
    assert capsys.readouterr().out.splitlines() == [  # a summary, not the table (issue #13)
        f"{n} of {n} checks pass ({facts} facts that hold by construction shown apart); "
        f"the table: {tmp_path / 'r'}/checks.md"
    ]
    assert main(["reproduce", "--out", str(tmp_path / "no" / "r")]) == 2
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--figure", "fig99"]) == 2


def test_animate_run_and_figure(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gif = tmp_path / "run.gif"
    argv = [
        "animate",
        "--start",
        "3",
        "4",
        "2",
        "--tf",
        "1",
        "--beta",
        "0.75",
        "--fps",
        "5",
        "--duration",
        "1",
        "--out",
        str(gif),
    ]
    assert main(argv) == 0
    with Image.open(gif) as im:
        assert im.format == "GIF"
        assert im.n_frames == 5
    gif2 = tmp_path / "fig11.gif"
    assert (
        main(["animate", "--figure", "11", "--fps", "4", "--duration", "1", "--out", str(gif2)])
        == 0
    )
    with Image.open(gif2) as im:
        assert im.n_frames == 4
    assert main(["animate", "--figure", "8", "--start", "1", "2", "3", "--out", str(gif)]) == 2
    assert (
        main(
            [
                "animate",
                "--start",
                "1",
                "2",
                "3",
                "--tf",
                "1",
                "--beta",
                "0.5",
                "--out",
                str(tmp_path / "x.mp4"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "Traceback" not in err


@pytest.mark.slow
def test_reproduce_full_passes(tmp_path: Path) -> None:
    checks = reproduce(tmp_path / "full")
    assert all(c.passed for c in checks), [c for c in checks if not c.passed]
