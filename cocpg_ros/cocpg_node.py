"""
cocpg_node: fixed-rate JointState references from the COCPG, retuned live.

``ros2 run cocpg_ros cocpg_node --ros-args --params-file config/cocpg.yaml``

Interface (docs/NODE.md):
  publishes ``~/reference`` (sensor_msgs/JointState, rad, rad/s), ``~/phase``
  (std_msgs/Float64), ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, 1 Hz),
  ``~/sync`` (std_msgs/Float64MultiArray) and, with ``publish_forward_command``,
  ``~/commands`` (std_msgs/Float64MultiArray); with ``sync.enabled`` subscribes to
  ``/daq/joint_states`` (sensor_msgs/JointState; cocpg_ros/sync_wiring.py);
  services ``~/reset_phase``, ``~/perturb`` (std_srvs/Trigger), ``~/enable``
  (std_srvs/SetBool).

The samples are computed by a thread that sleeps to absolute deadlines; which samples are
due is decided by the node's clock (ROS time, so ``use_sim_time`` works): sample k stands
for ``t0 + k / rate_hz`` and carries that stamp, and a late wake-up publishes every sample
that fell due, so model time never drifts from the clock.  That thread owns the reference:
the executor hands it commands (parameter changes, services, the sync's steering) through a
queue it takes between samples, never a lock (cocpg_ros/handoff.py).  The node starts the
thread at its first spin, so ``rclpy.spin(CocpgNode())`` and any executor (composition)
work as ``cocpg_node`` (run_node) does.
"""

from concurrent.futures import ProcessPoolExecutor
import math
import multiprocessing
import os
import sys
import time
from typing import List, Optional

from cocpg_core.cycle import compute_locked_cycle, is_cached, locked_cycle, store_locked_cycle
from cocpg_core.errors import CocpgError
from cocpg_core.limits import widenings
from cocpg_core.params import CocpgParams, PARAM_SPECS, SHAPE_NAMES
from cocpg_core.reference import (DEFAULT_LIMITS, DEFAULT_STANDING_POSE, JOINTS,  # noqa: F401
                                  Limits, Reference)
from cocpg_ros import packed, trajectory
from cocpg_ros.fixed_rate import FixedRateLoop, GIL_SWITCH_INTERVAL_S, run_node
from cocpg_ros.handoff import Handoff, HandoffTimeout
from cocpg_ros.map_config import node_map_config
from cocpg_ros.node_params import (check_array, MAX_PULSE, names, NODE_NAME,  # noqa: F401
                                   NODE_PARAMS, ordered, PARAMS)
from cocpg_ros.ros_params import declare_table, guard_parameter_services
from cocpg_ros.start_pose import START_POSES, StartPose
from cocpg_ros.sync_wiring import SyncWiring
from cocpg_ros.worker import init_worker, stop_pool, stop_signals_blocked
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_parameters, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

WORKER_NICENESS = 10  # the calibration worker yields the CPU to the sample thread
# Kept for code that imported them from here (the table is cocpg_ros/node_params.py).
DOUBLE_ARRAYS = {n: (PARAMS[n].text, PARAMS[n].declared_default)
                 for n in ordered('double_array') if PARAMS[n].group == 'node'}
DEG = math.pi / 180.0
# The blend to standing on SIGINT/SIGTERM (begin_shutdown): at most this long (s), well
# inside the 5 s after which ros2 launch escalates to SIGTERM; over once the output is
# within SHUTDOWN_REST_POSE (rad) of the standing pose and slower than SHUTDOWN_REST_SPEED
# (rad/s), on every joint.
SHUTDOWN_BLEND_MAX_S = 2.0
SHUTDOWN_REST_POSE = 1e-5
SHUTDOWN_REST_SPEED = 1e-3


# The output map's parameters and the knobs on it: cocpg_ros/map_config.py.
MAP_NAMES = names(group='map')


# start_pose and allow_widening_limits are rows of the table; both read-only:
# they decide what may happen live, so nothing live may change them.
LIMIT_NAMES = ('position_limits', 'max_velocity', 'max_acceleration')
START_ALIGN_S = 0.5  # s: how long a start may wait for the latest measurement to arrive
START_SLACK_NS = 100_000  # ns: stamp jitter allowed in that wait
STANDING_TOLERANCE = 1e-9  # rad: the output is at the standing pose (and 1e-6 rad/s: still)
SHUTDOWN_POLL_S = 0.1  # longest wait of shutdown_done() for the sample thread's answer (s)


