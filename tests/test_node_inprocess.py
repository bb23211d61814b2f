"""
cocpg_node in the test's own process: spun by any executor, and its parameter checks.

rclpy's own test style (a ``Context`` of the test's own, the node built with ``context=``,
real rclpy and DDS, no subprocess): milliseconds per parameter case instead of seconds.
The subprocess tests (tests/test_node.py and others) keep what needs a process: the command
line, the params file at start, signals, clients in other processes.
"""

import math
import multiprocessing
import os
import threading
import time
import types

from cocpg_core.knob_effects import changed, CHANGES, effect
from cocpg_core.map_params import JOINTS
from cocpg_core.output_map import harmonic_angles, polar_table
from cocpg_ros.cocpg_node import CocpgNode
from cocpg_ros.node_params import PARAMS
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

pytestmark = pytest.mark.ros  # times a real-time loop in this process

PERIOD_NS = 1_000_000  # the default rate_hz, 1 kHz


class Listener:
    """A node of the test's own that keeps the header stamps of ``/cocpg/reference``."""

    def __init__(self, context):
        self.node = Node('test_listener', context=context)
        self.stamps = []
        qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(JointState, '/cocpg/reference', self._take, qos)

    def _take(self, msg):
        self.stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)

    def call(self, executor, srv_type, name, request, timeout=10.0):
        """Call a service of the node while ``executor`` spins in another thread."""
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=timeout)
        fut = client.call_async(request)
        t_end = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < t_end:
            time.sleep(0.002)
        self.node.destroy_client(client)
        assert fut.done(), f'no answer from {name}'
        return fut.result()


def _assert_on_the_grid(stamps, seconds):
    """Stamps on one 1 ms grid, increasing, and most of the samples of ``seconds`` there."""
    s = np.array(stamps, dtype=np.int64)
    steps = np.diff(s)
    assert np.all(steps > 0), 'stamps must increase'
    # On one grid; a re-anchor after a stall of a loaded machine (> 0.25 s) may move it.
    off = steps[steps % PERIOD_NS != 0]
    assert np.all(off > 250 * PERIOD_NS), off[:5]
    assert len(s) >= 0.5 * seconds * 1e9 / PERIOD_NS, len(s)


class Spinning:
    """``executor`` spun in a thread until :meth:`stop` (which waits for it)."""

    def __init__(self, executor):
        self.executor = executor
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self.running and self.executor.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def stop(self):
        self.running = False
        self.thread.join(timeout=2.0)
        self.executor.shutdown(timeout_sec=2.0)


def _no_worker_left(timeout=5.0):
    t_end = time.monotonic() + timeout
    while multiprocessing.active_children() and time.monotonic() < t_end:
        time.sleep(0.05)
    return not multiprocessing.active_children()


def test_a_node_built_but_not_spun_runs_no_loop():
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = CocpgNode(context=ctx)
        time.sleep(0.1)
        assert not node._sampler.running and not node._sampler.alive
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_rclpy_spin_of_the_node_publishes_on_its_grid_and_destroy_node_stops_it():
    # What a user writes (STYLE.md's main): rclpy.init(); node = CocpgNode(); try:
    # rclpy.spin(node) except KeyboardInterrupt; finally destroy_node(), try_shutdown().
    # Ctrl-C is a KeyboardInterrupt raised in the spinning thread: here from a callback.
    rclpy.init()
    node = CocpgNode()
    listener = Listener(node.context)
    rclpy.get_global_executor().add_node(listener.node)  # spun by rclpy.spin with the node

    def ctrl_c():
        raise KeyboardInterrupt

    listener.node.create_timer(2.5, ctrl_c)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        started = node._sampler.samples > 0
        node.destroy_node()
        stopped = not node._sampler.alive
        listener.node.destroy_node()
        rclpy.try_shutdown()
    assert started and stopped and node._sampler.errors == 0
    _assert_on_the_grid(listener.stamps, 1.5)
    assert _no_worker_left()  # the calibration worker was ended


def _composed():
    """Start the node and a listener in one MultiThreadedExecutor of a context of their own."""
    ctx = Context()
    rclpy.init(context=ctx)
    node = CocpgNode(context=ctx)
    listener = Listener(ctx)
    executor = MultiThreadedExecutor(context=ctx)
    executor.add_node(node)
    executor.add_node(listener.node)
    return ctx, node, listener, executor, Spinning(executor)


@pytest.fixture(scope='module')
def running():
    """Yield the node and a listener in one MultiThreadedExecutor (composition), spinning."""
    ctx, node, listener, executor, spinning = _composed()
    t_end = time.monotonic() + 20.0
    while len(listener.stamps) < 200 and time.monotonic() < t_end:
        time.sleep(0.01)
    yield node, listener, executor
    spinning.stop()
    node.destroy_node()
    listener.node.destroy_node()
    rclpy.shutdown(context=ctx)


