"""daq_node replaying the shipped bags: rate, fidelity to the recording, speed, loop, bad bags."""

import os
import re
import time

from cocpg_ros.gait_io import read_bag
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray
from std_srvs.srv import Trigger
from support.paths import ROOT
from support.ros_helpers import joint_state, running_node, start_node, stop_node

GAITPRINT = os.path.join(ROOT, 'bags', 'gaitprint_healthy_young')
OPENSIM = os.path.join(ROOT, 'bags', 'opensim_subject01')
MODULE = 'cocpg_ros.daq_node'
LSB_RAD = 20.0 / (2 ** 16 - 1) / 1.6  # default ADC step in rad (+-10 V, 16 bits, 1.6 V/rad)


def daq(*args, probe_name='probe_daq'):
    return running_node(*args, probe_name=probe_name, module=MODULE)


def restart_and_record(probe, seconds):
    """Call ~/restart, record ``seconds`` of samples; return (restart stamp ns, samples)."""
    ref = probe.record(JointState, '/daq/joint_states', joint_state, depth=5000)
    probe.wait_for(lambda: len(probe.snapshot(ref)) > 100, 20.0, 'DAQ samples')
    res = probe.call(Trigger, '/daq/restart', Trigger.Request())
    assert res.success, res.message
    start_ns = int(re.search(r'from stamp (\d+) ns', res.message).group(1))
    time.sleep(seconds)
    samples = [m for _, m in probe.snapshot(ref) if m[0] >= start_ns]
    return start_ns, samples


def expected(rec, start_ns, samples, speed=1.0, offset=0.0, loop=True):
    """Return the source recording at each sample's replay time (rad), and the stamps."""
    stamps = np.array([s[0] for s in samples], dtype=np.int64)
    tau = offset + speed * (stamps - start_ns) * 1e-9
    if loop:  # past the end of the recording the replay starts again at its beginning
        tau = np.where(tau > rec.t[-1], tau % rec.t[-1], tau)
    return np.column_stack([np.interp(tau, rec.t, np.radians(rec.angles[:, j]))
                            for j in range(4)]), stamps


@pytest.mark.ros
class TestQuietReplay:
    """One daq_node without noise for two tests; each starts the replay anew (``~/restart``)."""

    @pytest.fixture(scope='class')
    def quiet(self):
        """Yield the probe; the node is stopped at the class's end, before the module's next."""
        with daq('-p', 'noise_std:=0.0') as (proc, probe):
            yield probe
        assert proc.returncode == 0, proc.stderr_text

    def test_publishes_99_percent_at_1khz_and_matches_the_recording_within_quantisation(
            self, quiet):
        rec = read_bag(GAITPRINT)
        start_ns, samples = restart_and_record(quiet, 5.0)
        want, stamps = expected(rec, start_ns, samples)
        span = (stamps[-1] - stamps[0]) * 1e-9
        assert len(set(stamps)) >= 0.99 * 1000 * span and span > 4.5
        assert all(s[1] == ['right_hip', 'left_hip', 'right_knee', 'left_knee'] for s in samples)
        got = np.array([s[2] for s in samples])
        assert np.abs(got - want).max() <= 0.5 * LSB_RAD + 1e-9  # the ADC's quantisation only

    def test_a_live_speed_change_continues_the_replay_without_a_jump(self, quiet):
        # The class's last test: it leaves the node at speed 1.2.
        rec = read_bag(GAITPRINT)
        ref = quiet.record(JointState, '/daq/joint_states', joint_state, depth=10000)
        start_ns, _ = restart_and_record(quiet, 2.5)
        assert quiet.set_params(quiet.params('daq'), speed=1.2)[0].successful
        time.sleep(2.5)
        samples = [m for _, m in quiet.snapshot(ref) if m[0] >= start_ns]
        stamps = (np.array([s[0] for s in samples], dtype=np.int64) - start_ns) * 1e-9
        got = np.array([s[2][0] for s in samples])
        hip = np.radians(rec.angles[:, 0])
        # The replay is the recording at speed 1 up to some switch time, then at 1.2 from where
        # it was (continuous): find the switch time; a jump in recording time would fit none.
        best = np.inf
        for switch in np.arange(2.4, 4.5, 0.001):
            tau = np.where(stamps < switch, stamps, switch + 1.2 * (stamps - switch))
            best = min(best, np.abs(np.interp(tau, rec.t, hip) - got).max())
        assert best <= 0.5 * LSB_RAD + 1e-9, best


@pytest.mark.ros
def test_noise_is_the_modelled_white_noise():
    rec = read_bag(GAITPRINT)
    with daq('-p', 'noise_std:=0.01') as (proc, probe):  # 10 mV = 6.25 mrad
        start_ns, samples = restart_and_record(probe, 3.0)
    want, _ = expected(rec, start_ns, samples)
    err = np.array([s[2] for s in samples]) - want
    assert abs(err.std() / (0.01 / 1.6) - 1.0) < 0.1 and abs(err.mean()) < 1e-3


