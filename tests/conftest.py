"""
Shared test setup: the repository root on sys.path, paths tests use, and the markers.

The fast part of the suite, for a developer between edits (well under a minute):
``bash scripts/run test -m "not ros and not slow"``; the DDS/process tests alone:
``-m ros``.  Every test module that starts processes is marked ``ros`` here, so a new one
only has to be added to ``PROCESS_MODULES``; its tests that start none are listed in
``NO_PROCESS_TESTS``.
"""

import os
import shutil
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
# DDS stays on this machine, on a domain of the test run's own (scripts/run sets one too).
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 80))
SHARED = os.path.join(os.path.dirname(ROOT), 'shared')
GAITPRINT_CSV = os.path.join(SHARED, 'gait-data', 'gaitprint', 'healthy_young.csv')
# What the package is made of; the rest of the checkout (.venv, out/, caches) stays out.
PACKAGE_SOURCES = ('cocpg_core', 'cocpg_ros', 'config', 'launch', 'bags', 'resource',
                   'package.xml', 'setup.py', 'setup.cfg')


def copy_package(workspace) -> None:
    """Copy the package into ``workspace/src/cocpg_ros`` for a colcon build there."""
    src = os.path.join(str(workspace), 'src', 'cocpg_ros')
    os.makedirs(src)
    for name in PACKAGE_SOURCES:
        path = os.path.join(ROOT, name)
        if os.path.isdir(path):
            shutil.copytree(path, os.path.join(src, name),
                            ignore=shutil.ignore_patterns('__pycache__', '*.pyc'))
        elif os.path.exists(path):
            shutil.copy(path, os.path.join(src, name))


# Modules whose tests start nodes or tools as separate processes (DDS, subprocess).
PROCESS_MODULES = frozenset({
    'test_bad_bags', 'test_bags', 'test_cli', 'test_colcon', 'test_daq_node', 'test_demo',
    'test_evaluate_cli', 'test_hardening_params', 'test_hardening_services', 'test_long_run',
    'test_node', 'test_node_rest', 'test_node_simtime', 'test_node_startup', 'test_node_sync',
    'test_process_faults', 'test_recorder',
})
# Modules that run a real-time loop or a node in the test's own process: timed like the
# process tests, so they run with them (``ros``), never beside them at low priority.
REALTIME_MODULES = frozenset({'test_fixed_rate', 'test_handoff', 'test_node_inprocess'})
# Core tests that take seconds each.
SLOW_TESTS = frozenset({
    'test_corners_of_the_shape_ranges_give_a_stable_gait',
    'test_every_state_in_the_box_stays_finite_and_returns',
    'test_b_moves_the_time_ratio_monotonically_across_38_to_62_percent',
    'test_the_fit_never_leaves_the_parameter_ranges_and_refuses_a_non_walking_rate',
    'test_fit_finds_per_leg_differences_where_the_data_has_them',
    'test_fit_recovers_the_gait_of_known_parameters',
    'test_rayleigh_baseline_is_fitted_by_the_same_procedure',
    'test_polar_phase_is_the_cycle_phase_on_the_cycle',
    # the sync's closed-loop simulations, 1-7 s each (tests/test_sync.py)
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


# Tests of those modules that start no process, talk no DDS and time no loop (files, and
# the package in the test's process): core tests, wherever they are.
NO_PROCESS_TESTS = frozenset({
    'test_read_bag_refuses_a_bad_bag_naming_it',  # test_bad_bags.py
    'test_truncation_anywhere_and_corrupt_bytes_never_crash_or_hang',
    'test_shipped_bags_hold_the_source_recordings',  # test_bags.py
    'test_gaitprint_signs_match_the_source_columns',
    'test_bad_bags_get_a_clear_error_naming_the_bag',
    'test_bag_of_the_wrong_type_or_without_the_joints',
    'test_the_per_sample_sensor_chain_is_the_array_one_bit_for_bit',  # test_daq_node.py
    'test_results_md_holds_the_output_of_reproduce_unchanged',  # test_evaluate_cli.py
    'test_launch_files_are_importable',  # test_node_startup.py
    'test_simulate_steps_exactly_as_the_generator',  # test_simulate.py
})


# A module that uses any of these starts processes, listed above or not.
PROCESS_HINTS = ('import subprocess', 'from ros_helpers import', 'import ros_helpers')


def _starts_processes(path: str) -> bool:
    module = os.path.splitext(os.path.basename(path))[0]
    if module in PROCESS_MODULES or module in REALTIME_MODULES:
        return True
    with open(path, encoding='utf-8') as f:
        text = f.read()
    return any(h in text for h in PROCESS_HINTS)


def pytest_collection_modifyitems(config, items):
    """Mark process tests ``ros`` and the slow core tests ``slow`` (see the docstring)."""
    seen = {}
    for item in items:
        path = str(item.fspath)
        if path not in seen:
            seen[path] = _starts_processes(path)
        if seen[path] and item.originalname not in NO_PROCESS_TESTS:
            item.add_marker(pytest.mark.ros)
        if item.originalname in SLOW_TESTS:
            item.add_marker(pytest.mark.slow)
