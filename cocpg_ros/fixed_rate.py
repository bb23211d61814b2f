"""
A fixed-rate sample loop on a node's clock, shared by cocpg_node and daq_node.

Sample k stands for ``t0 + k / rate_hz`` on the node's clock (ROS time, so ``use_sim_time``
works) and is handed to ``emit(stamp_ns)`` with that stamp.  A thread sleeps to the next
sample's time with ``clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME)``, the clock the node's
system time is read from, so the deadline is the stamp itself and after a stall the wake-ups
fall back onto the stamp grid.  The thread's timer slack is set to 1 ns (``prctl``): with
Linux's default of 50 us every wake-up would be up to 50 us late.  It spins only for the
part of the measured wake-up error that exceeds ``LATENESS_BUDGET_S`` (at most
``MAX_SPIN_S``), re-measured every ``SPIN_WINDOW`` samples; where the sleep alone is on time
(this machine), it does not spin at all.  A late wake-up emits every sample that fell due, so
no sample is skipped and the loop never drifts from the clock.  A clock jump (a sim-time
reset, a stall longer than ``MAX_CATCH_UP_S``) re-anchors ``t0``.  On sim time (which need
not run at wall speed) it polls once a period.  Chosen by measurement (docs/BENCHMARKS.md).
"""

from collections import deque
import ctypes
import ctypes.util
import os
import sys
import threading
import time
from typing import Callable, Dict, List, Optional, Tuple

from cocpg_ros.ros_params import guard_parameter_services
from cocpg_ros.stop_signals import StopRequested, StopSignals
from diagnostic_msgs.msg import DiagnosticStatus
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerOptions

# A wake-up this late is fine without a spin; the spin makes up only what the measured
# wake-up error (its 90th percentile) exceeds it by, up to MAX_SPIN_S.
LATENESS_BUDGET_S = 100e-6
MAX_SPIN_S = 150e-6
SPIN_WINDOW = 1000  # wake-ups per re-measurement of the spin
SPIN_QUANTILE = 0.9
# A wake-up that finds more than this many samples due re-anchors instead of catching up
# (a stalled process or a clock jump): catching up seconds of samples at once is not useful.
MAX_CATCH_UP_S = 0.25
LATENESS_WINDOW = 2000  # samples kept for the lateness percentiles
GIL_SWITCH_INTERVAL_S = 1e-4  # bounds how long a busy callback holds back the sample loop
CALLBACK_ERRORS_LOGGED = 10
TIMER_SLACK_NS = 1

_CLOCK_REALTIME = 0
_TIMER_ABSTIME = 1
_PR_SET_TIMERSLACK = 29
_EINTR = 4


class _Timespec(ctypes.Structure):
    _fields_ = [('tv_sec', ctypes.c_long), ('tv_nsec', ctypes.c_long)]


def _load_libc():
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)
        libc.clock_nanosleep.argtypes = [ctypes.c_int, ctypes.c_int,
                                         ctypes.POINTER(_Timespec), ctypes.c_void_p]
        libc.prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong,
                               ctypes.c_ulong]
        return libc
    except (OSError, AttributeError):
        return None  # not Linux/glibc: time.sleep stands in


_LIBC = _load_libc() if sys.platform.startswith('linux') else None


