"""Bad input is refused with a TBGInputError naming the argument, never a raw error or a
silent wrong answer: poses and goals, output paths, numbers given as text or bools, plans
beyond the float or time-base range, and arguments that take one pose or rows of poses."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tbgcontrol import (
    Limits,
    TBGController,
    TBGInputError,
    TimeBaseGenerator,
    from_goal_frame,
    plan,
    plan_fleet,
    polar_state,
    simulate,
    simulate_batch,
    to_goal_frame,
    wrap_angle,
)
from tbgcontrol._validate import finite_float, pose_rows, text_float
from tbgcontrol.geometry import b1_sign, reduced_start, relative_heading
from tbgcontrol.io import Outputs, atomic_write_bytes, write_csv, write_text

from .conftest import angles, finite, goals

GOAL = (1.0, -2.0, 0.5)


def _straight_tf(r0: float, beta: float, v_max: float) -> float:
    """Shortest tf of a straight run (heading along the line to the goal): its peak speed is
    r0 max|xi'| = r0 gamma 4^-beta with gamma = B(1 - beta, 1 - beta) / tf (eqs. 4-6)."""
    a = 1.0 - beta
    big_b = math.gamma(a) ** 2 / math.gamma(2.0 * a)
    return r0 * big_b * 4.0**-beta / v_max


# -- 1. poses and goals of the geometry functions -----------------------------------------
BAD_POSES = [
    ((1.0, 1.0), "shape"),
    (5.0, "shape"),
    (np.zeros((2, 4)), "shape"),
    ((math.nan, 0.0, 0.0), "finite"),
    ((0.0, math.inf, 0.0), "finite"),
    ((True, 0.0, 0.0), "bool"),
    (("1", 0.0, 0.0), "str"),
    (np.array(["1", "2", "3"]), "numbers"),
    ([(0.0, 0.0, 0.0), (1.0, 2.0)], "numeric"),
]


@pytest.mark.parametrize(("bad", "said"), BAD_POSES)
@pytest.mark.parametrize(
    "call",
    [
        lambda p: to_goal_frame(p, GOAL),
        lambda p: from_goal_frame(p, GOAL),
        polar_state,
        reduced_start,
        relative_heading,
    ],
)
def test_bad_pose_is_refused_naming_pose(call: Callable[[Any], Any], bad: Any, said: str) -> None:
    with pytest.raises(TBGInputError, match=said) as info:
        call(bad)
    assert str(info.value).startswith("pose ")


@pytest.mark.parametrize(("bad", "said"), BAD_POSES)
@pytest.mark.parametrize("call", [to_goal_frame, from_goal_frame])
def test_bad_goal_is_refused_naming_goal(
    call: Callable[[Any, Any], Any], bad: Any, said: str
) -> None:
    with pytest.raises(TBGInputError, match=said) as info:
        call((3.0, 4.0, 2.0), bad)
    assert str(info.value).startswith("goal ")


def test_pose_shape_message_says_what_the_functions_take() -> None:
    with pytest.raises(TBGInputError) as info:
        to_goal_frame((1.0, 1.0), (0.0, 0.0, 0.0))
    assert "(..., 3)" in str(info.value) and "(N, 3)" not in str(info.value)


def test_pose_and_goal_shapes_that_do_not_broadcast_name_both() -> None:
    with pytest.raises(TBGInputError, match=r"pose \(shape \(4, 3\)\) and goal \(shape \(5, 3\)\)"):
        to_goal_frame(np.zeros((4, 3)), np.zeros((5, 3)))


def test_frame_change_that_overflows_is_refused() -> None:
    with pytest.raises(TBGInputError, match="too far"):
        to_goal_frame((1e308, 0.0, 0.0), (-1e308, 0.0, 0.0))


