"""
Benchmark the DAQ replay at 1 kHz and the recorder's sustained throughput without loss.

What it measures, in one run, each process of its own:

1. ``daq_node`` (``python -m cocpg_ros.daq_node``, the shipped GaitPrint bag, 1 kHz) for
   ``--duration`` s (default 30) after a 3 s warm-up, with a subscriber in a separate process
   (this script again, ``--role subscriber``; reliable QoS, depth 1000):

   - **rate**: ``/daq/joint_states`` messages received per second of the window, and (unique
     stamps - 1) / stamp span; ``/daq/heel_contact`` messages per second as well;
   - **loss**: the stamps expected on the 1 ms grid ``first + k * 1 ms`` between the first
     and the last stamp received in the window, minus the unique stamps received;
   - **node-side lateness**: every ``/diagnostics`` message of the node in the window
     (``tick_lateness_p50_us``, ``_p99_us``, ``_max_us``, each over the last 2000 samples):
     median over messages of p50 and of p99, max of max;
   - **receive delay**: ``time.time()`` at the start of the subscriber's callback minus the
     header stamp (ROS time, which is system time here), p50, p99 and max;
   - **CPU** of the ``daq_node`` process: utime + stime from ``/proc/<pid>/stat`` over the
     window, in per cent of one core (the subscriber's is shown too).

2. The recorder, ``python -m cocpg_ros.cli record -o <tmp>/bag_<rate> /bench/joint_states``
   (= ``cocpg record``), as its own process, while a publisher (this script, ``--role
   publisher``; reliable QoS, depth 1000) sends ``sensor_msgs/JointState`` with 4 joints at
   3000, 6000 and 12000 messages/s for 10 s each.  Message i is stamped ``i * 1 us``, so the
   stamp is a counter and loss is counted exactly.  The publisher paces itself against
   ``time.monotonic`` in batches (sleep 1 ms, then publish every message that fell due; it
   stops at 10 s, so a publisher that cannot keep up sends fewer), waits until the recorder
   has acknowledged everything (``wait_for_all_acked``) and exits; 2 s later the recorder gets
   SIGTERM, which finishes the bag.  The bag is read back with ``rosbags``: sent, recorded
   (unique stamps), lost = sent - recorded, the achieved publish rate, and the CPU of the
   recorder (and of the publisher) over the sending window.  The demo records 3 kHz (1 kHz
   each of ``/cocpg/reference``, ``/cocpg/phase``, ``/daq/joint_states``): the check is "no
   loss at 3000 msg/s", and the largest tested rate with no loss is reported.

Run from the repository root (about 1.5 min at the defaults)::

    export ROS_DOMAIN_ID=64 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    PYTHONPATH=. .venv/bin/python benchmarks/bench_replay.py [--duration 30]

``--rates``, ``--send-duration`` and ``--repeats`` change the recorder part, ``--skip-daq``
leaves out the DAQ part and ``--keep DIR`` keeps the raw data (``.npy``, bags, logs).
Progress goes to stderr, the results to stdout as Markdown tables.  The exit status is 0 if
no message was lost at 3000 msg/s (in every repeat), 1 if one was or 3000 was not tested.
"""

import argparse
import json
import os
import platform
import re
import signal
import struct
import subprocess
import sys
import tempfile
import time

import bench_common
from bench_common import child_env, cpu_seconds, diag_metrics, fmt, stream_metrics, tail
import numpy as np
import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import get_rmw_implementation_identifier
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DAQ_TOPIC = '/daq/joint_states'
CONTACT_TOPIC = '/daq/heel_contact'
DAQ_HARDWARE_ID = '/daq'      # hardware_id of the daq node's diagnostics status
DAQ_RATE_HZ = 1000
TARGET_P99_US = 200.0  # the generator's lateness target, for comparison
BENCH_TOPIC = '/bench/joint_states'
JOINT_NAMES = ('right_hip', 'left_hip', 'right_knee', 'left_knee')
DEPTH = 1000              # reliable, keep last: the subscriber's and the publisher's history
STEP_NS = 1000            # stamp of message i of the recorder load: i * STEP_NS
BATCH_S = 1e-3            # the publisher sleeps this long between batches
MATCH_TIMEOUT_S = 60.0    # the publisher waits this long for the recorder to subscribe
MATCH_SETTLE_S = 1.0      # then this long, so that both sides have matched
ACK_TIMEOUT_S = 20.0      # wait_for_all_acked at the end of sending
DRAIN_S = 2.0             # SIGTERM to the recorder this long after the publisher exits
READY_TIMEOUT_S = 60.0    # wait this long for a first message (startup + discovery)
CLOSE_TIMEOUT_S = 120.0   # the recorder writes its queue on SIGTERM: give it time
DIAG_KEYS = ('tick_lateness_p50_us', 'tick_lateness_p99_us', 'tick_lateness_max_us',
             'samples_published', 'clock_reanchors', 'loop_errors')