def sleep_until_ns(deadline_ns: int) -> None:
    """
    Sleep until ``time.time_ns()`` reaches ``deadline_ns`` (the system clock, absolute).

    ``clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME)`` through ctypes (which releases the
    GIL); elsewhere ``time.sleep`` of the time left.
    """
    if _LIBC is None:
        left = (deadline_ns - time.time_ns()) * 1e-9
        if left > 0.0:
            time.sleep(left)
        return
    ts = _Timespec(deadline_ns // 1_000_000_000, deadline_ns % 1_000_000_000)
    while _LIBC.clock_nanosleep(_CLOCK_REALTIME, _TIMER_ABSTIME, ctypes.byref(ts),
                                None) == _EINTR:
        pass


def set_timer_slack(ns: int = TIMER_SLACK_NS) -> bool:
    """Set the calling thread's timer slack (Linux); return True if it was set."""
    if _LIBC is None:
        return False
    return _LIBC.prctl(_PR_SET_TIMERSLACK, ns, 0, 0, 0) == 0


class FixedRateLoop:
    """
    Call ``emit(stamp_ns)`` once per sample of ``rate_hz`` on ``node``'s clock, in a thread.

    Attributes (read by diagnostics): ``samples``, ``reanchors``, ``errors``, ``lateness``
    (deque of the last ``LATENESS_WINDOW`` lateness values in s: the clock at wake-up minus
    the stamp of the first due sample), ``spin_s`` (the spin before each deadline now in
    use) and ``wake_errors`` (the last ``SPIN_WINDOW`` errors of the sleep alone, s).

    ``between()``, if given, runs on the loop's thread after each wake-up's samples, before
    it sleeps to the next (on sim time after every poll, due samples or not): where
    cocpg_node's sample thread takes the executor's commands (cocpg_ros/handoff.py), in the
    time left before the next deadline rather than before a sample goes out.  With
    ``between_each`` it runs after every emitted sample instead, also within a catch-up: for
    an ``emit`` that does a lot (a lean batch), so that a command such as a stop waits for at
    most one ``emit``, never for the whole catch-up of a late wake-up.
    """

    def __init__(self, node, rate_hz: int, emit: Callable[[int], None], name: str,
                 realtime_priority: int = 0, between: Optional[Callable[[], None]] = None,
                 between_each: bool = False):
        self.node = node
        self.between_each = bool(between_each)
        self.rate_hz = int(rate_hz)
        self.emit = emit
        self.between = between
        self.name = name
        self.realtime_priority = int(realtime_priority)
        self.lateness = deque(maxlen=LATENESS_WINDOW)
        self.wake_errors = deque(maxlen=SPIN_WINDOW)
        self.spin_s = 0.0
        self._wakes = 0
        self.samples = 0
        self.reanchors = 0
        self.errors = 0
        self.running = False
        self._thread: Optional[threading.Thread] = None
        self._health_window = (time.monotonic(), 0)  # (time, samples) at the last health()

    def start(self) -> None:
        """Start the thread (once: a running loop is left as it is)."""
        if self.running and self.alive:
            return
        self._health_window = (time.monotonic(), self.samples)
        self.running = True
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread and wait for it."""
        self.running = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    @property
    def alive(self) -> bool:
        """Return True while the thread runs (False after start means it died)."""
        return self._thread is not None and self._thread.is_alive()

    def percentiles_us(self, qs: List[float]) -> List[float]:
        """Return lateness percentiles (``qs`` in [0, 1]) in microseconds."""
        late = sorted(self.lateness)
        if not late:
            return [0.0 for _ in qs]
        return [1e6 * late[min(int(q * len(late)), len(late) - 1)] for q in qs]

    def health(self) -> Tuple[bytes, List[str], Dict[str, str]]:
        """
        Return the loop's health since the last call: ``(level, problems, values)``.

        ``level`` is a DiagnosticStatus level (OK, WARN, ERROR), ``problems`` says why in
        words, ``values`` holds the figures every node reports (achieved rate, lateness
        percentiles, samples, re-anchors, errors).  One method for both nodes'
        /diagnostics; call it from one place (the diagnostics timer).
        """
        now = time.monotonic()
        t_prev, n_prev = self._health_window
        n = self.samples
        self._health_window = (now, n)
        rate = (n - n_prev) / max(now - t_prev, 1e-9)
        p50, p99, pmax = self.percentiles_us([0.5, 0.99, 1.0])
        level, problems = DiagnosticStatus.OK, []
        if self.running and not self.alive:
            level, problems = DiagnosticStatus.ERROR, ['the sample loop has stopped']
        else:
            if self.running and n_prev > 0 and rate < 0.99 * self.rate_hz:
                problems.append(f'rate {rate:.1f} Hz below {self.rate_hz} Hz')
            if self.errors:
                problems.append(f'{self.errors} samples failed to publish')
            if problems:
                level = DiagnosticStatus.WARN
        values = {'achieved_rate_hz': f'{rate:.2f}', 'rate_hz': str(self.rate_hz),
                  'tick_lateness_p50_us': f'{p50:.0f}', 'tick_lateness_p99_us': f'{p99:.0f}',
                  'tick_lateness_max_us': f'{pmax:.0f}', 'samples_published': str(n),
                  'clock_reanchors': str(self.reanchors), 'loop_errors': str(self.errors)}
        return level, problems, values

    def _set_realtime(self) -> None:
        set_timer_slack()
        prio = self.realtime_priority
        if prio <= 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))  # this thread only
            self.node.get_logger().info(f'{self.name} runs with SCHED_FIFO priority {prio}')
        except (OSError, AttributeError) as e:
            self.node.get_logger().warning(f'realtime_priority {prio} refused ({e}); running '
                                           'with normal scheduling')

    def _retune_spin(self) -> None:
        """Spin for what the measured wake-up error exceeds the budget by (bounded)."""
        errs = sorted(self.wake_errors)
        p = errs[min(int(SPIN_QUANTILE * len(errs)), len(errs) - 1)]
        self.spin_s = min(max(p - LATENESS_BUDGET_S, 0.0), MAX_SPIN_S)

    def _wait_wall(self, stamp: int) -> int:
        """Sleep (then spin if needed) to ``stamp`` on the system clock; return the time."""
        spin_ns = int(self.spin_s * 1e9)
        target = stamp - spin_ns
        if target - time.time_ns() > 0:
            sleep_until_ns(target)
            woke = time.time_ns()
            self.wake_errors.append((woke - target) * 1e-9)
            self._wakes += 1
            if self._wakes % SPIN_WINDOW == 0:
                self._retune_spin()
            if spin_ns:
                while woke < stamp:
                    woke = time.time_ns()
            return woke
        # The node's clock without sim time is the system clock: time.time_ns() reads the
        # same (CLOCK_REALTIME) for a fraction of the cost of clock.now() (8 us here).
        return time.time_ns()

    def _run(self):
        self._set_realtime()
        period_ns = 1_000_000_000 // self.rate_hz
        period_s = 1.0 / self.rate_hz
        max_due = max(int(MAX_CATCH_UP_S * self.rate_hz), 1)
        clock = self.node.get_clock()
        t0 = clock.now().nanoseconds
        k = 0  # next sample index; sample k stands for t0 + k * period
        while self.running and rclpy.ok(context=self.node.context):
            sim = clock.ros_time_is_active
            stamp = t0 + k * period_ns
            if sim:
                time.sleep(period_s)
                now = clock.now().nanoseconds
            else:
                now = self._wait_wall(stamp)
            due = (now - t0) // period_ns + 1 - k  # samples whose time has come
            if due > 0 and not sim:
                # Lateness against the stamp of the first due sample: what a subscriber sees.
                self.lateness.append((now - stamp) * 1e-9)
            if due < -1 or due > max_due:
                # The clock jumped (sim time reset, stall): re-anchor, keep the state.
                t0 = now - k * period_ns
                due = 1
                self.reanchors += 1
            for _ in range(max(due, 0)):
                try:
                    self.emit(t0 + k * period_ns)
                    self.samples += 1
                except Exception as e:  # noqa: B902 - the loop must outlive any one sample
                    if not self.node.context.ok() or not self.running:
                        return  # shutting down: the context went away under us
                    self.errors += 1
                    if self.errors <= 3:
                        self.node.get_logger().error(f'a sample failed: {e!r}')
                k += 1
                if not self.running:
                    return  # stop() asked: not after the rest of a catch-up
                if self.between_each and not self._run_between():
                    return
            if (due <= 0 or not self.between_each) and not self._run_between():
                return

    def _run_between(self) -> bool:
        """Run ``between()`` if there is one; return False if the loop is to end."""
        if self.between is None:
            return True
        try:
            self.between()
        except Exception as e:  # noqa: B902 - as for a sample
            if not self.node.context.ok() or not self.running:
                return False
            self.errors += 1
            if self.errors <= 3:
                self.node.get_logger().error(f'between samples: {e!r}')
        return True


def spin(node, until: Optional[Callable[[], bool]] = None) -> None:
    """
    Spin ``node`` like ``rclpy.spin``, but outlive a callback that raises; stop at ``until()``.

    With ``rclpy.spin`` one exception in any callback (a malformed request, a bug) ends the
    process, and the reference stream with it, mid-stride.  Here it is logged (the first
    ``CALLBACK_ERRORS_LOGGED``, then every 1000th) and the executor goes on; the sample loop
    runs in its own thread regardless.  The executor wakes at least every ``SPIN_PERIOD_S``
    to ask ``until()`` (a stop request: a Python signal handler only runs between waits).
    """
    executor = rclpy.get_global_executor()
    executor.add_node(node)
    until = until or (lambda: False)
    failures = 0
    try:
        while executor.context.ok() and not until():
            try:
                executor.spin_once(timeout_sec=SPIN_PERIOD_S)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception as e:  # noqa: B902 - the node must outlive any one callback
                if not executor.context.ok():
                    return
                failures += 1
                if failures <= CALLBACK_ERRORS_LOGGED or failures % 1000 == 0:
                    node.get_logger().error(f'a callback raised and was skipped '
                                            f'({failures} so far): {e!r}')
    finally:
        executor.remove_node(node)


# -- stopping: signals, the shutdown hook, /clock -------------------------------------------
# A node's optional shutdown hook: ``begin_shutdown()`` starts an orderly stop (cocpg_node:
# the blend to the standing pose) and returns the seconds it needs; ``shutdown_done()`` says
# when it is over.  run_node keeps the node spinning (and its sample loop publishing) until
# then, for at most SHUTDOWN_LIMIT_S plus SHUTDOWN_SLACK_S, well inside the 5 s after which
# ros2 launch escalates SIGINT to SIGTERM.  A second signal more than
# stop_signals.REPEAT_S after the first cuts it short.
SPIN_PERIOD_S = 0.05  # longest wait of the executor: how late a stop request is seen
SHUTDOWN_LIMIT_S = 2.0  # longest orderly stop a node may ask for (s)
SHUTDOWN_SLACK_S = 0.5  # beyond what it asked for: the last samples, a loaded machine (s)
CLOCK_WAIT_NOTICE_S = 2.0  # sim time without any /clock message for this long: say so once


def _orderly_stop(node, stop: StopSignals) -> None:
    """Run the node's shutdown hook, if it has one, spinning until it is done."""
    begin = getattr(node, 'begin_shutdown', None)
    if begin is None:
        return
    needed = min(max(float(begin()), 0.0), SHUTDOWN_LIMIT_S)
    done = getattr(node, 'shutdown_done', None) or (lambda: True)
    deadline = time.monotonic() + needed + SHUTDOWN_SLACK_S
    spin(node, until=lambda: done() or stop.forced or time.monotonic() >= deadline)
    if stop.forced and not done():
        node.get_logger().warning(f'{stop.last} during the orderly stop: stopping now')
    elif not done():
        node.get_logger().warning(f'the orderly stop took longer than {needed:g} s: stopping '
                                  'now')


def notice_clock_wait(node) -> None:
    """
    Say once, in the log, that a node on sim time waits for /clock (else it is just silent).

    With ``use_sim_time`` and no message on /clock yet, the node's clock stands at 0 and the
    sample loop publishes nothing after the sample of time 0.  A one-shot wall-clock check after
    ``CLOCK_WAIT_NOTICE_S`` logs what the node waits for and how many publishers /clock has.
    """
    from rclpy.clock import Clock, ClockType
    if not node.get_parameter('use_sim_time').value:
        return
    timer = None

    def check():
        timer.cancel()
        if node.get_clock().now().nanoseconds == 0:
            count = node.count_publishers('/clock')
            node.get_logger().warning(
                f'waiting for /clock (use_sim_time is true): the clock stands at 0 and no '
                f'samples follow until the first rosgraph_msgs/Clock message arrives on '
                f'/clock ({count} publisher(s) on /clock now); start the simulation or a bag '
                f'replay with --clock, or set use_sim_time false')

    timer = node.create_timer(CLOCK_WAIT_NOTICE_S, check, clock=Clock(
        clock_type=ClockType.STEADY_TIME))


def one_line(error: BaseException) -> str:
    """Return an error's message on one line (rcl's span several, with a traceback)."""
    lines = [ln.strip() for ln in str(error).splitlines() if ln.strip()]
    return ' '.join(lines) if len(lines) <= 3 else ' / '.join(lines[:2] + lines[-1:])


def run_node(factory: Callable, name: str, config_errors: tuple = (), args=None,
             preflight: Optional[Callable] = None) -> int:
    """
    Run a node with a sample loop (``start``/``stop``) until SIGINT, SIGTERM or shutdown.

    ``factory()`` builds the node; one of ``config_errors`` (or an rclpy parameter error)
    raised there prints ``<name>: cannot start: <reason>`` and returns 1, as does
    ``preflight(argv)`` raising one of them before ``rclpy.init`` (the params files' checks,
    cocpg_ros/params_file.py) and an error of rcl's own in ``rclpy.init``.  Its parameter
    services are guarded (:func:`~cocpg_ros.ros_params.guard_parameter_services`) and it
    spins with :func:`spin`, which outlives a callback that raises.  Sets the GIL switch
    interval to ``GIL_SWITCH_INTERVAL_S`` first: the sample thread shares the GIL with the
    executor thread, and Python's default of 5 ms would let a busy callback hold it back.

    Stopping (:mod:`cocpg_ros.stop_signals`): SIGINT and SIGTERM are taken over from rclpy,
    so the first one starts an orderly stop: the node's shutdown hook if it has one
    (``begin_shutdown``/``shutdown_done``, see above; the sample loop keeps publishing),
    then ``stop()``, ``destroy_node()`` and exit status 0.  Repeats within
    ``stop_signals.REPEAT_S`` (a terminal's Ctrl-C under ros2 launch arrives twice) are the
    same stop; a later one ends the orderly stop at once.  A signal while the node is still
    being built stops the start-up at once (exit status 0).  run_node is a process's entry
    point: when it returns, SIGINT and SIGTERM stay ignored until the process exits.
    """
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    stop = StopSignals().install()
    node = None
    errors = tuple(config_errors) + (rclpy.exceptions.InvalidParameterValueException,
                                     rclpy.exceptions.InvalidParameterTypeException,
                                     rclpy.exceptions.ParameterException)
    try:
        stop.interruptible = True
        argv = sys.argv if args is None else args
        try:
            if preflight is not None:
                preflight(argv)
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        except tuple(config_errors) + (_rclpy.RCLError,) as e:
            print(f'{name}: cannot start: {one_line(e)}', file=sys.stderr)
            return 1
        try:
            node = factory()
        except errors as e:
            print(f'{name}: cannot start: {one_line(e)}', file=sys.stderr)
            return 1
        guard_parameter_services(node)
        notice_clock_wait(node)
        stop.on_first = getattr(node, 'request_stop', None)
        stop.interruptible = False
        if stop.requested:
            return 0
        node.start()
        spin(node, until=lambda: stop.requested)
        if stop.requested and not stop.forced:
            _orderly_stop(node, stop)
    except (StopRequested, KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.interruptible = False
        if node is not None:
            node.stop()
            node.destroy_node()
        rclpy.try_shutdown()
        stop.ignore_from_now()  # the process ends now: a late repeat must not kill it
    return 0
