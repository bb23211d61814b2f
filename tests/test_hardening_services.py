"""
Service abuse of cocpg_node from two client processes at once.

Two processes (``tests/support/fuzz_client.py services``, seeds ``SEED`` and ``SEED + 1``) call
``~/perturb``, ``~/reset_phase`` and ``~/enable`` in all 24 orders of the four calls and in
random bursts of up to 20 calls sent without waiting, and set the ``perturbation`` pulse to
huge values (up to the +-50 allowed, and beyond) in between.  Every answer must carry a
message; every sample published meanwhile must be safe.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool
from support.fuzz import diag_levels, run_clients
from support.ros_helpers import assert_safe_stream, CONFIG, joint_state, running_node

pytestmark = pytest.mark.ros

SEED = 20260717
COUNT = 150  # calls per client, the 24 orders included


def test_services_in_bursts_and_every_order_keep_the_stream_safe(tmp_path):
    print(f'service abuse seeds {SEED} and {SEED + 1}, {COUNT} calls each')
    with running_node('--params-file', CONFIG, probe_name='probe_srv') as (proc, probe):
        ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=5000)
        diag = probe.record(DiagnosticArray, '/diagnostics', lambda m: m, depth=50)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 200, 20.0, 'the first references')
        t0 = time.monotonic()
        logs = run_clients('services', tmp_path, COUNT, seed=SEED)
        seconds = time.monotonic() - t0
        # Back to walking: the node still answers and blends into the gait.
        res = probe.call(SetBool, '/cocpg/enable', SetBool.Request(data=True))
        time.sleep(1.5)
        received = probe.snapshot(ref)
        levels = diag_levels(probe.snapshot(diag))
    assert proc.returncode == 0 and 'Traceback' not in proc.stderr_text, proc.stderr_text
    assert res.success, res.message
    figures = assert_safe_stream(received)
    print(f'{seconds:.1f} s of service calls; stream: {figures}')
    calls = [e for log in logs for e in log if e['kind'] == 'service']
    pulses = [e for log in logs for e in log if e['kind'] == 'pulse']
    assert len(calls) >= 2 * COUNT and pulses
    silent = [e for e in calls + pulses if not e['results'][0]['reason'].strip() and
              (e['kind'] == 'service' or not e['results'][0]['successful'])]
    assert not silent, silent[:3]
    orders = {(e['plan']) for e in calls}
    assert len(orders) >= 24  # the 24 orders and the random bursts
    perturb = [e['results'][0] for e in calls if e['call'] == 'perturb']
    refused = [r for r in perturb if not r['successful']]
    # Perturb is refused while disabled (and when the pulse would leave the model's box),
    # applied otherwise; both happen.
    assert refused and len(refused) < len(perturb)
    assert all('not applied' in r['reason'] for r in refused), refused[:3]
    failed = [e for e in calls if e['call'] != 'perturb' and not e['results'][0]['successful']]
    assert not failed, failed[:3]
    bad_pulses = [e for e in pulses if not e['results'][0]['successful']]
    unclear = [e for e in bad_pulses if 'perturbation' not in e['results'][0]['reason']]
    assert not unclear, unclear[:3]
    assert levels and all(level != b'\x02' for level, _ in levels), levels
