"""
Measure what a live shape change does to the sample stream of cocpg_node.

A new shape (here ``b``) needs its locked cycle computed, 0.1 s to 8 s of Python.  This
script starts the node (1 kHz, ``config/cocpg.yaml``) and a subscriber to
``/cocpg/reference`` and ``/diagnostics`` (this script again, ``--role subscriber``,
``bench_common.record_streams``), each a process of its own, sets ``b`` through the parameter
service (what ``ros2 param set`` uses) from this process, and reports: how long the set call
took, the largest gap between received samples around the change, whether the stamps stayed
consecutive (no sample lost), and the node's lateness (p99 and max, from /diagnostics) before,
during and after.

Run from the repository root (about 15 s per repeat)::

    export ROS_DOMAIN_ID=63 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    PYTHONPATH=. .venv/bin/python benchmarks/bench_shape_change.py [--repeats 3]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import bench_common
from bench_common import child_env, ROOT, tail
import numpy as np

CONFIG = os.path.join(ROOT, 'config', 'cocpg.yaml')
NODE = '/cocpg'
DIAG_KEYS = ('tick_lateness_p99_us', 'tick_lateness_max_us')
DEPTH = 5000
SETTLE_S = 3.0      # streaming before the change, and recorded after it
progress = bench_common.progress_printer('bench_shape_change')


def run_subscriber(out_dir):
    """Record ``/cocpg/reference`` and the node's diagnostics into ``out_dir`` until SIGINT."""
    from sensor_msgs.msg import JointState
    return bench_common.record_streams(
        out_dir, 'bench_shape_subscriber', [('reference', JointState, '/cocpg/reference', True)],
        DIAG_KEYS, lambda status, values: (status.hardware_id == NODE
                                           and all(k in values for k in DIAG_KEYS)), DEPTH)


def set_b(value, timeout=60.0):
    """
    Set ``b`` on the node through its parameter service; return (time.time() before, s taken).

    Raises
    ------
    RuntimeError
        If the service is not there, does not answer within ``timeout`` s or refuses.

    """
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    rclpy.init()
    node = Node('bench_shape_change')
    try:
        client = AsyncParameterClient(node, NODE)
        if not client.wait_for_services(timeout_sec=10.0):
            raise RuntimeError(f'the parameter services of {NODE} are not there')
        t_wall, t0 = time.time(), time.monotonic()
        fut = client.set_parameters([Parameter('b', value=value)])
        rclpy.spin_until_future_complete(node, fut, timeout_sec=timeout)
        set_s = time.monotonic() - t0
        if not fut.done():
            raise RuntimeError(f'setting b = {value:g} got no answer within {timeout:g} s')
        res = fut.result().results[0]
        if not res.successful:
            raise RuntimeError(f'b = {value:g} refused: {res.reason}')
        return t_wall, set_s
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def one_change(value, tmp):
    """
    Start the node and the subscriber, change ``b`` to ``value`` once, return the figures.

    Parameters
    ----------
    value : float
        The new ``b`` (a shape not calibrated yet).
    tmp : str
        An existing directory for the recording and the logs.

    Returns
    -------
    dict
        ``set_s`` (duration of the set call), ``gap_ms`` (largest receive gap from 0.5 s
        before the change to 3 s after), ``consecutive`` (stamps 1 ms apart throughout),
        ``during_p99_us`` and ``during_max_us`` (worst diagnostics over the 3 s after the
        change), ``before_p99_us`` (the last diagnostics before it); NaN where no
        diagnostics came in that time.

    """
    out = os.path.join(tmp, f'b{value:g}')
    os.makedirs(out)
    node_log, sub_log = os.path.join(out, 'node.log'), os.path.join(out, 'subscriber.log')
    with open(node_log, 'w') as nl, open(sub_log, 'w') as sl:
        node = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cocpg_node', '--ros-args',
                                 '--params-file', CONFIG], env=child_env(), stdout=nl,
                                stderr=subprocess.STDOUT)
        sub = subprocess.Popen([sys.executable, os.path.abspath(__file__), '--role',
                                'subscriber', '--out', out], env=child_env(), stdout=sl,
                               stderr=subprocess.STDOUT)
        try:
            t_end = time.monotonic() + 30.0
            while not os.path.exists(os.path.join(out, 'ready')):
                if time.monotonic() > t_end or node.poll() is not None or sub.poll() is not None:
                    raise RuntimeError(f'no reference received\nnode:\n{tail(node_log)}\n'
                                       f'subscriber:\n{tail(sub_log)}')
                time.sleep(0.01)
            time.sleep(SETTLE_S)
            t_set, set_s = set_b(value)
            time.sleep(SETTLE_S)
        finally:
            bench_common.stop(sub, 'subscriber', say=progress)
            bench_common.stop(node, 'cocpg_node', say=progress)
    ref = np.load(os.path.join(out, 'reference.npy'))
    diag = np.load(os.path.join(out, 'diag.npy'))
    ref = ref[ref[:, 1] >= int((t_set - 0.5) * 1e9)]
    before = diag[diag[:, 0] < t_set]
    during = diag[(diag[:, 0] >= t_set) & (diag[:, 0] < t_set + SETTLE_S + 0.5)]
    return {
        'set_s': set_s, 'gap_ms': 1e-6 * float(np.diff(ref[:, 1]).max()),
        'consecutive': bool(np.all(np.diff(ref[:, 0]) == 1_000_000)),
        'before_p99_us': float(before[-1, 1]) if len(before) else np.nan,
        'during_p99_us': float(during[:, 1].max()) if len(during) else np.nan,
        'during_max_us': float(during[:, 2].max()) if len(during) else np.nan,
    }


def main(argv=None):
    """Run the repeats and print a Markdown table; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3, help='changes to measure (each '
                        'in a fresh node, with a different b), default 3')
    parser.add_argument('--role', choices=('main', 'subscriber'), default='main',
                        help=argparse.SUPPRESS)
    parser.add_argument('--out', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == 'subscriber':
        return run_subscriber(args.out)
    rows = []
    with tempfile.TemporaryDirectory(prefix='bench_shape_change_') as tmp:
        for i in range(args.repeats):
            value = 200.0 - 20.0 * i
            progress(f'repeat {i + 1} of {args.repeats}: b -> {value:g}')
            rows.append((value, one_change(value, tmp)))
    print('| new b | set call (s) | largest receive gap (ms) | no sample lost | '
          'p99 lateness before (us) | p99 during (us) | max during (us) |')
    print('|---:|---:|---:|---|---:|---:|---:|')
    for value, r in rows:
        print(f"| {value:g} | {r['set_s']:.2f} | {r['gap_ms']:.1f} | {r['consecutive']} | "
              f"{r['before_p99_us']:.0f} | {r['during_p99_us']:.0f} | "
              f"{r['during_max_us']:.0f} |")
    return 0


if __name__ == '__main__':
    sys.exit(main())
