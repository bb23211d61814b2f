"""
Process faults while recording: the generator and the recorder killed.

The generator is killed (SIGKILL) and restarted while the recorder records; the recorder is
killed with SIGKILL.
The recorder hands its data to the OS at least every ``--flush-interval`` seconds, so a
SIGKILL loses at most the messages of that interval plus the writer's backlog; what it had
flushed is read back with ``cocpg bag-recover``.
"""

import os
import signal
import subprocess
import sys
import time

from cocpg_ros import gait_io
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from support.bags import read_stamps
from support.paths import ROOT
from support.ros_helpers import assert_safe_stream, CONFIG, joint_state, node_env, Probe
from support.ros_helpers import start_node, stop_node

pytestmark = pytest.mark.ros

FLUSH_S = 0.5
BACKLOG_S = 0.25  # what the writer thread may be behind at 2 kHz (it keeps up with 4.5 kHz)


def cocpg(*args, timeout=60):
    return subprocess.run([sys.executable, '-m', 'cocpg_ros.cli', *args], cwd=ROOT,
                          env=node_env(), capture_output=True, text=True, timeout=timeout)


def start_recorder(out, *topics, flush=FLUSH_S):
    # SIGKILLed in this file: UDP only (support.ros_helpers.node_env)
    return subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cli', 'record', '-o', str(out),
                             '--flush-interval', str(flush), *topics], cwd=ROOT,
                            env=node_env(killed=True), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_recording(rec, topic, timeout=20.0):
    """Wait for the recorder's 'recording TOPIC' line (it has subscribed)."""
    t_end = time.monotonic() + timeout
    seen = []
    while time.monotonic() < t_end:
        line = rec.stderr.readline()
        seen.append(line)
        if f'recording {topic}' in line:
            return
    raise AssertionError(f'the recorder did not subscribe: {"".join(seen)}')


def children(pid):
    """Return the pids of the processes whose parent is ``pid``."""
    out = []
    for d in os.listdir('/proc'):
        if d.isdigit():
            try:
                with open(f'/proc/{d}/stat') as f:
                    if int(f.read().rsplit(')', 1)[1].split()[1]) == pid:
                        out.append(int(d))
            except OSError:
                pass
    return out


def alive(pid):
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


def test_sigkill_of_the_recorder_loses_at_most_the_flush_interval(tmp_path):
    out = tmp_path / 'rec'
    node = start_node('--params-file', CONFIG)
    probe = Probe('probe_kill')
    try:
        ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=5000)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 100, 20.0, 'the first references')
        rec = start_recorder(out, '/cocpg/reference', '/cocpg/phase')
        wait_recording(rec, '/cocpg/phase')
        time.sleep(4.0)
        last_sent = probe.snapshot(ref)[-1][1][0]  # the newest sample the probe has
        os.kill(rec.pid, signal.SIGKILL)
        rec.wait(timeout=10.0)
    finally:
        probe.close()
        stop_node(node)
    assert rec.returncode == -signal.SIGKILL
    assert not (out / 'metadata.yaml').exists()  # killed: no summary, no metadata
    with pytest.raises(gait_io.GaitDataError, match='bag-recover'):
        gait_io.read_bag(str(out))
    r = cocpg('bag-recover', str(out), '-o', str(tmp_path / 'recovered'))
    assert r.returncode == 0, r.stderr
    print(r.stdout.strip())
    stamps, _ = read_stamps(str(tmp_path / 'recovered'), '/cocpg/reference')
    # What was flushed is whole: every sample on the 1 ms grid from the first one recorded.
    assert len(stamps) > 2000 and np.all(np.diff(stamps) == 1_000_000)
    lost_s = (last_sent - stamps[-1]) * 1e-9
    print(f'lost the last {lost_s:.3f} s (bound {FLUSH_S + BACKLOG_S:g} s)')
    assert lost_s <= FLUSH_S + BACKLOG_S
    # The second topic is there too (subscribed up to a discovery period later).
    phase = read_stamps_any(str(tmp_path / 'recovered'), '/cocpg/phase')
    assert len(phase) > 2000 and max(phase) > last_sent - 1e9 * (FLUSH_S + BACKLOG_S)


