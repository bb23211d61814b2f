"""cocpg_node as users meet it: a separate process, reached over DDS with real rclpy."""

import time

from cocpg_core import analysis
from cocpg_core.compare import strides as cut_strides
from cocpg_core.knob_effects import effect, measure
from cocpg_core.params import CocpgParams
from cocpg_core.reference import DEFAULT_LIMITS
from cocpg_ros.params_file import load_model_parameters
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger
from support.ros_helpers import CONFIG, joint_state, Probe, start_node, stop_node

pytestmark = pytest.mark.ros

RATE = 1000
NAMES = ['right_hip', 'left_hip', 'right_knee', 'left_knee']
VMAX = np.array(DEFAULT_LIMITS.max_velocity)
WINDOW_S = 4.0  # the steady stream judged (s)
TRANSITION_S = 1.0  # transition_time of config/cocpg.yaml: every change's ramp or blend


@pytest.fixture(scope='module')
def node():
    """One generator process for the tests of this module, with the shipped params file."""
    proc = start_node('--params-file', CONFIG)
    probe = Probe()
    ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=2000)
    phase = probe.record(Float64, '/cocpg/phase', lambda m: m.data, depth=2000)
    diag = probe.record(DiagnosticArray, '/diagnostics', lambda m: m, depth=10)
    try:
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 100, 20.0, 'the first references')
    except AssertionError:
        out, err = stop_node(proc)
        raise AssertionError(f'node did not publish; stderr:\n{err}') from None
    client = probe.params()
    yield {'proc': proc, 'probe': probe, 'ref': ref, 'phase': phase, 'diag': diag,
           'client': client}
    probe.close()
    out, err = stop_node(proc)
    assert proc.returncode == 0, err
    assert 'Traceback' not in err, err


def _since(node, t_mono):
    return [m for t, m in node['probe'].snapshot(node['ref']) if t >= t_mono]


def _stamped_from(node, stamp_ns):
    return [m for _, m in node['probe'].snapshot(node['ref']) if m[0] >= stamp_ns]


def _wait_stream(node, stamp_ns, seconds):
    """Wait until the probe has the stream up to ``seconds`` after the stamp ``stamp_ns``."""
    node['probe'].wait_stamped(node['ref'], stamp_ns + int(seconds * 1e9), seconds + 20.0,
                               f'{seconds:g} s of references')


def _arrays(samples):
    """Return stamps (s, from the first sample: exact to the ns), positions, velocities."""
    ns = np.array([s[0] for s in samples], dtype=np.int64)
    stamps = (ns - ns[0]) * 1e-9
    pos = np.array([s[2] for s in samples])
    vel = np.array([s[3] for s in samples])
    return stamps, pos, vel


def _assert_no_jump(samples, slack=1e-9):
    """No step between consecutive messages beyond what max_velocity allows."""
    stamps, pos, _ = _arrays(samples)
    assert np.all(np.isfinite(pos))
    dt = np.diff(stamps)
    assert np.all(dt > 0.0), 'stamps must increase'
    steps = np.abs(np.diff(pos, axis=0))
    allowed = VMAX[None, :] * dt[:, None] + slack
    assert np.all(steps <= allowed), f'largest step {steps.max():.4g} rad'


