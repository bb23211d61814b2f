"""
Evaluation metrics on cases with known answers, the batched cycles, the baseline and the fit.

The fit's tests generate gait with the model itself and fit it back.  What is identifiable
from a steady gait is the joint-angle output; inside the model, a, b, c, sigma and k trade
off against each other and against d11 (docs/RESULTS.md, "How the fit works, and what it
can recover"), so their tolerances are loose where the output's are tight.
"""

from cocpg_core import analysis
from cocpg_core.batch import locked_cycles
from cocpg_core.cycle import compute_locked_cycle
from cocpg_core.evaluate import evaluate, per_stride, single_lag, stream_stats
from cocpg_core.fit import _into_ranges, fit_cocpg, fit_rayleigh, from_params, legs_differ
from cocpg_core.model import joint_angles
from cocpg_core.params import CocpgParams
from cocpg_core.rayleigh import PAPER, rayleigh_cycles
from cocpg_core.simulate import simulate
import numpy as np
import pytest
from support.gaits import F, synthetic_gait

T = np.arange(0.0, 30.0, 0.005)


def test_identical_streams_have_no_error_and_zero_lag():
    g = synthetic_gait(T)
    res = evaluate(T, g, T, g)
    for align in ('per_stride', 'single_lag'):
        assert max(res[align]['rms'].values()) < 1e-9
        assert max(res[align]['max_abs'].values()) < 1e-9
    assert abs(res['single_lag']['lag_s']) < 1e-9
    assert res['per_stride']['strides'] == res['measured']['strides'] >= 25


def test_a_known_lag_is_found_and_per_stride_alignment_removes_it():
    meas = synthetic_gait(T)
    ref = synthetic_gait(T + 0.12)  # the reference runs 0.12 s ahead
    sl = single_lag(T, ref, T, meas)
    assert sl['lag_s'] == pytest.approx(-0.12, abs=2e-4)
    assert max(sl['rms'].values()) < 0.05
    ps = per_stride(T, ref, T, meas)
    assert max(ps['rms'].values()) < 0.05
    # Without alignment the lag would be an error of many degrees.
    assert np.sqrt(np.mean((ref - meas) ** 2)) > 10.0


def test_a_known_scale_gives_the_expected_error():
    meas = synthetic_gait(T)
    centre = np.array([10.0, 10.0, 0.0, 0.0])
    ref = centre + 1.1 * (meas - centre)
    ps = per_stride(T, ref, T, meas)
    # Hips: 0.1 * 25 deg amplitude; mean of the squared hip wave over phase is 1/2.
    assert ps['rms']['right_hip'] == pytest.approx(0.1 * 25.0 / np.sqrt(2.0), rel=0.02)
    assert ps['max_abs']['right_hip'] == pytest.approx(2.5, rel=0.01)
    # Knees: 0.1 * 30 * (1 + cos): RMS 0.1 * 30 * sqrt(1.5), max 0.1 * 60.
    assert ps['rms']['left_knee'] == pytest.approx(3.0 * np.sqrt(1.5), rel=0.02)
    assert ps['max_abs']['left_knee'] == pytest.approx(6.0, rel=0.01)


@pytest.mark.parametrize('rise', [0.3, 0.4, 0.5, 0.6])
def test_a_known_time_ratio_phase_and_frequency_are_measured(rise):
    g = synthetic_gait(T, rise=rise, lag=0.45)
    s = stream_stats(T, g)
    assert s['forward_share']['right_hip'] == pytest.approx(1.0 - rise, abs=0.01)
    assert s['flexion_share']['left_hip'] == pytest.approx(rise, abs=0.01)
    assert s['phase_difference'] == pytest.approx(0.45, abs=0.01)
    assert s['stride_frequency_hz'] == pytest.approx(F, rel=1e-3)


def test_streams_that_do_not_overlap_are_refused():
    g = synthetic_gait(T)
    with pytest.raises(ValueError, match='same clock'):
        per_stride(T + 1000.0, g, T, g)


def test_noise_on_the_measured_stream_counts_as_its_own_size():
    """Noise on a flat hip peak must not move the strides' phase 0 (and inflate errors)."""
    g = synthetic_gait(T)
    noisy = g + np.random.default_rng(3).normal(0.0, 0.5, g.shape)
    ps = per_stride(T, g, T, noisy)
    for j in ps['rms'].values():
        assert j == pytest.approx(0.5, rel=0.1)
    assert abs(ps['lag_median_s']) < 0.002


