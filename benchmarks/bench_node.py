"""
Benchmark the running node: achieved rate, message loss, tick lateness and CPU share.

What it measures, for ``cocpg_node`` (``config/cocpg.yaml``) at 1 kHz and at 2 kHz, and for
a baseline at the same rates, each configuration in its own node process, in one run:

1. Achieved rate, seen by a subscriber in a separate process: messages received per second
   of the measured window, and from the header stamps, (unique stamps - 1) / stamp span.
   Message loss: the stamps expected on the grid ``first + k / rate`` between the first and
   the last stamp received, minus the unique stamps received.  The node publishes every
   grid sample (a late wake-up catches up), so its losses are transport losses; for the
   baseline, whose rcl timer skips the periods it missed, the skipped grid points (recorded
   by the baseline itself) are counted apart as never published.
2. Tick lateness, node side: every ``/diagnostics`` message received in the window
   (``tick_lateness_p50_us``, ``_p99_us``, ``_max_us``, each over the node's last 2000
   samples); reported as the median over messages of p50 and of p99, and the max of max.
3. Receive delay, subscriber side: receive time (``time.time()`` at the start of the
   subscription callback) minus header stamp (ROS time, which is system time here), p50,
   p99 and max.  The stamp is the sample's nominal time, so the delay adds the tick lateness,
   the sample computation, DDS transport and the subscriber's own wake-up.
4. CPU share of the node process: utime + stime from ``/proc/<pid>/stat`` at the start and
   the end of the window (after a warm-up), divided by the wall time, in per cent of one
   core.  The subscriber's share is shown too, to check that it was not the bottleneck.
5. The baseline: a plain rclpy timer node written here (``create_timer(1 / rate)`` in a
   SingleThreadedExecutor) publishing the same JointState with 4 joints, same QoS (reliable,
   depth 10).  rclpy 7 gives a timer callback no expected call time, so its stamp is the
   timer's grid point (``now + time_until_next_call() - period``, rounded to the grid of the
   first call), which makes its receive delay comparable with the node's.  Same metrics
   except the node-side lateness; ratios cocpg_node / baseline for rate, CPU and p99 delay.
6. With ``--commands HZ`` (the hand-off of issue 13): during the window a client process
   (this script, ``--role commander``) sends the node HZ commands per second, alternately
   ``set_parameters`` (omega between 0.90 and 0.91 Hz: validated by the executor, applied by
   the sample thread) and ``~/enable true`` (a no-op command: the round trip alone), and
   records each call's round trip; its median and p99 are reported.  The lateness and
   receive delays are then those of a node taking commands.
7. With ``--lean``: instead of the above, the lean mode against the bare timer, in one run:
   ``--repeats`` alternating pairs of (bare rclpy timer at 1 kHz, cocpg_node with
   ``publish_reference:=false trajectory.enabled:=true``), each ``--duration`` s after the
   warm-up; a subscriber process (``--role lean_subscriber``) counts what arrives on
   ``/cocpg/reference`` (must be nothing) and on ``/cocpg/trajectory``.  Reported: CPU of
   each trial, the ratio of the medians (target <= 0.10), the messages received.
8. Targets at 1 kHz, PASS or FAIL: rate >= 999.5 Hz (both the received and the stamp rate),
   node-side p99 lateness <= 200 us (median over diagnostics messages), CPU <= 25 % of one
   core.

Run from the repository root (about 4 x (duration + 8) s, so 5 minutes at the default 60 s)::

    export ROS_DOMAIN_ID=61 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    PYTHONPATH=. .venv/bin/python benchmarks/bench_node.py [--duration 60]

Per configuration it starts the subscriber (this script again, ``--role subscriber``, which
writes stamps and receive times to ``.npy`` files in a temporary directory), then the node
(the baseline is this script with ``--role baseline``), waits for the first message, warms
up, measures, and stops both with SIGINT.  Progress goes to stderr, the results to stdout as
Markdown tables.  The exit status is 0 if all 1 kHz targets are met, 1 if not.
"""

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time

import bench_common
from bench_common import child_env, cpu_seconds, diag_metrics, fmt, stream_metrics, tail
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import get_rmw_implementation_identifier
from sensor_msgs.msg import JointState

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(ROOT, 'config', 'cocpg.yaml')
NODE_TOPIC = '/cocpg/reference'
BASELINE_NAME = 'bench_baseline'
BASELINE_TOPIC = f'/{BASELINE_NAME}/reference'
FLOOR_NAME = 'bench_floor'
FLOOR_TOPIC = f'/{FLOOR_NAME}/reference'
DAQ_TOPIC = '/daq/joint_states'
OLD_TREE = ['']  # --old-tree
JOINT_NAMES = ('right_hip', 'left_hip', 'right_knee', 'left_knee')
PUB_DEPTH = 10            # publisher history, as the node's (reliable, keep last)
SUB_DEPTH = 1000          # subscriber history: a slow callback should not drop samples
READY_TIMEOUT_S = 60.0    # wait this long for the first message (startup + discovery)
DIAG_KEYS = ('achieved_rate_hz', 'tick_lateness_p50_us', 'tick_lateness_p99_us',
             'tick_lateness_max_us', 'samples_published', 'clock_reanchors', 'loop_errors')
