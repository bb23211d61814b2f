"""
Measure what a live shape change does to the sample stream of cocpg_node.

A new shape (here ``b``) needs its locked cycle computed, 0.1 s to 8 s of Python.  This
script starts the node (1 kHz, ``config/cocpg.yaml``), subscribes to ``/cocpg/reference`` and
``/diagnostics`` from this process, sets ``b`` through the parameter service (what
``ros2 param set`` uses), and reports: how long the set call took, the largest gap between
received samples around the change, whether the stamps stayed consecutive (no sample lost),
and the node's lateness (p99 and max, from /diagnostics) before, during and after.

Run from the repository root (about 15 s per repeat)::

    export ROS_DOMAIN_ID=63 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    PYTHONPATH=.:tests .venv/bin/python benchmarks/bench_shape_change.py [--repeats 3]
"""

import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), 'tests'))

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
import numpy as np  # noqa: E402
from ros_helpers import CONFIG, joint_state, running_node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402


def one_change(value):
    """
    Start the node, change ``b`` to ``value`` once, and return the measured figures.

    Parameters
    ----------
    value : float
        The new ``b`` (a shape not calibrated yet).

    Returns
    -------
    dict
        ``set_s`` (duration of the set call), ``gap_ms`` (largest receive gap from 0.5 s
        before the change to 3 s after), ``consecutive`` (stamps 1 ms apart throughout),
        ``during_p99_us`` and ``during_max_us`` (worst diagnostics over the 3 s after the
        change), ``before_p99_us`` (the last diagnostics before it).

    """
    with running_node('--params-file', CONFIG, probe_name='bench_shape') as (_, probe):
        ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=5000)
        diag = probe.record(DiagnosticArray, '/diagnostics',
                            lambda m: {kv.key: kv.value for kv in m.status[0].values}, 50)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 500, 20.0, 'references')
        client = probe.params()
        time.sleep(3.0)
        t_set = time.monotonic()
        res = probe.set_params(client, b=value)[0]
        set_s = time.monotonic() - t_set
        assert res.successful, res.reason
        time.sleep(3.0)
        samples = [(t, m[0]) for t, m in probe.snapshot(ref) if t >= t_set - 0.5]
        recv = np.array([t for t, _ in samples])
        stamps = np.array([s for _, s in samples], dtype=np.int64)
        diags = probe.snapshot(diag)
        before = [d for t, d in diags if t < t_set]
        during = [d for t, d in diags if t_set <= t < t_set + 3.5]
        return {
            'set_s': set_s, 'gap_ms': 1e3 * float(np.diff(recv).max()),
            'consecutive': bool(np.all(np.diff(stamps) == 1_000_000)),
            'before_p99_us': float(before[-1]['tick_lateness_p99_us']) if before else np.nan,
            'during_p99_us': max(float(d['tick_lateness_p99_us']) for d in during),
            'during_max_us': max(float(d['tick_lateness_max_us']) for d in during),
        }


def main(argv=None):
    """Run the repeats and print a Markdown table; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3, help='changes to measure (each '
                        'in a fresh node, with a different b), default 3')
    args = parser.parse_args(argv)
    rows = []
    for i in range(args.repeats):
        value = 200.0 - 20.0 * i
        print(f'[bench_shape_change] repeat {i + 1} of {args.repeats}: b -> {value:g}',
              file=sys.stderr, flush=True)
        rows.append((value, one_change(value)))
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
