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
that fell due, so model time never drifts from the clock.
"""

from concurrent.futures import ProcessPoolExecutor
import math
import multiprocessing
import os
import sys
import threading
import time
from typing import List

from cocpg_core.cycle import compute_locked_cycle, is_cached, locked_cycle, store_locked_cycle
from cocpg_core.limits import widenings
from cocpg_core.params import CocpgParams, PARAM_SPECS, SHAPE_NAMES
from cocpg_core.reference import (DEFAULT_LIMITS, DEFAULT_STANDING_POSE, JOINTS, Limits,
                                  Reference)
from cocpg_ros.fixed_rate import FixedRateLoop, run_node
from cocpg_ros.ros_params import descriptor as _descriptor
from cocpg_ros.start_pose import START_POSES, StartPose
from cocpg_ros.sync_wiring import SyncWiring
from cocpg_ros.worker import init_worker
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_parameters, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

NODE_NAME = 'cocpg'
# Largest perturbation component (model coordinates): the paper's pulse of 45 fits; larger
# ones only take the model further from the cycle, where the output limits then act.
MAX_PULSE = 50.0
WORKER_NICENESS = 10  # the calibration worker yields the CPU to the sample thread
DEG = math.pi / 180.0

DOUBLE_ARRAYS = {
    'max_velocity': ('per-joint speed limit (rad/s), order right_hip, left_hip, right_knee, '
                     'left_knee', list(DEFAULT_LIMITS.max_velocity)),
    'max_acceleration': ('per-joint acceleration limit (rad/s^2), same order',
                         list(DEFAULT_LIMITS.max_acceleration)),
    'position_limits': ('per-joint [lower, upper] position limits (rad): 8 values, '
                        'right_hip lower, right_hip upper, left_hip lower, ...',
                        [v for pair in zip(DEFAULT_LIMITS.lower, DEFAULT_LIMITS.upper)
                         for v in pair]),
    'standing_pose': ('pose held when disabled (deg), order right_hip, left_hip, right_knee, '
                      'left_knee', list(DEFAULT_STANDING_POSE)),
    'perturbation': ('state pulse added by ~/perturb, in model coordinates (x1, x2, x3, x4; '
                     'docs/MODEL.md): one unit of x1 is 1/d11 deg of right hip', [1.0, 0.0,
                                                                                  0.0, 0.0]),
}


# -- issue 14: start pose and envelope parameters (name, type, default, range, units, what) --
# Both read-only: they decide what may happen live, so nothing live may change them.
ISSUE14_PARAMS = (
    ('start_pose', str, 'standing', ' | '.join(START_POSES), '-',
     'where the output starts (at start, and at each lifecycle activation): the standing '
     'pose, or the measured pose on /daq/joint_states (remappable) at zero speed; with '
     'measured, nothing is published until a recent measurement inside position_limits '
     'has arrived; read-only'),
    ('allow_widening_limits', bool, False, 'true | false', '-',
     'let live changes widen position_limits, max_velocity and max_acceleration (bench '
     'work only); by default live changes may only narrow them; read-only'),
)
LIMIT_NAMES = ('position_limits', 'max_velocity', 'max_acceleration')
# -- end issue 14 parameters --
START_ALIGN_S = 0.5  # s: how long a start may wait for the latest measurement to arrive
START_SLACK_NS = 100_000  # ns: stamp jitter allowed in that wait
STANDING_TOLERANCE = 1e-9  # rad: the output is at the standing pose (and 1e-6 rad/s: still)


class ConfigError(ValueError):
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
        self._double_names = ({s.name for s in PARAM_SPECS} | {'transition_time'}
                              | SyncWiring.DOUBLE_NAMES)
        self._array_names = set(DOUBLE_ARRAYS)
        self._accept_integer_overrides()
        self._declare()
        self._check_overrides()
        cfg = self._config_from({})
        self.rate_hz = int(self.get_parameter('rate_hz').value)
        self.joint_names = list(self.get_parameter('joint_names').value)
        self._lock = threading.Lock()
        self._ref = Reference(cfg['params'], self.rate_hz, cfg['transition_time'],
                              cfg['limits'], cfg['standing_pose'],
                              enabled=bool(self.get_parameter('start_enabled').value))
        self._perturbation = cfg['perturbation']
        self._pending = None
        self._sync = SyncWiring(self, self._lock, self._ref, cfg['sync'])
        # Publishing (issue 14): samples go out only while _publishing; a node that wants to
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

        self._msg = JointState()
        self._msg.name = self.joint_names
        self._phase_msg = Float64()
        self._cmd_msg = Float64MultiArray()
        # The sample loop (its statistics are read by the diagnostics timer).
        self._sampler = FixedRateLoop(self, self.rate_hz, self._publish_sample, 'cocpg_loop',
                                      int(self.get_parameter('realtime_priority').value))
        self._window = (time.monotonic(), 0, 0)  # wall time, samples, limit events
        self._fault_logged = False
        self._pool = None
        self.create_timer(1.0, self._publish_diagnostics)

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
        d = self.declare_parameter
        d('rate_hz', 1000, _descriptor('samples published per second (Hz); read-only',
                                       read_only=True, lo=100, hi=2000, integer=True))
        d('joint_names', list(JOINTS), _descriptor(
            'names in the JointState, in the order right hip, left hip, right knee, left knee;'
            ' read-only', read_only=True))
        for s in PARAM_SPECS:
            d(s.name, s.default, _descriptor(f'{s.description} ({s.unit})', lo=s.low,
                                             hi=s.high))
        d('transition_time', 1.0, _descriptor(
            'seconds over which parameter changes, reset_phase, perturb and enable blend (s)',
            lo=0.05, hi=10.0))
        for name, (desc, default) in DOUBLE_ARRAYS.items():
            d(name, default, _descriptor(desc))
        d('publish_forward_command', False, _descriptor(
            'also publish the positions as std_msgs/Float64MultiArray on ~/commands (for '
            'ros2_control forward-command position controllers); read-only', read_only=True))
        d('realtime_priority', 0, _descriptor(
            'SCHED_FIFO priority of the sample thread (1..98; 0 = normal scheduling). Needs '
            'CAP_SYS_NICE or an rtprio limit; if refused the node warns and runs normally; '
            'read-only', read_only=True, lo=0, hi=98, integer=True))
        d('start_enabled', True, _descriptor(
            'start walking (blending in from the standing pose) instead of standing; '
            'read-only', read_only=True))
        SyncWiring.declare(self)
        for name, _type, default, form, _unit, desc in ISSUE14_PARAMS:
            d(name, default, _descriptor(f'{desc} ({form})', read_only=True))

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
        arrays = {}
        for name, n in (('max_velocity', 4), ('max_acceleration', 4), ('position_limits', 8),
                        ('standing_pose', 4), ('perturbation', 4)):
            v = [float(x) for x in value(name)]
            if len(v) != n or not all(math.isfinite(x) for x in v):
                raise ConfigError(f'{name} needs {n} finite numbers, got {list(value(name))}')
            arrays[name] = v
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
        if any(abs(v) > MAX_PULSE for v in arrays['perturbation']):
            raise ConfigError(f'perturbation: each component must be within [-{MAX_PULSE:g}, '
                              f'{MAX_PULSE:g}] (model coordinates; the pulse of the paper is 45)')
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
                'start_pose': start_pose}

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
        wider = widenings(self._ref.limits, limits)
        if not wider:
            return ''
        return ('live changes may only narrow the limits: ' + '; '.join(wider) + '. Widening '
                'needs a restart with a params file (or allow_widening_limits: true at start, '
                'for bench work)')

    def _post_set(self, parameters: List[Parameter]) -> None:
        cfg, self._pending = self._pending, None
        if cfg is None:
            return
        with self._lock:
            self._ref.limits = cfg['limits']
            self._ref.standing_pose = tuple(cfg['standing_pose'])
            self._ref.set_transition_time(cfg['transition_time'])
            self._ref.set_params(cfg['params'])
            self._perturbation = cfg['perturbation']
        self._sync.apply(cfg['sync'])
        self.get_logger().info('parameters changed: ' + ', '.join(
            f'{p.name}={p.value}' for p in parameters))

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
        with self._lock:
            self._ref.reset_phase(0.0)
            enabled = self._ref.enabled
        self._fault_logged = False
        response.success = True
        response.message = (f'blending to phase 0 over {self._ref.transition_time:g} s' if enabled
                            else 'phase set to 0; the gait starts there when enabled')
        return response

    def _srv_perturb(self, request, response):
        if self._refused(response):
            return response
        with self._lock:
            if not self._ref.enabled:
                response.success, response.message = False, 'not applied: the gait is disabled'
                return response
            try:
                self._ref.perturb(self._perturbation)
            except ValueError as e:
                response.success, response.message = False, f'not applied: {e}'
                return response
        response.success = True
        response.message = (f'pulse {self._perturbation} (model coordinates) blended in over '
                            f'{self._ref.transition_time:g} s')
        return response

    def _srv_enable(self, request, response):
        if self._refused(response):
            return response
        was = self._ref.enabled
        if request.data:
            with self._lock:
                self._ref.set_enabled(True)
        else:
            self.blend_to_standing()
        response.success = True
        what = 'walking' if request.data else 'standing'
        response.message = (f'already {what}' if was == bool(request.data) else
                            f'blending to {what} over {self._ref.transition_time:g} s')
        return response

    # -- start and stop (issue 14) ---------------------------------------------------------

    def blend_to_standing(self) -> float:
        """
        Blend to the standing pose and hold it; return the blend's duration (s).

        The one path of ``~/enable false``, the lifecycle deactivate and the blend-out at
        shutdown: the output cross-fades over ``transition_time`` within every limit.
        """
        with self._lock:
            self._ref.set_enabled(False)
            return self._ref.transition_time

    def standing_reached(self) -> bool:
        """Return True once the output stands still at the standing pose (or holds a fault)."""
        with self._lock:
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
        with self._lock:
            self._ref.restart(pose, self._walk_on_start)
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
        with self._lock:
            self._publishing = False
        if not reached:
            self.get_logger().warning(f'stopped publishing before standing still (after '
                                      f'{timeout_s:g} s)')
        self._start.listen(True)
        return reached

    # -- the loop --------------------------------------------------------------------------

    def start(self) -> None:
        """Start the sample thread (and warm up the calibration worker)."""
        self._sampler.start()
        self._start_pool()

    def stop(self) -> None:
        """Stop the sample thread and the calibration worker."""
        self._sampler.stop()
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)

    def _publish_sample(self, stamp_ns: int):
        if not self._publishing:
            if not self._want_publishing or self._try_start(stamp_ns):
                return
        with self._lock:
            pos, vel = self._ref.tick()
            phase = self._ref.phase
            fault = self._ref.fault
            self._sync.history.record(stamp_ns * 1e-9, phase, self._ref.omega)
        if fault and not self._fault_logged:
            self.get_logger().error(f'holding the last safe reference: {fault}')
            self._fault_logged = True
        msg = self._msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.position = list(pos)
        msg.velocity = list(vel)
        self._pub_ref.publish(msg)
        self._phase_msg.data = phase if math.isfinite(phase) else 0.0
        self._pub_phase.publish(self._phase_msg)
        if self._pub_cmd is not None:
            self._cmd_msg.data = list(pos)
            self._pub_cmd.publish(self._cmd_msg)

    # -- diagnostics -----------------------------------------------------------------------

    def _listening(self) -> bool:
        """Return whether the start pose's measurements are needed now (issue 14)."""
        return self._want_publishing and not self._publishing

    def _publish_diagnostics(self):
        self._start.listen(self._listening())
        now = time.monotonic()
        t_prev, n_prev, lim_prev = self._window
        loop = self._sampler
        n, lim = loop.samples, self._ref.limit_events
        self._window = (now, n, lim)
        rate = (n - n_prev) / max(now - t_prev, 1e-9)
        p50, p99, pmax = loop.percentiles_us([0.5, 0.99, 1.0])

        ref = self._ref
        level, message = DiagnosticStatus.OK, 'generating'
        if not ref.enabled:
            message = 'standing (disabled)'
        warnings = []
        if lim - lim_prev:
            warnings.append(f'output limits acted in {lim - lim_prev} samples')
        if loop.running and rate < 0.99 * self.rate_hz and n_prev > 0:
            warnings.append(f'rate {rate:.1f} Hz below {self.rate_hz} Hz')
        sync_warning = self._sync.warning()
        if sync_warning:
            warnings.append(sync_warning)
        if warnings:
            level, message = DiagnosticStatus.WARN, '; '.join(warnings)
        if ref.fault:
            level, message = DiagnosticStatus.ERROR, f'holding last safe reference: {ref.fault}'
        if loop.running and not loop.alive:
            level, message = DiagnosticStatus.ERROR, 'the sample loop has stopped'
        elif loop.errors:
            level = max(level, DiagnosticStatus.WARN)
            message += f'; {loop.errors} samples failed to publish'
        if not self._publishing:  # issue 14: not started, waiting or inactive
            if self._start_problem:
                level, message = DiagnosticStatus.ERROR, f'not publishing: {self._start_problem}'
            else:
                message = f'not publishing: {self._why_not_publishing()}'
        status = DiagnosticStatus(level=level, name=f'{self.get_name()}: reference generator',
                                  message=message, hardware_id=self.get_fully_qualified_name())
        gen = ref._gait
        values = {
            'achieved_rate_hz': f'{rate:.2f}', 'rate_hz': str(self.rate_hz),
            'tick_lateness_p50_us': f'{p50:.0f}', 'tick_lateness_p99_us': f'{p99:.0f}',
            'tick_lateness_max_us': f'{pmax:.0f}',
            'limit_events': str(lim), 'limit_events_last_period': str(lim - lim_prev),
            'limits_active': ','.join(j for j, a in zip(JOINTS, ref.limit_active) if a) or '-',
            'integrator_guard_events': str(gen.guard_events), 'integrator_faults': str(
                gen.faults), 'clock_reanchors': str(loop.reanchors),
            'enabled': str(ref.enabled), 'in_transition': str(ref.in_transition),
            'omega_hz': f'{ref._omega:.4f}', 'phase': f'{ref.phase:.3f}',
            'samples_published': str(n), 'loop_errors': str(loop.errors),
            'publishing': str(self._publishing), 'start_pose': self._start.mode,
            'braking': ','.join(j for j, b in zip(JOINTS, ref.limiter.braking) if b) or '-',
        }
        values.update(self._sync.diagnostics())
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(arr)


def main(args=None):
    """Run the node until Ctrl-C or shutdown; exit 1 with a clear message on bad config."""
    return run_node(CocpgNode, 'cocpg_node', (ConfigError,), args)


if __name__ == '__main__':
    sys.exit(main())
