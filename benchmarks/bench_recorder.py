"""
Benchmark ``cocpg record`` against an earlier recorder: loss, CPU, writer backlog, stop, pick-up.

In one run, alternating the two recorders trial by trial (the order flips every repeat):

- the **candidate**, ``python -m cocpg_ros.cli record`` (= ``cocpg record``), and
- the **baseline**, ``cocpg_ros/recorder.py`` of commit ``BASELINE_COMMIT`` (a
  ``SingleThreadedExecutor`` with a callback per message, ``queue.Queue``, discovery every
  0.5 s), taken from git at run time (so the benchmark needs a git checkout with that commit)
  and run as a script from a temporary folder.

Each trial: a publisher (this script, ``--role publisher``, its own process) offers three
``sensor_msgs/JointState`` topics (4 joints, reliable, depth 1000); the recorder is started
and, once the publisher sees all three subscriptions matched, it sends ``--rate`` messages per
second on each topic for ``--duration`` s (paced on ``time.monotonic``: every 1 ms what fell
due), stamping message i of each topic ``i * 1 us`` so that the loss is exact; then it waits
for the acknowledgements and exits.  1 s later the recorder gets SIGINT.  Measured:

- **lost**: sent minus the unique stamps in the bag (read back with rosbags), per trial;
- **CPU** of the recorder process (utime + stime, ``/proc``) over the sending window, in % of
  one core, and the ratio candidate / baseline of the medians (same run, same load);
- **writer backlog**: the candidate's own ``writer backlog max`` (the largest age of a
  message when its writer took it), printed at exit;
- **stop**: SIGINT to the process's exit (s);
- **pick-up**: a recorder started 2 s before the publisher exists: from the publisher's first
  message to the first message of each topic in the bag (receive time, system clock); and
  one started while the publisher runs: from the recorder's ``recording TOPIC`` line to that
  topic's first message, and from the start of the process to the line.

Targets: lossless at 9000 msg/s (3 x 3000), CPU at 3000 msg/s (3 x 1000) <= 0.5 of
the baseline's, backlog under the flush interval (1 s), stop <= 2 s after SIGINT, pick-up
<= 0.5 s.  Exit status 0 if all are met.

Run from the repository root (about 4 min at the defaults)::

    export ROS_DOMAIN_ID=64 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    PYTHONPATH=. .venv/bin/python benchmarks/bench_recorder.py [--repeats 3] [--duration 10]
"""

import argparse
import os
import platform
import signal
import subprocess
import sys
import tempfile
import threading
import time

import bench_common
from bench_common import child_env, cpu_seconds, tail
import numpy as np

ROOT = bench_common.ROOT
TOPICS = ('/bench/rec_a', '/bench/rec_b', '/bench/rec_c')
BASELINE_COMMIT = 'bbcfbdc'
BASELINE_MAIN = """

if __name__ == '__main__':
    import argparse
    parser = argparse.ArgumentParser(description='the baseline recorder')
    parser.add_argument('-o', '--output', required=True)
    parser.add_argument('topics', nargs='*')
    parser.add_argument('--flush-interval', type=float, default=FLUSH_INTERVAL_S)
    a = parser.parse_args()
    sys.exit(record(a.output, a.topics, 0.0, a.flush_interval))
"""
BASELINE = None  # the baseline script's path, written by write_baseline()
READY_TIMEOUT_S = 30.0
TARGET_LOSSLESS_RATE = 3000  # per topic, 9000 msg/s in all
TARGET_CPU_RATIO = 0.5
TARGET_STOP_S = 2.0
TARGET_PICKUP_S = 0.5
FLUSH_INTERVAL_S = 1.0


def progress(msg):
    """Print a progress line on stderr."""
    print(f'[{time.strftime("%H:%M:%S")}] {msg}', file=sys.stderr, flush=True)


# -- the publisher ---------------------------------------------------------------------------

