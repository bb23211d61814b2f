"""
The controller-ready outputs with real nodes: ~/trajectory, the lean mode, preview_follower.

One cocpg_node with ``trajectory.enabled`` and the example controller (preview_follower) as
processes, a probe recording ``~/reference``, ``~/trajectory`` and the follower's
``~/command``; then one lean node (``publish_reference: false``).
"""

import subprocess
import sys
import time

from cocpg_ros.node_params import PARAMS
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool
from support.ros_helpers import config_limits, joint_state, node_env, Probe, start_node, stop_node
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.ros

POS_TOL = np.radians(0.2)  # rad: the preview against the later reference
VEL_TOL = 0.02  # rad/s
STEP_NS = 10_000_000
STANDING = np.radians([0.0, 0.0, 2.0, 2.0])


def preview(msg):
    """Convert a JointTrajectory to (stamp ns, point times ns, P, V, A, names)."""
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    times = np.array([p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec
                      for p in msg.points], dtype=np.int64)
    return (stamp, times, np.array([p.positions for p in msg.points]),
            np.array([p.velocities for p in msg.points]),
            np.array([p.accelerations for p in msg.points]), list(msg.joint_names))


def compare(previews, reference, since_ns=0):
    """Return (messages compared, points compared, max position error, max speed error)."""
    samples = {m[0]: (m[2], m[3]) for _, m in reference}
    last = max(samples)
    n_msg = n_pts = 0
    err_p = err_v = 0.0
    for _, (stamp, times, pos, vel, _acc, _names) in previews:
        if stamp < since_ns or stamp + times[-1] > last:
            continue
        n_msg += 1
        for k, t in enumerate(times):
            got = samples.get(stamp + int(t))
            if got is None:
                continue  # a sample lost on the way (the probe's reception)
            n_pts += 1
            err_p = max(err_p, float(np.abs(got[0] - pos[k]).max()))
            err_v = max(err_v, float(np.abs(got[1] - vel[k]).max()))
    return n_msg, n_pts, err_p, err_v


def caught_up(probe, rec, until_ns=None):
    """
    Wait until the recorded reference reaches the end of the previews (or ``until_ns``).

    On a loaded machine the probe takes the 1 kHz stream later than the 100 Hz previews.
    """
    traj = probe.snapshot(rec['traj'])
    if until_ns is None:
        until_ns = traj[-1][1][0] + int(traj[-1][1][1][-1])
    probe.wait_stamped(rec['ref'], until_ns, timeout=30.0, what='the reference to catch up')
    return probe.snapshot(rec['ref']), traj


def assert_within(previews, limits, what):
    """Every point of every preview within the position, speed and acceleration limits."""
    lo, hi = np.array(limits.lower), np.array(limits.upper)
    vmax, amax = np.array(limits.max_velocity), np.array(limits.max_acceleration)
    for _, (stamp, _t, pos, vel, acc, _n) in previews:
        assert np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)) and np.all(np.isfinite(acc))
        assert np.all(pos >= lo - 1e-12) and np.all(pos <= hi + 1e-12), (what, stamp, pos)
        assert np.all(np.abs(vel) <= vmax + 1e-9), (what, stamp, np.abs(vel).max(axis=0))
        assert np.all(np.abs(acc) <= amax + 1e-9), (what, stamp, np.abs(acc).max(axis=0))


