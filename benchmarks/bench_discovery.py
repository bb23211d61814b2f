"""
How long a subscriber started beside a running cocpg_node waits for its first sample.

``python benchmarks/bench_discovery.py [--starts 8] [--topic /cocpg/reference]``

A cocpg_node runs (default parameters); one after the other, ``--starts`` subscriber
processes start beside it, each timing, from the creation of its subscription: the match
with the node's publisher (``get_publisher_count() > 0``) and the first sample.  Once with
Fast DDS's defaults (no profile) and once with the shipped profile config/fastdds.xml in
every process (what the launch files, the demo and the tests use), unless the environment
names a profile of its own (then that one in both runs).  Prints one table; figures in
docs/BENCHMARKS.md ("Discovery").
"""

import argparse
import os
import subprocess
import sys
import time

from bench_common import child_env, ROOT, stop
import numpy as np

sys.path.insert(0, ROOT)
from cocpg_ros import dds_profile  # noqa: E402, I100

SETTLE_S = 4.0  # the node runs this long before the first subscriber starts (s)
WAIT_S = 8.0  # a subscriber gives up after this long (s)
LATE_SUBSCRIBER = r"""
import sys, time
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
rclpy.init()
node = Node('late_subscriber')
first = []
t0 = time.monotonic()
sub = node.create_subscription(JointState, sys.argv[1], lambda m: first.append(time.monotonic()),
                               QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
matched = None
while not first and time.monotonic() - t0 < float(sys.argv[2]):
    rclpy.spin_once(node, timeout_sec=0.002)
    if matched is None and sub.get_publisher_count() > 0:
        matched = time.monotonic() - t0
print(matched if matched is not None else 'nan', first[0] - t0 if first else 'nan')
"""


def run(env, starts: int, topic: str):
    """Return (matched, first) seconds of ``starts`` late subscribers beside a node."""
    node = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cocpg_node'], env=env,
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    out = []
    try:
        time.sleep(SETTLE_S)
        for _ in range(starts):
            res = subprocess.run([sys.executable, '-c', LATE_SUBSCRIBER, topic, str(WAIT_S)],
                                 env=env, cwd=ROOT, capture_output=True, text=True,
                                 timeout=WAIT_S + 20)
            out.append(tuple(float(v) for v in res.stdout.split()[-2:]))
    finally:
        stop(node, 'cocpg_node')
    return np.array(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--starts', type=int, default=8)
    ap.add_argument('--topic', default='/cocpg/reference')
    ap.add_argument('--profile', default=None,
                    help='another profiles file to time beside the shipped one')
    args = ap.parse_args(argv)
    base = child_env()
    plain = {k: v for k, v in base.items() if k not in dds_profile.PROFILE_VARIABLES}
    if dds_profile.user_profile() is not None:
        plain = base  # the user's own profile (the environment's) in both runs
    runs = [('Fast DDS defaults', plain),
            ('config/fastdds.xml', dds_profile.environment(plain))]
    if args.profile:
        mine = {n: os.path.abspath(args.profile) for n in dds_profile.PROFILE_VARIABLES}
        runs.append((args.profile, dict(plain, **mine)))
    print(f'{args.starts} late subscribers to {args.topic}, each started beside a running '
          f'cocpg_node (s from the subscription; load {os.getloadavg()[0]:.2f})')
    print('| profile | first sample, each start | max | within 0.5 s | matched, each start |')
    print('| --- | --- | --- | --- | --- |')
    for name, env in runs:
        r = run(env, args.starts, args.topic)
        first = r[:, 1]
        ok = int(np.sum(first <= 0.5))
        print(f'| {name} | {", ".join(f"{v:.2f}" for v in first)} | {np.nanmax(first):.2f} '
              f'| {ok} of {len(first)} | {", ".join(f"{v:.2f}" for v in r[:, 0])} |',
              flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