def read_stamps_any(bag, topic):
    from rosbags.rosbag2 import Reader
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [t for _, t, _ in reader.messages(connections=conns)]


def test_recover_refuses_what_it_cannot_use(tmp_path):
    r = cocpg('bag-recover', str(tmp_path / 'absent'), '-o', str(tmp_path / 'x'))
    assert r.returncode == 2 and 'no such bag' in r.stderr
    junk = tmp_path / 'junk'
    junk.mkdir()
    (junk / 'junk.mcap').write_bytes(b'\x89MCAP0\r\n' + bytes(50))
    r = cocpg('bag-recover', str(junk), '-o', str(tmp_path / 'y'))
    assert r.returncode == 2 and 'no complete message' in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / 'y').exists()


def test_the_generator_killed_and_restarted_while_recording(tmp_path):
    out = tmp_path / 'rec'
    node = start_node('--params-file', CONFIG, killed=True)
    probe = Probe('probe_restart')
    try:
        ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=5000)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 100, 20.0, 'the first references')
        rec = start_recorder(out, '/cocpg/reference')
        wait_recording(rec, '/cocpg/reference')
        time.sleep(2.5)
        workers = children(node.pid)
        node.kill()  # SIGKILL: no blend-out, no goodbye
        node.wait(timeout=10.0)
        t_kill = time.monotonic()
        time.sleep(1.0)
        n_first = len(probe.snapshot(ref))
        node = start_node('--params-file', CONFIG, killed=True)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > n_first + 2500, 30.0,
                       'the restarted generator')
        rec.send_signal(signal.SIGTERM)
        rec.wait(timeout=20.0)
        received = probe.snapshot(ref)
    finally:
        probe.close()
        _, err = stop_node(node)
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == 0, rec.stderr.read()
    assert 'Traceback' not in err, err
    # The calibration worker does not outlive its killed parent.
    deadline = time.monotonic() + 10.0
    while any(alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert workers and not any(alive(p) for p in workers), workers
    # The two runs, split where the stamps jump (the last samples of the first run may be
    # taken by the probe after the kill).
    split = int(np.argmax(np.diff([m[0] for _, m in received]))) + 1
    first, second = received[:split], received[split:]
    assert first[-1][0] < t_kill + 0.5 and second[0][0] > t_kill
    for run in (first, second):
        assert_safe_stream(run)
    # (The new generator starts from the standing pose, as every start does; its first
    # samples go out before DDS has matched the probe, so that is tested offline, in
    # test_reference.py::test_starts_standing_and_blends_into_the_gait.)
    # The bag holds both runs, each complete on its own grid, with the gap between them.
    stamps, _ = read_stamps(str(out), '/cocpg/reference')
    steps = np.diff(stamps)
    gaps = np.flatnonzero(steps != 1_000_000)
    gap = [int(np.argmax(steps))]
    assert steps[gap[0]] > 1e9, steps[gaps]
    # Any other step off the grid is a re-anchor of a stalled sample thread (docs/SAFETY.md
    # L2: a stall over 0.25 s on a loaded machine), never a multiple of the period (that
    # would be samples lost by the recorder), and the probe saw the same jump.
    seen_steps = set(np.diff([m[0] for _, m in received]).tolist())
    for i in gaps:
        if i != gap[0]:
            assert steps[i] % 1_000_000 != 0 and steps[i] in seen_steps, steps[gaps]
    # Nothing the probe got while the recorder held each run is missing from the bag.  (The
    # restarted publisher is matched by DDS discovery in the recorder's process on its own
    # time: up to about a second and a half later than the probe on a busy machine; that
    # start is DDS's, bounded here, not a loss of the recorder.)
    seen = np.array([m[0] for _, m in received], dtype=np.int64)
    for run in (stamps[:gap[0] + 1], stamps[gap[0] + 1:]):
        held = seen[(seen >= run[0]) & (seen <= run[-1])]
        assert len(np.intersect1d(held, run)) >= 0.99 * len(held)
    second_seen = np.array([m[0] for _, m in second], dtype=np.int64)
    assert stamps[gap[0] + 1] - second_seen[0] < 3_000_000_000
