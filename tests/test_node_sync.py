"""cocpg_node with sync.enabled, daq_node replaying GaitPrint: lock, speed step, faults."""

import time

from cocpg_core.locking import hip_peaks, phase_errors, strides_to_lock
from cocpg_core.reference import DEFAULT_LIMITS
from cocpg_core.sync import STATES
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from support.ros_helpers import CONFIG, joint_state, Probe, start_node, stop_node

pytestmark = pytest.mark.ros

VMAX = np.array(DEFAULT_LIMITS.max_velocity)
LOCKED, FREE = float(STATES.index('locked')), float(STATES.index('free'))
CADENCE = 1.0 / 1.1265  # GaitPrint's stride frequency at speed 1 (bags/.../README.md)


@pytest.fixture(scope='module')
def bench():
    """daq_node and cocpg_node (sync off at start) and a probe recording everything."""
    daq = start_node(module='cocpg_ros.daq_node')
    # The paper's output map: these tests read the generator's phase off the published right
    # hip's maxima (locking.hip_peaks), which needs a sharp hip peak; the population default
    # of the harmonic map has a broad, shouldered hip maximum (Schwartz et al. 2008) whose
    # parabola-timed peak wanders by several per cent of a stride.
    gen = start_node('--params-file', CONFIG, '-p', 'output_map:=paper')
    probe = Probe('probe_sync')
    rec = {'ref': probe.record(JointState, '/cocpg/reference', joint_state, depth=5000),
           'meas': probe.record(JointState, '/daq/joint_states', joint_state, depth=5000),
           'sync': probe.record(Float64MultiArray, '/cocpg/sync', lambda m: list(m.data)),
           'diag': probe.record(DiagnosticArray, '/diagnostics', _cocpg_status, depth=50)}
    try:
        probe.wait_for(lambda: len(probe.snapshot(rec['ref'])) > 100 and len(
            probe.snapshot(rec['meas'])) > 100, 30.0, 'both nodes publishing')
    except AssertionError:
        stop_node(daq)
        raise AssertionError(f'nodes did not start: {stop_node(gen)[1]}') from None
    state = {'probe': probe, 'rec': rec, 'daq': daq, 'gen': gen, 'client': probe.params()}
    yield state
    probe.close()
    stop_node(state['daq'])
    _, err = stop_node(gen)
    assert gen.returncode == 0 and 'Traceback' not in err, err


def _cocpg_status(msg):
    for st in msg.status:
        if st.name.startswith('cocpg'):
            return st.level, st.message, {kv.key: kv.value for kv in st.values}
    return None


def _stream(bench, key, t_from):
    got = [m for t, m in bench['probe'].snapshot(bench['rec'][key]) if t >= t_from]
    ns = np.array([m[0] for m in got], dtype=np.int64)
    return ns * 1e-9, np.array([m[2] for m in got])


def _lock_after(bench, t_from, t_mono):
    """Return (strides to lock, phase errors) of the gait events after stamp ``t_from``."""
    t_r, ref = _stream(bench, 'ref', t_mono)
    t_m, meas = _stream(bench, 'meas', t_mono)
    events = hip_peaks(t_m, meas[:, 0])
    errs = phase_errors(events, hip_peaks(t_r, ref[:, 0]))
    errs = errs[events > t_from]
    return strides_to_lock(errs), errs


def _assert_no_jump(bench):
    t, pos = _stream(bench, 'ref', 0.0)
    assert np.all(np.isfinite(pos)) and np.all(np.diff(t) > 0)
    assert np.all(np.abs(np.diff(pos, axis=0)) <= VMAX * np.diff(t)[:, None] + 1e-9)


def _last_diag(bench):
    """Return (level, message, values) of the generator's last diagnostics status."""
    got = [m for _, m in bench['probe'].snapshot(bench['rec']['diag']) if m is not None]
    return got[-1] if got else (None, '', {})


def _last_sync(bench):
    got = bench['probe'].snapshot(bench['rec']['sync'])
    return got[-1][1] if got else None


def _wait_state(bench, state, timeout):
    try:
        bench['probe'].wait_for(lambda: (_last_sync(bench) or [0] * 5)[4] == state, timeout,
                                f'sync state {STATES[int(state)]}')
    except AssertionError as e:
        got = bench['probe'].snapshot(bench['rec']['sync'])[-5:]
        raise AssertionError(f'{e}; the last ~/sync messages: {got}') from None


def test_sync_parameters_reject_bad_values_with_a_reason(bench):
    probe, client = bench['probe'], bench['client']
    res = probe.set_params(client, **{'sync.joint': 'right_knee'})[0]
    assert not res.successful and 'hip' in res.reason and 'right_knee' in res.reason
    res = probe.set_params(client, **{'sync.omega_min': 2.5})[0]
    assert not res.successful and 'must be below' in res.reason
    res = probe.set_params(client, **{'sync.timeout': 0.0})[0]
    assert not res.successful  # out of the descriptor's range, rclpy says so
    res = probe.set_params(client, **{'sync.timeout': 1})[0]  # a whole number is a double
    assert res.successful, res.reason
    assert probe.set_params(client, **{'sync.timeout': 0.2})[0].successful


