"""cocpg_core.locking: strides to lock and phase error of a reference against measured gait."""

from cocpg_core.locking import locking
from cocpg_ros import gait_io
import numpy as np
from support.paths import ROOT

BAG = f'{ROOT}/bags/gaitprint_healthy_young'


def _walk():
    rec = gait_io.read_bag(BAG)
    keep = rec.t <= 30.0
    return rec.t[keep], rec.angles[keep]


def _shifted(t, angles, lag):
    """Return the walk delayed by ``lag(t)`` seconds (a reference that lags)."""
    return np.column_stack([np.interp(t - lag, t, angles[:, j]) for j in range(4)])


def test_a_reference_in_phase_is_locked_from_the_first_stride():
    t, a = _walk()
    res = locking(t, a, t, a)
    assert res['strides_to_lock'] == 1 and res['events'] > 20
    assert abs(res['phase_error_pct']['rms']) < 1.0


def test_a_phase_error_that_decays_locks_where_it_falls_within_the_tolerance():
    t, a = _walk()
    period = 1.0 / 0.886  # s, the walk's stride
    # The reference lags by 30 % of a stride at first, falling linearly to 0 at 8 s.
    lag = 0.3 * period * np.clip(1.0 - t / 8.0, 0.0, None)
    res = locking(t, _shifted(t, a, lag), t, a)
    events = res['event_times'][:res['strides_to_lock']]
    # Locked (error within 5 %) when the lag fell below 5 % of a stride: at about 6.7 s.
    assert 5.5 < events[-1] < 8.0, events
    errors = res['phase_errors']
    assert errors[0] < -0.15  # it lagged: negative
    assert res['phase_error_pct']['max'] < 5.0


def test_events_over_a_gap_of_the_reference_are_left_out_not_judged():
    t, a = _walk()
    keep = (t < 12.0) | (t > 13.5)  # the recorder fell behind for 1.5 s
    res = locking(t[keep], a[keep], t, a)
    assert res['events_left_out'] >= 1 and res['strides_to_lock'] == 1
