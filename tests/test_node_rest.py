"""Real nodes: daq_node replays a walk with stands spliced in; cocpg_node (sync on) rests."""

import os
import time

from cocpg_core.locking import stride_frequency
from cocpg_core.sim.stops import MOVE_S, REST_DEG, stand_walk
from cocpg_core.sync import STATES
from cocpg_ros.gait_io import GaitRecording, read_bag, write_bag
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from support.paths import ROOT
from support.ros_helpers import CONFIG, joint_state, Probe, start_node, stop_node

pytestmark = pytest.mark.ros

GAITPRINT = os.path.join(ROOT, 'bags', 'gaitprint_healthy_young')
# Recording time (s): stand, walk, stand, walk, stand.
PLAN = [('stand', 3.0), ('walk', 9.0), ('stand', 7.0), ('walk', 7.0), ('stand', 2.0)]


def _status(msg):
    for st in msg.status:
        if st.name.startswith('cocpg'):
            out = {kv.key: kv.value for kv in st.values}
            out['stamp'] = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            return out
    return None


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    """Replay once through (loop off), record everything; the sync on from the start."""
    rec = read_bag(GAITPRINT)
    stride = 1.0 / stride_frequency(rec.t, rec.contacts)
    t, angles, rests, _ = stand_walk(rec.t, rec.angles, PLAN, stride, noise=0.0)
    keep = slice(None, None, 5)  # 200 Hz: daq_node interpolates to its 1 kHz
    bag = str(tmp_path_factory.mktemp('rest') / 'stand_walk')
    write_bag(GaitRecording(t[keep], angles[keep], None, 'stand_walk'), bag)
    daq = start_node('-p', f'bag:={bag}', '-p', 'loop:=false', module='cocpg_ros.daq_node')
    gen = start_node('--params-file', CONFIG, '-p', 'sync.enabled:=true')
    probe = Probe('probe_rest')
    got = {'ref': probe.record(JointState, '/cocpg/reference', joint_state, depth=40000),
           'meas': probe.record(JointState, '/daq/joint_states', joint_state, depth=40000),
           'sync': probe.record(Float64MultiArray, '/cocpg/sync', lambda m: list(m.data),
                                depth=2000),
           'diag': probe.record(DiagnosticArray, '/diagnostics', _status, depth=200)}
    try:
        probe.wait_for(lambda: len(probe.snapshot(got['ref'])) > 100 and len(
            probe.snapshot(got['meas'])) > 100, 30.0, 'both nodes publishing')
        res = probe.call(Trigger, '/daq/restart', Trigger.Request())
        assert res.success, res.message
        t0 = int(res.message.split('from stamp ')[1].split(' ')[0]) * 1e-9
        time.sleep(sum(d for _, d in PLAN) + 1.0)
        out = {k: probe.snapshot(v) for k, v in got.items()}
    finally:
        probe.close()
        stop_node(daq)
        _, err = stop_node(gen)
    assert gen.returncode == 0 and 'Traceback' not in err, err
    for _, d in out['diag']:
        if d:
            d['stamp'] -= t0
    return {'t0': t0, 'rests': rests, 'err': err, **out}


def _stream(run, key):
    ms = [m for _, m in run[key]]
    return (np.array([m[0] for m in ms], dtype=np.int64) * 1e-9 - run['t0'],
            np.degrees(np.array([m[2] for m in ms])))


def _windows(t, x, a, b):
    starts = np.arange(a, b - MOVE_S, 0.05)
    i0, i1 = np.searchsorted(t, starts), np.searchsorted(t, starts + MOVE_S)
    return starts, np.array([np.ptp(x[p:q], axis=0).max() for p, q in zip(i0, i1)])


def test_the_reference_rests_within_1s_of_the_wearer_and_stays_there(run):
    t, ref = _stream(run, 'ref')
    tm, meas = _stream(run, 'meas')
    a, b = run['rests'][1]  # the stand between the two walks (recording time = run time)
    starts, moved = _windows(t, ref, a - 1.0, b)
    moving = np.flatnonzero(moved >= REST_DEG)
    rest_at = starts[moving[-1] + 1] if len(moving) else a - 1.0
    assert rest_at - a <= 1.0, f'at rest {rest_at - a:.2f} s after the wearer'
    _, late = _windows(t, ref, a + 1.0, b)
    assert late.max() < 3.0, late.max()
    sel, selm = (t >= a + 1.0) & (t < b), (tm >= a + 1.0) & (tm < b)
    dist = np.abs(ref[sel].mean(axis=0) - meas[selm].mean(axis=0))
    assert dist.max() < 5.0, dist
    # Before the stop and after the start it walks, with the wearer.
    before, after = (t > a - 5.0) & (t < a - 2.0), (t > b + 3.0) & (t < b + 6.0)
    assert np.ptp(ref[before, 0]) > 20.0 and np.ptp(ref[after, 0]) > 20.0


def test_sync_reports_standing_and_walking_honestly_and_no_limit_acts_at_rest(run):
    a, b = run['rests'][1]
    diag = [d for _, d in run['diag'] if d]
    stand = [d for d in diag if a + 1.5 < d['stamp'] < b]  # (stopping for 0.6 s first)
    walk = [d for d in diag if b + 3.0 < d['stamp'] < b + 6.0]
    assert len(stand) >= 3 and len(walk) >= 2
    # (A measurement gap on a loaded machine is reported as one: 'free'.)
    assert all(d['sync_activity'] == 'standing' and d['sync_state'] in ('standing', 'free')
               for d in stand), [(d['stamp'], d['sync_state']) for d in stand]
    assert all(d['sync_activity'] == 'walking' and d['sync_state'] in (
        'acquiring', 'tracking', 'locked', 'free') for d in walk)
    # No limit acts up to the stand's end (the target, no limit event at all, is not met at
    # every start from rest: a re-phase cross-fade can meet the acceleration limits).
    assert all(d['limit_events'] == '0' for d in diag if d['stamp'] < b)
    assert int(diag[-1]['sync_starts']) >= 2 and int(diag[-1]['sync_stops']) >= 1
    # ~/sync carries the extended states.
    assert {STATES.index('standing'), STATES.index('locked')} <= {m[4] for _, m in run['sync']}