def test_publishes_99_percent_at_1khz_with_names_and_units(node):
    # 4 s: 3.6 strides, so at least 3 upward crossings for the stride frequency (2 strides).
    t0 = time.monotonic()
    time.sleep(WINDOW_S)
    samples = [m for t, m in node['probe'].snapshot(node['ref']) if t0 <= t < t0 + WINDOW_S]
    stamps, pos, vel = _arrays(samples)
    span = stamps[-1] - stamps[0]
    expected = WINDOW_S * RATE
    assert len(set(np.round(stamps, 6))) >= 0.99 * expected, (len(samples), span)
    assert all(s[1] == NAMES for s in samples)
    # Radians: hip flexion of the default gait spans about 42 deg = 0.73 rad.
    assert 0.6 < np.ptp(pos[:, 0]) < 0.9 and np.abs(pos).max() < 2.0
    # rad/s: the published velocity is the rate of change of the published position.
    fd = np.diff(pos, axis=0) / np.diff(stamps)[:, None]
    assert np.abs(fd - vel[1:]).max() < 1e-6
    # Stamps are the times the samples stand for: 1 ms apart, to the nanosecond.
    assert np.allclose(np.diff(stamps), 1.0 / RATE, atol=1e-9)
    assert abs(analysis.stride_frequency(stamps, pos[:, 0]) - 0.9) < 0.01
    phases = [p for t, p in node['probe'].snapshot(node['phase']) if t >= t0]
    assert all(0.0 <= p < 1.0 for p in phases) and len(phases) > 0.9 * expected


def test_diagnostics_report_rate_and_state(node):
    probe = node['probe']
    probe.wait_for(lambda: len(probe.snapshot(node['diag'])) >= 3, 10.0, 'diagnostics')
    msg = probe.snapshot(node['diag'])[-1][1]
    status = msg.status[0]
    values = {kv.key: kv.value for kv in status.values}
    for key in ('achieved_rate_hz', 'tick_lateness_p99_us', 'limit_events',
                'integrator_guard_events'):
        assert key in values
    assert 0.98 * RATE < float(values['achieved_rate_hz']) < 1.02 * RATE
    assert status.level in (b'\x00', b'\x01')  # OK or WARN, never ERROR here


@pytest.mark.parametrize('name, value', [('omega', 1.4), ('d11', 0.06), ('p1', 12.0)])
def test_live_parameter_change_follows_without_jump(node, name, value):
    probe, client = node['probe'], node['client']
    before = probe.get_params(client, name)[0]
    ns_set = time.time_ns()  # the clock the node stamps with
    # d11 and p1 against the paper map's figures: switch to it for these two, together with
    # the change (on the default map, test_d11_and_p1_act_on_the_default_map_as_on_the_paper).
    extra = {} if name == 'omega' else {'output_map': 'paper'}
    res = probe.set_params(client, atomically=True, **{name: value}, **extra)
    assert res[0].successful, res[0].reason
    # 4.5 s of the stream: the 2 strides let pass (1.4 s at omega 1.4, 2.2 s at 0.9), then at
    # least 2 complete strides at 1.4 Hz (3 upward crossings, 2.1 s), or a whole one at 0.9 Hz.
    _wait_stream(node, ns_set, 4.5)
    samples = _stamped_from(node, ns_set)
    _assert_no_jump(samples)
    stamps, pos, _ = _arrays(samples)
    hip = pos[:, 0]
    if name == 'omega':
        # Follows within 2 strides: the strides after the first two at the new rate.
        late = stamps >= stamps[0] + 2.0 / value
        f = analysis.stride_frequency(stamps[late], hip[late])
        assert abs(f / value - 1.0) < 0.01, f
    elif name == 'd11':
        late = stamps >= stamps[0] + 2.0 / 0.9
        assert abs(np.degrees(np.ptp(hip[late])) - 42.0 * 0.0785 / value) < 1.0
    else:
        late = stamps >= stamps[0] + 2.0 / 0.9
        mid = 0.5 * (np.degrees(hip[late]).max() + np.degrees(hip[late]).min())
        assert abs(mid - 9.0 - (value - 6.1)) < 0.5
    restore = {'output_map': 'harmonic'} if extra else {}
    assert probe.set_params(client, atomically=True, **{name: before}, **restore)[0].successful
    time.sleep(TRANSITION_S + 0.5)  # the ramp back, before the next test


