"""
Stopping by signal, with real processes: Ctrl-C and SIGTERM end cleanly.

A terminal's Ctrl-C is a SIGINT to the whole process group (the node, its calibration
worker, multiprocessing's resource tracker); under ``ros2 launch`` launch sends the node a
second SIGINT within milliseconds.  cocpg_node blends to the standing pose within at most
2 s first, publishing all along and within its limits; daq_node stops at once; the recorder
with ``--linger`` records on until the generator is gone.  Every process exits with status 0
and without a traceback.  The ros2 launch / ros2 run variants are in tests/test_launch.py.
"""

import contextlib
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from support.bags import read_stamps
from support.paths import ROOT
from support.ros_helpers import assert_safe_stream, CONFIG, joint_state, node_env, Probe

pytestmark = pytest.mark.ros

STANDING_RAD = np.radians([0.0, 0.0, 2.0, 2.0])  # config/cocpg.yaml standing_pose
STOP_SLACK_S = 2.9  # beyond the blend: its 0.5 s of slack and the teardown, under load (s)


def start(*args, module='cocpg_ros.cocpg_node', group=0):
    """Start ``python -m module *args`` in process group ``group`` (0: a new one)."""
    return subprocess.Popen([sys.executable, '-m', module, *args], cwd=ROOT, env=node_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            process_group=group)


def finish(proc, timeout=15.0):
    """Wait for ``proc`` (killed after ``timeout``); return (seconds waited, stdout, stderr)."""
    t0 = time.monotonic()
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f'still running {timeout:g} s after the signal: {err[-2000:]}')
    return time.monotonic() - t0, out, err


def assert_clean(proc, err, what):
    assert proc.returncode == 0, f'{what}: exit status {proc.returncode}: {err[-3000:]}'
    assert 'Traceback' not in err and 'KeyboardInterrupt' not in err, f'{what}: {err[-3000:]}'


def walking(probe, ref, timeout=30.0):
    """Wait until the reference has been walking for a while (past the blend-in)."""
    probe.wait_for(lambda: len(probe.snapshot(ref)) > 1500, timeout, 'the reference')
    time.sleep(0.5)


@contextlib.contextmanager
def walking_node(probe_name):
    """
    Start cocpg_node (transition_time 5 s) and a probe recording its reference.

    Yields ``(node, probe, ref)`` once it walks; on exit the probe closes and a node still
    running is killed.
    """
    node = start('--ros-args', '--params-file', CONFIG, '-p', 'transition_time:=5.0')
    probe = Probe(probe_name)
    try:
        ref = probe.record(JointState, '/cocpg/reference', joint_state)
        walking(probe, ref)
        yield node, probe, ref
    finally:
        probe.close()
        if node.poll() is None:
            node.kill()


def test_cocpg_node_blends_to_standing_on_sigterm_within_2_s_then_exits_cleanly():
    # transition_time 5 s: the blend is capped at 2 s.  (SIGINT, from a terminal and from
    # launch at once: the recorder test below; ros2 launch: tests/test_launch.py.)
    with walking_node('probe_signals') as (node, probe, ref):
        t_sig = time.monotonic()
        node.send_signal(signal.SIGTERM)
        waited, _, err = finish(node)
        time.sleep(0.2)  # the last samples in flight
        got = probe.snapshot(ref)
    assert_clean(node, err, 'cocpg_node')
    assert 'blending to standing over 2 s' in err
    # Bounded: the blend, then the teardown (seconds on a loaded 2-core machine); inside the
    # 5 s after which ros2 launch would escalate.
    assert waited < 2.0 + STOP_SLACK_S, f'stopped {waited:.2f} s after the signal'
    assert_blend_to_standing(got, t_sig, 2.0)


def assert_blend_to_standing(got, t_sig, blend):
    """Check: walking at ``t_sig``, published all along the blend, standing at the end, safe."""
    after = [m for t, m in got if t > t_sig]
    recv_after = np.array([t for t, _ in got if t > t_sig]) - t_sig
    pos = np.array([m[2] for m in after])
    assert np.abs(pos[0] - STANDING_RAD).max() > np.radians(3.0), 'was not walking'
    np.testing.assert_allclose(pos[-1], STANDING_RAD, atol=np.radians(0.05))
    # (A pause in reception is a stall of either process on a loaded machine: the samples
    # are all there, assert_safe_stream checks their grid.)
    assert recv_after[-1] > 0.9 * blend and np.diff(recv_after).max() < 1.0, (
        f'published for {recv_after[-1]:.2f} s after the signal, largest pause '
        f'{np.diff(recv_after).max():.3f} s')
    # No step beyond max_velocity / rate_hz, finite, on the grid, within the limits.
    assert_safe_stream(got)


