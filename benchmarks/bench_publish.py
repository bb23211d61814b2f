"""
The cost of one publish: rclpy's message path against pre-serialized bytes (packed.py).

``PYTHONPATH=. .venv/bin/python benchmarks/bench_publish.py [--count N] [--repeats R]``

One process, one publisher of a 4-joint ``sensor_msgs/JointState`` (no subscriber, so that
what is measured is the Python side: the message path converts the message to C and
serializes it; the bytes path hands the bytes over).  Alternating repeats; prints each
repeat's microseconds per publish, the medians and their ratio (bytes / message).  Sets
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ROS_DOMAIN_ID of its own unless given.
"""

import argparse
import os
import statistics
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--count', type=int, default=5000, help='publishes per repeat')
    ap.add_argument('--repeats', type=int, default=5)
    args = ap.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', '77')
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from cocpg_ros import packed
    names = ['right_hip', 'left_hip', 'right_knee', 'left_knee']
    rclpy.init()
    node = Node('bench_publish')
    pub = node.create_publisher(JointState, '/bench_publish', QoSProfile(
        depth=10, reliability=ReliabilityPolicy.RELIABLE))
    msg = JointState(name=names, position=[0.0] * 4, velocity=[0.0] * 4)
    stamp, position, velocity = msg.header.stamp, msg.position, msg.velocity
    pk = packed.joint_state(names)
    n = args.count
    got = {'message': [], 'bytes': []}
    for r in range(args.repeats):
        order = ('message', 'bytes') if r % 2 == 0 else ('bytes', 'message')
        for kind in order:
            t0 = time.perf_counter()
            if kind == 'message':  # filled in place, as cocpg_node did before
                for i in range(n):
                    stamp.sec, stamp.nanosec = divmod(i * 1_000_000, 1_000_000_000)
                    v = 1e-3 * i
                    position[0], position[1], position[2], position[3] = v, v, v, v
                    velocity[0], velocity[1], velocity[2], velocity[3] = v, v, v, v
                    pub.publish(msg)
            else:
                for i in range(n):
                    v = 1e-3 * i
                    pub.publish(pk.pack(i * 1_000_000, position=(v, v, v, v),
                                        velocity=(v, v, v, v)))
            us = 1e6 * (time.perf_counter() - t0) / n
            got[kind].append(us)
            print(f'[bench_publish] repeat {r + 1}: {kind} {us:.1f} us a publish (load '
                  f'{os.getloadavg()[0]:.1f})', flush=True)
    node.destroy_node()
    rclpy.shutdown()
    m, b = statistics.median(got['message']), statistics.median(got['bytes'])
    print(f'median: message path {m:.1f} us, pre-serialized {b:.1f} us; ratio bytes / message '
          f'{b / m:.2f}')


if __name__ == '__main__':
    main()
