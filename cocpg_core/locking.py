"""
How a recorded reference locks onto the wearer: phase error per stride and strides to lock.

For ``cocpg evaluate`` of a closed-loop bag (the generator's recorded reference beside the
measured gait), and the figures of a sync run in the simulator and
``benchmarks/bench_sync.py``
(:func:`run_figures`, :func:`sync_figures`).  The gait events (:func:`hip_peaks`) are the
maxima of the right hip, timed non-causally, in the measured stream (the wearer's events)
and in the reference (its phase 0).  Per measured event, the phase error is where the
reference is in its stride there (strides, wrapped to [-0.5, 0.5); > 0: the reference
leads), which is what a controller following the reference sees.  Strides to lock: the
first event from which every error stays within the tolerance, counted from the first event
after the reference began.
"""

import math
from typing import Dict, Optional

import numpy as np

from .strides import gaps, parabola_top
from .sync.config import LOCK_TOLERANCE, wrap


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


def hip_peaks(t, hip, hysteresis_deg: float = 4.0) -> np.ndarray:
    """
    Return the times of the maxima of a hip angle (rad) in a recorded stream, non-causally.

    The same Schmitt trigger as the sync, on the whole signal; each maximum is timed by a
    parabola through the samples within ``hysteresis / 2`` of it.  Used as the gait events
    of the recording (ground truth) and to find the reference's own phase-0 instants.
    """
    t, hip = np.asarray(t, float), np.asarray(hip, float)
    h = math.radians(hysteresis_deg)
    out, rising, ext, i_ext = [], False, math.inf, 0
    for i, v in enumerate(hip):
        if not rising:
            if v < ext:
                ext = v
            elif v > ext + h:
                rising, ext, i_ext = True, v, i
        else:
            if v > ext:
                ext, i_ext = v, i
            elif v < ext - h:
                j0 = i_ext
                while j0 > 0 and hip[j0 - 1] >= ext - 0.5 * h:
                    j0 -= 1
                j1 = i_ext
                while j1 < len(hip) - 1 and hip[j1 + 1] >= ext - 0.5 * h:
                    j1 += 1
                tc = t[i_ext]
                top = parabola_top(t[j0:j1 + 1], hip[j0:j1 + 1], tc) if j1 - j0 >= 4 else None
                out.append(tc if top is None else top)
                rising, ext = False, v
    return np.array(out)


def phase_errors(events, ref_peaks) -> np.ndarray:
    """
    Return, per gait event of the wearer, the generator's phase there (strides, wrapped).

    The generator's phase at ``t`` is read off the reference's own right-hip maxima (its
    phase 0): ``(t - previous peak) / (next peak - previous peak)``.  So the error is what a
    controller sees, independent of the node's internal estimate; > 0: the generator leads.
    """
    out = []
    ref_peaks = np.asarray(ref_peaks)
    for te in events:
        k = int(np.searchsorted(ref_peaks, te)) - 1
        if k < 0 or k + 1 >= len(ref_peaks):
            out.append(math.nan)
            continue
        out.append(wrap((te - ref_peaks[k]) / (ref_peaks[k + 1] - ref_peaks[k])))
    return np.array(out)


def strides_to_lock(errors, tolerance: float = LOCK_TOLERANCE) -> Optional[int]:
    """
    Return the gait event (1 = the first) from which every |phase error| is in tolerance.

    Within ``tolerance`` from that event to the end; None if the last one is not.
    """
    errors = np.asarray(errors)
    while len(errors) and not np.isfinite(errors[-1]):  # events past the last reference peak
        errors = errors[:-1]
    bad = np.flatnonzero(~(np.abs(errors) <= tolerance))
    if not len(errors) or (len(bad) and bad[-1] == len(errors) - 1):
        return None
    return int(bad[-1]) + 2 if len(bad) else 1


def run_figures(t, ref, meas_t, meas, t_from: float, steady_after: float,
                heel_strikes=None) -> Dict[str, float]:
    """
    Return the figures of one run (angles in rad): lock, phase error, frequency, RMS.

    Events after ``t_from`` (s) count for the lock; the steady state is after
    ``steady_after`` (s).  ``heel_strikes`` (right heel contacts, s), if given, add the phase
    error against them: the generator's phase at each heel strike minus its mean there over
    the steady state (the wearer's own offset between hip maximum and heel strike).
    """
    t, ref, meas_t, meas = (np.asarray(a, float) for a in (t, ref, meas_t, meas))
    events = hip_peaks(meas_t, meas[:, 0])
    ref_peaks = hip_peaks(t, ref[:, 0])
    errs = phase_errors(events, ref_peaks)
    after = events > t_from
    steady = events > steady_after
    ok = steady & np.isfinite(errs)
    e = errs[ok] if ok.any() else np.array([math.nan])  # no steady event: NaN figures
    res = {'strides_to_lock': strides_to_lock(errs[after]),
           'phase_rms_pct': 100.0 * float(np.sqrt(np.mean(e ** 2))),
           'phase_max_pct': 100.0 * float(np.abs(e).max()),
           'phase_mean_pct': 100.0 * float(np.mean(e))}
    f_meas = 1.0 / np.diff(events)
    f_ref = 1.0 / np.diff(ref_peaks)
    fm = np.median(f_meas[events[1:] > steady_after])
    fr = np.median(f_ref[ref_peaks[1:] > steady_after])
    res['frequency_measured_hz'] = float(fm)
    res['frequency_error_pct'] = 100.0 * float((fr - fm) / fm)
    m = t > steady_after
    meas_on_t = np.column_stack([np.interp(t[m], meas_t, meas[:, j]) for j in range(4)])
    d = np.degrees(ref[m] - meas_on_t)
    res['rms_deg'] = float(np.sqrt(np.mean(d ** 2)))
    res['rms_hip_deg'] = float(np.sqrt(np.mean(d[:, :2] ** 2)))
    res['rms_knee_deg'] = float(np.sqrt(np.mean(d[:, 2:] ** 2)))
    if heel_strikes is not None and len(heel_strikes):
        hs = np.asarray(heel_strikes)
        e_hs = phase_errors(hs[hs > steady_after], ref_peaks)
        e_hs = e_hs[np.isfinite(e_hs)]
        if len(e_hs):
            ang = 2 * np.pi * e_hs
            mean = math.atan2(np.mean(np.sin(ang)), np.mean(np.cos(ang))) / (2 * np.pi)
            dev = np.array([wrap(e - mean) for e in e_hs])
            res['heel_phase_rms_pct'] = 100.0 * float(np.sqrt(np.mean(dev ** 2)))
            res['heel_phase_mean_pct'] = 100.0 * mean
    return res


