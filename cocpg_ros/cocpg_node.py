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

import math
import sys
import time
from typing import Optional

from cocpg_core.reference import Reference
from cocpg_ros import packed, params_file, trajectory
from cocpg_ros.calibration import Calibrations
from cocpg_ros.fixed_rate import FixedRateLoop, GIL_SWITCH_INTERVAL_S, run_node
from cocpg_ros.handoff import Handoff, HandoffTimeout
from cocpg_ros.log_outlet import LogOutlet
from cocpg_ros.node_config import ConfigError
from cocpg_ros.node_diagnostics import NodeDiagnostics
from cocpg_ros.node_parameters import NodeParameters
from cocpg_ros.node_params import names, NODE_NAME, ordered, PARAMS
from cocpg_ros.params_file import ParamsFileError
from cocpg_ros.priority_lane import PriorityLane
from cocpg_ros.ros_params import guard_parameter_services
from cocpg_ros.start_pose import StartPose
from cocpg_ros.sync_wiring import SyncWiring
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import qos_profile_parameters, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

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


START_ALIGN_S = 0.5  # s: how long a start may wait for the latest measurement to arrive
START_SLACK_NS = 100_000  # ns: stamp jitter allowed in that wait
STANDING_TOLERANCE = 1e-9  # rad: the output is at the standing pose (and 1e-6 rad/s: still)
SHUTDOWN_POLL_S = 0.1  # longest wait of shutdown_done() for the sample thread's answer (s)


