"""
Shared test setup: the repository root on sys.path, DDS on this machine, the suite's markers.

The fast part of the suite, for a developer between edits (well under a minute):
``bash scripts/run test -m "not ros and not slow"``; the DDS/process tests alone:
``-m ros``.  Each test module marks its own tests (``pytestmark = pytest.mark.ros`` for a
module, ``@pytest.mark.ros`` / ``core`` / ``slow`` for a test); tests/support/markers.py
says what the marks mean and checks them, at collection and while the tests run.
"""

import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
# DDS stays on this machine, on a domain of the test run's own (scripts/run sets one too).
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 80))

from support import markers  # noqa: E402  (after ROOT is on sys.path)

# tests/test_sync.py carries no marks of its own: its slow tests (closed-loop simulations,
# 1-7 s each) are marked here, by name.
SLOW_IN_TEST_SYNC = frozenset({
    'test_locks_and_holds_the_phase_at_the_heel_strikes_with_a_bounded_omega',
    'test_a_measurement_fault_runs_free_at_the_adapted_frequency_and_relocks',
    'test_after_a_dropout_with_the_wearer_elsewhere_it_rephases_and_relocks',
    'test_held_out_wearers_fda_children_stay_within_3_percent_at_the_heel_strikes',
    'test_steady_walking_under_sync_with_the_harmonic_map_makes_no_limit_event',
    'test_a_cadence_ramp_0_8_to_1_2_is_followed_at_the_heel_strikes',
    'test_sync_beats_the_fixed_frequency_generator_on_rms',
    'test_stride_jitter_of_5_percent_stays_within_3_percent_at_the_heel_strikes',
    'test_omega_stays_within_10_percent_of_the_cadence_estimate_once_locked',
    'test_without_rephase_the_same_error_is_waited_out_at_acquire_slowdown',
    'test_a_step_of_speed_is_in_the_cadence_estimate_within_3_percent_in_3_strides',
    'test_enabling_at_a_wrong_omega_stays_within_10_percent_of_the_cadence_estimate',
})


def pytest_configure(config):
    """Start the run-time check of the marks (tests/support/markers.py)."""
    config.pluginmanager.register(markers.ProcessGuard(), 'cocpg_process_guard')


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Mark tests/test_sync.py's slow tests; check every collected test's marks (before -m)."""
    for item in items:
        if (os.path.basename(str(item.fspath)) == 'test_sync.py'
                and item.originalname in SLOW_IN_TEST_SYNC):
            item.add_marker(pytest.mark.slow)
    markers.report_unmarked(config, items)
