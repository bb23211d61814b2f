"""The sync with the wearer offline, on GaitPrint and degraded versions: lock, faults, bounds."""

import math
import os

from cocpg_core.params import CocpgParams
from cocpg_core.reference import DEFAULT_LIMITS, Reference
from cocpg_core.sim import (add_noise, CONDITIONS, cycle_stream, degrade, Fault, flatten_maxima,
                            heel_strikes, hip_peaks, phase_errors, read_fda_children, Replay,
                            rp_speed, run_figures, run_times, simulate, speeds_of,
                            stride_frequency, strides_to_lock, sync_figures)
from cocpg_core.sync import HipEvents, KINDS, PhaseSync, STATES, SyncConfig, wrap
from cocpg_core.sync.config import sync_overrides
from cocpg_ros.gait_io import read_bag
import numpy as np
import pytest
from support.paths import ROOT

GAITPRINT = os.path.join(ROOT, 'bags', 'gaitprint_healthy_young')
RATE = 1000
SYNC_FROM = 3.0  # s: the generator walks at omega = 0.9 before the sync is enabled
VMAX = np.array(DEFAULT_LIMITS.max_velocity)
AMAX = np.array(DEFAULT_LIMITS.max_acceleration)


@pytest.fixture(scope='module')
def rec():
    return read_bag(GAITPRINT)


def _errors(out, t_from):
    events = hip_peaks(out['t'], out['meas'][:, 0])
    errs = phase_errors(events, hip_peaks(out['t'], out['ref'][:, 0]))
    return events[events > t_from], errs[events > t_from]


def _assert_within_limits(out):
    """Every published step within max_velocity, every velocity change within max_accel."""
    pos = out['ref']
    assert np.all(np.isfinite(pos))
    vel = np.diff(pos, axis=0) * RATE
    assert np.all(np.abs(vel) <= VMAX + 1e-9)
    assert np.all(np.abs(np.diff(vel, axis=0)) * RATE <= AMAX + 1e-6)


def _estimate_window(f_hat, samples=10):
    """
    Return the cadence estimate's lowest and highest value over each sample's last ``samples``.

    omega cannot jump: when the estimate moves, omega follows within a few samples at
    sync.max_omega_rate, so its +-10 % band is held against the estimate of the last 10 ms.
    """
    w = np.lib.stride_tricks.sliding_window_view(
        np.concatenate([np.repeat(f_hat[:1], samples - 1), f_hat]), samples)
    return w.min(axis=1), w.max(axis=1)


def _heel_figures(rec, t_rec, angles, speeds, duration, t_on=SYNC_FROM, steady_after=6.0,
                  **kw):
    """Run the sync on a (degraded) recording; return the run and its figures (heels)."""
    replay = Replay(t_rec, angles, speeds)
    out = simulate(replay, duration, sync_from=t_on, **kw)
    hs = run_times(replay, heel_strikes(t_rec, rec.contacts), duration)
    f_rec = stride_frequency(t_rec, rec.contacts)

    def cadence(t):
        return f_rec * np.array([rp_speed(speeds, x) for x in np.atleast_1d(t)])

    res = sync_figures(out['t'], out['ref'], hs, cadence, out['t'], out['omega'], t_on,
                       t_on + steady_after, out['t'], out['limit_events'])
    return out, res


@pytest.mark.parametrize('condition', ['speed 0.8', 'speed 1.2', 'flat maxima',
                                       'noise 1 deg', 'left +10 deg'])
@pytest.mark.slow
def test_locks_and_holds_the_phase_at_the_heel_strikes_with_a_bounded_omega(rec, condition):
    # Scored against the recording's heel strikes, which the sync never sees.
    cond = CONDITIONS[condition]
    t_rec, angles = degrade(rec.t, rec.angles, rec.contacts, **cond)
    out, res = _heel_figures(rec, t_rec, angles, speeds_of(cond), 18.0, start_phase=0.37)
    # Seen offline: 3-5 strides from an arbitrary phase (0.8 is the slowest: 5).
    assert res['strides_to_lock'] is not None and res['strides_to_lock'] <= 5, res
    assert res['heel_phase_rms_pct'] <= 2.0, res        # seen 1.1-1.3 %
    assert res['omega_sd_pct'] <= 2.0, res              # seen 1.3-1.4 %
    assert res['omega_steady_max_ratio'] <= 1.10, res
    assert res['limit_events_steady'] == 0, res
    _assert_within_limits(out)