def test_a_second_signal_after_a_second_stops_the_blend_at_once():
    with walking_node('probe_signals2') as (node, probe, ref):
        node.send_signal(signal.SIGINT)
        time.sleep(1.3)  # the blend (capped at 2 s) is under way
        t_second = time.monotonic()
        node.send_signal(signal.SIGINT)
        waited, _, err = finish(node)
        time.sleep(0.2)
        got = probe.snapshot(ref)
    assert_clean(node, err, 'cocpg_node')
    assert 'SIGINT during the orderly stop: stopping now' in err
    # The blend is cut where it was: publishing ends at once, short of the standing pose.
    last_recv, last = got[-1]
    assert last_recv - t_second < 1.0, f'published {last_recv - t_second:.2f} s on'
    assert np.abs(last[2] - STANDING_RAD).max() > np.radians(0.5)
    assert waited < 3.0, f'exited {waited:.2f} s after the second signal'
    assert_safe_stream(got)


def test_daq_node_stops_at_once_and_cleanly_on_sigterm():
    sig = 'SIGTERM'  # SIGINT: ros2 run in tests/test_launch.py
    node = start('--ros-args', module='cocpg_ros.daq_node')
    probe = Probe('probe_daq_signals')
    try:
        meas = probe.record(JointState, '/daq/joint_states', joint_state)
        probe.wait_for(lambda: len(probe.snapshot(meas)) > 500, 30.0, 'the replay')
        os.killpg(node.pid, getattr(signal, sig))
        waited, _, err = finish(node)
    finally:
        probe.close()
    assert_clean(node, err, 'daq_node')
    assert waited < 3.0, f'stopped {waited:.2f} s after the signal'


def test_ctrl_c_twice_blends_and_the_recorder_keeps_the_blend_to_standing(tmp_path):
    # Both in one process group, stopped as a terminal does: the generator blends to
    # standing and exits; the recorder records until the generator's topics are gone.
    node = start('--ros-args', '--params-file', CONFIG)
    out = tmp_path / 'bag'
    rec = start('record', '-o', str(out), '--linger', '4', '/cocpg/reference',
                module='cocpg_ros.cli', group=node.pid)
    probe = Probe('probe_rec_signals')
    try:
        ref = probe.record(JointState, '/cocpg/reference', joint_state)
        walking(probe, ref)
        time.sleep(1.0)  # the recorder subscribes within half a second of the topic
        t_sig = time.monotonic()
        os.killpg(node.pid, signal.SIGINT)  # the terminal: the whole group
        node.send_signal(signal.SIGINT)  # launch: the node again, milliseconds later
        stopped, _, err = finish(node)
        waited, out_text, rec_err = finish(rec)
        time.sleep(0.2)
        got = probe.snapshot(ref)
    finally:
        probe.close()
        for p in (node, rec):
            if p.poll() is None:
                p.kill()
    assert_clean(node, err, 'cocpg_node')
    assert_clean(rec, rec_err, 'cocpg record')
    assert stopped < 1.0 + STOP_SLACK_S, f'the generator stopped {stopped:.2f} s after it'
    assert_blend_to_standing(got, t_sig, 1.0)  # the repeat did not cut it short
    assert waited < 3.0, f'the recorder stopped {waited:.2f} s after the generator'
    assert 'wrote' in out_text
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    ts = get_typestore(Stores.ROS2_JAZZY)
    with Reader(str(out)) as reader:
        pos = np.array([ts.deserialize_cdr(raw, c.msgtype).position
                        for c, _, raw in reader.messages()])
    stamps, _ = read_stamps(str(out), '/cocpg/reference')
    assert len(pos) > 1000 and np.all(np.diff(stamps) > 0)
    # The bag ends where the generator ended: at the standing pose.
    np.testing.assert_allclose(pos[-1], STANDING_RAD, atol=np.radians(0.05))


def test_a_node_on_sim_time_without_clock_says_what_it_waits_for_once():
    node = start('--ros-args', '--params-file', CONFIG, '-p', 'use_sim_time:=true')
    probe = Probe('probe_clock')
    try:
        ref = probe.record(JointState, '/cocpg/reference', joint_state)
        time.sleep(6.0)  # the notice comes after 2 s without /clock
        os.killpg(node.pid, signal.SIGINT)
        waited, _, err = finish(node)
        got = probe.snapshot(ref)
    finally:
        probe.close()
    assert_clean(node, err, 'cocpg_node')
    # At most the sample of time 0 (the clock stands there): nothing follows it.
    assert len(got) <= 1 and all(m[0] == 0 for _, m in got), f'{len(got)} samples'
    assert err.count('waiting for /clock') == 1, err
    assert 'use_sim_time is true' in err and '0 publisher(s) on /clock' in err
    assert waited < 3.0  # nothing was published, so there is nothing to blend


def test_exit_now_flushes_and_skips_the_finalization():
    # A node's process ends at once after its stop: what it printed is out, and nothing of
    # the interpreter's finalization (atexit handlers, where a stop was seen to hang) runs.
    code = ('import atexit, sys, time\n'
            'from cocpg_ros.stop_signals import exit_now\n'
            'atexit.register(lambda: time.sleep(30))\n'
            'print("stopped", end="")\n'
            'sys.stderr.write("to stderr")\n'
            'exit_now(3)\n')
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                         text=True, timeout=20, env=dict(os.environ, PYTHONPATH=ROOT))
    assert time.monotonic() - t0 < 15.0  # the atexit handler's 30 s sleep never ran
    assert out.returncode == 3
    assert out.stdout == 'stopped' and out.stderr == 'to stderr'
