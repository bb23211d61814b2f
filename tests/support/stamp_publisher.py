"""
A publisher of counted JointState streams, run as a process of its own by the recorder tests.

``python tests/support/stamp_publisher.py --topics /a /b --rate 1000 --duration 5 [--wait-subs]``

Sends ``--rate`` messages per second on each topic for ``--duration`` s (paced on
``time.monotonic``: every 1 ms what fell due), message i of each topic stamped ``i * 1 us``
so that a bag shows exactly which were lost.  With ``--wait-subs`` it first waits until every
topic has a subscriber (and 0.5 s more).  It prints ``start <time ns>`` before the first
message, ``end sent <n per topic>`` after the last and ``acked <True|False>`` once the
subscribers have acknowledged everything (reliable QoS, depth 1000).
"""

import argparse
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState


def main():
    """Publish as the module docstring says; exit 1 if no subscriber came within 30 s."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--topics', nargs='+', required=True)
    parser.add_argument('--rate', type=int, default=1000)
    parser.add_argument('--duration', type=float, default=5.0)
    parser.add_argument('--wait-subs', action='store_true')
    a = parser.parse_args()
    rclpy.init()
    node = Node('stamp_publisher')
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [node.create_publisher(JointState, t, qos) for t in a.topics]
    msg = JointState(name=['right_hip', 'left_hip', 'right_knee', 'left_knee'],
                     position=[0.1, 0.2, 0.3, 0.4], velocity=[0.0] * 4)
    if a.wait_subs:
        t_end = time.monotonic() + 30.0
        while any(p.get_subscription_count() < 1 for p in pubs):
            if time.monotonic() > t_end:
                print('no subscriber within 30 s', flush=True)
                return 1
            time.sleep(0.01)
        time.sleep(0.5)
    total = int(round(a.duration * a.rate))
    stamp = msg.header.stamp
    sent = 0
    print(f'start {time.time_ns()}', flush=True)
    t0 = time.monotonic()
    while sent < total:
        due = min(int((time.monotonic() - t0) * a.rate) + 1, total)
        while sent < due:
            stamp.sec, stamp.nanosec = divmod(sent * 1000, 1_000_000_000)
            for p in pubs:
                p.publish(msg)
            sent += 1
        time.sleep(0.001)
    print(f'end sent {sent}', flush=True)
    acked = all(p.wait_for_all_acked(Duration(seconds=10.0)) for p in pubs)
    print(f'acked {acked}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