@pytest.mark.slow
def test_stride_jitter_of_5_percent_stays_within_3_percent_at_the_heel_strikes(rec):
    cond = CONDITIONS['jitter 5%']
    t_rec, angles = degrade(rec.t, rec.angles, rec.contacts, **cond)
    out, res = _heel_figures(rec, t_rec, angles, speeds_of(cond), 24.0, start_phase=0.37)
    assert res['heel_phase_rms_pct'] <= 3.0, res   # seen 2.4 %
    assert res['omega_sd_pct'] <= 3.5, res         # seen 3.3 % (the wearer's own: 2.9 %)
    # Against the mean cadence: the estimate follows each stride (+-5 % here) and omega
    # stays within 10 % of the estimate (the test below), so it may pass 1.10 of the mean
    # by a little: seen 1.100 with this seed, 1.11-1.12 with seeds 1-4 (with the old
    # gains, tracker 0.3 and phase_gain 0.25, too).
    assert res['omega_steady_max_ratio'] <= 1.13, res
    assert res['limit_events_steady'] == 0, res


def test_stride_jitter_does_not_raise_the_cadence_gain_a_speed_ramp_does(rec):
    # The tracker's beta is raised (PhaseSync.boost) only for an innovation that persists
    # over strides.  A jittered stride (+-5 %) pushes the innovations one way for its own
    # length only, so it must hardly raise beta (a mean over one stride raised it 19-27 % of
    # the time under this jitter, seeds 0-3, and spread omega); a ramp of speed pushes them
    # one way for many strides and must still raise it.
    def boosted(cond, seed=0):
        t_rec, angles = degrade(rec.t, rec.angles, rec.contacts, **{**cond, 'seed': seed})
        out = simulate(Replay(t_rec, angles, speeds_of(cond)), 24.0, sync_from=SYNC_FROM,
                       start_phase=0.37)
        b = out['boost'][out['t'] > SYNC_FROM + 6.0]
        assert np.all(np.isfinite(b)) and b.min() >= 1.0 and b.max() <= 3.0 + 1e-9
        return float(np.mean(b > 1.0)), float(b.mean())
    for seed in (0, 2):
        share, _ = boosted(CONDITIONS['jitter 5%'], seed)
        assert share < 0.06, (seed, share)         # seen 0.000 and 0.019
    share, mean = boosted(CONDITIONS['ramp 0.8->1.2'])
    assert share > 0.4 and mean > 1.3, (share, mean)  # seen 0.62, 1.80


@pytest.mark.slow
def test_omega_stays_within_10_percent_of_the_cadence_estimate_once_locked(rec):
    cond = CONDITIONS['all at 1.2']
    t_rec, angles = degrade(rec.t, rec.angles, rec.contacts, **cond)
    out, _ = _heel_figures(rec, t_rec, angles, speeds_of(cond), 18.0, start_phase=0.37)
    locked = out['state'] == STATES.index('locked')
    first = np.argmax(locked)
    assert locked.any() and out['t'][first] < SYNC_FROM + 5.0
    late = slice(first + 1000, None)  # a second to slew from the acquisition
    ratio = out['omega'][late] / out['f_hat'][late]
    assert ratio.max() <= 1.10 + 1e-9 and ratio.min() >= 0.90 - 1e-9, (
        ratio.min(), ratio.max())


@pytest.mark.slow
def test_a_step_of_speed_is_in_the_cadence_estimate_within_3_percent_in_3_strides(rec):
    out = simulate(Replay(rec.t, rec.angles, [(0.0, 1.0), (10.0, 1.2)]), 16.0,
                   sync_from=SYNC_FROM, start_phase=0.25)
    cadence = 1.2 * stride_frequency(rec.t, rec.contacts)
    after = out['t'] > 10.0 + 3.0 / cadence
    assert np.abs(out['f_hat'][after] / cadence - 1.0).max() < 0.03
    before = (out['t'] > 8.0) & (out['t'] < 10.0)
    assert np.abs(out['f_hat'][before] / (cadence / 1.2) - 1.0).max() < 0.03


