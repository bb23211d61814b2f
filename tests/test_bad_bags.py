"""
Bad bags, for read_bag and for daq_node: a clear error, never a hang or a trace.

Truncated at many points, empty, corrupt bytes (seeded), the wrong message type, missing
joints, stamps that go back or repeat, non-finite angles, no messages, and the unfinished
bag a killed recorder leaves.  read_bag raises GaitDataError naming the bag (or, for a
corruption that leaves valid records, returns finite, increasing data); daq_node exits with
status 1 and one line naming the bag.
"""

import os
import shutil
import subprocess
import sys
import time

from cocpg_ros import gait_io
import numpy as np
import pytest
from support.paths import ROOT
from support.ros_helpers import node_env

SEED = 20260727
OPENSIM = os.path.join(ROOT, 'bags', 'opensim_subject01')


def _write(path, stamps_s, names=gait_io.JOINTS, angles=None, msgtype=None):
    """Write a bag of JointState (or ``msgtype``) on JOINT_TOPIC with these header stamps."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    ts = get_typestore(Stores.ROS2_JAZZY)
    js = ts.types['sensor_msgs/msg/JointState']
    header, stamp = ts.types['std_msgs/msg/Header'], ts.types['builtin_interfaces/msg/Time']
    with Writer(str(path), version=9, storage_plugin=StoragePlugin.MCAP) as w:
        if msgtype:
            f64 = ts.types[msgtype]
            c = w.add_connection(gait_io.JOINT_TOPIC, msgtype, typestore=ts)
            w.write(c, 1, ts.serialize_cdr(f64(data=1.0), msgtype))
            return path
        c = w.add_connection(gait_io.JOINT_TOPIC, js.__msgtype__, typestore=ts)
        for i, t in enumerate(stamps_s):
            ns = int(round(t * 1e9))
            pos = np.radians(angles[i] if angles is not None else [10.0, -10.0, 20.0, 5.0])
            msg = js(header=header(stamp=stamp(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9),
                                   frame_id=''), name=list(names), position=np.array(pos),
                     velocity=np.empty(0), effort=np.empty(0))
            w.write(c, 1_000_000 * (i + 1), ts.serialize_cdr(msg, js.__msgtype__))
    return path


def make_bad_bag(tmp_path, kind):
    """Return the path of a bad bag of ``kind`` and the words its error must contain."""
    t = np.arange(50) * 0.01
    bag = tmp_path / kind
    if kind == 'empty_file':
        shutil.copytree(OPENSIM, bag)
        next(bag.glob('*.mcap')).write_bytes(b'')
        return bag, 'cannot open'
    if kind == 'truncated':
        shutil.copytree(OPENSIM, bag)
        f = next(bag.glob('*.mcap'))
        f.write_bytes(f.read_bytes()[: f.stat().st_size * 2 // 3])
        return bag, 'cannot open'
    if kind == 'wrong_type':
        return _write(bag, t, msgtype='std_msgs/msg/Float64'), 'expected sensor_msgs'
    if kind == 'missing_joints':
        return _write(bag, t, names=('right_hip', 'left_hip', 'knee_r', 'knee_l')), 'lacks'
    if kind == 'stamps_back':
        t2 = t.copy()
        t2[30:] -= 0.2
        return _write(bag, t2), 'not increasing at sample 30'
    if kind == 'stamps_repeat':
        t2 = t.copy()
        t2[20] = t2[19]
        return _write(bag, t2), 'not increasing at sample 20'
    if kind == 'nan_angle':
        a = np.tile([10.0, -10.0, 20.0, 5.0], (len(t), 1))
        a[7, 2] = np.nan
        return _write(bag, t, angles=a), 'finite'
    if kind == 'no_messages':
        return _write(bag, []), 'no messages'
    if kind == 'names_positions':  # 4 names, 3 positions: it was called damaged
        return _write(bag, t, angles=np.tile([10.0, -10.0, 20.0], (len(t), 1))), (
            '4 names and 3 positions')
    if kind == 'unfinished':  # what a SIGKILLed recorder leaves: no summary, no metadata
        shutil.copytree(OPENSIM, bag)
        (bag / 'metadata.yaml').unlink()
        f = next(bag.glob('*.mcap'))
        f.write_bytes(f.read_bytes()[: f.stat().st_size - 500])
        return bag, 'bag-recover'
    raise ValueError(kind)


KINDS = ['empty_file', 'truncated', 'wrong_type', 'missing_joints', 'stamps_back',
         'stamps_repeat', 'nan_angle', 'no_messages', 'unfinished', 'names_positions']


@pytest.mark.core
@pytest.mark.parametrize('kind', KINDS)
def test_read_bag_refuses_a_bad_bag_naming_it(tmp_path, kind):
    bag, words = make_bad_bag(tmp_path, kind)
    with pytest.raises(gait_io.GaitDataError) as e:
        gait_io.read_bag(str(bag))
    assert str(bag) in str(e.value) and words in str(e.value), str(e.value)


def _check_outcome(path):
    """read_bag on a damaged bag: GaitDataError naming it, or finite, increasing data."""
    try:
        rec = gait_io.read_bag(str(path))
    except gait_io.GaitDataError as e:
        assert str(path) in str(e)
        return 'refused'
    assert np.all(np.isfinite(rec.angles)) and np.all(np.diff(rec.t) > 0)
    return 'read'


@pytest.mark.core
def test_truncation_anywhere_and_corrupt_bytes_never_crash_or_hang(tmp_path):
    """Cut the shipped OpenSim bag at 60 points; flip bytes in 60 copies (seed logged)."""
    rng = np.random.default_rng(SEED)
    print(f'seed {SEED}')
    src = next(p for p in os.listdir(OPENSIM) if p.endswith('.mcap'))
    data = open(os.path.join(OPENSIM, src), 'rb').read()
    outcomes = {}
    t0 = time.monotonic()
    cuts = np.unique(np.concatenate([[0, 1, 8, 9, 100], rng.integers(10, len(data), 55)]))
    for i, cut in enumerate(cuts):
        bag = tmp_path / f'cut{i}'
        shutil.copytree(OPENSIM, bag)
        (bag / src).write_bytes(data[:cut])
        outcomes[f'cut at {cut}'] = _check_outcome(bag)
    for i in range(60):
        bag = tmp_path / f'flip{i}'
        shutil.copytree(OPENSIM, bag)
        b = bytearray(data)
        for j in rng.integers(0, len(b), int(rng.integers(1, 50))):
            b[j] = int(rng.integers(0, 256))
        (bag / src).write_bytes(bytes(b))
        outcomes[f'corrupt {i}'] = _check_outcome(bag)
    seconds = time.monotonic() - t0
    counts = {v: list(outcomes.values()).count(v) for v in set(outcomes.values())}
    print(f'{len(outcomes)} damaged bags in {seconds:.1f} s: {counts}')
    assert all(v == 'refused' for k, v in outcomes.items() if k.startswith('cut'))
    assert seconds < 60.0


@pytest.mark.ros
def test_daq_node_stops_on_each_bad_bag_with_one_line_naming_it(tmp_path):
    bags = {k: make_bad_bag(tmp_path, k) for k in KINDS}
    procs = {}
    for k, (bag, _) in bags.items():  # all at once: each exits by itself, or hangs
        procs[k] = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.daq_node', '--ros-args',
                                     '-p', f'bag:={bag}'], env=node_env(),
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    failures = []
    for k, proc in procs.items():
        try:
            _, err = proc.communicate(timeout=60.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            failures.append(f'{k}: no exit within 60 s')
            continue
        bag, words = bags[k]
        lines = [ln for ln in err.strip().splitlines() if 'cannot start' in ln]
        if proc.returncode != 1 or 'Traceback' in err or len(lines) != 1 or \
                str(bag) not in lines[0] or words not in lines[0]:
            failures.append(f'{k}: status {proc.returncode}, stderr {err!r}')
    assert not failures, '\n'.join(failures)


@pytest.mark.core
def test_a_bare_mcap_file_is_a_bag_for_every_tool():
    # daq_node and cocpg fit read a bare .mcap (read_bag); cocpg evaluate asks bag_topics
    # first, which refused it as "not a rosbag2 folder".
    mcap = os.path.join(OPENSIM, 'opensim_subject01.mcap')
    assert gait_io.bag_topics(mcap)[gait_io.JOINT_TOPIC] == 'sensor_msgs/msg/JointState'
    assert len(gait_io.read_bag(mcap).t) == len(gait_io.read_bag(OPENSIM).t)
    with pytest.raises(gait_io.GaitDataError, match='no such bag'):
        gait_io.bag_topics(os.path.join(OPENSIM, 'missing.mcap'))
