"""Recordings to rosbag2 MCAP bags and back: samples, names, units, signs, and bad input."""

import os

from cocpg_ros import gait_io
import numpy as np
import pytest
from support.cli import cocpg
from support.paths import GAITPRINT_CSV, ROOT, SHARED
import yaml

OPENSIM = os.path.join(SHARED, 'gait-data', 'opensim-subject01')
OPENSIM_IK = os.path.join(OPENSIM, 'subject01_walk_IK_gait10dof18musc.mot')
OPENSIM_GRF = os.path.join(OPENSIM, 'subject01_walk_grf.mot')
HAVE_SHARED = os.path.exists(GAITPRINT_CSV) and os.path.exists(OPENSIM_IK)
GP_HEADER = ('time,thigh_pitch_lt_deg,contact_lt,contact_rt,hip_flexion_lt_deg,'
             'knee_flexion_lt_deg,hip_flexion_rt_deg,knee_flexion_rt_deg')


def small_gaitprint(path, n=400, rate=200.0, bad_time=False):
    """Write a GaitPrint-layout CSV with known angles: right hip = 10 sin, etc."""
    t = np.arange(n) / rate
    if bad_time:
        t[n // 2] = t[n // 2 - 2]
    ph = 2 * np.pi * t
    rows = np.column_stack([t, np.zeros(n), 1000.0 * (np.sin(ph) > 0), 1000.0 * (np.sin(ph) < 0),
                            20 * np.sin(ph + np.pi), 30 + 30 * np.sin(ph + 2.0),
                            20 * np.sin(ph), 30 + 30 * np.sin(ph + 2.0 + np.pi)])
    np.savetxt(path, rows, delimiter=',', header=GP_HEADER, comments='', fmt='%.9f')
    return t, rows


def read_with_mcap(bag_dir):
    """Read /daq/joint_states with mcap and mcap-ros2-support (independent of rosbags)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    mcaps = [f for f in os.listdir(bag_dir) if f.endswith('.mcap')]
    assert len(mcaps) == 1
    out = []
    with open(os.path.join(bag_dir, mcaps[0]), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages(
                topics=[gait_io.JOINT_TOPIC]):
            assert message.log_time == msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
            out.append((message.log_time * 1e-9, list(msg.name), list(msg.position)))
    return out


@pytest.mark.ros
def test_round_trip_rosbags_and_mcap_read_the_same_samples(tmp_path):
    t, rows = small_gaitprint(tmp_path / 'walk.csv')
    out = tmp_path / 'bag'
    r = cocpg('bag-from-csv', str(tmp_path / 'walk.csv'), '-o', str(out))
    assert r.returncode == 0, r.stderr
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    topics = {m['topic_metadata']['name']: m['topic_metadata']['type']
              for m in meta['topics_with_message_count']}
    assert topics == {'/daq/joint_states': 'sensor_msgs/msg/JointState',
                      '/daq/heel_contact': 'std_msgs/msg/UInt8MultiArray'}
    rec = gait_io.read_bag(str(out))
    expected_deg = rows[:, [6, 4, 7, 5]]  # right hip, left hip, right knee, left knee
    np.testing.assert_allclose(rec.angles, expected_deg, rtol=0, atol=1e-8)
    np.testing.assert_allclose(rec.t, t, atol=1e-9)
    assert np.array_equal(rec.contacts, np.column_stack([rows[:, 3] > 500, rows[:, 2] > 500]))
    via_mcap = read_with_mcap(str(out))
    assert len(via_mcap) == len(t)
    assert all(names == list(gait_io.JOINTS) for _, names, _ in via_mcap)
    pos = np.array([p for _, _, p in via_mcap])
    np.testing.assert_allclose(pos, np.radians(expected_deg), rtol=0, atol=1e-10)  # radians
    np.testing.assert_allclose([s for s, _, _ in via_mcap], t, atol=1e-9)


@pytest.mark.ros
def test_joint_names_option(tmp_path):
    small_gaitprint(tmp_path / 'walk.csv')
    out = tmp_path / 'bag'
    r = cocpg('bag-from-csv', str(tmp_path / 'walk.csv'), '-o', str(out), '--joint-names',
              'rh,lh,rk,lk')
    assert r.returncode == 0, r.stderr
    assert read_with_mcap(str(out))[0][1] == ['rh', 'lh', 'rk', 'lk']
    rec = gait_io.read_bag(str(out), joint_names=('rh', 'lh', 'rk', 'lk'))
    assert rec.angles.shape[1] == 4


@pytest.mark.ros
@pytest.mark.skipif(not HAVE_SHARED, reason='shared gait data not present')
def test_opensim_knee_sign_is_flexion_positive_and_contacts_from_forces(tmp_path):
    out = tmp_path / 'os'
    r = cocpg('bag-from-csv', OPENSIM_IK, '--grf', OPENSIM_GRF, '-o', str(out))
    assert r.returncode == 0, r.stderr
    rec = gait_io.read_bag(str(out))
    knees = rec.angles[:, 2:]
    assert knees.max() > 60.0 and knees.min() > -10.0  # flexion positive (OpenSim: negative)
    stance = rec.contacts.mean(axis=0)
    assert np.all(np.abs(stance - 0.64) < 0.03)  # PROVENANCE.md: 64.1 % and 63.6 % stance


@pytest.mark.core
@pytest.mark.skipif(not HAVE_SHARED, reason='shared gait data not present')
@pytest.mark.parametrize('bag, source, grf', [
    ('gaitprint_healthy_young', GAITPRINT_CSV, None),
    ('opensim_subject01', OPENSIM_IK, OPENSIM_GRF),
])
def test_shipped_bags_hold_the_source_recordings(bag, source, grf):
    shipped = gait_io.read_bag(os.path.join(ROOT, 'bags', bag))
    src = gait_io.read_recording(source, grf_path=grf)
    np.testing.assert_allclose(shipped.angles, src.angles, atol=1e-9)
    np.testing.assert_allclose(shipped.t, src.t, atol=1e-9)
    assert np.array_equal(shipped.contacts, src.contacts)
    assert os.path.exists(os.path.join(ROOT, 'bags', bag, 'README.md'))


@pytest.mark.core
@pytest.mark.skipif(not HAVE_SHARED, reason='shared gait data not present')
def test_gaitprint_signs_match_the_source_columns():
    rec = gait_io.read_bag(os.path.join(ROOT, 'bags', 'gaitprint_healthy_young'))
    d = np.genfromtxt(GAITPRINT_CSV, delimiter=',', names=True)
    np.testing.assert_allclose(rec.angles[:, 0], d['hip_flexion_rt_deg'], atol=1e-9)
    np.testing.assert_allclose(rec.angles[:, 3], d['knee_flexion_lt_deg'], atol=1e-9)


# --- bad input ------------------------------------------------------------------------------

@pytest.mark.ros
@pytest.mark.parametrize('case, words', [
    ('missing', 'cannot read'),
    ('columns', 'missing column'),
    ('time', 'not increasing'),
    ('nan', 'finite'),
    ('format', 'unknown format'),
])
def test_bad_recordings_get_a_one_line_error(tmp_path, case, words):
    path = tmp_path / 'walk.csv'
    if case == 'missing':
        path = tmp_path / 'nothing.csv'
    elif case == 'columns':
        path.write_text('time,hip\n0,1\n0.1,2\n')
    elif case == 'time':
        small_gaitprint(path, bad_time=True)
    elif case == 'nan':
        small_gaitprint(path)
        text = path.read_text().splitlines()
        text[5] = ','.join(['nan' if i == 6 else v for i, v in enumerate(text[5].split(','))])
        path.write_text('\n'.join(text) + '\n')
    elif case == 'format':
        path = tmp_path / 'walk.txt'
        path.write_text('x')
    r = cocpg('bag-from-csv', str(path), '-o', str(tmp_path / 'bag'))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], r.stderr
    assert not (tmp_path / 'bag').exists()


@pytest.mark.ros
def test_existing_output_is_refused(tmp_path):
    small_gaitprint(tmp_path / 'walk.csv')
    (tmp_path / 'bag').mkdir()
    r = cocpg('bag-from-csv', str(tmp_path / 'walk.csv'), '-o', str(tmp_path / 'bag'))
    assert r.returncode == 2 and 'exists' in r.stderr


@pytest.fixture
def good_bag(tmp_path):
    small_gaitprint(tmp_path / 'walk.csv')
    rec = gait_io.read_recording(str(tmp_path / 'walk.csv'))
    gait_io.write_bag(rec, str(tmp_path / 'good'))
    return tmp_path / 'good'


def _mcap(bag):
    return next(bag.glob('*.mcap'))


@pytest.mark.core
@pytest.mark.parametrize('damage, words', [
    ('missing', 'no such bag'),
    ('no_metadata', 'metadata.yaml'),
    ('truncated', 'good'),
    ('corrupt', 'good'),
])
def test_bad_bags_get_a_clear_error_naming_the_bag(good_bag, damage, words):
    path = good_bag
    if damage == 'missing':
        path = good_bag.parent / 'absent'
    elif damage == 'no_metadata':
        (good_bag / 'metadata.yaml').unlink()
    elif damage == 'truncated':
        f = _mcap(good_bag)
        f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    elif damage == 'corrupt':
        f = _mcap(good_bag)
        data = bytearray(f.read_bytes())
        rng = np.random.default_rng(0)
        for i in rng.integers(100, len(data) - 100, 400):
            data[i] ^= 0xFF
        f.write_bytes(bytes(data))
    with pytest.raises(gait_io.GaitDataError) as e:
        gait_io.read_bag(str(path))
    assert words in str(e.value)


@pytest.mark.core
def test_bag_of_the_wrong_type_or_without_the_joints(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    ts = get_typestore(Stores.ROS2_JAZZY)
    Float64 = ts.types['std_msgs/msg/Float64']
    wrong = tmp_path / 'wrong'
    with Writer(str(wrong), version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection(gait_io.JOINT_TOPIC, Float64.__msgtype__, typestore=ts)
        w.write(c, 0, ts.serialize_cdr(Float64(data=1.0), Float64.__msgtype__))
    with pytest.raises(gait_io.GaitDataError, match='expected sensor_msgs/msg/JointState'):
        gait_io.read_bag(str(wrong))
    empty = tmp_path / 'empty'
    with Writer(str(empty), version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.add_connection(gait_io.JOINT_TOPIC, 'sensor_msgs/msg/JointState', typestore=ts)
    with pytest.raises(gait_io.GaitDataError, match='no messages'):
        gait_io.read_bag(str(empty))
    rec = gait_io.GaitRecording(t=np.arange(3) * 0.01, angles=np.zeros((3, 4)), contacts=None,
                                source='x')
    gait_io.write_bag(rec, str(tmp_path / 'named'), joint_names=('a', 'b', 'c', 'd'))
    with pytest.raises(gait_io.GaitDataError, match='lacks joint'):
        gait_io.read_bag(str(tmp_path / 'named'))
