"""
``cocpg record -o OUT [TOPICS...]``: record topics into a rosbag2 (version 9, MCAP) bag.

Each message is stored as it arrived on the wire (its own header stamp untouched), with the
receive time as the bag's log time.  Topics may appear late: the graph is looked up every
``DISCOVERY_PERIOD_S`` (50 ms) until every requested topic is subscribed
(``subscribed to TOPIC (TYPE), waiting for its publisher to match`` on stdout), and a topic
is announced as recorded only once a publisher has matched the subscription (``recording
TOPIC (TYPE), S s after start``; the node's log on stderr says it too): seeing a topic in
the graph is not yet receiving it.  A topic whose matched publisher has sent nothing
``NO_DATA_WARN_S`` (1 s) after the match gets a warning on stdout and stderr (a QoS the
publisher does not offer, a transport that does not deliver).  Subscriptions only append
the serialized bytes to a deque; one writer thread takes everything queued every
``WRITE_PERIOD_S`` (20 ms) and writes it, so a slow disk does not slow the callbacks and the
writer's backlog stays a few tens of milliseconds (``max_backlog_s``, measured as the age of
the oldest message of each batch).  The executor is rclpy's ``EventsExecutor`` (C++; about a
third of the CPU of the ``SingleThreadedExecutor`` at 3 kHz, docs/BENCHMARKS.md).  On Ctrl-C
or SIGTERM the queue is drained and the bag is closed, so everything received is readable
(with ``--linger S`` it first records on for up to S s while its topics still have
publishers: the launch files use it so that the bag ends with the generator's blend to
standing); an existing OUT is refused, never overwritten.

Killed without warning (SIGKILL, a power cut of the process), the bag has no summary and no
metadata.yaml.  So the writer closes its MCAP chunk and hands it to the operating system at
least every ``flush_interval`` seconds (default 1 s): what was received more than
``flush_interval`` before the kill, plus the writer's backlog, is in the file, and
:func:`recover` (``cocpg bag-recover``) reads it back into a complete bag.  At most the
messages of the last ``flush_interval`` seconds and those still queued for the writer are
lost (docs/SAFETY.md).  Surviving a crash of the machine would need an fsync as well; the
recorder does not do that.
"""

from collections import deque
import importlib
import os
import sys
import threading
import time
from typing import Dict, Sequence

from cocpg_core.errors import CocpgError

DEFAULT_TOPICS = ('/cocpg/reference', '/cocpg/phase', '/daq/joint_states')
DISCOVERY_PERIOD_S = 0.05  # a topic is subscribed within this long of being seen
NO_DATA_WARN_S = 1.0  # a matched publisher that sent nothing for this long is warned about
WRITE_PERIOD_S = 0.02  # the writer takes what is queued this often
FLUSH_INTERVAL_S = 1.0  # longest time a received message stays in memory only
FLUSH_RANGE_S = (0.05, 60.0)
_ADD = object()  # queue item: add a connection (the writer is not thread-safe)
LINGER_MAX_S = 60.0  # longest --linger: recording on after a stop signal (s)
DRAIN_S = 0.2  # after the linger: record on until no message came for this long (s)


