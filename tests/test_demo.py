"""The README's main command: fit, closed loop with sync, record, report; all of it checked."""

import subprocess
import sys

import pytest
from support.paths import ROOT
from support.ros_helpers import node_env

pytestmark = pytest.mark.ros


def test_closed_loop_demo_fits_locks_records_and_reports(tmp_path):
    out = tmp_path / 'closed_loop'
    r = subprocess.run([sys.executable, '-m', 'cocpg_ros.demo', '--duration', '10', '--out',
                        str(out)], cwd=ROOT, env=node_env(), capture_output=True, text=True,
                       timeout=240)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    # 1. the wearer fitted by cocpg fit, on strides the replay does not use
    params = (out / 'wearer.yaml').read_text()
    assert 'written by cocpg fit' in params and 'sync.phase_offset' in params
    # 2. the closed loop ran with the fitted parameters and the sync on
    log = (out / 'cocpg_node.log').read_text()
    assert 'sync on: following right_hip' in log
    # 3. every process stopped cleanly; the recorder waited for the generator's blend
    for name in ('cocpg_node', 'daq_node', 'recorder'):
        text = (out / f'{name}.log').read_text()
        assert 'Traceback' not in text and 'KeyboardInterrupt' not in text, text[-2000:]
    assert 'shutting down: blending to standing' in log
    from rosbags.rosbag2 import Reader
    with Reader(str(out / 'bag')) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts['/cocpg/reference'] > 5000 and counts['/daq/joint_states'] > 5000
    assert '/cocpg/sync' in counts
    # 4. the report of cocpg evaluate: errors per joint, frequencies, the lock
    for text in ('COCPG per stride RMS', 'COCPG single lag max', 'stride freq (Hz)',
                 'measured', 'COCPG lock:', 'phase error from the lock on'):
        assert text in r.stdout, r.stdout
    for png in ('closed_loop.png', 'evaluation.png'):
        assert (out / png).stat().st_size > 20000, png
