"""A start on the goal position (or within the declared noise of it): a turn on the spot.

Found by a new user: under declared noise the position error's direction was read as the
design's, so the law planned a loop of the noise's size whose turns the sanity cap then held
back (0 m/s allowed: the robot never turned), or turned the wrong way.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tbgcontrol import TBGRobotController, simulate

RATE = 50.0


@pytest.mark.parametrize("heading", [0.1, 1.0, 3.0, -3.1])
@pytest.mark.parametrize("noise", [(1e-6, 0.0), (1e-3, 1e-3), (1e-2, math.radians(1.0))])
def test_a_turn_on_the_spot_under_noise_arrives(heading: float, noise) -> None:  # type: ignore[no-untyped-def]
    sxy, sth = noise
    for seed in (1, 2, 3):
        loop = TBGRobotController(tf=5.0, beta=0.75, noise=noise)
        res = simulate(loop, (0.0, 0.0, heading), rate=RATE, noise=noise, seed=seed)
        pos, head = res.pose_error()
        assert pos <= 3.0 * sxy + 1e-9  # the worst case: 3 sigma
        assert head <= 3.0 * sth + 1e-6
        u = np.asarray(res.u)
        assert np.isfinite(u).all()
        # it turned (the heading error came down from |heading|), at the design's pace
        assert np.abs(u[:, 1]).max() > abs(heading) / 5.0


def test_a_start_within_the_noise_of_the_goal_is_a_turn_on_the_spot() -> None:
    noise = (1e-3, 1e-3)
    for start in [(0.001, 0.0, 1.0), (0.002, -0.001, 0.5)]:  # closer than 3 sigma_xy
        loop = TBGRobotController(tf=5.0, beta=0.75, noise=noise)
        res = simulate(loop, start, rate=RATE, noise=noise, seed=4)
        assert loop.r0 == 0.0 and loop.alpha0 == pytest.approx(start[2])
        pos, head = res.pose_error()
        assert pos <= 3e-3 and head <= 3e-3
    # without declared noise: a turn on the spot within spot_radius (5 mm by default),
    # which leaves the position error as it was (no maneuver of that size); with
    # spot_radius=0 law (19) designs it as it is, and it arrives exactly
    loop = TBGRobotController(tf=5.0, beta=0.75)
    res = simulate(loop, (0.001, 0.0, 1.0), rate=RATE)
    assert loop.r0 == 0.0 and loop.alpha0 == pytest.approx(1.0)
    pos, head = res.pose_error()
    assert pos <= 0.001 + 1e-9 and head < 1e-9
    loop = TBGRobotController(tf=5.0, beta=0.75, spot_radius=0.0)
    res = simulate(loop, (0.001, 0.0, 1.0), rate=RATE)
    assert loop.r0 == pytest.approx(0.001)
    pos, head = res.pose_error()
    assert pos < 1e-9 and head < 1e-9
    loop = TBGRobotController(tf=5.0, beta=0.75)
    res = simulate(loop, (0.006, 0.0, 1.0), rate=RATE)  # beyond it: designed as it is
    assert loop.r0 == pytest.approx(0.006) and max(res.pose_error()) < 1e-9


def test_fewer_than_two_samples_over_tf_warn_and_two_arrive() -> None:
    import warnings

    from tbgcontrol import TBGController, TBGWarning

    with pytest.warns(TBGWarning, match="samples over tf"):
        res = simulate(TBGController(tf=2.0, beta=0.75), (4.0, -1.0, 2.0), rate=0.5)
    assert res.pose_error()[1] > 1.0  # one arc: the position, not the heading
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = simulate(TBGController(tf=2.0, beta=0.75), (4.0, -1.0, 2.0), rate=1.0)
    pos, head = res.pose_error()
    assert pos < 1e-9 and head < 1e-9
