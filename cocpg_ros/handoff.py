"""
The real-time hand-off: commands from the executor thread to the sample thread, no lock.

The sample thread owns the :class:`~cocpg_core.reference.Reference`: only it calls
``tick`` and only it changes the reference.  Everything the executor thread wants done to
the reference (a parameter change, ``~/reset_phase``, ``~/perturb``, ``~/enable``, the
sync's steering, a snapshot for the diagnostics) is a :class:`Command` put on a
:class:`Handoff`, which the sample thread drains between two samples (the loop's
``between`` hook, cocpg_ros/fixed_rate.py) and runs in order.  So the sample thread never
waits for the executor: it takes what is queued when it gets there, and a command costs
it only the command's own work.  The executor waits instead, when it needs the answer
(:meth:`Handoff.call`: a service answers after its command was taken, with what it did or
why it was refused).  This is forward_command_controller's realtime buffer turned into a
queue, so that no command overwrites another.

The queue is a ``collections.deque``: ``append``, ``popleft`` and ``remove`` are single
operations under the GIL, so neither side takes a lock.  While the sample thread is not
running (before the node is spun, after it stopped, in a test that never starts it) a
command runs in the caller's thread, after whatever is still queued, under a lock only
such callers take.  A :meth:`Handoff.call` that is not taken within its timeout is taken
back and not run (the caller reports that), so an answer never lies about what happened.
"""

from collections import deque
from concurrent import futures
from concurrent.futures import Future
import threading
import time
from typing import Callable, Optional

from cocpg_core.errors import CocpgError

COMMAND_TIMEOUT_S = 2.0  # longest wait of call() for the sample thread (s)
WAIT_SLICE_S = 0.05  # call() checks this often whether the sample thread still runs (s)
WAITS_KEPT = 1000  # waits of call() kept for the figures (s)


class HandoffTimeout(CocpgError, RuntimeError):
    """The sample thread did not take a command in time; it was not run."""


class Command(Future):
    """
    One call ``fn(*args)`` to run on the owner thread: a standard ``concurrent.futures.Future``.

    :meth:`run` sets its result or its exception; :attr:`error` is that exception (None
    while not done or when it returned).
    """

    def __init__(self, fn: Callable, args: tuple):
        super().__init__()
        self.fn = fn
        self.args = args

    def run(self) -> None:
        """Run the call; keep its result or its exception; wake the waiter."""
        try:
            result = self.fn(*self.args)
        except Exception as e:  # noqa: B902 - handed back to the caller, never raised here
            self.set_exception(e)
        else:
            self.set_result(result)

    def wait(self, timeout_s: Optional[float] = None) -> bool:
        """Wait up to ``timeout_s`` (None: for ever) for the call; return True once done."""
        return bool(futures.wait((self,), timeout=timeout_s).done)

    @property
    def error(self) -> Optional[BaseException]:
        """Return the exception the call raised (None if not done, or if it returned)."""
        return self.exception(timeout=0) if self.done() else None


class Handoff:
    """
    Commands for the thread that owns an object, drained by it between samples.

    Parameters
    ----------
    owner_running : callable
        Returns True while the owner thread runs and drains (the sample loop's ``alive``).
    on_error : callable, optional
        ``on_error(command)`` for a posted command (nobody waits for it) that raised; it runs
        on the owner thread.
    timeout_s : float
        Longest wait of :meth:`call` (s).

    """

    def __init__(self, owner_running: Callable[[], bool],
                 on_error: Optional[Callable[[Command], None]] = None,
                 timeout_s: float = COMMAND_TIMEOUT_S):
        self._queue = deque()
        self._owner_running = owner_running
        self._on_error = on_error
        self.timeout_s = float(timeout_s)
        # Held by whoever runs the queue; a caller waits for it only while no owner runs, the
        # owner never does (it skips a drain while a caller holds it).
        self._direct = threading.Lock()
        self._owner_ident: Optional[int] = None
        self.applied = 0  # commands run by the owner thread
        self.failed = 0  # posted commands that raised
        # Commands that may have changed the owned object: every one run, except those whose
        # function is in read_only (snapshots, checks), which the owner can tell apart.
        self.changes = 0
        self.read_only = set()
        self.waits = deque(maxlen=WAITS_KEPT)  # call(): from queued to done (s)

    # -- the owner thread ----------------------------------------------------------------

    def drain(self) -> int:
        """Run every queued command, oldest first; return how many (the owner thread)."""
        self._owner_ident = threading.get_ident()
        queue = self._queue
        if not queue or not self._direct.acquire(blocking=False):
            return 0  # nothing queued, or a caller runs the queue (the owner just started)
        n = 0
        try:
            while queue:
                try:
                    cmd, waited = queue.popleft()
                except IndexError:  # taken back by its caller meanwhile
                    break
                self._run(cmd, waited)
                n += 1
        finally:
            self._direct.release()
        self.applied += n
        return n

    # -- other threads -------------------------------------------------------------------

    def post(self, fn: Callable, *args) -> Command:
        """Queue ``fn(*args)`` without waiting for it (the sync's steering)."""
        cmd = Command(fn, args)
        if self._here():
            self._run(cmd, waited=False)
        else:
            self._queue.append((cmd, False))
            if not self._owner_running():
                self._drain_direct()
        return cmd

    def call(self, fn: Callable, *args):
        """
        Run ``fn(*args)`` on the owner thread; return its result or raise its exception.

        Raises :class:`HandoffTimeout` when the owner did not take it within ``timeout_s``
        (it is then taken back and never runs).
        """
        return self.call_within(self.timeout_s, fn, *args)

    def call_within(self, timeout_s: float, fn: Callable, *args):
        """:meth:`call` with a timeout of its own (s)."""
        cmd = Command(fn, args)
        if self._here():
            self._run(cmd, waited=True)
        else:
            t0 = time.monotonic()
            entry = (cmd, True)
            self._queue.append(entry)
            deadline = t0 + timeout_s
            while not cmd.wait(WAIT_SLICE_S if self._owner_running() else 0.0):
                if not self._owner_running():
                    self._drain_direct()
                elif time.monotonic() >= deadline:
                    try:
                        self._queue.remove(entry)
                    except ValueError:  # taken meanwhile: it is running, wait for it
                        cmd.wait()
                        break
                    raise HandoffTimeout(f'the sample thread did not take the command within '
                                         f'{timeout_s:g} s')
            self.waits.append(time.monotonic() - t0)
        return cmd.result()

    def _here(self) -> bool:
        """Return True when called on the owner thread itself (run at once, no queue)."""
        return threading.get_ident() == self._owner_ident and self._owner_running()

    def _run(self, cmd: Command, waited: bool) -> None:
        cmd.run()
        if cmd.fn not in self.read_only:
            self.changes += 1
        if cmd.error is not None and not waited:
            self.failed += 1
            if self._on_error is not None:
                self._on_error(cmd)

    def _drain_direct(self) -> None:
        """No owner runs: run what is queued in this thread, in order."""
        with self._direct:
            while self._queue:
                try:
                    cmd, waited = self._queue.popleft()
                except IndexError:
                    break
                self._run(cmd, waited)
