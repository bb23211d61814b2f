"""Gait measures on signals with known answers: frequency, time ratio, lag, noise, spikes."""

from cocpg_core import analysis
import numpy as np
import pytest

T = np.arange(0.0, 12.0, 0.001)


def hip_like(t, freq=1.0, rise=0.35, amp=20.0, lag=0.0):
    """Return a triangle wave rising for ``rise`` of each stride: known time ratio."""
    ph = (t * freq - lag) % 1.0
    return np.where(ph < rise, -amp + 2 * amp * ph / rise,
                    amp - 2 * amp * (ph - rise) / (1.0 - rise))


@pytest.mark.parametrize('freq', [0.3, 0.9, 2.5])
def test_stride_frequency_of_a_known_signal(freq):
    t = np.arange(0.0, 10.0 / freq, 0.001)
    assert abs(analysis.stride_frequency(t, hip_like(t, freq)) / freq - 1.0) < 1e-4


@pytest.mark.parametrize('rise', [0.3, 0.38, 0.5, 0.62])
def test_time_ratio_of_a_known_signal(rise):
    tr = analysis.time_ratio(T, hip_like(T, rise=rise))
    assert abs(tr.flexion - rise) < 0.005 and abs(tr.extension - (1 - rise)) < 0.005
    assert tr.strides >= 10


@pytest.mark.parametrize('lag', [0.0, 0.25, 0.5, 0.8])
def test_phase_difference_of_a_known_lag(lag):
    right, left = hip_like(T), hip_like(T, lag=lag)
    got = analysis.phase_difference(T, right, left)
    assert abs(((got - lag) + 0.5) % 1.0 - 0.5) < 2e-3


def test_identical_signals_have_zero_lag():
    x = hip_like(T)
    assert np.allclose(analysis.phase_differences(T, x, x), 0.0, atol=1e-9)


def test_scale_and_offset_do_not_change_the_measures():
    x = hip_like(T)
    y = 3.0 * x + 40.0
    assert analysis.stride_frequency(T, x) == pytest.approx(analysis.stride_frequency(T, y))
    assert analysis.time_ratio(T, x) == analysis.time_ratio(T, y)


def test_a_spike_does_not_add_a_stride():
    x = hip_like(T)
    x[5000] = 500.0
    assert abs(analysis.stride_frequency(T, x) - 1.0) < 1e-3


@pytest.mark.parametrize('sigma', [1.0, 3.0])
def test_noise_does_not_add_strides_or_move_the_ratio(sigma):
    x = hip_like(T) + np.random.default_rng(2).normal(0.0, sigma, len(T))
    assert abs(analysis.stride_frequency(T, x) - 1.0) < 0.01
    assert abs(analysis.time_ratio(T, x).flexion - 0.35) < 0.02


def test_a_stride_without_a_left_crossing_is_skipped_not_wrapped():
    right, left = hip_like(T), hip_like(T, lag=0.5)
    stall = (T > 4.0) & (T < 5.3)
    left[stall] = left[np.searchsorted(T, 4.0)]
    lags = analysis.phase_differences(T, right, left)
    assert len(lags) < len(analysis.stride_times(T, right))
    assert np.all(np.abs(lags - 0.5) < 0.01)


def test_too_short_or_bad_input_is_refused():
    with pytest.raises(ValueError, match='2 complete strides'):
        analysis.stride_frequency(T[:1500], hip_like(T[:1500]))
    with pytest.raises(ValueError, match='increasing'):
        analysis.stride_frequency(T[::-1], hip_like(T))
    x = hip_like(T)
    x[10] = np.nan
    with pytest.raises(ValueError, match='finite'):
        analysis.time_ratio(T, x)


def test_compare_identical_streams_and_a_known_offset_at_another_cadence():
    from cocpg_core.compare import compare
    t = np.arange(0.0, 12.0, 0.002)
    four = np.column_stack([hip_like(t), hip_like(t, lag=0.5), 30 + hip_like(t, lag=0.2),
                            30 + hip_like(t, lag=0.7)])
    same = compare(t, four, t, four)
    assert max(same.rms.values()) < 1e-9 and max(same.max_abs.values()) < 1e-9
    # The measured stream walks 10 % slower and sits 5 deg higher: only the offset remains.
    slow = np.column_stack([hip_like(t, 0.9), hip_like(t, 0.9, lag=0.5),
                            30 + hip_like(t, 0.9, lag=0.2), 30 + hip_like(t, 0.9, lag=0.7)])
    cmp = compare(t, four, t, slow + 5.0)
    for j in cmp.rms:
        assert abs(cmp.rms[j] - 5.0) < 0.2 and abs(cmp.max_abs[j] - 5.0) < 0.5
    assert abs(cmp.stride_frequency[0] - 1.0) < 1e-3 and abs(cmp.stride_frequency[1] - 0.9) < 1e-3