DEMO_RATE = 3000          # messages/s the closed-loop demo records


progress = bench_common.progress_printer('bench_replay')


def stop(proc, name, *args, **kwargs):
    """Stop a child process (``bench_common.stop``) with this script's progress lines."""
    bench_common.stop(proc, name, *args, say=progress, **kwargs)


# -- subscriber role (DAQ) -----------------------------------------------------------------

def run_subscriber(out_dir):
    """
    Record the DAQ's topics and diagnostics until SIGINT (``bench_common.record_streams``).

    Writes ``joint.npy`` (stamp ns, receive ns of each ``/daq/joint_states`` message),
    ``contact.npy`` (receive ns of each ``/daq/heel_contact`` message) and ``diag.npy`` (the
    daq node's ``DIAG_KEYS``) to ``out_dir``; ``out_dir/ready`` marks the first message.
    """
    return bench_common.record_streams(
        out_dir, 'bench_replay_subscriber',
        [('joint', JointState, DAQ_TOPIC, True),
         ('contact', UInt8MultiArray, CONTACT_TOPIC, False)],
        DIAG_KEYS, lambda status, values: (status.hardware_id == DAQ_HARDWARE_ID
                                           and all(k in values for k in DIAG_KEYS)), DEPTH)


# -- publisher role (recorder load) --------------------------------------------------------

def run_publisher(rate_hz, duration, out_dir):
    """
    Publish JointState (4 joints) on ``BENCH_TOPIC`` at ``rate_hz`` for ``duration`` s.

    Waits for a subscriber (the recorder), then sends message i stamped ``i * STEP_NS`` ns,
    paced against ``time.monotonic`` in batches: every ``BATCH_S`` it publishes the messages
    that fell due, and it stops at ``duration`` s (plus one batch) even if it is behind.  It
    creates ``out_dir/sending`` before the first message and ``out_dir/sent`` after the last,
    waits for all to be acknowledged and writes ``out_dir/publisher.json`` (sent, target,
    send time, acknowledged).

    Parameters
    ----------
    rate_hz : int
        Target rate (messages/s).
    duration : float
        Sending time (s).
    out_dir : str
        Existing directory for the marker files and ``publisher.json``.

    Returns
    -------
    int
        Exit status: 0, or 1 if no subscriber appeared.

    """
    rclpy.init()
    node = Node('bench_replay_publisher')
    qos = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(JointState, BENCH_TOPIC, qos)
    result = {'rate_hz': rate_hz, 'target': int(round(rate_hz * duration)), 'sent': 0}
    try:
        start = time.monotonic()
        while pub.get_subscription_count() < 1:
            if time.monotonic() - start > MATCH_TIMEOUT_S:
                result['error'] = f'no subscriber in {MATCH_TIMEOUT_S:g} s'
                return 1
            time.sleep(0.05)
        result['match_s'] = time.monotonic() - start
        time.sleep(MATCH_SETTLE_S)
        msg = JointState()
        msg.name = list(JOINT_NAMES)
        msg.position = [0.1, -0.1, 0.5, 0.2]
        msg.velocity = [0.0, 0.0, 0.0, 0.0]
        stamp = msg.header.stamp
        total = result['target']
        sent = 0
        open(os.path.join(out_dir, 'sending'), 'w').close()
        t_start = time.monotonic()
        result['wall_start'] = wall_end = time.time()
        t_end = t_start
        t_stop = t_start + duration + BATCH_S
        while sent < total:
            now = time.monotonic()
            if now >= t_stop:
                break
            due = min(total, int((now - t_start) * rate_hz) + 1)
            while sent < due:
                stamp.sec, stamp.nanosec = divmod(sent * STEP_NS, 1_000_000_000)
                pub.publish(msg)
                sent += 1
                if not sent % 64 and time.monotonic() >= t_stop:
                    break
            t_end, wall_end = time.monotonic(), time.time()  # after the last publish so far
            time.sleep(BATCH_S)
        result['wall_end'] = wall_end
        open(os.path.join(out_dir, 'sent'), 'w').close()
        result['sent'] = sent
        result['send_s'] = t_end - t_start
        result['acked'] = bool(pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S)))
        result['ack_s'] = time.monotonic() - t_end
    finally:
        with open(os.path.join(out_dir, 'publisher.json'), 'w') as f:
            json.dump(result, f)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# -- main role: helpers -------------------------------------------------------------------


