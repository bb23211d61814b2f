"""
Metrics of a reference stream against a measured one: errors, time ratio, phase, frequency.

Two alignments, because they answer two questions (both are reported):

- ``per_stride``: the measured stream is cut into strides at the right hip's maximum
  flexion (:func:`cocpg_core.strides.strides`: pauses, outlier strides and strides over a
  sampling gap are left out); for each stride, the reference is shifted in time by the lag
  that best matches that stride's hips (searched within half a stride either way) and the
  samples of the stride are compared.  One lag per stride: this is the error of the shape of
  each stride, wherever and however fast the reference happens to be; the stride-to-stride
  variability of the wearer still counts.
- ``single_lag``: one time shift for the whole run (the one that best matches the hips over
  the run, searched the same way); then all samples are compared.  A reference at a fixed
  frequency that differs from the wearer's cadence drifts out of phase and pays for it here.

Samples of the reference are interpolated linearly; a reference sample interval longer than
:func:`cocpg_core.strides.gap_threshold` is a gap, and measured samples that would need it
are left out (and counted).  Errors are in degrees, per joint: RMS and maximum absolute.
``mean_stride`` holds the two streams' mean strides over phase (each cut at its own right
hip maxima), for plots.
"""

from typing import Dict, Optional

import numpy as np

from . import analysis
from .compare import JOINTS
from .strides import gaps, Strides, strides

LAG_STEP = 0.005  # s, coarse grid of the lag searches
FINE_LAG_STEP = 1e-4  # s, their refinement
MIN_STRIDES = 5  # complete strides a stream needs to be evaluated


def _per_joint(values) -> Dict[str, float]:
    return {j: float(v) for j, v in zip(JOINTS, values)}


def _strides(t, angles, st: Optional[Strides]) -> Strides:
    return st if st is not None else strides(t, angles, min_strides=MIN_STRIDES)


def stream_stats(t, angles, st: Optional[Strides] = None) -> Dict[str, object]:
    """
    Return stride frequency (Hz), hip time ratios, left/right phase and stride count.

    The stride frequency is one over the median stride kept by
    :func:`cocpg_core.strides.strides` (so a pause does not lower it).
    """
    t = np.asarray(t, float)
    angles = np.asarray(angles, float)
    st = _strides(t, angles, st)
    tr = [analysis.time_ratio(t, angles[:, j]) for j in (0, 1)]
    return {'stride_frequency_hz': st.frequency,
            'forward_share': {'right_hip': tr[0].extension, 'left_hip': tr[1].extension},
            'flexion_share': {'right_hip': tr[0].flexion, 'left_hip': tr[1].flexion},
            'phase_difference': analysis.phase_difference(t, angles[:, 0], angles[:, 1]),
            'strides': len(st), 'strides_left_out': st.dropped}


class _Reference:
    """A reference stream to sample at shifted times, knowing where its gaps are."""

    def __init__(self, t, angles):
        self.t = np.asarray(t, float)
        self.angles = np.asarray(angles, float)
        self.gap_from, self.gap_to = gaps(self.t)

    def valid(self, tt):
        """Return which times ``tt`` the reference covers (inside, not in a gap)."""
        ok = (tt >= self.t[0]) & (tt <= self.t[-1])
        for a, b in zip(self.gap_from, self.gap_to):
            ok &= ~((tt > a) & (tt < b))
        return ok

    def at(self, tt, joints=range(4)):
        return np.stack([np.interp(tt, self.t, self.angles[:, j]) for j in joints], axis=-1)


def _best_lag(ref: _Reference, tm, hips, max_lag):
    """Return the lag (s) within +-max_lag that best matches ``hips`` at times ``tm``."""
    def cost(lags):
        tt = tm[None, :] + lags[:, None]
        ok = ref.valid(tt)
        d = ref.at(tt, (0, 1)) - hips[None, :, :]
        cover = ok.sum(axis=1)
        c = np.where(ok[..., None], d * d, 0.0).sum(axis=(1, 2)) / np.maximum(cover, 1)
        # A lag covering less than half of what the best-covering one covers does not count
        # (an edge of the reference is not a better match).
        return np.where((cover > 0) & (cover >= 0.5 * cover.max()), c, np.inf)

    n = int(max_lag / LAG_STEP)
    lags = LAG_STEP * np.arange(-n, n + 1)
    c = cost(lags)
    if not np.isfinite(c).any():
        return None
    best = float(lags[int(np.argmin(c))])
    fine = best + FINE_LAG_STEP * np.arange(-50, 51)
    return float(fine[int(np.argmin(cost(fine)))])


