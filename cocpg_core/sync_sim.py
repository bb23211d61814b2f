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

from .map_params import MapConfig
from .params import CocpgParams
from .reference import Reference
from .strides import parabola_top
from .sync import map_offset, merge, PhaseHistory, PhaseSync, STATES, SyncConfig, wrap

LOCK_TOLERANCE = 0.05  # strides: |phase error| within which a stride counts as locked


@dataclass
class Fault:
    """A fault on the measured stream from ``start`` for ``duration`` s (run time)."""

    # 'dropout', 'nan', 'frozen', 'clock_back', or 'stall': the generator's process stalls
    # (no sample, no measurement taken; it resumes from its state, behind the wearer by the
    # stall, as the node's sample loop re-anchors its time base)
    kind: str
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
             sync_from: float = 0.0, output_map: Optional[MapConfig] = None
             ) -> Dict[str, np.ndarray]:
    """
    Run the generator for ``duration`` s against ``replay``; return the streams.

    With ``sync`` the driving joint (``joint``, 0 right hip, 1 left hip) is fed to the sync
    from run time ``sync_from``, starting from the measurements of the last
    ``config.backlog`` s before it (taken at once, as the node's reader keeps them while the
    sync is off).  Returns arrays ``t`` (s), ``ref`` (n, 4 rad), ``meas``
    (n, 4 rad, what was replayed, before faults), ``phase``, ``omega`` (Hz), ``f_hat``
    (the adapted frequency, Hz; NaN before the first), ``boost`` (the factor on the
    tracker's beta at the last event, ``PhaseSync.boost``), ``state``
    (index into ``cocpg_core.sync.STATES``), and ``events`` (rows: time, phase error,
    frequency estimate).  ``output_map``: default the node's, the harmonic map
    (``MapConfig()``); ``MapConfig(kind='paper')`` for the paper's.
    """
    config = config or SyncConfig()
    params = params or CocpgParams()
    ref = Reference(params, rate_hz, enabled=False,
                    output_map=MapConfig() if output_map is None else output_map)
    ref.reset_phase(start_phase)
    ref.set_enabled(True)
    history = PhaseHistory(rate_hz)
    ps = PhaseSync(config)
    ps.event_phase = 0.0 if joint == 0 else 0.5
    n = int(round(duration * rate_hz))
    every = max(int(round(rate_hz / meas_rate_hz)), 1)
    out = {k: np.zeros(n) for k in ('t', 'phase', 'omega', 'state', 'f_hat', 'boost',
                                    'limit_events')}
    out['ref'], out['meas'] = np.zeros((n, 4)), np.zeros((n, 4))
    events: List[Tuple[float, float, float]] = []
    started = False
    pending = None  # the backlog's steering, applied with the next measurement
    clock_shift = 0.0
    frozen_value = None

    def store(i, t, pos, true):
        out['t'][i] = t + 1.0 / rate_hz
        out['ref'][i] = pos
        out['meas'][i] = true
        out['phase'][i] = ref.phase
        out['omega'][i] = ref.omega
        out['state'][i] = STATES.index(ps.state)
        out['f_hat'][i] = ps.f_hat or math.nan
        out['boost'][i] = ps.boost
        out['limit_events'][i] = ref.limit_events

    pos = None
    for i in range(n):
        t = i / rate_hz
        true = replay.angles(t)
        if pos is not None and any(f.kind == 'stall' and f.start <= t < f.start + f.duration
                                   for f in faults):
            store(i, t, pos, true)  # stalled: nothing published or taken, the last held
            continue
        if sync and t >= sync_from and not started:
            ps.start()
            started = True
            # The measurements of the last sync.backlog s, taken at once when enabling (as
            # the node does: its reader kept them while the sync was off); a dropout in
            # them is a hole in the stamps.
            ps.map_offset = map_offset(ref, ps.event_phase)
            for j in range(max(i - int(round(config.backlog * rate_hz)), 0), i, every):
                if any(f.kind == 'dropout' and f.start <= j / rate_hz < f.start + f.duration
                       for f in faults):
                    continue
                past = replay.angles(j / rate_hz)
                pending = merge(pending, ps.sample(j / rate_hz, float(past[joint]), t,
                                                   history, float(past[1 - joint])))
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
            other = float(true[1 - joint]) if value == value else math.nan
            steer = None
            if i % 50 == 0:  # (the node sets it at each batch of events)
                ps.map_offset = map_offset(ref, ps.event_phase)
            if not skip:
                steer = ps.sample(stamp, value, t + clock_shift, _Shifted(history, clock_shift),
                                  other)
            steer = merge(pending, ps.check(t + clock_shift, ref.omega) or steer)
            pending = None
            if steer is not None:
                if steer.shift:
                    ref.rephase(steer.shift)  # (the sync has shifted the history already)
                ref.steer_omega(steer.base, steer.debt, config.omega_min, config.omega_max,
                                config.max_omega_rate, steer.max_offset)
                if ps.last_event is not None and ps.last_event.time not in (
                        e[0] for e in events[-1:]):
                    ev = ps.last_event
                    events.append((ev.time - clock_shift, ev.phase_error,
                                   ev.frequency_estimate or math.nan))
        pos, _ = ref.tick()
        history.record(t + 1.0 / rate_hz, ref.phase, ref.omega)
        store(i, t, pos, true)
    out['events'] = np.array(events).reshape(-1, 3)
    return out


