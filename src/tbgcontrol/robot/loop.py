"""The TBG law for a real robot's control loop: plain floats, safe by default.

:class:`TBGRobotController` is what a loop drives: ``start(t0, pose0)`` once, then
``sample_command(t, pose, period)`` every tick. The pose is that of the **axle centre** (the
midpoint of the driven wheels' axle; for a skid steer, the centre between its axles), in
the world frame: the point whose velocity is ``v`` along the heading.

Each tick goes through four stages:

1. **Estimate.** The measurement, blended into a dead-reckoned estimate under declared
   noise (with measured odometry if given), with the effective speed and turn gains of
   the robot learned from the measured motion (:mod:`~tbgcontrol.robot.estimator`).
2. **Latency.** With ``latency=L``, the estimate is predicted ``L`` s ahead through the
   commands already sent, and the law is evaluated for the time the new command will act.
3. **Law.** The exact sampled-data law (:mod:`~tbgcontrol.robot.sampled_law`), with
   ``alpha`` measured relative to its design ``alpha0 xi(t)`` and the direction of motion
   latched at the start, so that a start on ``alpha0 = +-pi`` or ``b1 = 0`` never flips
   branch, evaluated on a **reference**: a pose dead-reckoned from the measured start
   along the law's own commands (a consistent state, so its last two arcs arrive
   exactly); the command is the reference's plus a bounded feedback on the estimate's
   deviation from it (gain ``1 / max(feedback_time, 2.5 periods)``; while the limits are
   far, the clamp holding fewer than a quarter of the recent commands, and no noise is
   declared, ``1 / max(0.75 feedback_time, 1.5 periods)``). Tracking the designed
   run, rather than re-solving the law from every measured pose, keeps a robot that lags
   its commands (motor torque, slip, inertia) on the design: re-solved from the lagging
   pose, the tight loops of a run (a start behind the goal facing away) asked for ever
   more turn and ended centimetres off on the physics bench. With ``track=False`` the law
   runs from the estimate until the designed distance ``r0 xi(t)`` falls below the
   terminal distance, and the reference (the **terminal phase**) starts there. A robot
   that cannot follow the design (its commands held at a limit while it falls more than
   ``governor`` behind or aside the reference) has the rest of the run slowed down, its
   path kept: it arrives later (:attr:`tf`), and accurately. After
   ``tf``, a bounded **final alignment** on the goal (heading, and the error along the
   heading) with a dead band, then a side-step for a robot left aside the goal's axis
   (``sidestep``); a push beyond ``retrigger`` starts a new run.
4. **Safety.** Divided by the learned gains, then held inside ``limits`` (magnitudes scale
   ``v`` and ``omega`` together, rates are clipped). A non-finite command (a failed inner
   solve) becomes a stop, counted in :attr:`stats`.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validate import (
    FloatArray,
    _refuse_non_numbers,
    finite_float,
    nonnegative_float,
    open_unit,
    positive_float,
)
from ..clock import FastClock
from ..controllers.base import Controller, register
from ..errors import TBGInputError, TBGWarning
from ..geometry import B1_TIE_TOL, wrap
from ..law import B1_FLOOR, law19, law19_scalar, load_tables
from ..plant import DifferentialDrive, arc
from ..timebase import TimeBaseGenerator
from . import _slots as S
from . import estimator
from ._tick import FEEDBACK_PERIODS, GOVERNOR_MAX, compiled_tick
from .limits import C_SIZE, Clamp, Limits, LimitWarning
from .planning import unit_peaks
from .sampled_law import PI

#: arc: re-exported for simulation
__all__ = ["FEEDBACK_PERIODS", "LimitWarning", "TBGRobotController", "arc"]

_EPS = B1_TIE_TOL
#: no command exceeds this many times the designed run's peak speeds (``stats["bounded"]``)
SANITY = 3.0
#: mid-run, an estimate farther than this behind or aside the reference (m), having jumped
#: there (a push), or its heading farther off the reference's (rad), starts a new run from
#: it to the same arrival (``replan``). Tracking the old design instead, a unicycle pushed
#: 7 cm 1.5 s before its arrival ended 46 mm and 33 deg off, one turned by 1.5 rad 2 s
#: before 84 mm and 25 deg, one turned by 2.8 rad 4 s before 1.06 m and 139 deg
#: (re-planned: the two turns to 1e-6 m; the 7 cm push, below the threshold, is the
#: feedback's). At (0.05 m, 0.5 rad), without the jump condition, 4 of the physics bench's
#: 504 two-wheel runs (a 20 kg robot at 20 Hz with 1-2 ticks of latency lagging a fast
#: turn) re-planned for no push and arrived 0.2-2.2 s late; at (0.1, 1.0) none
REPLAN = (0.1, 1.0)
#: ... with at least this long (s, and 5 periods) left before the arrival
REPLAN_MIN_TIME = 0.5
#: ... at most this many times a run (a robot that cannot follow is left to the governor)
MAX_REPLANS = 3
#: ... under declared noise, at least this many standard deviations
REPLAN_SIGMAS = 5.0
#: ... and from closer than this to the goal position (m) only if the new run turns by at
#: most ``REPLAN_NEAR_TURN`` (rad, its ``|alpha0|``): a new run's turns do not shrink with
#: its size, and a robot with latency tracks them a few mm off (a heavy one spinning at 3
#: rad/s slides on its tyres), which at this scale is a new maneuver again. On the physics
#: bench, starts 8-30 mm from the goal turned by 2-3.1 rad (tf 4 s, 20 Hz with two ticks
#: of latency, 50 Hz with one) re-planned up to 3 times near the end, each new run a
#: tighter turn, and 14 of 36 ended 2-22 cm off (a 20 kg robot: 6 cm from 8 mm, with the
#: threshold at 1 cm); as it is, all within 12 mm. The shallow ones are kept: from 20 mm
#: aside, 13 deg off, a light robot re-planned 1.25 s before its arrival ends 9 mm off
#: instead of 21 mm
REPLAN_MIN_DISTANCE = 0.05
REPLAN_NEAR_TURN = 0.5 * math.pi
#: near the end: an estimate farther than this (m) from a reference that has (nearly)
#: arrived (within ``FINISH_REF_FRACTION`` of that distance of the goal) starts a new run
#: from it to the same arrival too, if the limits let one arrive then (``replan`` on; under
#: declared noise at least ``REPLAN_SIGMAS`` standard deviations). The reference tracking
#: cannot close such an offset: its lateral term scales with the reference's speed, which
#: is gone. On the physics bench a light narrow robot (5 kg, track 0.2 m, beta 0.85, from
#: behind the goal facing away, 20 Hz, one tick of latency) reversed its final spin at its
#: wheels' rate limit, slid 4 cm back on its tyres, and ended 21 mm aside the goal
FINISH_REPLAN = 0.005
FINISH_REF_FRACTION = 0.25
#: ... stretched by the limits to at most this many times the time left
FINISH_STRETCH = 1.5
#: ... and, refused so (the plan needing longer), tried again no sooner than this (s): a
#: plan with limits costs 1-2 ms, and from an offset that stays the answer stays no (on
#: the physics bench, 37 ticks in a row tried it once each)
FINISH_RETRY = 0.1
#: the feedback's time constant is at least the time the wheels take, at the declared
#: ``wheel_accel_max``, to change their speed by this much, rad/s (up to
#: ``FEEDBACK_SLOW_MAX`` times ``feedback_time``): a feedback faster than its wheels can
#: follow saturates their rate limit on every correction and swings. On the physics bench,
#: two-wheel robots of 10-25 kg on 1-3 N m motors (wheel_accel_max 5-16 rad/s^2; a spin
#: also twists their tyres on the floor) swung off by 0.03-1.1 m with the 0.1 s default;
#: with 0.2 s 8 of 10 such runs ended within 4 mm (0.25 s: 7; 2.5 rad/s over
#: wheel_accel_max, 0.16-0.54 s: 5 of 10), while the 8-12 kg robots on strong motors
#: (60-85 rad/s^2) keep 0.1 s: at 0.25 s one of them ended 6.4 mm off
FEEDBACK_WHEEL_SPEED = 3.2
FEEDBACK_SLOW_MAX = 2.0
#: after ``tf``, at most this many corrective runs in a row that end off target
#: (``max_corrections``): the bench's Husky from (-2, 1, 0) on the slippery floor ran 62
#: of them over 1056 s, each from 1.5-19 cm off its 1.5 cm tolerance ending anywhere in
#: 1.5-19 cm. Stopping after 3 in a row whatever their ends left three of the bench's 64
#: Husky runs (learned and calibrated) 3.4-13 cm off, after the first that did not improve
#: 3-7 cm; so past 3, correcting stops at the first end closer than all before it (at most
#: 9 in a row)
MAX_CORRECTIONS = 3
#: a corrective run (``retrigger``) with limits is as short as this share of each limit
#: (of ``headroom``'s) allows: planned at the limits themselves, a push of the physics
#: bench's two-wheel robot to (0.3, 0.2, 0) gave a 1.48 s run that the clamp held on 98
#: of its 125 ticks, ending 14 cm and 54 deg off; at half, 2.1 s, it ended 0.4 mm off
CORRECTIVE_SHARE = 0.5
#: under declared noise, a start closer than this many ``sigma_xy`` to the goal position is
#: a turn on the spot (the position error is left to the terminal feedback)
SPOT_SIGMAS = 3.0
#: ... and without, one closer than this (m; ``FINISH_REPLAN``: an offset that would not
#: be re-planned near the end either). Law (19) from there is a maneuver of that size with
#: the turns of a large one; on the physics bench a robot settles 0.8 mm off its start, and
#: from the goal position turned by pi (tf 4 s, 20 Hz, two ticks of latency) it lagged the
#: law's turn by over a rad, re-planned, and ended 56 mm and 13 deg off; starts 2-4 mm off
#: the goal turned by 2-3.1 rad ended up to 0.1 m off. As turns on the spot, within 4.5 mm
SPOT_RADIUS = FINISH_REPLAN
#: after ``tf``, once the final alignment holds, a lateral offset from the goal position
#: (goal frame, across its heading) beyond this (m; ``sidestep``) is closed by a side-step:
#: two law-(19) runs, the first to a point on the goal's axis (``SIDE_TURN``: turning by at
#: most that, its ``|alpha0|``), the second straight along the axis onto the goal. The
#: alignment moves the robot along its heading only, and law (19) from a lateral offset is a
#: loop with a half turn, which near the goal is refused (``REPLAN_NEAR_TURN``). On the
#: physics bench 3 of 200 random robots held 7-20 mm aside for good (a 22 kg robot 0.3 m
#: behind the goal facing away, 20 Hz, two ticks of latency: 7.4 mm from 1.4 s before tf)
SIDESTEP = FINISH_REPLAN
#: ... the first run's largest turn (rad), its point at least ``SIDE_AXIS_MIN`` and at most
#: ``SIDE_AXIS_MAX`` from the goal (m: so up to about 5 cm aside; farther is a push, for
#: ``retrigger``), each run at least ``SIDE_RUN_TIME`` long (s; without
#: limits, this long), at most ``MAX_SIDESTEPS`` side-steps a start. A side-step by turns on
#: the spot instead (a quarter turn, a drive, a quarter turn back) failed on the bench: a
#: 14 kg robot on 0.9 N m motors slid 2 cm in each quarter turn and turned on and on
SIDE_TURN = 0.35
#: under declared noise the side-step's threshold is at least this many ``sigma_xy`` (on
#: the physics bench at 1 sigma, 19 of 360 noisy runs side-stepped on noise, the worst
#: heading 2.3 deg against 0.85 deg)
SIDE_SIGMAS = 2.0
SIDE_AXIS_MIN = 0.02
SIDE_AXIS_MAX = 0.3
SIDE_RUN_TIME = 1.0
MAX_SIDESTEPS = 2
#: the governor's default deviation (m): a robot farther than this behind or aside the
#: reference makes it wait (see ``governor``)
GOVERNOR = 0.01
#: under declared noise the governor's deviation is at least this many ``sigma_xy``
GOVERNOR_SIGMAS = 3.0


def _shallow_or_far(m: tuple[float, float, float]) -> bool:
    """Whether a new run from the goal-frame pose ``m`` may start: from at least
    ``REPLAN_MIN_DISTANCE`` of the goal, or turning by at most ``REPLAN_NEAR_TURN``."""
    x, y, th = m
    if x * x + y * y >= REPLAN_MIN_DISTANCE * REPLAN_MIN_DISTANCE:
        return True
    return abs(wrap(th - 2.0 * math.atan2(y, x))) <= REPLAN_NEAR_TURN


def _position_heading(value: Any, name: str, what: str) -> tuple[float, float]:
    """``value`` as a ``(position [m], heading [rad])`` pair of positive numbers."""
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise TBGInputError(f"{name} must be (position [m], heading [rad]), got {value!r}")
    return (
        positive_float(value[0], f"{name} position {what}"),
        positive_float(value[1], f"{name} heading {what}"),
    )


@register
class TBGRobotController(Controller):
    """The TBG law for a robot's control loop: ``start``, then ``sample_command`` each tick.

    Parameters
    ----------
    tf : float
        Duration of the run, s.
    beta : float
        TBG power parameter in (0, 1).
    goal : array_like, shape (3,)
        Goal pose of the axle centre (m, m, rad), world frame.
    robot : DifferentialDrive, optional
        Wheel geometry (geometric radius and track): :meth:`wheel_speeds`, wheel limits.
    b1_floor : float
        Floor on ``|b1|`` in :meth:`command` (law (19) itself), in (0, 1).
    limits : Limits, optional
        The robot's limits. At :meth:`start` a ``tf`` too short for them is stretched
        (a :class:`LimitWarning`; :attr:`delay` is the arrival delay, s); every command is
        then held inside them.
    noise : (float, float), optional
        Measurement standard deviations ``(sigma_xy [m], sigma_theta [rad])``: the estimate
        filters measurements, the terminal phase starts at ``terminal_factor * sigma_xy``
        (if farther than ``terminal_distance``) and the final alignment averages.
    filter_gain : float
        Weight of a new measurement under declared noise, in (0, 1]. Default 0.2.
    terminal_factor : float
        Terminal distance in units of ``sigma_xy`` under noise. Default 10.
    replan : (float, float) or None
        ``(position [m], heading [rad])``: before ``tf``, an estimate farther than the
        first behind or aside the reference the run tracks, having jumped by half of it
        since the tick before (a push; a robot that drifts off, lagging or stuck, is the
        governor's), or whose heading is farther than the second off the reference's,
        starts a new run from there, arriving when the run would have (later only if the
        limits need it), with at least ``REPLAN_MIN_TIME`` = 0.5 s (and 5 periods) left
        and at most ``MAX_REPLANS`` = 3 times a start (``stats["replans"]``). Under
        declared noise at least ``REPLAN_SIGMAS`` = 5 standard deviations. So does an
        estimate more than ``FINISH_REPLAN`` = 5 mm from a reference that has nearly
        arrived (within a quarter of that of the goal), if the limits let the new run
        arrive within ``FINISH_STRETCH`` = 1.5 times the time left: the tracking cannot
        close such an offset any more. From closer than ``REPLAN_MIN_DISTANCE`` = 5 cm to
        the goal position, only a new run that turns by at most ``REPLAN_NEAR_TURN`` (a
        quarter turn, its ``|alpha0|``): a new run there is a maneuver of that size with the
        turns of a large one (the robot is left to the feedback). Default
        ``REPLAN`` = (0.1, 1.0); None: off (the feedback alone brings the robot back to the
        design).
    retrigger : (float, float), optional
        ``(position [m], heading [rad])``: after ``tf``, a pose pushed farther than either
        from the goal starts a new run (with ``limits``: the shortest ``tf`` within
        ``corrective_share`` of each limit; without: ``tf``).
    max_corrections : int
        With ``retrigger``: after this many corrective runs in a row that each end beyond
        the tolerance (a plant the model misses: it would correct for ever), no more once
        one ends closer than the run and every correction before it did, and none after
        ``3 max_corrections``; then the robot holds where it
        is (``stats["corrections_stopped"]``) until it is found within the tolerance,
        pushed more than twice as far as where it stopped, or started again. Default
        ``MAX_CORRECTIONS`` = 3.
    corrective_share : float
        With ``retrigger`` and ``limits``: a corrective run is the shortest one within this
        share of each limit (of ``headroom``'s), in (0, 1]. Default ``CORRECTIVE_SHARE`` =
        0.5 (the rest is the feedback's).
    latency : float
        Known delay from sending a command to the robot acting on it, s (>= 0).
    terminal_distance : float
        Designed distance (m) below which the terminal phase runs. Default 0.02.
    feedback_time : float
        Time constant of the terminal and alignment feedback, s (at least 2.5 periods,
        and at least the time the wheels need at ``limits.wheel_accel_max`` to change their
        speed by ``FEEDBACK_WHEEL_SPEED`` = 3.2 rad/s, up to twice ``feedback_time``:
        :attr:`feedback_time_used`; the reference tracking uses 0.75 of it, at least 1.5
        periods, while the limits are far and no noise is declared).
    learn_slip : bool
        Learn the effective speed and turn gains on-line. Default True.
    slip_lag : float
        Largest actuator lag (s) the slip learning allows for: a window's motion that a
        lag this long behind the changing command could explain is not read as slip
        (:mod:`~tbgcontrol.robot.estimator`). Default 0.1; 0 reads every shortfall as slip
        (fast, but a torque-limited robot's lag then passes for slip).
    align_time : float
        Longest final alignment after ``tf``, s (then the robot holds). Default 2.
    headroom : float
        Fraction of each limit the planned run may use, in (0, 1]: the rest is left to the
        feedback (noise, slip, latency). Default 1; 0.85-0.9 on a real robot.
    track : bool
        Track the designed run from the start (default; see the module's "Law" stage).
        False: the sampled-data law from each estimate until the terminal distance (the
        exact re-planning law; a push mid-run is absorbed into a new path, but a robot
        that lags its commands can fall behind in tight loops).
    governor : float or None
        Deviation (m) of the estimate behind or aside the reference beyond which, while
        the limits are holding the commands (more than half of those of about the last
        0.25 s, ``_tick.GOVERNOR_WINDOW``) and the deviation grows (above the one of the
        tick before and above its average over that window), the rest of the run is
        slowed down: a robot that cannot follow the design (motors weaker than the
        declared limits, a disturbance) is not left behind by a reference it cannot
        catch, it arrives later and accurately; a robot that deviates without hitting a
        limit, or that leans on its limits while catching up (its deviation shrinking),
        is left to the feedback, on time. For a
        deviation ``d`` the remaining run is stretched at the relative rate
        ``min(d / governor - 1, 1)`` per second (``_tick.GOVERNOR_RATE``), its path
        kept (``tau / tf`` and so ``xi`` continuous: speeds drop, accelerations more),
        up to ``GOVERNOR_MAX`` = 3 times the planned length; :attr:`tf` is then the later
        arrival (``stats["governed"]`` counts the ticks). A governed robot that follows
        again (within half of ``governor``, the limits free, in the first 60 % of the run)
        is given the time back, at up to ``_tick.GIVEBACK_RATE`` = 0.5 s per second.
        Under declared noise at least ``GOVERNOR_SIGMAS`` = 3 ``sigma_xy``. Default
        ``GOVERNOR`` = 0.01; None: off.
    sanity : float
        No motion asked for exceeds this many times the designed run's peak ``|v|`` and
        ``|omega|`` (``stats["bounded"]``; the command is that motion over the learned
        gains ``kv``, ``kw``; the declared limits hold besides). Default
        ``SANITY`` = 3; :class:`~tbgcontrol.robot.skid.SkidSteerController` uses more.
    spot_radius : float
        A start (or a corrective run) closer than this to the goal position is a turn on
        the spot, m (under declared noise at least ``SPOT_SIGMAS`` = 3 ``sigma_xy``); its
        position error is left to the terminal feedback. Law (19) from there is a maneuver
        of that size with the turns of a large one, which a robot with latency cannot
        follow (on the physics bench, up to 0.1 m off from 2-4 mm). Default
        ``SPOT_RADIUS`` = 5 mm; 0: law (19) from every start (exact on an exact plant).
    sidestep : float or None
        After ``tf``, once the final alignment holds (it moves the robot along its heading
        only), a robot more than this aside the goal's axis (m; under declared noise at
        least ``SIDE_SIGMAS`` = 2 ``sigma_xy``; up to about 5 cm, and within
        ``retrigger``'s tolerance if one is given) is brought onto the goal by a
        **side-step**: a law-(19) run to the nearest point of the axis from which it turns
        by at most ``SIDE_TURN`` = 0.35 rad, then one along the axis onto the goal, each
        planned within ``corrective_share`` of the limits (at least 1 s): the arrival
        (:attr:`tf`) moves later; at most twice a start
        (``stats["sidesteps"]``). Default ``SIDESTEP`` = 5 mm; None: off.

    Attributes
    ----------
    stats : dict
        Counters since :meth:`start`: ``calls``, ``fallback`` (failed inner solve, stop
        sent), ``scanned`` (Newton failed, the scan found the arc), ``bounded`` (a command
        beyond ``sanity`` (3) times the designed run's peak ``|v|`` or ``|omega|``, scaled
        down with its curvature kept: a pose far off the design late in the run), ``saturated``,
        ``rate_yield``, ``terminal`` (call at which the terminal phase began, 0 if not),
        ``align`` (calls after ``tf``), ``governed`` (ticks on which the reference waited
        for the robot, see ``governor``), ``corrections_stopped`` (times correcting was
        given up, see ``max_corrections``), ``sidesteps`` (see ``sidestep``).
    kv, kw : float
        Learned effective speed and turn gains (1 on the nominal model).

    Examples
    --------
    >>> ctl = TBGRobotController(tf=2.0, beta=0.75)
    >>> ctl.start(0.0, (1.0, 1.0, 0.0))
    >>> v, w = ctl.sample_command(0.0, (1.0, 1.0, 0.0), 0.02)
    >>> type(v).__name__
    'float'
    """

    name = "tbg-robot"
    reference = "Tsuji, Morasso, Kaneko, ICRA 1995, law (19), exact sampled-data form"

    def __init__(
        self,
        tf: float,
        beta: float,
        goal: ArrayLike = (0.0, 0.0, 0.0),
        robot: DifferentialDrive | None = None,
        b1_floor: float = B1_FLOOR,
        limits: Limits | None = None,
        noise: tuple[float, float] | None = None,
        filter_gain: float = 0.2,
        terminal_factor: float = 10.0,
        retrigger: tuple[float, float] | None = None,
        max_corrections: int = MAX_CORRECTIONS,
        corrective_share: float = CORRECTIVE_SHARE,
        replan: tuple[float, float] | None = REPLAN,
        latency: float = 0.0,
        terminal_distance: float = 0.02,
        feedback_time: float = 0.1,
        learn_slip: bool = True,
        slip_lag: float = estimator.LAG_MAX,
        align_time: float = 2.0,
        headroom: float = 1.0,
        track: bool = True,
        governor: float | None = GOVERNOR,
        sanity: float = SANITY,
        spot_radius: float = SPOT_RADIUS,
        sidestep: float | None = SIDESTEP,
    ) -> None:
        self.clock = FastClock(tf, beta)
        load_tables()  # integrate_path's table: not inside the first tick's start()
        self._tick, self._jit = compiled_tick()  # compiled once per process
        self._tf = self.tf_nominal = self.clock.tf
        self.beta = self.clock.beta
        if limits is not None and not isinstance(limits, Limits):
            raise TBGInputError(f"limits must be a Limits, got {limits!r}")
        if robot is not None and not isinstance(robot, DifferentialDrive):
            raise TBGInputError(f"robot must be a DifferentialDrive, got {robot!r}")
        self.limits = limits
        if limits is not None and limits.needs_wheels and robot is None:
            raise TBGInputError("a wheel_speed_max limit needs robot=DifferentialDrive(...)")
        self.robot = robot
        if noise is not None:
            if isinstance(noise, str) or not hasattr(noise, "__len__") or len(noise) != 2:
                raise TBGInputError(
                    f"noise must be (sigma_xy [m], sigma_theta [rad]), got {noise!r}"
                )
            noise = (
                nonnegative_float(noise[0], "sigma_xy"),
                nonnegative_float(noise[1], "sigma_theta"),
            )
        self.noise = noise
        self.spot_radius = nonnegative_float(spot_radius, "spot_radius")
        if sidestep is not None:
            sidestep = positive_float(sidestep, "sidestep")
            if noise is not None:
                sidestep = max(sidestep, SIDE_SIGMAS * noise[0])
        self.sidestep = sidestep
        self._leg = 0  # a side-step's run under way (1: to the axis, 2: onto the goal)
        self._leg_shift = 0.0  # the first run's point on the goal's axis, m ahead of it
        self._sidesteps = 0
        self.filter_gain = finite_float(filter_gain, "filter_gain")
        if not 0.0 < self.filter_gain <= 1.0:
            raise TBGInputError(f"filter_gain must lie in (0, 1], got {filter_gain!r}")
        self.terminal_factor = positive_float(terminal_factor, "terminal_factor")
        self.terminal_distance = positive_float(terminal_distance, "terminal_distance")
        self.feedback_time = positive_float(feedback_time, "feedback_time")
        #: the feedback's time constant used, s: ``feedback_time``, or longer on wheels that
        #: cannot change their speed by ``FEEDBACK_WHEEL_SPEED`` within it
        self.feedback_time_used = self.feedback_time
        if limits is not None and limits.wheel_accel_max is not None:
            slow = FEEDBACK_WHEEL_SPEED / limits.wheel_accel_max
            fbt = self.feedback_time
            self.feedback_time_used = max(fbt, min(slow, FEEDBACK_SLOW_MAX * fbt))
        self.align_time = nonnegative_float(align_time, "align_time")
        self.headroom = positive_float(headroom, "headroom")
        if self.headroom > 1.0:
            raise TBGInputError(f"headroom must lie in (0, 1], got {headroom!r}")
        self.latency = nonnegative_float(latency, "latency")
        self.learn_slip = bool(learn_slip)
        self.slip_lag = nonnegative_float(slip_lag, "slip_lag")
        self.track = bool(track)
        if governor is not None:
            governor = positive_float(governor, "governor")
            if noise is not None:
                governor = max(governor, GOVERNOR_SIGMAS * noise[0])
        self.governor = governor
        self.sanity = positive_float(sanity, "sanity")
        if self.sanity < 1.0:
            raise TBGInputError(f"sanity must be >= 1 (times the design's peaks), got {sanity!r}")
        # gains are learned while the law runs; on the reference too when tracking from the
        # start without noise (under declared noise the reference is not learned on)
        self._learn_ref = self.track and noise is None
        if retrigger is not None:
            retrigger = _position_heading(retrigger, "retrigger", "tolerance")
        self.retrigger = retrigger
        if replan is not None:
            replan = _position_heading(replan, "replan", "threshold")
            if noise is not None:
                replan = (
                    max(replan[0], REPLAN_SIGMAS * noise[0]),
                    max(replan[1], REPLAN_SIGMAS * noise[1]),
                )
        self.replan = replan
        self._replans = 0
        self._finish_next = -math.inf
        # a start closer than this to the goal position (m) is a turn on the spot
        self._spot = self.spot_radius
        if noise is not None:
            self._spot = max(self._spot, SPOT_SIGMAS * noise[0])
        # the near-the-end re-plan's distance (m): FINISH_REPLAN, under noise 5 sigma
        self._finish_tol = (
            FINISH_REPLAN if noise is None else max(FINISH_REPLAN, REPLAN_SIGMAS * noise[0])
        )
        if isinstance(max_corrections, bool) or not isinstance(max_corrections, int):
            raise TBGInputError(f"max_corrections must be an integer, got {max_corrections!r}")
        if max_corrections < 1:
            raise TBGInputError(f"max_corrections must be >= 1, got {max_corrections!r}")
        self.max_corrections = max_corrections
        self.corrective_share = positive_float(corrective_share, "corrective_share")
        if self.corrective_share > 1.0:
            raise TBGInputError(f"corrective_share must lie in (0, 1], got {corrective_share!r}")
        self._n_stopped = 0  # times correcting stopped since start
        self._corrections_afresh()
        self.b1_floor = open_unit(b1_floor, "b1_floor")
        super().__init__(goal)
        g = self.goal
        self._goal = (float(g[0]), float(g[1]), float(g[2]))
        self._c, self._s = math.cos(self._goal[2]), math.sin(self._goal[2])
        self._radius = robot.wheel_radius if robot is not None else 1.0
        self._track = robot.track if robot is not None else 1.0
        self._clamp = Clamp(limits, self._radius, self._track) if limits is not None else None
        self.delay = 0.0
        self.runs = 0
        self.t0: float | None = None
        self.r0 = math.nan
        self.alpha0 = math.nan
        self._period = math.nan
        # the whole state of the loop: one float vector (slots in _slots), the command
        # history and the measurement ring (see _tick); numpy arrays for the compiled tick
        st: Any = np.zeros(S.SIZE) if self._jit else [0.0] * S.SIZE
        self._st = st
        self._hist: Any = None
        self._ring: Any = None
        self._coef: Any = None
        st[S.LAT] = self.latency
        st[S.TRACK] = 1.0 if self.track else 0.0
        st[S.NOISY] = 1.0 if noise is not None else 0.0
        st[S.SXY], st[S.STH] = noise if noise is not None else (0.0, 0.0)
        r_term = self.terminal_distance
        if noise is not None and self.terminal_factor * noise[0] > r_term:
            r_term = self.terminal_factor * noise[0]
        st[S.RTERM] = r_term
        st[S.FBT] = self.feedback_time_used
        st[S.ALIGNT] = self.align_time
        st[S.LEARNREF] = 1.0 if self._learn_ref else 0.0
        st[S.B1F] = self.b1_floor
        st[S.GOVE] = 0.0 if self.governor is None else self.governor
        st[S.GX], st[S.GY], st[S.GTH] = self._goal
        st[S.GC], st[S.GS] = self._c, self._s
        if self._clamp is not None:
            st[S.HASCL] = 1.0
            st[S.CL : S.CL + C_SIZE] = self._clamp.params
        self._est_ready = False  # the estimator is set up at the first tick (its period)
        self._set_clock()

    def _set_clock(self) -> None:
        """The clock's constants of the current ``tf`` into the state vector."""
        c, st = self.clock, self._st
        st[S.TF] = self._tf_set = self._tf
        st[S.CA], st[S.CGAM], st[S.CBETA] = c._a, c.gamma, c.beta
        st[S.CAB], st[S.CINV], st[S.CH] = c._ab, c._inv_a, c._h
        self._coef = c.coef if self._jit else c._flat

    # -- frames ----------------------------------------------------------------------
    def _local(self, pose: Any) -> tuple[float, float, float]:
        try:
            px, py, pth = pose
            x, y, th = float(px), float(py), float(pth)
        except (TypeError, ValueError):
            raise TBGInputError(f"pose must be three numbers (x, y, theta), got {pose!r}") from None
        if (x - x) + (y - y) + (th - th) != 0.0:  # one test for NaN or inf in any
            raise TBGInputError(f"pose must be finite, got {(x, y, th)!r}")
        dx, dy = x - self._goal[0], y - self._goal[1]
        return self._c * dx + self._s * dy, -self._s * dx + self._c * dy, th - self._goal[2]

    # -- the Controller protocol ---------------------------------------------------------
    @property
    def tf(self) -> float:
        """Arrival time of the current run, s after its :meth:`start` (the requested
        ``tf``, stretched by the limits at the start and by the governor since)."""
        self._sync_clock()
        if self.t0 is None:
            return self._tf
        return float(self._st[S.T0]) - self.t0 + self._tf

    @tf.setter
    def tf(self, value: float) -> None:
        self._tf = float(value)

    def _sync_clock(self) -> None:
        """The Python clock of a run the governor re-timed inside the tick."""
        tf = float(self._st[S.TF])
        if tf != self._tf_set:
            self.clock = FastClock(tf, self.beta)
            self._tf = self._tf_set = tf

    def _clock_t0(self) -> float:
        """Time (s) at which the current run's clock reads 0 (the governor moves it)."""
        self._sync_clock()
        return 0.0 if self.t0 is None else float(self._st[S.T0])

    @property
    def timebase(self) -> TimeBaseGenerator:
        """The time base of the current run, its time counted from :meth:`_clock_t0` (the
        start, unless the governor re-timed the run)."""
        self._sync_clock()
        return TimeBaseGenerator(self._tf, self.beta)

    @property
    def params(self) -> dict[str, Any]:
        return {"tf": self.tf, "beta": self.beta}

    def law(self, t: FloatArray, pose: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Law (19), vectorised, ``t`` in s since :meth:`start` (0 before it)."""
        return law19(self.timebase.gain(t - self._clock_t0()), pose, self.b1_floor)

    @property
    def kv(self) -> float:
        return float(self._st[S.KV]) if self._est_ready else 1.0

    @property
    def kw(self) -> float:
        return float(self._st[S.KW]) if self._est_ready else 1.0

    @property
    def stats(self) -> dict[str, int]:
        """Counters since :meth:`start` (see the class's Attributes); empty before it."""
        if self.t0 is None:
            return {}
        st = self._st
        out = {name: int(st[slot]) for name, slot in S.COUNTERS}
        out["corrections_stopped"] = self._n_stopped
        out["replans"] = self._replans
        return out

    @property
    def replans(self) -> int:
        """Runs started mid-run from where the robot was (``replan``) since :meth:`start`
        (``stats["replans"]``)."""
        return self._replans

    @property
    def corrections(self) -> int:
        """Corrective runs (``retrigger``) since the pose was last found within the
        tolerance after a run (or since :meth:`start`)."""
        return self._corrections

    # -- a run ----------------------------------------------------------------------------
    def start(self, t0: float, pose0: ArrayLike, tf: float | None = None) -> None:
        """Start a run at time ``t0`` (s) from ``pose0``: fixes the clock and the branches.

        With ``limits``, a ``tf`` shorter than the shortest feasible one is stretched to it
        (warning; :attr:`delay` is the arrival delay in s). ``tf`` overrides the run's length.

        Parameters
        ----------
        t0 : float
            Start time, s (the clock of the loop's ``t``).
        pose0 : array_like, shape (3,)
            Measured world pose of the axle centre (m, m, rad).
        tf : float, optional
            Duration of this run, s (default: the constructor's).

        Raises
        ------
        TBGInputError
            For a non-finite time or pose, or a ``latency`` not shorter than the run's ``tf``.
        """
        t0 = finite_float(t0, "t0")
        if self._leg == 1:  # a start during a side-step's first run: the goal is the goal
            self._shift(-self._leg_shift)
        self._leg = 0
        x, y, th = self._local(pose0)
        want = self.tf_nominal if tf is None else positive_float(tf, "tf")
        self.delay = 0.0
        if self.limits is not None and (math.hypot(x, y) > 0.0 or wrap(th) != 0.0):
            lim = self._plan_limits()
            feasible = lim.shortest_tf(pose0, self._goal, self.beta, self.robot)
            if feasible > want:
                warnings.warn(
                    f"tf = {want:g} s violates the limits; stretched to {feasible:g} s "
                    f"(arrival {feasible - want:g} s later)",
                    LimitWarning,
                    stacklevel=2,
                )
                self.delay = feasible - want
                want = feasible
        if self.latency >= want:
            raise TBGInputError(
                f"latency = {self.latency:g} s is not shorter than the run's tf = {want:g} s: "
                "no command would act before the arrival (latency is in seconds)"
            )
        st = self._st
        for _, slot in S.COUNTERS:
            st[slot] = 0.0
        self._n_stopped = 0
        self._replans = 0
        self._finish_next = -math.inf  # no near-the-end re-plan tried before this time, s
        self._sidesteps = 0
        self._corrections_afresh()
        self._est_ready = False
        self._begin(t0, x, y, th, want)

    def _begin(
        self, t0: float, x: float, y: float, th: float, tf: float, keep: bool = False
    ) -> None:
        """A new run from goal-frame pose ``(x, y, th)`` at ``t0``, ``tf`` s long (``keep``:
        the estimator's state too, the commands in flight and the learned gains)."""
        st = self._st
        if tf != self.clock.tf:
            self.clock = FastClock(tf, self.beta)
        self._tf = tf
        self._set_clock()  # (also undoes a re-timing of the last run by the governor)
        st[S.DEVP] = st[S.DEVQ] = st[S.DEVA] = 0.0
        st[S.SATT] = 0.0  # no command held yet
        st[S.GOVX] = GOVERNOR_MAX * tf
        self.t0 = t0
        st[S.T0] = t0
        r = math.hypot(x, y)
        if r < self._spot:
            # within the noise of the goal position: a turn on the spot (the direction of
            # a position error this small is noise, and the law's turns follow it)
            x = y = r = 0.0
        self.r0 = r
        phi = math.atan2(y, x)
        self.alpha0 = wrap(th - 2.0 * phi) if r > 0.0 else wrap(th)
        st[S.R0], st[S.A0] = r, self.alpha0
        st[S.WANT] = -self._branch(x, y, th) if r > 0.0 else 1.0
        # the design's own scale: no command beyond SANITY times its peaks (a pose far off
        # the design late in the run would otherwise ask for hundreds of rad/s)
        pk = unit_peaks((x, y, th), (0.0, 0.0, 0.0), self.beta)
        pv, pw = pk.v / tf, pk.omega / tf
        k = self.sanity
        # (at least the terminal distance over tf: a turn on the spot plans no speed at all,
        # and the feedback on a measured position off by noise must still be able to act)
        st[S.CAPV] = k * max(pv, r / tf, st[S.RTERM] / tf) if math.isfinite(pv) else math.inf
        st[S.CAPW] = k * max(pw, abs(self.alpha0) / tf, 1.0 / tf) if math.isfinite(pw) else math.inf
        st[S.HASREF] = 0.0  # no reference yet (it starts at the first tick when tracking)
        st[S.RTAU] = 0.0  # the time of the run the reference pose is at, s
        st[S.RVC] = st[S.RWC] = 0.0  # the reference's command since then
        st[S.KH] = st[S.K] = math.nan  # the feedback gain of the period KH
        st[S.HOLD] = 0.0  # aligned (or out of time): hold until a push re-triggers
        # the previous command (the rate limits' base) is kept: a new run (a re-plan, a push)
        # may start while the robot still moves under it
        st[S.C1T], st[S.C1X], st[S.C1O] = -1.0, 1.0, 0.0  # the xi cache: (tau, xi, 1 - xi)
        st[S.C2T], st[S.C2X], st[S.C2O] = -1.0, 1.0, 0.0
        st[S.TIE] = 1e-12 * tf  # sample times this close are one time
        if self._est_ready and not keep:
            estimator.reset(st)
        self.runs += 1

    @staticmethod
    def _branch(x: float, y: float, th: float) -> float:
        """The sign of ``b1`` latched at the start, with the ties of law (19).

        On ``b1 = 0`` and ``alpha0 = +-pi`` at once, the branch of the neighbouring starts
        (heading 1e-6 rad off), which both sides share (see ``plan``).
        """
        phi = math.atan2(y, x)
        b1 = math.cos(th - phi)
        cs = 1.0 if b1 > _EPS else -1.0
        a0 = wrap(th - 2.0 * phi)
        if abs(b1) <= _EPS and abs(abs(a0) - PI) <= 1e-9:
            thn = th + 1e-6
            a_n = wrap(thn - 2.0 * phi)
            cs_n = 1.0 if math.cos(thn - phi) > 0.0 else -1.0
            cs = 1.0 if a_n * cs_n * a0 > 0.0 else -1.0
        return cs

    def elapsed(self, t: float) -> float:
        """Seconds since :meth:`start`."""
        if self.t0 is None:
            raise TBGInputError("call start(t0, pose0) before using the controller")
        return float(t) - self.t0

    def finished(self, t: float) -> bool:
        """Whether the designed run is over (``t >= t0 + tf``)."""
        return self.elapsed(t) >= self.tf

    # -- law (19) -------------------------------------------------------------------------
    def command(self, t: float, pose: ArrayLike) -> tuple[float, float]:
        """``(v [m/s], omega [rad/s])`` of law (19) itself at ``t`` (s) for world ``pose``.

        The continuous law, for loops fast enough to approximate it; with ``limits``,
        scaled into the magnitude limits (curvature kept). :meth:`sample_command` is the
        one to hold over a period.
        """
        if self.t0 is None:
            raise TBGInputError("call start(t0, pose0) before using the controller")
        st = self._st
        if st[S.TF] != self._tf_set:
            self._sync_clock()
        tau = float(t) - float(st[S.T0])
        x, y, th = self._local(pose)
        v, w = self._law19(tau, x, y, th)
        if self._clamp is not None:
            v, w = self._clamp._scale(v, w, 1.0, 1.0)
        return v, w

    def _law19(self, tau: float, x: float, y: float, th: float) -> tuple[float, float]:
        if tau <= 0.0 or tau >= self._tf:
            return 0.0, 0.0
        return law19_scalar(self.clock.gain(tau), x, y, th, self.b1_floor)

    def wheel_speeds(
        self,
        t: float,
        pose: ArrayLike,
        period: float | None = None,
        *,
        wheels: tuple[float, float] | None = None,
        yaw_rate: float | None = None,
    ) -> tuple[float, float]:
        """``(right, left)`` wheel speeds (rad/s) of the sampled-data command.

        Calls :meth:`sample_command` (so call one or the other each tick, not both). With
        ``period`` None it is the period of the last :meth:`sample_command`; before any, law
        (19) itself (:meth:`command`).
        """
        if self.robot is None:
            raise TBGInputError("wheel_speeds needs a DifferentialDrive (robot=...)")
        if period is None and not self._period > 0.0:
            v, w = self.command(t, pose)
        else:
            h = self._period if period is None else period
            v, w = self.sample_command(t, pose, h, wheels=wheels, yaw_rate=yaw_rate)
        half = 0.5 * self._track * w
        return (v + half) / self._radius, (v - half) / self._radius

    # -- the sampled-data loop ------------------------------------------------------------
    def sample_command(
        self,
        t: float,
        pose: ArrayLike,
        period: float,
        *,
        wheels: tuple[float, float] | None = None,
        yaw_rate: float | None = None,
    ) -> tuple[float, float]:
        """The command ``(v [m/s], omega [rad/s])`` to send now and hold for ``period`` s.

        Parameters
        ----------
        t : float
            Time of the measurement, s (the command is sent at ``t``).
        pose : array_like
            Measured world pose of the axle centre at ``t``.
        period : float
            Hold time, s.
        wheels : (float, float), optional
            Measured ``(right, left)`` wheel speeds at ``t``, rad/s (odometry: used for
            dead reckoning instead of the commanded arcs; needs ``robot``).
        yaw_rate : float, optional
            Measured yaw rate at ``t``, rad/s (a gyro; replaces the wheels' turn rate).

        Returns
        -------
        (float, float)
            Always finite and inside ``limits``.
        """
        h = period
        if type(h) is not float or not 0.0 < h < math.inf:  # (ints: the compiled tick's type)
            h = positive_float(period, "period")
        if self.t0 is None:
            raise TBGInputError("call start(t0, pose0) before using the controller")
        p: Any = pose
        try:
            px, py, pth = p
            if not (type(px) is float and type(py) is float and type(pth) is float):
                _refuse_non_numbers((px, py, pth), "pose", pose)  # text, bools
            x, y, th = float(px), float(py), float(pth)
        except (TypeError, ValueError):
            raise TBGInputError(f"pose must be three numbers (x, y, theta), got {pose!r}") from None
        if type(t) is not float or not -math.inf < t < math.inf:
            t = finite_float(t, "t")
        st = self._st
        if not self._est_ready:
            self._setup_estimator(h)
        has_odo = wheels is not None or yaw_rate is not None
        ov = ow = 0.0
        if has_odo:
            ov, ow = self._odometry(wheels, yaw_rate)
        restarted = False
        rp = self.replan
        if rp is not None and st[S.HASREF] != 0.0 and self._replans < MAX_REPLANS:
            # a push: the estimate beyond the threshold off the reference, having jumped
            # by half of it since the tick before (a robot that lags, slips or is stuck
            # drifts off by the reference's motion in a tick, and is the governor's), or
            # its heading beyond the threshold off the reference's (a robot that turned
            # round: a new run from there is what the law is for); the position's
            # deviation is the last tick's estimate's, the heading's is now
            dth = th - self._goal[2] - float(st[S.RTH])
            if not -PI <= dth < PI:
                dth = wrap(dth)
            dev = float(st[S.DEVP])
            jump = (dev > rp[0] and dev - float(st[S.DEVQ]) > 0.5 * rp[0]) or abs(dth) > rp[1]
            if jump or (t >= self._finish_next and self._finish_off()):
                left = self.t0 + self.tf - t
                if left >= REPLAN_MIN_TIME and left >= 5.0 * h:
                    m = self._ahead(self._local((x, y, th)), t)
                    if _shallow_or_far(m):
                        stretch = math.inf if jump else FINISH_STRETCH
                        restarted = self._replan(t, m, left, stretch)
                    if not restarted and not jump:
                        self._finish_next = t + FINISH_RETRY
        if self.sidestep is not None and not restarted and self._est_ready:
            restarted = self._side_step(t, h)
        if self.retrigger is not None and not restarted:
            tf = self.tf
            if t - self.t0 + self.latency >= tf - 1e-9 * tf:
                m = self._local((x, y, th))
                if self._correct(m):
                    self._restart(t, self._ahead(m, t), h)
                    restarted = True
        v, w, code = self._tick(
            st, self._hist, self._ring, self._coef, t, x, y, th, h, restarted, has_odo, ov, ow
        )
        if code:
            raise TBGInputError(f"pose must be finite, got {(x, y, th)!r}")
        if st[S.NH] + 2.0 >= st[S.HCAP]:
            self._grow_history()
        return v, w

    def _setup_estimator(self, h: float) -> None:
        """The estimator for period ``h`` (s): its parameters, history and ring."""
        self._period = h
        if self.tf < 2.0 * h:
            warnings.warn(
                f"period {h:g} s gives {self.tf / h:.3g} samples over tf = {self.tf:g} s: "
                "below 2 the run arrives only at the first sample after tf (the sampled law "
                "needs two arcs: one onto the circle through the goal, one along it)",
                TBGWarning,
                stacklevel=3,
            )
        st = self._st
        win = estimator.setup(st, self.noise, self.filter_gain, self.learn_slip, h, self.slip_lag)
        cap = 2 * (S.H_KEEP + 2) + win
        st[S.HCAP] = float(cap)
        if self._jit:
            self._hist = np.zeros(cap * S.H_ROW)
            self._ring = np.zeros(int(st[S.RCAP]) * S.R_ROW)
        else:
            self._hist = [0.0] * (cap * S.H_ROW)
            self._ring = [0.0] * (int(st[S.RCAP]) * S.R_ROW)
        estimator.reset(st)
        self._est_ready = True

    def _grow_history(self) -> None:
        """Twice the room for the command history (its live rows moved to the front)."""
        st = self._st
        h0, n = int(st[S.H0]), int(st[S.NH])
        cap = 2 * int(st[S.HCAP])
        live = self._hist[h0 * S.H_ROW : (h0 + n) * S.H_ROW]
        if self._jit:
            grown: Any = np.zeros(cap * S.H_ROW)
            grown[: n * S.H_ROW] = live
        else:
            grown = list(live) + [0.0] * ((cap - n) * S.H_ROW)
        self._hist = grown
        st[S.H0], st[S.HCAP] = 0.0, float(cap)

    def _odometry(
        self, wheels: tuple[float, float] | None, yaw_rate: float | None
    ) -> tuple[float, float]:
        """Measured ``(v, omega)`` from wheel speeds and/or a yaw rate."""
        st = self._st
        if wheels is not None:
            if self.robot is None:
                raise TBGInputError("wheels= needs robot=DifferentialDrive(...)")
            try:
                right, left = float(wheels[0]), float(wheels[1])
            except (TypeError, ValueError, IndexError):
                raise TBGInputError(
                    f"wheels must be (right, left) in rad/s, got {wheels!r}"
                ) from None
            v = 0.5 * self._radius * (right + left)
            w = self._radius * (right - left) / self._track * float(st[S.KW])
        else:
            v = float(st[S.KV]) * float(st[S.VP])
            w = 0.0
        if yaw_rate is not None:
            w = finite_float(yaw_rate, "yaw_rate")
        if not (math.isfinite(v) and math.isfinite(w)):
            raise TBGInputError(f"odometry must be finite, got wheels={wheels!r}")
        return v, w

    # -- after tf: re-trigger on a push ---------------------------------------------------
    def _corrections_afresh(self) -> None:
        """No corrective run in a row yet (on target, pushed anew, or a start)."""
        self._corrections = 0  # corrective runs in a row, none of them found on target
        self._stopped_at = math.nan  # the scaled error at which correcting stopped
        self._best_end = math.inf  # the closest end of the run and its corrections (scaled)

    def _correct(self, m: tuple[float, float, float]) -> bool:
        """Whether the pose ``m`` (goal frame) after ``tf`` starts a corrective run.

        Beyond the tolerance, unless ``max_corrections`` runs in a row have ended beyond it
        and this end is the closest of the run's and theirs, or ``3 max_corrections`` have
        (then not until the pose is within it, or more than twice as far off as where
        correcting stopped: a push). The error is scaled by the tolerance (the larger of
        position and heading)."""
        assert self.retrigger is not None
        e = max(math.hypot(m[0], m[1]) / self.retrigger[0], abs(wrap(m[2])) / self.retrigger[1])
        if e <= 1.0:
            self._corrections_afresh()
            return False
        if self._stopped_at == self._stopped_at:  # stopped: only a push re-starts
            if e <= 2.0 * self._stopped_at:
                return False
            self._corrections_afresh()
        n = self._corrections
        closest = e <= self._best_end  # (a run or corrective run has just ended here)
        self._best_end = min(self._best_end, e)
        if (n >= self.max_corrections and closest) or n >= 3 * self.max_corrections:
            self._stopped_at = e
            self._n_stopped += 1
            return False
        self._corrections += 1
        return True

    def _restart(self, t: float, m: tuple[float, float, float], h: float) -> None:
        """A new run from a pushed pose, its ``tf`` a whole number of samples."""
        tf = self._corrective_tf(m, h, self.tf_nominal)
        self.delay = 0.0
        kv, kw = self.kv, self.kw
        self._begin(t, *m, tf)
        self._st[S.KV], self._st[S.KW] = kv, kw  # the robot is the same one

    def _corrective_tf(
        self, m: tuple[float, float, float], h: float, default: float, least: float = 0.0
    ) -> float:
        """Length (s, whole periods ``h``, at least two) of a run after ``tf`` from the
        goal-frame pose ``m``: with limits the shortest within ``corrective_share`` of each
        (at least ``least``), else (or from a start the plan refuses: ``b1 = 0`` with
        ``beta < 3/4`` and a rate limit) ``default``."""
        want = default
        if self.limits is not None:
            lim = self._plan_limits(self.corrective_share)
            try:
                feasible = lim.shortest_tf(self._world(m), self._goal, self.beta, self.robot)
            except TBGInputError:
                feasible = 0.0
            if feasible > 0.0:
                want = max(feasible, least)
        return max(2, math.ceil(want / h * (1.0 - 1e-12))) * h

    def _side_step(self, t: float, h: float) -> bool:
        """The side-step after ``tf`` (``sidestep``): whether a run of it starts at ``t``.

        Its first run starts once the final alignment holds with the estimate (the last
        tick's, goal frame, predicted through the commands in flight) more than
        ``sidestep`` aside the goal's axis and its heading
        within ``SIDE_TURN`` of the goal's: to the nearest point of the axis from which
        that run turns by at most ``SIDE_TURN`` (the goal frame moves there for it); the
        second starts when the first has arrived: from where the robot is, onto the goal.
        """
        st = self._st
        if self._leg == 0:
            if st[S.HOLD] == 0.0 or self._sidesteps >= MAX_SIDESTEPS:
                return False
            # where the commands in flight take it (the estimate is of the measurement's time)
            x, y, th = self._ahead((float(st[S.EX]), float(st[S.EY]), float(st[S.ETH])), t)
            assert self.sidestep is not None
            if abs(y) <= self.sidestep or abs(wrap(th)) > SIDE_TURN:
                return False
            rt = self.retrigger
            if rt is not None and (math.hypot(x, y) > rt[0] or abs(wrap(th)) > rt[1]):
                return False  # beyond the tolerance: a corrective run's (``retrigger``)
            d = self._axis_point(x, y, th)
            if d is None:
                return False
            self._shift(d)
            self._leg, self._leg_shift = 1, d
            self._sidesteps += 1
            st[S.N_SIDE] += 1.0
        elif self._leg == 1:
            if t + self.latency < float(st[S.T0]) + float(st[S.TF]) * (1.0 - 1e-9):
                return False  # on its way to the axis
            self._shift(-self._leg_shift)
            self._leg = 2
        else:
            if t + self.latency < float(st[S.T0]) + float(st[S.TF]) * (1.0 - 1e-9):
                return False
            self._leg = 0  # arrived: the alignment again (and a second side-step if need be)
            return False
        m = self._ahead((float(st[S.EX]), float(st[S.EY]), float(st[S.ETH])), t)
        tf = self._corrective_tf(m, h, SIDE_RUN_TIME, SIDE_RUN_TIME)
        if tf <= self.latency:
            tf = (math.floor(self.latency / h) + 2) * h
        t_start, kv, kw = self.t0, self.kv, self.kw
        self._begin(t, *m, tf, keep=True)
        self.t0 = t_start  # (the arrival, ``tf``, moves on from the run's start)
        self._st[S.KV], self._st[S.KW] = kv, kw
        return True

    @staticmethod
    def _axis_point(x: float, y: float, th: float) -> float | None:
        """``d`` (m): the point ``(d, 0)`` of the goal's axis nearest the goal from which a
        run from the goal-frame pose ``(x, y, th)`` turns by at most ``SIDE_TURN`` (ahead of
        the goal or behind it, whichever is nearer); None: none within ``SIDE_AXIS_MAX``."""
        best: float | None = None
        for sign in (1.0, -1.0):
            d = max(SIDE_AXIS_MIN, 2.0 * math.hypot(x, y))
            while d <= SIDE_AXIS_MAX:
                if abs(wrap(th - 2.0 * math.atan2(y, x - sign * d))) <= SIDE_TURN:
                    if best is None or d < abs(best):
                        best = sign * d
                    break
                d *= 1.25
        return best

    def _shift(self, d: float) -> None:
        """Move the goal frame ``d`` m along the goal's heading (to the point ``(d, 0)``):
        every goal-frame position the loop holds (its estimate, reference, measurement ring)
        moves ``-d`` along x; the world goal moves ``d`` along its heading."""
        st = self._st
        st[S.EX] -= d
        st[S.RX] -= d
        ring = self._ring
        if ring is not None:
            n, cap, first = int(st[S.RN]), int(st[S.RCAP]), int(st[S.RS])
            for i in range(n):
                ring[((first + i) % cap) * S.R_ROW + 1] -= d
        gx, gy, gth = self._goal
        self._goal = (gx + d * self._c, gy + d * self._s, gth)
        st[S.GX], st[S.GY] = self._goal[0], self._goal[1]

    def _ahead(self, m: tuple[float, float, float], t: float) -> tuple[float, float, float]:
        """The goal-frame pose ``m`` measured at ``t`` (s), dead-reckoned through the
        commands in flight to ``t + latency``: where a new run's first command acts.

        A new run (a re-plan, a corrective run) is designed from there, as its reference
        starts there (the tick's estimate, predicted by the latency). Designed from ``m``
        instead, a start near ``b1 = 0`` (a lateral offset, a robot turning across the
        line to the goal) can lie on the other side of it: the branch latched from ``m``
        is then against the reference's own direction, and the sampled law's first arc
        in the latched direction swings the reference round (on the physics bench a 24 kg
        robot with two ticks of latency: 17 mm and 54 deg in one 20 ms tick, which started
        a second re-plan at once, and it ended 67 mm aside the goal)."""
        lat = self.latency
        if lat <= 0.0 or not self._est_ready:
            return m
        return estimator.propagate(self._st, self._hist, m[0], m[1], m[2], t, t + lat)

    def _plan_limits(self, share: float = 1.0) -> Limits:
        """The limits a run is planned within: ``headroom`` (times ``share``) of each."""
        assert self.limits is not None
        f = self.headroom * share
        return self.limits if f == 1.0 else self.limits.scaled(f)

    def _finish_off(self) -> bool:
        """Whether the estimate (the last tick's, goal frame) is more than
        ``FINISH_REPLAN`` m (or the declared noise's ``REPLAN_SIGMAS``) from a reference
        that has nearly arrived (not on a turn on the spot: its reference is the goal)."""
        st = self._st
        rx, ry = float(st[S.RX]), float(st[S.RY])
        dx, dy = float(st[S.EX]) - rx, float(st[S.EY]) - ry
        d2 = dx * dx + dy * dy
        tol = self._finish_tol
        if d2 <= tol * tol or st[S.R0] == 0.0:
            return False
        return rx * rx + ry * ry < FINISH_REF_FRACTION * FINISH_REF_FRACTION * d2

    def _replan(
        self, t: float, m: tuple[float, float, float], left: float, stretch: float = math.inf
    ) -> bool:
        """A new run from the goal-frame pose ``m`` at ``t`` (s) arriving ``left`` s later
        (later if the limits need it), the estimator's state kept (a push mid-run).

        ``stretch``: only if the limits let the new run arrive within ``stretch * left``.
        Returns whether it started one (not from a start the plan refuses: ``b1 = 0``
        with ``beta < 3/4`` and a wheel acceleration limit)."""
        want = left
        if self.limits is not None:
            lim = self._plan_limits()
            try:
                feasible = lim.shortest_tf(self._world(m), self._goal, self.beta, self.robot)
            except TBGInputError:
                return False
            if feasible > want:
                if feasible > stretch * want:
                    return False
                self.delay += feasible - want
                want = feasible
        self._replans += 1
        t_start = self.t0
        self._begin(t, *m, want, keep=True)
        # the run's clock starts now; the run itself (t0, and tf counted from it) is the
        # one started by start(), as when the governor re-times it
        self.t0 = t_start
        return True

    def hand_over(self, v: float, omega: float) -> None:
        """Take over a robot that is executing the command ``(v [m/s], omega [rad/s])``.

        The rate limits (``a_max``, ``alpha_max``, ``wheel_accel_max``) step from the
        previous command; a new controller taking over a moving robot (a changed robot
        model) is told it here, before its first :meth:`sample_command`, in its own terms
        (``omega`` of its own ``robot``'s track).
        """
        v, omega = finite_float(v, "v"), finite_float(omega, "omega")
        self._st[S.VP], self._st[S.WP] = v, omega

    def _world(self, m: tuple[float, float, float]) -> tuple[float, float, float]:
        x, y, th = m
        g = self._goal
        return g[0] + self._c * x - self._s * y, g[1] + self._s * x + self._c * y, th + g[2]