@pytest.mark.slow
def test_a_cadence_ramp_0_8_to_1_2_is_followed_at_the_heel_strikes(rec):
    cond = CONDITIONS['ramp 0.8->1.2']
    out, res = _heel_figures(rec, rec.t, rec.angles, speeds_of(cond), 26.0, start_phase=0.37)
    assert res['heel_phase_rms_pct'] <= 3.5, res   # seen 2.9-3.1 %
    assert res['limit_events_steady'] == 0, res


@pytest.mark.parametrize('double', [False, True])
@pytest.mark.parametrize('noise_deg', [0.0, 1.0, 2.0])
def test_flat_or_double_maxima_and_noise_give_one_event_of_each_kind_per_stride(
        rec, double, noise_deg):
    # The recorded hips, their maxima flattened (or made double) and noisy, at 200 Hz.
    angles = flatten_maxima(rec.angles, double=double)
    if noise_deg:
        angles = add_noise(angles, noise_deg, seed=3)
    det = HipEvents(math.radians(SyncConfig().hysteresis))
    det.set_cadence(stride_frequency(rec.t, rec.contacts))
    got = {k: [] for k in KINDS}
    for t, v in zip(rec.t, np.radians(angles[:, 0])):
        for te, kind in det.feed(t, v):
            got[kind].append(te)
    hs = heel_strikes(rec.t, rec.contacts)
    strides = len(hs) - 1
    for kind, times in got.items():
        times = np.array(times)
        # One per stride (the first and last strides may be cut), never two in one.
        assert abs(len(times) - strides) <= 2, (kind, len(times), strides)
        assert np.diff(times).min() > 0.7 / stride_frequency(rec.t, rec.contacts), kind
        # Each event keeps its place between heel strikes: 2 % of a stride at most (sd; the
        # place taken round the stride, as some fall at a heel strike). The crossing of the
        # lower flank level on the way down, in late stance, varies more with this walker
        # itself (2.2 % without noise, 2.7 % with 2 deg): 3 % there.
        k = np.searchsorted(hs, times) - 1
        ok = (k >= 0) & (k < strides)
        place = (times[ok] - hs[k[ok]]) / (hs[k[ok] + 1] - hs[k[ok]])
        ang = 2 * np.pi * place
        mean = math.atan2(np.mean(np.sin(ang)), np.mean(np.cos(ang))) / (2 * np.pi)
        spread = np.std([wrap(x - mean) for x in place])
        assert spread < (0.03 if kind == 'down_lo' else 0.02), (kind, spread)


@pytest.mark.slow
def test_sync_beats_the_fixed_frequency_generator_on_rms(rec):
    replay = Replay(rec.t, rec.angles, [(0.0, 1.2)])
    on = simulate(replay, 14.0, sync=True, sync_from=SYNC_FROM)
    off = simulate(replay, 14.0, sync=False)
    r_on = run_figures(on['t'], on['ref'], on['t'], on['meas'], SYNC_FROM, 8.0)
    r_off = run_figures(off['t'], off['ref'], off['t'], off['meas'], SYNC_FROM, 8.0)
    assert r_on['rms_deg'] < r_off['rms_deg'], (r_on, r_off)
    assert abs(r_on['frequency_error_pct']) < 1.0 < abs(r_off['frequency_error_pct'])


def test_after_a_stall_of_the_generator_it_catches_up_within_limits_and_relocks(rec):
    # A stall of the node's process (0.3 s: nothing published, no measurement taken) leaves
    # the generator behind the wearer by the stall; it resumes from its state, so the output
    # has no jump, and the sync pays the lag back within +-10 % of the cadence.  Measured:
    # errors at the hip maxima after the stall -19, -15, -6 % and then within 2 %; a 0.5 s
    # stall takes five strides (-28, -33, -23, -13, -7 %).  (A stall is a measurement gap
    # to the sync: it runs free, then re-locks through the bounded correction, without a
    # re-phase: docs/RESULTS.md, "After a stall of the generator".)
    start, length = 14.0, 0.3
    out = simulate(Replay(rec.t, rec.angles, [(0.0, 1.0)]), 24.0, sync_from=SYNC_FROM,
                   start_phase=0.25, faults=[Fault('stall', start, length)])
    before, after = out['t'] <= start, out['t'] > start + length + 1e-3
    for part in (before, after):
        _assert_within_limits({'ref': out['ref'][part]})
    # Resumed where it stopped: the first sample after the stall is one step on.
    i = np.flatnonzero(after)[0]
    assert np.all(np.abs(out['ref'][i] - out['ref'][i - 1]) <= VMAX / RATE + 1e-9)
    events, errs = _errors(out, 8.0)
    base = np.median(errs[events < start])
    late = (errs[events > start] - base)[:8]
    assert np.abs(late[0]) > 0.1, late          # it was behind, and it shows
    assert np.all(np.abs(late[3:]) <= 0.05), late  # within 5 % from the fourth maximum on
    # The bound: +-10 % of the cadence estimate (of the last 10 ms).
    lo, hi = _estimate_window(out['f_hat'])
    om = out['omega'][after]
    assert np.all(om <= 1.10 * hi[after] + 1e-9) and np.all(om >= 0.90 * lo[after] - 1e-9)


