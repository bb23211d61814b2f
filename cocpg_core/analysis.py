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
from typing import Optional

import numpy as np
from scipy.ndimage import uniform_filter1d

HYSTERESIS = 0.1  # fraction of the signal's range a crossing must clear
RANGE_PERCENTILES = (5.0, 95.0)  # robust range of a signal
MIN_STRIDE_FRACTION = 0.3  # crossings closer than this share of the median stride are spikes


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

    A Schmitt trigger: a crossing counts when ``x`` rises above ``level + band`` after having
    been below ``level - band``; its time is that of the last upward pass through ``level``
    before.  ``level`` defaults to the middle of the robust range of ``x``
    (``RANGE_PERCENTILES``); ``band`` is ``HYSTERESIS`` times that range, or three times the
    noise of ``x`` (the spread of its sample-to-sample changes) if that is larger.  Crossings
    less than ``MIN_STRIDE_FRACTION`` of the median stride after the previous one (a spike)
    are dropped.
    """
    t, x = _as_arrays(t, x)
    lo, hi = (float(v) for v in np.percentile(x, RANGE_PERCENTILES))
    if level is None:
        level = 0.5 * (lo + hi)
    d = np.diff(x)
    noise = 1.4826 * float(np.median(np.abs(d - np.median(d)))) / np.sqrt(2.0)
    band = max(HYSTERESIS * (hi - lo), 3.0 * noise)
    out = []
    armed = False
    last_up = None
    for i in range(len(x) - 1):
        if x[i] < level <= x[i + 1]:
            last_up = t[i] + (level - x[i]) / (x[i + 1] - x[i]) * (t[i + 1] - t[i])
        if x[i] < level - band:
            armed = True
        elif armed and x[i + 1] > level + band and last_up is not None:
            out.append(last_up)
            armed = False
    out = np.array(out)
    if len(out) > 2:
        med = float(np.median(np.diff(out)))
        keep = [out[0]]
        for c in out[1:]:
            if c - keep[-1] >= MIN_STRIDE_FRACTION * med:
                keep.append(c)
        out = np.array(keep)
    return out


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
