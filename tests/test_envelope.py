"""
The envelope over DDS: live changes of the limits may only narrow them.

``position_limits``, ``max_velocity`` and ``max_acceleration`` set live to anything wider
than in force are refused with the reason and change nothing; a narrowing below the current
motion is applied by braking within ``max_acceleration`` (cocpg_core/limits.py); widening
takes a restart, or ``allow_widening_limits: true`` (read-only) at start.
"""

import time

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from support.ros_helpers import assert_safe_stream, CONFIG, config_limits
from support.ros_helpers import joint_state, running_node

pytestmark = pytest.mark.ros

KNEE_NARROW = 2.0  # rad/s, well below the default gait's 8.2 rad/s knee peak


def test_allow_widening_limits_lets_a_bench_widen_them_live():
    # First in the file: the module's node (below) is not running yet (both are /cocpg).
    lim = config_limits()
    with running_node('--params-file', CONFIG, '-p', 'allow_widening_limits:=true',
                      probe_name='probe_widen') as (proc, probe):
        ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=20000)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 500, 20.0, 'the first references')
        client = probe.params()
        narrow = [1.0, 1.0, 2.0, 2.0]
        assert probe.set_params(client, max_velocity=narrow)[0].successful
        time.sleep(0.5)
        res = probe.set_params(client, max_velocity=list(lim.max_velocity))[0]
        assert res.successful, res.reason
        time.sleep(1.0)
        got = probe.snapshot(ref)
    assert proc.returncode == 0 and 'Traceback' not in proc.stderr_text, proc.stderr_text
    assert_safe_stream(got)
    vel = np.array([m[3] for _, m in got[-800:]])
    assert np.abs(vel[:, 2:]).max() > 2.0 + 1.0  # the gait runs at full speed again


@pytest.fixture(scope='module')
def node():
    with running_node('--params-file', CONFIG, probe_name='probe_envelope') as (proc, probe):
        ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=20000)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 1500, 20.0, 'the first references')
        yield {'proc': proc, 'probe': probe, 'ref': ref, 'client': probe.params()}
    assert proc.returncode == 0 and 'Traceback' not in proc.stderr_text, proc.stderr_text


@pytest.mark.parametrize('name, change, words', [
    ('max_velocity', lambda v: [v[0] + 1.0] + v[1:], 'max_velocity of right_hip'),
    ('max_acceleration', lambda v: v[:3] + [v[3] * 2], 'max_acceleration of left_knee'),
    ('position_limits', lambda v: [v[0] - 0.1] + v[1:], 'position_limits lower of right_hip'),
    ('position_limits', lambda v: v[:7] + [v[7] + 0.1], 'position_limits upper of left_knee'),
])
def test_a_live_widening_is_refused_naming_the_bound_and_changes_nothing(
        node, name, change, words):
    probe, client = node['probe'], node['client']
    before = list(probe.get_params(client, name)[0])
    res = probe.set_params(client, **{name: change(before)})[0]
    assert not res.successful
    assert 'may only narrow' in res.reason and words in res.reason, res.reason
    assert 'restart' in res.reason and 'allow_widening_limits' in res.reason
    assert list(probe.get_params(client, name)[0]) == before


def test_allow_widening_limits_is_read_only(node):
    probe, client = node['probe'], node['client']
    res = probe.set_params(client, allow_widening_limits=True)[0]
    assert not res.successful and 'read-only' in res.reason.lower(), res.reason


def test_a_narrowing_below_the_motion_brakes_within_the_acceleration_then_holds(node):
    probe, client = node['probe'], node['client']
    vmax = list(probe.get_params(client, 'max_velocity')[0])
    amax = np.array(probe.get_params(client, 'max_acceleration')[0])
    t_set = time.monotonic()
    res = probe.set_params(client, max_velocity=vmax[:2] + [KNEE_NARROW, KNEE_NARROW])[0]
    assert res.successful, res.reason
    # 2 s: after the 0.6 s below, more than a whole stride (1.1 s), the knee's fastest
    # swing included, in which it must hold the narrowed speed.
    time.sleep(2.0)
    got = [(t, m) for t, m in probe.snapshot(node['ref']) if t >= t_set - 1.0]
    figures = assert_safe_stream(got)  # within the old limits throughout
    ns = np.array([m[0] for _, m in got], dtype=np.int64)
    vel = np.array([m[3] for _, m in got])
    consecutive = np.diff(ns) == 1_000_000
    acc = np.abs(np.diff(vel, axis=0))[consecutive] / 1e-3
    print(f'largest acceleration {acc.max(axis=0).round(1)} rad/s^2 (bounds {amax}); '
          f'{figures}')
    assert np.all(acc <= amax * (1 + 1e-9) + 1e-6)  # braking within max_acceleration
    assert np.abs(vel[:, 2:]).max() > KNEE_NARROW + 1.0  # it was faster before
    # From 14 rad/s at most, braking at 400 rad/s^2 takes 30 ms: after 0.1 s it holds.
    late = np.array([t for t, _ in got]) > t_set + 0.6  # the set call's answer takes < 0.5 s
    assert np.abs(vel[late, 2:]).max() <= KNEE_NARROW + 1e-9
    # Widening back is refused; the narrowed value stays in force.
    res = probe.set_params(client, max_velocity=vmax)[0]
    assert not res.successful and 'may only narrow' in res.reason
    assert probe.get_params(client, 'max_velocity')[0][2] == KNEE_NARROW