@pytest.mark.ros
def test_speed_and_start_offset_do_what_they_say():
    rec = read_bag(GAITPRINT)
    with daq('-p', 'noise_std:=0.0', '-p', 'speed:=1.2', '-p', 'start_offset:=10.0') as (
            proc, probe):
        start_ns, samples = restart_and_record(probe, 3.0)
    want, _ = expected(rec, start_ns, samples, speed=1.2, offset=10.0)
    assert np.abs(np.array([s[2] for s in samples]) - want).max() <= 0.5 * LSB_RAD + 1e-9


@pytest.mark.ros
def test_loop_replays_and_no_loop_stops():
    rec = read_bag(OPENSIM)  # 2.5 s
    with daq('-p', f'bag:={OPENSIM}', '-p', 'noise_std:=0.0') as (proc, probe):
        start_ns, samples = restart_and_record(probe, 4.0)
    want, stamps = expected(rec, start_ns, samples, loop=True)
    assert (stamps[-1] - start_ns) * 1e-9 > 3.5  # past the end: looped
    assert np.abs(np.array([s[2] for s in samples]) - want).max() <= 0.5 * LSB_RAD + 1e-9
    with daq('-p', f'bag:={OPENSIM}', '-p', 'loop:=false') as (proc, probe):
        start_ns, samples = restart_and_record(probe, 4.0)
    stamps = np.array([s[0] for s in samples], dtype=np.int64)
    assert abs((stamps[-1] - start_ns) * 1e-9 - rec.t[-1]) < 0.01  # stopped at the end


@pytest.mark.ros
def test_heel_contacts_are_published():
    with daq() as (proc, probe):
        contacts = probe.record(UInt8MultiArray, '/daq/heel_contact', lambda m: list(m.data),
                                depth=5000)
        probe.wait_for(lambda: len(probe.snapshot(contacts)) > 2000, 20.0, 'contacts')
        values = np.array([c for _, c in probe.snapshot(contacts)])
    assert values.shape[1] == 2 and set(np.unique(values)) <= {0, 1}
    assert 0.4 < values.mean() < 0.8  # stance is about 60 % of the stride


def _damaged(tmp_path, kind):
    import shutil
    bag = tmp_path / kind
    if kind == 'missing':
        return bag
    shutil.copytree(OPENSIM, bag)
    mcap = next(bag.glob('*.mcap'))
    if kind == 'truncated':
        mcap.write_bytes(mcap.read_bytes()[:2000])
    elif kind == 'empty':
        mcap.write_bytes(b'')
    elif kind == 'no_metadata':
        (bag / 'metadata.yaml').unlink()
    return bag


@pytest.mark.ros
@pytest.mark.parametrize('kind', ['missing', 'truncated', 'empty', 'no_metadata'])
def test_a_bad_bag_stops_the_node_at_once_naming_it(tmp_path, kind):
    bag = _damaged(tmp_path, kind)
    t0 = time.monotonic()
    proc = start_node('-p', f'bag:={bag}', module=MODULE)
    try:
        proc.wait(timeout=20.0)
    except Exception:
        stop_node(proc)
        raise AssertionError('daq_node did not exit on a bad bag') from None
    err = proc.stderr.read()
    assert proc.returncode == 1, err
    assert str(bag) in err and 'cannot start' in err and 'Traceback' not in err
    assert time.monotonic() - t0 < 15.0


@pytest.mark.ros
def test_a_bag_without_the_joints_stops_the_node(tmp_path):
    proc = start_node('-p', f'bag:={OPENSIM}', '-p', 'joint_names:=[a,b,c,d]', module=MODULE)
    proc.wait(timeout=20.0)
    err = proc.stderr.read()
    assert proc.returncode == 1 and 'lacks joint' in err, err


@pytest.mark.core
@pytest.mark.parametrize('noise_std', [0.0, 0.001, 0.5])
def test_the_per_sample_sensor_chain_is_the_array_one_bit_for_bit(noise_std):
    from cocpg_ros.daq_node import NOISE_BLOCK, SensorChain
    rng = np.random.default_rng(7)
    # Angles across the ADC range and beyond it (clipping), 3 noise blocks and a bit.
    angles = rng.uniform(-8.0, 8.0, (3 * NOISE_BLOCK + 17, 4))
    a = SensorChain(1.6, 0.2, 16, -10.0, 10.0, noise_std, seed=3)
    b = SensorChain(1.6, 0.2, 16, -10.0, 10.0, noise_std, seed=3)
    out = [0.0] * 4
    for row in angles:
        want = a.measure(row)
        b.measure_into(row.tolist(), out)
        assert np.array_equal(np.array(out), want)
