"""
Gait quantities measured on sampled joint-angle signals (generated or recorded).

All functions take a time vector ``t`` (s, increasing) and signals sampled on it, and work
on any periodic signal, from the generator or from a recording.  Strides are found from the
signal itself: a stride starts where the signal crosses its mid-level upwards (a Schmitt
trigger, so that noise does not add crossings, and a minimum stride length, so that a spike
does not).  Level and range come from the 5th and 95th percentiles, so that a short
transient (a start off the cycle, a perturbation) does not move the level at which strides
are timed; a transient longer than about 5 % of the record still can: trim it first.
"""

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from .strides import (check_signal as _as_arrays, HYSTERESIS, MIN_STRIDE_FRACTION,  # noqa: F401
                      RANGE_PERCENTILES, upward_crossings)

# The Schmitt trigger and its constants live in strides.py (re-exported here).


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
    Extremes are found on the signal smoothed over 1 % of a stride.
    """
    t, hip = _as_arrays(t, hip)
    up = upward_crossings(t, hip)
    if len(up) < 3:
        raise ValueError(f'need at least 2 complete strides, found {max(len(up) - 1, 0)}')
    # Extremes are located on a copy smoothed over 1 % of a stride, so noise does not pick
    # them; the shares themselves are still measured on the sample times.
    width = max(int(round(0.01 * np.median(np.diff(up)) / np.median(np.diff(t)))), 1)
    hip = uniform_filter1d(hip, width, mode='nearest')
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
        inside = up_l[(up_l >= t0) & (up_l < t1)]
        if len(inside):  # a stride in which the left signal has no crossing is skipped
            out.append((inside[0] - t0) / (t1 - t0))
    return np.array(out)


def phase_difference(t, right, left) -> float:
    """Return the circular mean of :func:`phase_differences` over all strides."""
    lags = phase_differences(t, right, left)
    if not len(lags):
        raise ValueError('need at least one complete stride of both signals')
    ang = 2.0 * np.pi * lags
    return float((np.arctan2(np.mean(np.sin(ang)), np.mean(np.cos(ang))) / (2.0 * np.pi)) % 1.0)