def wait_for_file(path, procs, timeout, what):
    """
    Wait until ``path`` exists, failing if one of ``procs`` exits or ``timeout`` passes.

    Parameters
    ----------
    path : str
        The marker file.
    procs : list of (subprocess.Popen, str, str)
        The processes that must stay alive: process, name and log file.
    timeout : float
        Longest wait (s).
    what : str
        What is awaited, for the error message.

    Returns
    -------
    float
        The time waited (s).

    """
    start = time.monotonic()
    while not os.path.exists(path):
        for proc, name, log in procs:
            if proc.poll() is not None:
                raise RuntimeError(f'{name} exited (status {proc.returncode}) while waiting '
                                   f'for {what}\n{tail(log)}')
        if time.monotonic() - start > timeout:
            raise RuntimeError(f'no {what} in {timeout:g} s\n' + '\n'.join(
                f'{name}:\n{tail(log)}' for _, name, log in procs))
        time.sleep(0.01)
    return time.monotonic() - start


# -- part 1: the DAQ replay ----------------------------------------------------------------

def measure_daq(duration, warmup, tmp):
    """
    Run daq_node at 1 kHz with a subscriber; warm up, measure, stop both.

    Parameters
    ----------
    duration : float
        Length of the measured window (s).
    warmup : float
        Time between the first message and the start of the window (s).
    tmp : str
        Temporary directory for this run.

    Returns
    -------
    dict
        Raw results: ``joint``, ``contact`` and ``diag`` arrays (see ``run_subscriber``),
        the window ``t0_ns`` and ``t1_ns`` (``time.time_ns()``), and ``cpu`` and ``sub_cpu``
        (per cent of one core).

    """
    out = os.path.join(tmp, 'daq')
    os.makedirs(out)
    env = child_env()
    sub_log = os.path.join(out, 'subscriber.log')
    daq_log = os.path.join(out, 'daq_node.log')
    with open(sub_log, 'w') as f:
        sub = subprocess.Popen([sys.executable, os.path.abspath(__file__), '--role',
                                'subscriber', '--out', out], env=env, cwd=ROOT, stdout=f,
                               stderr=subprocess.STDOUT)
    with open(daq_log, 'w') as f:
        daq = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.daq_node', '--ros-args',
                                '-p', f'rate_hz:={DAQ_RATE_HZ}'], env=env, cwd=ROOT,
                               stdout=f, stderr=subprocess.STDOUT)
    try:
        progress(f'daq_node at {DAQ_RATE_HZ} Hz: started (pid {daq.pid}), subscriber pid '
                 f'{sub.pid}; waiting for the first message')
        waited = wait_for_file(os.path.join(out, 'ready'),
                               [(daq, 'daq_node', daq_log), (sub, 'subscriber', sub_log)],
                               READY_TIMEOUT_S, 'first /daq/joint_states message')
        progress(f'daq_node: first message after {waited:.1f} s; warming up {warmup:g} s')
        time.sleep(warmup)
        c0, s0 = cpu_seconds(daq.pid), cpu_seconds(sub.pid)
        m0, t0_ns = time.monotonic(), time.time_ns()
        progress(f'daq_node: measuring {duration:g} s')
        time.sleep(duration)
        t1_ns, m1 = time.time_ns(), time.monotonic()
        c1, s1 = cpu_seconds(daq.pid), cpu_seconds(sub.pid)
        if daq.poll() is not None:
            raise RuntimeError(f'daq_node exited during the window\n{tail(daq_log)}')
    finally:
        stop(daq, 'daq_node')
        time.sleep(0.5)  # let the subscriber take what is still in flight
        stop(sub, 'subscriber')
    wall = m1 - m0
    try:
        raw = {name: np.load(os.path.join(out, f'{name}.npy'))
               for name in ('joint', 'contact', 'diag')}
    except OSError as e:
        raise RuntimeError(f'the subscriber wrote no data ({e})\n{tail(sub_log)}') from None
    progress(f'daq_node: {len(raw["joint"])} joint messages, {len(raw["contact"])} contact '
             f'messages and {len(raw["diag"])} diagnostics recorded in all')
    raw.update(t0_ns=t0_ns, t1_ns=t1_ns, cpu=100.0 * (c1 - c0) / wall,
               sub_cpu=100.0 * (s1 - s0) / wall)
    return raw


