"""Helpers for the ROS tests: start the node as its own process, and a probe that listens."""

import contextlib
import os
import subprocess
import sys
import threading
import time

from conftest import ROOT
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy

CONFIG = os.path.join(ROOT, 'config', 'cocpg.yaml')


def node_env():
    """Return the environment for a node process: the repository on PYTHONPATH."""
    return dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get('PYTHONPATH', ''))


def start_node(*ros_args, module='cocpg_ros.cocpg_node'):
    """Start a node process with ``--ros-args *ros_args``; stdout and stderr are captured."""
    cmd = [sys.executable, '-m', module, '--ros-args', *ros_args]
    return subprocess.Popen(cmd, env=node_env(), stdout=subprocess.PIPE,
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
