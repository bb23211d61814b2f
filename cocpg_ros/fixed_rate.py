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
from typing import Callable, Dict, List, Optional, Tuple

from cocpg_ros.ros_params import guard_parameter_services
from diagnostic_msgs.msg import DiagnosticStatus
import rclpy
from rclpy.executors import ExternalShutdownException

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

    def health(self) -> Tuple[bytes, List[str], Dict[str, str]]:
        """
        Return the loop's health since the last call: ``(level, problems, values)``.

        ``level`` is a DiagnosticStatus level (OK, WARN, ERROR), ``problems`` says why in
        words, ``values`` holds the figures every node reports (achieved rate, lateness
        percentiles, samples, re-anchors, errors).  One method for both nodes'
        /diagnostics; call it from one place (the diagnostics timer).
        """
        now = time.monotonic()
        t_prev, n_prev = getattr(self, '_health_window', (now, 0))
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


def spin(node) -> None:
    """
    Spin ``node`` like ``rclpy.spin``, but outlive a callback that raises.

    With ``rclpy.spin`` one exception in any callback (a malformed request, a bug) ends the
    process, and the reference stream with it, mid-stride.  Here it is logged (the first
    ``CALLBACK_ERRORS_LOGGED``, then every 1000th) and the executor goes on; the sample loop
    runs in its own thread regardless.
    """
    executor = rclpy.get_global_executor()
    executor.add_node(node)
    failures = 0
    try:
        while executor.context.ok():
            try:
                executor.spin_once()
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


def run_node(factory: Callable, name: str, config_errors: tuple = (), args=None) -> int:
    """
    Run a node with a sample loop (``start``/``stop``) until Ctrl-C or shutdown.

    ``factory()`` builds the node; one of ``config_errors`` (or an rclpy parameter error)
    raised there prints ``<name>: cannot start: <reason>`` and returns 1.  Its parameter
    services are guarded (:func:`~cocpg_ros.ros_params.guard_parameter_services`) and it
    spins with :func:`spin`, which outlives a callback that raises.  Sets the GIL switch
    interval to ``GIL_SWITCH_INTERVAL_S`` first: the sample thread shares the GIL with the
    executor thread, and Python's default of 5 ms would let a busy callback hold it back.
    """
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    rclpy.init(args=args)
    node = None
    errors = tuple(config_errors) + (rclpy.exceptions.InvalidParameterValueException,
                                     rclpy.exceptions.InvalidParameterTypeException,
                                     rclpy.exceptions.ParameterException)
    try:
        try:
            node = factory()
        except errors as e:
            print(f'{name}: cannot start: {e}', file=sys.stderr)
            return 1
        guard_parameter_services(node)
        node.start()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.stop()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
