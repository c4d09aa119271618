"""`tbg compare`: consistent tables and figures."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from tbgcontrol.analysis.compare import compare
from tbgcontrol.analysis.metrics import settle_time, sign_changes
from tbgcontrol.analysis.startsets import load_starts, paper_starts, standard_starts
from tbgcontrol.cli import main


def test_start_sets(tmp_path: Path) -> None:
    s = standard_starts()
    assert s.shape == (64, 3)
    np.testing.assert_allclose(np.hypot(s[:, 0], s[:, 1]), 10.0)
    assert (s[:, 1] == 0.0).sum() == 16  # exactly on the x axis: b1 = 0 at theta = +-pi/2
    p = paper_starts()
    assert p.shape == (16, 3)
    f = tmp_path / "s.csv"
    f.write_text("x,y,theta\n1,2,0.5\n-3,0,1\n")
    np.testing.assert_array_equal(load_starts(str(f)), [[1, 2, 0.5], [-3, 0, 1]])
    f.write_text("x,y,theta\n1,nan,0.5\n")
    with pytest.raises(ValueError, match="nan"):
        load_starts(str(f))


def test_metric_helpers() -> None:
    assert sign_changes(np.array([0.0, 1.0, 2.0, -1.0, -2.0, 0.0, 3.0])) == 2
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert settle_time(t, np.array([1.0, 1.0, -1.0, -1.0])) == 1.5
    assert settle_time(t, np.array([-1.0, -1.0, -1.0, -1.0])) == 0.0
    assert settle_time(t, np.array([-1.0, 1.0, -1.0, 1.0])) == math.inf


@pytest.mark.slow  # (4-6 s: the default run stays under 3 minutes with a cold numba cache)
def test_compare_tables_are_consistent(tmp_path: Path) -> None:
    starts = standard_starts()[::9]
    res = compare(starts, tf=1.5, beta=0.75, horizon=8.0, workers=1)
    assert len(res.rows) == 5 * len(starts)
    tbg = [r for r in res.rows if r["controller"] == "tbg"]
    for r in tbg:  # the TBG rows arrive at tf, never later, with no cusps
        assert -0.05 < r["arrival_minus_tf"] <= 1e-9
        assert r["cusps"] == 0
        assert r["pos_err"] < 1e-8 * 10
        assert r["t_1pct"] < 1.5
    canudas = [r for r in res.rows if r["controller"] == "canudas"]
    assert all(r["t_1pct"] > 1.5 for r in canudas)
    summ = {row["controller"]: row for row in res.summary()}
    assert summ["tbg"]["t_1pct_worst"] == max(r["t_1pct"] for r in tbg)
    assert summ["tbg"]["peak_v_median"] == float(np.median([r["peak_v"] for r in tbg]))


@pytest.mark.slow
def test_fair_peak_speed(tmp_path: Path) -> None:
    res = compare(
        standard_starts()[::16],
        controllers=("tbg", "canudas", "polar"),
        horizon=30.0,
        peak_speed=4.0,
        workers=1,
    )
    for r in res.rows:
        assert r["peak_v"] == pytest.approx(4.0, rel=2e-2), r
        assert r["scaling"] != "as given"
    for r in res.rows:
        if r["controller"] == "tbg":
            assert r["tf"] == pytest.approx(2.0 / r["scale"])


def test_cli_compare(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "s.csv"
    f.write_text("x,y,theta\n5,5,1.5707963267948966\n-4,1,0\n")
    out = tmp_path / "cmp"
    argv = ["compare", "--set", str(f), "--horizon", "6", "--workers", "1", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr()
    assert "| tbg |" in text.out
    assert text.err == ""  # no progress bar: stderr is not a terminal (issue #13)
    for name in ("runs.csv", "summary.csv", "summary.md", "paths.png", "speeds.png", "metrics.png"):
        assert (out / name).stat().st_size > 0
    with (out / "runs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 10
    assert {r["controller"] for r in rows} == {"tbg", "canudas", "aicardi", "polar", "samson"}
    assert main(["compare", "--set", "nope", "--out", str(out)]) == 2
    assert main(["compare", "--controllers", "tbg,bogus", "--out", str(out)]) == 2
    assert main(["compare", "--out", str(tmp_path / "a" / "b")]) == 2