class _Shifted:
    """A PhaseHistory seen on a measurement clock ``clock`` s off the generator's."""

    def __init__(self, history: PhaseHistory, clock: float):
        self.h, self.clock = history, clock

    def latest(self):
        got = self.h.latest()
        return None if got is None else (got[0] + self.clock, got[1], got[2])

    def at(self, t):
        return self.h.at(t - self.clock)

    def shift(self, delta):
        self.h.shift(delta)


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


# -- degraded recordings -----------------------------------------------------------------
# Versions of a recording that are harder to follow, as other wearers are: the benchmark and
# the tests make them from the shipped one (and from others) instead of tuning on it alone.

def heel_strikes(t, contacts, leg: int = 0) -> np.ndarray:
    """Return the heel strikes (s) of ``leg`` (0 right): onsets of its contact flag."""
    c = np.asarray(contacts, bool)[:, leg]
    i = np.flatnonzero(c[1:] & ~c[:-1]) + 1
    t = np.asarray(t, float)
    return 0.5 * (t[i - 1] + t[i])  # between the last sample off and the first on


def warp_strides(t, contacts, amount: float, seed: int = 0) -> np.ndarray:
    """
    Return new sample times: each stride (right heel strike to the next) time-warped.

    Every stride's duration is multiplied by its own factor, drawn uniformly from
    ``[1 - amount, 1 + amount]`` (seeded); within a stride time is scaled linearly, so the
    signal stays continuous and every event of the stride (heel strikes included) moves with
    it.  Samples before the first and after the last heel strike keep the neighbouring
    stride's factor.
    """
    t = np.asarray(t, float)
    hs = heel_strikes(t, contacts)
    if len(hs) < 2 or amount == 0.0:
        return t.copy()
    rng = np.random.default_rng(seed)
    knots = np.concatenate([[t[0]], hs, [t[-1]]])
    factors = rng.uniform(1.0 - amount, 1.0 + amount, len(knots) - 1)
    new_knots = np.concatenate([[t[0]], t[0] + np.cumsum(np.diff(knots) * factors)])
    return np.interp(t, knots, new_knots)


def flatten_maxima(angles_deg, joints=(0, 1), top: float = 0.2, keep: float = 0.1,
                   double: bool = False) -> np.ndarray:
    """
    Return the angles with each hip's maxima flattened (or made double).

    Above ``top`` of the hip's range from its maximum, the angle rises at ``keep`` of its
    slope (a flat top, as IMU angles near full flexion can be); with ``double``, it rises
    and falls back there instead (two maxima per stride, a dip between them).
    """
    a = np.array(angles_deg, float)
    for j in joints:
        v = a[:, j]
        hi, lo = np.percentile(v, 99.5), np.percentile(v, 0.5)
        level = hi - top * (hi - lo)
        x = np.clip((v - level) / (hi - level), 0.0, None)
        if double:
            bump = x * (1.0 - 0.8 * x)  # rises to 0.31 at x = 0.625, falls to 0.2 at the top
            a[:, j] = np.where(x > 0, level + (hi - level) * bump, v)
        else:
            a[:, j] = np.where(x > 0, level + keep * (v - level), v)
    return a


def add_noise(angles_deg, std_deg: float, seed: int = 0) -> np.ndarray:
    """Return the angles with white noise of ``std_deg`` on every sample (seeded)."""
    rng = np.random.default_rng(seed + 1000)
    return np.asarray(angles_deg, float) + rng.normal(0.0, std_deg, np.shape(angles_deg))


def offset_left(angles_deg, deg: float) -> np.ndarray:
    """Return the angles with the left hip and knee offset by ``deg`` (a sensor offset)."""
    a = np.array(angles_deg, float)
    a[:, 1] += deg
    a[:, 3] += deg
    return a


def ramp_speeds(v0: float, v1: float, t_start: float, duration: float,
                steps: int = 200) -> List[Tuple[float, float]]:
    """Return a speed schedule for :class:`Replay`: ``v0``, then a ramp to ``v1``."""
    out = [(0.0, v0)]
    for k in range(1, steps + 1):
        out.append((t_start + duration * (k - 0.5) / steps, v0 + (v1 - v0) * k / steps))
    return out


