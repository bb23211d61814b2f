"""The hand-off (cocpg_ros/handoff.py): commands run on the owner thread, in order, no lock."""

import threading
import time

from cocpg_ros.handoff import Command, Handoff, HandoffTimeout
import pytest

pytestmark = pytest.mark.ros  # times a real-time loop in this process


class Owner:
    """A thread that drains a Handoff every ``period`` s, as the sample loop does."""

    def __init__(self, period=0.001):
        self.running = False
        self.handoff = Handoff(lambda: self.running and self.thread.is_alive())
        self.period = period
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while self.running:
            self.handoff.drain()
            time.sleep(self.period)

    def __enter__(self):
        self.running = True
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.running = False
        self.thread.join()


def test_a_call_runs_on_the_owner_thread_and_answers_with_its_result():
    with Owner() as owner:
        h = owner.handoff
        assert h.call(threading.get_ident) == owner.thread.ident
        assert h.call(lambda a, b: a + b, 2, 3) == 5
        with pytest.raises(ValueError, match='refused: why'):
            h.call(_raise, ValueError('refused: why'))
        assert h.applied == 3 and h.failed == 0  # an error handed back is not a failure


def _raise(e):
    raise e


def test_commands_run_in_the_order_they_were_given_from_several_threads():
    seen = []
    with Owner(period=0.005) as owner:
        h = owner.handoff

        def client(i):
            for k in range(50):
                h.post(seen.append, (i, k))
            h.call(seen.append, (i, 'last'))

        threads = [threading.Thread(target=client, args=(i,)) for i in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    for i in range(3):
        mine = [k for j, k in seen if j == i]
        assert mine == list(range(50)) + ['last']


def test_without_a_running_owner_a_command_runs_in_the_callers_thread_after_the_queue():
    seen = []
    h = Handoff(lambda: False)
    h.post(seen.append, 1)  # no owner: runs at once
    assert h.call(threading.get_ident) == threading.get_ident()
    h.call(seen.append, 2)
    assert seen == [1, 2]


def test_a_call_not_taken_in_time_is_taken_back_and_never_runs():
    ran = []
    h = Handoff(lambda: True, timeout_s=0.1)  # an owner that runs but does not drain
    t0 = time.monotonic()
    with pytest.raises(HandoffTimeout, match='did not take the command within 0.1 s'):
        h.call(ran.append, 'late')
    assert 0.1 <= time.monotonic() - t0 < 1.0
    assert h.drain() == 0 and ran == []  # taken back: a later drain does not run it


def test_the_owner_never_waits_for_a_caller_that_runs_the_queue():
    h = Handoff(lambda: False)
    h._direct.acquire()  # a caller running the queue because no owner ran
    try:
        h._queue.append((Command(list, ()), False))
        t0 = time.perf_counter()
        assert h.drain() == 0  # skipped, not waited for
        assert time.perf_counter() - t0 < 0.01
    finally:
        h._direct.release()


def test_a_posted_command_that_raises_is_counted_and_reported_on_the_owner_thread():
    errors = []
    with Owner() as owner:
        owner.handoff._on_error = lambda cmd: errors.append((threading.get_ident(), cmd.error))
        owner.handoff.post(_raise, RuntimeError('bad steer'))
        owner.handoff.call(lambda: None)  # after it
    assert owner.handoff.failed == 1
    assert errors and errors[0][0] == owner.thread.ident
    assert 'bad steer' in str(errors[0][1])


def test_a_call_from_the_owner_thread_itself_runs_at_once():
    with Owner() as owner:
        h = owner.handoff
        # A command that calls again from the owner thread must not wait for itself.
        assert h.call(lambda: h.call(threading.get_ident)) == owner.thread.ident
