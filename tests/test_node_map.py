"""cocpg_node's output map parameters, live over DDS: ramps, cross-fade, refusals."""

import time

from cocpg_core.compare import strides
from cocpg_core.map_params import MapConfig
from cocpg_core.output_map import curve
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from support.ros_helpers import assert_safe_stream, CONFIG, joint_state, Probe
from support.ros_helpers import start_node, stop_node

pytestmark = pytest.mark.ros

DEFAULT = MapConfig()
TRANSITION_S = 1.0  # transition_time of config/cocpg.yaml: the blend-in at start, every ramp


@pytest.fixture(scope='module')
def node():
    """One generator process with the shipped params file (output_map: harmonic)."""
    # allow_widening_limits: the narrowing test puts the limits back afterwards (the
    # envelope refuses that widening live otherwise).
    proc = start_node('--params-file', CONFIG, '-p', 'allow_widening_limits:=true')
    probe = Probe()
    ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=20000)
    try:
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 100, 20.0, 'the first references')
    except AssertionError:
        out, err = stop_node(proc)
        raise AssertionError(f'node did not publish; stderr:\n{err}') from None
    yield {'proc': proc, 'probe': probe, 'ref': ref, 'client': probe.params()}
    probe.close()
    out, err = stop_node(proc)
    assert proc.returncode == 0, err
    assert 'Traceback' not in err, err


def _since(node, t_mono):
    return [(t, m) for t, m in node['probe'].snapshot(node['ref']) if t >= t_mono]


def _stamped_from(node, stamp_ns):
    return [(t, m) for t, m in node['probe'].snapshot(node['ref']) if m[0] >= stamp_ns]


def _wait_stream(node, stamp_ns, seconds):
    """Wait until the probe has the stream up to ``seconds`` after the stamp ``stamp_ns``."""
    node['probe'].wait_stamped(node['ref'], stamp_ns + int(seconds * 1e9), seconds + 20.0,
                               f'{seconds:g} s of references')


def _mean_stride(received):
    ns = np.array([m[0] for _, m in received], dtype=np.int64)
    t = (ns - ns[0]) * 1e-9
    deg = np.degrees(np.array([m[2] for _, m in received]))
    st = strides(t, deg, points=200)
    return st.samples.mean(axis=0)


def test_default_is_the_harmonic_population_curve(node):
    # The gait after the blend-in from standing: 5 s, 3 or 4 whole strides (each the same:
    # the generator is deterministic; 2 are needed), none of them with the blend in it.
    probe = node['probe']
    probe.wait_for(lambda: len(probe.snapshot(node['ref'])) > 1000 * TRANSITION_S + 100, 20.0,
                   'the end of the blend-in')
    ns0 = time.time_ns()  # the clock the node stamps with
    _wait_stream(node, ns0, 5.0)
    got = _mean_stride(_stamped_from(node, ns0))
    ph = np.arange(200) / 200
    coef = DEFAULT.at(0.9)
    for j in (0, 2):  # right hip and knee over the gait phase (cut at the hip maximum)
        assert np.abs(got[:, j] - curve(coef[j], ph)).max() < 1.5, j
    # The knee has its stance flexion: a second maximum before the swing peak.
    knee = got[:, 2]
    peaks = [i for i in range(200) if knee[i] > knee[i - 1] and knee[i] >= knee[(i + 1) % 200]]
    assert len(peaks) == 2, peaks


def test_coefficients_ramp_in_and_a_switch_cross_fades_without_jump(node):
    probe, client = node['probe'], node['client']
    knee = list(DEFAULT.coefficients[2])
    knee[0] += 8.0  # 8 deg more knee flexion throughout
    t_set = time.monotonic()
    res = probe.set_params(client, **{'harmonic.right_knee': knee})
    assert res[0].successful, res[0].reason
    time.sleep(4.0)
    res = probe.set_params(client, output_map='paper')
    assert res[0].successful, res[0].reason
    time.sleep(4.0)
    res = probe.set_params(client, atomically=True, output_map='harmonic',
                           **{'harmonic.right_knee': list(DEFAULT.coefficients[2])})
    assert res[0].successful, res[0].reason
    time.sleep(TRANSITION_S + 1.0)  # the cross-fade back, judged by assert_safe_stream
    received = _since(node, t_set)
    assert_safe_stream(received)  # every sample: no jump, within the limits
    ns = np.array([m[0] for _, m in received], dtype=np.int64)
    t = (ns - ns[0]) * 1e-9
    deg = np.degrees(np.array([m[2] for _, m in received]))
    late = (t > 1.5) & (t < 3.9)
    coef = DEFAULT.at(0.9)
    want = curve(coef[2], np.arange(400) / 400)
    assert abs(deg[late, 2].max() - (want.max() + 8.0)) < 0.5
    assert abs(deg[late, 2].min() - (want.min() + 8.0)) < 0.5
    paper = (t > 5.5) & (t < 7.9)  # the paper's knee reaches about 68 deg at the defaults
    assert deg[paper, 2].max() > 66.0 and deg[paper, 2].min() < 1.0


@pytest.mark.parametrize('values, words', [
    ({'output_map': 'cardioid'}, 'output_map must be one of harmonic, paper'),
    ({'harmonic.left_knee': [1.0, 2.0, 3.0, 4.0]}, 'has 4 values; it needs an odd number'),
    ({'harmonic.left_knee': [1.0, float('nan'), 3.0]}, 'must be finite'),
    ({'harmonic.right_hip': [30.0, 40.0, 0.0]}, 'above the upper position limit of right_hip'),
    ({'harmonic.right_knee': [5.0, 20.0, 0.0]}, 'below the lower position limit of right_knee'),
    ({'harmonic.cadence': 5.0}, ''),
    ({'harmonic.right_hip': 'abc'}, "expected 'Type.DOUBLE_ARRAY'"),
])
def test_bad_map_parameters_are_refused_with_the_reason(node, values, words):
    probe, client = node['probe'], node['client']
    names = list(values)
    before = probe.get_params(client, *names)
    res = probe.set_params(client, **values)[0]
    assert not res.successful
    assert words in res.reason, res.reason
    assert probe.get_params(client, *names) == before


def test_narrowing_the_limits_is_not_refused_on_account_of_the_curve(node):
    probe, client = node['probe'], node['client']
    before = probe.get_params(client, 'position_limits')[0]
    narrow = list(before)
    narrow[3] = 0.6  # left hip upper limit 34 deg: the default curve reaches 36 deg
    res = probe.set_params(client, position_limits=narrow)[0]
    assert res.successful, res.reason
    # From 1.5 s after the change (braking into the new limit takes ms at max_acceleration),
    # 2 s of the stream: a whole stride, the left hip's maximum in it.
    ns_from = time.time_ns() + int((TRANSITION_S + 0.5) * 1e9)
    _wait_stream(node, ns_from, 2.0)
    pos = np.array([m[2] for _, m in _stamped_from(node, ns_from)])
    assert pos[:, 1].max() <= 0.6 + 1e-9  # the limiter holds the new limit
    # ... but a new curve beyond the narrowed limit is refused.
    hip = list(DEFAULT.coefficients[1])
    hip[0] += 2.0
    res = probe.set_params(client, **{'harmonic.left_hip': hip})[0]
    assert not res.successful and 'upper position limit of left_hip' in res.reason
    assert probe.set_params(client, position_limits=list(before))[0].successful
    time.sleep(1.5)
