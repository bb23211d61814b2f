"""
How a recorded reference locks onto the wearer: phase error per stride and strides to lock.

For ``cocpg evaluate`` of a closed-loop bag (the generator's recorded reference beside the
measured gait).  The gait events are those of the sync's own metrics
(:mod:`cocpg_core.sync_sim`, shared with ``benchmarks/bench_sync.py``): the maxima of the
right hip, timed non-causally, in the measured stream (the wearer's events) and in the
reference (its phase 0).  Per measured event, the phase error is where the reference is in
its stride there (strides, wrapped to [-0.5, 0.5); > 0: the reference leads), which is what a
controller following the reference sees.  Strides to lock: the first event from which every
error stays within the tolerance, counted from the first event after the reference began.
"""

import math
from typing import Dict

import numpy as np

from .compare import gaps
from .sync_sim import hip_peaks, LOCK_TOLERANCE, phase_errors, strides_to_lock


def locking(t_ref, ref, t_meas, meas, tolerance: float = LOCK_TOLERANCE) -> Dict[str, object]:
    """
    Return the lock figures of a reference against the measured gait (times s, angles deg).

    Keys: ``events`` (measured hip maxima inside the reference's span, judged),
    ``events_left_out`` (those over a gap of the recorded reference), ``strides_to_lock``
    (None: not locked by the end), ``tolerance`` (strides), ``phase_error_pct`` (RMS, mean
    and max of |error| over the events from the lock on, % of a stride; NaN when not
    locked) and the arrays ``event_times`` (s) and ``phase_errors`` (strides).
    """
    t_ref, t_meas = np.asarray(t_ref, float), np.asarray(t_meas, float)
    ref_peaks = hip_peaks(t_ref, np.radians(np.asarray(ref, float)[:, 0]))
    events = hip_peaks(t_meas, np.radians(np.asarray(meas, float)[:, 0]))
    if len(ref_peaks) < 2:
        raise ValueError('the reference has fewer than two right-hip maxima: too short to '
                         'judge its lock')
    events = events[(events > ref_peaks[0]) & (events < ref_peaks[-1])]
    # A gap in the recorded reference (a recorder that fell behind) can hide one of its
    # maxima; the events whose stride of the reference holds a gap are not judged.
    g0, g1 = gaps(t_ref)
    k = np.searchsorted(ref_peaks, events) - 1
    judged = np.array([not np.any((g1 > ref_peaks[i]) & (g0 < ref_peaks[i + 1]))
                       for i in k], dtype=bool)
    left_out = int(np.count_nonzero(~judged))
    events = events[judged]
    errors = phase_errors(events, ref_peaks)
    lock = strides_to_lock(errors, tolerance) if len(errors) else None
    locked = errors[lock - 1:] if lock else np.array([])
    locked = locked[np.isfinite(locked)]
    if len(locked):
        pct = {'rms': 100.0 * float(np.sqrt(np.mean(locked ** 2))),
               'mean': 100.0 * float(np.mean(locked)),
               'max': 100.0 * float(np.abs(locked).max())}
    else:
        pct = {'rms': math.nan, 'mean': math.nan, 'max': math.nan}
    return {'events': int(len(events)), 'events_left_out': left_out,
            'strides_to_lock': lock, 'tolerance': tolerance,
            'phase_error_pct': pct, 'event_times': events, 'phase_errors': errors}