def analyse_daq(raw):
    """
    Compute the DAQ metrics from the raw results of ``measure_daq``.

    Parameters
    ----------
    raw : dict
        What ``measure_daq`` returned.

    Returns
    -------
    dict
        Metrics keyed by name (rates in Hz, delays and lateness in us, CPU in per cent);
        the node-side values are NaN when no diagnostics were received.

    """
    t0_ns, t1_ns = raw['t0_ns'], raw['t1_ns']
    m = stream_metrics(raw['joint'], t0_ns, t1_ns, DAQ_RATE_HZ)
    m.pop('unique_stamps')
    contact = raw['contact']
    n_contact = int(np.count_nonzero((contact >= t0_ns) & (contact < t1_ns)))
    m.update(contact_rate=n_contact / m['window_s'], cpu=raw['cpu'], sub_cpu=raw['sub_cpu'])
    dm, col = diag_metrics(raw['diag'], DIAG_KEYS, t0_ns, t1_ns, TARGET_P99_US)
    m.update(dm)
    m['published_rate'] = float('nan')
    if col is not None and col['_time'][-1] > col['_time'][0]:
        m['published_rate'] = ((col['samples_published'][-1] - col['samples_published'][0])
                               / (col['_time'][-1] - col['_time'][0]))
    return m


DAQ_ROWS = [
    ('Received per second, /daq/joint_states (Hz)', 'recv_rate', '.2f'),
    ('Stamp rate, (unique - 1) / span (Hz)', 'stamp_rate', '.3f'),
    ('Published per second, from samples_published in the diagnostics (Hz)',
     'published_rate', '.2f'),
    ('Messages received in window', 'received', 'd'),
    ('Unique stamps / expected on the 1 ms grid', None, None),
    ('Lost (expected - unique)', 'lost', 'd'),
    ('Duplicate stamps', 'duplicates', 'd'),
    ('Stamps off the grid', 'off_grid', 'd'),
    ('Received per second, /daq/heel_contact (Hz)', 'contact_rate', '.2f'),
    *bench_common.DELAY_ROWS,
    ('Longest gap between receptions (ms)', 'max_gap_ms', '.2f'),
    *bench_common.LATENESS_ROWS,
    ('Node lateness max, max over messages (us)', 'late_max', '.0f'),
    ('Clock re-anchors / loop errors (node)', None, None),
    ('CPU of daq_node (% of one core)', 'cpu', '.1f'),
    ('CPU of the subscriber (% of one core)', 'sub_cpu', '.1f'),
]


daq_cell = bench_common.metric_cell


# -- part 2: the recorder ------------------------------------------------------------------

def read_bag(path):
    """
    Read the stamps and log times of ``BENCH_TOPIC`` from a bag.

    Parameters
    ----------
    path : str
        The bag folder.

    Returns
    -------
    tuple of (dict, numpy.ndarray, numpy.ndarray)
        Message count per topic (from the bag's metadata), the header stamps (int64 ns)
        and the log times (int64 ns, the recorder's receive times) of ``BENCH_TOPIC``.

    """
    stamps, logs = [], []
    with Reader(path) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        conns = [c for c in reader.connections if c.topic == BENCH_TOPIC]
        for _, log_ns, data in reader.messages(connections=conns):
            # CDR: 4-byte encapsulation header (00 01 = little endian), then header.stamp.
            if data[1] != 1:
                raise RuntimeError(f'{path}: a message is not little-endian CDR')
            sec, nanosec = struct.unpack_from('<iI', data, 4)
            stamps.append(sec * 1_000_000_000 + nanosec)
            logs.append(log_ns)
    return counts, np.array(stamps, dtype=np.int64), np.array(logs, dtype=np.int64)


