"""The README's main command: the closed-loop bench runs and its bag holds both streams."""

import os
import subprocess
import sys

from conftest import ROOT
from ros_helpers import node_env


def test_closed_loop_demo_completes_with_both_streams(tmp_path):
    out = tmp_path / 'closed_loop'
    r = subprocess.run([sys.executable, '-m', 'cocpg_ros.demo', '--duration', '8', '--out',
                        str(out)], cwd=ROOT, env=node_env(), capture_output=True, text=True,
                       timeout=180)
    assert r.returncode == 0, r.stdout + r.stderr
    from rosbags.rosbag2 import Reader
    with Reader(str(out / 'bag')) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts['/cocpg/reference'] > 4000 and counts['/daq/joint_states'] > 4000
    assert '/cocpg/phase' in counts
    assert 'right_hip' in r.stdout and 'stride frequency' in r.stdout
    png = out / 'closed_loop.png'
    assert png.stat().st_size > 20000 and os.path.exists(out / 'nodes.log')