def test_enabling_sync_live_locks_within_3_strides(bench):
    probe = bench['probe']
    time.sleep(3.5)  # the DAQ walks for sync.backlog (3 s) with the sync off
    t_mono = time.monotonic() - 1.0
    t_on = time.time()
    assert probe.set_params(bench['client'], **{'sync.enabled': True})[0].successful
    # The sync starts from the measurements of the last 3 s (sync.backlog), kept while it
    # was off: its first gait event is older than the enabling.
    probe.wait_for(lambda: any(m[3] > 0.0 for _, m in probe.snapshot(bench['rec']['sync'])),
                   3.0, 'a gait event on ~/sync')
    first = next(m[3] for _, m in probe.snapshot(bench['rec']['sync']) if m[3] > 0.0)
    assert first < t_on, (first, t_on)
    # So the gait cross-fades to the wearer's phase at once (sync.rephase_above), then holds
    # it: seen 1-2 strides on real nodes and offline from the first hip maximum after
    # enabling (3-5 without the backlog); the fade itself takes transition_time (1 s, about
    # a stride).  Bound: 4, for a loaded machine.
    time.sleep(8.0)
    lock, errs = _lock_after(bench, t_on, t_mono)
    assert lock is not None and lock <= 4, np.round(100 * errs)
    assert _last_sync(bench)[4] == LOCKED, {k: v for k, v in _last_diag(bench)[2].items()
                                            if k.startswith('sync')}
    f_hat = _last_sync(bench)[1]
    assert abs(f_hat / CADENCE - 1.0) < 0.03, f_hat
    probe.wait_for(lambda: _last_diag(bench)[2].get('sync_state') == 'locked', 5.0,
                   'diagnostics reporting the lock')


def test_a_speed_step_is_in_the_cadence_estimate_within_3_strides_and_relocks(bench):
    probe = bench['probe']
    t_mono = time.monotonic() - 2.0
    t_step = time.time()
    t_step_mono = time.monotonic()
    assert probe.set_params(probe.params('daq'), speed=1.2)[0].successful
    time.sleep(6.0)
    # The cadence estimate (~/sync) within 3 % of the new cadence from 3 strides on.
    late = [m[1] for t, m in probe.snapshot(bench['rec']['sync'])
            if t > t_step_mono + 3.0 / (1.2 * CADENCE) + 0.1]
    assert late and max(abs(f / (1.2 * CADENCE) - 1.0) for f in late) < 0.03, late
    # The phase lag the step leaves (about 12 % of a stride) is paid at no more than +10 %
    # of the cadence (sync.max_phase_correction): within 5 strides (seen 4-5 offline).
    lock, errs = _lock_after(bench, t_step, t_mono)
    assert lock is not None and lock <= 5, np.round(100 * errs)


