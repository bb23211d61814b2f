"""
Params files the node cannot use are refused at start, in one line, before rcl reads them.

A file holding nothing for the node (a section named after the executable, an empty file)
would start the node on its defaults in silence; malformed YAML would end in rcl's
traceback; a million-element array would keep rcl's parser busy for minutes.  Each is
started here as ``cocpg_node --ros-args --params-file FILE`` and must exit 1 with one line
on stderr that names the file and the problem.
"""

import subprocess
import sys
import time

import pytest
from support.ros_helpers import node_env

pytestmark = pytest.mark.ros

CASES = {
    # name: (file text, what the line must say)
    'wrong_section': ('cocpg_node:\n  ros__parameters:\n    omega: 0.5\n'
                      '    max_velocity: [2.0, 2.0, 4.0, 4.0]\n',
                      ["sections found are 'cocpg_node'", "'/**'", "'cocpg'"]),
    'empty': ('# only a comment\n', ['empty']),
    'tabs': ('cocpg:\n  ros__parameters:\n\tomega: 1.0\n', ['not valid YAML', 'line 3']),
    'huge_array': (None, ['bytes, more than a params file may have']),
    'long_array': ('cocpg:\n  ros__parameters:\n    harmonic.right_hip: ['
                   + ', '.join(['1.0'] * 2001) + ']\n', ['2001 values']),
    'mixed': ('cocpg:\n  ros__parameters:\n    max_velocity: [2, 2.0, 4, 4]\n',
              ['max_velocity', 'mixes']),
    # rcl said "not initialized", without what is allowed
    'empty_array': ('cocpg:\n  ros__parameters:\n    harmonic.right_hip: []\n',
                    ['an empty array', 'odd number from 3 to']),
}


def test_unusable_params_files_are_refused_in_one_line(tmp_path):
    procs = {}
    for name, (text, _) in CASES.items():  # all at once: the node's imports take seconds
        path = tmp_path / f'{name}.yaml'
        if text is None:  # 1M elements, 5 MB
            text = ('cocpg:\n  ros__parameters:\n    harmonic.right_hip: ['
                    + ', '.join(['1.0'] * 1_000_000) + ']\n')
        path.write_text(text)
        procs[name] = (time.monotonic(), subprocess.Popen(
            [sys.executable, '-m', 'cocpg_ros.cocpg_node', '--ros-args', '--params-file',
             str(path)], env=node_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True))
    results = {}
    t_end = time.monotonic() + 60
    for name, (t0, proc) in procs.items():
        try:
            results[name] = proc.communicate(timeout=max(t_end - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            proc.kill()
            results[name] = proc.communicate()
    for name, (out, err) in results.items():
        proc = procs[name][1]
        lines = [ln for ln in (out + err).splitlines() if ln.strip()]
        assert proc.returncode == 1, f'{name}: exit {proc.returncode}: {out}{err}'
        assert len(lines) == 1, f'{name}: {len(lines)} lines:\n' + '\n'.join(lines)
        line = lines[0]
        assert line.startswith('cocpg_node: cannot start: ') and f'{name}.yaml' in line, line
        for part in CASES[name][1]:
            assert part in line, f'{name}: {part!r} not in {line!r}'


def _edit(text, key, value):
    """Return the params file ``text`` with the line of parameter ``key`` set to ``value``."""
    lines = [f'    {key}: {value}' if ln.strip().startswith(f'{key}:') else ln
             for ln in text.splitlines()]
    assert lines != text.splitlines(), key
    return '\n'.join(lines) + '\n'


# Files the node refuses that cocpg simulate used to accept: (parameter, value).
REFUSED_BY_BOTH = {
    'inverted_limits': ('position_limits', '[0.5, -0.5, -0.6, 1.0, -0.08, 1.5, -0.08, 1.5]'),
    'standing_outside': ('standing_pose', '[0.0, 0.0, 2.0, 120.0]'),
    'omega_min_above_max': ('sync.omega_min', '2.5'),
    'sync_joint_knee': ('sync.joint', 'right_knee'),
    'start_pose_sitting': ('start_pose', 'sitting'),
}


def test_the_node_and_cocpg_simulate_refuse_the_same_files_with_the_same_message(tmp_path):
    from support.ros_helpers import CONFIG
    base = open(CONFIG).read()
    procs = {}
    for name, (key, value) in REFUSED_BY_BOTH.items():
        path = tmp_path / f'{name}.yaml'
        path.write_text(_edit(base, key, value))
        common = {'env': node_env(), 'stdout': subprocess.PIPE, 'stderr': subprocess.PIPE,
                  'text': True}
        procs[name] = (
            path,
            subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cocpg_node', '--ros-args',
                              '--params-file', str(path)], **common),
            subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cli', 'simulate',
                              '--params-file', str(path), '--duration', '1', '-o',
                              str(tmp_path / f'{name}.csv')], **common))
    for name, (path, node, sim) in procs.items():
        node_err = node.communicate(timeout=90)[1].strip().splitlines()
        sim_err = sim.communicate(timeout=90)[1].strip().splitlines()
        assert node.returncode == 1 and len(node_err) == 1, (name, node_err)
        assert sim.returncode == 2 and len(sim_err) == 1, (name, sim_err)
        node_says = node_err[0].split('cocpg_node: cannot start: ', 1)[1]
        sim_says = sim_err[0].split(f'error: {path}: ', 1)[1]
        print(f'{name}: {node_says}')
        assert node_says == sim_says, (name, node_says, sim_says)