@pytest.fixture(scope='class')
def preview_node():
    """cocpg_node with the preview, preview_follower beside it, and a recording probe."""
    proc = start_node('-p', 'trajectory.enabled:=true')
    follower = subprocess.Popen(
        [sys.executable, '-m', 'cocpg_ros.preview_follower', '--ros-args', '-r',
         'trajectory:=/cocpg/trajectory', '-p', 'rate_hz:=500.0'],
        env=node_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    probe = Probe('probe_trajectory')
    rec = {'ref': probe.record(JointState, '/cocpg/reference', joint_state, depth=5000),
           'traj': probe.record(JointTrajectory, '/cocpg/trajectory', preview),
           'cmd': probe.record(JointState, '/preview_follower/command', joint_state,
                               depth=5000)}
    try:
        probe.wait_for(lambda: len(probe.snapshot(rec['traj'])) > 150
                       and len(probe.snapshot(rec['cmd'])) > 500, 60.0, 'previews and commands')
        yield proc, probe, rec
    finally:
        probe.close()
        stop_node(follower)
        out, err = stop_node(proc)
        assert proc.returncode == 0, err[-3000:]


class TestPreview:
    """One node with the preview and the follower, shared by these tests (in this order)."""

    def test_every_preview_reaches_0_19_s_at_100_hz_and_matches_the_later_reference(
            self, preview_node):
        proc, probe, rec = preview_node
        ref, traj = caught_up(probe, rec)
        stamps = np.array([m[0] for _, m in traj])
        steps = np.diff(stamps)
        assert np.median(steps) == STEP_NS and np.mean(steps == STEP_NS) > 0.95, steps
        for _, (stamp, times, pos, vel, acc, names) in traj:
            assert times[0] == 0 and times[-1] >= 190_000_000, times
            assert pos.shape == vel.shape == acc.shape == (len(times), 4)
            assert names == list(PARAMS['joint_names'].default)
        # Nothing changes after the start (the blend-in is a transition in flight, previewed).
        n_msg, n_pts, err_p, err_v = compare(traj, ref)
        assert n_msg > 50 and n_pts > 500, (n_msg, n_pts)
        assert err_p <= POS_TOL and err_v <= VEL_TOL, (np.degrees(err_p), err_v)
        assert_within(traj, config_limits(), 'default limits')

    def test_the_example_controller_tracks_the_1_khz_reference_within_0_2_deg(self, preview_node):
        proc, probe, rec = preview_node
        ref, cmd = probe.snapshot(rec['ref']), probe.snapshot(rec['cmd'])
        t_ref = np.array([m[0] for _, m in ref], dtype=np.int64)
        p_ref = np.array([m[2] for _, m in ref])
        t_cmd = np.array([m[0] for _, m in cmd], dtype=np.int64)
        p_cmd = np.array([m[2] for _, m in cmd])
        inside = (t_cmd >= t_ref[0]) & (t_cmd <= t_ref[-1])
        # Not inside a gap of the reference (the node stalled on a loaded machine, or the probe
        # lost samples): no reference there to compare with.
        k = np.clip(np.searchsorted(t_ref, t_cmd), 1, len(t_ref) - 1)
        inside &= (t_ref[k] - t_ref[k - 1]) <= 1_000_000
        assert inside.sum() > 200, inside.sum()
        # The reference between its 1 ms samples, linearly (its curvature over 1 ms: < 1e-4 deg).
        want = np.column_stack([np.interp(t_cmd[inside], t_ref, p_ref[:, j]) for j in range(4)])
        err = np.abs(p_cmd[inside] - want).max()
        assert err <= POS_TOL, np.degrees(err)

    def test_after_a_change_later_previews_supersede_and_stay_within_the_new_limits(
            self, preview_node):
        proc, probe, rec = preview_node
        client = probe.params()
        narrowed = [3.0, 3.0, 8.0, 8.0]
        results = probe.set_params(client, omega=1.25, max_velocity=narrowed)
        assert all(r.successful for r in results), results
        applied_ns = time.time_ns()  # the answer comes once the sample thread applied them
        probe.wait_for(lambda: (probe.last(rec['traj']) or (0, (0,)))[1][0]
                       > applied_ns + 1_500_000_000, 30.0, 'previews after the change')
        ref, traj = caught_up(probe, rec)
        after = [m for m in traj if m[1][0] >= applied_ns + STEP_NS]
        assert len(after) > 50, len(after)
        n_msg, n_pts, err_p, err_v = compare(after, ref)
        assert n_msg > 30, n_msg
        assert err_p <= POS_TOL and err_v <= VEL_TOL, (np.degrees(err_p), err_v)
        lim = config_limits()
        assert_within(traj, lim, 'before and after')
        from cocpg_core.reference import Limits
        assert_within(after, Limits(lim.lower, lim.upper, tuple(narrowed), lim.max_acceleration),
                      'narrowed max_velocity')


@pytest.fixture(scope='module')
def lean_node():
    """Run a lean cocpg_node (publish_reference false) with the preview and ~/commands."""
    proc = start_node('-p', 'trajectory.enabled:=true', '-p', 'publish_reference:=false',
                      '-p', 'publish_forward_command:=true')
    probe = Probe('probe_lean')
    rec = {'ref': probe.record(JointState, '/cocpg/reference', joint_state),
           'traj': probe.record(JointTrajectory, '/cocpg/trajectory', preview),
           'cmd': probe.record(Float64MultiArray, '/cocpg/commands', lambda m: list(m.data))}
    try:
        probe.wait_for(lambda: len(probe.snapshot(rec['traj'])) > 150, 60.0, 'previews')
        yield proc, probe, rec
    finally:
        probe.close()
        out, err = stop_node(proc)
        assert proc.returncode == 0, err[-3000:]


def test_lean_publishes_no_reference_and_its_previews_are_continuous_and_stop(lean_node):
    proc, probe, rec = lean_node
    # (The graph may still show the previous node of this module for a moment.)
    probe.wait_for(lambda: probe.node.count_publishers('/cocpg/reference') == 0
                   and probe.node.count_publishers('/cocpg/phase') == 0, 10.0,
                   'no publisher of ~/reference and ~/phase')
    ok = probe.call(SetBool, '/cocpg/enable', SetBool.Request(data=False))
    assert ok.success, ok.message
    stop_ns = time.time_ns()
    # transition_time 1 s, and the last previews' horizons
    probe.wait_for(lambda: (probe.last(rec['traj']) or (0, (0,)))[1][0]
                   > stop_ns + 1_600_000_000, 30.0, 'previews 1.6 s after the stop')
    traj = probe.snapshot(rec['traj'])
    assert not probe.snapshot(rec['ref']), 'a sample on ~/reference in lean mode'
    assert len(probe.snapshot(rec['cmd'])) > 150, 'no ~/commands'
    stamps = np.array([m[0] for _, m in traj])
    assert np.median(np.diff(stamps)) == STEP_NS
    # Continuity: each message's first point is the previous message's second (the same
    # sample), unless a command came between them; and no step beyond max_velocity.
    lim = config_limits()
    first = np.array([m[2][0] for _, m in traj])
    dt = np.diff(stamps)[:, None] * 1e-9
    assert np.all(np.abs(np.diff(first, axis=0)) <= np.array(lim.max_velocity) * dt + 1e-9)
    same = [np.array_equal(a[1][2][1], b[1][2][0]) for a, b in zip(traj, traj[1:])
            if b[1][0] - a[1][0] == STEP_NS]
    assert np.mean(same) > 0.95, np.mean(same)
    assert_within(traj, lim, 'lean')
    # The stop: a blend to standing, previewed; it ends standing still.
    last = traj[-1][1]
    assert last[0] > stop_ns + 1_500_000_000
    np.testing.assert_allclose(last[2], np.tile(STANDING, (len(last[1]), 1)), atol=1e-6)
    np.testing.assert_allclose(last[3], 0.0, atol=1e-6)