def heel_strikes(t, contacts, leg: int = 0) -> np.ndarray:
    """Return the heel strikes (s) of ``leg`` (0 right): onsets of its contact flag."""
    c = np.asarray(contacts, bool)[:, leg]
    i = np.flatnonzero(c[1:] & ~c[:-1]) + 1
    t = np.asarray(t, float)
    return 0.5 * (t[i - 1] + t[i])  # between the last sample off and the first on


def stride_frequency(t, contacts) -> float:
    """Return a recording's stride frequency (Hz) from its right heel strikes."""
    hs = heel_strikes(t, contacts)
    return (len(hs) - 1) / (hs[-1] - hs[0])


def sync_figures(t, ref, heel, cadence, omega_t, omega, t_on: float, steady_from: float,
                 limit_t=None, limit=None) -> Dict[str, float]:
    """
    Return the figures of the issue for one run, against the wearer's heel strikes.

    ``t``, ``ref`` (rad): the published reference; ``heel``: right heel strikes in run time
    (s, taken from the recording, never seen by the sync); ``cadence(t)``: the wearer's
    stride frequency (Hz) at run times ``t`` (the recording's times the replay speed);
    ``omega_t``, ``omega``: the omega in force; ``limit_t``, ``limit``: the reference's
    cumulative limit events.  The phase error at a heel strike is the generator's phase
    there (read off its own right-hip maxima) minus its circular mean over the steady state
    (the wearer's own place of heel strike in the stride); strides to lock: the heel strike
    (1 = the first after ``t_on``) from which every such error is within 5 %.
    """
    t, ref = np.asarray(t, float), np.asarray(ref, float)
    heel = np.asarray(heel, float)
    ref_peaks = hip_peaks(t, ref[:, 0])
    after = heel[heel > t_on]
    e = phase_errors(after, ref_peaks)
    ok = np.isfinite(e)
    after, e = after[ok], e[ok]
    steady = after > steady_from
    res: Dict[str, float] = {}
    if steady.sum() >= 2:
        ang = 2 * np.pi * e[steady]
        mean = math.atan2(np.mean(np.sin(ang)), np.mean(np.cos(ang))) / (2 * np.pi)
        dev = np.array([wrap(x - mean) for x in e])
        res['strides_to_lock'] = strides_to_lock(dev)
        res['heel_phase_rms_pct'] = 100.0 * float(np.sqrt(np.mean(dev[steady] ** 2)))
        res['heel_phase_max_pct'] = 100.0 * float(np.abs(dev[steady]).max())
        res['heel_phase_mean_pct'] = 100.0 * mean
    else:
        res.update(strides_to_lock=None, heel_phase_rms_pct=math.nan,
                   heel_phase_max_pct=math.nan, heel_phase_mean_pct=math.nan)
    omega_t, omega = np.asarray(omega_t, float), np.asarray(omega, float)
    ratio = omega / cadence(omega_t)
    on, st = omega_t > t_on, omega_t > steady_from
    res['omega_sd_pct'] = 100.0 * float(np.std(ratio[st])) if st.any() else math.nan
    res['omega_max_ratio'] = float(ratio[on].max()) if on.any() else math.nan
    res['omega_min_ratio'] = float(ratio[on].min()) if on.any() else math.nan
    res['omega_steady_max_ratio'] = float(ratio[st].max()) if st.any() else math.nan
    # Once omega has first come within 10 % of the cadence after enabling (before, it is
    # the user's parameter, then the slew at sync.max_omega_rate to the first estimate).
    near = np.flatnonzero(on & (np.abs(ratio - 1.0) <= 0.10))
    res['omega_reached_max_ratio'] = (float(ratio[near[0]:].max()) if near.size
                                      else math.nan)
    res['omega_reached_min_ratio'] = (float(ratio[near[0]:].min()) if near.size
                                      else math.nan)
    if limit_t is not None and len(limit_t):
        lt, lv = np.asarray(limit_t, float), np.asarray(limit, float)
        i0 = np.searchsorted(lt, steady_from)
        res['limit_events_steady'] = int(lv[-1] - lv[min(i0, len(lv) - 1)]) if i0 < len(
            lv) else 0
    return res