@pytest.mark.slow
@pytest.mark.parametrize('kind', ['dropout', 'nan', 'frozen', 'clock_back'])
def test_a_measurement_fault_runs_free_at_the_adapted_frequency_and_relocks(rec, kind):
    fault = Fault(kind, 9.0, 0.0 if kind == 'clock_back' else 2.0)
    out = simulate(Replay(rec.t, rec.angles, [(0.0, 1.2)]), 20.0, sync_from=SYNC_FROM,
                   faults=[fault])
    t, state, omega = out['t'], out['state'], out['omega']
    free = state == STATES.index('free')
    assert free[(t > 9.0 + 0.25) & (t < 9.3)].all(), 'the fault puts the sync in free'
    assert not free[(t > 7.0) & (t < 9.0)].any()
    # Running free: omega holds the frequency adapted before the fault (no phase correction),
    # the wearer's cadence to a stride's variability.
    adapted = out['f_hat'][np.searchsorted(t, 9.0)]
    # (A clock reset loses no data: the sync runs free only until the next gait event.)
    during = omega[(t > 9.5) & (t < 11.0)] if kind != 'clock_back' else omega[
        (t > 9.05) & (t < 9.3)]
    assert np.abs(during - adapted).max() < 1e-3 * adapted
    assert abs(adapted / (1.2 / 1.1265) - 1.0) < 0.03
    # Re-locks: back to locked within 3 strides of good data, phase error small after.
    good_from = fault.start + fault.duration
    events, errs = _errors(out, good_from)
    lock = strides_to_lock(errs)
    assert lock is not None and lock <= 3, (lock, np.round(100 * errs))
    assert (state[t > events[3]] == STATES.index('locked')).mean() > 0.9
    _assert_within_limits(out)  # no jump anywhere, fault and recovery included


def test_the_adapted_omega_stays_in_its_bounds_and_rate(rec):
    cfg = SyncConfig(omega_max=1.0, max_omega_rate=0.5)
    out = simulate(Replay(rec.t, rec.angles, [(0.0, 1.2)]), 10.0, config=cfg, sync_from=1.0)
    assert out['omega'].max() <= 1.0 + 1e-12
    assert np.abs(np.diff(out['omega'])).max() <= 0.5 / RATE + 1e-12


def test_steer_omega_pays_the_phase_debt_with_a_bounded_offset():
    ref = Reference(CocpgParams(omega=1.0), RATE)
    for _ in range(3000):  # blend in from standing first
        ref.tick()
    ref.steer_omega(1.0, 0.2, 0.3, 2.0, 2.0, 0.3)
    omegas, phases = [], []
    for _ in range(3000):
        ref.tick()
        omegas.append(ref.omega)
        phases.append(ref.phase)
    omegas = np.array(omegas)
    gained = np.sum(omegas - 1.0) / RATE  # strides run beyond the base frequency
    assert abs(gained - 0.2) < 1e-3
    assert omegas.max() <= 1.3 + 1e-12 and np.abs(np.diff(omegas)).max() <= 2.0 / RATE + 1e-12
    assert abs(omegas[-1] - 1.0) < 1e-3
    ref.release_omega()  # back to the omega parameter over transition_time
    for _ in range(1100):
        ref.tick()
    assert ref.omega == 1.0 and ref.steering is None