def test_an_executor_of_several_nodes_spins_it_and_destroying_it_stops_its_loop():
    ctx, node, listener, executor, spinning = _composed()
    try:
        time.sleep(2.0)
        assert node._sampler.alive
        executor.remove_node(node)
        time.sleep(0.2)  # the executor's wait no longer holds the node's entities
        node.destroy_node()  # a component unloaded while the executor runs on
        destroyed_ns = time.time_ns()
        assert not node._sampler.alive and node._calibrations._pool is None
        time.sleep(0.5)  # what was in flight arrives; nothing newer may
        # A sample is stamped with its time, before it is published (system clock).
        assert max(listener.stamps) <= destroyed_ns
    finally:
        spinning.stop()
        listener.node.destroy_node()
        rclpy.shutdown(context=ctx)
    _assert_on_the_grid(listener.stamps, 1.0)
    assert _no_worker_left()


# -- parameters: ranges, types, read-only, checks that span parameters ----------------------

def _values(node, *names):
    return [node.get_parameter(n).value for n in names]


@pytest.mark.parametrize('name, value, words', [
    ('omega', 9.0, 'out of range'),
    ('omega', math.nan, 'out of range'),
    ('omega', 'fast', 'type'),
    ('sigma', 0.5, 'out of range'),
    ('d11', True, 'type'),
    ('rate_hz', 500, 'read-only'),
    ('realtime_priority', 10, 'read-only'),
    ('start_pose', 'measured', 'read-only'),
    ('allow_widening_limits', True, 'read-only'),
    ('max_velocity', [1.0, 2.0], 'max_velocity needs 4'),
    ('max_velocity', [1.0, 1.0, 1.0, math.inf], 'max_velocity'),
    ('position_limits', [0.0] * 8, 'lower'),
    ('perturbation', [60.0, 0.0, 0.0, 0.0], 'perturbation'),
    ('perturbation', [1.0, 0.0, 0.0], 'perturbation'),
    ('standing_pose', [0.0, 0.0, 2.0, 170.0], 'standing_pose of left_knee'),
    ('transition_time', 0.0, 'out of range'),
    ('sync.joint', 'right_knee', 'sync.joint must be a hip'),
    ('sync.hysteresis', 100.0, 'out of range'),
    ('output_map', 'spline', 'output_map'),
    ('harmonic.left_knee', [1.0, 2.0, 3.0, 4.0], 'harmonic.left_knee has 4 values'),
    ('harmonic.right_knee', [-40.0, 0.0, 0.0], 'below the lower position limit'),
    ('max_velocity', [20.0, 14.0, 14.0, 14.0], 'may only narrow'),
])
def test_a_bad_value_is_refused_with_the_reason_and_changes_nothing(running, name, value,
                                                                    words):
    node, _, _ = running
    watched = ('omega', 'd11', 'sigma', 'max_velocity', 'position_limits', 'output_map')
    before = _values(node, name, *watched)
    limits_before = node._ref.limits
    t0 = time.monotonic()
    res = node.set_parameters([Parameter(name, value=value)])[0]
    assert time.monotonic() - t0 < 1.0
    assert not res.successful
    assert words.lower() in res.reason.lower(), res.reason
    assert _values(node, name, *watched) == before
    assert node._ref.limits == limits_before


def test_several_parameters_apply_together_or_not_at_all(running):
    node, _, _ = running
    before = _values(node, 'omega', 'p1')
    res = node.set_parameters_atomically([Parameter('omega', value=1.1),
                                          Parameter('p1', value=99.0)])
    assert not res.successful and 'p1' in res.reason
    assert _values(node, 'omega', 'p1') == before
    # A cross-parameter refusal (the second value) leaves the first one out too.
    res = node.set_parameters_atomically([Parameter('omega', value=1.1),
                                          Parameter('standing_pose',
                                                    value=[0.0, 0.0, 2.0, 170.0])])
    assert not res.successful and 'standing_pose' in res.reason
    assert _values(node, 'omega', 'p1') == before
    res = node.set_parameters_atomically([Parameter('omega', value=1.1),
                                          Parameter('p1', value=7.0)])
    assert res.successful, res.reason
    assert _values(node, 'omega', 'p1') == [1.1, 7.0]
    assert node._ref.params.omega == 1.1  # applied by the sample thread on return
    assert node.set_parameters_atomically([Parameter('omega', value=before[0]),
                                           Parameter('p1', value=before[1])]).successful


def test_whole_numbers_are_accepted_for_double_parameters(running):
    node, _, _ = running
    res = node.set_parameters([Parameter('p1', Parameter.Type.INTEGER, 8)])[0]
    assert res.successful, res.reason
    assert node.get_parameter('p1').value == 8.0
    assert node.set_parameters([Parameter('p1', value=PARAMS['p1'].default)])[0].successful


