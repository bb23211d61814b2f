"""
Today's recorder (cocpg_ros/recorder.py as of commit bbcfbdc, before issue 16): the baseline.

A verbatim copy of its ``Recorder`` and ``record`` (the recovery code left out), kept so that
``benchmarks/bench_recorder.py`` can measure it against the current recorder in the same run.
Run as ``python benchmarks/recorder_baseline.py -o OUT TOPIC...``.
"""

import importlib
import os
import queue
import sys
import threading
import time
from typing import Dict, Sequence

DEFAULT_TOPICS = ('/cocpg/reference', '/cocpg/phase', '/daq/joint_states')
DISCOVERY_PERIOD_S = 0.5
FLUSH_INTERVAL_S = 1.0  # longest time a received message stays in memory only
FLUSH_RANGE_S = (0.05, 60.0)


def get_message(msgtype: str):
    """Return the Python class of a ROS 2 message type name like 'std_msgs/msg/Float64'."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


class RecorderError(Exception):
    """A recording that cannot start; the message says why."""


class Recorder:
    """
    Record ``topics`` of ``node`` into the bag folder ``out`` (see the module docstring).

    Attributes: ``received`` (messages queued per topic) and ``written`` (messages written).
    """

    def __init__(self, node, out: str, topics: Sequence[str],
                 flush_interval: float = FLUSH_INTERVAL_S):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import get_typestore, Stores
        if os.path.exists(out):
            raise RecorderError(f'{out} exists already; choose a new output folder')
        lo, hi = FLUSH_RANGE_S
        if not lo <= flush_interval <= hi:
            raise RecorderError(f'the flush interval must be {lo:g} to {hi:g} s, got '
                                f'{flush_interval:g}')
        self.flush_interval = float(flush_interval)
        self.flushes = 0
        self.node = node
        self.topics = list(topics)
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.out = out
        self.received: Dict[str, int] = dict.fromkeys(self.topics, 0)
        self.written = 0
        self._conns = {}
        self._subs = {}
        self._queue: 'queue.Queue' = queue.Queue()
        self._thread = threading.Thread(target=self._write_loop, name='bag_writer',
                                        daemon=True)
        self._thread.start()
        node.create_timer(DISCOVERY_PERIOD_S, self.discover)

    def discover(self) -> None:
        """Subscribe to every requested topic that now exists."""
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
            self._queue.put(('add', topic, msgtype))
            # Reliable, deep queue: the recorder must keep up with 3 kHz without loss.
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            self._subs[topic] = self.node.create_subscription(
                cls, topic, lambda data, t=topic: self._on_message(t, data), qos, raw=True)
            self.node.get_logger().info(f'recording {topic} ({msgtype})')

    def _on_message(self, topic: str, data: bytes) -> None:
        self._queue.put((topic, time.time_ns(), data))
        self.received[topic] += 1

    def _write_loop(self) -> None:
        next_flush = time.monotonic() + self.flush_interval
        while True:
            try:
                item = self._queue.get(timeout=max(next_flush - time.monotonic(), 0.0))
            except queue.Empty:
                item = ()
            if item is None:
                return
            if item:
                topic, stamp, data = item
                if topic == 'add':
                    self._conns[stamp] = self.writer.add_connection(stamp, data,
                                                                    typestore=self.typestore)
                else:
                    self.writer.write(self._conns[topic], stamp, data)
                    self.written += 1
            if time.monotonic() >= next_flush:
                self._flush()
                next_flush = time.monotonic() + self.flush_interval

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
        for sub in self._subs.values():
            if sub is not None:
                self.node.destroy_subscription(sub)
        self._queue.put(None)
        self._thread.join()
        self.writer.close()


def record(out: str, topics: Sequence[str], duration: float = 0.0,
           flush_interval: float = FLUSH_INTERVAL_S) -> int:
    """Run the recorder until Ctrl-C, SIGTERM or ``duration`` s; return the exit status."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    rclpy.init()
    node = Node('cocpg_recorder')
    # One executor for the whole run: rclpy.spin_once would add and remove the node on every
    # call, which costs a noticeable share of the CPU at thousands of messages per second.
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        rec = Recorder(node, out, topics or DEFAULT_TOPICS, flush_interval)
    except RecorderError as e:
        node.destroy_node()
        rclpy.try_shutdown()
        print(f'error: cocpg record: {e}', file=sys.stderr)
        return 2
    t_end = time.monotonic() + duration if duration > 0 else None
    last = time.monotonic()
    try:
        while rclpy.ok() and (t_end is None or time.monotonic() < t_end):
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:  # noqa: B902 - SIGTERM may invalidate the context mid-call
                if rclpy.ok():
                    raise
                break  # shutting down: close the bag below
            if time.monotonic() - last > 5.0:
                last = time.monotonic()
                counts = ', '.join(f'{t} {n}' for t, n in rec.received.items())
                print(f'recorded: {counts}', file=sys.stderr, flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rec.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    counts = ', '.join(f'{t}: {n}' for t, n in rec.received.items())
    print(f'wrote {out}: {rec.written} messages ({counts})')
    return 0


if __name__ == '__main__':
    import argparse
    parser = argparse.ArgumentParser(description='the recorder before issue 16')
    parser.add_argument('-o', '--output', required=True)
    parser.add_argument('topics', nargs='*')
    parser.add_argument('--flush-interval', type=float, default=FLUSH_INTERVAL_S)
    a = parser.parse_args()
    sys.exit(record(a.output, a.topics, 0.0, a.flush_interval))
