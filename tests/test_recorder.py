"""cocpg record: SIGTERM mid-run leaves a readable bag with what was sent; OUT is not reused."""

import os
import signal
import subprocess
import sys
import time

from conftest import ROOT
import numpy as np
from ros_helpers import CONFIG, node_env, start_node, stop_node


def read_stamps(bag, topic):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    ts = get_typestore(Stores.ROS2_JAZZY)
    stamps, log_times = [], []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, log_time, raw in reader.messages(connections=conns):
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            stamps.append(msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec)
            log_times.append(log_time)
    return np.array(stamps, dtype=np.int64), np.array(log_times, dtype=np.int64)


def test_sigterm_leaves_a_readable_bag_with_what_was_sent(tmp_path):
    node = start_node('--params-file', CONFIG)
    out = tmp_path / 'rec'
    rec = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cli', 'record', '-o', str(out),
                            '/cocpg/reference'], cwd=ROOT, env=node_env(),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(6.0)
        rec.send_signal(signal.SIGTERM)
        rec.wait(timeout=20.0)
    finally:
        if rec.poll() is None:
            rec.kill()
        stop_node(node)
    assert rec.returncode == 0, rec.stderr.read()
    stamps, log_times = read_stamps(str(out), '/cocpg/reference')
    assert len(stamps) > 2000
    # What was sent while recording: every sample on the 1 ms grid between the first and the
    # last one received.
    expected = (stamps.max() - stamps.min()) // 1_000_000 + 1
    assert len(np.unique(stamps)) >= 0.99 * expected
    # Receive time as log time, the message's own stamp kept: close but not equal.
    assert np.all(log_times >= stamps - 1_000_000) and np.median(log_times - stamps) < 5e7


def test_existing_output_is_refused(tmp_path):
    out = tmp_path / 'rec'
    out.mkdir()
    (out / 'keep.txt').write_text('mine')
    r = subprocess.run([sys.executable, '-m', 'cocpg_ros.cli', 'record', '-o', str(out)],
                       cwd=ROOT, env=node_env(), capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and 'exists' in r.stderr
    assert (out / 'keep.txt').read_text() == 'mine' and len(os.listdir(out)) == 1
