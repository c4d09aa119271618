"""Two-wheel robots no test was tuned on, from a random sweep of the bench (masses 7-24 kg,
wheel radii 7-10 cm, tracks 0.18-0.25 m, 1-5 N m, beta 0.75 and 0.85, 20 Hz, 0-2 ticks of
latency) on which the loop failed before the bench declared the accelerations that tip a
robot (``RobotSpec.limits``), the feedback of a heavy robot waited for its wheels
(``feedback_time_used``), the speed feedback was projected on the robot's heading and a
robot far off its reference re-planned: as the names say. The issue's targets hold on
each (at tf + 2 periods and tf + 1 s within 5 mm and 0.5 deg, within 1 cm and 1 deg by tf
+ 0.1 s, safe commands, roll and pitch below 10 deg), at the arrival the controller reports
(:attr:`tf`: later for a governed run, or one that side-stepped after tf)."""

from __future__ import annotations

import warnings

import pytest

pytest.importorskip(
    "pybullet", reason="the physics extra is not installed (pip install 'tbgcontrol[physics]')"
)

from tbgcontrol import LimitWarning
from tbgcontrol.physics import Bench, diffbot
from tbgcontrol.physics.laws import bench_controller, time_budget
from tbgcontrol.physics.table import meets

# (body mass [kg], wheel radius [m], track [m], torque [N m], wheel speed limit [rad/s]),
# start, goal, tf [s], beta, rate [Hz], latency [ticks]: as the sweep drew them
CASES = {
    "7 kg on 4.9 N m motors (pitched onto its nose)": (
        (6.679560479201612, 0.08691355234101455, 0.24957850534855736, 4.928585600014987,
         39.529271676009806),
        (2.0928756646128717, -1.1415570097492733, -1.9542565719753728),
        (1.3771027533396714, -0.4045055840612557, -2.9987342549763083),
        5.198127613600976, 0.85, 20.0, 0,
    ),
    "21 kg on a 0.2 m track, 1.4 N m, from b1 = 0 (ended 39 mm and 27 deg off)": (
        (21.409101399182642, 0.08760552856339258, 0.1957428915732647, 1.4096699153573395,
         22.318979317802683),
        (2.4762258891258693, -0.0525713838126832, -1.65066513509919),
        (-0.038526773071702713, 0.14870708351204476, -1.65066513509919),
        9.22438222700224, 0.75, 20.0, 1,
    ),
    "23 kg on a 0.18 m track, 2 ticks late (ran 1.3 m away)": (
        (23.273973886644505, 0.0966933916303589, 0.1816195169757184, 3.121389359169862,
         26.9006084631379),
        (-0.5070930600529, -1.7709076461477742, 2.1380813260405853),
        (-0.5341043265813821, 0.7087978856675865, 0.9231415941813541),
        5.165169358657448, 0.85, 20.0, 2,
    ),
    "9 kg, 1 N m, 2 ticks late (ended 31 mm off)": (
        (9.250746487709606, 0.0694326474856577, 0.24803204308927673, 0.960971515615336,
         14.878633247621824),
        (2.5389244816677907, -0.015708034800533843, -2.9469292907119065),
        (-0.40934581919647384, -0.3236547805922547, 3.031101598300321),
        6.212408791291072, 0.85, 20.0, 2,
    ),
    # held aside the goal for good until the side-step after tf (``sidestep``)
    "14 kg on 0.9 N m motors reversing 0.93 m, 2 ticks late (held 20 mm aside)": (
        (13.989630808016283, 0.05787446268815498, 0.5983342377059564, 0.8836161704385048,
         20.216582197534926),
        (0.8770019794350816, -1.2394093149052519, -1.5000925995077188),
        (0.8111595269516245, -0.30971716746418654, -1.5000925995077188),
        5.2977274572979205, 0.85, 20.0, 2,
    ),
    "22 kg 0.3 m behind the goal facing away, 2 ticks late (held 7.4 mm aside)": (
        (21.90557577984286, 0.07940671822513833, 0.38234967181400914, 3.4758169719017307,
         26.924922098074695),
        (-0.13677980531662426, -0.724724467907384, 2.5643216317983044),
        (0.1146067183049837, -0.8884462310955525, -0.5772710217914887),
        5.307476413775349, 0.85, 20.0, 2,
    ),
    "11 kg on a 0.23 m track 0.3 m behind facing away, 50 Hz (held 16 mm aside)": (
        (11.211077572867135, 0.07891297731646722, 0.22512468452845122, 3.0923175067724973,
         33.57558193423742),
        (0.0843538568525048, -0.8857610692088475, 3.380315721612829),
        (0.37584607073576914, -0.8148224390738268, 0.2387230680230359),
        4.5455499731014, 0.85, 50.0, 1,
    ),
}  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_an_unseen_robot_meets_the_targets(name: str) -> None:
    (m, r, b, tau, wmax), start, goal, tf, beta, rate, lat = CASES[name]
    spec = diffbot(max_torque=tau, wheel_speed_max=wmax, mass=m, wheel_radius=r, track=b)
    ctl = bench_controller("tbg", spec, start, goal, tf, beta, rate=rate, latency=lat)
    with Bench(spec) as bench, warnings.catch_warnings():
        warnings.simplefilter("ignore", LimitWarning)  # (tf stretched to the limits)
        res = bench.run(
            ctl, start, rate, goal=goal, latency=lat,
            t_end=time_budget(spec, start, goal, tf, beta),
        )  # fmt: skip
    s = res.summary()
    assert s["tip"] < 10.0 and s["finite"] == 1.0 and s["peak_wheel"] <= wmax + 1e-9, s
    assert meets(s, spec.wheel_speed_max), s