def test_d11_and_p1_act_on_the_default_map_as_on_the_paper_map(node):
    # d11 doubled and p1 + 5 deg set together on the running node (the shipped params file,
    # its default harmonic map): the right hip's swing and mean change as the paper map's
    # would for the same change (simulated offline from the same parameters).
    probe, client = node['probe'], node['client']
    d11, p1 = probe.get_params(client, 'd11', 'p1')
    params = CocpgParams(**load_model_parameters(CONFIG))

    def strides(since_ns):
        # 4.5 strides: the mean of the whole ones without a gap in what the probe received
        # (a loaded machine loses some; compare.strides leaves those strides out).
        seconds = 4.5 / params.omega
        _wait_stream(node, since_ns, seconds)
        samples = _stamped_from(node, since_ns)
        stamps, pos, _ = _arrays(samples)
        keep = stamps <= seconds
        mean = cut_strides(stamps[keep], np.degrees(pos[keep]), min_strides=1).samples.mean(0)
        return samples, {j: {'swing': float(np.ptp(mean[:, k])), 'mean': float(mean[:, k].mean())}
                         for k, j in enumerate(NAMES)}

    _, before = strides(time.time_ns())
    ns_set = time.time_ns()
    res = probe.set_params(client, atomically=True, d11=2.0 * d11, p1=p1 + 5.0)
    assert res[0].successful, res[0].reason
    # The set call returns once the sample thread took the change: its ramp of
    # transition_time starts there (stamps: the node's clock, this machine's).
    _, after = strides(time.time_ns() + int((TRANSITION_S + 0.3) * 1e9))
    _assert_no_jump(_stamped_from(node, ns_set))
    assert probe.set_params(client, atomically=True, d11=d11, p1=p1)[0].successful
    changed = params.replace(d11=2.0 * d11, p1=p1 + 5.0)
    paper = (measure(params), measure(changed))
    swing = effect(before, after, 'right_hip', 'swing')
    shift = effect(before, after, 'right_hip', 'mean')
    want_swing = effect(*paper, 'right_hip', 'swing')
    want_shift = effect(*paper, 'right_hip', 'mean')
    assert abs(swing / want_swing - 1.0) <= 0.05, (swing, want_swing)
    assert abs(shift - want_shift) <= 0.5, (shift, want_shift)
    time.sleep(TRANSITION_S + 0.5)  # the ramp back, before the next test


@pytest.mark.parametrize('name, value, words', [
    ('omega', 9.0, 'range'),
    ('omega', float('nan'), ''),
    ('omega', 'fast', 'type'),
    ('sigma', 0.5, 'range'),
    ('d11', True, 'type'),
    ('rate_hz', 500, 'read-only'),
    ('max_velocity', [1.0, 2.0], 'max_velocity'),
    ('position_limits', [0.0] * 8, 'lower'),
    ('perturbation', [60.0, 0.0, 0.0, 0.0], 'perturbation'),
    ('perturbation', [1.0, 0.0, 0.0], 'perturbation'),
])
def test_bad_values_are_rejected_with_a_reason_and_change_nothing(node, name, value, words):
    probe, client = node['probe'], node['client']
    before = probe.get_params(client, 'omega', 'd11', 'sigma')
    res = probe.set_params(client, **{name: value})[0]
    assert not res.successful
    assert res.reason and words.lower() in res.reason.lower(), res.reason
    assert probe.get_params(client, 'omega', 'd11', 'sigma') == before


def test_whole_numbers_are_accepted_for_double_parameters(node):
    # What `ros2 param set /cocpg p1 8` sends: an INTEGER for a double parameter.
    probe, client = node['probe'], node['client']
    res = probe.set_params(client, p1=8)[0]
    assert res.successful, res.reason
    assert probe.get_params(client, 'p1') == [8.0]
    assert probe.set_params(client, p1=6.1)[0].successful


