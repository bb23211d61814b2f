"""
The node parameter table (cocpg_ros/node_params.py) against everything made or checked from it.

Both directions everywhere: a parameter in the table but missing from the node, the params
file, docs/NODE.md or the tools fails here, and so does one that they have and the table
lacks.  The node is built in-process (rclpy's own test style), so this takes a second.
"""

import os
import re

from cocpg_core.params import PARAM_SPECS
from cocpg_ros import node_params
from cocpg_ros.node_params import NODE_PARAMS, PARAMS
from cocpg_ros.params_file import (load_model_parameters, NODE_ONLY_PARAMETERS,
                                   ParamsFileError)
import pytest
from rcl_interfaces.msg import ParameterType
import rclpy
from rclpy.context import Context
from support.paths import ROOT
import yaml

NODE_ROWS = [p for p in NODE_PARAMS if p.group != 'model']


@pytest.fixture(scope='module')
def node():
    from cocpg_ros.cocpg_node import CocpgNode
    ctx = Context()
    rclpy.init(context=ctx)
    n = CocpgNode(context=ctx)
    yield n
    n.destroy_node()
    rclpy.shutdown(context=ctx)


def test_the_model_rows_are_the_models_specs():
    assert [p.name for p in NODE_PARAMS if p.group == 'model'] == [s.name for s in PARAM_SPECS]
    assert len(PARAMS) == len(NODE_PARAMS)  # no name twice


def test_the_node_declares_exactly_the_table(node):
    declared = set(node._parameters)
    assert declared - node_params.ROS_PARAMETERS == set(PARAMS), (declared ^ set(PARAMS))
    assert declared - set(PARAMS) == node_params.ROS_PARAMETERS  # rclpy's own, both ways


@pytest.mark.parametrize('p', NODE_PARAMS, ids=lambda p: p.name)
def test_each_descriptor_and_default_come_from_the_table(node, p):
    d = node.describe_parameter(p.name)
    assert d.description.startswith(p.text) and d.read_only == p.read_only
    value = node.get_parameter(p.name).value
    assert (list(value) if p.kind.endswith('_array') else value) == p.declared_default
    # What ROS declares is the table's default, as a list; the table's own stays a tuple.
    assert isinstance(p.default, tuple) == p.kind.endswith('_array')
    if p.kind.endswith('_array'):
        assert node.describe_parameter(p.name).type == {
            'double_array': ParameterType.PARAMETER_DOUBLE_ARRAY,
            'string_array': ParameterType.PARAMETER_STRING_ARRAY}[p.kind]
    if p.kind == 'double':
        r = d.floating_point_range[0]
        assert (r.from_value, r.to_value) == (p.low, p.high)
    elif p.kind == 'integer':
        r = d.integer_range[0]
        assert (r.from_value, r.to_value) == (p.low, p.high)


def test_no_user_of_the_table_can_change_a_default():
    arrays = [p for p in NODE_PARAMS if p.kind.endswith('_array')]
    assert arrays
    for p in arrays:
        with pytest.raises(AttributeError):
            p.default.append(0.0)
        declared = p.declared_default
        declared.append(0.0)  # a list of its own each time
        assert len(p.declared_default) == len(p.default)


def test_the_shipped_params_file_holds_exactly_the_table_at_its_defaults():
    with open(os.path.join(ROOT, 'config', 'cocpg.yaml')) as f:
        values = yaml.safe_load(f)['cocpg']['ros__parameters']
    assert set(values) == set(PARAMS), set(values) ^ set(PARAMS)
    for name, v in values.items():
        default = PARAMS[name].declared_default
        if isinstance(default, list) and all(isinstance(x, float) for x in default):
            # the file rounds radians to 4 decimals
            assert v == pytest.approx(default, abs=1e-4), name
        else:
            assert v == default, name


