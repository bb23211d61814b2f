"""
cocpg_lifecycle_node over DDS: it publishes only while active.

unconfigured -> configure -> activate (blends in from the start pose) -> ``~/enable`` ->
deactivate (blends to standing, then stops) -> activate -> shutdown (blends out, stops);
nothing is published outside active, commands are refused there, and every active stretch
is a safe stream (``assert_safe_stream``) that starts at the start pose at zero speed.  With
``start_pose: measured`` and no measurement, activate is refused with the reason.
"""

import time

from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
from support.replay import BesideReplay, latest_before, started
from support.ros_helpers import assert_safe_stream, CONFIG, joint_state, Probe
from support.ros_helpers import start_node, stop_node

pytestmark = pytest.mark.ros

MODULE = 'cocpg_ros.lifecycle_node'
STOP_MARGIN_S = 1.0  # cocpg_ros/lifecycle_node.py
STANDING = np.radians([0.0, 0.0, 2.0, 2.0])
TRANSITION_S = 1.0  # transition_time of config/cocpg.yaml


def change(probe, transition):
    """Ask for a lifecycle transition; return (success, seconds the answer took)."""
    t0 = time.monotonic()
    res = probe.call(ChangeState, '/cocpg/change_state',
                     ChangeState.Request(transition=Transition(id=transition)), timeout=20.0)
    return res.success, time.monotonic() - t0


def state(probe):
    return probe.call(GetState, '/cocpg/get_state', GetState.Request()).current_state.id


def stretch(received, t_from, t_to):
    """Return the samples received between two monotonic times."""
    return [(t, m) for t, m in received if t_from <= t <= t_to]


def test_it_publishes_only_while_active_and_every_transition_is_smooth():
    proc = start_node('--params-file', CONFIG, module=MODULE)
    probe = Probe('probe_lifecycle')
    marks = {}
    try:
        ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=20000)
        assert state(probe) == State.PRIMARY_STATE_UNCONFIGURED
        refused = [probe.call(SetBool, '/cocpg/enable', SetBool.Request(data=True)),
                   probe.call(Trigger, '/cocpg/perturb', Trigger.Request())]
        assert change(probe, Transition.TRANSITION_CONFIGURE)[0]
        assert state(probe) == State.PRIMARY_STATE_INACTIVE
        refused.append(probe.call(Trigger, '/cocpg/reset_phase', Trigger.Request()))
        time.sleep(1.0)
        assert not probe.snapshot(ref), 'published before activate'
        for r in refused:
            assert not r.success and 'publishes nothing' in r.message, r.message
        # Activate: standing pose, then into the gait.
        marks['on1'] = time.monotonic()
        ok, _ = change(probe, Transition.TRANSITION_ACTIVATE)
        assert ok and state(probe) == State.PRIMARY_STATE_ACTIVE
        time.sleep(2.5)
        # ~/enable false and true while active: the same blend as deactivate.
        assert probe.call(SetBool, '/cocpg/enable', SetBool.Request(data=False)).success
        time.sleep(1.5)
        assert probe.call(SetBool, '/cocpg/enable', SetBool.Request(data=True)).success
        time.sleep(1.5)
        # Deactivate mid-stride: blends to standing within transition_time (+ margin).
        ok, took = change(probe, Transition.TRANSITION_DEACTIVATE)
        marks['off1'] = time.monotonic()
        assert ok and state(probe) == State.PRIMARY_STATE_INACTIVE
        marks['deactivate_s'] = took
        time.sleep(1.0)
        n_inactive = len(probe.snapshot(ref))
        time.sleep(0.5)
        assert len(probe.snapshot(ref)) == n_inactive, 'published while inactive'
        # Activate again, then shut down from active: blends out too.
        marks['on2'] = time.monotonic()
        assert change(probe, Transition.TRANSITION_ACTIVATE)[0]
        time.sleep(2.5)
        ok, took = change(probe, Transition.TRANSITION_ACTIVE_SHUTDOWN)
        marks['off2'] = time.monotonic()
        marks['shutdown_s'] = took
        assert ok and state(probe) == State.PRIMARY_STATE_FINALIZED
        time.sleep(0.5)
        received = probe.snapshot(ref)
    finally:
        probe.close()
        _, err = stop_node(proc)
    assert proc.returncode == 0 and 'Traceback' not in err, err
    print(f"deactivate took {marks['deactivate_s']:.2f} s, shutdown {marks['shutdown_s']:.2f} s")
    for t_stop in (marks['deactivate_s'], marks['shutdown_s']):
        # The blend, bounded: the node waits at most transition_time + STOP_MARGIN_S; the
        # service round trip adds up to 1 s on this loaded machine.
        assert TRANSITION_S - 0.1 < t_stop < TRANSITION_S + STOP_MARGIN_S + 1.0
    for on, off in (('on1', 'off1'), ('on2', 'off2')):
        run = stretch(received, marks[on], marks[off] + 0.4)
        figures = assert_safe_stream(run, max_gap_s=2.0)
        print(f'{on}..{off}: {figures}')
        first, last = run[0][1], run[-1][1]
        assert np.allclose(first[2], STANDING, atol=1e-9) and np.abs(first[3]).max() < 1e-9
        assert np.allclose(last[2], STANDING, atol=1e-9) and np.abs(last[3]).max() < 1e-6
        pos = np.array([m[2] for _, m in run])
        assert np.degrees(np.ptp(pos[:, 0])) > 20.0  # it walked in between
    # Nothing between the two active stretches.
    gap = stretch(received, marks['off1'] + 0.4, marks['on2'])
    assert not gap, f'{len(gap)} samples while inactive'