def measure_recorder(rate_hz, send_duration, tmp, tag):
    """
    Record ``BENCH_TOPIC`` with ``cocpg record`` while the publisher sends at ``rate_hz``.

    Parameters
    ----------
    rate_hz : int
        Target publish rate (messages/s).
    send_duration : float
        Sending time (s).
    tmp : str
        Temporary directory for this run.
    tag : str
        Name of this trial (``bag_<tag>`` is the bag, ``rec_<tag>`` holds the logs).

    Returns
    -------
    dict
        Metrics: sent, target, recorded (unique stamps in range), lost, duplicates, gaps
        (runs of lost messages), out_of_range, received (the recorder's own count), achieved
        rate, acked and the wait for it (s), recorder lag at the end (s), CPU of the
        recorder (and of its main thread) during sending and from the end of sending to
        SIGTERM, and of the publisher during sending (per cent of one core).

    """
    out = os.path.join(tmp, f'rec_{tag}')
    os.makedirs(out)
    bag = os.path.join(tmp, f'bag_{tag}')
    env = child_env()
    rec_log = os.path.join(out, 'recorder.log')
    pub_log = os.path.join(out, 'publisher.log')
    with open(rec_log, 'w') as f:
        rec = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cli', 'record', '-o', bag,
                                BENCH_TOPIC], env=env, cwd=ROOT, stdout=f,
                               stderr=subprocess.STDOUT)
    with open(pub_log, 'w') as f:
        pub = subprocess.Popen([sys.executable, os.path.abspath(__file__), '--role',
                                'publisher', '--rate', str(rate_hz), '--send-duration',
                                str(send_duration), '--out', out], env=env, cwd=ROOT,
                               stdout=f, stderr=subprocess.STDOUT)
    procs = [(rec, 'recorder', rec_log), (pub, 'publisher', pub_log)]
    try:
        progress(f'recorder at {rate_hz} msg/s ({tag}): recorder pid {rec.pid}, publisher pid '
                 f'{pub.pid}; waiting for the match')
        waited = wait_for_file(os.path.join(out, 'sending'), procs, READY_TIMEOUT_S + 10.0,
                               'start of sending')
        c0, p0, m0 = cpu_seconds(rec.pid), cpu_seconds(pub.pid), time.monotonic()
        e0 = cpu_seconds(rec.pid, rec.pid)  # the main thread: executor and callbacks
        progress(f'recorder at {rate_hz} msg/s: sending after {waited:.1f} s, for '
                 f'{send_duration:g} s')
        wait_for_file(os.path.join(out, 'sent'), procs[1:], send_duration + 30.0,
                      'end of sending')
        c1, p1, m1 = cpu_seconds(rec.pid), cpu_seconds(pub.pid), time.monotonic()
        e1 = cpu_seconds(rec.pid, rec.pid)
        pub.wait(timeout=ACK_TIMEOUT_S + 10.0)
        m2 = time.monotonic()
        time.sleep(DRAIN_S)
        c3, m3 = cpu_seconds(rec.pid), time.monotonic()
        if rec.poll() is not None:
            raise RuntimeError(f'the recorder exited before SIGTERM\n{tail(rec_log)}')
        progress(f'recorder at {rate_hz} msg/s: publisher done; SIGTERM to the recorder '
                 f'{m3 - m2:.1f} s later')
        stop(rec, 'recorder', signal.SIGTERM, CLOSE_TIMEOUT_S)
        m4 = time.monotonic()
    finally:
        stop(pub, 'publisher')
        stop(rec, 'recorder', signal.SIGTERM, CLOSE_TIMEOUT_S)
    try:
        with open(os.path.join(out, 'publisher.json')) as f:
            res = json.load(f)
    except OSError as e:
        raise RuntimeError(f'the publisher wrote no result ({e})\n{tail(pub_log)}') from None
    if 'error' in res:
        raise RuntimeError(f'publisher: {res["error"]}\n{tail(pub_log)}')
    with open(rec_log, errors='replace') as f:
        found = re.findall(r'wrote .*: (\d+) messages \(.*' + re.escape(BENCH_TOPIC)
                           + r': (\d+)\)', f.read())
    counts, stamps, logs = read_bag(bag)
    sent = res['sent']
    idx = stamps // STEP_NS
    in_range = (idx >= 0) & (idx < sent) & (stamps % STEP_NS == 0)
    unique = np.unique(idx[in_range])
    missing = np.setdiff1d(np.arange(sent), unique)
    m = {
        'target': res['target'], 'sent': sent, 'send_s': res['send_s'],
        'achieved': sent / res['send_s'], 'acked': res['acked'], 'ack_s': res['ack_s'],
        'recorded': int(len(unique)), 'bag_count': int(counts.get(BENCH_TOPIC, 0)),
        'received': int(found[-1][1]) if found else None,
        'lost': int(sent - len(unique)), 'duplicates': int(in_range.sum() - len(unique)),
        'out_of_range': int((~in_range).sum()),
        'gaps': int(np.count_nonzero(np.diff(missing) > 1) + 1) if len(missing) else 0,
        'lag_s': (logs.max() / 1e9 - res['wall_end']) if len(logs) else float('nan'),
        'rec_cpu': 100.0 * (c1 - c0) / (m1 - m0),
        'rec_main_cpu': 100.0 * (e1 - e0) / (m1 - m0),
        'rec_cpu_drain': 100.0 * (c3 - c1) / (m3 - m1),
        'pub_cpu': 100.0 * (p1 - p0) / (m1 - m0),
        'close_s': m4 - m3,
    }
    progress(f'recorder at {rate_hz} msg/s: sent {sent} ({m["achieved"]:.0f} msg/s), '
             f'recorded {m["recorded"]}, lost {m["lost"]}, recorder CPU {m["rec_cpu"]:.1f} %')
    return m