def test_a_pause_and_a_gap_are_left_out_and_counted():
    g = synthetic_gait(T)
    # The wearer stands still for 6 s in the middle of the run.
    t_p = np.concatenate([T[T < 10.0], np.arange(10.0, 16.0, 0.005), T[T >= 10.0] + 6.0])
    walk = synthetic_gait(T)
    stand = np.repeat(walk[np.searchsorted(T, 10.0) - 1][None, :], int(round(6 / 0.005)), 0)
    g_p = np.concatenate([walk[T < 10.0], stand, walk[T >= 10.0]])
    s = stream_stats(t_p, g_p)
    assert s['strides_left_out'] >= 1
    assert s['stride_frequency_hz'] == pytest.approx(F, rel=0.01)
    # The reference loses 3 s of messages: strides over the gap are skipped, not bridged.
    keep = (T < 12.0) | (T > 15.0)
    ps = per_stride(T[keep], g[keep], T, g)
    assert ps['strides_skipped'] >= 2 and max(ps['rms'].values()) < 1e-6
    sl = single_lag(T[keep], g[keep], T, g)
    assert sl['samples_left_out'] >= 500 and max(sl['rms'].values()) < 1e-6


def test_too_few_strides_are_refused_with_the_count():
    t = np.arange(0.0, 3.5, 0.005)
    with pytest.raises(ValueError, match=r'need at least 5 complete strides .*found [0-3]$'):
        stream_stats(t, synthetic_gait(t))


def test_batched_cycles_agree_with_the_scalar_calibration():
    shapes = [CocpgParams().shape, (4.0, 5.0, -3.0, 0.02, -1.0, 1.0),
              (6.0, 30.0, -5.0, 0.05, -4.0, 1.5)]
    b = locked_cycles(shapes, 100)
    assert b.ok.all()
    for i, s in enumerate(shapes):
        c = compute_locked_cycle(s)
        ref = np.array([c.state_at(j / 100) for j in range(100)])
        assert np.abs(b.states[i] - ref).max() < 2e-3 * c.width
        assert b.period[i] == pytest.approx(c.period, rel=1e-4)
        assert b.left_lag[i] == pytest.approx(c.left_lag, abs=1e-3)


@pytest.mark.parametrize('d', [PAPER['d'], 40.0])
def test_the_rayleigh_cycle_is_symmetric_in_time(d):
    """The paper's point: the Rayleigh CPG rises and falls in equal times (50 %)."""
    cyc = rayleigh_cycles([d], points=1000)
    assert cyc.ok.all()
    y = np.tile(cyc.states[0, :, 0], 5)
    t = np.arange(len(y)) / 1000.0
    assert analysis.time_ratio(t, y).extension == pytest.approx(0.5, abs=0.005)
    # Left leg half a stride behind.
    yl = np.tile(cyc.states[0, :, 2], 5)
    assert analysis.phase_difference(t, y, yl) == pytest.approx(0.5, abs=0.005)
    if d == PAPER['d']:
        assert cyc.period[0] == pytest.approx(2 * np.pi / PAPER['k'], rel=1e-3)


TRUE = CocpgParams(omega=1.1, a=4.8, b=10.0, c=-3.7, sigma=-1.5, k=0.8, d11=0.09, d22=0.02,
                   p1=8.0, p3=3.0, theta=2.0)


@pytest.fixture(scope='module')
def fitted():
    sim = simulate(TRUE, 30.0, 200.0)
    return sim, fit_cocpg(sim.t, sim.angles)


@pytest.mark.slow
def test_fit_recovers_the_gait_of_known_parameters(fitted):
    sim, res = fitted
    p = res.params
    assert p.omega == pytest.approx(TRUE.omega, rel=1e-3)
    assert max(res.map.rms) < 0.1  # deg: the output is recovered
    for name, tol in (('p1', 0.2), ('p3', 0.2), ('theta', 0.05)):
        assert abs(getattr(p, name) - getattr(TRUE, name)) < tol, name
    # Loosely identifiable (they trade off: see the module docstring).
    for name, tol in (('a', 0.8), ('b', 3.0), ('c', 1.2), ('d11', 0.015), ('d22', 0.004)):
        assert abs(getattr(p, name) - getattr(TRUE, name)) < tol, name
    assert res.map.asymmetric == (False, False)
    assert p.gains[:2] == (1.0, 1.0) and p.gains[2] == p.gains[3]  # one knee gain for both
    # The fitted parameters run in the generator and give the recording back.
    again = simulate(p, 10.0, 200.0)
    ev = evaluate(again.t, again.angles, sim.t, sim.angles)
    assert max(ev['per_stride']['rms'].values()) < 0.2