def test_the_envelope_narrows_live_and_a_widening_is_checked_against_what_was_accepted(running):
    node, _, _ = running
    default = list(PARAMS['max_velocity'].default)
    narrower = [v - 1.0 for v in default]
    res = node.set_parameters([Parameter('max_velocity', value=narrower)])[0]
    assert res.successful, res.reason
    assert list(node._ref.limits.max_velocity) == narrower  # applied when the call returns
    # Back to the default: a widening against the accepted value, refused naming the bound.
    res = node.set_parameters([Parameter('max_velocity', value=default)])[0]
    assert not res.successful and 'may only narrow' in res.reason
    assert 'max_velocity of right_hip' in res.reason
    assert list(node.get_parameter('max_velocity').value) == narrower


def test_checks_that_span_parameters_use_the_accepted_values_not_the_applied_ones(running):
    node, _, _ = running
    current = list(node.get_parameter('max_velocity').value)
    narrower = [v - 0.5 for v in current]
    timeout = node._commands.timeout_s
    node._commands.timeout_s = 0.1  # the set call waits this long for the sample thread
    try:
        node._commands.call(lambda: None)  # the sample thread is draining: now hold it up
        node._commands.post(time.sleep, 0.6)
        time.sleep(0.05)
        res = node.set_parameters([Parameter('max_velocity', value=narrower)])[0]
        assert res.successful, res.reason
        assert list(node._ref.limits.max_velocity) == current  # accepted, not applied yet
        # Back to the value still applied: a widening of what was accepted, refused.
        res = node.set_parameters([Parameter('max_velocity', value=current)])[0]
        assert not res.successful and 'may only narrow' in res.reason, res.reason
    finally:
        node._commands.timeout_s = timeout
    t_end = time.monotonic() + 5.0
    while list(node._ref.limits.max_velocity) != narrower and time.monotonic() < t_end:
        time.sleep(0.01)
    assert list(node._ref.limits.max_velocity) == narrower  # applied once the thread ran


# -- the knobs on both output maps (cocpg_core/knobs.py) ------------------------------------

def _map_in_force(node):
    """Return the angles (deg) of the map in force over the gait's locked cycle (256, 4)."""
    def on_the_sample_thread():
        ref = node._ref
        cycle = ref._gait.cycle
        at = types.SimpleNamespace(cycle=cycle, state=None)
        out = []
        for st in cycle.states[::4]:
            at.state = tuple(float(v) for v in st)
            out.append(ref._ramps.angles_deg(at))
        return np.array(out)
    return node._commands.call(on_the_sample_thread)


def _measured(a):
    i_max, i_min = int(np.argmax(a[:, 0])), int(np.argmin(a[:, 0]))
    out = {j: {'swing': float(np.ptp(a[:, k])), 'mean': float(a[:, k].mean())}
           for k, j in enumerate(JOINTS)}
    out['right_hip']['flexion_share'] = ((i_max - i_min) % len(a)) / len(a)
    return out


def _set(node, **values):
    res = node.set_parameters_atomically([Parameter(k, value=v) for k, v in values.items()])
    assert res.successful, res.reason
    _wait_ramp(node)


def _wait_ramp(node):
    """Wait until the ramp or cross-fade of the last change is over (transition_time)."""
    t_end = time.monotonic() + 20.0
    while node._commands.call(lambda: node._ref.in_transition):
        assert time.monotonic() < t_end, 'the transition did not end'
        time.sleep(0.01)


def test_each_knob_acts_on_both_maps_of_the_running_node(running):
    node, _, _ = running
    names = ['transition_time', 'output_map'] + sorted({n for _, c, _, _ in CHANGES for n in c})
    before = dict(zip(names, _values(node, *names)))
    _set(node, transition_time=0.05)
    effects = {}
    try:
        for kind in ('harmonic', 'paper'):
            _set(node, output_map=kind)
            base = _measured(_map_in_force(node))
            for label, change, joint, quantity in CHANGES:
                if label.startswith('b ') and change['b'] != -35.0:
                    continue  # one new shape here (its cycle is computed in a worker)
                p = changed(node._ref.params, change)
                _set(node, **{n: getattr(p, n) for n in change})
                effects[kind, label] = effect(base, _measured(_map_in_force(node)), joint,
                                              quantity)
                _set(node, **{n: before[n] for n in change})
    finally:
        _set(node, **before)
    for label, change, joint, quantity in CHANGES:
        if ('paper', label) not in effects:
            continue
        h, p = effects['harmonic', label], effects['paper', label]
        if quantity == 'swing':
            assert abs(h / p - 1.0) <= 0.10 and abs(h - 1.0) > 0.2, (label, h, p)
        elif quantity == 'mean':
            assert abs(h - p) <= 0.5 and abs(h) > 3.0, (label, h, p)
        else:
            assert abs(h - p) <= 0.03 and h > 0.3, (label, h, p)