@given(
    p=st.lists(st.tuples(st.floats(-50, 50, **finite), st.floats(-50, 50, **finite), angles),
               min_size=1, max_size=4),
    g=st.lists(goals, min_size=1, max_size=4),
)  # fmt: skip
def test_goals_broadcast_like_one_goal_per_pose(p: list[tuple[float, ...]], g: list[Any]) -> None:
    """Goals (N, 3) against poses (N, 3): row i is pose i in the frame of goal i; each goal is
    (0, 0, 0) in its own frame; and from_goal_frame undoes to_goal_frame."""
    n = min(len(p), len(g))
    pp, gg = np.array(p[:n]), np.array(g[:n])
    q = to_goal_frame(pp, gg)
    assert q.shape == (n, 3)
    for i in range(n):
        np.testing.assert_array_equal(q[i], to_goal_frame(pp[i], gg[i]))
    np.testing.assert_allclose(to_goal_frame(gg, gg), 0.0, atol=1e-12)
    np.testing.assert_allclose(from_goal_frame(q, gg), pp, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("bad", [math.nan, math.inf, "1", True, [0.5, None]])
@pytest.mark.parametrize(("call", "name"), [(wrap_angle, "angle"), (b1_sign, "b1")])
def test_wrap_angle_and_b1_sign_refuse_what_is_not_a_finite_number(
    call: Callable[[Any], Any], name: str, bad: Any
) -> None:
    with pytest.raises(TBGInputError, match=f"^{name} "):
        call(bad)


# -- 2. output paths that are folders -----------------------------------------------------
@pytest.mark.parametrize(
    "write",
    [
        lambda run, p: run.to_csv(p),
        lambda run, p: run.to_json(p),
        lambda run, p: write_text(p, "x\n"),
        lambda run, p: write_csv(p, ("a",), [[1.0]]),
        lambda run, p: atomic_write_bytes(p, b"x"),
        lambda run, p: Outputs().file(p),
    ],
)
def test_writing_a_file_over_a_folder_is_refused_naming_it(
    tmp_path: Path, write: Callable[[Any, Path], Any]
) -> None:
    run = simulate(TBGController(tf=1.0, beta=0.75), (3.0, 4.0, 2.0), dt=0.25)
    folder = tmp_path / "dd"
    folder.mkdir()
    with pytest.raises(TBGInputError, match="is a folder") as info:
        write(run, folder)
    assert str(folder) in str(info.value)
    assert list(folder.iterdir()) == [] and sorted(tmp_path.iterdir()) == [folder]


def test_writing_into_a_missing_folder_or_to_a_non_path_is_refused(tmp_path: Path) -> None:
    with pytest.raises(TBGInputError, match="does not exist"):
        write_text(tmp_path / "no" / "f.txt", "x")
    with pytest.raises(TBGInputError, match="path must be"):
        write_text(5, "x")  # type: ignore[arg-type]
    (tmp_path / "f").write_text("")
    with pytest.raises(TBGInputError, match="is a file"):
        Outputs().folder(tmp_path / "f")


# -- 3. numbers given as text or bools ----------------------------------------------------
def _tb() -> TimeBaseGenerator:
    return TimeBaseGenerator(2.0, 0.75)


def _run(**kw: Any) -> Any:
    return simulate(TBGController(tf=1.0, beta=0.75), (3.0, 4.0, 2.0), **kw)


TEXT_CALLS: list[tuple[Callable[[], Any], str]] = [
    (lambda: TimeBaseGenerator("2", 0.75), "tf"),
    (lambda: TimeBaseGenerator(2, "0.75"), "beta"),
    (lambda: TimeBaseGenerator(b"2", 0.75), "tf"),
    (lambda: TimeBaseGenerator(True, 0.75), "tf"),
    (lambda: _tb().xi("1"), "t"),
    (lambda: _tb().xi(["0.5", 1.0]), "t"),
    (lambda: _tb().gain("1"), "t"),
    (lambda: _tb().xi_ddot(True), "t"),
    (lambda: _tb().time_at("0.5"), "xi"),
    (lambda: plan((4.0, -1.0, 2.0), beta=0.75, v_max="1"), "v_max"),
    (lambda: plan((4.0, -1.0, 2.0), beta="0.75", v_max=1.0), "beta"),
    (lambda: plan(("4", -1.0, 2.0), beta=0.75, v_max=1.0), "start"),
    (lambda: Limits(v_max="1"), "v_max"),
    (lambda: TBGController(tf=1.0, beta=0.75, goal=(True, 0.0, 0.0)), "goal"),
    (lambda: TBGController(tf=1.0, beta=0.75, goal=("1", 0.0, 0.0)), "goal"),
    (lambda: _run(t_end="1"), "t_end"),
    (lambda: _run(t_eval=["0.5"]), "t_eval"),
    (lambda: _run(rate="50"), "rate"),
    (lambda: _run(rate=50.0, push=("0.1", 0, 0, 0)), "push"),
    (lambda: _run(rate=50.0, disturbance=("0.1", 0)), "disturbance"),
    (lambda: _run(rate=50.0, noise=("0.01", 0.01)), "sigma_xy"),
    (
        lambda: plan_fleet([(4, -1, 2)], [(0, 0, 0)], 0.75, limits=Limits(v_max=1.0), t_arrive="5"),
        "t_arrive",
    ),
]


@pytest.mark.parametrize(("call", "name"), TEXT_CALLS)
def test_text_and_bools_are_not_numbers(call: Callable[[], Any], name: str) -> None:
    with pytest.raises(TBGInputError) as info:
        call()
    assert str(info.value).startswith(f"{name} "), info.value


@pytest.mark.parametrize(
    ("t", "pose"), [("0.3", (4.0, -1.0, 2.0)), (0.3, (True, -1.0, 2.0)), (0.3, ("4", -1.0, 2.0))]
)
def test_a_controller_call_refuses_text_and_bools(t: Any, pose: Any) -> None:
    with pytest.raises(TBGInputError):
        TBGController(tf=1.0, beta=0.75)(t, pose)


@given(x=st.floats(**finite))
def test_text_is_converted_only_where_it_is_read(x: float) -> None:
    """repr round-trips a float, so text_float(repr(x)) is x; finite_float refuses the text."""
    assert text_float(repr(x), "cell") == x
    assert text_float(f" {x!r} ", "cell") == x
    with pytest.raises(TBGInputError, match=r"^cell must be a number"):
        finite_float(repr(x), "cell")


@pytest.mark.parametrize("bad", ["abc", "", "nan", "inf", "1e999"])
def test_text_float_refuses_what_is_not_a_finite_number(bad: str) -> None:
    with pytest.raises(TBGInputError, match=r"^--set 'f\.csv', line 3:"):
        text_float(bad, "--set 'f.csv', line 3:")


@pytest.mark.parametrize("bad", [np.array([2.0]), np.array(True), 10**400, 1j])
def test_finite_float_refuses_arrays_bools_and_out_of_range_ints(bad: Any) -> None:
    with pytest.raises(TBGInputError, match=r"^x must be"):
        finite_float(bad, "x")


# -- 4. plans beyond the float range or the time base's tf --------------------------------
@pytest.mark.parametrize("far", [1e308, 1e200, 1e154])
def test_plan_too_far_is_refused_without_a_false_reason(far: float) -> None:
    """No RuntimeWarning (warnings are errors here) and not the b1 = 0 message: the start is
    straight (b1 = 1), and its tf is beyond the 1e9 s a time base accepts."""
    with pytest.raises(TBGInputError) as info:
        plan((0.0, 0.0, 0.0), goal=(far, 0.0, 0.0), beta=0.75, v_max=2.0)
    said = str(info.value)
    assert "b1 = 0" not in said and "< 1/2" not in said
    assert "m apart" in said and ("1e+09 s" in said or "overflow" in said)


@given(log_tf=st.floats(6.0, 12.0, **finite), beta=st.floats(0.3, 0.9, **finite))
def test_plan_accepts_tf_up_to_the_time_base_limit(log_tf: float, beta: float) -> None:
    """A straight start planned for a given tf: accepted (and exact) below 1e9 s, refused
    above, away from the boundary by the planner's peak accuracy."""
    tf = 10.0**log_tf
    r0 = tf * 1.0 / _straight_tf(1.0, beta, 1.0)  # the distance whose shortest tf is tf
    if abs(math.log10(tf) - 9.0) < 1e-3:
        return
    if tf < 1e9:
        got = plan((r0, 0.0, 0.0), beta=beta, v_max=1.0)
        assert got.tf == pytest.approx(tf, rel=1e-4)
        TimeBaseGenerator(got.tf, beta)  # the plan is usable
    else:
        with pytest.raises(TBGInputError, match=r"1e\+09 s"):
            plan((r0, 0.0, 0.0), beta=beta, v_max=1.0)


# -- 5. one pose or rows of poses ---------------------------------------------------------
def test_pose_rows_takes_one_pose_or_rows_and_refuses_more_dimensions() -> None:
    np.testing.assert_array_equal(pose_rows((1.0, 2.0, 3.0), "starts"), [[1.0, 2.0, 3.0]])
    rows = np.arange(12.0).reshape(4, 3)
    np.testing.assert_array_equal(pose_rows(rows, "starts"), rows)
    with pytest.raises(TBGInputError, match=r"^starts .*\(N, 3\), got shape \(2, 4, 3\)"):
        pose_rows(np.ones((2, 4, 3)), "starts")


def test_simulate_batch_refuses_starts_of_more_than_two_dimensions() -> None:
    with pytest.raises(TBGInputError, match=r"^starts "):
        simulate_batch(np.ones((2, 4, 3)), tf=1.0, beta=0.75)


# -- 6. plan takes one start --------------------------------------------------------------
def test_plan_of_several_starts_says_to_call_it_per_start() -> None:
    with pytest.raises(TBGInputError, match=r"^start must be one pose.*once per start"):
        plan([(4.0, -1.0, 2.0), (1.0, 1.0, 1.0)], beta=0.75, v_max=1.0)


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"beta": "0.75"}, "beta"),
        ({"beta": True}, "beta"),
        ({"beta": [0.7, 0.8, 0.9]}, "beta"),
        ({"beta": 0.75, "radius": "0.3"}, "radius"),
        ({"beta": 0.75, "radius": -0.1}, "radius"),
    ],
)
def test_plan_fleet_refuses_text_bools_and_wrong_counts(kw: dict[str, Any], name: str) -> None:
    from tbgcontrol import plan_fleet

    starts = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    goals = np.array([[2.0, 0.0, 0.0], [3.0, 1.0, 0.0]])
    with pytest.raises(TBGInputError, match=rf"^{name}"):
        plan_fleet(starts, goals, t_arrive=5.0, **kw)


@pytest.mark.parametrize(
    ("v", "omega", "name"),
    [("1", 0.5, "v"), (1.0, True, "omega"), (np.ones(3), np.ones(2), "v"), (math.nan, 0.0, "v")],
)
def test_unicycle_rates_refuses_text_bools_and_shapes(v: Any, omega: Any, name: str) -> None:
    from tbgcontrol import unicycle_rates

    with pytest.raises(TBGInputError, match=rf"^{name}"):
        unicycle_rates(np.zeros((3, 3)), v, omega)


def test_unicycle_rates_are_eq_1() -> None:
    from tbgcontrol import unicycle_rates

    p = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, math.pi / 2], [0.0, 0.0, math.pi]])
    out = unicycle_rates(p, np.array([1.0, 2.0, 3.0]), 0.5)
    np.testing.assert_allclose(out, [[1, 0, 0.5], [0, 2, 0.5], [-3, 0, 0.5]], atol=1e-15)