class ConfigError(CocpgError, ValueError):
    """A parameter value the node cannot start with; the message names it."""


def _as_doubles(param: Parameter) -> Parameter:
    """Turn a whole number sent to a double parameter into a double (ros2 param set x 2)."""
    if param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    if param.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in param.value])
    return param


class CocpgNode(Node):
    """The COCPG generator node; ``**kwargs`` go to ``rclpy.node.Node``."""

    # A managed (lifecycle) node publishes only while active (cocpg_ros/lifecycle_node.py).
    MANAGED = False

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._double_names = names('double')
        self._array_names = names('double_array')
        self._accept_integer_overrides()
        self._declare()
        self._check_overrides()
        cfg = self._config_from({})
        self.rate_hz = int(self.get_parameter('rate_hz').value)
        self.joint_names = list(self.get_parameter('joint_names').value)
        # The sample thread owns the reference; the executor hands it commands
        # (cocpg_ros/handoff.py), run directly while the thread does not run.
        self._sampler = None
        self._commands = Handoff(self._loop_running, on_error=self._command_failed)
        self._ref = Reference(cfg['params'], self.rate_hz, cfg['transition_time'],
                              cfg['limits'], cfg['standing_pose'],
                              enabled=bool(self.get_parameter('start_enabled').value),
                              output_map=cfg['output_map'])
        self._perturbation = cfg['perturbation']
        self._pending = None
        # The configuration accepted last (executor thread): what checks that span
        # parameters compare with, whether or not the sample thread has applied it yet.
        self._accepted = cfg
        self._sync = SyncWiring(self, self._commands, self._ref, cfg['sync'])
        # Publishing: samples go out only while _publishing; a node that wants to
        # publish (not managed, or active) and has no start pose yet waits for one.
        self._start = StartPose(self, self.joint_names, cfg['start_pose'])
        self._walk_on_start = bool(self.get_parameter('start_enabled').value)
        self._want_publishing = not self.MANAGED
        self._publishing = self._want_publishing and not self._start.measured
        self._start_problem = ''  # why a start is not possible (ERROR on /diagnostics)
        self._start_kinds_logged = set()
        self._align_since = None  # when a usable measured pose was first seen (monotonic s)
        self._start.listen(self._want_publishing and not self._publishing)
        self.add_pre_set_parameters_callback(self._pre_set)
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._post_set)

        # Reliable, depth 10: a controller or recorder should not lose samples it can take;
        # keep-last bounds the queue if it cannot.
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        # The preview ~/trajectory and the lean mode (cocpg_ros/trajectory.py).
        try:
            self._preview = trajectory.from_node(self, self._ref, self._commands, qos)
        except ValueError as e:
            raise ConfigError(str(e)) from None
        lean = self._preview.lean
        self._pub_ref = self._pub_phase = None
        if not lean:
            self._pub_ref = self.create_publisher(JointState, '~/reference', qos)
            self._pub_phase = self.create_publisher(Float64, '~/phase', qos)
        self._pub_cmd = None
        if self.get_parameter('publish_forward_command').value:
            self._pub_cmd = self.create_publisher(Float64MultiArray, '~/commands', qos)
        # Diagnostics: the standard topic, depth 10 (about 1 Hz).
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # Queue as deep as the parameter services': with the default (keep last 10) a burst
        # of calls while the executor is busy loses calls silently (no answer at all).
        self.create_service(Trigger, '~/reset_phase', self._srv_reset_phase,
                            qos_profile=qos_profile_parameters)
        self.create_service(Trigger, '~/perturb', self._srv_perturb,
                            qos_profile=qos_profile_parameters)
        self.create_service(SetBool, '~/enable', self._srv_enable,
                            qos_profile=qos_profile_parameters)

        # Published as pre-serialized bytes (cocpg_ros/packed.py, about half the Python cost
        # of a publish): exact CDR templates whose stamp and numbers each sample rewrites.
        self._packed = (packed.joint_state(self.joint_names), packed.float64(),
                        packed.float64_array(len(self.joint_names)))
        # The sample loop (its statistics are read by the diagnostics timer); it takes the
        # executor's commands after each wake-up's samples.
        # Lean: it wakes once per preview message and moves the reference on in a batch;
        # it takes the commands after every batch, so that a stop never waits for a catch-up.
        # Snapshots and checks do not change the reference: the preview need not fork again.
        self._commands.read_only.update((self._ref.status, self._at_rest, self._standing_now))
        self._sampler = FixedRateLoop(self, self._preview.message_rate_hz if lean else
                                      self.rate_hz,
                                      self._publish_batch if lean else self._publish_sample,
                                      'cocpg_loop',
                                      int(self.get_parameter('realtime_priority').value),
                                      between=self._commands.drain, between_each=lean)
        self._limit_events_seen = 0  # limit events at the last diagnostics
        self._fault_logged = False
        self._pool = None
        self._stopping = False  # set by begin_shutdown: walking is refused from then on
        self.create_timer(1.0, self._publish_diagnostics)
        guard_parameter_services(self)
        # The first spin starts the sample loop (rclpy.spin(node), an executor the node was
        # added to); run_node starts it before spinning, and then this does nothing.
        self._autostart = self.create_timer(0.001, self._start_on_spin)

    # -- parameters ------------------------------------------------------------------------

    def _accept_integer_overrides(self):
        # rclpy rejects a whole number given for a double parameter at declaration ("expected
        # DOUBLE got INTEGER"); a params file with "omega: 1" deserves better.  The overrides
        # live in Node._parameter_overrides (rclpy 7, Jazzy).
        overrides = getattr(self, '_parameter_overrides', None)
        if isinstance(overrides, dict):
            for name in list(overrides):
                if name in self._double_names | self._array_names:
                    overrides[name] = _as_doubles(overrides[name])

    def _declare(self):
        # Every parameter, with its descriptor, from the one table (cocpg_ros/node_params.py).
        declare_table(self, NODE_PARAMS)

    def _check_overrides(self):
        overrides = getattr(self, '_parameter_overrides', {}) or {}
        unknown = sorted(n for n in overrides if not self.has_parameter(n)
                         and not n.startswith('qos_overrides.'))
        if unknown:
            raise ConfigError(f'unknown parameter(s) for node {NODE_NAME!r}: '
                              f'{", ".join(unknown)}; known: '
                              f'{", ".join(sorted(self._parameters))}')
        names = self.get_parameter('joint_names').value
        if len(names) != 4 or len(set(names)) != 4 or not all(names):
            raise ConfigError(f'joint_names needs 4 distinct non-empty names, got {names!r}')

    def _config_from(self, changes: dict) -> dict:
        """Validate the parameters with ``changes`` applied; return what the node uses."""
        def value(name):
            return changes[name] if name in changes else self.get_parameter(name).value

        try:
            params = CocpgParams(**{s.name: value(s.name) for s in PARAM_SPECS})
        except ValueError as e:
            raise ConfigError(str(e)) from None
        try:
            arrays = {name: check_array(name, value(name))
                      for name in ordered('double_array')}
        except ValueError as e:
            raise ConfigError(str(e)) from None
        pl = arrays['position_limits']
        try:
            limits = Limits(lower=tuple(pl[0::2]), upper=tuple(pl[1::2]),
                            max_velocity=tuple(arrays['max_velocity']),
                            max_acceleration=tuple(arrays['max_acceleration']))
        except ValueError as e:
            raise ConfigError(str(e)) from None
        for j, joint in enumerate(JOINTS):
            pose = arrays['standing_pose'][j] * DEG
            if not limits.lower[j] <= pose <= limits.upper[j]:
                raise ConfigError(f'standing_pose of {joint} ({arrays["standing_pose"][j]:g} '
                                  f'deg) is outside its position_limits')
        try:
            self._calibrate(params.shape)
        except RuntimeError as e:
            raise ConfigError(f'shape {dict(zip(SHAPE_NAMES, params.shape))} gives no '
                              f'locked gait: {e}') from None
        try:
            sync = SyncWiring.config_from(value, self.joint_names_param())
        except ValueError as e:
            raise ConfigError(str(e)) from None
        start_pose = value('start_pose')
        if start_pose not in START_POSES:
            raise ConfigError(f'start_pose must be one of {", ".join(START_POSES)}, got '
                              f'{start_pose!r}')
        return {'params': params, 'limits': limits, 'transition_time':
                float(value('transition_time')), 'standing_pose': arrays['standing_pose'],
                'perturbation': arrays['perturbation'], 'sync': sync,
                'output_map': self._map_config(value, changes, limits, params),
                'start_pose': start_pose}

    def _map_config(self, value, changes, limits, params):
        accepted = getattr(self, '_accepted', None)  # None while the node is being built
        try:
            return node_map_config(value, changes, limits, params, None if accepted is None
                                   else accepted['output_map'].departure)
        except ValueError as e:
            raise ConfigError(str(e)) from None

    def joint_names_param(self) -> List[str]:
        """Return the (read-only) joint names."""
        return list(self.get_parameter('joint_names').value)

    def _calibrate(self, shape) -> None:
        """
        Make sure the locked cycle of ``shape`` is known (0.1 s to 8 s for a new shape).

        A new shape is calibrated in a worker process: done in this process it would hold
        the GIL and delay the sample thread by milliseconds.  Waiting for the worker
        releases the GIL.  Before the node runs (at start) it is computed here.
        """
        if is_cached(shape):
            return
        sampler = getattr(self, '_sampler', None)
        if sampler is None or not sampler.running:
            locked_cycle(shape)
            return
        if self._pool is None:
            self._start_pool()
        store_locked_cycle(shape, self._pool.submit(compute_locked_cycle, shape).result())

    def _start_pool(self) -> None:
        # A spawned (not forked: DDS threads) worker at low priority, warmed up at once so
        # that its imports do not compete with the sample thread when a shape changes.
        self._pool = ProcessPoolExecutor(max_workers=1, initializer=init_worker,
                                         initargs=(WORKER_NICENESS, os.getpid()),
                                         mp_context=multiprocessing.get_context('spawn'))
        with stop_signals_blocked():  # the worker ignores them, from its very start
            self._pool.submit(is_cached, (0.0,) * 6)

    def _pre_set(self, parameters: List[Parameter]) -> List[Parameter]:
        return [_as_doubles(p) if p.name in self._double_names | self._array_names else p
                for p in parameters]

    def _on_set(self, parameters: List[Parameter]) -> SetParametersResult:
        changes = {}
        for p in parameters:
            if p.name in self._array_names and p.type_ != Parameter.Type.DOUBLE_ARRAY:
                return SetParametersResult(successful=False, reason=(
                    f'{p.name} must be an array of doubles, got {p.type_.name}'))
            if p.name in self._double_names and not math.isfinite(float(p.value)):
                return SetParametersResult(successful=False, reason=f'{p.name} must be finite')
            changes[p.name] = p.value
        try:
            self._pending = self._config_from(changes)
        except ConfigError as e:
            self._pending = None
            return SetParametersResult(successful=False, reason=str(e))
        wider = self._widened(changes, self._pending['limits'])
        if wider:
            self._pending = None
            return SetParametersResult(successful=False, reason=wider)
        return SetParametersResult(successful=True)

    def _widened(self, changes: dict, limits) -> str:
        """Return why ``limits`` may not replace those in force live ('' if they may)."""
        if not any(n in changes for n in LIMIT_NAMES):
            return ''
        if self.get_parameter('allow_widening_limits').value:
            return ''
        wider = widenings(self._accepted['limits'], limits)
        if not wider:
            return ''
        return ('live changes may only narrow the limits: ' + '; '.join(wider) + '. Widening '
                'needs a restart with a params file (or allow_widening_limits: true at start, '
                'for bench work)')

    def _post_set(self, parameters: List[Parameter]) -> None:
        cfg, self._pending = self._pending, None
        if cfg is None:
            return
        # Accepted: the sample thread applies it before its next sample; the answer of the
        # set call waits for that (a command posted, not called: an accepted change is never
        # taken back).
        self._accepted = cfg
        applied = self._commands.post(self._apply_config, cfg)
        self._sync.apply(cfg['sync'])
        self.get_logger().info('parameters changed: ' + ', '.join(
            f'{p.name}={p.value}' for p in parameters))
        if not applied.done.wait(self._commands.timeout_s):
            self.get_logger().warning('the sample thread has not applied the parameters yet')

    def _apply_config(self, cfg: dict) -> None:
        """Apply a validated configuration to the reference (the sample thread)."""
        ref = self._ref
        ref.limits = cfg['limits']
        ref.standing_pose = tuple(cfg['standing_pose'])
        ref.set_transition_time(cfg['transition_time'])
        ref.set_params(cfg['params'])
        ref.set_output_map(cfg['output_map'])
        self._perturbation = cfg['perturbation']

    # -- the hand-off to the sample thread (cocpg_ros/handoff.py) --------------------------

    def _loop_running(self) -> bool:
        return self._sampler is not None and self._sampler.alive

    def _command_failed(self, cmd) -> None:
        # A posted command raised on the sample thread (nobody waits for its answer).
        if self._commands.failed <= 10 or self._commands.failed % 1000 == 0:
            self.get_logger().error(f'a command failed on the sample thread '
                                    f'({self._commands.failed} so far): {cmd.error!r}')

    def _answer(self, response, command):
        """Run ``command()`` (it returns success, message) on the sample thread; answer."""
        try:
            response.success, response.message = self._commands.call(command)
        except HandoffTimeout as e:
            response.success, response.message = False, f'not applied: {e}'
        return response

    # -- services --------------------------------------------------------------------------

    def _refused(self, response) -> bool:
        """Refuse a command while no samples go out (inactive, waiting); say why."""
        if self._publishing:
            return False
        response.success = False
        response.message = f'not applied: {self._why_not_publishing()}'
        return True

    def _why_not_publishing(self) -> str:
        """Return why the node publishes no samples now."""
        return ('the node publishes nothing yet: ' + (self._start_problem or
                                                      'waiting for its start pose'))

    def _srv_reset_phase(self, request, response):
        if self._refused(response):
            return response
        return self._answer(response, self._reset_phase)

    def _reset_phase(self):
        ref = self._ref
        ref.reset_phase(0.0)
        self._fault_logged = False
        return True, (f'blending to phase 0 over {ref.transition_time:g} s' if ref.enabled
                      else 'phase set to 0; the gait starts there when enabled')

    def _srv_perturb(self, request, response):
        if self._refused(response):
            return response
        return self._answer(response, self._perturb)

    def _perturb(self):
        ref = self._ref
        if not ref.enabled:
            return False, 'not applied: the gait is disabled'
        try:
            ref.perturb(self._perturbation)
        except ValueError as e:
            return False, f'not applied: {e}'
        return True, (f'pulse {self._perturbation} (model coordinates) blended in over '
                      f'{ref.transition_time:g} s')

    def _srv_enable(self, request, response):
        if self._refused(response):
            return response
        response.success, response.message = self.set_walking(request.data)
        return response

    # -- walking and standing: ~/enable, the shutdown, the lifecycle node ------------------
    # One code path between walking and standing, for ~/enable, for the blend to standing on
    # SIGINT/SIGTERM/launch shutdown (run_node's shutdown hook: begin_shutdown and
    # shutdown_done, cocpg_ros/fixed_rate.py) and for a managed node's deactivate: the
    # reference cross-fades from wherever the output is to the gait or the standing pose
    # over transition_time, within every output limit.  Once shutting down, walking is
    # refused.

    def set_walking(self, walking: bool, max_blend_s: Optional[float] = None):
        """
        Blend to walking (True) or to the standing pose (False); return (success, message).

        ``max_blend_s`` caps the blend's duration (and transition_time from then on).
        """
        walking = bool(walking)
        if walking and self._stopping:
            return False, 'refused: the node is shutting down (blending to standing)'

        def switch():
            ref = self._ref
            if max_blend_s is not None and ref.transition_time > max_blend_s:
                ref.set_transition_time(max_blend_s)
            was = ref.enabled
            ref.set_enabled(walking)
            what = 'walking' if walking else 'standing'
            return True, (f'already {what}' if was == walking else
                          f'blending to {what} over {ref.transition_time:g} s')

        try:
            return self._commands.call(switch)
        except HandoffTimeout as e:
            return False, f'not applied: {e}'

    def begin_shutdown(self) -> float:
        """
        Start the stop on SIGINT/SIGTERM: blend to standing as ``~/enable false`` does.

        The blend takes transition_time, at most ``SHUTDOWN_BLEND_MAX_S``; returns its
        seconds (0 when there is nothing to blend: already standing, a fault, no loop).
        """
        self._stopping = True
        ref = self._ref
        if ref.fault is not None:
            self.get_logger().warning(f'shutting down while holding the last safe reference '
                                      f'({ref.fault}): no blend to standing')
            return 0.0
        if self._nothing_to_blend():
            return 0.0
        _, message = self.set_walking(False, max_blend_s=SHUTDOWN_BLEND_MAX_S)
        self.get_logger().info(f'shutting down: {message}')
        return 0.0 if self.shutdown_done() else ref.transition_time

    def _nothing_to_blend(self) -> bool:
        # No sample loop, nothing published yet, or sim time with no /clock (the clock
        # stands at 0, so no blend could advance).
        # Not publishing (waiting for a start pose, or a managed node inactive): nothing out.
        return (not self._publishing or not self._sampler.alive
                or self._sampler.samples == 0 or self.get_clock().now().nanoseconds == 0)

    def shutdown_done(self) -> bool:
        """Return True once the blend of :meth:`begin_shutdown` is over (or cannot run)."""
        if self._ref.fault is not None or self._nothing_to_blend():
            return True
        try:
            return self._commands.call_within(SHUTDOWN_POLL_S, self._at_rest)
        except HandoffTimeout:
            return False  # asked again at the next poll

    def _at_rest(self) -> bool:
        # At the standing pose and at rest (not ``in_transition``: that also counts ramps of
        # omega, which the sync may restart while the replay stops beside us).
        ref = self._ref
        return ref.fault is not None or (
            not ref.enabled
            and all(abs(p - q * DEG) < SHUTDOWN_REST_POSE for p, q in
                    zip(ref.position, ref.standing_pose))
            and max(abs(v) for v in ref.velocity) < SHUTDOWN_REST_SPEED)

    # -- start and stop ----------------------------------------------------------------------

    def blend_to_standing(self) -> float:
        """
        Blend to the standing pose and hold it; return the blend's duration (s).

        The one path of ``~/enable false``, the lifecycle deactivate and the blend-out at
        shutdown: the output cross-fades over ``transition_time`` within every limit.
        """
        self.set_walking(False)
        return self._ref.transition_time

    def standing_reached(self) -> bool:
        """Return True once the output stands still at the standing pose (or holds a fault)."""
        try:
            return self._commands.call(self._standing_now)
        except HandoffTimeout:
            return False

    def _standing_now(self) -> bool:
        ref = self._ref
        if ref.fault is not None:
            return True  # holding with zero speed
        if ref.enabled or ref.in_transition:
            return False
        lim = ref.limits
        goal = [min(max(v * DEG, lo), hi) for v, lo, hi in
                zip(ref.standing_pose, lim.lower, lim.upper)]
        return (all(abs(p - g) <= STANDING_TOLERANCE for p, g in zip(ref.position, goal))
                and all(abs(v) <= 1e3 * STANDING_TOLERANCE for v in ref.velocity))

    def _start_check(self) -> str:
        """Return why the output cannot start from its start pose now ('' if it can)."""
        return self._start.pose(self._ref.limits)[1]

    def _try_start(self, stamp_ns: int) -> str:
        """
        Start publishing with the sample stamped ``stamp_ns``; return '' or why not yet.

        With ``start_pose: measured`` the latest measurement must be recent and inside
        the position limits (cocpg_ros/start_pose.py); the reason is logged once per kind
        and shown as ERROR on /diagnostics until a start succeeds.  The first sample is
        stamped at or after the measurement it starts from (a loop catching up on samples
        due in the past waits for its stamps to pass it), and that measurement is the latest
        one stamped before it (no newer one can be on its way: the sample comes within one
        measurement interval of it).  The start waits up to ``START_ALIGN_S`` for such a
        tick (latency under load makes most ticks miss), then starts from the latest
        measurement anyway (a DAQ on another clock never aligns).
        """
        pose, why, stamp = self._start.pose(self._ref.limits)
        if why:
            self._start_problem = why
            self._align_since = None
            if self._start.kind not in self._start_kinds_logged:  # once per kind
                self._start_kinds_logged.add(self._start.kind)
                self.get_logger().error(f'not publishing: {why}')
            return why
        if pose is not None:
            now = time.monotonic()
            if self._align_since is None:
                self._align_since = now
            ahead = stamp > stamp_ns  # a loop catching up, or a DAQ clock ahead of ours
            behind = stamp_ns - stamp > self._start.interval_ns + START_SLACK_NS
            if (ahead or behind) and now - self._align_since < START_ALIGN_S:
                return 'waiting for the latest measurement'
        self._ref.restart(pose, self._walk_on_start)  # the sample thread: its own reference
        self._preview.invalidate()
        self._publishing = True
        self._start_problem = ''
        self._start_kinds_logged = set()
        if pose is None:
            self.get_logger().info('publishing from the standing pose')
        else:
            self.get_logger().info(
                'publishing from the measured pose (' + ', '.join(
                    f'{n} {p / DEG:.3f}' for n, p in zip(self.joint_names, pose))
                + f' deg; measurement stamped {stamp * 1e-9:.6f} s, '
                f'{(stamp_ns - stamp) * 1e-6:.2f} ms before the first sample, stamped '
                f'{stamp_ns * 1e-9:.6f} s)')
        return ''

    def _stop_publishing(self, timeout_s: float) -> bool:
        """Blend to standing, wait for it (at most ``timeout_s``), stop publishing."""
        t_end = time.monotonic() + timeout_s
        self.blend_to_standing()
        while self._publishing and not self.standing_reached() and time.monotonic() < t_end:
            time.sleep(0.005)
        reached = self.standing_reached()
        try:  # between two samples, so that the last one published stood still
            self._commands.call(setattr, self, '_publishing', False)
        except HandoffTimeout:
            self._publishing = False
        if not reached:
            self.get_logger().warning(f'stopped publishing before standing still (after '
                                      f'{timeout_s:g} s)')
        self._start.listen(True)
        return reached

    # -- the loop --------------------------------------------------------------------------

    def start(self) -> None:
        """
        Start the sample thread and warm up the calibration worker; again: nothing.

        Called by the first spin (``rclpy.spin(node)``, any executor) or by run_node.  Lowers
        the process's GIL switch interval to ``GIL_SWITCH_INTERVAL_S`` if it is longer (the
        sample thread shares the GIL with every executor thread of the process).
        """
        self._autostart.cancel()
        if self._sampler.running and self._sampler.alive:
            return
        if sys.getswitchinterval() > GIL_SWITCH_INTERVAL_S:
            sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
        self._sampler.start()
        if self._pool is None:
            self._start_pool()

    def _start_on_spin(self) -> None:
        self._autostart.cancel()
        if not self._sampler.running and self.context.ok():
            self.start()

    def stop(self) -> None:
        """Stop the sample thread and the calibration worker (again: nothing)."""
        self._autostart.cancel()
        self._sampler.stop()
        if self._pool is not None:
            stop_pool(self._pool)
            self._pool = None

    def destroy_node(self):
        """Stop the sample loop and the worker, then destroy the node."""
        self.stop()
        self._sync.close()
        return super().destroy_node()

    def _publish_sample(self, stamp_ns: int):
        if not self._publishing:
            if not self._want_publishing or self._try_start(stamp_ns):
                return
        ref = self._ref  # the sample thread's own: no lock (commands come between samples)
        pos, vel = ref.tick()
        phase = ref.phase
        fault = ref.fault
        self._sync.record(stamp_ns * 1e-9, phase, ref.omega)
        if fault and not self._fault_logged:
            self.get_logger().error(f'holding the last safe reference: {fault}')
            self._fault_logged = True
        # tick() returns 4 finite floats (docs/SAFETY.md, guarantee 1).
        p_ref, p_phase, p_cmd = self._packed
        self._pub_ref.publish(p_ref.pack(stamp_ns, position=pos, velocity=vel))
        self._pub_phase.publish(p_phase.pack(data=(phase if math.isfinite(phase) else 0.0,)))
        if self._pub_cmd is not None:
            self._pub_cmd.publish(p_cmd.pack(data=pos))
        if self._preview.enabled:
            self._preview.after_sample(stamp_ns, pos, vel)

    def _publish_batch(self, stamp_ns: int):
        # Lean (publish_reference false): the samples up to stamp_ns in one batch.
        if not self._publishing:
            if not self._want_publishing or self._try_start(stamp_ns):
                return
        samples = self._preview.batch(stamp_ns)
        period_ns, n = 1_000_000_000 // self.rate_hz, len(samples)
        for i, s in enumerate(samples):
            self._sync.record((stamp_ns - (n - 1 - i) * period_ns) * 1e-9, s.phase, s.omega)
        last = samples[-1]
        if last.fault and not self._fault_logged:
            self.get_logger().error(f'holding the last safe reference: {last.fault}')
            self._fault_logged = True
        if self._pub_cmd is not None:
            self._pub_cmd.publish(self._packed[2].pack(data=last.position))

    # -- diagnostics -----------------------------------------------------------------------

    def _listening(self) -> bool:
        """Return whether the start pose's measurements are needed now."""
        return self._want_publishing and not self._publishing

    def _publish_diagnostics(self):
        self._start.listen(self._listening())
        loop_level, loop_problems, loop_values = self._sampler.health()
        try:  # one consistent snapshot, taken by the sample thread between two samples
            st = self._commands.call(self._ref.status)
        except HandoffTimeout as e:
            self._publish_loop_error(f'no status: {e}', loop_values)
            return
        lim, lim_prev = st['limit_events'], self._limit_events_seen
        self._limit_events_seen = lim

        warnings = []
        if lim - lim_prev:
            warnings.append(f'output limits acted in {lim - lim_prev} samples')
        sync_warning = self._sync.warning()
        if sync_warning:
            warnings.append(sync_warning)
        level = DiagnosticStatus.WARN if warnings else DiagnosticStatus.OK
        message = '; '.join(warnings) or ('generating' if st['enabled'] else
                                          'standing (disabled)')
        if st['fault']:
            level, message = DiagnosticStatus.ERROR, f'holding last safe reference: {st["fault"]}'
        if loop_level == DiagnosticStatus.ERROR:
            level, message = loop_level, '; '.join(loop_problems)
        elif loop_problems:
            level = max(level, loop_level)
            message = '; '.join([message] + loop_problems)
        if not self._publishing:  # not started, waiting or inactive
            if self._start_problem:
                level, message = DiagnosticStatus.ERROR, f'not publishing: {self._start_problem}'
            else:
                message = f'not publishing: {self._why_not_publishing()}'
        status = DiagnosticStatus(level=level, name=f'{self.get_name()}: reference generator',
                                  message=message, hardware_id=self.get_fully_qualified_name())
        values = dict(loop_values)
        values.update({
            'limit_events': str(lim), 'limit_events_last_period': str(lim - lim_prev),
            'limits_active': ','.join(j for j, a in zip(JOINTS, st['limit_active']) if a) or '-',
            'integrator_guard_events': str(st['guard_events']),
            'integrator_faults': str(st['integrator_faults']),
            'enabled': str(st['enabled']), 'in_transition': str(st['in_transition']),
            'omega_hz': f'{st["omega"]:.4f}', 'phase': f'{st["phase"]:.3f}',
            'publishing': str(self._publishing), 'start_pose': self._start.mode,
            'braking': ','.join(j for j, b in zip(JOINTS, st['braking']) if b) or '-',
            'commands_taken': str(self._commands.applied),
            'command_errors': str(self._commands.failed),
        })
        values.update(self._sync.diagnostics())
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        self._publish_status(status)

    def _publish_loop_error(self, message: str, values: dict) -> None:
        self._publish_status(DiagnosticStatus(
            level=DiagnosticStatus.ERROR, name=f'{self.get_name()}: reference generator',
            message=message, hardware_id=self.get_fully_qualified_name(),
            values=[KeyValue(key=k, value=v) for k, v in values.items()]))

    def _publish_status(self, status) -> None:
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(arr)


def main(args=None):
    """Run the node until Ctrl-C or shutdown; exit 1 with a clear message on bad config."""
    return run_node(CocpgNode, 'cocpg_node', (ConfigError,), args)


if __name__ == '__main__':
    from cocpg_ros.stop_signals import exit_now
    exit_now(main())  # the node has stopped: no finalization to wait for