def _node_md_rows():
    text = open(os.path.join(ROOT, 'docs', 'NODE.md')).read()
    table = text[text.index("The node's own:"):text.index('`ros2 param set` rules')]
    rows = {}
    for line in table.splitlines():
        m = re.match(r'\| ((?:`[^`]+`(?:, )?)+) \| ([^|]+) \|', line)
        if m:
            names = re.findall(r'`([^`]+)`', m.group(1))
            defaults = [d.strip() for d in m.group(2).split(',')]
            if len(defaults) != len(names):  # one default for all (an array's, in words)
                defaults = [m.group(2).strip()] * len(names)
            rows.update(zip(names, defaults))
    return text, rows


def test_docs_node_md_lists_exactly_the_node_parameters_with_their_defaults():
    text, rows = _node_md_rows()
    assert set(rows) == {p.name for p in NODE_ROWS}, set(rows) ^ {p.name for p in NODE_ROWS}
    for p in NODE_ROWS:
        shown = rows[p.name]
        if p.kind in ('double', 'integer'):
            assert float(shown) == pytest.approx(p.default), p.name
        elif p.kind == 'bool':
            assert shown == str(p.default).lower(), p.name
        elif p.kind == 'string':
            assert shown.strip('`') == p.default, p.name
    for s in PARAM_SPECS:  # the model's are listed in one sentence, defined in MODEL.md
        assert f'`{s.name}`' in text, s.name


def test_the_tools_accept_every_node_parameter_at_its_default_and_nothing_else(tmp_path):
    rows = {p.name: p.declared_default for p in NODE_ROWS}
    rows.update(dict.fromkeys(node_params.ROS_PARAMETERS, False))
    path = tmp_path / 'all.yaml'
    path.write_text(yaml.safe_dump({'cocpg': {'ros__parameters': rows}}))
    assert load_model_parameters(str(path)) == {}  # all accepted, none is the model's
    assert NODE_ONLY_PARAMETERS >= set(rows)
    path.write_text('cocpg:\n  ros__parameters:\n    sync.enabeld: true\n')
    with pytest.raises(ParamsFileError, match="unknown parameter 'sync.enabeld'"):
        load_model_parameters(str(path))


@pytest.mark.parametrize('line, words', [
    ('rate_hz: 50', 'rate_hz'),
    ('max_velocity: [1.0, 2.0]', 'max_velocity needs 4'),
    ('position_limits: [0, 1, 0, 1, 0, 1, 0, 9]', 'position_limits'),
    ('sync.enabled: 1', 'true or false'),
    ('sync.hysteresis: 100.0', 'sync.hysteresis'),
    ('joint_names: right_hip', 'list of strings'),
    ('joint_names: [a, b]', '4 distinct non-empty names'),
    ('max_velocity: [1.0, 1.0, 1.0, 300.0]', 'max_velocity[3] (left_knee) is 300'),
])
def test_a_bad_node_parameter_in_a_params_file_is_refused_naming_it(tmp_path, line, words):
    path = tmp_path / 'p.yaml'
    path.write_text(f'cocpg:\n  ros__parameters:\n    {line}\n')
    with pytest.raises(ParamsFileError, match=re.escape(words)):
        load_model_parameters(str(path))


def test_the_params_writer_takes_node_parameters_from_the_table_only(tmp_path):
    from cocpg_core.params import CocpgParams
    from cocpg_ros.evaluation import write_params_file
    path = str(tmp_path / 'w.yaml')
    write_params_file(CocpgParams(omega=1.1), path, extra={'sync.phase_offset': (0.1, 'x')})
    assert load_model_parameters(path)['omega'] == 1.1
    with pytest.raises(ValueError, match='not a node parameter'):
        write_params_file(CocpgParams(), path, extra={'sync.phase_ofset': (0.1, 'x')})
    with pytest.raises(ValueError, match='sync.phase_offset'):
        write_params_file(CocpgParams(), path, extra={'sync.phase_offset': (0.9, 'x')})