@pytest.mark.slow
def test_fit_finds_per_leg_differences_where_the_data_has_them():
    true = CocpgParams(omega=0.8, a=5.2, b=18.0, c=-4.2, d11=0.07, d22=0.017, p1=5.0,
                       right_hip_gain=1.2, left_hip_gain=1 / 1.2, right_hip_offset=4.0,
                       left_hip_offset=-4.0, right_knee_offset=3.0, left_knee_offset=-3.0)
    sim = simulate(true, 30.0, 200.0)
    res = fit_cocpg(sim.t, sim.angles)
    assert res.map.asymmetric == (True, True)
    p = res.params
    assert p.right_hip_gain / p.left_hip_gain == pytest.approx(1.44, rel=0.03)
    for j, want in enumerate(true.offsets):
        assert p.offsets[j] == pytest.approx(want, abs=0.5)
    assert max(res.map.rms) < 0.2


@pytest.mark.slow
def test_the_fit_never_leaves_the_parameter_ranges_and_refuses_a_non_walking_rate():
    t = np.arange(0.0, 200.0, 0.01)
    slow = synthetic_gait(t * 0.05 / F)  # 0.05 strides/s: below omega's range
    with pytest.raises(ValueError, match='omega'):
        fit_cocpg(t, slow)
    # A gait beyond the generator's amplitude (hips swinging 360 deg): refused, saying why.
    big = synthetic_gait(T, amp=(180.0, 180.0, 150.0, 150.0))
    with pytest.raises(ValueError, match='swings the hips 360 / 360 deg .* reaches 1.2 to 109'):
        fit_cocpg(T, big)
    # A large but reachable one: a valid parameter set, at the edge of the range if need be.
    res = fit_cocpg(T, synthetic_gait(T, amp=(45.0, 45.0, 50.0, 50.0)))
    CocpgParams(**res.params.as_dict())


@pytest.mark.parametrize('offset, differ', [(0.5, False), (1.5, True), (5.0, True)])
def test_legs_differ_by_a_sensor_offset_on_one_knee(offset, differ):
    g = synthetic_gait(T)
    g[:, 3] += offset
    target = fit_cocpg.__globals__['measured_target'](T, g)[0]
    assert legs_differ(target) == (False, differ)


def test_out_of_range_offsets_move_to_the_legs_and_clipping_is_reported():
    values = dict(CocpgParams().as_dict(), p1=60.0, d22=5.0)
    out, adj = _into_ranges(values)
    assert out['p1'] == 45.0
    assert out['right_hip_offset'] == out['left_hip_offset'] == 15.0
    assert out['d22'] == 2.0
    assert any(c.startswith('p1 60 -> 45') for c in adj.clipped)
    assert any(c.startswith('d22 5 -> 2') for c in adj.clipped)
    CocpgParams(**out)


@pytest.mark.slow
def test_rayleigh_baseline_is_fitted_by_the_same_procedure(fitted):
    sim, cocpg = fitted
    ray = fit_rayleigh(sim.t, sim.angles)
    assert ray.omega == pytest.approx(cocpg.omega)
    assert ray.evaluations >= 7
    # Its symmetric wave is best placed off the wearer's peak: the phase offset is fitted.
    assert ray.phase_shift != 0.0 and cocpg.phase_shift == 0.0
    # Its time ratio stays at 50 % whatever the data: COCPG's 1 - rise is out of its reach.
    g = ray.stream(sim.t, 0.0)
    assert analysis.time_ratio(sim.t, g[:, 0]).extension == pytest.approx(0.5, abs=0.01)
    assert np.sqrt(np.mean(ray.map.rms[:2] ** 2)) > 3 * np.sqrt(np.mean(cocpg.map.rms[:2] ** 2))


def test_from_params_streams_equal_the_simulated_gait():
    p = CocpgParams(right_knee_gain=1.1, left_hip_offset=-2.0)
    sim = simulate(p, 5.0, 500.0)
    model = from_params(p)
    np.testing.assert_allclose(model.stream(sim.t, 0.0), sim.angles, atol=0.05)
    lc = compute_locked_cycle(p.shape)
    np.testing.assert_allclose(joint_angles(np.array(lc.state_at(0.0)), p), sim.angles[0],
                               atol=1e-9)
