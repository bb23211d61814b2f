"""The sync with the wearer offline, on the shipped GaitPrint walk: lock, faults, bounds."""

import math
import os

from cocpg_core.params import CocpgParams
from cocpg_core.reference import DEFAULT_LIMITS, Reference
from cocpg_core.sync import PeakDetector, STATES, SyncConfig, wrap
from cocpg_core.sync_sim import (evaluate, Fault, hip_peaks, phase_errors, Replay, simulate,
                                 strides_to_lock)
from cocpg_ros.gait_io import read_bag
from conftest import ROOT
import numpy as np
import pytest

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


@pytest.mark.parametrize('speeds, step_at, start_phase', [
    ([(0.0, 0.8)], None, 0.5), ([(0.0, 1.0)], None, 0.25), ([(0.0, 1.2)], None, 0.5),
    ([(0.0, 1.0), (10.0, 1.2)], 10.0, 0.0)])
def test_locks_within_3_strides_and_holds_the_phase_within_3_percent(rec, speeds, step_at,
                                                                     start_phase):
    duration = 20.0 if step_at else 14.0
    out = simulate(Replay(rec.t, rec.angles, speeds), duration, start_phase=start_phase,
                   sync_from=SYNC_FROM)
    t_from = step_at or SYNC_FROM
    events, errs = _errors(out, t_from)
    lock = strides_to_lock(errs)
    assert lock is not None and lock <= 3, (lock, np.round(100 * errs))
    steady = errs[3:][np.isfinite(errs[3:])]
    assert len(steady) >= 4 and np.sqrt(np.mean(steady ** 2)) <= 0.03, np.round(100 * errs)
    # The adapted frequency is the wearer's cadence (the recording's, times the speed).
    cadence = speeds[-1][1] * (len(hip_peaks(rec.t, np.radians(rec.angles[:, 0]))) - 1) / (
        np.ptp(hip_peaks(rec.t, np.radians(rec.angles[:, 0]))))
    late = out['t'] > events[3]
    assert abs(np.median(out['omega'][late]) / cadence - 1.0) < 0.02
    _assert_within_limits(out)


def test_sync_beats_the_fixed_frequency_generator_on_rms(rec):
    replay = Replay(rec.t, rec.angles, [(0.0, 1.2)])
    on = simulate(replay, 14.0, sync=True, sync_from=SYNC_FROM)
    off = simulate(replay, 14.0, sync=False)
    r_on = evaluate(on['t'], on['ref'], on['t'], on['meas'], SYNC_FROM, 8.0)
    r_off = evaluate(off['t'], off['ref'], off['t'], off['meas'], SYNC_FROM, 8.0)
    assert r_on['rms_deg'] < r_off['rms_deg'], (r_on, r_off)
    assert abs(r_on['frequency_error_pct']) < 1.0 < abs(r_off['frequency_error_pct'])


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


def test_the_peak_detector_times_a_noisy_maximum_to_a_millisecond():
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 6.0, 1e-3)
    f = 0.9
    hip = np.radians(20.0 * np.cos(2 * np.pi * f * (t - 0.3)) + rng.normal(0, 0.05, t.size))
    det = PeakDetector(math.radians(4.0))
    peaks = [p for p in (det.feed(a, b) for a, b in zip(t, hip)) if p is not None]
    want = 0.3 + np.arange(len(peaks)) / f  # the first maximum at 0.3 s, then every stride
    assert len(peaks) == 6 and np.abs(np.array(peaks) - want).max() < 1e-3


def test_wrap_keeps_phase_errors_in_half_a_stride():
    assert wrap(0.75) == -0.25 and wrap(-0.5) == -0.5 and wrap(0.49) == pytest.approx(0.49)