def get_message(msgtype: str):
    """Return the Python class of a ROS 2 message type name like 'std_msgs/msg/Float64'."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def make_executor():
    """
    Return the executor the recorder spins: rclpy's ``EventsExecutor`` where rclpy has it.

    It runs the subscriptions from C++ and takes the GIL only for the callback itself;
    rclpy before Jazzy has no ``rclpy.experimental`` and gets the ``SingleThreadedExecutor``.
    """
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor()
    return EventsExecutor()


class RecorderError(CocpgError):
    """A recording that cannot start; the message says why."""


class Recorder:
    """
    Record ``topics`` of ``node`` into the bag folder ``out`` (see the module docstring).

    Attributes: ``received`` (messages received per topic), ``written`` (messages written),
    ``max_backlog_s`` (the largest age of a message when the writer took it),
    ``subscribed_at`` (``time.monotonic()`` at which each topic was subscribed) and
    ``started_at`` (the same clock, at construction).  ``announce`` is called with one line
    per topic subscribed (default: print it on stdout).
    """

    def __init__(self, node, out: str, topics: Sequence[str],
                 flush_interval: float = FLUSH_INTERVAL_S, announce=None):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import get_typestore, Stores
        self.started_at = time.monotonic()
        if os.path.exists(out):
            raise RecorderError(f'{out} exists already; choose a new output folder')
        lo, hi = FLUSH_RANGE_S
        if not lo <= flush_interval <= hi:
            raise RecorderError(f'the flush interval must be {lo:g} to {hi:g} s, got '
                                f'{flush_interval:g}')
        self.flush_interval = float(flush_interval)
        self.flushes = 0
        self.node = node
        self.topics = list(dict.fromkeys(topics))
        self.announce = announce or (lambda line: print(line, flush=True))
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.out = out
        self.received: Dict[str, int] = dict.fromkeys(self.topics, 0)
        self.written = 0
        self.max_backlog_s = 0.0
        self.subscribed_at: Dict[str, float] = {}
        self.matched_at: Dict[str, float] = {}
        self.silent: Dict[str, float] = {}  # topics warned about: matched, no data (s)
        self._conns = {}
        self._subs = {}
        self._types: Dict[str, str] = {}
        # Callbacks append, the writer pops from the other end: both atomic, no lock.
        self._queue: deque = deque()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._write_loop, name='bag_writer',
                                        daemon=True)
        self._thread.start()
        self.discover()
        waiting = [t for t in self.topics if t not in self._subs]
        if waiting:
            self.announce(f'waiting for {", ".join(waiting)} (no publisher yet)')
        self._timer = node.create_timer(DISCOVERY_PERIOD_S, self.discover)

    def discover(self) -> None:
        """Subscribe to every requested topic that now exists; follow the matches."""
        self._check_matches()
        if len(self._subs) == len(self.topics):
            return  # all subscribed: DDS re-matches a publisher that comes back
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        known = dict(self.node.get_topic_names_and_types())
        for topic in self.topics:
            if topic in self._subs or topic not in known:
                continue
            msgtype = known[topic][0]
            try:
                cls = get_message(msgtype)
                if msgtype not in self.typestore.types:
                    raise KeyError(f'{msgtype} is not a ROS 2 Jazzy standard type')
            except Exception as e:  # noqa: B902 - an unknown type must not stop the others
                self.node.get_logger().error(f'cannot record {topic} ({msgtype}): {e}')
                self._subs[topic] = None
                continue
            # The writer is not thread-safe: its connections are added on its own thread,
            # queued before the topic's first message.
            self._queue.append((_ADD, topic, msgtype))
            # Reliable, deep queue: the recorder must keep up with 3 kHz without loss.
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            self._subs[topic] = self.node.create_subscription(
                cls, topic, self._callback(topic), qos, raw=True)
            self.subscribed_at[topic] = time.monotonic()
            self._types[topic] = msgtype
            self.announce(f'subscribed to {topic} ({msgtype}), waiting for its publisher to '
                          'match')
        self._check_matches()

    def _check_matches(self) -> None:
        """Announce each topic once a publisher matched; warn about a silent one (once)."""
        now = time.monotonic()
        for topic, sub in self._subs.items():
            if sub is None or topic in self.silent:
                continue
            if topic not in self.matched_at:
                if sub.get_publisher_count() > 0:
                    self.matched_at[topic] = now
                    msgtype = self._types[topic]
                    self.node.get_logger().info(f'recording {topic} ({msgtype})')  # stderr
                    self.announce(f'recording {topic} ({msgtype}), '
                                  f'{now - self.started_at:.2f} s after start')
            elif not self.received[topic] and now - self.matched_at[topic] > NO_DATA_WARN_S:
                self.silent[topic] = now - self.matched_at[topic]
                line = (f'warning: {topic} has a matched publisher but no message arrived '
                        f'{self.silent[topic]:.1f} s after the match (a QoS it does not '
                        'offer, a transport that does not deliver, or it publishes nothing)')
                self.node.get_logger().warning(line)
                self.announce(line)

    def _callback(self, topic: str):
        append, now, received = self._queue.append, time.time_ns, self.received

        def on_message(data: bytes) -> None:
            append((topic, now(), data))
            received[topic] += 1
        return on_message

    def _write_loop(self) -> None:
        next_flush = time.monotonic() + self.flush_interval
        pending = self._queue
        while True:
            stopping = self._stop.wait(WRITE_PERIOD_S)
            n = len(pending)
            if n:
                oldest = pending[0]
                if oldest[0] is not _ADD:
                    self.max_backlog_s = max(self.max_backlog_s,
                                             (time.time_ns() - oldest[1]) * 1e-9)
                self._write(pending, n)
            if stopping and not pending:
                return
            if time.monotonic() >= next_flush:
                self._flush()
                next_flush = time.monotonic() + self.flush_interval

    def _write(self, pending: deque, n: int) -> None:
        """Write the ``n`` oldest items of ``pending``."""
        conns, write, pop = self._conns, self.writer.write, pending.popleft
        written = 0
        for _ in range(n):
            topic, stamp, data = pop()
            if topic is _ADD:
                conns[stamp] = self.writer.add_connection(stamp, data,
                                                          typestore=self.typestore)
            else:
                write(conns[topic], stamp, data)
                written += 1
        self.written += written

    def _flush(self) -> None:
        """Close the open MCAP chunk (if it holds messages) and hand the file to the OS."""
        storage = self.writer.storage  # rosbags' McapWriter (rosbags 0.11)
        if storage is None or not storage.chunk.msgs:
            return
        storage.close_chunk()
        storage.bio.flush()
        self.flushes += 1

    def close(self) -> None:
        """Write what is queued and close the bag (its summary makes it readable)."""
        self._timer.cancel()
        for sub in self._subs.values():
            if sub is not None:
                self.node.destroy_subscription(sub)
        self._stop.set()
        self._thread.join()
        self.writer.close()


def record(out: str, topics: Sequence[str], duration: float = 0.0,
           flush_interval: float = FLUSH_INTERVAL_S, linger: float = 0.0,
           ros_args: Sequence[str] = ()) -> int:
    """
    Run the recorder until SIGINT, SIGTERM or ``duration`` s; return the exit status.

    On the first SIGINT or SIGTERM it goes on recording for up to ``linger`` s while any
    of its topics still has a publisher (so that, stopped together with the nodes, the bag
    holds their last samples: cocpg_node's blend to standing), then closes the bag.  A
    repeat within ``stop_signals.REPEAT_S`` is the same stop; a later one ends the lingering.
    ``ros_args`` (``--ros-args ...``) go to rclpy: a node name, a namespace (relative topic
    names are resolved in it), remappings.  A process's entry point: when it returns, SIGINT
    and SIGTERM stay ignored until the process exits.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future
    from cocpg_ros.stop_signals import StopSignals
    if not 0.0 <= linger <= LINGER_MAX_S:
        print(f'error: cocpg record: the linger time must be 0 to {LINGER_MAX_S:g} s, got '
              f'{linger:g}', file=sys.stderr)
        return 2
    stop = StopSignals().install()
    rclpy.init(args=['cocpg', *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    node = Node('cocpg_recorder')
    # One executor for the whole run: rclpy.spin_once would add and remove the node on every
    # call, which costs a noticeable share of the CPU at thousands of messages per second.
    executor = make_executor()
    executor.add_node(node)
    never = Future()  # spin in slices of 0.1 s (the EventsExecutor's spin_once runs one event)
    try:
        topics = [node.resolve_topic_name(t) for t in (topics or DEFAULT_TOPICS)]
        rec = Recorder(node, out, topics, flush_interval)
    except (RecorderError, rclpy.exceptions.InvalidTopicNameException) as e:
        node.destroy_node()
        rclpy.try_shutdown()
        stop.restore()
        print(f'error: cocpg record: {e}', file=sys.stderr)
        return 2
    t_end = time.monotonic() + duration if duration > 0 else None
    last = time.monotonic()

    # Lingering: when the publishers were last counted, whether any were left, and the
    # message count and time of the last arrival (the last messages are still taken from
    # the subscriptions' queues after their publishers went: until DRAIN_S of quiet).
    published = [0.0, True]
    arrivals = [-1, 0.0]

    def go_on() -> bool:
        now = time.monotonic()
        if not stop.requested:
            return t_end is None or now < t_end
        if stop.forced or now > stop.first + linger + DRAIN_S:
            return False
        n = sum(rec.received.values())
        if n != arrivals[0]:
            arrivals[:] = n, now
        if now - published[0] >= 0.05:
            published[:] = now, any(node.count_publishers(t) for t in rec.topics)
        if published[1] and now <= stop.first + linger:
            return True
        return now - arrivals[1] < DRAIN_S

    try:
        while rclpy.ok() and go_on():
            try:
                executor.spin_until_future_complete(never, timeout_sec=0.1)
            except Exception:  # noqa: B902 - SIGTERM may invalidate the context mid-call
                if rclpy.ok():
                    raise
                break  # shutting down: close the bag below
            if time.monotonic() - last > 5.0:
                last = time.monotonic()
                counts = ', '.join(f'{t} {n}' for t, n in rec.received.items())
                print(f'recorded: {counts}; writer backlog max {rec.max_backlog_s:.3f} s',
                      file=sys.stderr, flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rec.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        stop.ignore_from_now()  # the process ends now: a late repeat must not kill it
    counts = ', '.join(f'{t}: {n}' for t, n in rec.received.items())
    print(f'wrote {out}: {rec.written} messages ({counts}); writer backlog max '
          f'{rec.max_backlog_s:.3f} s', flush=True)
    return 0


class RecoverError(CocpgError):
    """A bag that cannot be recovered; the message says why."""


def recover(bag: str, out: str) -> dict:
    """
    Read what an unfinished MCAP bag holds (a killed recorder) into a new, complete bag.

    ``bag`` is the folder (or its .mcap file).  The records are read in order with the
    ``mcap`` stream reader, which needs no summary, up to the first one that is incomplete
    or damaged; every message before it goes into the bag folder ``out`` (which must not
    exist) with its log time.  Returns ``messages`` (per topic), ``bytes_read``,
    ``bytes_total`` and ``stopped`` (why reading ended: 'end of file' or the error).
    """
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    path = bag
    if os.path.isdir(bag):
        files = sorted(f for f in os.listdir(bag) if f.endswith('.mcap'))
        if len(files) != 1:
            raise RecoverError(f'{bag}: expected one .mcap file, found {len(files)}')
        path = os.path.join(bag, files[0])
    if not os.path.isfile(path):
        raise RecoverError(f'{bag}: no such bag')
    if os.path.exists(out):
        raise RecoverError(f'{out} exists already; choose a new output folder')
    typestore = get_typestore(Stores.ROS2_JAZZY)
    schemas, channels, conns, counts = {}, {}, {}, {}
    total = os.path.getsize(path)
    writer = None
    stopped = 'end of file'
    with open(path, 'rb') as f:
        try:
            for record in StreamReader(f, record_size_limit=1 << 30).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, schemas.get(record.schema_id))
                elif isinstance(record, Message) and record.channel_id in channels:
                    topic, msgtype = channels[record.channel_id]
                    if writer is None:
                        writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
                        writer.open()
                    if topic not in conns:
                        conns[topic] = writer.add_connection(topic, msgtype,
                                                             typestore=typestore)
                        counts[topic] = 0
                    writer.write(conns[topic], record.log_time, record.data)
                    counts[topic] += 1
        except Exception as e:  # noqa: B902 - a truncated or damaged tail, of any kind
            stopped = f'{type(e).__name__}: {e}'
        read = f.tell()
    if writer is None:
        raise RecoverError(f'{bag}: no complete message in it ({stopped})')
    writer.close()
    return {'messages': counts, 'bytes_read': read, 'bytes_total': total, 'stopped': stopped}
