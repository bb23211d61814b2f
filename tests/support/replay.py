"""A node with ``start_pose: measured`` beside a replay (daq_node): what a probe records."""

import re

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from sensor_msgs.msg import JointState
from support.ros_helpers import joint_state, Probe, start_node, stop_node

# The node's log line when it starts from the measured pose (cocpg_ros/start_pose.py).
START_LINE = re.compile(r'publishing from the measured pose \(([^)]*) deg; measurement stamped '
                        r'([0-9.]+) s, ([0-9.-]+) ms before the first sample, stamped '
                        r'([0-9.]+) s\)')


def started(err):
    """Return (first sample stamp ns, measurement stamp ns, pose deg) from a node's log."""
    m = START_LINE.search(err)
    assert m, f'no start line in the log: {err}'
    pose = [float(x.split()[-1]) for x in m.group(1).split(', ')]
    return round(float(m.group(4)) * 1e9), round(float(m.group(2)) * 1e9), np.array(pose)


def cocpg_status(msg):
    """Return (level, message) of the cocpg node's status in a DiagnosticArray, else None."""
    for st in msg.status:
        if st.name.startswith('cocpg'):
            return st.level, st.message
    return None


def latest_before(measured, stamp_ns):
    """Return the latest measured sample stamped at or before ``stamp_ns``, and its age (s)."""
    ns = np.array([m[0] for _, m in measured], dtype=np.int64)
    i = int(np.searchsorted(ns, stamp_ns, side='right')) - 1
    assert i >= 0, 'no measurement before the first sample'
    return measured[i][1], (stamp_ns - ns[i]) * 1e-9


class BesideReplay:
    """
    A probe beside a node process and a replay, for the body of a ``with``.

    It records ``/cocpg/reference`` (``ref``), the replay's ``/daq/joint_states``
    (``meas``), both with :func:`joint_state`, and the node's status from ``/diagnostics``
    (``diag``, :func:`cocpg_status`).  :meth:`start_replay` starts the replay (``daq``);
    ``node`` is the node process (a test that restarts the node sets it to the new one).
    On exit the recorded streams are kept as ``received`` and ``measured``, the probe
    closes, the replay and the node stop (SIGINT), and the node's output is ``out``, ``err``.
    """

    def __init__(self, node, probe_name, daq=None):
        self.node, self.daq = node, daq
        try:
            self.probe = Probe(probe_name)
        except BaseException:
            self._stop_processes()
            raise
        self.ref = self.probe.record(JointState, '/cocpg/reference', joint_state, depth=20000)
        self.meas = self.probe.record(JointState, '/daq/joint_states', joint_state, depth=20000)
        self.diag = self.probe.record(DiagnosticArray, '/diagnostics', cocpg_status, depth=50)

    def start_replay(self):
        """Start daq_node with its defaults (the shipped GaitPrint bag at 1 kHz)."""
        self.daq = start_node(module='cocpg_ros.daq_node')

    def _stop_processes(self):
        if self.daq is not None:
            stop_node(self.daq)
        self.out, self.err = stop_node(self.node)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.received = self.probe.snapshot(self.ref)
        self.measured = self.probe.snapshot(self.meas)
        self.probe.close()
        self._stop_processes()
        return False
