"""The robot loop's compiled sampled-data solve is the interpreted one, compiled.

The robot loop's tick (:mod:`tbgcontrol.robot._tick`) compiles ``law_step`` and
``final_arc`` from their own source with numba (extra ``fast``), with the rest of the tick.
These tests check, on random and on edge inputs, that the compiled functions give what the
Python source gives (the same IEEE operations: equal to a few ulps, the same status), that
``math.fmod`` taught to numba is C's ``fmod``, and that without numba the Python functions
are used unchanged.
"""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tbgcontrol import _jit
from tbgcontrol.geometry import wrap
from tbgcontrol.robot import _tick
from tbgcontrol.robot import sampled_law as sl

numba = pytest.importorskip("numba", reason="the compiled path needs numba (extra fast)")

FAMILY = _jit.compile_family(_tick.FAMILY)
STEP, FINAL = FAMILY["law_step"], FAMILY["final_arc"]


def _close(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= 1e-12 * max(1.0, abs(a), abs(b))


def test_compiled_functions_are_compiled() -> None:
    assert hasattr(STEP, "py_func") and hasattr(FINAL, "py_func")
    assert STEP.py_func.__code__ is sl.law_step.__code__  # the same source, not a copy
    assert FINAL.py_func.__code__ is sl.final_arc.__code__
    assert _jit.compile_family(_tick.FAMILY) is FAMILY  # compiled once per process


coord = st.floats(-20.0, 20.0, allow_nan=False)
ang = st.floats(-10.0, 10.0, allow_nan=False)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    x=coord,
    y=coord,
    th=ang,
    ad=st.floats(-math.pi, math.pi),
    ds=st.floats(-3.0, -1e-14),
    last=st.booleans(),
    h=st.floats(1e-3, 0.5),
    want=st.sampled_from([1.0, -1.0]),
)
def test_law_step_compiled_equals_interpreted(
    x: float, y: float, th: float, ad: float, ds: float, last: bool, h: float, want: float
) -> None:
    rho1 = math.expm1(ds)
    rho = 1.0 + rho1
    got = STEP(x, y, th, ad, rho, rho1, last, h, want)
    ref = sl.law_step(x, y, th, ad, rho, rho1, last, h, want)
    assert got[2] == ref[2]
    assert _close(got[0], ref[0]) and _close(got[1], ref[1]), (got, ref)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(x=coord, y=coord, th=ang, h=st.floats(1e-3, 1.0))
def test_final_arc_compiled_equals_interpreted(x: float, y: float, th: float, h: float) -> None:
    got, ref = FINAL(x, y, th, h), sl.final_arc(x, y, th, h)
    assert _close(got[0], ref[0]) and _close(got[1], ref[1])


@pytest.mark.parametrize(
    "args",
    [
        (0.0, 0.0, 0.3, 0.1, 0.9, -0.1, False, 0.02, 1.0),  # at the goal: turn only
        (-1.0, 0.0, math.pi / 2, 0.0, 0.99, -0.01, False, 0.02, -1.0),  # b1 = 0
        (0.0, 2.0, 0.0, -math.pi, 1.0 - 1e-12, -1e-12, False, 0.02, 1.0),  # alpha0 = -pi
        (-2.0, 1.0, 0.3, 0.2, 0.5, -0.5, True, 0.02, 1.0),  # last but one: aim alpha = 0
        (1e-9, -1e-9, 2.0, 1.0, 0.999, -0.001, False, 0.02, 1.0),
    ],
)
def test_edge_cases_agree(args: tuple[float, ...]) -> None:
    got, ref = STEP(*args), sl.law_step(*args)
    assert got[2] == ref[2] and _close(got[0], ref[0]) and _close(got[1], ref[1])


@settings(max_examples=200, deadline=None, derandomize=True)
@given(a=st.floats(-1e300, 1e300, allow_nan=False))
def test_numba_fmod_is_c_fmod_and_wrap_matches(a: float) -> None:
    wrap_c = _jit.compile_family([wrap])["wrap"]
    assert wrap_c(a) == wrap(a)


def test_without_numba_the_python_functions_are_used() -> None:
    code = (
        "import os; os.environ['TBGCONTROL_NO_JIT'] = '1'\n"
        "import sys\n"
        "from tbgcontrol._jit import compile_family\n"
        "from tbgcontrol.robot import _tick, sampled_law as sl\n"
        "fam = compile_family(_tick.FAMILY)\n"
        "assert fam['law_step'] is sl.law_step and fam['tick'] is _tick.tick\n"
        "assert 'numba' not in sys.modules, 'numba imported'\n"
        "from tbgcontrol import TBGRobotController\n"
        "c = TBGRobotController(2.0, 0.75); c.start(0.0, (1.0, 1.0, 0.0))\n"
        "v, w = c.sample_command(0.0, (1.0, 1.0, 0.0), 0.02)\n"
        "assert 'numba' not in sys.modules and type(v) is float\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
