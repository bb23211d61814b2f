"""
The node side of the sync with the wearer (cocpg_core/sync/): parameters, topics, locking.

With ``sync.enabled`` the node subscribes to the measured joint states (``/daq/joint_states``,
remappable) and feeds the driving hip (``sync.joint``) and, with ``sync.both_hips``, the other
hip to a :class:`~cocpg_core.sync.PhaseSync` on the executor thread.  The measurements are
taken in batches, every ``POLL_PERIOD_S``, not one callback each: at 1 kHz a callback per
message cost the node more than half a core (the executor's wake-up and dispatch and rclpy's
conversion of each message, docs/BENCHMARKS.md "The sync's cost"), for an estimator that
works on the measurements' own stamps and so loses nothing by reading them 20 ms later.  The
subscription belongs to a hidden helper node (``_<node name>_sync_reader``, for the default
name ``_cocpg_sync_reader``; never spun, the same
participant) so that no executor wakes for each message; the timer takes whatever arrived
(serialized; :class:`~cocpg_ros.packed.JointStateReader` reads stamp and positions).  A gait
event's steering goes to the reference as a command the sample thread
takes between two samples (cocpg_ros/handoff.py), and the sample thread hands its phase per
sample back through a bounded queue that the executor moves into the
:class:`~cocpg_core.sync.PhaseHistory` before it reads it: no lock between the two threads.
A 10 Hz timer detects dropouts and publishes ``~/sync`` (std_msgs/Float64MultiArray, laid
out as ``SYNC_FIELDS``); the diagnostics carry the same figures.  Disabling hands omega back
to the ``omega`` parameter through the reference's ramp.  With ``sync.backlog`` (s, default 3)
the subscription stays while the sync is off, untaken (no callback, no Python: the DDS
reader keeps the last messages), and enabling starts from the measurements of the last
``sync.backlog`` seconds, so that the wearer's last strides are known at once.
"""

from collections import deque
import math
from typing import Callable, Dict, List

from cocpg_core.sync import map_offset, merge, PhaseHistory, PhaseSync, STATES
from cocpg_ros.gait_io import JOINT_TOPIC
from cocpg_ros.measurement_gate import MeasurementGate
from cocpg_ros.node_config import sync_config
from cocpg_ros.node_params import names, NODE_PARAMS
from cocpg_ros.packed import JointStateReader
from cocpg_ros.ros_params import declare_table
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

PREFIX = 'sync.'
CHECK_PERIOD_S = 0.1  # dropout check and ~/sync publication
POLL_PERIOD_S = 0.02  # the measurements that arrived are taken this often (s)
READER_DEPTH = 4000  # measurements the subscription keeps (sync.backlog: 4 s at 1 kHz)
# The hidden node that holds the subscription: named after its node, so that two generator
# nodes in one namespace do not make two nodes of one name ('_cocpg_sync_reader' for 'cocpg').
READER_NAME = '_{}_sync_reader'
# ~/sync data, in this order.  Unknown values (no estimate yet) are -1 (frequency) or 0.
SYNC_FIELDS = ('omega_hz', 'frequency_estimate_hz', 'phase_error', 'event_stamp_s', 'state')


def _never_called(_msg) -> None:
    """Do nothing: the reader node is never spun (its messages are taken by a timer)."""


