"""Helpers for the ROS tests: start the node as its own process, and a probe that listens."""

import contextlib
import os
import subprocess
import sys
import threading
import time

from cocpg_ros.fixed_rate import MAX_CATCH_UP_S
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from support.paths import ROOT

CONFIG = os.path.join(ROOT, 'config', 'cocpg.yaml')


def node_env(killed=False):
    """
    Return the environment for a node process: the repository on PYTHONPATH.

    ``killed``: the test kills this process with SIGKILL on purpose.  Such a process talks
    over UDP only (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``): Fast DDS 2.14 can leave a SIGKILLed
    process's shared-memory port in a state in which later processes of the suite receive
    nothing from some publishers (eProsima/Fast-DDS#5053, #5469; seen here: a recorder started
    after test_process_faults wrote 0 of the DAQ's messages).  The tests are about our
    processes' behaviour on a kill, not about that transport.
    """
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get('PYTHONPATH', ''))
    if killed:
        env['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'
    return env


def start_node(*ros_args, module='cocpg_ros.cocpg_node', killed=False):
    """
    Start a node process with ``--ros-args *ros_args``; stdout and stderr are captured.

    ``killed``: the test will SIGKILL it (see :func:`node_env`).
    """
    cmd = [sys.executable, '-m', module, '--ros-args', *ros_args]
    return subprocess.Popen(cmd, env=node_env(killed), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def stop_node(proc, timeout=10.0):
    """Stop a node process with SIGINT (as Ctrl-C) and return its output."""
    if proc.poll() is None:
        proc.send_signal(subprocess.signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.stdout.read(), proc.stderr.read()


@contextlib.contextmanager
def running_node(*ros_args, probe_name='probe', module='cocpg_ros.cocpg_node'):
    """
    Run a node process and a probe for the body of a ``with``; yield ``(proc, probe)``.

    On exit the probe closes and the node is stopped with SIGINT; its stderr is kept as
    ``proc.stderr_text`` so that the caller can check ``proc.returncode`` and the output.
    """
    proc = start_node(*ros_args, module=module)
    probe = Probe(probe_name)
    try:
        yield proc, probe
    finally:
        probe.close()
        _, proc.stderr_text = stop_node(proc)


class Probe:
    """A node of the test's own, in its own context, spinning in a background thread."""

    def __init__(self, name='probe'):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._running = True
        self._thread.start()

    def _spin(self):
        while self._running and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def record(self, msg_type, topic, convert, depth=1000):
        """Subscribe to ``topic``; store ``convert(msg)`` with the receive time in a list."""
        out = []

        def cb(msg):
            with self._lock:
                out.append((time.monotonic(), convert(msg)))

        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(msg_type, topic, cb, qos)
        return out

    def snapshot(self, out):
        """Return a copy of a recorded list."""
        with self._lock:
            return list(out)

    def last(self, out):
        """Return the newest entry of a recorded list (None while it is empty)."""
        with self._lock:
            return out[-1] if out else None

    def wait_stamped(self, out, stamp_ns, timeout=20.0, what='samples'):
        """
        Wait until ``out`` (:func:`joint_state` records) has a sample stamped >= ``stamp_ns``.

        A node not on sim time stamps with this machine's system clock (``time.time_ns()``): a
        stretch of the stream chosen by stamps is as long as asked, however late it arrives.
        """
        self.wait_for(lambda: (self.last(out) or (0, (-1,)))[1][0] >= stamp_ns, timeout, what)

    def wait_for(self, predicate, timeout=15.0, what='condition'):
        """Wait until ``predicate()`` is true; fail the test after ``timeout`` s."""
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if predicate():
                return
            time.sleep(0.02)
        raise AssertionError(f'timed out after {timeout:g} s waiting for {what}')

    def call(self, srv_type, name, request, timeout=10.0):
        """Call a service and return its response."""
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=timeout), f'service {name} not available'
        fut = client.call_async(request)
        self.wait_for(fut.done, timeout, f'the response of {name}')
        self.node.destroy_client(client)
        return fut.result()

    def params(self, node_name='cocpg'):
        """Return an AsyncParameterClient for ``node_name`` (what ros2 param set uses)."""
        client = AsyncParameterClient(self.node, node_name)
        assert client.wait_for_services(timeout_sec=10.0), 'parameter services not available'
        return client

    def set_params(self, client, atomically=False, **values):
        """Set parameters; return the list of SetParametersResult."""
        params = [Parameter(k, value=v) for k, v in values.items()]
        fut = (client.set_parameters_atomically(params) if atomically
               else client.set_parameters(params))
        self.wait_for(fut.done, 30.0, 'set_parameters')
        res = fut.result()
        return [res.result] if atomically else list(res.results)

    def get_params(self, client, *names):
        """Return the current values of ``names`` on the remote node."""
        fut = client.get_parameters(list(names))
        self.wait_for(fut.done, 10.0, 'get_parameters')
        return [parameter_value_to_python(v) for v in fut.result().values]

    def close(self):
        """Stop spinning and shut the context down."""
        self._running = False
        self._thread.join(timeout=2.0)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def joint_state(msg):
    """Convert a JointState to (stamp in integer ns, names, positions, velocities)."""
    return (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec, list(msg.name),
            np.array(msg.position), np.array(msg.velocity))


def config_limits():
    """Return the Limits of ``config/cocpg.yaml`` (its rounded values are a little wider)."""
    import yaml
    from cocpg_core.reference import Limits
    with open(CONFIG) as f:
        p = yaml.safe_load(f)['cocpg']['ros__parameters']
    pl = p['position_limits']
    return Limits(lower=tuple(pl[0::2]), upper=tuple(pl[1::2]),
                  max_velocity=tuple(p['max_velocity']),
                  max_acceleration=tuple(p['max_acceleration']))


def assert_safe_stream(received, rate_hz=1000, coverage=0.99, max_gap_s=1.0, limits=None):
    """
    Check a recorded ``~/reference`` stream against what a motor may be sent; return figures.

    ``received`` is what :meth:`Probe.record` stored with :func:`joint_state`.  Every
    sample: finite positions and velocities, within ``limits`` (default: those of
    :func:`config_limits`; the hardening clients only ever narrow them), no step beyond
    ``max_velocity`` for the time between two stamps, the velocity the rate of change of
    the position; stamps increasing on the grid of ``rate_hz`` and at least ``coverage`` of
    the grid present; no pause in the reception longer than ``max_gap_s``.  A re-anchored
    grid (after a stall of the node of more than ``MAX_CATCH_UP_S``) is allowed and counted
    in ``reanchors``.
    """
    lim = limits or config_limits()
    assert len(received) > 2, 'no samples'
    recv = np.array([t for t, _ in received])
    ns = np.array([m[0] for _, m in received], dtype=np.int64)
    pos = np.array([m[2] for _, m in received])
    vel = np.array([m[3] for _, m in received])
    period = 1_000_000_000 // rate_hz
    assert np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)), 'a NaN or an infinity'
    back = np.flatnonzero(np.diff(ns) <= 0)
    assert not len(back), f'stamps must increase: {ns[back[0]]} then {ns[back[0] + 1]} ns'
    # On the grid; a stall of more than MAX_CATCH_UP_S re-anchors it (docs/NODE.md, Timing).
    steps_ns = np.diff(ns)
    anchor = steps_ns % period != 0
    assert np.all(steps_ns[anchor] > MAX_CATCH_UP_S * 1e9), 'a stamp off the grid'
    expected = int(np.sum(np.where(anchor, 1, steps_ns // period))) + 1
    assert len(ns) >= coverage * expected, f'{len(ns)} of {expected} samples'
    lo, hi, vmax = np.array(lim.lower), np.array(lim.upper), np.array(lim.max_velocity)
    out = np.argwhere((pos < lo - 1e-12) | (pos > hi + 1e-12))
    assert not len(out), (f'outside the limits: joint {out[0][1]} at {pos[out[0][0], out[0][1]]} '
                          f'rad, sample {out[0][0]} of {len(pos)}; {len(out)} samples')
    assert np.all(np.abs(vel) <= vmax + 1e-9), f'speed {np.abs(vel).max(axis=0)}'
    dt = np.diff(ns)[:, None] * 1e-9
    steps = np.abs(np.diff(pos, axis=0))
    assert np.all(steps <= vmax * dt + 1e-9), f'largest step {steps.max(axis=0)} rad'
    consecutive = np.diff(ns) == period
    fd = np.diff(pos, axis=0) / dt
    assert np.abs(fd - vel[1:])[consecutive].max() < 1e-6, 'velocity is not dp/dt'
    gap = float(np.diff(recv).max())
    assert gap < max_gap_s, f'no sample for {gap:.2f} s'
    return {'samples': int(len(ns)), 'expected': int(expected), 'max_gap_s': gap,
            'reanchors': int(np.count_nonzero(anchor)),
            'max_step': steps.max(axis=0), 'max_speed': np.abs(vel).max(axis=0)}
