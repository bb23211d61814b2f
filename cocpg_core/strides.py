"""
Strides and peaks: the one toolkit every analysis, fit, evaluation and calibration uses.

Gait phase 0 is the maximum flexion of the right hip (docs/MODEL.md): :func:`stride_starts`
finds it in a sampled stream, :func:`refined_max` on the model's own cycle, and the sync
(cocpg_core/sync/events.py) causally in the measured hip.  Around it:

- :func:`level_crossings`: where a sampled signal rises through a level (fractional sample
  indices), for clean signals such as the model's;
- :func:`upward_crossings`: the same for measured signals, with a Schmitt trigger (noise
  adds no crossings) and a minimum stride length (a spike adds none);
- :func:`parabola_vertex` and :func:`parabola_top`: a maximum refined between samples, from
  three samples or by least squares over the samples near the top;
- :func:`gaps` and :func:`strides`: sampling gaps, and strides cut at phase 0, resampled over
  phase, with pauses, outlier strides and strides over gaps left out and counted.
"""

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np
from scipy.ndimage import uniform_filter1d

HYSTERESIS = 0.1  # fraction of the signal's range a crossing must clear
RANGE_PERCENTILES = (5.0, 95.0)  # robust range of a signal
MIN_STRIDE_FRACTION = 0.3  # crossings closer than this share of the median stride are spikes
PHASE_POINTS = 100  # points per stride when strides are resampled over phase
# A stride is kept when its duration lies within these multiples of the median stride (a
# pause, a stumble or a turn is not a stride of the gait being compared).
STRIDE_RANGE = (0.6, 1.5)
# Sampling gaps: an interval longer than GAP_FACTOR times the median sample interval, and
# at least GAP_MIN_S, is a gap (lost messages, a paused recording).
GAP_FACTOR = 5.0
GAP_MIN_S = 0.02