def test_a_knob_that_takes_the_harmonic_curve_outside_the_limits_is_refused(running):
    node, _, _ = running
    before = _values(node, 'p1', 'output_map')
    assert before[1] == 'harmonic'
    res = node.set_parameters([Parameter('p1', value=before[0] + 30.0)])[0]
    assert not res.successful
    assert 'above the upper position limit of right_hip' in res.reason, res.reason
    assert 'with the knobs in force' in res.reason
    assert _values(node, 'p1', 'output_map') == before


def test_new_coefficients_hold_at_the_knobs_in_force_with_them(running):
    node, _, _ = running
    names = ('d11', 'harmonic.right_hip')
    before = _values(node, *names)
    hip = [v * 0.9 for v in before[1]]
    try:
        res = node.set_parameters_atomically([Parameter('d11', value=0.1),
                                              Parameter('harmonic.right_hip', value=hip)])
        assert res.successful, res.reason
        dep = node._accepted['output_map'].departure
        assert dep.d11 == 0.1  # the departure moved with the coefficients
        _wait_ramp(node)
        got = _map_in_force(node)
        cycle = node._ref._gait.cycle
        coef = node._commands.call(lambda: [list(c) for c in node._ref._ramps.hcoef])
        want = [harmonic_angles(*st, polar_table(cycle), coef) for st in cycle.states[::4]]
        assert np.array_equal(got, np.array(want))  # exactly the coefficients' curves
        # A later d11 acts from there.
        assert node.set_parameters([Parameter('d11', value=0.2)])[0].successful
        _wait_ramp(node)
        assert _measured(_map_in_force(node))['right_hip']['swing'] == pytest.approx(
            0.5 * _measured(got)['right_hip']['swing'], rel=1e-6)
    finally:
        res = node.set_parameters_atomically([Parameter(n, value=v)
                                              for n, v in zip(names, before)])
        assert res.successful, res.reason


def test_services_answer_after_their_command_was_taken_and_say_why_they_refuse(running):
    node, listener, executor = running
    res = listener.call(executor, SetBool, '/cocpg/enable', SetBool.Request(data=False))
    assert res.success and res.message.startswith('blending to standing over')
    assert not node._ref.enabled  # the sample thread applied it before the answer
    res = listener.call(executor, SetBool, '/cocpg/enable', SetBool.Request(data=False))
    assert res.success and res.message == 'already standing'
    res = listener.call(executor, Trigger, '/cocpg/perturb', Trigger.Request())
    assert not res.success and res.message == 'not applied: the gait is disabled'
    res = listener.call(executor, Trigger, '/cocpg/reset_phase', Trigger.Request())
    assert res.success and res.message == 'phase set to 0; the gait starts there when enabled'
    res = listener.call(executor, SetBool, '/cocpg/enable', SetBool.Request(data=True))
    assert res.success and res.message.startswith('blending to walking over')
    res = listener.call(executor, Trigger, '/cocpg/perturb', Trigger.Request())
    assert res.success and res.message.startswith('pulse [1.0, 0.0, 0.0, 0.0]')
    taken = node._commands.applied
    assert taken >= 6 and node._commands.failed == 0


def test_the_stream_stayed_on_its_grid_through_the_commands(running):
    node, listener, _ = running
    time.sleep(1.0)
    _assert_on_the_grid(list(listener.stamps), 1.0)
    assert node._sampler.errors == 0


def test_two_generators_in_one_namespace_get_a_sync_reader_each():
    # The sync's hidden reader (kept for sync.backlog while the sync is off) is named after
    # its node: two generators side by side do not make two nodes of one name.
    # In a namespace of the test's own: only these nodes are counted, not others that share
    # the DDS domain (another test's, or a lab's).
    ns = f'/two_generators_{os.getpid()}'
    ctx = Context()
    rclpy.init(context=ctx)
    nodes = []
    try:
        nodes.append(CocpgNode(context=ctx, cli_args=['--ros-args', '-r', f'__ns:={ns}']))
        nodes.append(CocpgNode(context=ctx, cli_args=['--ros-args', '-r', '__node:=cocpg_b',
                                                      '-r', f'__ns:={ns}']))
        assert [n.get_name() for n in nodes] == ['cocpg', 'cocpg_b']
        t_end = time.monotonic() + 5.0
        while time.monotonic() < t_end:
            names = sorted(n for n, space in nodes[0].get_node_names_and_namespaces()
                           if space == ns)
            if '_cocpg_b_sync_reader' in names:
                break
            time.sleep(0.05)
        assert names.count('_cocpg_sync_reader') == 1, names
        assert names.count('_cocpg_b_sync_reader') == 1, names
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown(context=ctx)
