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

from . import analysis
from .strides import (GAP_FACTOR, GAP_MIN_S, gap_threshold, gaps, PHASE_POINTS,  # noqa: F401
                      STRIDE_RANGE, stride_starts, Strides, strides)

JOINTS = ('right_hip', 'left_hip', 'right_knee', 'left_knee')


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