def test_several_parameters_apply_together_or_not_at_all(node):
    probe, client = node['probe'], node['client']
    before = probe.get_params(client, 'omega', 'p1')
    res = probe.set_params(client, atomically=True, omega=1.1, p1=99.0)[0]
    assert not res.successful and 'p1' in res.reason
    assert probe.get_params(client, 'omega', 'p1') == before
    res = probe.set_params(client, atomically=True, omega=1.1, p1=7.0)[0]
    assert res.successful, res.reason
    assert probe.get_params(client, 'omega', 'p1') == [1.1, 7.0]
    assert probe.set_params(client, atomically=True, omega=before[0], p1=before[1])[0].successful
    time.sleep(1.5)


def test_unknown_parameter_is_rejected(node):
    probe, client = node['probe'], node['client']
    res = probe.set_params(client, omgea=1.0)[0]
    assert not res.successful and res.reason


def _max_step(samples):
    # Between consecutive samples of the grid only: a message the probe lost (a loaded
    # machine) is not a step of the reference (its loss is tested on its own).
    stamps, pos, _ = _arrays(samples)
    consecutive = np.diff(stamps) < 1.5 / RATE
    return np.abs(np.diff(pos, axis=0))[consecutive].max(axis=0)


@pytest.mark.parametrize('service', ['reset_phase', 'perturb', 'enable'])
def test_services_blend_without_jump(node, service):
    probe = node['probe']
    t_before = time.monotonic()
    time.sleep(1.5)
    normal = _max_step(_since(node, t_before))
    t_call = time.monotonic()
    if service == 'enable':
        res = probe.call(SetBool, '/cocpg/enable', SetBool.Request(data=False))
        assert res.success, res.message
        # The blend to standing, then 0.5 s standing still.
        ns_off = time.time_ns()
        _wait_stream(node, ns_off, TRANSITION_S + 1.0)
        standing = _stamped_from(node, ns_off + int((TRANSITION_S + 0.5) * 1e9))
        _, pos, vel = _arrays(standing)
        assert np.ptp(pos, axis=0).max() < 1e-9 and np.abs(vel).max() < 1e-9  # standing still
        assert np.allclose(np.degrees(pos[-1]), [0.0, 0.0, 2.0, 2.0], atol=1e-6)
        res = probe.call(SetBool, '/cocpg/enable', SetBool.Request(data=True))
        assert res.success, res.message
    else:
        res = probe.call(Trigger, f'/cocpg/{service}', Trigger.Request())
        assert res.success, res.message
    t_done = time.monotonic()  # the reset happened between t_call and t_done
    # The blend (transition_time) with 1 s to spare; a perturbation's way back to the cycle
    # is the gait's own dynamics: 3 s.
    _wait_stream(node, time.time_ns(), 3.0 if service == 'perturb' else TRANSITION_S + 1.0)
    samples = _since(node, t_call)
    _assert_no_jump(samples)
    # A blend, not a step: no sample-to-sample change much above what the gait itself makes.
    assert np.all(_max_step(samples) <= 2.5 * normal + 1e-4), (_max_step(samples), normal)
    if service == 'reset_phase':
        # Phase 0 at the reset, then onwards at 0.9 Hz: 0.6 s after the call returned, the
        # phase is 0.9 x the time since the reset (between t_call and t_done), less a little
        # for delivery.  (On a loaded machine the call itself can take a few 100 ms.)
        after = [(t, p) for t, p in probe.snapshot(node['phase']) if t >= t_done + 0.6]
        assert after
        t, p = after[0]
        lo, hi = 0.9 * (t - t_done) - 0.1, 0.9 * (t - t_call) + 0.02
        assert lo <= p <= hi, (p, lo, hi)


def test_perturb_rejected_while_disabled(node):
    probe = node['probe']
    assert probe.call(SetBool, '/cocpg/enable', SetBool.Request(data=False)).success
    res = probe.call(Trigger, '/cocpg/perturb', Trigger.Request())
    assert not res.success and 'disabled' in res.message
    assert probe.call(SetBool, '/cocpg/enable', SetBool.Request(data=True)).success
    time.sleep(1.5)