REC_ROWS = [
    ('Target (messages)', 'target', 'd'),
    ('Sent (messages)', 'sent', 'd'),
    ('Achieved publish rate (msg/s)', 'achieved', '.0f'),
    ('All acknowledged by the recorder', 'acked', None),
    ('Publisher waited for the acknowledgements (s)', 'ack_s', '.2f'),
    ('Received by the recorder (its own count)', 'received', 'd'),
    ('Recorded in the bag (unique stamps)', 'recorded', 'd'),
    ('Lost (sent - recorded)', 'lost', 'd'),
    ('Runs of lost messages', 'gaps', 'd'),
    ('Duplicates / stamps out of range', None, None),
    ('Last message logged after the publisher stopped (s)', 'lag_s', '.2f'),
    ('Recorder CPU while sending (% of one core)', 'rec_cpu', '.1f'),
    ('of which its main thread: executor and callbacks (%)', 'rec_main_cpu', '.1f'),
    ('Recorder CPU from the end of sending to SIGTERM (% of one core)', 'rec_cpu_drain',
     '.1f'),
    ('Publisher CPU while sending (% of one core)', 'pub_cpu', '.1f'),
    ('Recorder exit after SIGTERM (s)', 'close_s', '.2f'),
]


def rec_cell(m, key, spec):
    """
    Return the table cell of one recorder metric row.

    Parameters
    ----------
    m : dict
        Metrics from ``measure_recorder``.
    key : str or None
        Metric name, None for the duplicates / out-of-range row.
    spec : str or None
        Format specification, None for a yes/no cell.

    Returns
    -------
    str
        The cell text.

    """
    if key is None:
        return f'{m["duplicates"]} / {m["out_of_range"]}'
    if spec is None:
        return 'yes' if m[key] else 'no'
    return fmt(m[key], spec)


