"""
Gait quantities measured on sampled joint-angle signals (generated or recorded).

All functions take a time vector ``t`` (s, increasing) and signals sampled on it, and work
on any periodic signal, from the generator or from a recording.  Strides are found from the
signal itself: a stride starts where the signal crosses its mid-level upwards (with a
hysteresis of 10 % of its range, so that noise does not add crossings).  Level and range
come from the 5th and 95th percentiles, so that a transient (a start off the cycle, a
perturbation, a sensor spike) does not move the level at which strides are timed.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

HYSTERESIS = 0.1  # fraction of the signal's range a crossing must clear
RANGE_PERCENTILES = (5.0, 95.0)  # robust range of a signal


def _as_arrays(t, x):
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or x.shape != t.shape:
        raise ValueError(f't and x must be 1-D of equal length, got {t.shape} and {x.shape}')
    if len(t) < 3 or not np.all(np.diff(t) > 0.0):
        raise ValueError('t must hold at least 3 strictly increasing times')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise ValueError('t and x must be finite')
    return t, x


def upward_crossings(t, x, level: Optional[float] = None) -> np.ndarray:
    """
    Return the times (s) at which ``x`` crosses ``level`` upwards, linearly interpolated.

    ``level`` defaults to the middle of the robust range of ``x`` (``RANGE_PERCENTILES``).
    A crossing counts only after ``x`` has been below ``level - HYSTERESIS * range`` since
    the previous one.
    """
    t, x = _as_arrays(t, x)
    lo, hi = (float(v) for v in np.percentile(x, RANGE_PERCENTILES))
    if level is None:
        level = 0.5 * (lo + hi)
    band = HYSTERESIS * (hi - lo)
    below = x < level - band
    out = []
    armed = False
    idx = np.nonzero((x[:-1] < level) & (x[1:] >= level))[0]
    # Arm the detector at each sample below the band; fire at the next crossing.
    low_idx = np.nonzero(below)[0]
    j = 0
    for i in idx:
        while j < len(low_idx) and low_idx[j] <= i:
            armed = True
            j += 1
        if armed:
            w = (level - x[i]) / (x[i + 1] - x[i])
            out.append(t[i] + w * (t[i + 1] - t[i]))
            armed = False
    return np.array(out)


def stride_times(t, x) -> np.ndarray:
    """Return the durations (s) of the complete strides of ``x``."""
    return np.diff(upward_crossings(t, x))


def stride_frequency(t, x) -> float:
    """
    Return the stride frequency (Hz) of ``x``: complete strides over the time they span.

    Raises ValueError when fewer than two strides are found.
    """
    up = upward_crossings(t, x)
    if len(up) < 3:
        raise ValueError(f'need at least 2 complete strides, found {max(len(up) - 1, 0)}')
    return (len(up) - 1) / (up[-1] - up[0])


@dataclass(frozen=True)
class TimeRatio:
    """Shares of the stride of a hip signal; the median over the complete strides."""

    flexion: float    # share of the stride with the hip angle rising (thigh swinging forward)
    extension: float  # share with it falling (stance: the body moves forward over the leg)
    strides: int


def time_ratio(t, hip) -> TimeRatio:
    """
    Return the hip's time ratio: the shares of each stride it spends rising and falling.

    Per stride (between two upward crossings) the time from the minimum to the maximum is
    the flexion share; the rest, from the maximum to the next minimum, the extension share.
    The paper's "forward" share of 60 % (Section 4.2) is read as the extension share: it
    grows with b as Section 3.1.1 says, and human walking gives 63-65 % (docs/MODEL.md).
    """
    t, hip = _as_arrays(t, hip)
    up = upward_crossings(t, hip)
    if len(up) < 3:
        raise ValueError(f'need at least 2 complete strides, found {max(len(up) - 1, 0)}')
    shares = []
    for t0, t1 in zip(up[:-1], up[1:]):
        m = (t >= t0) & (t < t1)
        tt, xx = t[m], hip[m]
        if len(tt) < 4:
            continue
        i_max, i_min = int(np.argmax(xx)), int(np.argmin(xx))
        rise = (tt[i_max] - tt[i_min]) % (t1 - t0)
        shares.append(rise / (t1 - t0))
    if not shares:
        raise ValueError('strides too short for the sampling rate')
    flex = float(np.median(shares))
    return TimeRatio(flexion=flex, extension=1.0 - flex, strides=len(shares))


def forward_share(t, hip) -> float:
    """Return the hip forward share of the period (the extension share, see time_ratio)."""
    return time_ratio(t, hip).extension


def phase_differences(t, right, left) -> np.ndarray:
    """
    Return the per-stride phase (fraction of a stride, [0, 1)) by which ``left`` follows.

    For each complete stride of ``right``, the delay from its upward crossing to the next
    upward crossing of ``left``, divided by that stride's duration.  0.5 is anti-phase.
    """
    up_r = upward_crossings(t, right)
    up_l = upward_crossings(t, left)
    out = []
    for t0, t1 in zip(up_r[:-1], up_r[1:]):
        nxt = up_l[up_l >= t0]
        if len(nxt):
            out.append(((nxt[0] - t0) / (t1 - t0)) % 1.0)
    return np.array(out)


def phase_difference(t, right, left) -> float:
    """Return the circular mean of :func:`phase_differences` over all strides."""
    lags = phase_differences(t, right, left)
    if not len(lags):
        raise ValueError('need at least one complete stride of both signals')
    ang = 2.0 * np.pi * lags
    return float((np.arctan2(np.mean(np.sin(ang)), np.mean(np.cos(ang))) / (2.0 * np.pi)) % 1.0)
