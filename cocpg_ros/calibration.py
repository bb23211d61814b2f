"""
The calibrations of new shapes (their locked cycles), in a worker process, cancelled by a stop.

A parameter set that changes the shape (a, b, c, gamma, sigma, k) needs the shape's locked
cycle (cocpg_core/cycle.py): 0.1 s to 8 s of work, done in a spawned worker process at low
priority (``WORKER_NICENESS``) so that it holds neither the GIL nor the CPU the sample
thread needs.  The parameter callback waits for it (its answer says whether the shape gives
a locked gait), in slices of ``POLL_S``, and gives up as soon as a stop asked for it:
:meth:`Calibrations.cancel` (``~/enable false``, deactivate, SIGINT/SIGTERM) makes the wait
that is under way, and every one after it while :attr:`Calibrations.refusing`, end at once
with :class:`CalibrationCancelled`; :meth:`Calibrations.kill` then ends the worker's
computation (the next calibration starts a new worker).  ``cancel`` only changes two
attributes, so a signal handler may call it.  Before the node runs (at start) a calibration
runs in the caller's process.
"""

from concurrent import futures
from concurrent.futures import CancelledError, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
import multiprocessing
import os

from cocpg_core.cycle import compute_locked_cycle, is_cached, locked_cycle, store_locked_cycle
from cocpg_core.errors import CocpgError
from cocpg_ros.worker import init_worker, stop_pool, stop_signals_blocked

WORKER_NICENESS = 10  # the calibration worker yields the CPU to the sample thread
POLL_S = 0.01  # a waiting calibration checks this often whether a stop cancelled it (s)


class CalibrationCancelled(CocpgError, RuntimeError):
    """A stop cancelled the calibration (the parameter set is refused, saying so)."""


class Calibrations:
    """The worker and the waits of one node's calibrations."""

    def __init__(self):
        self._pool = None
        self.epoch = 0  # incremented by every cancel()
        self.refusing = ''  # while set: why every calibration is refused (shutting down)
        self.cancelled = 0  # calibrations a stop ended
        self.running = 0  # calibrations being waited for now

    def start(self):
        """Start the worker and warm it up (its imports), if it is not running; return it."""
        if self._pool is not None:
            return self._pool
        # Spawned (not forked: DDS threads), at low priority.
        pool = ProcessPoolExecutor(max_workers=1, initializer=init_worker,
                                   initargs=(WORKER_NICENESS, os.getpid()),
                                   mp_context=multiprocessing.get_context('spawn'))
        with stop_signals_blocked():  # the worker ignores them, from its very start
            pool.submit(is_cached, (0.0,) * 6)
        self._pool = pool
        return pool

    def ensure(self, shape, in_worker: bool) -> None:
        """
        Make sure the locked cycle of ``shape`` is known; raise RuntimeError if it has none.

        ``in_worker``: compute it in the worker (the node runs), else here.  Raises
        :class:`CalibrationCancelled` when a stop cancels it (or came before).
        """
        if is_cached(shape):
            return
        if self.refusing:
            raise CalibrationCancelled(self.refusing)
        if not in_worker:
            locked_cycle(shape)
            return
        epoch = self.epoch
        self.running += 1
        try:
            future = self.start().submit(compute_locked_cycle, shape)
            while True:
                if self.epoch != epoch:
                    future.cancel()
                    self.cancelled += 1
                    raise CalibrationCancelled('a stop came while the shape was being '
                                               'calibrated; set it again')
                try:
                    result = future.result(timeout=POLL_S)
                    break
                except futures.TimeoutError:
                    continue
                except (BrokenProcessPool, CancelledError):
                    if self.epoch != epoch:
                        continue  # killed by a stop: reported as such above
                    raise
        finally:
            self.running -= 1
        store_locked_cycle(shape, result)

    def cancel(self, refuse_from_now: str = '') -> None:
        """End the wait under way; with ``refuse_from_now``, refuse every later one saying so."""
        if refuse_from_now:
            self.refusing = refuse_from_now
        self.epoch += 1

    def kill(self) -> None:
        """End the worker (and the calibration it computes), if one is under way."""
        if self._pool is not None and self.running:
            pool, self._pool = self._pool, None
            stop_pool(pool)

    def stop(self) -> None:
        """End the worker (the node stops)."""
        if self._pool is not None:
            pool, self._pool = self._pool, None
            stop_pool(pool)
