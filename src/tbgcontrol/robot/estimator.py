"""The pose estimate a robot loop feeds its law: commands sent, delay, slip gains, odometry.

:class:`Estimator` keeps the commands already sent (each acts ``latency`` s after it was
sent, held until the next one acts), and from them

* predicts the pose forward through the commands still in flight (latency compensation);
* dead-reckons between measurements, with the commanded arcs or, when given, with measured
  odometry (wheel speeds, a yaw rate), and blends each measurement in (a complementary
  filter of gain ``filter_gain`` under declared noise; the measurement itself without);
* learns the robot's effective speed and turn gains ``kv``, ``kw`` (motion = gain x
  command) by recursive least squares with forgetting from the measured poses against the
  commands that produced them: slip of a skid-steer robot, a wrong wheel radius or track.

Everything is plain Python floats: it runs on every tick of the loop.
"""

from __future__ import annotations

import math
from collections import deque

from .sampled_law import arc, wrap

#: bounds of the learned gains
KV_RANGE = (0.5, 1.5)
KW_RANGE = (0.15, 1.5)
#: the speed gain is learned only on commands whose turning radius exceeds this, m (a skid
#: steer turning on the spot moves its reference point without driving, and the speed gain
#: fell to its bound 0.5 on the bench's Husky)
CURVE_RADIUS = 0.5