def test_an_omega_outside_the_sync_range_slews_into_it_without_a_jump():
    # The user's omega (1.8 Hz) above sync.omega_max (1.2 Hz) when the sync takes over.
    ref = Reference(CocpgParams(omega=1.8), RATE)
    for _ in range(3000):
        ref.tick()
    ref.steer_omega(1.0, 0.0, 0.3, 1.2, 2.0, 0.1)
    omegas = []
    for _ in range(1000):
        ref.tick()
        omegas.append(ref.omega)
    omegas = np.array([1.8] + omegas)
    assert np.abs(np.diff(omegas)).max() <= 2.0 / RATE + 1e-12  # no jump to 1.2 Hz
    inside = omegas[500:]  # in range after the slew (0.3 s); the phase gained meanwhile is
    assert inside.max() <= 1.2 + 1e-12 and inside.min() >= 0.9 - 1e-12  # paid at -10 %


@pytest.mark.parametrize('args, allowed', [
    ({'timeout': 0.0}, 'allowed [0.01, 5] s'), ({'phase_gain': math.nan}, 'allowed [0, 1]'),
    ({'omega_min': 1.5, 'omega_max': 1.0}, 'must be below'),
    ({'hysteresis': 'x'}, 'allowed [0.5, 30] deg')])
def test_invalid_sync_parameters_are_rejected_with_the_allowed_range(args, allowed):
    with pytest.raises(ValueError) as e:
        SyncConfig(**args)
    assert allowed in str(e.value) and 'sync.' in str(e.value)


def test_steer_omega_rejects_values_that_are_not_finite():
    ref = Reference(CocpgParams(), RATE)
    with pytest.raises(ValueError, match='debt must be a finite number'):
        ref.steer_omega(1.0, math.nan, 0.3, 2.0, 2.0, 0.3)
    with pytest.raises(ValueError, match='base'):
        ref.steer_omega(2.5, 0.0, 0.3, 2.0, 2.0, 0.3)


def test_wrap_keeps_phase_errors_in_half_a_stride():
    assert wrap(0.75) == -0.25 and wrap(-0.5) == -0.5 and wrap(0.49) == pytest.approx(0.49)


@pytest.mark.slow
@pytest.mark.parametrize('boy', ['boy1', 'boy7'])
def test_held_out_wearers_fda_children_stay_within_3_percent_at_the_heel_strikes(boy):
    # Not designed on: one child's cycle (Olshen et al. 1989, via the R package fda) played
    # as 30 strides with 5 % stride jitter and 1 deg of noise.
    boys = read_fda_children('/work/shared/gait-data/fda-children/'
                             'gait_hip_knee_boys01-20.csv')
    x, hip, knee = boys[boy]
    t, angles, contacts = cycle_stream(x, hip, knee, 1.0, 30, jitter=0.05, seed=1)
    angles = add_noise(angles, 1.0, seed=1)
    replay = Replay(t, angles, [(0.0, 1.0)])
    out = simulate(replay, 24.0, sync_from=SYNC_FROM, start_phase=0.37)
    f = stride_frequency(t, contacts)
    res = sync_figures(out['t'], out['ref'], run_times(replay, heel_strikes(t, contacts), 24.0),
                       lambda q: f + 0.0 * np.asarray(q), out['t'], out['omega'], SYNC_FROM,
                       SYNC_FROM + 6.0, out['t'], out['limit_events'])
    assert res['heel_phase_rms_pct'] <= 3.0, res      # seen 2.1-2.4 %
    assert res['omega_sd_pct'] <= 3.5, res            # seen 3.0-3.2 % (jitter alone: 2.9 %)
    assert res['omega_steady_max_ratio'] <= 1.10, res
    assert res['limit_events_steady'] == 0, res


class _Jump(Replay):
    """The replay jumps ``by`` s of the recording at run time ``at``: the wearer elsewhere."""

    def __init__(self, rec, speed, at, by):
        super().__init__(rec.t, rec.angles, [(0.0, speed)])
        self.at, self.by = at, by

    def tau(self, t):
        return super().tau(t) + (self.by if t >= self.at else 0.0)


