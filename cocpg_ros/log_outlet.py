"""
Log lines that never block: a node's logger behind a queue and a thread of its own.

rclpy's logger writes each line to stderr in the calling thread, holding the GIL: when
nobody reads the other end (a stalled terminal, an ssh session, a supervisor's pipe) the
write blocks once the pipe is full, and with it every thread of the process, the sample
thread included, and the signal handlers.  :class:`LogOutlet` has the same methods as the
logger (``debug``, ``info``, ``warning``/``warn``, ``error``, ``fatal``): a call puts the
line on a bounded queue and returns.  A thread of its own hands the lines to the logger,
each only once ``select`` says the stream can take it (a line shorter than a pipe's
buffer then never blocks); a full queue drops the oldest lines and counts them
(:attr:`LogOutlet.dropped`), and the next line written says how many were lost.

:meth:`LogOutlet.burst` writes a routine line (a parameter change) at most once per
``BURST_S``: the first at once, the rest of a burst as one line at its end, with the count
and the latest value of every name.
"""

from collections import deque
import os
import select
import threading
import time
from typing import Dict, Optional, Sequence

QUEUE_MAX = 1000  # lines kept while the stream cannot take them
MAX_CHARS = 2000  # longer lines are cut (well under a pipe's 4 kB atomic write)
POLL_S = 0.05  # a blocked stream is checked again this often (s)
BURST_S = 1.0  # a routine line at most this often (s)
LEVELS = ('debug', 'info', 'warning', 'error', 'fatal')


def log_fds() -> Sequence[int]:
    """Return the file descriptors rcutils writes log lines to (stderr, or stdout if set)."""
    return (1,) if os.environ.get('RCUTILS_LOGGING_USE_STDOUT') == '1' else (2,)


class LogOutlet:
    """A logger's lines written by a thread of their own; see the module docstring."""

    def __init__(self, logger, fds: Optional[Sequence[int]] = None, name: str = 'log_outlet'):
        self._logger = logger
        self._fds = tuple(log_fds() if fds is None else fds)
        self._queue = deque()
        self._wake = threading.Event()
        self._bursts: Dict[str, list] = {}  # key: [last written, count, {name: value}]
        self.dropped = 0
        self._dropped_told = 0
        self.written = 0
        self._running = True
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    # -- the logger's methods ---------------------------------------------------------------

    def debug(self, msg) -> None:
        """Queue a DEBUG line."""
        self._put('debug', msg)

    def info(self, msg) -> None:
        """Queue an INFO line."""
        self._put('info', msg)

    def warning(self, msg) -> None:
        """Queue a WARN line."""
        self._put('warning', msg)

    warn = warning

    def error(self, msg) -> None:
        """Queue an ERROR line."""
        self._put('error', msg)

    def fatal(self, msg) -> None:
        """Queue a FATAL line."""
        self._put('fatal', msg)

    def __getattr__(self, name):
        return getattr(self._logger, name)  # the rest of the logger's interface

    def burst(self, key: str, values: Dict[str, object]) -> None:
        """Write ``key: name=value, ...`` now, or merged into one line at a burst's end."""
        now = time.monotonic()
        state = self._bursts.get(key)
        if state is None or (not state[1] and now - state[0] >= BURST_S):
            self._bursts[key] = [now, 0, {}]
            self.info(f'{key}: ' + ', '.join(f'{k}={v}' for k, v in values.items()))
            return
        state[1] += 1
        state[2].update(values)
        self._wake.set()

    # -- the outlet's thread -----------------------------------------------------------------

    def _put(self, level: str, msg) -> None:
        text = str(msg)
        if len(text) > MAX_CHARS:
            text = text[:MAX_CHARS - 3] + '...'
        queue = self._queue
        while len(queue) >= QUEUE_MAX:
            try:
                queue.popleft()
                self.dropped += 1
            except IndexError:
                break
        queue.append((level, text))
        self._wake.set()

    def _writable(self) -> bool:
        try:
            return len(select.select([], self._fds, [], 0)[1]) == len(self._fds)
        except (OSError, ValueError):
            return True  # a closed stream: the logger copes (rcutils ignores the error)

    def _due_bursts(self, now: float) -> None:
        for key, state in list(self._bursts.items()):
            if state[1] and now - state[0] >= BURST_S:
                count, values = state[1], state[2]
                self._bursts[key] = [now, 0, {}]
                self.info(f'{key} ({count} more in {BURST_S:g} s; the latest values): '
                          + ', '.join(f'{k}={v}' for k, v in values.items()))

    def _run(self) -> None:
        queue = self._queue
        while self._running:
            self._wake.wait(POLL_S if self._bursts else 1.0)
            self._wake.clear()
            self._due_bursts(time.monotonic())
            while queue and self._running:
                if not self._writable():
                    time.sleep(POLL_S)
                    self._due_bursts(time.monotonic())
                    continue
                if self.dropped != self._dropped_told:
                    lost, self._dropped_told = self.dropped - self._dropped_told, self.dropped
                    self._logger.warning(f'{lost} log line(s) dropped: the log stream '
                                         'was not read')
                    continue
                self._write(*queue.popleft())
                self.written += 1

    def _write(self, level: str, text: str) -> None:
        # One call site per level: rclpy refuses two severities from one line of code.
        log = self._logger
        if level == 'info':
            log.info(text)
        elif level == 'warning':
            log.warning(text)
        elif level == 'error':
            log.error(text)
        elif level == 'debug':
            log.debug(text)
        else:
            log.fatal(text)

    def flush(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for the queue to be written; return True if it was."""
        t_end = time.monotonic() + timeout_s
        self._due_bursts(time.monotonic() + BURST_S)
        self._wake.set()
        while self._queue and time.monotonic() < t_end:
            time.sleep(0.01)
        return not self._queue

    def close(self, timeout_s: float = 0.5) -> None:
        """Write what is queued (at most ``timeout_s``), then stop the thread."""
        self.flush(timeout_s)
        self._running = False
        self._wake.set()
        self._thread.join(timeout=0.2)