class Estimator:
    """Pose estimate and slip gains from measurements and the commands sent.

    Parameters
    ----------
    latency : float
        Delay between sending a command and the robot acting on it, s (>= 0).
    noise : (float, float), optional
        Measurement standard deviations ``(sigma_xy [m], sigma_theta [rad])``.
    filter_gain : float
        Weight of a measurement under declared noise, in (0, 1].
    learn : bool
        Learn the effective gains ``kv``, ``kw``.
    period : float
        Nominal sample period, s (sets the learning window).
    """

    def __init__(
        self,
        latency: float,
        noise: tuple[float, float] | None,
        filter_gain: float,
        learn: bool,
        period: float,
    ) -> None:
        self.latency = latency
        self.noise = noise
        self.filter_gain = filter_gain if noise is not None else 1.0
        self.learn = learn
        sxy, sth = noise if noise is not None else (0.0, 0.0)
        # windows: one sample without noise; about 0.5 s with it, to average noise out.
        # Forgetting 0.95 per step (a memory of about 20 steps): a robot that lags its
        # commands (motor torque, inertia) moves less than commanded while a turn builds
        # up and more while it winds down; a shorter memory (0.8) read that lag as a gain
        # and swung kw over 0.15-1.5 on the physics bench's two-wheel robot
        self._win = 1 if noise is None else max(1, math.ceil(0.5 / period))
        self._lam = 0.95
        self._thr_w = max(1e-3, 4.0 * sth)  # rad of commanded turn over the window
        self._thr_v = max(1e-3, 4.0 * sxy)  # m of commanded travel over the window
        self._prior = 1e-4 if noise is None else 1e-3
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new run)."""
        # one row per command sent: (acts from [s], v_eff, w_eff, v_sent, w_sent,
        # integral of v_sent up to then [m], integral of w_sent [rad])
        self._h: list[tuple[float, float, float, float, float, float, float]] = []
        self.est: tuple[float, float, float] | None = None
        self.t_est = 0.0
        # measurements: (t, x, y, theta, integral of v_sent up to t, of w_sent)
        self._ring: deque[tuple[float, float, float, float, float, float]] = deque(
            maxlen=self._win + 1
        )
        self._odo: tuple[float, float, float] | None = None  # (t, v, omega) measured
        self.kv = 1.0
        self.kw = 1.0
        # least-squares sums, started at the prior (gain 1, weight _prior); the prior is
        # forgotten like any other data as measurements come in
        self._sv = self._svv = self._sw = self._sww = self._prior
        self.n_average = 0

    # -- the commands ---------------------------------------------------------------
    def record(self, t: float, v_sent: float, w_sent: float) -> None:
        """The command ``(v_sent, w_sent)`` was sent at ``t`` (s)."""
        hist = self._h
        start = t + self.latency
        if hist:
            p = hist[-1]
            dt = start - p[0]
            hist.append(
                (start, v_sent * self.kv, w_sent * self.kw, v_sent, w_sent,
                 p[5] + p[3] * dt, p[6] + p[4] * dt)
            )  # fmt: skip
            if len(hist) > 64:
                self._trim()
        else:
            hist.append((start, v_sent * self.kv, w_sent * self.kw, v_sent, w_sent, 0.0, 0.0))

    def _trim(self) -> None:
        """Drop the commands no propagation or learning window can reach any more."""
        hist = self._h
        keep = self.t_est
        if self._ring and self._ring[0][0] < keep:
            keep = self._ring[0][0]
        j = 0
        while j < len(hist) - 2 and hist[j + 1][0] <= keep:
            j += 1
        if j:
            del hist[:j]

    def _index(self, t: float) -> int:
        """Index of the command acting at ``t`` (-1 before the first)."""
        hist = self._h
        j = len(hist) - 1
        while j >= 0 and hist[j][0] > t:
            j -= 1
        return j

    def propagate(
        self, p: tuple[float, float, float], ta: float, tb: float
    ) -> tuple[float, float, float]:
        """Dead-reckon pose ``p`` from ``ta`` to ``tb`` (s) through the effective commands."""
        hist = self._h
        n = len(hist)
        j = self._index(ta)
        x, y, th = p
        if j < 0:
            j = 0
        while j < n:
            row = hist[j]
            s0 = row[0]
            if s0 >= tb:
                break
            s1 = hist[j + 1][0] if j + 1 < n else tb
            a = ta if ta > s0 else s0
            b = tb if tb < s1 else s1
            if b > a:
                x, y, th = arc(x, y, th, row[1], row[2], b - a)
            j += 1
        return x, y, th

    def _sent(self, t: float) -> tuple[float, float]:
        """Integrals of the sent ``v`` (m) and ``omega`` (rad) from the first command to ``t``."""
        j = self._index(t)
        if j < 0:
            return 0.0, 0.0
        row = self._h[j]
        dt = t - row[0]
        return row[5] + row[3] * dt, row[6] + row[4] * dt

    # -- the measurements -------------------------------------------------------------
    def update(
        self,
        t: float,
        m: tuple[float, float, float],
        learn_now: bool,
        average: bool,
        odo: tuple[float, float] | None = None,
    ) -> tuple[float, float, float]:
        """Take the measurement ``m`` (goal frame) at ``t``; return the estimate at ``t``.

        ``learn_now`` allows a gain update; ``average`` (after arrival, robot holding) turns
        the filter into a running mean of the measurements. ``odo`` is measured
        ``(v [m/s], omega [rad/s])`` at ``t``, or None.
        """
        ring = self._ring
        est = self.est
        iv = iw = 0.0
        if self.learn:  # the sent commands' integrals up to t (as _sent, inline: every tick)
            hist = self._h
            j = len(hist) - 1
            while j >= 0 and hist[j][0] > t:
                j -= 1
            if j >= 0:
                row = hist[j]
                dt = t - row[0]
                iv, iw = row[5] + row[3] * dt, row[6] + row[4] * dt
        if est is None:
            self.est = m
            self.t_est = t
            ring.append((t, m[0], m[1], m[2], iv, iw))
            if odo is not None:
                self._odo = (t, odo[0], odo[1])
            return m
        if learn_now and self.learn and len(ring) >= self._win:
            old = ring[-self._win]
            self._learn(m, old[1], old[2], old[3], iv - old[4], iw - old[5])
        ring.append((t, m[0], m[1], m[2], iv, iw))
        k = self.filter_gain
        if average and self.noise is not None:
            self.n_average += 1
            k = 1.0 / (1.0 / k + self.n_average)
            if k < 0.02:
                k = 0.02
        if k >= 1.0:
            new = m
        else:
            o = self._odo
            if odo is not None and o is not None:
                dt = t - self.t_est
                pred = arc(*est, 0.5 * (o[1] + odo[0]), 0.5 * (o[2] + odo[1]), dt)
            else:
                pred = self.propagate(est, self.t_est, t)
            new = (
                pred[0] + k * (m[0] - pred[0]),
                pred[1] + k * (m[1] - pred[1]),
                pred[2] + k * wrap(m[2] - pred[2]),
            )
        if odo is not None:
            self._odo = (t, odo[0], odo[1])
        self.est = new
        self.t_est = t
        return new

    def _learn(
        self,
        m: tuple[float, float, float],
        xa: float,
        ya: float,
        tha: float,
        ivb: float,
        iwb: float,
    ) -> None:
        """One least-squares step: the measured motion from ``(xa, ya, tha)`` to ``m`` against
        the sent commands' integrals over the same window (``ivb`` m, ``iwb`` rad)."""
        lam = self._lam
        dth = m[2] - tha
        if not -3.0 < dth < 3.0:  # wrap is the identity there
            dth = wrap(dth)
        thr = self._thr_w
        if iwb > thr or iwb < -thr:
            self._sw = lam * self._sw + iwb * dth
            self._sww = lam * self._sww + iwb * iwb
            kw = self._sw / self._sww
            self.kw = KW_RANGE[0] if kw < KW_RANGE[0] else KW_RANGE[1] if kw > KW_RANGE[1] else kw
        aiv = ivb if ivb >= 0.0 else -ivb
        aiw = iwb if iwb >= 0.0 else -iwb
        if aiv > self._thr_v and -0.05 < dth < 0.05 and aiw * CURVE_RADIUS < aiv:
            # travel along the arc: its chord projected on the start heading, / sinc(dth)
            # (not while turning fast: a point off the turning centre then moves without
            # driving, and would pass for speed)
            proj = (m[0] - xa) * math.cos(tha) + (m[1] - ya) * math.sin(tha)
            if -1e-4 < dth < 1e-4:
                dist = proj * (1.0 + dth * dth / 6.0)
            elif -3.0 < dth < 3.0:
                dist = proj * dth / math.sin(dth)
            else:
                return
            self._sv = lam * self._sv + ivb * dist
            self._svv = lam * self._svv + ivb * ivb
            kv = self._sv / self._svv
            self.kv = KV_RANGE[0] if kv < KV_RANGE[0] else KV_RANGE[1] if kv > KV_RANGE[1] else kv