@pytest.mark.slow
@pytest.mark.parametrize('jump', [0.3, 0.45, -0.3])
def test_after_a_dropout_with_the_wearer_elsewhere_it_rephases_and_relocks(rec, jump):
    # A dropout, then the measurement comes back ``jump`` of a stride away from where the
    # sync ran free (a DAQ restarted, a wearer who stopped and went on): four events in a
    # row are rejected, a new acquisition cross-fades the gait to the wearer's phase at once
    # (no jump: every step within the limits), then the bounded law holds it.  omega stays
    # within +-10 % of the cadence estimate all along: no racing, no waiting at half speed.
    f = stride_frequency(rec.t, rec.contacts)
    replay = _Jump(rec, 1.0, 9.0, jump / f)
    out = simulate(replay, 20.0, sync_from=SYNC_FROM, faults=[Fault('dropout', 8.5, 0.5)])
    t, phase = out['t'], out['phase']
    steps = np.abs(wrap(np.diff(phase)))
    assert (steps[(t[1:] > 9.0) & (t[1:] < 12.0)] > 0.1).sum() == 1, 'one re-phase'
    events, errs = _errors(out, 9.0)
    # Against the steady mean, as bench_sync counts it: the default (harmonic) map's hip
    # curve is not the wearer's, so their hip maxima (parabola tops) sit 2-3 % apart when
    # the sync has matched their top-quarter centroids.
    lock = strides_to_lock(errs - np.nanmedian(errs[-5:]))
    assert lock is not None and lock <= 3, (lock, np.round(100 * errs))  # seen 2-3
    m = t > 9.0
    ratio = out['omega'][m] / out['f_hat'][m]
    assert 0.9 - 1e-9 <= ratio.min() and ratio.max() <= 1.1 + 1e-9, (ratio.min(), ratio.max())
    _assert_within_limits(out)


@pytest.mark.slow
def test_without_rephase_the_same_error_is_waited_out_at_acquire_slowdown(rec):
    f = stride_frequency(rec.t, rec.contacts)
    replay = _Jump(rec, 1.0, 9.0, 0.3 / f)
    kw = {'sync_from': SYNC_FROM, 'faults': [Fault('dropout', 8.5, 0.5)]}
    slow = simulate(replay, 20.0, config=SyncConfig(rephase_above=0.5, acquire_slowdown=0.5),
                    **kw)
    m = slow['t'] > 9.0
    ratio = slow['omega'][m] / slow['f_hat'][m]
    assert ratio.min() < 0.6 and ratio.max() <= 1.1 + 1e-9  # sync.acquire_slowdown 0.5
    assert strides_to_lock(_errors(slow, 9.0)[1]) is not None
    _assert_within_limits(slow)


def test_the_first_maximum_after_a_start_is_timed_from_the_whole_half_cycle(rec):
    # The detector starts in the middle of a rising swing: the half-cycle it joins late
    # gives no maximum (it would be timed from its tail only); the first one it gives is
    # within 2 % of a stride of the true maximum.
    f = stride_frequency(rec.t, rec.contacts)
    true = hip_peaks(rec.t, np.radians(rec.angles[:, 0]))
    for start in np.linspace(2.0, 3.0, 6):
        det = HipEvents(math.radians(4.0))
        first = None
        for t, v in zip(rec.t, np.radians(rec.angles[:, 0])):
            if t < start:
                continue
            for te, kind in det.feed(t, v):
                if kind == 'top' and first is None:
                    first = te
            if first is not None:
                break
        assert first is not None
        err = np.min(np.abs(true - first)) * f
        assert err < 0.02, (start, err)


def test_rephase_shifts_the_phase_by_a_cross_fade_and_keeps_a_fault():
    ref = Reference(CocpgParams(), RATE)
    for _ in range(2000):
        ref.tick()
    before = ref.phase
    pos = [ref.tick()[0] for _ in range(1)]
    assert ref.rephase(0.3)
    assert abs(wrap(ref.phase - before - 0.3 - 2 * 0.9 / RATE)) < 2e-3
    pos += [ref.tick()[0] for _ in range(1500)]
    vel = np.diff(np.array(pos), axis=0) * RATE
    assert np.all(np.abs(vel) <= VMAX + 1e-9)
    for bad in (math.nan, 1.5, True, 'x'):
        with pytest.raises(ValueError, match='rephase'):
            ref.rephase(bad)
    ref.limiter.hold('a test fault')
    phase = ref.phase
    assert not ref.rephase(0.2) and ref.phase == phase and ref.fault == 'a test fault'


@pytest.mark.slow
@pytest.mark.parametrize('speed', [0.8, 1.2])
def test_steady_walking_under_sync_with_the_harmonic_map_makes_no_limit_event(rec, speed):
    # The harmonic curves follow the cadence estimate through a smooth lag, not the
    # steering's omega: a kink of omega (its slew starting or stopping at each event) taken
    # straight into the shape is an acceleration spike of the hips (up to 3500 rad/s^2
    # against the 150 allowed; 500-1200 limit events in 14 s of steady walking).
    out = simulate(Replay(rec.t, rec.angles, [(0.0, speed)]), 24.0, sync_from=SYNC_FROM)
    t, le = out['t'], out['limit_events']
    assert le[-1] - le[np.searchsorted(t, 10.0)] == 0
    _assert_within_limits(out)


