"""
Metrics of a reference stream against a measured one: errors, time ratio, phase, frequency.

Two alignments, because they answer two questions (both are reported):

- ``per_stride``: each stream is cut into strides at the right hip's maximum flexion (gait
  phase 0); each measured stride is paired with the reference stride that starts nearest
  to it (within half a stride), both are resampled over phase and compared point by point.
  This is the error of the *shape* of each stride, whatever the cadence: what a controller
  tracking the reference at the wearer's phase sees.
- ``single_lag``: one time shift for the whole run (the one that minimises the squared
  difference of the two hips, searched within half a stride either way: the hips set the
  gait phase, as for ``per_stride``); then the
  samples are compared in time.  This also counts drift in cadence: a reference at a fixed
  frequency that differs from the wearer's drifts out of phase and the error grows.

``mean_stride`` (the mean strides over phase compared, as :mod:`cocpg_core.compare`) is
given as well.  Errors are in degrees, per joint: RMS and maximum absolute.
"""

from typing import Dict, Optional

import numpy as np

from . import analysis
from .compare import JOINTS, strides

LAG_STEP = 0.005  # s, coarse grid of the single-lag search
FINE_LAG_STEP = 1e-4  # s, its refinement


def _per_joint(values) -> Dict[str, float]:
    return {j: float(v) for j, v in zip(JOINTS, values)}


def stream_stats(t, angles) -> Dict[str, object]:
    """Return stride frequency (Hz), hip time ratios, left/right phase and stride count."""
    t = np.asarray(t, float)
    angles = np.asarray(angles, float)
    out = {}
    tr = [analysis.time_ratio(t, angles[:, j]) for j in (0, 1)]
    out['stride_frequency_hz'] = analysis.stride_frequency(t, angles[:, 0])
    out['forward_share'] = {'right_hip': tr[0].extension, 'left_hip': tr[1].extension}
    out['flexion_share'] = {'right_hip': tr[0].flexion, 'left_hip': tr[1].flexion}
    out['phase_difference'] = analysis.phase_difference(t, angles[:, 0], angles[:, 1])
    out['strides'] = int(len(strides(t, angles)[0]))
    return out


def per_stride(t_ref, ref, t_meas, meas) -> Dict[str, object]:
    """Errors of stride pairs aligned at phase 0 (see the module); also returns the pairs."""
    s_ref, start_ref = strides(t_ref, ref)
    s_meas, start_meas = strides(t_meas, meas)
    period = float(np.median(np.diff(start_meas))) if len(start_meas) > 1 else 1.0
    diffs = []
    for i, t0 in enumerate(start_meas):
        j = int(np.argmin(np.abs(start_ref - t0)))
        if abs(start_ref[j] - t0) <= 0.5 * period:
            diffs.append(s_ref[j] - s_meas[i])
    if not diffs:
        raise ValueError('the reference and the measured streams do not overlap in time')
    d = np.array(diffs)
    return {'rms': _per_joint(np.sqrt(np.mean(d ** 2, axis=(0, 1)))),
            'max_abs': _per_joint(np.abs(d).max(axis=(0, 1))),
            'strides': len(d), 'differences': d}


def _lag_cost(t_ref, ref, t_meas, meas, lag):
    tt = t_meas + lag
    m = (tt >= t_ref[0]) & (tt <= t_ref[-1])
    # At least half of the shorter stream must overlap.
    if not m.any() or (tt[m][-1] - tt[m][0]) < 0.5 * min(np.ptp(t_ref), np.ptp(t_meas)):
        return np.inf, m, None
    r = np.column_stack([np.interp(tt[m], t_ref, ref[:, j]) for j in range(4)])
    d = r - meas[m]
    return float(np.mean(d[:, :2] ** 2)), m, d


def single_lag(t_ref, ref, t_meas, meas, max_lag: Optional[float] = None) -> Dict[str, object]:
    """
    Errors after one time shift for the whole run: ``ref(t + lag)`` against ``meas(t)``.

    ``max_lag`` defaults to half the measured stride period.
    """
    t_ref, ref = np.asarray(t_ref, float), np.asarray(ref, float)
    t_meas, meas = np.asarray(t_meas, float), np.asarray(meas, float)
    if max_lag is None:
        max_lag = 0.5 / analysis.stride_frequency(t_meas, meas[:, 0])
    n = int(max_lag / LAG_STEP)
    lags = LAG_STEP * np.arange(-n, n + 1)
    costs = [_lag_cost(t_ref, ref, t_meas, meas, lag)[0] for lag in lags]
    best = float(lags[int(np.argmin(costs))])
    fine = best + FINE_LAG_STEP * np.arange(-50, 51)
    costs = [_lag_cost(t_ref, ref, t_meas, meas, lag)[0] for lag in fine]
    best = float(fine[int(np.argmin(costs))])
    cost, m, d = _lag_cost(t_ref, ref, t_meas, meas, best)
    if d is None:
        raise ValueError('the reference and the measured streams do not overlap in time')
    return {'lag_s': best, 'rms': _per_joint(np.sqrt(np.mean(d ** 2, axis=0))),
            'max_abs': _per_joint(np.abs(d).max(axis=0)), 'samples': int(m.sum()),
            'differences': d, 'times': t_meas[m]}


def evaluate(t_ref, ref, t_meas, meas) -> Dict[str, object]:
    """
    Compare a reference stream with a measured one (times s, angles (n, 4) deg).

    Returns a dict: ``per_stride``, ``single_lag`` and ``mean_stride`` errors (RMS, max per
    joint, deg; the strides or samples they use) and the ``reference`` and ``measured``
    stream statistics of :func:`stream_stats`.  Arrays of differences are under keys that
    :func:`summary` leaves out of JSON.
    """
    ps = per_stride(t_ref, ref, t_meas, meas)
    sl = single_lag(t_ref, ref, t_meas, meas)
    m_ref = strides(t_ref, ref)[0].mean(axis=0)
    m_meas = strides(t_meas, meas)[0].mean(axis=0)
    d = m_ref - m_meas
    return {'per_stride': ps, 'single_lag': sl,
            'mean_stride': {'rms': _per_joint(np.sqrt(np.mean(d ** 2, axis=0))),
                            'max_abs': _per_joint(np.abs(d).max(axis=0)),
                            'mean_reference': m_ref, 'mean_measured': m_meas},
            'reference': stream_stats(t_ref, ref), 'measured': stream_stats(t_meas, meas)}


def summary(result) -> Dict[str, object]:
    """Return ``result`` without its arrays: plain numbers for JSON."""
    if isinstance(result, dict):
        return {k: summary(v) for k, v in result.items() if not isinstance(v, np.ndarray)}
    return result
