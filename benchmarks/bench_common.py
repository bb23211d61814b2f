"""
Helpers shared by the benchmarks: child processes, their CPU time, and table cells.

Imported by the scripts in this folder as ``bench_common`` (the script's folder is on
``sys.path`` when it runs).
"""

import os
import signal
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLK_TCK = os.sysconf('SC_CLK_TCK')
STOP_TIMEOUT_S = 10.0     # SIGINT, then kill after this long


def _say(msg):
    print(msg, file=sys.stderr, flush=True)


def child_env():
    """Return the environment for the child processes: the repository on PYTHONPATH."""
    env = dict(os.environ)
    env['PYTHONPATH'] = ROOT + os.pathsep + env.get('PYTHONPATH', '')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


def cpu_seconds(pid, tid=None):
    """
    Return utime + stime of a process in seconds, from ``/proc/<pid>/stat``.

    Parameters
    ----------
    pid : int
        Process id.
    tid : int or None
        A thread id: the time of that thread of ``pid`` alone; None for the whole process.

    Returns
    -------
    float
        User plus system CPU time consumed so far (s); NaN if the process is gone.

    """
    try:
        path = f'/proc/{pid}/stat' if tid is None else f'/proc/{pid}/task/{tid}/stat'
        with open(path) as f:
            fields = f.read().rsplit(')', 1)[1].split()
    except OSError:
        return float('nan')
    # fields[0] is field 3 (state); utime and stime are fields 14 and 15.
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def stop(proc, name, sig=signal.SIGINT, timeout=STOP_TIMEOUT_S, say=None):
    """
    Stop a child with a signal, killing it if it does not exit in time.

    Parameters
    ----------
    proc : subprocess.Popen
        The child.
    name : str
        Its name, for the progress line.
    sig : int
        The signal (SIGINT, as Ctrl-C, by default).
    timeout : float
        How long to wait for it to exit (s).
    say : callable or None
        Prints the progress line (default: to stderr).

    """
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            (say or _say)(f'{name} did not exit {timeout:g} s after signal {sig}; killing it')
            proc.kill()
            proc.wait()


def tail(path, n=15):
    """
    Return the last ``n`` lines of a text file.

    Parameters
    ----------
    path : str
        The file.
    n : int
        Number of lines.

    Returns
    -------
    str
        The lines, joined.

    """
    try:
        with open(path, errors='replace') as f:
            return ''.join(f.readlines()[-n:])
    except OSError:
        return ''


def fmt(value, spec):
    """
    Format a number for a table cell; NaN and None become a dash.

    Parameters
    ----------
    value : float, int or None
        The number.
    spec : str
        Format specification, e.g. ``'.1f'``.

    Returns
    -------
    str
        The cell text.

    """
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return '-'
    return format(value, spec)