class CocpgNode(NodeParameters, NodeDiagnostics, Node):
    """The COCPG generator node; ``**kwargs`` go to ``rclpy.node.Node``."""

    # A managed (lifecycle) node publishes only while active (cocpg_ros/lifecycle_node.py).
    MANAGED = False

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        # Every line of this node through a queue and a thread of its own: a stderr nobody
        # reads must not stall the sample thread (cocpg_ros/log_outlet.py).
        self._outlet = LogOutlet(super().get_logger())
        self._double_names = names('double')
        self._array_names = names('double_array')
        self._calibrations = Calibrations()  # new shapes' locked cycles, in a worker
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
        # ~/enable on a lane of its own (cocpg_ros/priority_lane.py): a stop never waits
        # behind a calibration or a flood of calls on this node's executor.
        self._lane = PriorityLane(self)
        self._lane.add_service(SetBool, '~/enable', self._srv_enable_batch)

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
        self._stopping = False  # set by begin_shutdown: walking is refused from then on
        self._early_stop = None  # the blend request_stop posted (a Command)
        self.create_timer(1.0, self._publish_diagnostics)
        guard_parameter_services(self)
        self._lane.start()
        # The first spin starts the sample loop (rclpy.spin(node), an executor the node was
        # added to); run_node starts it before spinning, and then this does nothing.
        self._autostart = self.create_timer(0.001, self._start_on_spin)

    def get_logger(self):
        """Return the node's logger: a :class:`LogOutlet` (it never blocks the caller)."""
        outlet = self.__dict__.get('_outlet')
        return outlet if outlet is not None else super().get_logger()

    # -- parameters ------------------------------------------------------------------------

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
        return self._srv_enable_batch([request])[0]

    def _srv_enable_batch(self, requests) -> list:
        """
        Answer ``~/enable`` calls (the priority lane's batch, oldest first) in one hand-off.

        Applied in order by one command on the sample thread; a stop among them also
        cancels the calibration under way (cocpg_ros/calibration.py).
        """
        responses = [SetBool.Response() for _ in requests]
        todo = [(r, q) for r, q in zip(responses, requests) if not self._refused(r)]
        if not todo:
            return responses
        switches = []
        for r, q in todo:
            if q.data and self._stopping:
                r.success, r.message = self._SHUTTING_DOWN
            else:
                switches.append((r, self._switch(bool(q.data))))
        try:
            answers = self._commands.call(lambda: [fn() for _, fn in switches])
        except HandoffTimeout as e:
            answers = [(False, f'not applied: {e}')] * len(switches)
        for (r, _), (ok, message) in zip(switches, answers):
            r.success, r.message = ok, message
        if any(not q.data for _, q in todo):
            self._calibrations.cancel()
            self._calibrations.kill()
        return responses

    # -- walking and standing: ~/enable, the shutdown, the lifecycle node ------------------
    # One code path between walking and standing, for ~/enable, for the blend to standing on
    # SIGINT/SIGTERM/launch shutdown (run_node's shutdown hook: begin_shutdown and
    # shutdown_done, cocpg_ros/fixed_rate.py) and for a managed node's deactivate: the
    # reference cross-fades from wherever the output is to the gait or the standing pose
    # over transition_time, within every output limit.  Once shutting down, walking is
    # refused.

    _SHUTTING_DOWN = (False, 'refused: the node is shutting down (blending to standing)')

    def set_walking(self, walking: bool, max_blend_s: Optional[float] = None):
        """
        Blend to walking (True) or to the standing pose (False); return (success, message).

        ``max_blend_s`` caps the blend's duration (and transition_time from then on).
        """
        walking = bool(walking)
        if walking and self._stopping:
            return self._SHUTTING_DOWN
        try:
            return self._commands.call(self._switch(walking, max_blend_s))
        except HandoffTimeout as e:
            return False, f'not applied: {e}'

    def _switch(self, walking: bool, max_blend_s: Optional[float] = None):
        """Return the command (for the sample thread) of :meth:`set_walking`."""
        def switch():
            ref = self._ref
            if max_blend_s is not None and ref.transition_time > max_blend_s:
                ref.set_transition_time(max_blend_s)
            was = ref.enabled
            ref.set_enabled(walking)
            what = 'walking' if walking else 'standing'
            return True, (f'already {what}' if was == walking else
                          f'blending to {what} over {ref.transition_time:g} s')
        return switch

    def request_stop(self) -> None:
        """
        Begin the stop of a SIGINT/SIGTERM at once, from the signal handler itself.

        The main thread may be inside a callback (a calibration: seconds): this posts the
        blend to standing to the sample thread and cancels the calibrations without taking
        a lock or waiting (cocpg_ros/stop_signals.py calls it); :meth:`begin_shutdown`
        follows when the executor is free.
        """
        self._stopping = True
        self._calibrations.cancel('the node is shutting down')
        # Only onto a running sample thread's queue: without one, post() would run the
        # command here, under a lock the interrupted main thread may hold.
        if self._ref.fault is None and self._publishing and self._loop_running():
            self._early_stop = self._commands.post(
                self._switch(False, SHUTDOWN_BLEND_MAX_S))

    def begin_shutdown(self) -> float:
        """
        Start the stop on SIGINT/SIGTERM: blend to standing as ``~/enable false`` does.

        The blend takes transition_time, at most ``SHUTDOWN_BLEND_MAX_S``; returns its
        seconds (0 when there is nothing to blend: already standing, a fault, no loop).
        """
        self._stopping = True
        self._calibrations.cancel('the node is shutting down')
        self._calibrations.kill()
        ref = self._ref
        if ref.fault is not None:
            self.get_logger().warning(f'shutting down while holding the last safe reference '
                                      f'({ref.fault}): no blend to standing')
            return 0.0
        if self._nothing_to_blend():
            return 0.0
        early = self._early_stop
        if early is not None and early.wait(self._commands.timeout_s) and \
                early.error is None:
            message = early.result()[1]  # the signal handler's blend (request_stop)
        else:
            message = self.set_walking(False, max_blend_s=SHUTDOWN_BLEND_MAX_S)[1]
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
        self._calibrations.start()

    def _start_on_spin(self) -> None:
        self._autostart.cancel()
        if not self._sampler.running and self.context.ok():
            self.start()

    def stop(self) -> None:
        """Stop the sample thread and the calibration worker (again: nothing)."""
        self._autostart.cancel()
        self._sampler.stop()
        self._calibrations.stop()

    def destroy_node(self):
        """Stop the sample loop and the worker, then destroy the node."""
        self.stop()
        self._lane.stop()
        self._sync.close()
        self._outlet.close()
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


def main(args=None):
    """Run the node until Ctrl-C or shutdown; exit 1 with a clear message on bad config."""
    return run_node(CocpgNode, 'cocpg_node', (ConfigError, ParamsFileError), args,
                    preflight=params_file.preflight)


if __name__ == '__main__':
    from cocpg_ros.stop_signals import exit_now
    exit_now(main())  # the node has stopped: no finalization to wait for