def test_measured_start_refuses_to_activate_without_a_measurement_then_starts_there():
    proc = start_node('--params-file', CONFIG, '-p', 'start_pose:=measured', module=MODULE)
    with BesideReplay(proc, 'probe_lifecycle_measured') as run:
        probe = run.probe
        assert change(probe, Transition.TRANSITION_CONFIGURE)[0]
        assert not change(probe, Transition.TRANSITION_ACTIVATE)[0]  # no measurement
        assert state(probe) == State.PRIMARY_STATE_INACTIVE
        probe.wait_for(lambda: any(m and m[0] == b'\x02' and 'no measured joint state' in m[1]
                                   for _, m in probe.snapshot(run.diag)), 5.0,
                       'the ERROR naming the missing measurement')
        run.start_replay()
        probe.wait_for(lambda: len(probe.snapshot(run.meas)) > 1000, 30.0, 'the replay')
        # The probe has the replay; the node may discover the DAQ later (DDS discovery of two
        # processes: 0.1-2.7 s here) and refuses until it has a measurement: ask again, as
        # an operator would.
        for _ in range(10):
            t_on = time.monotonic()
            if change(probe, Transition.TRANSITION_ACTIVATE)[0]:
                break
            time.sleep(0.5)
        else:
            raise AssertionError('activation refused for 5 s with the replay running')
        time.sleep(2.0)
        assert change(probe, Transition.TRANSITION_DEACTIVATE)[0]
        time.sleep(0.5)
    received, measured, err = run.received, run.measured, run.err
    assert proc.returncode == 0 and 'Traceback' not in err, err
    assert 'activate refused: start_pose measured: no measured joint state' in err, err
    assert received and received[0][0] >= t_on
    figures = assert_safe_stream(received, max_gap_s=2.0)
    print(figures)
    stamp, _, pos, vel = received[0][1]
    latest, age = latest_before(measured, stamp)
    diff = np.degrees(np.abs(pos - latest[2])).max()
    # The measurement the node says it took (its log) is one the probe received too.
    first_ns, used_ns, logged = started(err)
    assert abs(first_ns - stamp) < 2000
    ns = np.array([m[0] for _, m in measured], dtype=np.int64)
    j = int(np.argmin(np.abs(ns - used_ns)))
    assert abs(ns[j] - used_ns) < 2000
    used_diff = np.degrees(np.abs(pos - measured[j][1][2])).max()
    print(f'first sample {np.degrees(pos).round(3)} deg; latest measured before it '
          f'{np.degrees(latest[2]).round(3)} deg, {age * 1e3:.2f} ms '
          f'before: {diff:.3f} deg apart; the node took the one {(stamp - used_ns) * 1e-6:.2f} '
          f'ms before ({used_diff:.4f} deg apart)')
    assert used_diff < 1e-3 and np.abs(np.degrees(pos) - logged).max() < 1e-3
    assert np.abs(vel).max() < 1e-9  # the measured pose at zero speed
    # It took the latest it had: its age is the delivery latency, under 20 ms even loaded.
    assert 0 <= stamp - used_ns < 20_000_000
    assert np.allclose(received[-1][1][2], STANDING, atol=1e-9)  # deactivated: standing
