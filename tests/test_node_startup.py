"""cocpg_node start-up: params files that load, and bad ones that fail clearly and fast."""

import importlib.util
import os
import time

import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from support.paths import ROOT
from support.ros_helpers import CONFIG, joint_state, running_node, start_node, stop_node


def _run_to_exit(*ros_args, timeout=20.0):
    proc = start_node(*ros_args)
    try:
        proc.wait(timeout=timeout)
    except Exception:
        stop_node(proc)
        raise AssertionError('the node did not exit on a bad configuration') from None
    return proc.returncode, proc.stderr.read()


@pytest.mark.ros
@pytest.mark.parametrize('yaml_text, words', [
    ('cocpg:\n  ros__parameters:\n    omega: 9.0\n', 'omega'),
    ('cocpg:\n  ros__parameters:\n    omgea: 1.0\n', 'omgea'),
    ('cocpg:\n  ros__parameters:\n    rate_hz: 5000\n', 'rate_hz'),
    ('cocpg:\n  ros__parameters:\n    standing_pose: [0.0, 0.0, 100.0, 2.0]\n',
     'standing_pose'),
])
def test_bad_params_file_fails_at_start_naming_the_value(tmp_path, yaml_text, words):
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml_text)
    t0 = time.monotonic()
    rc, err = _run_to_exit('--params-file', str(path))
    assert rc != 0
    assert words in err, err
    assert time.monotonic() - t0 < 15.0


@pytest.mark.ros
def test_params_file_with_whole_numbers_loads(tmp_path):
    path = tmp_path / 'ints.yaml'
    path.write_text('cocpg:\n  ros__parameters:\n    omega: 1\n    p1: 5\n'
                    '    max_velocity: [8, 8, 14, 14]\n')
    with running_node('--params-file', str(path)) as (proc, probe):
        assert probe.get_params(probe.params(), 'omega', 'p1') == [1.0, 5.0]
    assert proc.returncode == 0, proc.stderr_text


@pytest.mark.core
@pytest.mark.parametrize('name', ['cocpg.launch.py', 'closed_loop.launch.py'])
def test_launch_files_are_importable(name):
    launch = pytest.importorskip('launch')
    pytest.importorskip('launch_ros')
    spec = importlib.util.spec_from_file_location('cocpg_launch',
                                                  os.path.join(ROOT, 'launch', name))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert isinstance(mod.generate_launch_description(), launch.LaunchDescription)


@pytest.mark.ros
def test_shipped_params_file_loads_and_names_are_known():
    with running_node('--params-file', CONFIG) as (proc, probe):
        assert probe.get_params(probe.params(), 'omega', 'rate_hz') == [0.9, 1000]
    assert proc.returncode == 0, proc.stderr_text


@pytest.mark.ros
def test_forward_command_output_carries_the_positions():
    with running_node('--params-file', CONFIG, '-p', 'publish_forward_command:=true') as (
            proc, probe):
        cmds = probe.record(Float64MultiArray, '/cocpg/commands', lambda m: list(m.data))
        refs = probe.record(JointState, '/cocpg/reference', joint_state)
        probe.wait_for(lambda: len(probe.snapshot(cmds)) > 200 and len(probe.snapshot(refs))
                       > 200, 20.0, 'commands and references')
        positions = {tuple(m[2]) for _, m in probe.snapshot(refs)}
        recent = [tuple(c) for _, c in probe.snapshot(cmds)[-100:]]
        assert all(len(c) == 4 for c in recent)
        assert sum(c in positions for c in recent) >= 90  # the same samples, in the same order
    assert proc.returncode == 0, proc.stderr_text
