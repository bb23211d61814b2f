"""FixedRateLoop: every sample on the stamp grid, none skipped after a stall, lateness kept."""

import threading
import time

from cocpg_ros import fixed_rate
from cocpg_ros.fixed_rate import FixedRateLoop, LATENESS_BUDGET_S, MAX_SPIN_S
import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node

pytestmark = pytest.mark.ros  # times a real-time loop in this process


@pytest.fixture
def node():
    context = Context()
    rclpy.init(context=context)
    n = Node('fixed_rate_test', context=context)
    yield n
    n.destroy_node()
    rclpy.try_shutdown(context=context)


def run_loop(node, rate_hz, seconds, stall_at=None, stall_s=0.0):
    """Run a loop for ``seconds``; return (stamps, loop, wall times of the emits)."""
    stamps, walls = [], []
    lock = threading.Lock()

    def emit(stamp_ns):
        with lock:
            stamps.append(stamp_ns)
            walls.append(time.time_ns())
        if stall_at is not None and len(stamps) == stall_at:
            time.sleep(stall_s)  # the sample thread held up, as by a long stall

    loop = FixedRateLoop(node, rate_hz, emit, 'test_loop')
    loop.start()
    time.sleep(seconds)
    loop.stop()
    return stamps, loop, walls


def test_every_sample_is_emitted_on_the_stamp_grid_at_its_time(node):
    stamps, loop, walls = run_loop(node, 1000, 2.0)
    assert loop.errors == 0
    period = 1_000_000
    # Consecutive grid points: none skipped, none twice, none off the grid; the only
    # exception is a re-anchor after a starvation of more than 0.25 s (docs/SAFETY.md, L2),
    # counted, which a busy test machine may cause.
    jumps = [b - a for a, b in zip(stamps, stamps[1:]) if b - a != period]
    assert len(jumps) == loop.reanchors and all(j > 0.25e9 for j in jumps)
    assert len(stamps) >= 1900 - 1000 * loop.reanchors
    # No sample before its time: the sleep wakes at the stamp (system clock), not before.
    assert all(w >= s for s, w in zip(stamps, walls))
    # Lateness is measured and reported (what the diagnostics publish).
    assert len(loop.lateness) > 1000
    p50, p99, pmax = loop.percentiles_us([0.5, 0.99, 1.0])
    assert 0.0 <= p50 <= p99 <= pmax
    assert loop.samples == len(stamps)


def test_a_stall_is_caught_up_without_skipping_a_sample(node):
    stamps, loop, _ = run_loop(node, 1000, 1.5, stall_at=300, stall_s=0.1)
    steps = [b - a for a, b in zip(stamps, stamps[1:])]
    # The 100 samples due during the stall were emitted after it, on the grid: no jump there.
    assert all(d == 1_000_000 for d in steps[290:450])
    # Elsewhere only re-anchors of a starved test machine (> 0.25 s, counted) may jump.
    jumps = [d for d in steps if d != 1_000_000]
    assert len(jumps) == loop.reanchors and all(j > 0.25e9 for j in jumps)
    assert max(loop.lateness) >= 0.09  # and the stall shows as lateness


def test_a_stall_beyond_the_catch_up_limit_reanchors_and_counts_it(node):
    stamps, loop, _ = run_loop(node, 1000, 1.5, stall_at=200, stall_s=0.4)
    assert loop.reanchors >= 1
    jumps = [b - a for a, b in zip(stamps, stamps[1:]) if b - a != 1_000_000]
    # A jump forward per re-anchor (the stall's, and any the machine adds), on the grid between.
    assert len(jumps) == loop.reanchors and all(j > 0.25e9 for j in jumps)


def test_the_spin_is_only_what_the_measured_wake_up_error_exceeds_the_budget_by(node):
    loop = FixedRateLoop(node, 1000, lambda s: None, 'spin_test')
    loop.wake_errors.extend([20e-6] * 1000)  # a sleep that wakes on time: no spin
    loop._retune_spin()
    assert loop.spin_s == 0.0
    loop.wake_errors.extend([LATENESS_BUDGET_S + 30e-6] * 1000)
    loop._retune_spin()
    assert loop.spin_s == pytest.approx(30e-6)
    loop.wake_errors.extend([5e-3] * 1000)  # a busy machine: the spin stays short
    loop._retune_spin()
    assert loop.spin_s == MAX_SPIN_S


def test_sleep_until_never_wakes_early():
    for _ in range(200):
        deadline = time.time_ns() + 300_000
        fixed_rate.sleep_until_ns(deadline)
        assert time.time_ns() >= deadline


def _catch_up_events(node, between_each):
    """Run a 100 Hz loop whose first emit stalls 60 ms; return the order of emits and hooks."""
    events = []

    def emit(stamp_ns):
        events.append('emit')
        if events.count('emit') == 1:
            time.sleep(0.06)  # the next wake-up finds about 6 samples due: a catch-up

    loop = FixedRateLoop(node, 100, emit, 'between_test', between=lambda: events.append('cmd'),
                         between_each=between_each)
    loop.start()
    time.sleep(0.5)
    loop.stop()
    return events


def test_between_each_takes_commands_within_a_catch_up(node):
    # A lean batch loop takes a command (a stop) after every emit: it waits for at most one
    # emit, never for the whole catch-up of a late wake-up.
    events = _catch_up_events(node, between_each=True)
    assert events.count('emit') >= 20
    assert all(a != b for a, b in zip(events, events[1:])), events  # strictly alternating
    # Without it the hook runs once per wake-up: after all the samples of the catch-up.
    events = _catch_up_events(node, between_each=False)
    assert any(a == b == 'emit' for a, b in zip(events, events[1:])), events
