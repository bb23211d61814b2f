"""
Locked cycles of many shapes at once: RK4 vectorised over candidate parameter sets.

The fit (:mod:`cocpg_core.fit`) scores hundreds of shapes ``(a, b, c, gamma, sigma, k)``;
finding each one's anti-phase locked cycle with :func:`cocpg_core.cycle.compute_locked_cycle`
costs 0.1-0.3 s of scalar Python.  Here the same three steps run on numpy arrays with one
entry per candidate, so the interpreter's cost is paid once per step for all of them:

1. The uncoupled period ``T1`` of each shape: one oscillator from the top of its cardioid
   (the point (0, x2 > 0) where F = 0), with a step of ``0.1 / L`` (L the stiffness bound
   there), until it is back on the x2 axis.
2. The coupled model from the right oscillator at the top and the left one half a period
   behind, with ``STEPS_PER_PERIOD`` steps per ``T1``, for ``PERIODS`` periods.
3. The last complete period, cut at the maximum of x1 (gait phase 0, as in
   :class:`~cocpg_core.cycle.LockedCycle`), resampled at ``points`` phases.

A candidate whose lag between the hips still moves by more than ``LOCK_TOLERANCE`` over the
last two periods, or whose state is not finite, is flagged ``ok = False``.  The cycles agree
with the scalar calibration to about 1e-3 of their width (tests/test_fit.py).
"""

from dataclasses import dataclass

import numpy as np

from .cycle import point_on_cycle
from .integrate import plain_rk4_step
from .model import field, oscillator_field, oscillator_stiffness
from .strides import level_crossings, refined_max

STEPS_PER_PERIOD = 240
PERIODS = 10
LOCK_TOLERANCE = 2e-3
MAX_SOLO_STEPS = 20000
SOLO_LAMBDA = 0.1  # h * L of the period search: T1 only sets the step of the coupled run


@dataclass(frozen=True)
class BatchCycles:
    """Locked cycles of ``n`` shapes: states (n, points, 4) over phase, periods, lags."""

    states: np.ndarray
    period: np.ndarray     # model time
    left_lag: np.ndarray   # phase by which the left hip follows (0.5 = anti-phase)
    ok: np.ndarray         # bool: locked and finite


def _rk4(y, h, p):
    # model.field broadcasts: the shape parameters may be arrays, one entry per candidate.
    return plain_rk4_step(lambda z: field(z, p), y, h)


def _solo_periods(top, a, b, c, gamma, k):
    """Uncoupled period of each shape, and the state half a period after the top."""
    n = len(a)
    x1 = np.zeros(n)
    x2 = top.copy()
    h = SOLO_LAMBDA / oscillator_stiffness(x1, x2, a, b, c, gamma, k)
    period = np.full(n, np.nan)
    half = np.full((2, n), np.nan)
    going_up = oscillator_field(x1, x2, a, b, c, gamma, k)[0] > 0.0
    zeros = np.zeros(n)
    for i in range(1, MAX_SOLO_STEPS):
        y = _rk4(np.stack([x1, x2, zeros, zeros]), h, (a, b, c, gamma, zeros, k))
        y1, y2 = y[0], y[1]
        crossed = np.where(going_up, (x1 < 0.0) & (y1 >= 0.0), (x1 > 0.0) & (y1 <= 0.0))
        # The first crossing of the x1 = 0 axis in the other direction is the bottom
        # (about half a period); the first one in the starting direction closes the loop.
        back = np.where(going_up, (x1 > 0.0) & (y1 <= 0.0), (x1 < 0.0) & (y1 >= 0.0))
        fresh = back & np.isnan(half[0])
        half[:, fresh] = y[:2, fresh]
        done = crossed & (i > 10) & np.isnan(period)
        period[done] = (h * (i - 1 + x1 / (x1 - y1)))[done]
        x1, x2 = y1, y2
        if not np.isnan(period).any():
            break
    return period, half


def locked_cycles(shapes, points: int = 100) -> BatchCycles:
    """
    Return the anti-phase locked cycles of ``shapes`` (array (n, 6) of a, b, c, gamma, sigma, k).

    ``states[i, j]`` is the state at gait phase ``j / points``; phase 0 is the maximum of x1.
    """
    shapes = np.atleast_2d(np.asarray(shapes, dtype=float))
    a, b, c, gamma, sigma, k = shapes.T
    n = len(a)
    top = np.array([point_on_cycle(ai, bi, ci)[1] for ai, bi, ci in zip(a, b, c)])
    period1, half = _solo_periods(top, a, b, c, gamma, k)
    ok = np.isfinite(period1) & np.all(np.isfinite(half), axis=0)
    period1 = np.where(ok, period1, 1.0)
    half = np.where(ok, half, 0.0)
    h = period1 / STEPS_PER_PERIOD
    y = np.stack([np.zeros(n), top, half[0], half[1]])
    p = (a, b, c, gamma, sigma, k)
    total = STEPS_PER_PERIOD * PERIODS
    keep = 3 * STEPS_PER_PERIOD
    tail = np.empty((keep + 1, 4, n))
    with np.errstate(all='ignore'):
        for i in range(total):
            if i >= total - keep:
                tail[i - (total - keep)] = y
            y = _rk4(y, h, p)
        tail[keep] = y
    ok &= np.all(np.isfinite(tail), axis=(0, 1))
    states = np.zeros((n, points, 4))
    period = np.full(n, np.nan)
    lag = np.full(n, np.nan)
    for i in np.nonzero(ok)[0]:
        res = _cut_period(tail[:, :, i], h[i], points)
        if res is None:
            ok[i] = False
            continue
        states[i], period[i], lag[i] = res
    return BatchCycles(states=states, period=period, left_lag=lag, ok=ok)


def _cut_period(tr, h, points):
    """Cut the last complete period out of ``tr`` (steps, 4); None if it has not locked."""
    level = 0.5 * (tr[:, 0].max() + tr[:, 0].min())
    up_r = level_crossings(tr[:, 0], level)
    up_l = level_crossings(tr[:, 2], level)
    if len(up_r) < 3 or len(up_l) < 2:
        return None
    lags = []
    for r0, r1 in zip(up_r[:-1], up_r[1:]):
        inside = up_l[(up_l >= r0) & (up_l < r1)]
        if not len(inside):
            return None
        lags.append((inside[0] - r0) / (r1 - r0))
    if abs(lags[-1] - lags[-2 if len(lags) > 1 else -1]) > LOCK_TOLERANCE:
        return None
    steps = up_r[-1] - up_r[-2]
    lo, hi = int(np.floor(up_r[-2])), int(np.ceil(up_r[-1]))
    t0 = refined_max(tr[:, 0], lo, hi)
    if t0 - steps < 0.0:
        t0 += steps
    if t0 > len(tr) - 1:
        return None
    grid = t0 - steps + np.arange(points) / points * steps
    idx = np.arange(len(tr))
    states = np.column_stack([np.interp(grid, idx, tr[:, j]) for j in range(4)])
    return states, steps * h, float(lags[-1])
