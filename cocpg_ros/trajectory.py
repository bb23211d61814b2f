"""
The controller-ready outputs of cocpg_node: the preview ``~/trajectory`` and the lean mode.

``~/trajectory`` (trajectory_msgs/JointTrajectory, with ``trajectory.enabled``) carries, at
``trajectory.rate_hz``, what the 1 kHz reference will publish over the next
``trajectory.horizon_s`` seconds, one point every ``trajectory.step_s``: positions (rad),
velocities (rad/s) and accelerations (rad/s^2), ``header.stamp`` the instant of the first
point (the sample just published), ``time_from_start`` counted from it, ``joint_names``
those of ``~/reference``.  The points are the reference's own future samples as far as the
node knows (cocpg_core/lookahead.py): ramps and cross-fades in flight, the sync's steering
as it stands, the limiter, a fault.  Any command to the reference (a parameter, the sync's
steering, enable, reset, perturb, a start) makes the next preview fork again from the
reference as it is, so a later preview supersedes an earlier one.

With ``publish_reference: false`` (lean) neither ``~/reference`` nor ``~/phase`` is
published: the sample thread wakes once per preview message, moves the reference on by the
samples of that interval in one batch (each computed once: the reference takes over the
look-ahead's state) and publishes the preview and, with ``publish_forward_command``, the
last sample on ``~/commands``.  The reference, the limiter, the fault hold and every
transition (the blend to standing of a stop) are the same; commands are taken after every
batch, also within a catch-up, so a stop starts within one message interval.

The message goes out pre-serialized (cocpg_ros/packed.py), the points' numbers rewritten in
place.
"""

import math
from typing import List, Sequence

from cocpg_core.lookahead import accelerations, LookAhead
from cocpg_ros.packed import Packed


def check_config(rate_hz: int, traj_rate: int, horizon_s: float, step_s: float):
    """
    Return ``(every, step_ticks, points)`` for the preview; ValueError says what is wrong.

    ``every``: samples per message (``rate_hz / trajectory.rate_hz``, a whole number);
    ``step_ticks``: samples per point spacing (``trajectory.step_s * rate_hz``, a whole
    number); ``points``: points per message (the first at the message's instant, the last at
    ``horizon_s`` or the last step before it).
    """
    if rate_hz % traj_rate:
        raise ValueError(f'trajectory.rate_hz ({traj_rate}) must divide rate_hz ({rate_hz}): '
                         'a message every whole number of samples')
    step = step_s * rate_hz
    step_ticks = int(round(step))
    if step_ticks < 1 or abs(step - step_ticks) > 1e-6:
        raise ValueError(f'trajectory.step_s ({step_s:g} s) must be a whole number of '
                         f'samples of rate_hz ({rate_hz} Hz: multiples of {1.0 / rate_hz:g} s)')
    if horizon_s < step_s:
        raise ValueError(f'trajectory.horizon_s ({horizon_s:g} s) must be at least '
                         f'trajectory.step_s ({step_s:g} s)')
    points = int(math.floor(horizon_s / step_s + 1e-9)) + 1
    return rate_hz // traj_rate, step_ticks, points


def packed_trajectory(joint_names: Sequence[str], points: int, step_s: float) -> Packed:
    """Return a :class:`Packed` JointTrajectory: stamp, and per point p{i}, v{i}, a{i}."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    msg = JointTrajectory()
    msg.joint_names = list(joint_names)
    n = len(joint_names)
    msg.points = []
    for i in range(points):
        ns = int(round(i * step_s * 1e9))
        msg.points.append(JointTrajectoryPoint(time_from_start=Duration(
            sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))
    runs = []
    for i in range(points):
        for field, key in (('positions', 'p'), ('velocities', 'v'), ('accelerations', 'a')):
            runs.append((f'{key}{i}', _setter(i, field), n))
    return Packed(msg, runs, stamp=lambda m: m.header.stamp)


def _setter(i: int, field: str):
    def put(m, values):
        setattr(m.points[i], field, values)
    return put


def from_node(node, ref, handoff, qos) -> 'Preview':
    """Return the :class:`Preview` of ``node``'s parameters (ValueError: what is wrong)."""
    def value(name):
        return node.get_parameter(name).value
    return Preview(node, ref, handoff, list(value('joint_names')), int(value('rate_hz')),
                   int(value('trajectory.rate_hz')), float(value('trajectory.horizon_s')),
                   float(value('trajectory.step_s')), bool(value('trajectory.enabled')),
                   not bool(value('publish_reference')), qos)


