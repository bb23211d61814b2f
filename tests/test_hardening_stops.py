"""
A stop always gets through: behind calibrations, behind a flood of calls, on Ctrl-C.

One cocpg_node (config/cocpg.yaml: transition_time 1 s, walking from the start) for the
module, in this order:

1. four shape changes at corners of the shape ranges are sent at once (each needs a
   calibration of seconds, cocpg_ros/calibration.py); ``~/enable false`` right behind them
   must be answered within ``ANSWER_S`` and the reference must stand within
   transition_time + 1 s;
2. another process sends 1000 ``~/reset_phase`` calls within one second; ``~/enable false``
   in the middle of it: the same bounds;
3. a node of its own, walking, four corner shape changes pending, SIGINT: the process
   exits within ``EXIT_S``, and its last sample stands still at the standing pose.
"""

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool
from support.paths import SUPPORT
from support.ros_helpers import CONFIG, joint_state, node_env, Probe, start_node, stop_node

pytestmark = pytest.mark.ros

ANSWER_S = 1.0
TRANSITION_S = 1.0  # config/cocpg.yaml
EXIT_S = 3.0
STANDING = np.radians([0.0, 0.0, 2.0, 2.0])  # config/cocpg.yaml standing_pose
# Corners of the shape ranges (cocpg_core/params.py): new shapes, seconds of calibration each.
CORNERS = [{'a': 3.0, 'c': -6.0, 'gamma': 0.005, 'sigma': -4.0, 'k': 0.3},
           {'a': 7.0, 'c': -2.0, 'gamma': 0.005, 'sigma': -0.25, 'k': 1.5},
           {'a': 3.0, 'c': -2.0, 'gamma': 0.05, 'sigma': -4.0, 'k': 1.5},
           {'a': 7.0, 'c': -6.0, 'gamma': 0.005, 'sigma': -0.25, 'k': 0.3}]


@pytest.fixture(scope='module')
def node():
    proc = start_node('--params-file', CONFIG)
    probe = Probe('stops_probe')
    ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=5000)
    params = probe.params('cocpg')
    probe.wait_for(lambda: len(probe.snapshot(ref)) > 500, 40.0, 'the reference stream')
    try:
        yield proc, probe, ref, params
    finally:
        probe.close()
        stop_node(proc)


def send_corners(probe, params):
    """Send the four corner shapes as four set calls at once; do not wait for them."""
    return [params.set_parameters([Parameter(k, value=v) for k, v in c.items()])
            for c in CORNERS]


def enable(probe, value):
    t0 = time.monotonic()
    res = probe.call(SetBool, '/cocpg/enable', SetBool.Request(data=value), timeout=30.0)
    return time.monotonic() - t0, res


def stands_after(probe, ref, t_request_ns, what):
    """
    Return the seconds from ``t_request_ns`` (system clock) until the stream stood still.

    By the samples' stamps (the node stamps with the system clock), so that a probe that
    receives late on a loaded machine does not count against the node.
    """
    limit = TRANSITION_S + 1.0
    probe.wait_stamped(ref, t_request_ns + int(limit * 1e9), 30.0, f'samples ({what})')
    samples = [s for _, s in probe.snapshot(ref) if t_request_ns <= s[0]]
    for s in samples:
        if np.max(np.abs(s[2] - STANDING)) < 1e-5 and np.max(np.abs(s[3])) < 1e-3:
            assert (s[0] - t_request_ns) * 1e-9 <= limit, (
                f'{what}: standing only {(s[0] - t_request_ns) * 1e-9:.2f} s after the request')
            return (s[0] - t_request_ns) * 1e-9
    last = samples[-1]
    raise AssertionError(f'{what}: not standing {limit:g} s after the request: last '
                         f'position {np.degrees(last[2]).round(3)} deg, speed '
                         f'{np.abs(last[3]).max():.4f} rad/s')


def test_enable_false_gets_through_four_corner_calibrations(node):
    proc, probe, ref, params = node
    pending = send_corners(probe, params)
    time.sleep(0.3)  # the first calibration is under way
    t_request = time.time_ns()
    answer_s, res = enable(probe, False)
    print(f'behind 4 corner calibrations: answered after {answer_s:.3f} s: {res.message}')
    assert res.success, res.message
    assert answer_s <= ANSWER_S, f'~/enable false answered after {answer_s:.2f} s'
    stood = stands_after(probe, ref, t_request, 'behind calibrations')
    print(f'standing {stood:.3f} s after the request')
    probe.wait_for(lambda: all(f.done() for f in pending), 60.0, 'the shape changes')
    answer_s, res = enable(probe, True)
    assert res.success, res.message


def test_enable_false_gets_through_a_flood_of_1000_calls(node):
    proc, probe, ref, params = node
    flood = subprocess.Popen([sys.executable, os.path.join(SUPPORT, 'flood_client.py'),
                              '/cocpg/reset_phase', 'trigger', '1000'], env=node_env(),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert flood.stdout.readline().strip() == 'ready', flood.stderr.read()
        time.sleep(0.4)  # 400 calls queued
        t_request = time.time_ns()
        answer_s, res = enable(probe, False)
        print(f'behind a flood of 1000 calls: answered after {answer_s:.3f} s: '
              f'{res.message}')
        assert res.success, res.message
        assert answer_s <= ANSWER_S, f'~/enable false answered after {answer_s:.2f} s'
        stood = stands_after(probe, ref, t_request, 'behind a flood')
        print(f'standing {stood:.3f} s after the request')
        out, err = flood.communicate(timeout=60)
        print('flood:', out.strip())
    finally:
        if flood.poll() is None:
            flood.kill()
            flood.communicate()
    answer_s, res = enable(probe, True)
    assert res.success, res.message


def test_sigint_with_calibrations_pending_exits_standing(node, tmp_path):
    _, probe, _, _ = node
    # A node of its own (namespace /sigint), with nothing queued from the tests before.
    config = tmp_path / 'cocpg.yaml'
    config.write_text(open(CONFIG).read().replace('\ncocpg:\n', '\n/**:\n'))
    proc = start_node('--params-file', str(config), '-r', '__ns:=/sigint')
    try:
        ref = probe.record(JointState, '/sigint/cocpg/reference', joint_state, depth=5000)
        params = probe.params('/sigint/cocpg')
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 2000, 40.0, 'the reference stream')
        last = probe.last(ref)[1]
        assert np.max(np.abs(last[3])) > 0.05, 'not walking before the SIGINT'
        send_corners(probe, params)
        time.sleep(0.3)
        t_signal = time.monotonic()
        t_signal_ns = time.time_ns()
        proc.send_signal(subprocess.signal.SIGINT)
        try:
            proc.wait(timeout=30.0)
        except subprocess.TimeoutExpired:
            pass
        exit_s = time.monotonic() - t_signal
        time.sleep(0.2)
    finally:
        _, err = stop_node(proc)
    samples = [s for _, s in probe.snapshot(ref) if s[0] >= t_signal_ns]
    print(f'SIGINT with calibrations pending: exit after {exit_s:.3f} s, '
          f'{len(samples)} samples after it')
    assert proc.returncode == 0, f'exit status {proc.returncode}: {err[-2000:]}'
    assert exit_s <= EXIT_S, f'exited {exit_s:.2f} s after SIGINT'
    assert samples, 'no samples after SIGINT'
    last = samples[-1]
    assert np.max(np.abs(last[2] - STANDING)) < 1e-4 and np.max(np.abs(last[3])) < 1e-3, (
        f'the last sample does not stand: {np.degrees(last[2]).round(3)} deg, '
        f'{np.abs(last[3]).max():.4f} rad/s')
