"""
Malformed and implausible measurements are refused before the sync sees them.

cocpg_node with ``sync.enabled`` (omega 0.9 Hz) and the test as the DAQ on
/daq/joint_states, four streams in turn, each a hip swinging at 1.3 Hz that a sync would
follow:

- 4 names and 1 position (the old node took that one value as the right hip and moved
  omega to 1.3 Hz);
- 4 names and 3 positions;
- stamps 10 us apart (a burst far above a DAQ's rate);
- stamps advancing at twice real time.

In each, omega must stay within 1 % of its parameter and /diagnostics must report the
refusals with their own reason (cocpg_ros/measurement_gate.py).
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from support.ros_helpers import CONFIG, Probe, start_node, stop_node

pytestmark = pytest.mark.ros

OMEGA = 0.9
SWING_HZ = 1.3
NAMES = ['right_hip', 'left_hip', 'right_knee', 'left_knee']


def _status(msg):
    for st in msg.status:
        if st.name.startswith('cocpg'):
            return st.level, st.message, {kv.key: kv.value for kv in st.values}
    return None


@pytest.fixture(scope='module')
def bench():
    gen = start_node('--params-file', CONFIG, '-p', 'sync.enabled:=true')
    probe = Probe('probe_measurements')
    sync = probe.record(Float64MultiArray, '/cocpg/sync', lambda m: list(m.data))
    diag = probe.record(DiagnosticArray, '/diagnostics', _status, depth=50)
    pub = probe.node.create_publisher(
        JointState, '/daq/joint_states', QoSProfile(depth=1000,
                                                    reliability=ReliabilityPolicy.RELIABLE))
    try:
        probe.wait_for(lambda: len(probe.snapshot(sync)) > 5, 40.0, 'the sync publishing')
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 20.0, 'the sync subscribing')
        yield probe, pub, sync, diag
    finally:
        probe.close()
        _, err = stop_node(gen)
        assert gen.returncode == 0 and 'Traceback' not in err, err


def _send(pub, seconds, n_positions, stamp_step_s, per_wakeup=1, speed=None):
    """
    Publish a 1.3 Hz hip swing (in stamp time) for ``seconds``.

    Stamps ``stamp_step_s`` apart, or with ``speed`` advancing at ``speed`` times the clock
    however fast this loop runs (on a loaded machine it runs below 1 kHz).
    """
    t0 = time.monotonic()
    stamp0 = time.time_ns()
    k = 0
    while time.monotonic() - t0 < seconds:
        for _ in range(per_wakeup):
            if speed is None:
                ts = stamp0 + int(k * stamp_step_s * 1e9)
            else:
                ts = stamp0 + int(speed * (time.monotonic() - t0) * 1e9)
            phase = 2 * math.pi * SWING_HZ * (ts - stamp0) * 1e-9
            pos = [0.35 * math.sin(phase), -0.35 * math.sin(phase), 0.5, 0.5][:n_positions]
            msg = JointState(name=NAMES, position=pos)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ts, 1_000_000_000)
            pub.publish(msg)
            k += 1
        time.sleep(0.001)
    return k


def _check(probe, sync, diag, t_from, kind, words):
    time.sleep(1.2)  # the next diagnostics
    omegas = [m[0] for t, m in probe.snapshot(sync) if t >= t_from]
    diags = [m for t, m in probe.snapshot(diag) if t >= t_from and m is not None]
    assert omegas and diags
    worst = max(abs(o - OMEGA) for o in omegas)
    level, message, values = diags[-1]
    print(f'{kind}: omega within {worst:.4f} Hz of {OMEGA}; refused '
          f'{values.get("sync_refused_" + kind)}; {message}')
    assert worst <= 0.01 * OMEGA, f'{kind}: omega moved to {OMEGA + worst:.3f} Hz'
    assert int(values.get(f'sync_refused_{kind}', '0')) > 0, values
    refused = [m for _, m, _ in diags if 'measurements refused' in m]
    assert refused and all(w in ' '.join(refused) for w in words), [m for _, m, _ in diags]
    assert level != DiagnosticStatus.OK, message


def test_four_names_and_one_position_leave_omega_at_its_parameter(bench):
    probe, pub, sync, diag = bench
    t_from = time.monotonic()
    _send(pub, 6.0, 1, 0.001)
    _check(probe, sync, diag, t_from, 'malformed', ['4 names and 1 position'])


def test_four_names_and_three_positions_are_refused(bench):
    probe, pub, sync, diag = bench
    t_from = time.monotonic()
    _send(pub, 2.0, 3, 0.001)
    _check(probe, sync, diag, t_from, 'malformed', ['4 names and 3 positions'])


def test_stamps_10_us_apart_are_refused_as_a_burst(bench):
    probe, pub, sync, diag = bench
    t_from = time.monotonic()
    _send(pub, 2.0, 4, 10e-6, per_wakeup=20)
    _check(probe, sync, diag, t_from, 'burst', ['per second, more than a DAQ gives'])


def test_stamps_at_twice_real_time_are_refused(bench):
    probe, pub, sync, diag = bench
    t_from = time.monotonic()
    _send(pub, 4.0, 4, None, speed=2.0)
    _check(probe, sync, diag, t_from, 'ahead_of_time', ['ahead of the clock'])
