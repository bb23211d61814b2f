"""
Compare two gait streams (e.g. the generator's reference and the measured gait) stride by stride.

Alignment: each stream is cut into strides at the right hip's maximum flexion (gait phase 0
of docs/MODEL.md); every stride is resampled to ``PHASE_POINTS`` points of phase and the
strides are averaged.  The two mean strides are compared point by point, so a difference in
stride frequency (the generator runs at omega, the wearer at his own cadence) does not
accumulate into a growing lag.
"""

from dataclasses import dataclass
from typing import Dict, Tuple

import numpy as np
from scipy.ndimage import uniform_filter1d

from . import analysis

PHASE_POINTS = 100
JOINTS = ('right_hip', 'left_hip', 'right_knee', 'left_knee')


# A stride is kept when its duration lies within these multiples of the median stride (a
# pause, a stumble or a turn is not a stride of the gait being compared).
STRIDE_RANGE = (0.6, 1.5)
# Sampling gaps: an interval longer than GAP_FACTOR times the median sample interval, and
# at least GAP_MIN_S, is a gap (lost messages, a paused recording).
GAP_FACTOR = 5.0
GAP_MIN_S = 0.02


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

    One maximum within each stride of :func:`cocpg_core.analysis.upward_crossings`, found on
    the signal smoothed over 2 % of the median stride (so that noise on a flat peak does not
    move it) and refined by the vertex of a parabola fitted to the raw samples within 1 % of
    a stride of it.
    """
    t = np.asarray(t, float)
    angles = np.asarray(angles, float)
    up = analysis.upward_crossings(t, angles[:, 0])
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
        # The vertex of a parabola fitted to the raw samples around the smoothed maximum:
        # unbiased for a smooth peak (smoothing alone moves the maximum of a skewed one).
        lo, hi = max(i - half, 0), min(i + half + 1, len(t))
        if hi - lo >= 3:
            tt = t[lo:hi] - t[i]
            c2, c1, _ = np.polyfit(tt, angles[lo:hi, 0], 2)
            if c2 < 0.0:
                peaks.append(t[i] + min(max(-c1 / (2.0 * c2), tt[0]), tt[-1]))
                continue
        peaks.append(t[i])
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


def mean_stride(t, angles) -> Tuple[np.ndarray, int]:
    """Return the mean stride of ``angles`` (n, 4; deg) over phase, and the strides used."""
    s = strides(t, angles)
    return s.samples.mean(axis=0), len(s)


@dataclass(frozen=True)
class Comparison:
    """Per-joint differences (deg) between two mean strides, and the stream properties."""

    rms: Dict[str, float]
    max_abs: Dict[str, float]
    stride_frequency: Tuple[float, float]  # Hz: (reference, measured), from the right hip
    strides: Tuple[int, int]
    mean_reference: np.ndarray  # (PHASE_POINTS, 4) deg
    mean_measured: np.ndarray


def compare(t_ref, ref, t_meas, meas) -> Comparison:
    """Compare a reference and a measured stream (times in s, angles (n, 4) in deg)."""
    m_ref, n_ref = mean_stride(t_ref, ref)
    m_meas, n_meas = mean_stride(t_meas, meas)
    d = m_ref - m_meas
    return Comparison(
        rms={j: float(np.sqrt(np.mean(d[:, i] ** 2))) for i, j in enumerate(JOINTS)},
        max_abs={j: float(np.abs(d[:, i]).max()) for i, j in enumerate(JOINTS)},
        stride_frequency=(analysis.stride_frequency(t_ref, np.asarray(ref)[:, 0]),
                          analysis.stride_frequency(t_meas, np.asarray(meas)[:, 0])),
        strides=(n_ref, n_meas), mean_reference=m_ref, mean_measured=m_meas)
