"""cocpg record: SIGTERM mid-run leaves a readable bag with what was sent; OUT is not reused."""

import contextlib
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from support.bags import read_stamps
from support.paths import ROOT, SUPPORT
from support.ros_helpers import CONFIG, node_env, start_node, stop_node

pytestmark = pytest.mark.ros


def test_sigterm_leaves_a_readable_bag_with_what_was_sent(tmp_path):
    node = start_node('--params-file', CONFIG)
    out = tmp_path / 'rec'
    rec = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cli', 'record', '-o', str(out),
                            '/cocpg/reference'], cwd=ROOT, env=node_env(),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Signal only once it records (its start can take seconds on a loaded machine; a
        # SIGTERM before it has taken the signals over is not what this tests).
        read_line(rec, 'recording /cocpg/reference', 60.0)
        time.sleep(3.0)
        rec.send_signal(signal.SIGTERM)
        rec.wait(timeout=20.0)
    finally:
        if rec.poll() is None:
            rec.kill()
        stop_node(node)
    assert rec.returncode == 0, rec.stderr.read()
    stamps, log_times = read_stamps(str(out), '/cocpg/reference')
    assert len(stamps) > 2000
    # What was sent while recording: every sample on the 1 ms grid between the first and the
    # last one received.
    expected = (stamps.max() - stamps.min()) // 1_000_000 + 1
    assert len(np.unique(stamps)) >= 0.99 * expected
    # Receive time as log time, the message's own stamp kept: close but not equal.
    assert np.all(log_times >= stamps - 1_000_000) and np.median(log_times - stamps) < 5e7


def test_existing_output_is_refused(tmp_path):
    out = tmp_path / 'rec'
    out.mkdir()
    (out / 'keep.txt').write_text('mine')
    r = subprocess.run([sys.executable, '-m', 'cocpg_ros.cli', 'record', '-o', str(out)],
                       cwd=ROOT, env=node_env(), capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and 'exists' in r.stderr
    assert (out / 'keep.txt').read_text() == 'mine' and len(os.listdir(out)) == 1


PUBLISHER = os.path.join(SUPPORT, 'stamp_publisher.py')
TOPICS3 = ('/rec_test/a', '/rec_test/b', '/rec_test/c')


def start_recorder(out, *topics):
    """Start ``cocpg record -o out topics``; stdout is read line by line by the caller."""
    return subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cli', 'record', '-o', str(out),
                             *topics], cwd=ROOT, env=node_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def start_publisher(*args):
    return subprocess.Popen([sys.executable, PUBLISHER, *args], cwd=ROOT, env=node_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def read_line(proc, prefix, timeout):
    """Return (monotonic time, line) of the next stdout line of ``proc`` starting so."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        line = proc.stdout.readline()
        if not line:
            break
        if line.startswith(prefix):
            return time.monotonic(), line.strip()
    raise AssertionError(f'no line starting with {prefix!r} within {timeout} s')


def sigint_and_time(proc, timeout=20.0):
    """Send SIGINT; return how long the process took to exit, and its remaining stdout."""
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=timeout)
    return time.monotonic() - t0, out, err


def stop_all(*procs):
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait()


@contextlib.contextmanager
def three_streams_recorded(out, duration):
    """
    Record ``TOPICS3`` into ``out`` while the publisher sends them at 1 kHz for ``duration`` s.

    Yields ``(recorder, publisher, topics the recorder announced)`` once the publisher has
    started; on exit both are killed if still running.
    """
    rec = start_recorder(out, *TOPICS3)
    pub = start_publisher('--topics', *TOPICS3, '--rate', '1000', '--duration', str(duration),
                          '--wait-subs')
    try:
        announced = {read_line(rec, 'recording', 30.0)[1].split()[1] for _ in TOPICS3}
        read_line(pub, 'start', 60.0)
        yield rec, pub, announced
    finally:
        stop_all(rec, pub)


def backlog_of(wrote_line):
    return float(wrote_line.split('writer backlog max')[1].split()[0])


def test_three_1khz_streams_are_recorded_whole_and_the_writer_keeps_up(tmp_path):
    out = tmp_path / 'rec'
    with three_streams_recorded(out, 6) as (rec, pub, announced):
        assert announced == set(TOPICS3)
        _, end = read_line(pub, 'end', 60.0)
        _, acked = read_line(pub, 'acked', 30.0)
        assert acked == 'acked True'
        stop_s, rest, err = sigint_and_time(rec)
    assert rec.returncode == 0, err
    sent = int(end.split()[2])
    assert sent == 6000
    wrote = [line for line in rest.splitlines() if line.startswith('wrote')][0]
    assert f'wrote {out}: {3 * sent} messages' in wrote
    # The writer's largest backlog stays under the flush interval (1 s), so a SIGKILL loses
    # at most about 1 s; SIGINT stops the recorder within 2 s.
    assert backlog_of(wrote) < 1.0, wrote
    assert stop_s < 2.0
    for topic in TOPICS3:
        stamps, _ = read_stamps(str(out), topic)
        assert np.array_equal(np.sort(stamps), np.arange(sent) * 1000), topic


def test_sigint_mid_stream_writes_all_it_received_within_2_s(tmp_path):
    out = tmp_path / 'rec'
    with three_streams_recorded(out, 30) as (rec, _, _):
        time.sleep(6.0)
        stop_s, rest, err = sigint_and_time(rec)
    assert rec.returncode == 0, err
    assert stop_s < 2.0, f'stopped {stop_s:.2f} s after SIGINT'
    wrote = [line for line in rest.splitlines() if line.startswith('wrote')][0]
    assert backlog_of(wrote) < 1.0, wrote
    for topic in TOPICS3:
        stamps, _ = read_stamps(str(out), topic)
        received = int(wrote.split(f'{topic}: ')[1].split(',')[0].split(')')[0])
        # Everything received is in the bag, and nothing in between is missing.
        assert len(stamps) == received > 4000, (topic, received)
        assert np.array_equal(np.sort(stamps), stamps.min() + np.arange(len(stamps)) * 1000)


def test_a_topic_that_appears_later_is_announced_and_picked_up(tmp_path):
    out = tmp_path / 'rec'
    rec = start_recorder(out, '/rec_test/late')
    pub = None
    try:
        _, waiting = read_line(rec, 'waiting for', 30.0)
        assert '/rec_test/late' in waiting
        time.sleep(2.0)
        # No waiting for the subscription: the stream starts with the publisher.
        pub = start_publisher('--topics', '/rec_test/late', '--rate', '1000', '--duration',
                              '4')
        read_line(pub, 'start', 60.0)
        _, line = read_line(rec, 'recording /rec_test/late', 10.0)
        read_line(pub, 'acked', 30.0)
        _, rest, err = sigint_and_time(rec)
    finally:
        stop_all(rec, *([pub] if pub else []))
    assert rec.returncode == 0, err
    assert 'sensor_msgs/msg/JointState' in line
    stamps, _ = read_stamps(str(out), '/rec_test/late')
    # Message i was sent about i ms after the publisher's first: the first one recorded
    # tells how long the pick-up took, DDS matching included (the 0.5 s target is
    # benchmarks/bench_recorder.py's; here, under a test load, within 1.5 s).  From then on
    # nothing is missing.
    first = int(stamps.min()) // 1000
    assert first < 1500, f'picked up {first} ms after the first message'
    assert np.array_equal(np.sort(stamps), stamps.min() + np.arange(len(stamps)) * 1000)


def test_a_topic_is_recorded_once_its_publisher_matches_and_a_silent_one_is_warned(tmp_path):
    # In this process: a publisher that matches and sends nothing, one whose QoS does not
    # match the recorder's (best effort: the recorder asks for reliable), and the recorder.
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from cocpg_ros.recorder import NO_DATA_WARN_S, Recorder
    from sensor_msgs.msg import JointState
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node('recorder_under_test', context=ctx)
    other = Node('silent_publishers', context=ctx)
    other.create_publisher(JointState, '/silent', 10)
    other.create_publisher(JointState, '/mismatched',
                           QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    executor.add_node(other)
    lines = []
    try:
        rec = Recorder(node, str(tmp_path / 'bag'), ['/silent', '/mismatched'],
                       announce=lines.append)
        t_end = time.monotonic() + 5.0
        while time.monotonic() < t_end and not any('warning: /silent' in x for x in lines):
            executor.spin_once(timeout_sec=0.05)
        time.sleep(0.5)
        for _ in range(10):
            executor.spin_once(timeout_sec=0.05)
        rec.close()
    finally:
        executor.shutdown()
        node.destroy_node()
        other.destroy_node()
        rclpy.shutdown(context=ctx)
    text = '\n'.join(lines)
    assert 'subscribed to /silent' in text and 'subscribed to /mismatched' in text, text
    assert 'recording /silent (sensor_msgs/msg/JointState)' in text, text
    assert 'recording /mismatched' not in text, text  # seen in the graph, never matched
    warned = [x for x in lines if x.startswith('warning: /silent has a matched publisher')]
    assert len(warned) == 1, text
    assert rec.silent['/silent'] > NO_DATA_WARN_S
    assert '/mismatched' not in rec.silent