def test_the_sync_matches_the_wearers_hip_event_to_the_outputs_own():
    from cocpg_core.map_params import MapConfig
    from cocpg_core.output_map import top_centroid
    harmonic = Reference(CocpgParams(omega=1.06), RATE, output_map=MapConfig())
    paper = Reference(CocpgParams(omega=1.06), RATE)
    for _ in range(3000):
        harmonic.tick()
    got = harmonic.hip_event_phase(0)
    assert got == pytest.approx(top_centroid(MapConfig().at(1.06)[0]), abs=1e-3)
    assert 0.02 < got < 0.1  # the population hip's top is skewed: after its maximum
    assert paper.hip_event_phase(0) is None


def test_the_phase_history_is_read_across_a_re_anchor_of_the_time_base():
    from cocpg_core.sync import PhaseHistory
    h = PhaseHistory(1000.0, seconds=2.0)
    t, phase = 10.0, 0.0
    for i in range(1500):  # 1.5 s on the grid, then a stall of 0.3 s, then on again
        if i == 800:
            t += 0.3
        h.record(t, phase, 1.0)
        t += 0.001
        phase = (phase + 0.001) % 1.0
    assert h.at(10.2) == pytest.approx(0.2, abs=1e-9)  # before the jump, on the grid
    # after the jump: the sample stamped t has the phase of its index
    assert h.at(10.3 + 0.9) == pytest.approx(0.9, abs=1e-9)
    assert h.at(10.3 + 0.9 + 0.0004) == pytest.approx(0.9, abs=1e-9)  # the nearest
    # inside the jump: the last phase before it (the generator did not move)
    assert h.at(10.95) == pytest.approx(0.799, abs=1e-9)
    assert h.at(9.0) is None and h.at(12.5) is None


@pytest.mark.parametrize('condition', ['speed 0.8', 'speed 1.0', 'speed 1.2', 'ramp 0.8->1.2'])
def test_with_the_backlog_enabling_at_a_wrong_omega_locks_within_3_strides(rec, condition):
    # sync.backlog (3 s): the measurements from before enabling are taken at once, so the
    # first hip maximum and the first period are known when the sync starts (seen 1-2
    # strides; 4-7 without it, the test below).
    cond = CONDITIONS[condition]
    t_rec, angles = degrade(rec.t, rec.angles, rec.contacts, **cond)
    # The ramp runs 10-20 s: the steady state, whose mean place of heel strike the lock is
    # judged against, must reach past it (as in benchmarks/bench_sync.py: 32 s).
    duration = 32.0 if 'ramp' in cond else 18.0
    out, res = _heel_figures(rec, t_rec, angles, speeds_of(cond), duration, start_phase=0.37)
    assert res['strides_to_lock'] is not None and res['strides_to_lock'] <= 3, res
    assert res['omega_reached_max_ratio'] <= 1.11, res  # seen 1.07-1.10 of the cadence
    assert res['limit_events_steady'] == 0, res
    _assert_within_limits(out)


def test_a_first_sample_within_the_start_up_allowance_is_no_dropout():
    # DDS discovery may take 0.1-2.7 s after enabling: a first sample 2 s in is the start,
    # not a gap; none within 3 s (STARTUP_S) is a dropout.
    for first, free in ((2.0, False), (3.5, True)):
        ps = PhaseSync(SyncConfig())
        ps.start()
        t = 0.0
        while t < first:
            ps.check(t, 1.0)  # the node's 10 Hz check
            t += 0.1
        ps.measure(first, 0.1, first, 1.0)
        assert (ps.state == 'free') == free, (first, ps.state, ps.reason)
        assert ps.counters['dropouts'] == int(free), (first, ps.counters)