def _no_overlap(t_ref, t_meas):
    return ValueError(f'the reference ({t_ref[0]:.3f} .. {t_ref[-1]:.3f} s) and the measured '
                      f'stream ({t_meas[0]:.3f} .. {t_meas[-1]:.3f} s) do not overlap in time: '
                      'are they stamped on the same clock?')


def per_stride(t_ref, ref, t_meas, meas, st: Optional[Strides] = None) -> Dict[str, object]:
    """Errors with one lag per measured stride (see the module); also the differences."""
    t_meas, meas = np.asarray(t_meas, float), np.asarray(meas, float)
    r = _Reference(t_ref, ref)
    st = _strides(t_meas, meas, st)
    max_lag = 0.5 / st.frequency
    diffs, lags, skipped = [], [], 0
    for p0, d in zip(st.starts, st.durations):
        m = (t_meas >= p0) & (t_meas < p0 + d)
        tm = t_meas[m]
        lag = _best_lag(r, tm, meas[m][:, :2], max_lag)
        if lag is None or not r.valid(tm + lag).all():
            skipped += 1
            continue
        diffs.append(r.at(tm + lag) - meas[m])
        lags.append(lag)
    if not diffs:
        raise _no_overlap(r.t, t_meas)
    dd = np.concatenate(diffs)
    return {'rms': _per_joint(np.sqrt(np.mean(dd ** 2, axis=0))),
            'max_abs': _per_joint(np.abs(dd).max(axis=0)), 'strides': len(diffs),
            'strides_skipped': skipped, 'lag_median_s': float(np.median(lags)),
            'lag_spread_s': float(np.percentile(lags, 90) - np.percentile(lags, 10)),
            'differences': dd}


def single_lag(t_ref, ref, t_meas, meas, max_lag: Optional[float] = None) -> Dict[str, object]:
    """
    Errors after one time shift for the whole run: ``ref(t + lag)`` against ``meas(t)``.

    ``max_lag`` defaults to half the measured stride period.
    """
    t_meas, meas = np.asarray(t_meas, float), np.asarray(meas, float)
    r = _Reference(t_ref, ref)
    if max_lag is None:
        max_lag = 0.5 / _strides(t_meas, meas, None).frequency
    lag = _best_lag(r, t_meas, meas[:, :2], max_lag)
    if lag is None:
        raise _no_overlap(r.t, t_meas)
    m = r.valid(t_meas + lag)
    d = r.at(t_meas[m] + lag) - meas[m]
    return {'lag_s': lag, 'rms': _per_joint(np.sqrt(np.mean(d ** 2, axis=0))),
            'max_abs': _per_joint(np.abs(d).max(axis=0)), 'samples': int(m.sum()),
            'samples_left_out': int((~m).sum()), 'differences': d, 'times': t_meas[m]}


def evaluate(t_ref, ref, t_meas, meas) -> Dict[str, object]:
    """
    Compare a reference stream with a measured one (times s, angles (n, 4) deg).

    Returns a dict: ``per_stride`` and ``single_lag`` errors (RMS, max per joint, deg; the
    strides or samples they use and leave out), the mean strides (``mean_stride``) and the
    ``reference`` and ``measured`` stream statistics of :func:`stream_stats`.  Arrays are
    under keys that :func:`summary` leaves out of JSON.
    """
    # Each stream is cut into strides once, for every metric below.
    st_ref = _strides(t_ref, ref, None)
    st_meas = _strides(t_meas, meas, None)
    return {'per_stride': per_stride(t_ref, ref, t_meas, meas, st_meas),
            'single_lag': single_lag(t_ref, ref, t_meas, meas, 0.5 / st_meas.frequency),
            'mean_stride': {'mean_reference': st_ref.samples.mean(axis=0),
                            'mean_measured': st_meas.samples.mean(axis=0)},
            'reference': stream_stats(t_ref, ref, st_ref),
            'measured': stream_stats(t_meas, meas, st_meas)}


def summary(result) -> Dict[str, object]:
    """Return ``result`` without its arrays: plain numbers for JSON."""
    if isinstance(result, dict):
        return {k: summary(v) for k, v in result.items() if not isinstance(v, np.ndarray)}
    return result
