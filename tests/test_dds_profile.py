"""The shipped Fast DDS profile: what it sets, that a user's own is kept, that it loads."""

import os
import subprocess
import sys

from cocpg_ros import dds_profile
import pytest
from support.paths import ROOT

pytestmark = pytest.mark.ros  # starts Python processes

VARS = dds_profile.PROFILE_VARIABLES


def test_both_variables_name_the_shipped_profile_unless_the_user_set_one(tmp_path):
    path = os.path.join(ROOT, 'config', 'fastdds.xml')
    clean = {'PATH': '/usr/bin'}
    assert dds_profile.settings(clean, cwd=str(tmp_path)) == {v: path for v in VARS}
    for var in VARS:  # either variable is the user's configuration: nothing is changed
        mine = dict(clean, **{var: '/home/me/my_dds.xml'})
        assert dds_profile.settings(mine, cwd=str(tmp_path)) == {}
        assert dds_profile.environment(mine, cwd=str(tmp_path)) == mine
    for name in dds_profile.WORKING_DIRECTORY_FILES:  # Fast DDS loads these by itself
        own = tmp_path / name
        own.write_text('<profiles/>')
        assert dds_profile.settings(clean, cwd=str(tmp_path)) == {}
        own.unlink()


def test_the_launch_files_keep_a_users_profile_and_set_the_shipped_one_otherwise(tmp_path):
    code = ('import importlib.util, sys; spec = importlib.util.spec_from_file_location('
            '"l", sys.argv[1]); m = importlib.util.module_from_spec(spec); '
            'spec.loader.exec_module(m); '
            'print(sorted((a.name[0].text, a.value[0].text) for a in m.dds_profile()))')
    launch = os.path.join(ROOT, 'launch', 'cocpg.launch.py')
    env = {k: v for k, v in os.environ.items() if k not in VARS}
    out = subprocess.run([sys.executable, '-c', code, launch], env=env, cwd=str(tmp_path),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    shipped = os.path.join(ROOT, 'config', 'fastdds.xml')
    assert out.stdout.strip() == str(sorted((v, shipped) for v in VARS))
    env[VARS[0]] = '/home/me/my_dds.xml'
    out = subprocess.run([sys.executable, '-c', code, launch], env=env, cwd=str(tmp_path),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == '[]', out.stdout + out.stderr


def test_fast_dds_loads_the_profile_without_a_complaint(tmp_path):
    # A profile Fast DDS cannot load is reported (on stdout) when the participant is made.
    code = ('import rclpy; from rclpy.node import Node; rclpy.init(); n = Node("p"); '
            'n.destroy_node(); rclpy.shutdown(); print("ok")')
    env = dds_profile.environment({k: v for k, v in os.environ.items() if k not in VARS})
    out = subprocess.run([sys.executable, '-c', code], env=env, cwd=str(tmp_path),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == 'ok', out.stdout + out.stderr
    assert 'XMLPARSER' not in out.stderr and 'Error' not in out.stderr, out.stderr
    bad = tmp_path / 'bad.xml'
    bad.write_text('<profiles><participant profile_name="x" is_default_profile="true">'
                   '<rtps><builtin><discovery_config><leaseAnnouncement><sec>nope</sec>'
                   '</leaseAnnouncement></discovery_config></builtin></rtps></participant>'
                   '</profiles>')
    env = dict(env, **{v: str(bad) for v in VARS})
    out = subprocess.run([sys.executable, '-c', code], env=env, cwd=str(tmp_path),
                         capture_output=True, text=True, timeout=60)
    text = out.stdout + out.stderr
    assert 'XMLPARSER' in text and 'Error' in text, text  # so the check above can fail