class SyncWiring:
    """The sync of one :class:`~cocpg_ros.cocpg_node.CocpgNode`."""

    # Declared by the node from its parameter table (cocpg_ros/node_params.py).
    NAMES = names(group='sync')
    DOUBLE_NAMES = names('double', group='sync')

    @staticmethod
    def declare(node) -> None:
        """Declare the ``sync.*`` parameters on ``node`` (the node does it from its table)."""
        declare_table(node, [p for p in NODE_PARAMS if p.group == 'sync'])

    @staticmethod
    def config_from(value: Callable, joint_names: List[str]) -> dict:
        """Validate the sync parameters (``value(name)`` gives each); raise ValueError."""
        return sync_config(value, joint_names)

    def __init__(self, node, commands, ref, cfg: dict):
        self.node = node
        self._commands = commands  # to the sample thread (a cocpg_ros.handoff.Handoff)
        self._ref = ref
        # The executor's own; fed from what the sample thread recorded (record()).
        self.history = PhaseHistory(ref.rate_hz)
        self._recorded = deque(maxlen=self.history.n)
        self._unapplied = 0.0  # re-phase posted to the sample thread, not yet applied there
        self.ps = PhaseSync(cfg['config'])
        self.enabled = False
        self.joint = cfg['joint']
        self.ps.event_phase = self._event_phase()
        self._sub = None
        self._reader = None  # the hidden node of the subscription (made when first needed)
        self._poll = None  # the timer that takes the measurements (while enabled)
        self._drop_before = None  # s: at the first take after enabling, older stamps go
        self._malformed = 0  # measurements that could not be read
        # (names, index of the driving hip or None, of the other hip or None, names listed)
        self._index = None
        # Measurements that do not fit (names against positions, the joint, the stamps)
        # are refused before the estimator sees them (cocpg_ros/measurement_gate.py).
        self._gate = MeasurementGate()
        self._qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = node.create_publisher(Float64MultiArray, '~/sync', self._qos)
        self._msg = Float64MultiArray()
        self._msg.layout.dim = [MultiArrayDimension(label=','.join(SYNC_FIELDS),
                                                    size=len(SYNC_FIELDS), stride=1)]
        self._warned = ''
        node.create_timer(CHECK_PERIOD_S, self._check)
        self.apply(cfg)

    # -- configuration -------------------------------------------------------------------

    def apply(self, cfg: dict) -> None:
        """Take validated parameters (executor thread); start or stop the sync."""
        self.ps.reconfigure(cfg['config'])
        if cfg['joint'] != self.joint:
            self.joint = cfg['joint']
            self.ps.event_phase = self._event_phase()
            self._index = None
            if self.enabled:
                self.ps.start()
        backlog = cfg['config'].backlog
        if cfg['enabled'] and not self.enabled:
            self.enabled = True
            self.ps.start()
            self._gate.restart(self._now())
            self._listen()
            # What the reader kept while the sync was off: the last sync.backlog s of it.
            self._drop_before = self._now() - backlog
            self._poll = self.node.create_timer(POLL_PERIOD_S, self._take_measurements)
            self.node.get_logger().info(f'sync on: following {self.joint} on '
                                        f'{self._sub.topic_name}')
        elif not cfg['enabled'] and self.enabled:
            self.enabled = False
            self.node.destroy_timer(self._poll)
            self._poll = None
            if not backlog:
                self._unlisten()
            self.ps.stop()
            self._commands.post(self._ref.release_omega)
            self._commands.post(self._ref.release_gate)
            self.node.get_logger().info('sync off: omega returns to its parameter')
        elif not self.enabled and bool(backlog) != (self._sub is not None):
            if backlog:
                self._listen()  # keep the last measurements for the next enable
            else:
                self._unlisten()

    def _listen(self) -> None:
        """Subscribe to the measurements, if not subscribed (nothing takes them yet)."""
        if self._sub is not None:
            return
        # The topic as the node resolves it (its remappings, node-specific ones included);
        # the reader takes no remappings of its own, so the name is not remapped twice.
        topic = self.node.resolve_topic_name(JOINT_TOPIC)
        if self._reader is None:
            self._reader = rclpy.create_node(
                READER_NAME.format(self.node.get_name()), namespace=self.node.get_namespace(),
                context=self.node.context,
                use_global_arguments=False, enable_rosout=False,
                start_parameter_services=False)
        # Best effort: it matches a reliable or a best-effort DAQ, and costs the node about
        # half of what a reliable reader did (no acknowledgements; 4-6 against 10 points of
        # a core at 1 kHz, docs/BENCHMARKS.md); the estimator takes a lost sample in its stride.
        qos = QoSProfile(depth=READER_DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT)
        self._sub = self._reader.create_subscription(JointState, topic, _never_called, qos,
                                                     raw=True)

    def _unlisten(self) -> None:
        if self._sub is not None:
            self._reader.destroy_subscription(self._sub)
            self._sub = None

    def close(self) -> None:
        """Destroy the reader node (the node's destroy_node)."""
        if self._poll is not None:
            self.node.destroy_timer(self._poll)
            self._poll = None
        self.enabled = False
        self._unlisten()
        if self._reader is not None:
            self._reader.destroy_node()
            self._reader = None

    def _event_phase(self) -> float:
        # The right hip's maximum is the generator's phase 0, the left one's phase 0.5.
        return 0.0 if self.joint == self.node.joint_names_param()[0] else 0.5

    # -- the generator's phase, from the sample thread ------------------------------------

    def record(self, stamp: float, phase: float, omega: float) -> None:
        """Keep a published sample's stamp (s), phase and omega (Hz) (the sample thread)."""
        self._recorded.append((stamp, phase, omega))

    def _take_history(self) -> None:
        """Move what the sample thread recorded into the history (the executor thread)."""
        recorded, history = self._recorded, self.history
        while recorded:
            item = recorded.popleft()
            if len(item) == 2:  # a re-phase was applied here (_rephase)
                self._unapplied -= item[1]
            elif self._unapplied:
                history.record(item[0], (item[1] + self._unapplied) % 1.0, item[2])
            else:
                history.record(*item)

    # -- measurements --------------------------------------------------------------------

    def _now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def _values(self, raw: bytes, now: float):
        """
        Return (stamp, driving hip, other hip or None, knees or None, why refused).

        ``why`` is '' for a measurement the sync may take, else the reason it is refused
        (its names against its positions, the joint; cocpg_ros/measurement_gate.py).
        """
        stamp, names, pos = JointStateReader.read(raw)
        idx = self._index
        if idx is None or idx[0] != names:
            joints = self.node.joint_names_param()
            right = self.joint == joints[0]
            order = (self.joint, joints[1] if right else joints[0],
                     joints[2] if right else joints[3], joints[3] if right else joints[2])
            listed = JointStateReader.read(raw, decode_names=True)[1]
            idx = self._index = (names, listed) + tuple(
                listed.index(j) if j in listed else None for j in order)
        missing = '' if idx[2] is not None else (
            f'no joint {self.joint!r} (sync.joint) among the names {list(idx[1])[:8]}')
        why = self._gate.shape(len(idx[1]), len(pos), missing, now)
        if why:
            return stamp, math.nan, None, None, why
        got = [pos[i] if i is not None else None for i in idx[2:]]
        knees = None if got[2] is None or got[3] is None else (got[2], got[3])
        return stamp, got[0], got[1], knees, ''

    def _take_measurements(self) -> None:
        """Take every measurement that arrived since the last call (the poll timer)."""
        sub = self._sub
        if sub is None or not self.enabled:
            return
        now = self._now()
        take = sub.handle.take_message
        drop, self._drop_before = self._drop_before, None
        if drop is not None:
            # Nor older than the generator's phase history holds (a first take late after
            # enabling, or a generator that was not publishing then): 0.1 s of margin.
            self._take_history()
            oldest = self.history.oldest()
            drop = max(drop, oldest + 0.1) if oldest is not None else math.inf
        while True:
            got = take(JointState, True)
            if got is None:
                break
            try:
                stamp, value, other, knees, why = self._values(got[0], now)
            except ValueError as e:
                self._malformed += 1
                if self._malformed <= 3:
                    self.node.get_logger().warning(f'sync: a measurement on '
                                                   f'{sub.topic_name} could not be read: {e}')
                stamp, value, other, knees, why = math.nan, math.nan, None, None, ''
            if drop is not None and stamp < drop:
                continue  # kept while the sync was off, older than sync.backlog
            if why or (math.isfinite(stamp) and self._gate.check(stamp, now)):
                continue  # refused: the sync runs free as on a dropout (diagnostics say why)
            self._on_measurement(stamp, value, other, now, knees)
        self._post_gait_gate()

    def _post_gait_gate(self) -> None:
        """Hand the wearer's activity to the reference's gait gate (the sample thread)."""
        ps = self.ps
        ps.check_free_run(self._now())
        walking, swing, pose = ps.gate()
        self._commands.post(self._ref.set_gate, walking, swing, pose,
                            1.0 / ps.f_hat if ps.f_hat else None)

    def _on_measurement(self, stamp: float, value: float, other, now: float,
                        knees=None) -> None:
        ps = self.ps
        steer, events = ps.measure(stamp, value, now, self._ref.omega, other, knees)
        if steer is None and not events:
            return
        self._take_history()
        if events:
            # (Reference.hip_event_phase reads the map's coefficients, which the sample
            # thread replaces whole, never mutates, and writes only its own cache.)
            ps.map_offset = map_offset(self._ref, ps.event_phase)
        for ev in events:
            steer = merge(steer, ps.event(ev, self.history))
        if steer is not None:
            self._steer(steer)
        if events:
            self._publish()

    def _steer(self, steer) -> None:
        c = self.ps.config
        if steer.shift:
            # The sync has shifted its history already; what the sample thread records
            # until it has re-phased runs on the old phase: shifted as it is taken.
            self._unapplied += steer.shift
            self._commands.post(self._rephase, steer.shift)
        self._commands.post(self._ref.steer_omega, steer.base, steer.debt, c.omega_min,
                            c.omega_max, c.max_omega_rate, steer.max_offset)

    def _rephase(self, shift: float) -> None:
        """Cross-fade the gait by ``shift`` strides (the sample thread, between samples)."""
        self._ref.rephase(shift)  # (refused while a fault holds the output: then no shift)
        self._recorded.append(('shifted', shift))  # records after this: the new phase

    def _check(self) -> None:
        self._take_history()  # (at 10 Hz at least: the ring never overflows)
        if not self.enabled:
            return
        steer = self.ps.check(self._now(), self._ref.omega)
        if steer is not None:
            self._steer(steer)
        # Logged once a fault (its reason), not again as the omega in its text moves.
        warning = self.warning()
        key = (self.ps.reason + self.ps.lost_reason, self._gate.reason) if warning else ''
        if warning and key != self._warned:
            self.node.get_logger().warning(warning)
        self._warned = key
        self._publish()

    # -- reporting -----------------------------------------------------------------------

    def _publish(self) -> None:
        ps = self.ps
        ev = ps.last_event
        self._msg.data = [float(self._ref.omega), float(ps.f_hat or -1.0),
                          float(ps.phase_error or 0.0), float(ev.time if ev else 0.0),
                          float(STATES.index(ps.report))]
        self._pub.publish(self._msg)

    def warning(self) -> str:
        """Return the sync's warning for the diagnostics ('' when none)."""
        if not self.enabled:
            return ''
        parts = []
        if self.ps.state == 'free':
            if self.ps.lost_reason:
                parts.append(f'sync at rest: {self.ps.lost_reason}')
            else:
                parts.append(f'sync running free at {self._ref.omega:.3f} Hz: {self.ps.reason}')
        refused = self._gate.warning(self._now())
        if refused:
            parts.append(f'sync: {refused}')
        return '; '.join(parts)

    def diagnostics(self) -> Dict[str, str]:
        """Return the sync's diagnostics key/values."""
        ps = self.ps
        out = {'sync_enabled': str(self.enabled), 'sync_state': ps.report,
               'sync_activity': ps.activity.state,
               'sync_gait_gain': f'{self._ref.gate.g:.3f}' if self._ref.gate.active else '-',
               'sync_rest_pose': ps.config.rest_pose, 'sync_starts': str(ps.activity.starts),
               'sync_stops': str(ps.activity.stops),
               'sync_joint': self.joint, 'sync_both_hips': str(ps.config.both_hips),
               'sync_frequency_estimate_hz': f'{ps.f_hat:.4f}' if ps.f_hat else '-',
               'sync_phase_error': f'{ps.phase_error:+.4f}' if ps.phase_error is not None
               else '-', 'sync_reason': ps.reason or '-'}
        out.update({f'sync_{k}': str(v) for k, v in ps.counters.items()})
        out.update(self._gate.diagnostics())
        return out
