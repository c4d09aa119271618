"""Shared test helpers and hypothesis strategies."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import settings
from hypothesis import strategies as st

settings.register_profile("default", deadline=None, max_examples=12, derandomize=True)
settings.load_profile("default")

finite = dict(allow_nan=False, allow_infinity=False)
angles = st.floats(-math.pi, math.pi, **finite)
tfs = st.floats(0.05, 20.0, **finite)
betas = st.floats(0.1, 0.9, **finite)


@st.composite
def starts(draw: st.DrawFn, r_min: float = 0.05, r_max: float = 50.0, b1_min: float = 1e-3):
    """A goal-frame start with r in [r_min, r_max] and |b1| >= b1_min."""
    r = draw(st.floats(r_min, r_max, **finite))
    phi = draw(angles)
    psi = draw(angles.filter(lambda p: abs(math.cos(p)) >= b1_min))
    return np.array([r * math.cos(phi), r * math.sin(phi), phi + psi])


goals = st.tuples(st.floats(-20, 20, **finite), st.floats(-20, 20, **finite), angles).map(np.array)
