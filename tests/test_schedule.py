"""plan_schedule: each waypoint at its time exactly, stopped; feasibility per segment."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tbgcontrol import Limits, TBGInputError, plan, plan_schedule
from tbgcontrol.cli import main

WPS = np.array([[2.0, 1.0, 0.5], [2.0, 1.0, 2.0], [0.0, 3.0, -2.0], [0.0, 0.0, 0.0]])
TIMES = np.array([7.0, 10.0, 21.0, 32.0])
LIM = Limits(v_max=1.0, omega_max=2.0)


def _heading_err(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(np.remainder(a - b + math.pi, 2 * math.pi) - math.pi)


@pytest.mark.parametrize("rate", [None, 20.0, 7.0])
def test_waypoints_reached_exactly_at_their_times_and_stopped(rate: float | None) -> None:
    s = plan_schedule((0.0, 0.0, 0.0), WPS, TIMES, 0.75, limits=LIM)
    assert s.feasible
    tab = s.run(rate=rate)
    t = tab[:, 0]
    assert np.all(np.diff(t) > 0)
    assert np.abs(np.diff(tab[:, 3])).max() < 1.0  # theta continuous, no 2 pi jumps
    for tk, wp in zip(TIMES, WPS, strict=True):
        (rows,) = np.nonzero(t == tk)  # the time itself, not a rounding of it
        assert rows.size == 1
        row = tab[rows[0]]
        assert math.hypot(row[1] - wp[0], row[2] - wp[1]) < 1e-9
        assert _heading_err(row[3], wp[2]) < 1e-6
        assert row[4] == 0.0 and row[5] == 0.0  # at rest at the waypoint (law (19): xi' = 0)
    # never at the waypoint before its time: the distance to the next waypoint is > 0 until then
    for k, (tk, wp) in enumerate(zip(TIMES, WPS, strict=True)):
        t_prev = 0.0 if k == 0 else TIMES[k - 1]
        inside = (t > t_prev) & (t < tk)
        d = np.hypot(tab[inside, 1] - wp[0], tab[inside, 2] - wp[1])
        moved = not np.allclose(WPS[k - 1, :2] if k else [0, 0], wp[:2])
        if moved:
            assert np.all(d > 0)


def test_segment_feasibility_and_earliest_times_propagate() -> None:
    times = np.array([2.0, 2.5, 3.0, 40.0])
    s = plan_schedule((0.0, 0.0, 0.0), WPS, times, 0.75, limits=LIM)
    froms = np.vstack([[0.0, 0.0, 0.0], WPS[:-1]])
    ref = [plan(a, b, 0.75, v_max=1.0, omega_max=2.0).tf for a, b in zip(froms, WPS, strict=True)]
    np.testing.assert_allclose(s.tf_min, ref, rtol=1e-9)
    # the propagation, computed here on its own
    early, t_prev = [], 0.0
    for tk, m in zip(times, ref, strict=True):
        t_prev = max(tk, t_prev + m)
        early.append(t_prev)
    np.testing.assert_allclose(s.earliest, early, rtol=1e-12)
    assert not s.feasible and not s.stretched
    assert s.earliest[-1] == 40.0  # a late middle does not delay a waypoint with room to spare
    st = plan_schedule((0.0, 0.0, 0.0), WPS, times, 0.75, limits=LIM, stretch=True)
    assert st.stretched
    np.testing.assert_allclose(st.times, early)
    tab = st.run(dt=0.01)
    assert np.abs(tab[:, 4]).max() <= 1.0 * (1 + 1e-6)
    assert np.abs(tab[:, 5]).max() <= 2.0 * (1 + 1e-6)


def test_bad_schedules() -> None:
    with pytest.raises(TBGInputError, match="increase"):
        plan_schedule((0, 0, 0), WPS[:2], [3.0, 3.0], 0.75)
    with pytest.raises(TBGInputError, match="increase"):
        plan_schedule((0, 0, 0), WPS[:1], [-1.0], 0.75)
    with pytest.raises(TBGInputError, match="2 waypoints but 1 times"):
        plan_schedule((0, 0, 0), WPS[:2], [3.0], 0.75)
    with pytest.raises(TBGInputError, match="stop=False"):
        plan_schedule((0, 0, 0), WPS[:1], [3.0], 0.75, stop=False)


def _waypoints(path, rows) -> None:  # type: ignore[no-untyped-def]
    path.write_text("t,x,y,theta\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")


def test_cli_schedule(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    rows = [[t, *w] for t, w in zip(TIMES, WPS, strict=True)]
    _waypoints(tmp_path / "w.csv", rows)
    out = tmp_path / "s.csv"
    argv = ["schedule", "--start", "0", "0", "0", "--waypoints", str(tmp_path / "w.csv")]
    argv += ["--beta", "0.75", "--v-max", "1", "--w-max", "2", "--rate", "10", "--out", str(out)]
    assert main(argv) == 0
    tab = np.genfromtxt(out, delimiter=",", names=True)
    assert tab.dtype.names == ("t", "x", "y", "theta", "v", "omega")
    for tk, wp in zip(TIMES, WPS, strict=True):
        (k,) = np.nonzero(tab["t"] == tk)
        assert math.hypot(tab["x"][k[0]] - wp[0], tab["y"][k[0]] - wp[1]) < 1e-9
    # infeasible: exit 2, one line listing the earliest feasible times
    _waypoints(tmp_path / "w.csv", [[1.0, 2, 1, 0.5], [1.5, 0, 3, -2]])
    argv = ["schedule", "--start", "0", "0", "0", "--waypoints", str(tmp_path / "w.csv")]
    argv += ["--beta", "0.75", "--v-max", "1", "--out", str(tmp_path / "bad.csv")]
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "earliest feasible times" in err and err.count("\n") == 1
    assert not (tmp_path / "bad.csv").exists()
    assert main([*argv, "--stretch"]) == 0
    assert (tmp_path / "bad.csv").exists()
    _waypoints(tmp_path / "w.csv", [[1.0, 2, 1, 0.5], [0.5, 0, 3, -2]])
    assert main(argv) == 2
    assert "row 2" in capsys.readouterr().err
