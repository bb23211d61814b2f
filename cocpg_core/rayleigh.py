"""
The paper's baseline: a CPG of Rayleigh oscillators (ROCPG, Eq. 28; de Pina Filho et al. 2005).

Eq. 28 is read as the self-excited Rayleigh oscillator (MODEL-NOTES.md; the printed sign and
the ``x`` in it are garbled)::

    y'' - d (l - y'^2) y' + k^2 y = 0,    paper: d = 0.14, l = 0.013, k = 1.

Scaling ``y = sqrt(l) Y / k`` and ``s = k t`` gives ``Y'' - mu (1 - Y'^2) Y' + Y = 0`` with
``mu = d l / k``: the waveform over a stride depends on ``mu`` alone (0.0018 for the
paper's values: a sinusoid), and for every ``mu`` the cycle is symmetric under
``Y -> -Y`` shifted by half a period, so its rise and fall take the same time (the 50 % the
paper reports).  To turn it into joint angles exactly as the COCPG is, the state
``(y, y')`` takes the place of ``(x1, x2)`` in the COCPG's output map (hip = x1 / d11 + P,
knee map of Eq. 27; :func:`cocpg_core.model.map_angles`), the left leg follows the right one
by half a stride (the anti-phase lock of a coupled pair), and the stride frequency is set
to omega.  :mod:`cocpg_core.fit` fits it with the same procedure as the COCPG.
"""

from dataclasses import dataclass

import numpy as np

from .integrate import plain_rk4_step

PAPER = {'d': 0.14, 'l': 0.013, 'k': 1.0}
STEPS_PER_PERIOD = 400
PERIODS = 25


@dataclass(frozen=True)
class RayleighCycles:
    """Cycles of ``n`` oscillators: states (n, points, 4) over phase, periods (time units)."""

    states: np.ndarray
    period: np.ndarray
    ok: np.ndarray


def _field(y, v, d, lev, k):
    return v, d * (lev - v * v) * v - k * k * y


def rayleigh_cycles(d, l: float = PAPER['l'], k: float = PAPER['k'],  # noqa: E741 - Eq. 28
                    points: int = 100) -> RayleighCycles:
    """
    Return the limit cycles of Eq. 28 for each value in ``d`` (vectorised RK4).

    Each oscillator starts on the small-``mu`` cycle (y = 0, y' = sqrt(4 l / 3)) and runs
    ``PERIODS`` periods of ``2 pi / k``; the last complete period, from one maximum of y
    (phase 0) to the next, is resampled at ``points`` phases.  Columns: right ``(y, y')``,
    then the same half a period later for the left leg.
    """
    d = np.atleast_1d(np.asarray(d, dtype=float))
    n = len(d)
    h = 2.0 * np.pi / k / STEPS_PER_PERIOD
    y = np.zeros(n)
    v = np.full(n, np.sqrt(4.0 * l / 3.0))
    keep = 3 * STEPS_PER_PERIOD
    total = PERIODS * STEPS_PER_PERIOD
    tail = np.empty((keep, 2, n))

    def fun(z):
        return np.array(_field(z[0], z[1], d, l, k))

    for i in range(total):
        if i >= total - keep:
            tail[i - (total - keep)] = (y, v)
        y, v = plain_rk4_step(fun, np.array((y, v)), h)
    states = np.zeros((n, points, 4))
    period = np.full(n, np.nan)
    ok = np.all(np.isfinite(tail), axis=(0, 1))
    idx = np.arange(keep)
    for i in np.nonzero(ok)[0]:
        yy, vv = tail[:, 0, i], tail[:, 1, i]
        # Maxima of y are the downward zero crossings of y'.
        j = np.nonzero((vv[:-1] > 0.0) & (vv[1:] <= 0.0))[0]
        if len(j) < 2:
            ok[i] = False
            continue
        peaks = j + vv[j] / (vv[j] - vv[j + 1])
        p0, p1 = peaks[-2], peaks[-1]
        steps = p1 - p0
        for col, shift in ((0, 0.0), (2, 0.5)):
            grid = p0 + ((np.arange(points) / points + shift) % 1.0) * steps
            states[i, :, col] = np.interp(grid, idx, yy)
            states[i, :, col + 1] = np.interp(grid, idx, vv)
        period[i] = steps * h
    return RayleighCycles(states=states, period=period, ok=ok)