def main(argv=None):
    """Run the role ``argv`` names (by default the whole benchmark); return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--duration', type=float, default=30.0,
                        help='measured window of the DAQ replay (s), default 30')
    parser.add_argument('--warmup', type=float, default=3.0,
                        help='DAQ warm-up after the first message (s), default 3')
    parser.add_argument('--rates', type=int, nargs='+', default=[3000, 6000, 12000],
                        help='recorder load rates (messages/s), default 3000 6000 12000')
    parser.add_argument('--send-duration', type=float, default=10.0,
                        help='sending time per recorder rate (s), default 10')
    parser.add_argument('--repeats', type=int, default=1,
                        help='trials per recorder rate, default 1')
    parser.add_argument('--skip-daq', action='store_true', help='leave out the DAQ part')
    parser.add_argument('--keep', metavar='DIR',
                        help='keep the raw data (.npy, bags, logs) in DIR instead of a '
                        'temporary directory')
    parser.add_argument('--role', choices=('main', 'subscriber', 'publisher'), default='main',
                        help=argparse.SUPPRESS)
    parser.add_argument('--out', help=argparse.SUPPRESS)
    parser.add_argument('--rate', type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == 'subscriber':
        return run_subscriber(args.out)
    if args.role == 'publisher':
        return run_publisher(args.rate, args.send_duration, args.out)

    started, started_at = time.monotonic(), time.strftime('%a %b %d %H:%M %Z %Y')
    daq, rec = None, {}
    with tempfile.TemporaryDirectory(prefix='bench_replay_') as tmp:
        if args.keep:
            tmp = args.keep
            os.makedirs(tmp, exist_ok=True)
        if not args.skip_daq:
            daq = analyse_daq(measure_daq(args.duration, args.warmup, tmp))
            progress(f'daq_node: {daq["recv_rate"]:.2f} Hz received, {daq["lost"]} lost, '
                     f'lateness p99 {daq["late_p99"]:.0f} us, CPU {daq["cpu"]:.1f} %')
        for rate in args.rates:
            for i in range(args.repeats):
                tag = str(rate) if args.repeats == 1 else f'{rate}_{i + 1}'
                rec[rate, i] = measure_recorder(rate, args.send_duration, tmp, tag)

    print('## DAQ replay and recorder')
    print()
    print(f'Run started {started_at}; nproc = {os.cpu_count()}, '
          f'Python {platform.python_version()}, {platform.machine()}, '
          f'RMW {get_rmw_implementation_identifier()}, ROS_DOMAIN_ID = '
          f'{os.environ.get("ROS_DOMAIN_ID", "0 (unset)")}.')
    print()
    if daq is not None:
        print(f'daq_node at {DAQ_RATE_HZ} Hz, window {daq["window_s"]:.1f} s after a '
              f'{args.warmup:g} s warm-up:')
        print()
        print('| Metric | daq_node 1 kHz |')
        print('|---|---:|')
        for label, key, spec in DAQ_ROWS:
            print(f'| {label} | {daq_cell(daq, label, key, spec)} |')
        print()
    cols = [(r, i) for r in args.rates for i in range(args.repeats)]
    print(f'cocpg record of {BENCH_TOPIC} (JointState, 4 joints), {args.send_duration:g} s of '
          f'sending per column, SIGTERM {DRAIN_S:g} s after the publisher exits:')
    print()
    print('| Metric | ' + ' | '.join(
        f'{r} msg/s' + ('' if args.repeats == 1 else f' #{i + 1}') for r, i in cols) + ' |')
    print('|---|' + '---:|' * len(cols))
    for label, key, spec in REC_ROWS:
        print(f'| {label} | ' + ' | '.join(rec_cell(rec[c], key, spec) for c in cols) + ' |')
    print()
    lossless = [r for r in args.rates if all(rec[r, i]['lost'] == 0
                                             for i in range(args.repeats))]
    ok = DEMO_RATE in lossless
    if DEMO_RATE in args.rates:
        lost = [rec[DEMO_RATE, i]['lost'] for i in range(args.repeats)]
        print(f'- No loss at {DEMO_RATE} msg/s (the demo records 3 x 1 kHz): lost '
              f'{", ".join(map(str, lost))} -> {"PASS" if ok else "FAIL"}')
    else:
        print(f'- No loss at {DEMO_RATE} msg/s: not tested -> FAIL')
    if lossless:
        best = max(lossless)
        achieved = min(rec[best, i]['achieved'] for i in range(args.repeats))
        print(f'- Largest tested rate with no loss: {best} msg/s (achieved publish rate '
              f'{achieved:.0f} msg/s)')
    else:
        print('- Largest tested rate with no loss: none')
    progress(f'done in {time.monotonic() - started:.0f} s')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