def check_signal(t, x) -> Tuple[np.ndarray, np.ndarray]:
    """Return ``t`` and ``x`` as float arrays; ValueError unless 1-D, finite, t increasing."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or x.shape != t.shape:
        raise ValueError(f't and x must be 1-D of equal length, got {t.shape} and {x.shape}')
    if len(t) < 3 or not np.all(np.diff(t) > 0.0):
        raise ValueError('t must hold at least 3 strictly increasing times')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise ValueError('t and x must be finite')
    return t, x


def level_crossings(x, level: float) -> np.ndarray:
    """Return the fractional sample indices at which ``x`` rises through ``level``."""
    x = np.asarray(x, dtype=float)
    i = np.nonzero((x[:-1] < level) & (x[1:] >= level))[0]
    return i + (level - x[i]) / (x[i + 1] - x[i])


def parabola_vertex(ym: float, y0: float, yp: float) -> float:
    """Return the offset (samples, within +-0.5 for a peak) of the vertex through 3 samples."""
    den = ym - 2.0 * y0 + yp
    return 0.0 if den == 0.0 else 0.5 * (ym - yp) / den


def refined_max(x, lo: int, hi: int) -> float:
    """Return the fractional index of the maximum of ``x[lo:hi + 1]``, refined by a parabola."""
    x = np.asarray(x)
    i0 = lo + int(np.argmax(x[lo:hi + 1]))
    i0 = min(max(i0, 1), len(x) - 2)
    return i0 + parabola_vertex(x[i0 - 1], x[i0], x[i0 + 1])


def parabola_top(t, x, tc: float) -> Optional[float]:
    """
    Return the time of the vertex of the least-squares parabola through samples ``(t, x)``.

    ``tc`` (a sample time near the top) centres the fit.  The vertex is kept within the
    samples' span; None when fewer than 3 samples or the parabola is not concave.
    """
    t = np.asarray(t, dtype=float)
    if len(t) < 3:
        return None
    u = t - tc
    c2, c1, _ = np.polyfit(u, np.asarray(x, dtype=float), 2)
    if not c2 < 0.0:
        return None
    return tc + min(max(-c1 / (2.0 * c2), u[0]), u[-1])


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
    t, x = check_signal(t, x)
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


def gap_threshold(t) -> float:
    """Return the sample interval (s) beyond which ``t`` has a gap."""
    return max(GAP_FACTOR * float(np.median(np.diff(t))), GAP_MIN_S)


def gaps(t) -> Tuple[np.ndarray, np.ndarray]:
    """Return the sampling gaps of ``t`` (:func:`gap_threshold`): their start and end times."""
    g = np.nonzero(np.diff(t) > gap_threshold(t))[0]
    return t[g], t[g + 1]


def stride_starts(t, angles) -> np.ndarray:
    """
    Return the times (s) of the right hip's maxima (column 0): gait phase 0 of each stride.

    One maximum within each stride of :func:`upward_crossings`, found on the signal smoothed
    over 2 % of the median stride (so that noise on a flat peak does not move it) and refined
    by the vertex of a parabola fitted to the raw samples within 1 % of a stride of it
    (:func:`parabola_top`: unbiased for a smooth peak, where smoothing alone moves the
    maximum of a skewed one).
    """
    t = np.asarray(t, float)
    angles = np.asarray(angles, float)
    up = upward_crossings(t, angles[:, 0])
    if len(up) < 2:
        return np.zeros(0)
    spacing = float(np.median(np.diff(t)))
    width = max(int(round(0.02 * np.median(np.diff(up)) / spacing)), 1)
    x = uniform_filter1d(angles[:, 0], width, mode='nearest')
    half = max(width // 2, 1)
    peaks = []
    for t0, t1 in zip(up[:-1], up[1:]):
        idx = np.nonzero((t >= t0) & (t < t1))[0]
        i = int(idx[np.argmax(x[idx])])
        lo, hi = max(i - half, 0), min(i + half + 1, len(t))
        top = parabola_top(t[lo:hi], angles[lo:hi, 0], t[i])
        peaks.append(t[i] if top is None else top)
    return np.array(peaks)


@dataclass(frozen=True)
class Strides:
    """The strides of a stream, cut at the right hip's maxima and resampled over phase."""

    samples: np.ndarray    # (m, points, 4) deg
    starts: np.ndarray     # (m,) s
    durations: np.ndarray  # (m,) s
    dropped: int           # strides left out: too short or long, or spanning a gap

    def __len__(self) -> int:
        """Return the number of strides kept."""
        return len(self.starts)

    @property
    def frequency(self) -> float:
        """Return one over the median stride kept: the stride frequency in Hz."""
        return 1.0 / float(np.median(self.durations))


def strides(t, angles, points: int = PHASE_POINTS, min_strides: int = 2) -> Strides:
    """
    Return every stride of ``angles`` (n, 4; deg) resampled over ``points`` phases.

    Strides run from one maximum of the right hip to the next (:func:`stride_starts`).  A
    stride whose duration is outside ``STRIDE_RANGE`` times the median, or that spans a
    sampling gap (:func:`gap_threshold`), is dropped and counted.  Raises ValueError if fewer
    than ``min_strides`` remain.
    """
    t = np.asarray(t, float)
    angles = np.asarray(angles, float)
    peaks = stride_starts(t, angles)
    found = max(len(peaks) - 1, 0)
    keep = []
    if found:
        dur = np.diff(peaks)
        med = float(np.median(dur))
        gap_from, gap_to = gaps(t)
        for i, (p0, d) in enumerate(zip(peaks[:-1], dur)):
            spans_gap = np.any((gap_to > p0) & (gap_from < p0 + d))
            if STRIDE_RANGE[0] * med <= d <= STRIDE_RANGE[1] * med and not spans_gap:
                keep.append(i)
    if len(keep) < min_strides:
        raise ValueError(f'need at least {min_strides} complete strides (right hip maximum to '
                         f'maximum), found {len(keep)}' +
                         (f' ({found - len(keep)} more left out: pauses, gaps or outliers)'
                          if found > len(keep) else ''))
    phase = np.arange(points) / points
    out = []
    for i in keep:
        tt = peaks[i] + phase * (peaks[i + 1] - peaks[i])
        out.append(np.column_stack([np.interp(tt, t, angles[:, j]) for j in range(4)]))
    keep = np.array(keep)
    return Strides(samples=np.array(out), starts=peaks[keep],
                   durations=peaks[keep + 1] - peaks[keep], dropped=found - len(keep))