def test_a_hole_in_the_backlog_is_a_dropout_not_a_false_stride(rec):
    # The DAQ paused for 0.4 s a second before enabling: the backlog taken at once has a
    # hole in its stamps (not in their arrival).  Joined across it, the hip's half-cycles
    # gave periods of 0.7 s for a 1.1 s stride and wrong re-phases; as a dropout the events
    # start afresh after it, and a re-phase made on a cadence that is then dropped (the
    # first guess from the 1.6 s before the hole) may be made again.
    cond = CONDITIONS['speed 1.0']
    t_rec, angles = degrade(rec.t, rec.angles, rec.contacts, **cond)
    hole = [Fault('dropout', SYNC_FROM - 1.4, 0.4)]
    out, res = _heel_figures(rec, t_rec, angles, speeds_of(cond), 18.0, start_phase=0.37,
                             faults=hole)
    assert res['strides_to_lock'] is not None and res['strides_to_lock'] <= 3, res
    assert res['heel_phase_rms_pct'] <= 2.0, res


@pytest.mark.slow
@pytest.mark.parametrize('speed', [0.8, 1.2])
def test_enabling_at_a_wrong_omega_stays_within_10_percent_of_the_cadence_estimate(rec, speed):
    # The user's omega (0.9 Hz) is 27 % above the wearer's cadence at 0.8 and 16 % below it
    # at 1.2.  Before the first measured period the first hip maximum can only re-phase on
    # that guess; the cadence then measured allows one more re-phase, and meanwhile the
    # generator runs at the estimate: never more than 10 % below or above it (not waiting
    # at half speed, as sync.acquire_slowdown 0.5 would).
    # No backlog (sync.backlog 0, or a DAQ started after enabling): the events come live.
    cond = CONDITIONS[f'speed {speed}']
    t_rec, angles = degrade(rec.t, rec.angles, rec.contacts, **cond)
    out, res = _heel_figures(rec, t_rec, angles, speeds_of(cond), 18.0, start_phase=0.37,
                             config=SyncConfig(backlog=0.0))
    m = (out['t'] > SYNC_FROM) & np.isfinite(out['f_hat'])
    omega, f_hat = out['omega'][m], out['f_hat'][m]
    ratio = omega / f_hat
    # From the user's omega the generator slews to the first estimate (sync.max_omega_rate);
    # once within 10 % of it, it stays there (against the estimate of the last 10 ms).
    near = np.flatnonzero(np.abs(ratio - 1.0) <= 0.10)
    assert near.size, (ratio.min(), ratio.max())
    lo, hi = _estimate_window(f_hat)
    omega = omega[near[0]:]
    low, high = omega / lo[near[0]:], omega / hi[near[0]:]
    assert low.min() >= 0.90 - 1e-9 and high.max() <= 1.10 + 1e-9, (low.min(), high.max())
    assert res['strides_to_lock'] is not None and res['strides_to_lock'] <= 5, res  # seen 4-5


def test_sync_overrides_take_every_sync_parameter_of_a_params_file():
    # benchmarks/bench_sync.py --offline --params FILE: the sync.* values of the file reach
    # the simulator (flat or nested, as the node reads them), not only sync.phase_offset.
    rp = {'omega': 1.0, 'sync.phase_gain': 0.6, 'sync.both_hips': False,
          'sync': {'hysteresis': 3, 'phase_gain': 0.1, 'rest_pose': 'standing'}}
    kw = sync_overrides(rp)
    assert kw == {'phase_gain': 0.6, 'both_hips': False, 'hysteresis': 3.0,
                  'rest_pose': 'standing'}
    assert SyncConfig(**kw).phase_gain == 0.6
    assert sync_overrides({'omega': 1.0}) == {}


def test_every_event_kind_of_both_hips_gets_its_place_in_the_stride(rec):
    # 16 kinds: the extremes, midline and flank crossings of both hips.  The crossing of the
    # flank after a maximum comes before the maximum is reported (at the next midline
    # crossing): it waits for the next anchor, so it too is placed, not dropped.
    from cocpg_core.sync import PhaseHistory
    rate = 200.0
    history = PhaseHistory(rate)
    ps = PhaseSync(SyncConfig())
    ps.start()
    for t, (right, left) in zip(rec.t, np.radians(rec.angles[:, :2])):
        history.record(t, (0.88 * t) % 1.0, 0.88)
        ps.sample(t, float(right), t, history, float(left))
    want = {(hip, kind) for hip in (0, 1) for kind in KINDS} - {(0, 'top')}
    assert set(ps._offsets) == want, sorted(want - set(ps._offsets))
    assert all(n >= 10 for _, n in ps._offsets.values()), ps._offsets
