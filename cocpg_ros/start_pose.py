"""
Where the reference starts: the standing pose, or the wearer's measured pose.

``start_pose: measured`` subscribes to the measured joint states (``/daq/joint_states``, the
topic the sync reads, remappable the same way) while the node does not publish, and keeps
the latest sample of the four joints (by ``joint_names``).  A start takes that pose only if
it is recent (``MAX_AGE_S``), finite, complete and inside the position limits in force;
otherwise :meth:`StartPose.pose` says why and the node waits (``cocpg_node``) or refuses to
activate (``cocpg_lifecycle_node``).  The subscription is dropped while the node publishes,
so the 1 kHz measurements cost nothing then.
"""

import math
import threading
import time
from typing import List, Optional, Sequence, Tuple

from cocpg_core.limits import Limits
from cocpg_ros.gait_io import JOINT_TOPIC
from cocpg_ros.node_params import START_POSES  # noqa: F401 (one definition, there)
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

# A measurement older than this (s, wall time since it arrived) is not the wearer's pose now.
MAX_AGE_S = 0.5
DEG = math.pi / 180.0


class StartPose:
    """The start pose of one node: ``mode`` 'standing' or 'measured'."""

    def __init__(self, node, joint_names: Sequence[str], mode: str):
        if mode not in START_POSES:
            raise ValueError(f'start_pose must be one of {", ".join(START_POSES)}, got '
                             f'{mode!r}')
        self.node = node
        self.mode = mode
        self.joint_names = list(joint_names)
        self._lock = threading.Lock()
        self._latest: Optional[Tuple[float, int, Tuple[float, ...]]] = None
        self._problem = ''  # why the last message gave no pose ('' if it did)
        self._index = None  # (names, indices) of the four joints in the measured messages
        self._sub = None
        self.messages = 0
        self.interval_ns = 0  # between the last two measurements' stamps
        self._last_stamp = None
        self.kind = ''  # what kept the last start from happening: problem, none, old, outside

    @property
    def measured(self) -> bool:
        """Return True for ``start_pose: measured``."""
        return self.mode == 'measured'

    def listen(self, on: bool) -> None:
        """Subscribe to the measurements (``on``) or drop the subscription; executor thread."""
        if not self.measured:
            return
        if on and self._sub is None:
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
            self._sub = self.node.create_subscription(JointState, JOINT_TOPIC,
                                                      self._on_measurement, qos)
        elif not on and self._sub is not None:
            self.node.destroy_subscription(self._sub)
            self._sub = None
            with self._lock:
                self._latest = None

    @property
    def topic(self) -> str:
        """Return the (remapped) measurement topic."""
        return self._sub.topic_name if self._sub is not None else JOINT_TOPIC

    def _on_measurement(self, msg) -> None:
        self.messages += 1
        names = msg.name
        idx = self._index
        if idx is None or idx[0] != names:
            try:
                idx = self._index = (list(names), [list(names).index(j)
                                                   for j in self.joint_names])
            except ValueError:
                missing = [j for j in self.joint_names if j not in names]
                self._problem = (f'the measured joint states on {self.topic} lack '
                                 f'{", ".join(missing)} (they name {list(names)})')
                return
        try:
            pose = tuple(float(msg.position[i]) for i in idx[1])
        except IndexError:
            self._problem = (f'a measured joint state on {self.topic} has '
                             f'{len(msg.position)} positions for {len(names)} names')
            return
        if not all(math.isfinite(p) for p in pose):
            self._problem = f'the measured pose on {self.topic} is not finite: {pose}'
            return
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self._last_stamp is not None and stamp > self._last_stamp:
            self.interval_ns = stamp - self._last_stamp
        self._last_stamp = stamp
        with self._lock:
            self._latest = (time.monotonic(), stamp, pose)
            self._problem = ''

    def pose(self, limits: Limits) -> Tuple[Optional[List[float]], str, int]:
        """
        Return ``(pose rad, '', stamp ns)`` to start from, or ``(None, why not, 0)``.

        'standing' gives ``(None, '', 0)``: the reference's own standing pose.  :attr:`kind`
        names the kind of the reason ('' when there is none).
        """
        self.kind = ''
        if not self.measured:
            return None, '', 0
        with self._lock:
            latest, problem = self._latest, self._problem
        if problem:
            self.kind = 'problem'
            return None, f'start_pose measured: {problem}', 0
        if latest is None:
            self.kind = 'none'
            return None, (f'start_pose measured: no measured joint state on {self.topic} '
                          f'yet'), 0
        age = time.monotonic() - latest[0]
        if age > MAX_AGE_S:
            self.kind = 'old'
            return None, (f'start_pose measured: the last measured joint state on '
                          f'{self.topic} is {age:.1f} s old (more than {MAX_AGE_S:g} s)'), 0
        pose = latest[2]
        for j, name in enumerate(self.joint_names):
            if not limits.lower[j] <= pose[j] <= limits.upper[j]:
                self.kind = 'outside'
                return None, (f'start_pose measured: {name} is at {pose[j] / DEG:.2f} deg, '
                              f'outside its position_limits {limits.lower[j] / DEG:.2f}..'
                              f'{limits.upper[j] / DEG:.2f} deg'), 0
        return list(pose), '', latest[1]
