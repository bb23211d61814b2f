"""
SIGINT and SIGTERM as a request to stop, for the nodes and the recorder (no traceback, exit 0).

rclpy's own handlers shut the context down at the first SIGINT, from inside whatever the
process is doing: the node cannot blend to standing first, and a second signal (under
``ros2 launch`` a terminal's Ctrl-C reaches a node twice within milliseconds: from the
terminal, to the whole process group, and from launch) lands as a KeyboardInterrupt in the
middle of the clean-up.  So the processes call ``rclpy.init(...,
signal_handler_options=SignalHandlerOptions.NO)`` and install :class:`StopSignals`:

- the first SIGINT or SIGTERM sets ``requested`` (and ``name``); the main loop, which wakes
  at least every few tens of milliseconds, sees it and begins its orderly stop;
- a repeat within ``REPEAT_S`` of the first is the same stop (terminal plus launch) and is
  ignored; one later than that sets ``forced``: stop now, skipping whatever is left of the
  orderly stop (it is still handled, never raised);
- ``on_first``, if set, is called by the first signal's handler itself: it begins the stop
  while the main thread may still be busy (cocpg_node posts its blend to standing and
  cancels its calibrations), so it must not wait or take a lock;
- while ``interruptible`` (a process that is still starting up, where nothing needs an
  orderly stop yet) a signal raises :class:`StopRequested` at once instead, so a Ctrl-C
  during a long start-up does not wait for it.
"""

import os
import signal
import sys
import time
from typing import Optional

REPEAT_S = 1.0  # a second signal within this many seconds of the first is the same stop
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequested(BaseException):
    """Raised by a signal while :class:`StopSignals` is ``interruptible`` (start-up)."""


class StopSignals:
    """SIGINT and SIGTERM handlers that record a stop request; see the module docstring."""

    def __init__(self):
        self.first: Optional[float] = None  # time.monotonic() of the first signal
        self.name: Optional[str] = None  # of the first: 'SIGINT' or 'SIGTERM'
        self.last: Optional[str] = None  # of the latest
        self.count = 0
        self.forced = False
        self.interruptible = False
        self.on_first = None
        self._previous = {}

    @property
    def requested(self) -> bool:
        """Return True once a SIGINT or SIGTERM arrived."""
        return self.first is not None

    def install(self) -> 'StopSignals':
        """Install the handlers (main thread only); return self."""
        for s in SIGNALS:
            self._previous[s] = signal.signal(s, self._handle)
        return self

    def restore(self) -> None:
        """Put back the handlers that were there before :meth:`install`."""
        for s, handler in self._previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
        self._previous = {}

    def ignore_from_now(self) -> None:
        """
        Ignore SIGINT and SIGTERM from now on: for the end of a process, after its clean-up.

        Python resets its handlers to the default at exit, so a late repeat (a Ctrl-C held,
        a supervisor signalling twice) would kill the process with status -2 or -15 after
        it had stopped cleanly; an ignored signal stays ignored.
        """
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        self._previous = {}

    def _handle(self, signum, frame) -> None:
        now = time.monotonic()
        self.count += 1
        self.last = signal.Signals(signum).name
        if self.first is None:
            self.first, self.name = now, signal.Signals(signum).name
            if self.on_first is not None:
                try:
                    self.on_first()
                except Exception:  # noqa: B902 - the orderly stop follows regardless
                    pass
        elif now - self.first > REPEAT_S:
            self.forced = True
        if self.interruptible:
            raise StopRequested(self.name)


def exit_now(status) -> None:
    """
    End the process with ``status`` (None: 0) at once, after flushing stdout and stderr.

    For a node's process once its stop is over (node destroyed, rclpy shut down): the
    interpreter's finalization that would follow (atexit handlers, module teardown, the DDS
    participant's destructors) was seen to hang on the loaded machine with the GIL held, in
    about one stop in ten, until ``ros2 launch`` escalated to SIGTERM; nothing is left there
    to wait for.
    """
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):  # closed or replaced
            pass
    os._exit(int(status or 0))
