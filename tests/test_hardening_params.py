"""
Parameter fuzzing of cocpg_node from two client processes at once.

Two processes (``tests/support/fuzz_client.py params``, seeds ``SEED`` and ``SEED + 1``) send
``COUNT`` random parameter requests each while the node runs; every sample it publishes
meanwhile must be safe (:func:`support.ros_helpers.assert_safe_stream`) and every rejection must
carry a reason.  Plus the malformed requests that used to end the node.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from sensor_msgs.msg import JointState
from support.fuzz import diag_levels, run_clients
from support.ros_helpers import assert_safe_stream, CONFIG, joint_state, running_node

pytestmark = pytest.mark.ros

SEED = 20260707
COUNT = 300


@pytest.fixture(scope='module')
def node():
    """
    One cocpg_node for the module's two tests, the malformed requests first, then the fuzzing.

    The probe records from the start; the node's clean exit is checked at the module's end.
    """
    with running_node('--params-file', CONFIG, probe_name='probe_hardening') as (proc, probe):
        ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=5000)
        diag = probe.record(DiagnosticArray, '/diagnostics', lambda m: m, depth=50)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 200, 20.0, 'the first references')
        yield {'proc': proc, 'probe': probe, 'ref': ref, 'diag': diag}
    assert proc.returncode == 0 and 'Traceback' not in proc.stderr_text, proc.stderr_text


def _raw(probe, srv_type, name, params):
    client = probe.node.create_client(srv_type, f'/cocpg/{name}')
    assert client.wait_for_service(timeout_sec=10.0)
    fut = client.call_async(srv_type.Request(parameters=params))
    probe.wait_for(fut.done, 10.0, f'the answer of {name}')
    probe.node.destroy_client(client)
    res = fut.result()
    return res.results if srv_type is SetParameters else [res.result]


def test_malformed_requests_get_a_reason_and_the_node_lives_on(node):
    bad_type = ParameterMsg(name='omega', value=ParameterValue(type=99))
    empty_name = ParameterMsg(name='', value=ParameterValue(type=3, double_value=1.0))
    typo = ParameterMsg(name='omgea', value=ParameterValue(type=3, double_value=1.0))
    good = ParameterMsg(name='p1', value=ParameterValue(type=3, double_value=7.0))
    # A value p1 does not have yet: had the atomic set applied its good half, p1 would be 8.
    other = ParameterMsg(name='p1', value=ParameterValue(type=3, double_value=8.0))
    probe, ref = node['probe'], node['ref']
    res = _raw(probe, SetParameters, 'set_parameters', [bad_type, empty_name, typo, good])
    atomic = _raw(probe, SetParametersAtomically, 'set_parameters_atomically',
                  [other, bad_type])
    n_before = len(probe.snapshot(ref))
    time.sleep(1.0)
    alive = len(probe.snapshot(ref)) - n_before
    client = probe.params()
    p1 = probe.get_params(client, 'p1')
    names = list(probe.get_params(client, 'use_sim_time'))
    assert node['proc'].poll() is None, 'the node ended'
    assert [r.successful for r in res] == [False, False, False, True]
    assert '99 is not a parameter type' in res[0].reason and '3 (DOUBLE)' in res[0].reason
    assert "unknown parameter ''" in res[1].reason and 'omega' in res[1].reason
    assert "unknown parameter 'omgea'" in res[2].reason
    assert not atomic[0].successful and '99' in atomic[0].reason
    assert p1 == [7.0] and names == [False]  # the atomic set changed nothing
    assert alive > 900  # still publishing at 1 kHz


def test_two_fuzzing_clients_get_reasons_and_the_stream_stays_safe(node, tmp_path):
    print(f'fuzz seeds {SEED} and {SEED + 1}, {COUNT} requests each')
    probe = node['probe']
    t0 = time.monotonic()
    logs = run_clients('params', tmp_path, COUNT, SEED)
    seconds = time.monotonic() - t0
    time.sleep(0.5)
    proc = node['proc']
    assert proc.poll() is None, 'the node ended during the fuzzing'
    # Every sample since the node's start: the requests of the test above included.
    received = probe.snapshot(node['ref'])
    levels = diag_levels(probe.snapshot(node['diag']))
    figures = assert_safe_stream(received)
    print(f'{seconds:.1f} s of fuzzing; stream: {figures}')
    results = [(e, r) for log in logs for e in log for r in e['results']]
    assert len(results) >= 2 * COUNT
    rejected = [(e, r) for e, r in results if not r['successful']]
    accepted = len(results) - len(rejected)
    no_reason = [e for e, r in rejected if not r['reason'].strip()]
    assert not no_reason, f'seed {SEED}: rejections without a reason: {no_reason[:3]}'
    # Both kinds happen: the fuzzing reaches the node's own checks, not only rclpy's.
    assert accepted > 20 and len(rejected) > 200, (accepted, len(rejected))
    kinds = {}
    for _, r in rejected:
        key = r['reason'][:40]
        kinds[key] = kinds.get(key, 0) + 1
    print(f'{accepted} accepted, {len(rejected)} rejected; reasons: '
          + '; '.join(f'{k!r} x{n}' for k, n in sorted(kinds.items(), key=lambda x: -x[1])))
    # Limits: narrowings taken (and braked into), widenings refused as such.
    limits = ('position_limits', 'max_velocity', 'max_acceleration')
    narrowed = [p for log in logs for e in log if e['kind'] == 'set'
                for p, r in zip(e['params'], e['results'])
                if r['successful'] and p['name'] in limits]
    widened = [r for _, r in rejected if 'may only narrow' in r['reason']]
    print(f'{len(narrowed)} limit narrowings taken, {len(widened)} widenings refused')
    assert narrowed and widened
    # The node reported no fault, and its diagnostics kept coming.
    assert levels and all(level != b'\x02' for level, _ in levels), levels
