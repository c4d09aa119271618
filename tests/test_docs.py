"""docs/build.py regenerates the docs and the README's numbers; its fast form runs here."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_docs_build_fast_form(tmp_path: Path) -> None:
    subprocess.run(
        [
            sys.executable,
            str(ROOT / "docs" / "build.py"),
            "--fast",
            "--out",
            str(tmp_path),
            "--only",
            "checks,atlas",
        ],
        check=True,
        capture_output=True,
    )
    assert (tmp_path / "checks.md").read_text().count("| pass |") > 50
    assert (tmp_path / "img" / "fig8.png").stat().st_size > 10_000
    assert "beta = 0.75" in (tmp_path / "atlas-beta0.75.md").read_text()
    readme = (tmp_path / "README.md").read_text()
    block = readme.split("<!-- checks -->")[1].split("<!-- /checks -->")[0]
    assert "| fig8 |" in block and "**FAIL**" not in block


def test_readme_numbers_match_the_generated_docs() -> None:
    """Each check the README shows stands, with the same value, in docs/checks.md."""
    readme = (ROOT / "README.md").read_text()
    checks = (ROOT / "docs" / "checks.md").read_text()
    block = readme.split("<!-- checks -->")[1].split("<!-- /checks -->")[0]
    rows = [line for line in block.splitlines() if re.match(r"\| fig\d", line)]
    assert len(rows) >= 8
    for row in rows:
        assert row in checks, row


def test_readme_points_to_the_benchmarks_instead_of_copying_them() -> None:
    readme = (ROOT / "README.md").read_text()
    assert "runs per second" not in readme and "runs/s" not in readme


def test_readme_python_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The README's Python examples run as written (in a scratch folder), without warnings."""
    monkeypatch.chdir(tmp_path)
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "run.csv").exists() and (tmp_path / "run.png").exists()