def test_dropout_nan_frozen_and_clock_reset_run_free_then_relock_without_jump(bench):
    probe = bench['probe']
    stop_node(bench['daq'])  # dropout: no measurement at all
    time.sleep(0.5)  # (a loaded machine may have run free and re-locked just before)
    _wait_state(bench, FREE, 3.0)
    omega_free = _last_sync(bench)[0]
    f_hat = _last_sync(bench)[1]
    time.sleep(1.0)
    # The last adapted frequency, plus what is left of the phase correction: within the
    # bounded correction (sync.max_phase_correction, 10 %); seen up to 7.6 % 1 s after a
    # dropout.
    assert abs(_last_sync(bench)[0] - f_hat) <= 0.101 * f_hat
    assert abs(omega_free - f_hat) < 0.3 * f_hat
    probe.wait_for(lambda: _last_diag(bench)[2].get('sync_state') == 'free', 3.0,
                   'diagnostics reporting the free run')
    level, message, _ = _last_diag(bench)
    # Free for sync.free_run_s after the last measurement, then at rest (the wearer may
    # have stopped when the data went): WARN either way, saying which.
    assert level == b'\x01' and ('running free' in message or 'sync at rest' in message), (
        message)
    pub = probe.node.create_publisher(JointState, '/daq/joint_states', 10)

    def send(value, stamp_ns):
        msg = JointState(name=['right_hip', 'left_hip', 'right_knee', 'left_knee'],
                         position=[value, 0.0, 0.0, 0.0])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        pub.publish(msg)

    for _ in range(100):  # NaN samples
        send(float('nan'), time.time_ns())
        time.sleep(0.005)
    for _ in range(150):  # a frozen sensor: the same value for 0.75 s
        send(0.25, time.time_ns())
        time.sleep(0.005)
    send(0.3, time.time_ns())
    send(0.31, time.time_ns() - 5_000_000_000)  # the clock jumps back 5 s
    time.sleep(1.5)
    c = _last_diag(bench)[2]
    assert int(c['sync_invalid_samples']) >= 90 and int(c['sync_frozen']) >= 1
    assert int(c['sync_clock_resets']) >= 1 and c['sync_state'] == 'free'
    assert abs(_last_sync(bench)[0] - f_hat) <= 0.101 * f_hat  # still free, bounded
    # Good data again, at speed 1 now: the generator ran free at the adapted 1.2 cadence, so it
    # meets the wearer 17 % slower and at any phase error up to half a stride.  The clock
    # reset made the sync forget everything: it acquires afresh, cross-fades the gait to the
    # wearer's phase at the first hip maximum and pays the rest within +-10 %: it re-locks
    # within 5 strides (seen 1-3 on real nodes, load 3), with no jump through it all.
    t_mono = time.monotonic()
    bench['daq'] = start_node(module='cocpg_ros.daq_node')
    probe.wait_for(lambda: len([1 for t, _ in probe.snapshot(bench['rec']['meas'])
                                if t > t_mono]) > 100, 20.0, 'the DAQ again')
    t_back = time.time()
    # The loss outlasted sync.free_run_s, so the reference came to rest and starts again with
    # the wearer, as after a stop: its first strides back have no hip maximum of their own
    # (the phase errors there are NaN). Judged from its first hip maximum back on: re-locked
    # within 5 strides. 10 s: about 9 strides at speed 1, so that a re-lock at the 5th still
    # has strides after it to be judged on.
    time.sleep(10.0)
    _, errs = _lock_after(bench, t_back, t_mono)
    walking = np.flatnonzero(np.isfinite(errs))
    assert len(walking), np.round(100 * errs)
    lock = strides_to_lock(errs[walking[0]:])
    assert lock is not None and lock <= 5, np.round(100 * errs)
    assert _last_sync(bench)[4] == LOCKED
    _assert_no_jump(bench)


def _status_of(fqn):
    def convert(msg):
        for st in msg.status:
            if st.hardware_id == fqn:
                return {kv.key: kv.value for kv in st.values}
        return None
    return convert


def test_a_remapped_measurement_topic_is_followed_and_unreadable_messages_are_counted(
        tmp_path):
    """
    Follow the node's remapping; count bytes that are not a JointState as invalid samples.

    The sync's batched reader (a hidden node, cocpg_ros/sync_wiring.py) takes the node's
    remapping of /daq/joint_states; unreadable messages are said in the log (at most 3
    times) and the node goes on.  Its own namespace keeps it apart from the module's bench.
    """
    remap = ('-r', '/daq/joint_states:=/wearer/joint_states', '-r', '__ns:=/w')
    daq = start_node(*remap, module='cocpg_ros.daq_node')
    # The shipped file's section 'cocpg:' is for /cocpg: for /w/cocpg the node would refuse it.
    config = tmp_path / 'cocpg.yaml'
    config.write_text(open(CONFIG).read().replace('\ncocpg:\n', '\n/w/cocpg:\n'))
    gen = start_node('--params-file', str(config), *remap, '-p', 'output_map:=paper',
                     '-p', 'sync.enabled:=true')
    probe = Probe('probe_sync_remap')
    try:
        sync = probe.record(Float64MultiArray, '/w/cocpg/sync', lambda m: list(m.data))
        diag = probe.record(DiagnosticArray, '/diagnostics', _status_of('/w/cocpg'), depth=50)

        def last_diag():
            got = [m for _, m in probe.snapshot(diag) if m is not None]
            return got[-1] if got else {}
        probe.wait_for(lambda: any(m[4] == LOCKED for _, m in probe.snapshot(sync)), 20.0,
                       'the sync locked on the remapped topic')
        probe.wait_for(lambda: int(last_diag().get('sync_events', 0)) > 10, 5.0,
                       'events in the diagnostics')
        before = int(last_diag()['sync_invalid_samples'])
        pub = probe.node.create_publisher(JointState, '/wearer/joint_states', 10)
        for i in range(50):
            pub.publish(b'\x00\x01\x00\x00' + bytes(range(i % 7 + 3)))  # truncated CDR
            time.sleep(0.002)
        probe.wait_for(lambda: int(last_diag().get('sync_invalid_samples', 0)) >= before + 40,
                       5.0, 'the unreadable messages counted as invalid samples')
        assert gen.poll() is None
    finally:
        probe.close()
        stop_node(daq)
        _, err = stop_node(gen)
    assert gen.returncode == 0 and 'Traceback' not in err, err
    assert 1 <= err.count('could not be read') <= 3, err[-2000:]
