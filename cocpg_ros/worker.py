"""
Set-up of the generator's calibration worker process (``cocpg_node``'s process pool).

The worker is spawned, waits on its task queue and, left to itself, outlives a parent that
is killed (SIGKILL, a crash): it holds both ends of its queue, so it never sees the parent
go, and it keeps multiprocessing's resource tracker alive with it.  Every crash and restart
of the generator would leave two idle processes behind.  :func:`init_worker` asks Linux to
kill the worker when its parent dies.
"""

import ctypes
import os
import signal

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def init_worker(niceness: int, parent_pid: int) -> None:
    """Lower the worker's priority by ``niceness``; make it die with ``parent_pid``."""
    os.nice(niceness)
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the worker may outlive a killed parent
        return
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)
