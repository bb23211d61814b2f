"""
Set-up of the generator's calibration worker process (``cocpg_node``'s process pool).

The worker is spawned, waits on its task queue and, left to itself, outlives a parent that
is killed (SIGKILL, a crash): it holds both ends of its queue, so it never sees the parent
go, and it keeps multiprocessing's resource tracker alive with it.  Every crash and restart
of the generator would leave two idle processes behind.  :func:`init_worker` asks Linux to
kill the worker when its parent dies.

Signals: a terminal's Ctrl-C goes to the whole process group, the worker included, where
it used to end in a ``KeyboardInterrupt`` traceback from inside multiprocessing.  The worker
is the parent's to stop, so it ignores SIGINT; SIGTERM ends it silently (Python's default),
and :func:`stop_pool` sends it when the node stops: waiting for a worker that is still
starting up (imports, at low priority on a loaded machine) would hold the node's exit for
seconds.  To close the window between the worker's start and :func:`init_worker`, the
parent spawns it with SIGINT blocked (:func:`stop_signals_blocked`): the blocked mask is
inherited across fork and exec, and a signal that arrives meanwhile stays pending in the
parent, which handles it right after.  multiprocessing's resource tracker is started in the
same way by multiprocessing itself.
"""

import contextlib
import ctypes
import os
import signal

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def stop_signals_blocked():
    """Block SIGINT and SIGTERM in this thread while processes are spawned in the body."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def stop_pool(pool) -> None:
    """Shut ``pool`` (a ProcessPoolExecutor) down without waiting; end its workers (SIGTERM)."""
    procs = getattr(pool, '_processes', None)  # CPython's ProcessPoolExecutor: {pid: Process}
    processes = list(procs.values()) if isinstance(procs, dict) else []
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        try:
            p.terminate()
        except (OSError, ValueError, AttributeError):  # gone already
            pass


def init_worker(niceness: int, parent_pid: int) -> None:
    """Lower the worker's priority by ``niceness``; ignore SIGINT; die with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    os.nice(niceness)
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the worker may outlive a killed parent
        return
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)