def run_publisher(rate, duration, wait_subs):
    """Offer the three topics; send ``rate`` msg/s on each for ``duration`` s; print events."""
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = Node('bench_rec_publisher')
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [node.create_publisher(JointState, t, qos) for t in TOPICS]
    msg = JointState()
    msg.name = ['right_hip', 'left_hip', 'right_knee', 'left_knee']
    msg.position = [0.1, 0.2, 0.3, 0.4]
    msg.velocity = [0.0, 0.0, 0.0, 0.0]
    print(f'offered {time.time_ns()}', flush=True)
    if wait_subs:
        t_end = time.monotonic() + READY_TIMEOUT_S
        while any(p.get_subscription_count() < 1 for p in pubs):
            if time.monotonic() > t_end:
                print('error: no subscriber', flush=True)
                return 1
            time.sleep(0.01)
        time.sleep(1.0)  # let the match settle on both sides
    stamp = msg.header.stamp
    sent = 0
    t0 = time.monotonic()
    print(f'start {time.time_ns()}', flush=True)
    while True:
        elapsed = time.monotonic() - t0
        due = min(int(elapsed * rate) + 1, int(round(duration * rate)))
        while sent < due:
            stamp.sec, stamp.nanosec = divmod(sent * 1000, 1_000_000_000)
            for p in pubs:
                p.publish(msg)
            sent += 1
        if sent >= int(round(duration * rate)):
            break
        time.sleep(0.001)
    print(f'end {time.time_ns()} sent {sent} achieved {sent / (time.monotonic() - t0):.1f}',
          flush=True)
    acked = all(p.wait_for_all_acked(rclpy.duration.Duration(seconds=5.0)) for p in pubs)
    print(f'acked {acked}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


# -- one trial -------------------------------------------------------------------------------

class Lines:
    """Read a child's output lines in a thread, with the time each arrived."""

    def __init__(self, stream):
        self.lines = []
        self._t = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._t.start()

    def _read(self, stream):
        for line in stream:
            self.lines.append((time.time_ns(), line.rstrip('\n')))

    def find(self, prefix):
        """Return (arrival ns, line) of the first line starting with ``prefix``, or None."""
        for t, line in list(self.lines):
            if line.startswith(prefix):
                return t, line
        return None

    def wait(self, prefix, timeout, proc=None):
        """Wait for a line starting with ``prefix``; return it as :meth:`find` does."""
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            hit = self.find(prefix)
            if hit or (proc is not None and proc.poll() is not None and not self._t.is_alive()):
                return hit
            time.sleep(0.01)
        return self.find(prefix)


def write_baseline(folder):
    """Write the baseline recorder (from git) into ``folder`` as a script; return its path."""
    path = os.path.join(folder, f'recorder_{BASELINE_COMMIT}.py')
    text = bench_common.file_from_git(BASELINE_COMMIT, 'cocpg_ros/recorder.py')
    with open(path, 'w', encoding='utf-8') as f:
        f.write(text + BASELINE_MAIN)
    return path


def recorder_cmd(kind, out):
    """Return the command line of a recorder of ``kind`` ('candidate' or 'baseline')."""
    if kind == 'candidate':
        return [sys.executable, '-m', 'cocpg_ros.cli', 'record', '-o', out, *TOPICS]
    return [sys.executable, BASELINE, '-o', out, *TOPICS]


def read_bag(out):
    """Return {topic: (stamps ns, log times ns)} of a bag."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    ts = get_typestore(Stores.ROS2_JAZZY)
    got = {t: ([], []) for t in TOPICS}
    with Reader(out) as reader:
        for conn, log_time, raw in reader.messages():
            m = ts.deserialize_cdr(raw, conn.msgtype)
            got[conn.topic][0].append(m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec)
            got[conn.topic][1].append(log_time)
    return {t: (np.array(s, np.int64), np.array(lt, np.int64)) for t, (s, lt) in got.items()}


def trial(kind, rate, duration, tmp, n):
    """Run one throughput trial; return its figures."""
    out = os.path.join(tmp, f'bag_{kind}_{rate}_{n}')
    env = child_env()
    pub = subprocess.Popen([sys.executable, os.path.abspath(__file__), '--role', 'publisher',
                            '--rate', str(rate), '--duration', str(duration)], cwd=ROOT,
                           env=env, stdout=subprocess.PIPE, text=True)
    pub_lines = Lines(pub.stdout)
    pub_lines.wait('offered', READY_TIMEOUT_S, pub)
    err_path = out + '.stderr'
    with open(err_path, 'w') as err:
        rec = subprocess.Popen(recorder_cmd(kind, out), cwd=ROOT, env=env,
                               stdout=subprocess.PIPE, stderr=err, text=True)
    rec_lines = Lines(rec.stdout)
    res = {'kind': kind, 'rate': rate}
    try:
        if not pub_lines.wait('start', READY_TIMEOUT_S + 5, pub):
            raise RuntimeError(f'the publisher never started: {tail(err_path)}')
        c0 = cpu_seconds(rec.pid)
        w0 = time.monotonic()
        ended = pub_lines.wait('end', duration + 60, pub)
        c1 = cpu_seconds(rec.pid)
        w1 = time.monotonic()
        if not ended:
            raise RuntimeError('the publisher did not finish')
        pub.wait(timeout=30)
        words = ended[1].split()
        res['sent'] = int(words[3])
        res['achieved'] = float(words[5])
        res['acked'] = bool(pub_lines.find('acked True'))
        res['cpu'] = 100.0 * (c1 - c0) / (w1 - w0)
        time.sleep(1.0)
        t_sig = time.monotonic()
        rec.send_signal(signal.SIGINT)
        try:
            rec.wait(timeout=30)
        except subprocess.TimeoutExpired:
            rec.kill()
            rec.wait()
        res['stop_s'] = time.monotonic() - t_sig
        res['rc'] = rec.returncode
    finally:
        for p in (pub, rec):
            if p.poll() is None:
                p.kill()
                p.wait()
    time.sleep(0.2)
    wrote = rec_lines.find('wrote')
    res['backlog_s'] = float('nan')
    if wrote and 'backlog max' in wrote[1]:
        res['backlog_s'] = float(wrote[1].split('backlog max')[1].split()[0])
    bag = read_bag(out)
    lost = 0
    for t in TOPICS:
        stamps = bag[t][0]
        lost += res['sent'] - len(np.unique(stamps))
    res['lost'] = lost
    res['sent_total'] = 3 * res['sent']
    return res


def pickup_trial(kind, tmp, n, late):
    """
    Measure how fast a recorder picks the topics up.

    ``late``: the recorder runs 2 s before the publisher appears; the figure is the
    publisher's first message to each topic's first message in the bag.  Otherwise the
    publisher runs first; the figures are the process start to its ``recording`` line, and
    that line to the topic's first message in the bag (the baseline logs on stderr).
    """
    out = os.path.join(tmp, f'pick_{kind}_{"late" if late else "start"}_{n}')
    env = child_env()
    rate, duration = 1000, 4.0
    pub_cmd = [sys.executable, os.path.abspath(__file__), '--role', 'publisher', '--rate',
               str(rate), '--duration', str(duration), '--no-wait']
    err_path = out + '.stderr'
    procs = []
    res = {'kind': kind, 'late': late}
    try:
        if not late:
            pub = subprocess.Popen(pub_cmd + ['--preroll', '3'], cwd=ROOT, env=env,
                                   stdout=subprocess.PIPE, text=True)
            procs.append(pub)
            pub_lines = Lines(pub.stdout)
            pub_lines.wait('start', READY_TIMEOUT_S, pub)
            time.sleep(0.5)
        t_start = time.time_ns()
        err = open(err_path, 'w')
        rec = subprocess.Popen(recorder_cmd(kind, out), cwd=ROOT, env=env,
                               stdout=subprocess.PIPE if kind == 'candidate' else err,
                               stderr=err if kind == 'candidate' else subprocess.PIPE,
                               text=True)
        procs.append(rec)
        rec_lines = Lines(rec.stdout if kind == 'candidate' else rec.stderr)
        if late:
            time.sleep(2.0 + 1.0)  # imports, then 2 s with no publisher
            pub = subprocess.Popen(pub_cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                   text=True)
            procs.append(pub)
            pub_lines = Lines(pub.stdout)
        started = pub_lines.wait('start', READY_TIMEOUT_S, pub)
        pub_lines.wait('end', READY_TIMEOUT_S + duration + 5, pub)
        pub.wait(timeout=30)
        time.sleep(0.5)
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=30)
        err.close()
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    bag = read_bag(out)
    firsts = {t: int(bag[t][1].min()) if len(bag[t][1]) else None for t in TOPICS}
    t_pub = int(started[1].split()[1])
    res['output'] = [line for _, line in rec_lines.lines]
    lines = {}
    for t in TOPICS:
        hit = None
        for when, line in rec_lines.lines:
            if f'recording {t} ' in line:
                hit = when
                break
        lines[t] = hit
    if late:
        res['delay_s'] = [(f - t_pub) / 1e9 if f else float('inf') for f in firsts.values()]
        res['line_after_pub_s'] = [(lines[t] - t_pub) / 1e9 if lines[t] else float('inf')
                                   for t in TOPICS]
    else:
        res['line_after_start_s'] = [(lines[t] - t_start) / 1e9 if lines[t] else float('inf')
                                     for t in TOPICS]
        res['delay_s'] = [(firsts[t] - lines[t]) / 1e9 if lines[t] and firsts[t]
                          else float('inf') for t in TOPICS]
    return res


# -- main ------------------------------------------------------------------------------------

def med(values):
    """Return the median of finite values (NaN if none)."""
    v = [x for x in values if x == x]
    return float(np.median(v)) if v else float('nan')


def main(argv=None):
    """Run the benchmark (or a child role); print Markdown tables; exit 0 if targets met."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3, help='trials per recorder and rate')
    parser.add_argument('--duration', type=float, default=10.0, help='seconds of sending')
    parser.add_argument('--rates', type=int, nargs='+', default=[1000, 3000],
                        help='messages per second on each of the 3 topics')
    parser.add_argument('--skip-pickup', action='store_true', help='no pick-up trials')
    parser.add_argument('--skip-throughput', action='store_true',
                        help='only the pick-up trials')
    parser.add_argument('--keep', metavar='DIR', help='keep the bags and logs here')
    parser.add_argument('--role', choices=('main', 'publisher'), default='main',
                        help=argparse.SUPPRESS)
    parser.add_argument('--rate', type=int, help=argparse.SUPPRESS)
    parser.add_argument('--no-wait', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--preroll', type=float, default=0.0, help=argparse.SUPPRESS)
    a = parser.parse_args(argv)
    if a.role == 'publisher':
        return run_publisher(a.rate, a.duration + a.preroll, not a.no_wait)
    if not os.environ.get('ROS_DOMAIN_ID'):
        print('export ROS_DOMAIN_ID first (a domain of your own)', file=sys.stderr)
        return 2
    tmp = a.keep or tempfile.mkdtemp(prefix='bench_recorder_')
    os.makedirs(tmp, exist_ok=True)
    global BASELINE
    BASELINE = write_baseline(tmp)
    load = os.getloadavg()
    progress(f'bench_recorder: {a.repeats} repeats x {a.rates} msg/s per topic, '
             f'{a.duration:g} s each; load {load[0]:.2f}; files in {tmp}')
    results = []
    n = 0
    for r in range(0 if a.skip_throughput else a.repeats):
        for rate in a.rates:
            order = ('baseline', 'candidate') if (r + n) % 2 == 0 else ('candidate', 'baseline')
            for kind in order:
                n += 1
                progress(f'trial {n}: {kind} at 3 x {rate} msg/s')
                res = trial(kind, rate, a.duration, tmp, n)
                progress(f'  sent {res["sent_total"]}, lost {res["lost"]}, CPU '
                         f'{res["cpu"]:.1f} %, stop {res["stop_s"]:.2f} s, backlog max '
                         f'{res["backlog_s"]:.3f} s')
                results.append(res)
    picks = []
    if not a.skip_pickup:
        for r in range(a.repeats):
            for kind in ('candidate', 'baseline'):
                for late in (False, True):
                    n += 1
                    progress(f'pick-up {n}: {kind}, {"late topic" if late else "at start"}')
                    res = pickup_trial(kind, tmp, n, late)
                    progress(f'  delays {["%.3f" % d for d in res["delay_s"]]}; '
                             + ' / '.join(x for x in res['output'] if 'recording' in x))
                    picks.append(res)
    load_end = os.getloadavg()

    print(f'## bench_recorder, {time.strftime("%a %b %d %Y %H:%M UTC", time.gmtime())}\n')
    print(f'Machine: nproc = {os.cpu_count()}, Python {platform.python_version()}; load '
          f'average {load[0]:.2f} at the start, {load_end[0]:.2f} at the end; '
          f'{a.repeats} repeats, {a.duration:g} s of sending per trial.\n')
    print('| 3 topics x rate (msg/s) | recorder | trials | lossless | lost per trial | CPU '
          'median (range), % of one core | stop after SIGINT, max (s) | writer backlog max '
          '(s) |')
    print('|---|---|---:|---:|---|---|---:|---:|')
    ok = True
    cpu = {}
    for rate in a.rates:
        for kind in ('baseline', 'candidate'):
            rs = [x for x in results if x['rate'] == rate and x['kind'] == kind]
            if not rs:
                continue
            c = [x['cpu'] for x in rs]
            cpu[(rate, kind)] = med(c)
            lossless = sum(1 for x in rs if x['lost'] == 0)
            backlog = max((x['backlog_s'] for x in rs), default=float('nan'))
            print(f'| 3 x {rate} | {kind} | {len(rs)} | {lossless} | '
                  f'{", ".join(str(x["lost"]) for x in rs)} | {med(c):.1f} ({min(c):.1f}-'
                  f'{max(c):.1f}) | {max(x["stop_s"] for x in rs):.2f} | '
                  f'{"-" if backlog != backlog else f"{backlog:.3f}"} |')
            if kind == 'candidate':
                if rate <= TARGET_LOSSLESS_RATE and lossless < len(rs):
                    ok = False
                if max(x['stop_s'] for x in rs) > TARGET_STOP_S or not (
                        backlog < FLUSH_INTERVAL_S):
                    ok = False
    print()
    for rate in a.rates:
        if (rate, 'baseline') in cpu and (rate, 'candidate') in cpu:
            ratio = cpu[(rate, 'candidate')] / cpu[(rate, 'baseline')]
            verdict = ''
            if rate == 1000:
                verdict = ' (target <= 0.5: ' + ('met' if ratio <= TARGET_CPU_RATIO
                                                 else 'NOT met') + ')'
                ok = ok and ratio <= TARGET_CPU_RATIO
            print(f'- CPU ratio candidate / baseline at 3 x {rate} msg/s (medians): '
                  f'{ratio:.2f}{verdict}')
    if picks:
        print('\n| recorder | pick-up | trials | delays (s), every topic of every trial | '
              'worst (s) |')
        print('|---|---|---:|---|---:|')
        for kind in ('candidate', 'baseline'):
            for late in (False, True):
                ps = [p for p in picks if p['kind'] == kind and p['late'] == late]
                d = [x for p in ps for x in p['delay_s']]
                what = ('topic appearing 2 s after the start: its first message to the '
                        'first in the bag' if late else 'topics present at start: the '
                        '"recording" line to the first message in the bag')
                print(f'| {kind} | {what} | {len(ps)} | {", ".join(f"{x:.3f}" for x in d)} '
                      f'| {max(d):.3f} |')
                if kind == 'candidate' and max(d) > TARGET_PICKUP_S:
                    ok = False
                if not late:
                    s = [x for p in ps for x in p['line_after_start_s']]
                    print(f'| {kind} | topics present at start: process start to the '
                          f'"recording" line | {len(ps)} | {", ".join(f"{x:.3f}" for x in s)}'
                          f' | {max(s):.3f} |')
                else:
                    s = [x for p in ps for x in p['line_after_pub_s']]
                    print(f'| {kind} | topic appearing 2 s after the start: its first message '
                          f'to the "recording" line | {len(ps)} | '
                          f'{", ".join(f"{x:.3f}" for x in s)} | {max(s):.3f} |')
    print(f'\nAll targets met: {"yes" if ok else "NO"}')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
