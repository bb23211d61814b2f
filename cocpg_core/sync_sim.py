"""
The sync offline: a recording replayed into the sync and the reference, sample by sample.

:class:`~cocpg_core.sync.PhaseSync` and :class:`~cocpg_core.reference.Reference` run as
the node runs them (``cocpg_node`` with ``sync.enabled``), without ROS and without transport
delay (the measurement of each sample is taken before the sample is generated):
deterministic, used by the tests and by ``benchmarks/bench_sync.py --offline``.  The replay
is that of ``daq_node`` (linear interpolation of the recording at ``speed`` times real
time); faults (dropouts, NaN, a frozen value, a clock jumping back) are injected on the
measured stream.  Also here: the metrics of a sync run (:func:`evaluate`), shared with the
node benchmark.
"""

from dataclasses import dataclass
import math
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from .params import CocpgParams
from .reference import Reference
from .sync import PhaseHistory, PhaseSync, STATES, SyncConfig, wrap

LOCK_TOLERANCE = 0.05  # strides: |phase error| within which a stride counts as locked


@dataclass
class Fault:
    """A fault on the measured stream from ``start`` for ``duration`` s (run time)."""

    kind: str  # 'dropout', 'nan', 'frozen' or 'clock_back'
    start: float
    duration: float = 0.0


class Replay:
    """The recording as daq_node plays it: ``speed`` may change at given run times."""

    def __init__(self, t_rec, angles_deg, speeds: Sequence[Tuple[float, float]],
                 start_offset: float = 0.0):
        self.t_rec = np.asarray(t_rec, float)
        self.rad = np.radians(np.asarray(angles_deg, float))
        self.speeds = sorted(speeds)  # (run time from which, speed)
        self.start_offset = start_offset

    def tau(self, t: float) -> float:
        """Return the recording time shown at run time ``t`` (s), continuous over speed steps."""
        tau, t_prev, v = self.start_offset, 0.0, 1.0
        for t_from, speed in self.speeds:
            if t_from > t:
                break
            tau += v * (t_from - t_prev)
            t_prev, v = t_from, speed
        return tau + v * (t - t_prev)

    def angles(self, t: float) -> np.ndarray:
        """Return the four replayed joint positions at run time ``t`` (s), in rad."""
        tau = self.tau(t) % self.t_rec[-1]
        return np.array([np.interp(tau, self.t_rec, self.rad[:, j]) for j in range(4)])


def simulate(replay: Replay, duration: float, sync: bool = True,
             config: Optional[SyncConfig] = None, params: Optional[CocpgParams] = None,
             rate_hz: int = 1000, meas_rate_hz: int = 1000, joint: int = 0,
             faults: Sequence[Fault] = (), start_phase: float = 0.0,
             sync_from: float = 0.0) -> Dict[str, np.ndarray]:
    """
    Run the generator for ``duration`` s against ``replay``; return the streams.

    With ``sync`` the driving joint (``joint``, 0 right hip, 1 left hip) is fed to the sync
    from run time ``sync_from``.  Returns arrays ``t`` (s), ``ref`` (n, 4 rad), ``meas``
    (n, 4 rad, what was replayed, before faults), ``phase``, ``omega`` (Hz), ``f_hat``
    (the adapted frequency, Hz; NaN before the first), ``state``
    (index into ``cocpg_core.sync.STATES``), and ``events`` (rows: time, phase error,
    frequency estimate).
    """
    config = config or SyncConfig()
    params = params or CocpgParams()
    ref = Reference(params, rate_hz, enabled=False)
    ref.reset_phase(start_phase)
    ref.set_enabled(True)
    history = PhaseHistory(rate_hz)
    ps = PhaseSync(config)
    n = int(round(duration * rate_hz))
    every = max(int(round(rate_hz / meas_rate_hz)), 1)
    out = {k: np.zeros(n) for k in ('t', 'phase', 'omega', 'state', 'f_hat')}
    out['ref'], out['meas'] = np.zeros((n, 4)), np.zeros((n, 4))
    events: List[Tuple[float, float, float]] = []
    started = False
    clock_shift = 0.0
    frozen_value = None
    for i in range(n):
        t = i / rate_hz
        true = replay.angles(t)
        if sync and t >= sync_from and not started:
            ps.start()
            started = True
        if started and i % every == 0:
            value, stamp, skip = float(true[joint]), t + clock_shift, False
            for f in faults:
                if f.start <= t < f.start + f.duration:
                    if f.kind == 'dropout':
                        skip = True
                    elif f.kind == 'nan':
                        value = math.nan
                    elif f.kind == 'frozen':
                        frozen_value = value if frozen_value is None else frozen_value
                        value = frozen_value
                if f.kind == 'clock_back' and f.start <= t and clock_shift == 0.0:
                    clock_shift = -10.0  # the measurement clock restarts 10 s earlier
                    stamp = t + clock_shift
            if not any(f.kind == 'frozen' and f.start <= t < f.start + f.duration
                       for f in faults):
                frozen_value = None
            steer = None
            if not skip:
                steer = ps.sample(stamp, value, t + clock_shift, _Shifted(history, clock_shift))
            steer = ps.check(t + clock_shift, ref.omega) or steer
            if steer is not None:
                ref.steer_omega(steer.base, steer.debt, config.omega_min, config.omega_max,
                                config.max_omega_rate, config.max_phase_correction)
                if ps.last_event is not None and ps.last_event.time not in (
                        e[0] for e in events[-1:]):
                    ev = ps.last_event
                    events.append((ev.time - clock_shift, ev.phase_error,
                                   ev.frequency_estimate or math.nan))
        pos, _ = ref.tick()
        history.record(t + 1.0 / rate_hz, ref.phase, ref.omega)
        out['t'][i] = t + 1.0 / rate_hz
        out['ref'][i] = pos
        out['meas'][i] = true
        out['phase'][i] = ref.phase
        out['omega'][i] = ref.omega
        out['state'][i] = STATES.index(ps.state)
        out['f_hat'][i] = ps.f_hat or math.nan
    out['events'] = np.array(events).reshape(-1, 3)
    return out


class _Shifted:
    """A PhaseHistory seen on a measurement clock ``shift`` s off the generator's."""

    def __init__(self, history: PhaseHistory, shift: float):
        self.h, self.shift = history, shift

    def latest(self):
        got = self.h.latest()
        return None if got is None else (got[0] + self.shift, got[1], got[2])

    def at(self, t):
        return self.h.at(t - self.shift)


# -- metrics -----------------------------------------------------------------------------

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
                if j1 - j0 >= 4:
                    a, b, _ = np.polyfit(t[j0:j1 + 1] - tc, hip[j0:j1 + 1], 2)
                    u = -b / (2 * a) if a < 0 else 0.0
                    out.append(tc + min(max(u, t[j0] - tc), t[j1] - tc))
                else:
                    out.append(tc)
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


def evaluate(t, ref, meas_t, meas, t_from: float, steady_after: float,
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