class Preview:
    """
    The preview and the lean batches of one node's reference (the sample thread's).

    Parameters
    ----------
    node : rclpy Node
        Creates ``~/trajectory`` when ``enabled``.
    ref : Reference
        The node's reference (owned by the sample thread).
    handoff : Handoff
        The node's commands: each one that may change the reference makes the look-ahead
        fork again (``Handoff.changes``; read-only ones are in ``Handoff.read_only``).
    rate_hz : int
        The reference's sample rate.
    traj_rate, horizon_s, step_s : the trajectory parameters (checked: :func:`check_config`).
    enabled : bool
        Publish ``~/trajectory``.
    lean : bool
        ``publish_reference: false``: :meth:`batch` moves the reference on.

    """

    def __init__(self, node, ref, handoff, joint_names: List[str], rate_hz: int,
                 traj_rate: int, horizon_s: float, step_s: float, enabled: bool,
                 lean: bool, qos):
        self.every, self.step_ticks, self.points = check_config(rate_hz, traj_rate,
                                                                horizon_s, step_s)
        self.rate_hz = int(rate_hz)
        self.message_rate_hz = int(traj_rate)
        self.dt = 1.0 / rate_hz
        self.enabled = bool(enabled)
        self.lean = bool(lean)
        self.ref = ref
        self._handoff = handoff
        self._changes_seen = handoff.changes
        self.look = LookAhead(ref, snapshot_every=self.every if self.lean else 0)
        self.published = 0
        self._count = 0
        self._pub = None
        self._packed = None
        if self.enabled:
            from trajectory_msgs.msg import JointTrajectory
            self._pub = node.create_publisher(JointTrajectory, '~/trajectory', qos)
            self._packed = packed_trajectory(joint_names, self.points, step_s)

    @property
    def horizon_ticks(self) -> int:
        """Return the samples the preview reaches beyond its first point."""
        return (self.points - 1) * self.step_ticks

    def invalidate(self) -> None:
        """Fork again: the reference was changed outside the hand-off (a start)."""
        self.look.invalidate()

    def _check_changes(self) -> None:
        changes = self._handoff.changes
        if changes != self._changes_seen:
            self._changes_seen = changes
            self.look.invalidate()

    def after_sample(self, stamp_ns: int, position, velocity) -> None:
        """Follow the sample the node just published (``publish_reference``); preview if due."""
        self._check_changes()
        self.look.observe(position, velocity)
        self._count += 1
        if self._count >= self.every:
            self._count = 0
            self.publish(stamp_ns)

    def batch(self, stamp_ns: int):
        """Lean: move the reference on by one message interval; return its samples."""
        self._check_changes()
        samples = self.look.advance(self.every)
        if self.enabled:
            self.publish(stamp_ns)
        return samples

    def points_now(self):
        """Return the preview's points: ``[(position, velocity, acceleration), ...]``."""
        look, step, dt = self.look, self.step_ticks, self.dt
        # seq[k + 1] is the sample k after the last one (k = 0: the last one itself), seq[k]
        # the one before it: the central difference of each point needs both neighbours.
        current = look.current
        seq = [look.before_current() or current, current] + look.window(self.horizon_ticks + 1)
        lim = self.ref.limits
        out = []
        for i in range(self.points):
            k = i * step
            at = seq[k + 1]
            out.append((at.position, at.velocity,
                        accelerations(seq[k], at, seq[k + 2], dt, lim)))
        return out

    def publish(self, stamp_ns: int) -> None:
        """Publish the preview whose first point is the sample stamped ``stamp_ns``."""
        if self._pub is None or self.look.current is None:
            return
        values = []  # p, v, a of each point: the order of packed_trajectory's runs
        for point in self.points_now():
            values.extend(point)
        self._pub.publish(self._packed.pack_runs(stamp_ns, values))
        self.published += 1