def run_times(replay: Replay, tau_rec, duration: float, rate_hz: int = 1000) -> np.ndarray:
    """Return the run times (s) at which ``replay`` shows the recording times ``tau_rec``."""
    t = np.arange(0.0, duration, 1.0 / rate_hz)
    tau = np.array([replay.tau(x) for x in t])
    end = replay.t_rec[-1]
    out = []
    for k in range(int(tau[-1] // end) + 1):  # the replay loops
        out.append(np.interp(np.asarray(tau_rec) + k * end, tau, t, left=np.nan,
                             right=np.nan))
    got = np.concatenate(out)
    return np.sort(got[np.isfinite(got)])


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


# The degraded conditions of the benchmark (issue 12): name -> what is done to the recording.
CONDITIONS = {
    'speed 0.8': {'speed': 0.8}, 'speed 1.0': {'speed': 1.0}, 'speed 1.2': {'speed': 1.2},
    'jitter 5%': {'jitter': 0.05}, 'flat maxima': {'flatten': True},
    'noise 1 deg': {'noise': 1.0}, 'left +10 deg': {'left_offset': 10.0},
    'ramp 0.8->1.2': {'ramp': (0.8, 1.2, 10.0, 10.0)},
    'all at 1.2': {'speed': 1.2, 'jitter': 0.05, 'flatten': True, 'noise': 1.0,
                   'left_offset': 10.0},
}


def degrade(t, angles_deg, contacts, jitter: float = 0.0, flatten: bool = False,
            double: bool = False, noise: float = 0.0, left_offset: float = 0.0,
            seed: int = 0, **_) -> Tuple[np.ndarray, np.ndarray]:
    """Return ``(t, angles)`` of a recording made harder (see the functions above)."""
    t = warp_strides(t, contacts, jitter, seed) if jitter else np.asarray(t, float)
    a = np.asarray(angles_deg, float)
    if flatten or double:
        a = flatten_maxima(a, double=double)
    if noise:
        a = add_noise(a, noise, seed)
    if left_offset:
        a = offset_left(a, left_offset)
    return t, a


def speeds_of(cond: dict) -> List[Tuple[float, float]]:
    """Return the replay speed schedule of a condition."""
    if 'ramp' in cond:
        return ramp_speeds(*cond['ramp'])
    return [(0.0, cond.get('speed', 1.0))]


def rp_speed(speeds: Sequence[Tuple[float, float]], t: float) -> float:
    """Return the replay speed in force at run time ``t`` of a speed schedule."""
    v = 1.0
    for t_from, s in sorted(speeds):
        if t_from > t:
            break
        v = s
    return v


def cycle_stream(cycle_frac, hip_deg, knee_deg, stride_s: float, strides: int,
                 jitter: float = 0.0, seed: int = 0, rate_hz: float = 200.0,
                 stance: float = 0.6, harmonics: int = 6):
    """
    Return ``(t, angles, contacts)``: one leg's gait cycle played as a walk of ``strides``.

    For sources that give one mean cycle (fda-children, Schwartz 2008, Winter), which start
    at heel strike: the cycle (``cycle_frac`` in [0, 1), hip and knee in deg) is smoothed by
    a Fourier series of ``harmonics`` and played stride after stride, each stride lasting
    ``stride_s`` times its own factor uniform in ``[1 - jitter, 1 + jitter]`` (seeded); the
    left leg is the same cycle half a stride later; the right heel is on the ground for the
    first ``stance`` of each stride (heel strike at each stride's start).
    """
    x = np.asarray(cycle_frac, float)
    rng = np.random.default_rng(seed)
    k = np.arange(harmonics + 1)
    basis = np.column_stack([np.cos(2 * np.pi * np.outer(x, k)),
                             np.sin(2 * np.pi * np.outer(x, k[1:]))])
    coef = [np.linalg.lstsq(basis, np.asarray(y, float), rcond=None)[0]
            for y in (hip_deg, knee_deg)]

    def shape(p):
        b = np.column_stack([np.cos(2 * np.pi * np.outer(p, k)),
                             np.sin(2 * np.pi * np.outer(p, k[1:]))])
        return [b @ c for c in coef]

    durations = stride_s * rng.uniform(1.0 - jitter, 1.0 + jitter, strides)
    knots = np.concatenate([[0.0], np.cumsum(durations)])
    t = np.arange(0.0, knots[-1], 1.0 / rate_hz)
    phase = np.interp(t, knots, np.arange(strides + 1))  # strides, from heel strike
    hip_r, knee_r = shape(phase % 1.0)
    hip_l, knee_l = shape((phase - 0.5) % 1.0)
    angles = np.column_stack([hip_r, hip_l, knee_r, knee_l])
    contacts = np.column_stack([(phase % 1.0) < stance, ((phase - 0.5) % 1.0) < stance])
    return t, angles, contacts


def read_fda_children(path: str) -> Dict[str, Tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Return ``{boy: (cycle fraction, hip deg, knee deg)}`` of the fda-children CSV."""
    import csv
    out: Dict[str, List[Tuple[float, float, float]]] = {}
    with open(path) as f:
        for row in csv.DictReader(f):
            out.setdefault(row['subject'], []).append(
                (float(row['cycle_fraction']), float(row['hip_deg']), float(row['knee_deg'])))
    return {k: tuple(np.array(c) for c in zip(*v)) for k, v in out.items()}
