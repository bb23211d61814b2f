"""
preview_follower: an example controller that consumes ``~/trajectory`` at a rate of its own.

``ros2 run cocpg_ros preview_follower [--ros-args -p rate_hz:=500.0 -p max_age_s:=0.05
-r trajectory:=/cocpg/trajectory]``

What a lab's own control loop does with the preview (docs/NODE.md, "With ros2_control"):
it keeps the newest ``trajectory_msgs/JointTrajectory`` it received and, at each tick of its
own timer (``rate_hz``, default 500), evaluates it at the current time: between the two
points around that time, the quintic Hermite polynomial through their positions,
velocities and accelerations (what joint_trajectory_controller's spline does).  A newer
message replaces the older one as soon as it arrives (the newest preview supersedes).  It
publishes the result on ``~/command`` (sensor_msgs/JointState: position rad, velocity rad/s,
``header.stamp`` the time evaluated) where a motor driver would take it.  Before the first
message, once the newest message no longer covers the time, and once it is older than
``max_age_s`` (default 0.05 s: five messages missed), it publishes nothing: holding the last
command is the driver's business.  The age bound matters when the generator stalls: its
reference then resumes from the state it held (docs/NODE.md, "Timing"), and a follower that
ran on along the old preview for its whole horizon would be that far ahead of it.
"""

import sys
from typing import List, Optional, Sequence, Tuple

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

NODE_NAME = 'preview_follower'


def hermite5(p0, v0, a0, p1, v1, a1, h: float, s: float) -> Tuple[float, float]:
    """
    Return (position, velocity) at ``s`` in [0, h] of the quintic through both end states.

    The polynomial of degree 5 with the given position, velocity and acceleration at 0 and
    at ``h``.
    """
    u = s / h
    u2, u3 = u * u, u * u * u
    u4, u5 = u3 * u, u3 * u2
    h00 = 1 - 10 * u3 + 15 * u4 - 6 * u5
    h10 = u - 6 * u3 + 8 * u4 - 3 * u5
    h20 = 0.5 * (u2 - 3 * u3 + 3 * u4 - u5)
    h01 = 10 * u3 - 15 * u4 + 6 * u5
    h11 = -4 * u3 + 7 * u4 - 3 * u5
    h21 = 0.5 * (u3 - 2 * u4 + u5)
    d00 = (-30 * u2 + 60 * u3 - 30 * u4) / h
    d10 = 1 - 18 * u2 + 32 * u3 - 15 * u4
    d20 = 0.5 * (2 * u - 9 * u2 + 12 * u3 - 5 * u4)
    d01 = (30 * u2 - 60 * u3 + 30 * u4) / h
    d11 = -12 * u2 + 28 * u3 - 15 * u4
    d21 = 0.5 * (3 * u2 - 8 * u3 + 5 * u4)
    pos = h00 * p0 + h10 * h * v0 + h20 * h * h * a0 + h01 * p1 + h11 * h * v1 + h21 * h * h * a1
    vel = d00 * p0 + d10 * v0 + d20 * h * a0 + d01 * p1 + d11 * v1 + d21 * h * a1
    return pos, vel


class Preview:
    """One JointTrajectory as arrays: its start (ns), point times (s) and states."""

    def __init__(self, msg: JointTrajectory):
        self.names = list(msg.joint_names)
        self.start_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.times = [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
                      for p in msg.points]
        self.points = [(list(p.positions), list(p.velocities), list(p.accelerations))
                       for p in msg.points]

    def sample(self, t_ns: int) -> Optional[Tuple[List[float], List[float]]]:
        """Return (positions, velocities) at ``t_ns``, or None outside the preview."""
        s = (t_ns - self.start_ns) * 1e-9
        times = self.times
        if len(times) < 2 or s < times[0] or s > times[-1]:
            return None
        i = 0
        while i + 2 < len(times) and times[i + 1] <= s:
            i += 1
        h = times[i + 1] - times[i]
        (p0, v0, a0), (p1, v1, a1) = self.points[i], self.points[i + 1]
        pos, vel = [], []
        for j in range(len(p0)):
            acc0 = a0[j] if a0 else 0.0
            acc1 = a1[j] if a1 else 0.0
            p, v = hermite5(p0[j], v0[j], acc0, p1[j], v1[j], acc1, h, s - times[i])
            pos.append(p)
            vel.append(v)
        return pos, vel


class PreviewFollower(Node):
    """Follow the newest preview at ``rate_hz``; publish ``~/command``."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        rate = self.declare_parameter('rate_hz', 500.0).value
        if not 1.0 <= float(rate) <= 2000.0:
            raise ValueError(f'rate_hz must be 1 to 2000 Hz, got {rate}')
        max_age = self.declare_parameter('max_age_s', 0.05).value
        if not 0.0 < float(max_age) <= 10.0:
            raise ValueError(f'max_age_s must be in (0, 10] s, got {max_age}')
        self._max_age_ns = int(float(max_age) * 1e9)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._preview: Optional[Preview] = None
        self.received = 0
        self.published = 0
        self.create_subscription(JointTrajectory, 'trajectory', self._on_preview, qos)
        self._pub = self.create_publisher(JointState, '~/command', qos)
        self.create_timer(1.0 / float(rate), self._tick)

    def _on_preview(self, msg: JointTrajectory) -> None:
        self._preview = Preview(msg)  # the newest supersedes
        self.received += 1

    def _tick(self) -> None:
        pv = self._preview
        if pv is None:
            return
        t_ns = self.get_clock().now().nanoseconds
        if t_ns - pv.start_ns > self._max_age_ns:
            return
        got = pv.sample(t_ns)
        if got is None:
            return
        out = JointState()
        out.header.stamp.sec, out.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        out.name = pv.names
        out.position, out.velocity = got
        self._pub.publish(out)
        self.published += 1


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run the follower until Ctrl-C."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    rclpy.init(args=args)
    try:
        node = PreviewFollower()
    except ValueError as e:
        print(f'error: preview_follower: {e}', file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
