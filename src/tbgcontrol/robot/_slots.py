"""Slots of the robot loop's state vector (one flat float array, see :mod:`._tick`).

The loop's state lives in one flat sequence of floats ``S`` (a numpy array when the tick is
compiled, a Python list otherwise), so that one compiled call does a whole tick. Flags are
0.0 / 1.0, counters are whole floats. The slots are named here once.
"""

from __future__ import annotations

from .limits import C_SIZE

# fmt: off
(
    # the run: fixed at start
    TF, T0, LAT, R0, A0, WANT, CAPV, CAPW, TIE, TRACK, NOISY, SXY, STH, RTERM, FBT, ALIGNT,
    LEARNREF, B1F, GOVE,
    # the clock of the run (clock.table_gain's constants)
    CA, CGAM, CBETA, CAB, CINV, CH,
    # the goal frame
    GX, GY, GTH, GC, GS,
    # the phases: reference, feedback gain, holding, previous command, the xi cache
    HASREF, RX, RY, RTH, RTAU, RVC, RWC, KH, K, HOLD, VP, WP,
    # the governor: the longest run it may stretch to (s), the last deviation from the
    # reference (m), the one before (m) and their recent average (m), the fraction of
    # recent commands the clamp held
    GOVX, DEVP, DEVQ, DEVA, SATT,
    C1T, C1X, C1O, C2T, C2X, C2O,
    # counters (stats)
    N_CALLS, N_FALLBACK, N_SCANNED, N_BOUNDED, N_SAT, N_YIELD, N_TERM, N_ALIGN, N_GOV, N_SIDE,
    # the estimator: parameters
    E_FG, E_LEARN, E_WIN, E_LAM, E_THRW, E_THRV, E_LAGMAX,
    # the estimator: estimate, odometry, gains, least-squares sums
    E_HAS, EX, EY, ETH, E_T, O_HAS, O_T, O_V, O_W, KV, KW, NAVG,
    # the estimator: least-squares sums of the speed (V..) and turn (W..) gains
    V11, VB1, W11, WB1,
    # the command history H (rows of H_ROW) and the measurement ring R (rows of R_ROW)
    H0, NH, HCAP, RS, RN, RCAP,
    # the clamp (HASCL, then C_SIZE parameters from CL, laid out as limits.C_V ..)
    HASCL, CL,
) = range(94)
# fmt: on

#: length of the state vector
SIZE = CL + C_SIZE
#: floats per row of the command history: acts from (s), v_eff, w_eff, v_sent, w_sent,
#: integral of v_sent up to then (m), integral of w_sent (rad)
H_ROW = 7
#: floats per row of the measurement ring: t, x, y, theta, integrals of v_sent and w_sent,
#: and the sent v and w acting just before t
R_ROW = 8
#: the history is trimmed when it holds more rows than this
H_KEEP = 64

#: names of the counters in ``stats``, with their slots
COUNTERS = (
    ("calls", N_CALLS),
    ("fallback", N_FALLBACK),
    ("scanned", N_SCANNED),
    ("bounded", N_BOUNDED),
    ("saturated", N_SAT),
    ("rate_yield", N_YIELD),
    ("terminal", N_TERM),
    ("align", N_ALIGN),
    ("governed", N_GOV),
    ("sidesteps", N_SIDE),
)
