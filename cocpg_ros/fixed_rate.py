"""
A fixed-rate sample loop on a node's clock, shared by cocpg_node and daq_node.

Sample k stands for ``t0 + k / rate_hz`` on the node's clock (ROS time, so ``use_sim_time``
works) and is handed to ``emit(stamp_ns)`` with that stamp.  A thread sleeps to the next
sample's time (``time.sleep`` to ``SPIN_BEFORE_S`` before it, then spins); on the system
clock the deadline comes from the stamp grid itself, so after a stall the wake-ups fall back
onto it.  A late wake-up emits every sample that fell due, so no sample is skipped and the
loop never drifts from the clock.  A clock jump (a sim-time reset, a stall longer than
``MAX_CATCH_UP_S``) re-anchors ``t0``.  Chosen by measurement (docs/BENCHMARKS.md).
"""

from collections import deque
import os
import sys
import threading
import time
from typing import Callable, List, Optional

from cocpg_ros.ros_params import guard_parameter_services
from cocpg_ros.stop_signals import StopRequested, StopSignals
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

# Sleep until this long before a deadline, then spin: time.sleep overshoots by 50-100 us.
# The spin costs about SPIN_BEFORE_S * rate_hz of a core (6 % at 1 kHz).
SPIN_BEFORE_S = 60e-6
# A wake-up that finds more than this many samples due re-anchors instead of catching up
# (a stalled process or a clock jump): catching up seconds of samples at once is not useful.
MAX_CATCH_UP_S = 0.25
LATENESS_WINDOW = 2000  # samples kept for the lateness percentiles
GIL_SWITCH_INTERVAL_S = 1e-4  # bounds how long a busy callback holds back the sample loop
CALLBACK_ERRORS_LOGGED = 10


class FixedRateLoop:
    """
    Call ``emit(stamp_ns)`` once per sample of ``rate_hz`` on ``node``'s clock, in a thread.

    Attributes (read by diagnostics): ``samples``, ``reanchors``, ``errors``, ``lateness``
    (deque of the last ``LATENESS_WINDOW`` lateness values in s: the clock at wake-up minus
    the stamp of the first due sample).
    """

    def __init__(self, node, rate_hz: int, emit: Callable[[int], None], name: str,
                 realtime_priority: int = 0):
        self.node = node
        self.rate_hz = int(rate_hz)
        self.emit = emit
        self.name = name
        self.realtime_priority = int(realtime_priority)
        self.lateness = deque(maxlen=LATENESS_WINDOW)
        self.samples = 0
        self.reanchors = 0
        self.errors = 0
        self.running = False
        self._thread: Optional[threading.Thread] = None

    def start(self) -> None:
        """Start the thread."""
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

    def _set_realtime(self) -> None:
        prio = self.realtime_priority
        if prio <= 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))  # this thread only
            self.node.get_logger().info(f'{self.name} runs with SCHED_FIFO priority {prio}')
        except (OSError, AttributeError) as e:
            self.node.get_logger().warning(f'realtime_priority {prio} refused ({e}); running '
                                           'with normal scheduling')

    def _run(self):
        self._set_realtime()
        period_ns = 1_000_000_000 // self.rate_hz
        period_s = 1.0 / self.rate_hz
        max_due = max(int(MAX_CATCH_UP_S * self.rate_hz), 1)
        clock = self.node.get_clock()
        t0 = clock.now().nanoseconds
        k = 0  # next sample index; sample k stands for t0 + k * period
        while self.running and rclpy.ok(context=self.node.context):
            # Wake when the next sample's time comes; on sim time (which need not run at
            # wall speed) poll once a period.
            sim = clock.ros_time_is_active
            stamp = t0 + k * period_ns
            mono = time.monotonic()
            if sim:
                deadline = mono + period_s
            else:
                deadline = mono + (stamp - clock.now().nanoseconds) * 1e-9
            remaining = deadline - mono
            if remaining > SPIN_BEFORE_S:
                time.sleep(remaining - SPIN_BEFORE_S)
            while time.monotonic() < deadline:
                pass
            now = clock.now().nanoseconds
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


def run_node(factory: Callable, name: str, config_errors: tuple = (), args=None) -> int:
    """
    Run a node with a sample loop (``start``/``stop``) until SIGINT, SIGTERM or shutdown.

    ``factory()`` builds the node; one of ``config_errors`` (or an rclpy parameter error)
    raised there prints ``<name>: cannot start: <reason>`` and returns 1.  Its parameter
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
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        try:
            node = factory()
        except errors as e:
            print(f'{name}: cannot start: {e}', file=sys.stderr)
            return 1
        guard_parameter_services(node)
        notice_clock_wait(node)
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