TARGET_RATE_HZ = 999.5    # at 1 kHz
TARGET_P99_US = 200.0     # node-side lateness, median over diagnostics messages
TARGET_CPU_PCT = 25.0     # of one core


def progress(msg):
    """
    Print a progress line to stderr.

    Parameters
    ----------
    msg : str
        The line to print.

    """
    print(f'[bench_node {time.strftime("%H:%M:%S")}] {msg}', file=sys.stderr, flush=True)


def stop(proc, name, *args, **kwargs):
    """Stop a child process (``bench_common.stop``) with this script's progress lines."""
    bench_common.stop(proc, name, *args, say=progress, **kwargs)


# -- subscriber role ------------------------------------------------------------------------

def run_subscriber(out_dir, topic):
    """
    Record stamps and receive times of ``topic`` and all diagnostics until SIGINT.

    Writes ``ref.npy`` (int64, one row per message: stamp ns, receive ns from
    ``time.time_ns()``) and ``diag.npy`` (float64, one row per diagnostics message: receive
    time s, then the values named in ``DIAG_KEYS``) to ``out_dir``, and creates
    ``out_dir/ready`` when the first message of ``topic`` arrives.

    Parameters
    ----------
    out_dir : str
        Existing directory for the output files.
    topic : str
        The JointState topic to record.

    Returns
    -------
    int
        Exit status, 0.

    """
    rclpy.init()
    node = Node('bench_subscriber')
    stamps, recv, diag = [], [], []
    ready_path = os.path.join(out_dir, 'ready')

    def on_ref(msg):
        t = time.time_ns()
        if not recv:
            open(ready_path, 'w').close()
        stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
        recv.append(t)

    def on_diag(msg):
        t = time.time()
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if 'tick_lateness_p99_us' in values:  # daq_node has no achieved_rate_hz: NaN
                diag.append([t] + [float(values.get(k, 'nan')) for k in DIAG_KEYS])

    qos = QoSProfile(depth=SUB_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(JointState, topic, on_ref, qos)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        np.save(os.path.join(out_dir, 'ref.npy'),
                np.array([stamps, recv], dtype=np.int64).reshape(2, -1).T)
        np.save(os.path.join(out_dir, 'diag.npy'),
                np.array(diag, dtype=np.float64).reshape(-1, 1 + len(DIAG_KEYS)))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# -- lean roles -----------------------------------------------------------------------------

def run_lean_subscriber(out_dir):
    """Count ``/cocpg/reference`` and ``/cocpg/trajectory`` until SIGINT; ``counts.npy``."""
    from trajectory_msgs.msg import JointTrajectory
    rclpy.init()
    node = Node('bench_lean_subscriber')
    counts = [0, 0]
    ready_path = os.path.join(out_dir, 'ready')

    def on_ref(msg):
        counts[0] += 1

    def on_traj(msg):
        if not counts[1]:
            open(ready_path, 'w').close()
        counts[1] += 1

    qos = QoSProfile(depth=SUB_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(JointState, NODE_TOPIC, on_ref, qos)
    node.create_subscription(JointTrajectory, '/cocpg/trajectory', on_traj, qos)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        np.save(os.path.join(out_dir, 'counts.npy'), np.array(counts, dtype=np.int64))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


LEAN_PARAMS = ('publish_reference:=false', 'trajectory.enabled:=true')


def measure_lean(duration, warmup, tmp, n, node_params=()):
    """Run the lean node beside a counting subscriber; return its CPU and the counts."""
    out = os.path.join(tmp, f'lean_{n}')
    os.makedirs(out)
    env = child_env()
    me = os.path.abspath(__file__)
    cmd = [sys.executable, '-m', 'cocpg_ros.cocpg_node', '--ros-args', '--params-file',
           CONFIG]
    for p in LEAN_PARAMS + tuple(node_params):
        cmd += ['-p', p]
    with open(os.path.join(out, 'subscriber.log'), 'w') as f:
        sub = subprocess.Popen([sys.executable, me, '--role', 'lean_subscriber', '--out', out],
                               env=env, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT)
    log = os.path.join(out, 'lean.log')
    with open(log, 'w') as f:
        pub = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT)
    try:
        start = time.monotonic()
        while not os.path.exists(os.path.join(out, 'ready')):
            if pub.poll() is not None or time.monotonic() - start > READY_TIMEOUT_S:
                raise RuntimeError(f'lean node: no /cocpg/trajectory\n{tail(log)}')
            time.sleep(0.05)
        time.sleep(warmup)
        c0, m0 = cpu_seconds(pub.pid), time.monotonic()
        time.sleep(duration)
        c1, m1 = cpu_seconds(pub.pid), time.monotonic()
    finally:
        stop(pub, 'lean node')
        time.sleep(0.5)
        stop(sub, 'lean subscriber')
    counts = np.load(os.path.join(out, 'counts.npy'))
    return {'cpu': 100.0 * (c1 - c0) / (m1 - m0), 'reference': int(counts[0]),
            'trajectory': int(counts[1]), 'load': os.getloadavg()[0]}


def run_lean_comparison(args, tmp):
    """Alternate the bare timer and the lean node; print the table; 0 if the target met."""
    base, lean = [], []
    for r in range(args.repeats):
        for kind in (('baseline', 'lean') if r % 2 == 0 else ('lean', 'baseline')):
            if kind == 'baseline':
                m = analyse(measure('baseline', 1000, args.duration, args.warmup, tmp), 1000)
                base.append({'cpu': m['cpu'], 'load': os.getloadavg()[0]})
            else:
                lean.append(measure_lean(args.duration, args.warmup, tmp, r, args.node_param))
            progress(f'{kind}: CPU {(base if kind == "baseline" else lean)[-1]["cpu"]:.2f} %')
    b = float(np.median([m['cpu'] for m in base]))
    ln = float(np.median([m['cpu'] for m in lean]))
    print('## Lean mode: CPU against a bare 1 kHz timer')
    print()
    print(f'{args.repeats} alternating pairs of {args.duration:g} s; cocpg_node with '
          f'{" ".join(LEAN_PARAMS + tuple(args.node_param))} (config/cocpg.yaml otherwise).')
    print()
    print('| configuration | CPU per trial (% of one core) | median | load per trial |')
    print('| --- | --- | ---: | --- |')
    for name, ms in (('bare rclpy timer, 1 kHz JointState', base),
                     ('cocpg_node lean, ~/trajectory at 100 Hz', lean)):
        cpus = ', '.join(format(m['cpu'], '.2f') for m in ms)
        loads = ', '.join(format(m['load'], '.2f') for m in ms)
        med = float(np.median([m['cpu'] for m in ms]))
        print(f'| {name} | {cpus} | {med:.2f} | {loads} |')
    print()
    print(f'- ratio lean / bare timer (medians): {ln / b:.3f} (target <= 0.10: '
          f'{"PASS" if ln / b <= 0.10 else "FAIL"})')
    print(f'- samples received on /cocpg/reference: {sum(m["reference"] for m in lean)}; '
          f'/cocpg/trajectory: {", ".join(str(m["trajectory"]) for m in lean)} messages per '
          'trial (warm-up and window)')
    return 0 if ln / b <= 0.10 and not any(m['reference'] for m in lean) else 1


# -- baseline role --------------------------------------------------------------------------

def run_baseline(rate_hz, out_dir):
    """
    Publish JointState with 4 joints from a plain rclpy timer at ``rate_hz`` until SIGINT.

    At exit it writes ``skipped.npy`` to ``out_dir`` (int64, the grid stamps the timer
    skipped because a call came more than a period late), so that the benchmark can tell
    samples never published from samples lost in transport.

    Parameters
    ----------
    rate_hz : int
        Timer rate (Hz); the timer period is ``1 / rate_hz``.
    out_dir : str
        Existing directory for ``skipped.npy``.

    Returns
    -------
    int
        Exit status, 0.

    """
    rclpy.init()
    node = Node(BASELINE_NAME)
    qos = QoSProfile(depth=PUB_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(JointState, '~/reference', qos)
    clock = node.get_clock()
    msg = JointState()
    msg.name = list(JOINT_NAMES)
    grid = {}  # 't0': stamp of the first call (ns); later calls are rounded to its grid
    skipped = []  # (first skipped stamp, count)
    timer = None

    def tick():
        until = timer.time_until_next_call()
        now = clock.now().nanoseconds
        period = timer.timer_period_ns
        nominal = now + until - period  # the grid point this call is for
        t0 = grid.setdefault('t0', nominal)
        stamp = t0 + (nominal - t0 + period // 2) // period * period
        last = grid.get('last', stamp - period)
        if stamp - last > period:
            skipped.append((last + period, (stamp - last) // period - 1))
        grid['last'] = stamp
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.position = [0.1, -0.1, 0.5, 0.2]
        msg.velocity = [0.0, 0.0, 0.0, 0.0]
        pub.publish(msg)

    timer = node.create_timer(1.0 / rate_hz, tick)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        period = timer.timer_period_ns
        np.save(os.path.join(out_dir, 'skipped.npy'), np.array(
            [first + i * period for first, n in skipped for i in range(n)], dtype=np.int64))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# -- floor role ----------------------------------------------------------------------------

def run_floor(rate_hz, out_dir):
    """
    Publish as cocpg_node does (its sample loop, packed messages) with no model at all.

    ``FixedRateLoop`` (the node's sleep to absolute deadlines, cocpg_ros/fixed_rate.py)
    publishes a constant JointState (4 joints) on ``~/reference`` and a Float64 on
    ``~/phase`` every sample, pre-serialized as the node does (cocpg_ros/packed.py), same
    QoS; the executor spins as in ``run_node`` (the node's 1 Hz diagnostics are left out).
    What cocpg_node costs beyond this is the model, map, limits and bookkeeping; what this
    costs is rclpy, Fast DDS and the interpreter's wake-ups.
    """
    from cocpg_ros import packed
    from cocpg_ros.fixed_rate import FixedRateLoop, spin
    from std_msgs.msg import Float64
    rclpy.init()
    node = Node(FLOOR_NAME)
    qos = QoSProfile(depth=PUB_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    pub_ref = node.create_publisher(JointState, '~/reference', qos)
    pub_phase = node.create_publisher(Float64, '~/phase', qos)
    p_ref, p_phase = packed.joint_state(list(JOINT_NAMES)), packed.float64()
    pos, vel = (0.1, -0.1, 0.5, 0.2), (0.0, 0.0, 0.0, 0.0)

    def emit(stamp_ns):
        pub_ref.publish(p_ref.pack(stamp_ns, position=pos, velocity=vel))
        pub_phase.publish(p_phase.pack(data=(0.5,)))

    loop = FixedRateLoop(node, rate_hz, emit, 'floor_loop')
    loop.start()
    try:
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        loop.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# -- commander role -------------------------------------------------------------------------

def run_commander(rate_hz, out_dir):
    """
    Send cocpg_node ``rate_hz`` commands per second until SIGINT; save the round trips.

    Alternately ``set_parameters`` (omega 0.90 / 0.91 Hz) and ``~/enable true``, each call
    waited for before the next; ``commands.npy`` (float64, one row per call: kind 0 for a
    parameter set, 1 for enable; round trip in s; success 0/1) is written at exit.
    """
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import SetBool
    rclpy.init()
    node = Node('bench_commander')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    params = node.create_client(SetParameters, '/cocpg/set_parameters')
    enable = node.create_client(SetBool, '/cocpg/enable')
    rows = []
    try:
        for c in (params, enable):
            while not c.wait_for_service(timeout_sec=1.0):
                pass
        period = 1.0 / rate_hz
        t_next = time.monotonic()
        k = 0
        while rclpy.ok():  # SIGINT: rclpy's handler shuts the context down
            if k % 2 == 0:
                omega = 0.90 if k % 4 == 0 else 0.91
                req = SetParameters.Request(parameters=[
                    Parameter('omega', Parameter.Type.DOUBLE, omega).to_parameter_msg()])
                client = params
            else:
                req, client = SetBool.Request(data=True), enable
            t0 = time.perf_counter()
            fut = client.call_async(req)
            executor.spin_until_future_complete(fut, timeout_sec=5.0)
            dt = time.perf_counter() - t0
            if not rclpy.ok():
                break
            res = fut.result()
            ok = res is not None and (res.results[0].successful if k % 2 == 0 else res.success)
            rows.append((k % 2, dt, float(ok)))
            k += 1
            t_next += period
            time.sleep(max(t_next - time.monotonic(), 0.0))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        np.save(os.path.join(out_dir, 'commands.npy'),
                np.array(rows, dtype=np.float64).reshape(-1, 3))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# -- main role ------------------------------------------------------------------------------


def measure(kind, rate_hz, duration, warmup, tmp, node_params=(), commands_hz=0.0,
            with_daq=False):
    """
    Run one configuration: subscriber, then node or baseline; warm up, measure, stop.

    Parameters
    ----------
    kind : str
        ``'cocpg'`` (the node) or ``'baseline'`` (the plain timer node).
    rate_hz : int
        Publishing rate (Hz).
    duration : float
        Length of the measured window (s).
    warmup : float
        Time between the first message and the start of the window (s).
    tmp : str
        Temporary directory for this run.
    node_params : sequence of str
        Extra ``NAME:=VALUE`` parameters for cocpg_node (``--node-param``).
    commands_hz : float
        Commands per second sent during the window (``--commands``; 0: none).
    with_daq : bool
        Run ``daq_node`` (1 kHz, the shipped recording) beside the node (``--with-daq``:
        with ``--node-param sync.enabled:=true``, the node with its sync on); its CPU is
        not the node's and is not counted.

    Returns
    -------
    dict
        Raw results: ``ref`` and ``diag`` arrays (see ``run_subscriber``), ``skipped``
        (see ``run_baseline``; None for the node), the window
        ``t0_ns`` and ``t1_ns`` (``time.time_ns()``), and ``cpu`` and ``sub_cpu`` (per cent
        of one core).

    """
    out = os.path.join(tmp, f'{kind}_{rate_hz}')
    n = 1
    while os.path.exists(out):  # repeats
        n += 1
        out = os.path.join(tmp, f'{kind}_{rate_hz}_{n}')
    os.makedirs(out)
    env = child_env()
    me = os.path.abspath(__file__)
    topic = {'cocpg': NODE_TOPIC, 'old': NODE_TOPIC, 'daq': DAQ_TOPIC,
             'floor': FLOOR_TOPIC}.get(kind, BASELINE_TOPIC)
    sub_log = os.path.join(out, 'subscriber.log')
    pub_log = os.path.join(out, f'{kind}.log')
    with open(sub_log, 'w') as f:
        sub = subprocess.Popen([sys.executable, me, '--role', 'subscriber', '--out', out,
                                '--topic', topic], env=env, cwd=ROOT, stdout=f,
                               stderr=subprocess.STDOUT)
    pub_env = env
    if kind == 'old':  # cocpg_node of another source tree (--old-tree), same params file
        pub_env = dict(env, PYTHONPATH=OLD_TREE[0])
    if kind in ('cocpg', 'old'):
        cmd = [sys.executable, '-m', 'cocpg_ros.cocpg_node', '--ros-args', '--params-file',
               CONFIG, '-p', f'rate_hz:={rate_hz}']
        for p in node_params:
            cmd += ['-p', p]
    elif kind == 'daq':
        cmd = [sys.executable, '-m', 'cocpg_ros.daq_node', '--ros-args', '-p',
               f'rate_hz:={rate_hz}']
    else:  # baseline or floor: this script in that role
        cmd = [sys.executable, me, '--role', kind, '--rate', str(rate_hz), '--out', out]
    daq = None
    if with_daq:
        with open(os.path.join(out, 'daq_beside.log'), 'w') as f:
            daq = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.daq_node'], env=env,
                                   cwd=ROOT, stdout=f, stderr=subprocess.STDOUT)
    with open(pub_log, 'w') as f:
        pub = subprocess.Popen(cmd, env=pub_env, cwd=ROOT if kind != 'old' else OLD_TREE[0],
                               stdout=f, stderr=subprocess.STDOUT)
    try:
        progress(f'{kind} at {rate_hz} Hz: started (pid {pub.pid}), subscriber pid {sub.pid}; '
                 'waiting for the first message')
        start = time.monotonic()
        while not os.path.exists(os.path.join(out, 'ready')):
            if pub.poll() is not None or sub.poll() is not None:
                raise RuntimeError(f'{kind} at {rate_hz} Hz: a process exited early\n'
                                   f'{kind}:\n{tail(pub_log)}\nsubscriber:\n{tail(sub_log)}')
            if time.monotonic() - start > READY_TIMEOUT_S:
                raise RuntimeError(f'{kind} at {rate_hz} Hz: no message in '
                                   f'{READY_TIMEOUT_S:g} s\n{tail(pub_log)}')
            time.sleep(0.05)
        progress(f'{kind} at {rate_hz} Hz: first message after '
                 f'{time.monotonic() - start:.1f} s; warming up {warmup:g} s')
        commander = None
        if commands_hz > 0:
            with open(os.path.join(out, 'commander.log'), 'w') as f:
                commander = subprocess.Popen([sys.executable, me, '--role', 'commander',
                                              '--out', out, '--rate', str(commands_hz)],
                                             env=env, cwd=ROOT, stdout=f,
                                             stderr=subprocess.STDOUT)
        time.sleep(warmup)
        c0, s0 = cpu_seconds(pub.pid), cpu_seconds(sub.pid)
        m0, t0_ns = time.monotonic(), time.time_ns()
        progress(f'{kind} at {rate_hz} Hz: measuring {duration:g} s')
        time.sleep(duration)
        t1_ns, m1 = time.time_ns(), time.monotonic()
        c1, s1 = cpu_seconds(pub.pid), cpu_seconds(sub.pid)
        if pub.poll() is not None:
            raise RuntimeError(f'{kind} exited during the window\n{tail(pub_log)}')
    finally:
        if commands_hz > 0 and commander is not None:
            stop(commander, 'commander')
        stop(pub, kind)
        if daq is not None:
            stop(daq, 'daq beside')
        time.sleep(0.5)  # let the subscriber take what is still in flight
        stop(sub, 'subscriber')
    wall = m1 - m0
    try:
        ref = np.load(os.path.join(out, 'ref.npy'))
        diag = np.load(os.path.join(out, 'diag.npy'))
    except OSError as e:
        raise RuntimeError(f'the subscriber wrote no data ({e})\n{tail(sub_log)}') from None
    skipped_path = os.path.join(out, 'skipped.npy')
    skipped = np.load(skipped_path) if os.path.exists(skipped_path) else None
    commands_path = os.path.join(out, 'commands.npy')
    commands = np.load(commands_path) if os.path.exists(commands_path) else None
    progress(f'{kind} at {rate_hz} Hz: {len(ref)} messages and {len(diag)} diagnostics '
             'recorded in all')
    return {'ref': ref, 'diag': diag, 'skipped': skipped, 'commands': commands,
            't0_ns': t0_ns, 't1_ns': t1_ns,
            'cpu': 100.0 * (c1 - c0) / wall, 'sub_cpu': 100.0 * (s1 - s0) / wall}


def analyse(raw, rate_hz):
    """
    Compute the reported metrics from one configuration's raw results.

    Parameters
    ----------
    raw : dict
        What ``measure`` returned.
    rate_hz : int
        Nominal rate (Hz).

    Returns
    -------
    dict
        Metrics keyed by name (rates in Hz, delays and lateness in us, CPU in per cent);
        node-side lateness values are NaN when no diagnostics were received (baseline).

    """
    m = stream_metrics(raw['ref'], raw['t0_ns'], raw['t1_ns'], rate_hz)
    unique = m.pop('unique_stamps')
    m.update(cpu=raw['cpu'], sub_cpu=raw['sub_cpu'], not_published=None)
    if raw['skipped'] is not None:
        sk = raw['skipped']
        m['not_published'] = int(np.count_nonzero((sk > unique[0]) & (sk < unique[-1])))
    dm, col = diag_metrics(raw['diag'], DIAG_KEYS, raw['t0_ns'], raw['t1_ns'], TARGET_P99_US)
    m.update(dm)
    nan = float('nan')
    m['diag_rate_med'] = float(np.median(col['achieved_rate_hz'])) if col else nan
    m['diag_rate_min'] = float(np.min(col['achieved_rate_hz'])) if col else nan
    cmd = raw.get('commands')
    if cmd is not None and len(cmd):
        rt = cmd[:, 1] * 1e3
        m.update(cmd_n=len(cmd), cmd_failed=int(np.count_nonzero(cmd[:, 2] == 0)),
                 cmd_p50=float(np.median(rt)), cmd_p99=float(np.percentile(rt, 99)),
                 cmd_set_p50=float(np.median(rt[cmd[:, 0] == 0])),
                 cmd_enable_p50=float(np.median(rt[cmd[:, 0] == 1])))
    else:
        m.update(cmd_n=0, cmd_failed=0, cmd_p50=nan, cmd_p99=nan, cmd_set_p50=nan,
                 cmd_enable_p50=nan)
    return m


ROWS = [
    ('Received per second (Hz)', 'recv_rate', '.2f'),
    ('Stamp rate, (unique - 1) / span (Hz)', 'stamp_rate', '.3f'),
    ('Messages received in window', 'received', 'd'),
    ('Unique stamps / expected on the grid', None, None),
    ('Lost (expected - unique)', 'lost', 'd'),
    ('of which skipped by the timer, never published', 'not_published', 'd'),
    ('Duplicate stamps', 'duplicates', 'd'),
    ('Stamps off the grid', 'off_grid', 'd'),
    *bench_common.DELAY_ROWS,
    ('Median delay of each 1 s of the window, min / max (us)', None, None),
    ('Longest gap between receptions (ms)', 'max_gap_ms', '.2f'),
    *bench_common.LATENESS_ROWS,
    (f'Messages with p99 > {TARGET_P99_US:g} us', 'late_p99_over', 'd'),
    ('Node lateness max, max over messages (us)', 'late_max', '.0f'),
    ('Node achieved_rate_hz, median / min', None, None),
    ('Clock re-anchors / loop errors (node)', None, None),
    ('CPU of the publishing process (% of one core)', 'cpu', '.1f'),
    ('CPU of the subscriber (% of one core)', 'sub_cpu', '.1f'),
    ('Commands sent (--commands) / failed', None, None),
    ('Command round trip p50 / p99 (ms)', None, None),
    ('Round trip p50: set omega / enable (ms)', None, None),
]


def cell(m, label, key, spec):
    """
    Return the table cell of one metric row for one configuration.

    Parameters
    ----------
    m : dict
        Metrics from ``analyse``.
    label : str
        Row label (selects the composite rows).
    key : str or None
        Metric name, None for a composite row.
    spec : str or None
        Format specification.

    Returns
    -------
    str
        The cell text.

    """
    if key is not None:
        return fmt(m[key], spec)
    if label.startswith('Median delay'):
        return f'{m["bin_p50_min"]:.0f} / {m["bin_p50_max"]:.0f}'
    if label.startswith('Unique'):
        return f'{m["unique"]} / {m["expected"]}'
    if label.startswith('Commands sent'):
        return f'{m["cmd_n"]} / {m["cmd_failed"]}'
    if label.startswith('Command round'):
        return f'{fmt(m["cmd_p50"], ".2f")} / {fmt(m["cmd_p99"], ".2f")}'
    if label.startswith('Round trip'):
        return f'{fmt(m["cmd_set_p50"], ".2f")} / {fmt(m["cmd_enable_p50"], ".2f")}'
    if label.startswith('Node achieved'):
        if np.isnan(m['diag_rate_med']):
            return '-'
        return f'{m["diag_rate_med"]:.2f} / {m["diag_rate_min"]:.2f}'
    if m['reanchors'] is None:
        return '-'
    return f'{m["reanchors"]} / {m["loop_errors"]}'


def _pairs(ms, a, b):
    """Return ``a / b`` of every trial in ``ms``, comma-separated (whole numbers)."""
    return ', '.join(f'{fmt(m[a], ".0f")} / {fmt(m[b], ".0f")}' for m in ms)


def print_repeats(trials, args):
    """Print every trial's CPU, loss and lateness, and the ratios of the medians."""
    names = {'cocpg': 'cocpg_node', 'baseline': 'bare rclpy timer', 'daq': 'daq_node',
             'floor': 'floor (sample loop + 2 packed publishes, no model)',
             'old': 'cocpg_node of --old-tree'}
    print(f'{args.repeats} alternating repeats of {args.duration:g} s per configuration.')
    print()
    print('| Configuration | CPU per trial (% of one core) | CPU median | lost per trial | '
          'node p50 / p99 lateness per trial (us) | receive delay p50 / p99 per trial (us) '
          '| command round trip p50 per trial (ms) | load average per trial |')
    print('|---|---|---:|---|---|---|---|---|')
    med = {}
    for (kind, rate), ms in trials.items():
        cpu = [m['cpu'] for m in ms]
        med[kind, rate] = float(np.median(cpu))
        print(f'| {names[kind]} {rate} Hz | {", ".join(f"{c:.1f}" for c in cpu)} | '
              f'{med[kind, rate]:.1f} | {", ".join(str(m["lost"]) for m in ms)} | '
              f'{_pairs(ms, "late_p50", "late_p99")} | {_pairs(ms, "delay_p50", "delay_p99")} | '
              f'{", ".join(fmt(m["cmd_p50"], ".2f") for m in ms)} | '
              f'{", ".join(format(m["load"], ".2f") for m in ms)} |')
    print()
    for rate in args.rates:
        for kind in ('cocpg', 'daq', 'old', 'floor'):
            if (kind, rate) in med and ('baseline', rate) in med:
                print(f'- CPU {names[kind]} / bare timer at {rate} Hz (medians): '
                      f'{med[kind, rate] / med["baseline", rate]:.2f}')
        if ('floor', rate) in med and ('cocpg', rate) in med:
            print(f'- CPU cocpg_node - floor at {rate} Hz (medians): '
                  f'{med["cocpg", rate] - med["floor", rate]:.1f} points of a core (the model, '
                  'map, limits and bookkeeping)')
        if ('old', rate) in med and ('cocpg', rate) in med:
            print(f'- CPU cocpg_node / cocpg_node of --old-tree at {rate} Hz (medians): '
                  f'{med["cocpg", rate] / med["old", rate]:.2f}')
    print()


def main(argv=None):
    """
    Parse the command line and run the role it names (by default the whole benchmark).

    Parameters
    ----------
    argv : list of str or None
        Arguments; None for ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status.

    """
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0,
                        help='measured window per configuration (s), default 60')
    parser.add_argument('--warmup', type=float, default=3.0,
                        help='warm-up after the first message (s), default 3')
    parser.add_argument('--rates', type=int, nargs='+', default=[1000, 2000],
                        help='rates to measure (Hz), default 1000 2000')
    parser.add_argument('--keep', metavar='DIR',
                        help='keep the raw recordings (.npy, logs) in DIR instead of a '
                        'temporary directory')
    parser.add_argument('--node-param', action='append', default=[], metavar='NAME:=VALUE',
                        help='extra parameter for cocpg_node, e.g. realtime_priority:=80; '
                        'repeatable')
    parser.add_argument('--repeats', type=int, default=1,
                        help='measure every configuration this often, alternating the order '
                        '(each repeat flips it); ratios are of the medians')
    parser.add_argument('--kinds', nargs='+', default=['cocpg', 'baseline'],
                        choices=('cocpg', 'baseline', 'daq', 'old', 'floor'),
                        help='what to measure: cocpg_node, the bare timer, daq_node, '
                        '"old": cocpg_node from --old-tree, and "floor": the node\'s sample '
                        'loop publishing the same two messages with no model (what any '
                        'Python node of this design costs)')
    parser.add_argument('--old-tree', metavar='DIR', default='',
                        help='a source tree of an earlier cocpg_node (e.g. from git archive '
                        'of a commit) for --kinds old')
    parser.add_argument('--commands', type=float, default=0.0, metavar='HZ',
                        help='send cocpg_node (and --kinds old) HZ commands per second during '
                        'the window: set omega / ~/enable, alternately (default 0: none)')
    parser.add_argument('--with-daq', action='store_true',
                        help='run daq_node beside cocpg_node (and --kinds old), not counted; '
                        'with --node-param sync.enabled:=true the node syncs to it')
    parser.add_argument('--lean', action='store_true',
                        help='measure the lean mode (publish_reference:=false, the preview on) '
                        'against the bare 1 kHz timer instead (--repeats pairs)')
    parser.add_argument('--role', choices=('main', 'subscriber', 'baseline', 'floor',
                                           'commander', 'lean_subscriber'),
                        default='main',
                        help=argparse.SUPPRESS)
    parser.add_argument('--out', help=argparse.SUPPRESS)
    parser.add_argument('--topic', help=argparse.SUPPRESS)
    parser.add_argument('--rate', type=float, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == 'subscriber':
        return run_subscriber(args.out, args.topic)
    if args.role == 'baseline':
        return run_baseline(int(args.rate), args.out)
    if args.role == 'floor':
        return run_floor(int(args.rate), args.out)
    if args.role == 'commander':
        return run_commander(args.rate, args.out)
    if args.role == 'lean_subscriber':
        return run_lean_subscriber(args.out)
    if args.lean:
        with tempfile.TemporaryDirectory(prefix='bench_lean_') as tmp:
            return run_lean_comparison(args, tmp)

    OLD_TREE[0] = os.path.abspath(args.old_tree) if args.old_tree else ''
    if 'old' in args.kinds and not OLD_TREE[0]:
        parser.error('--kinds old needs --old-tree DIR')
    started, started_at = time.monotonic(), time.strftime('%a %b %d %H:%M %Z %Y')
    results = {}
    with tempfile.TemporaryDirectory(prefix='bench_node_') as tmp:
        if args.keep:
            tmp = args.keep
            os.makedirs(tmp, exist_ok=True)
        trials = {}
        for r in range(args.repeats):
            for rate in args.rates:
                order = list(args.kinds) if r % 2 == 0 else list(reversed(args.kinds))
                for kind in order:
                    results[kind, rate] = analyse(
                        measure(kind, rate, args.duration, args.warmup, tmp,
                                args.node_param if kind in ('cocpg', 'old') else (),
                                args.commands if kind in ('cocpg', 'old') else 0.0,
                                args.with_daq and kind in ('cocpg', 'old')), rate)
                    m = results[kind, rate]
                    m['load'] = os.getloadavg()[0]
                    trials.setdefault((kind, rate), []).append(m)
                    progress(f'{kind} at {rate} Hz: {m["recv_rate"]:.2f} Hz received, '
                             f'{m["lost"]} lost, delay p99 {m["delay_p99"]:.0f} us, '
                             f'CPU {m["cpu"]:.1f} %, load {m["load"]:.2f}')

    print('## Node: rate, lateness and CPU')
    print()
    print(f'Run started {started_at}; nproc = {os.cpu_count()}, '
          f'Python {platform.python_version()}, {platform.machine()}, '
          f'RMW {get_rmw_implementation_identifier()}, ROS_DOMAIN_ID = '
          f'{os.environ.get("ROS_DOMAIN_ID", "0 (unset)")}; window {args.duration:g} s per '
          f'configuration after a {args.warmup:g} s warm-up.')
    print()
    if args.repeats > 1 or 'daq' in args.kinds:
        print_repeats(trials, args)
        print('The last repeat in full:')
        print()
    cols = [(kind, rate) for rate in args.rates for kind in args.kinds]
    names = {'cocpg': 'cocpg_node', 'baseline': 'baseline timer', 'daq': 'daq_node',
             'floor': 'floor',
             'old': 'cocpg_node before'}
    print('| Metric | ' + ' | '.join(f'{names[k]} {r / 1000:g} kHz' for k, r in cols) + ' |')
    print('|---|' + '---:|' * len(cols))
    for label, key, spec in ROWS:
        print(f'| {label} | ' + ' | '.join(cell(results[c], label, key, spec) for c in cols)
              + ' |')
    print()
    if 'cocpg' in args.kinds and 'baseline' in args.kinds:
        heads = ' | '.join(f'{r / 1000:g} kHz' for r in args.rates)
        print(f'| Ratio cocpg_node / baseline | {heads} |')
        print('|---|' + '---:|' * len(args.rates))
        for label, key, spec in (('Received rate', 'recv_rate', '.4f'), ('CPU', 'cpu', '.2f'),
                                 ('Receive delay p99', 'delay_p99', '.2f')):
            print(f'| {label} | ' + ' | '.join(
                fmt(results['cocpg', r][key] / results['baseline', r][key], spec)
                for r in args.rates) + ' |')
        print()

    ok = True
    if 1000 in args.rates and 'cocpg' in args.kinds:
        m = results['cocpg', 1000]
        rate = min(m['recv_rate'], m['stamp_rate'])
        checks = [
            (f'mean rate >= {TARGET_RATE_HZ:g} Hz (lower of received and stamp rate)',
             f'{rate:.2f} Hz', rate >= TARGET_RATE_HZ),
            (f'p99 tick lateness <= {TARGET_P99_US:g} us (node diagnostics, median over '
             'messages)', f'{m["late_p99"]:.0f} us', m['late_p99'] <= TARGET_P99_US),
            (f'CPU <= {TARGET_CPU_PCT:g} % of one core', f'{m["cpu"]:.1f} %',
             m['cpu'] <= TARGET_CPU_PCT),
        ]
        print('Targets for cocpg_node at 1 kHz:')
        print()
        for what, value, passed in checks:
            print(f'- {what}: {value} -> {"PASS" if passed else "FAIL"}')
            ok = ok and passed
    else:
        print('No 1 kHz run: targets not checked.')
    progress(f'done in {time.monotonic() - started:.0f} s')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
