"""The package builds with colcon in a workspace and installs what ros2 run needs."""

import os
import subprocess
import sys

import pytest
from support.paths import copy_package

pytestmark = pytest.mark.ros

COLCON = os.path.join(os.path.dirname(sys.executable), 'colcon')


@pytest.mark.skipif(not os.path.exists(COLCON), reason='colcon is not installed')
def test_colcon_build_installs_executables_and_data(tmp_path):
    copy_package(tmp_path)
    r = subprocess.run([COLCON, 'build', '--packages-select', 'cocpg_ros'], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    prefix = tmp_path / 'install' / 'cocpg_ros'
    # Where `ros2 run cocpg_ros <exe>` looks.
    for exe in ('cocpg', 'cocpg_node', 'cocpg_lifecycle_node', 'daq_node'):
        assert os.access(prefix / 'lib' / 'cocpg_ros' / exe, os.X_OK), exe
    share = prefix / 'share' / 'cocpg_ros'
    for f in ('package.xml', 'config/cocpg.yaml', 'launch/cocpg.launch.py',
              'bags/gaitprint_healthy_young/metadata.yaml'):
        assert (share / f).is_file(), f
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'cocpg_ros').is_file()
    # The installed command line runs from the install space.
    env = dict(os.environ)
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    env['PYTHONPATH'] = str(site)
    out = tmp_path / 'g.csv'
    r = subprocess.run([str(prefix / 'lib' / 'cocpg_ros' / 'cocpg'), 'simulate', '--duration',
                        '1', '-o', str(out)], env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert out.read_text().startswith('time,right_hip,left_hip,right_knee,left_knee')
