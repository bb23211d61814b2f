"""docs/NODE.md, "With ros2_control": its configuration and commands name what the node has."""

import os
import re

from cocpg_ros.node_params import PARAMS
from support.paths import ROOT
import yaml


def section():
    with open(os.path.join(ROOT, 'docs', 'NODE.md'), encoding='utf-8') as f:
        text = f.read()
    start = text.index('## With ros2_control')
    return text[start:text.index('\n## ', start + 1)]


def test_the_joint_trajectory_controller_configuration_takes_the_preview():
    text = section()
    blocks = re.findall(r'```yaml\n(.*?)```', text, re.S)
    assert len(blocks) == 1, blocks
    cfg = yaml.safe_load(blocks[0])
    name = 'exo_trajectory_controller'
    assert cfg['controller_manager']['ros__parameters'][name]['type'] == \
        'joint_trajectory_controller/JointTrajectoryController'
    jtc = cfg[name]['ros__parameters']
    assert jtc['joints'] == list(PARAMS['joint_names'].default)
    assert set(jtc['command_interfaces']) <= {'position', 'velocity'}
    assert jtc['interpolation_method'] == 'splines'
    assert jtc['allow_nonzero_velocity_at_trajectory_end'] is True
    # The remapping puts the preview on the controller's own topic.
    assert f'-r /cocpg/trajectory:=/{name}/joint_trajectory' in text


def test_the_commands_of_the_section_use_parameters_and_executables_that_exist():
    text = section()
    for p in re.findall(r'-p ([a-z_.]+):=', text):
        assert p in PARAMS or p in ('rate_hz', 'max_age_s'), p
    with open(os.path.join(ROOT, 'setup.py'), encoding='utf-8') as f:
        scripts = f.read()
    for exe in re.findall(r'ros2 run cocpg_ros (\w+)', text):
        assert f"'{exe} = cocpg_ros.entry:" in scripts, exe
    assert '-r /cocpg/commands:=/exo_position_controller/commands' in text
    for arg in ('trajectory:=true', 'lean:=true'):
        assert arg in text
