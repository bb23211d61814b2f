"""
The package as ROS users drive it: colcon build, ros2 launch, ros2 run, ros2 param, ros2 service.

The real ``ros2`` command line and ``ros2 launch`` (a full ROS 2 Jazzy install, or the
upstream Jazzy builds of ../shared/tools/ros2cli added to the venv: its README) run against
the package built by colcon in a temporary workspace, each command in a bash that sources
the environment first as a user's terminal does.  Stopped like a terminal does (SIGINT to
the process group): every process ends cleanly (launch: ``process has finished cleanly``),
exit status 0, no traceback.  Without the tools these tests skip, saying why; under CI
(``CI=true``) they fail instead.
"""

import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from support.paths import copy_package
from support.ros_helpers import joint_state, Probe

pytestmark = pytest.mark.ros

VENV_BIN = os.path.dirname(sys.executable)
ENV_SH = os.path.join(os.path.dirname(VENV_BIN), 'ros2-env.sh')  # written by install.sh
STANDING_RAD = np.radians([0.0, 0.0, 2.0, 2.0])  # config/cocpg.yaml standing_pose
INSTALL_HINT = ('bash ../shared/tools/ros2cli/install.sh .venv (see its README), or use a '
                'full ROS 2 Jazzy install (source /opt/ros/jazzy/setup.bash)')


def _missing_tools():
    """Return what is missing for these tests ('' if nothing)."""
    missing = []
    ros2 = os.path.join(VENV_BIN, 'ros2')
    if not (os.path.exists(ros2) and os.path.exists(ENV_SH)) and not shutil.which('ros2'):
        missing.append('the ros2 command')
    for module in ('launch', 'launch_ros', 'ros2launch'):
        try:
            __import__(module)
        except ImportError:
            missing.append(f'the {module} module')
    if not (os.path.exists(os.path.join(VENV_BIN, 'colcon')) or shutil.which('colcon')):
        missing.append('colcon')
    return ', '.join(missing)


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """Return a colcon workspace with cocpg_ros built into install/."""
    missing = _missing_tools()
    if missing:
        reason = f'{missing} not installed: {INSTALL_HINT}'
        if os.environ.get('CI') == 'true':
            pytest.fail(f'CI needs the ROS command line: {reason}', pytrace=False)
        pytest.skip(reason)
    ws = tmp_path_factory.mktemp('ws')
    copy_package(ws)
    r = shell(ws, 'colcon build --packages-select cocpg_ros', source_ws=False, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return ws


def _command(ws, cmd, source_ws=True):
    steps = []
    if os.path.exists(ENV_SH):
        steps.append(f'source {ENV_SH}')
    if source_ws:
        steps.append(f'source {ws}/install/setup.bash')
    return ['bash', '-c', ' && '.join(steps + [f'exec {cmd}'])]


def _env():
    # The installed package, not the source tree: no PYTHONPATH of the test run.
    env = dict(os.environ)
    env.pop('PYTHONPATH', None)
    return env


def shell(ws, cmd, source_ws=True, timeout=60):
    """Run ``cmd`` in a bash that sourced the environment; return the CompletedProcess."""
    return subprocess.run(_command(ws, cmd, source_ws), cwd=ws, env=_env(), text=True,
                          capture_output=True, timeout=timeout)


def ros2(ws, *args, expect=None, attempts=8):
    """
    Run ``ros2 ARGS``; retry while discovery has not found the node yet.

    With ``--no-daemon`` each command discovers the graph anew and waits only 0.5 s for it
    (ros2cli's DirectNode; ``ros2 param`` has no ``--spin-time``): on a loaded machine it
    can say "Node not found" for a node that is running (seen in CI, three times in a row a
    second after the same node had answered).  A user would run it again; so does this.
    """
    cmd = 'ros2 ' + ' '.join(args)
    for _ in range(attempts):
        r = shell(ws, cmd)
        text = r.stdout + r.stderr
        if 'Node not found' not in text and 'not available' not in text:
            break
        time.sleep(1.0)
    if expect is not None:
        assert expect in text, f'{cmd}: expected {expect!r}, got: {text[-2000:]}'
    return text


class Started:
    """A command started in its own process group, its output going to a file."""

    def __init__(self, ws, cmd, log):
        self.log = log
        self._file = open(log, 'w')
        self.proc = subprocess.Popen(_command(ws, cmd), cwd=ws, env=_env(), text=True,
                                     stdout=self._file, stderr=subprocess.STDOUT,
                                     process_group=0)

    def output(self) -> str:
        with open(self.log) as f:
            return f.read()

    def wait_output(self, text, count=1, timeout=30.0):
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if self.output().count(text) >= count:
                return
            assert self.proc.poll() is None, f'ended early: {self.output()[-3000:]}'
            time.sleep(0.1)
        raise AssertionError(f'no {text!r} after {timeout:g} s: {self.output()[-3000:]}')

    def ctrl_c(self, timeout=15.0) -> float:
        """Send SIGINT to the process group, as a terminal does; return the stop time."""
        t0 = time.monotonic()
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
        try:
            self.proc.wait(timeout=timeout)
        finally:
            self.kill()
        return time.monotonic() - t0

    def kill(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
        self._file.close()


def assert_all_finished_cleanly(started, processes):
    out = started.output()
    assert started.proc.returncode == 0, f'exit status {started.proc.returncode}: {out[-3000:]}'
    assert out.count('process has finished cleanly') == processes, out[-3000:]
    for bad in ('Traceback', 'KeyboardInterrupt', 'process has died', 'escalating to'):
        assert bad not in out, f'{bad!r} in: {out[-3000:]}'


def test_cocpg_launch_publishes_takes_ros2_param_and_service_and_stops_cleanly(
        workspace, tmp_path):
    launch = Started(workspace, 'ros2 launch cocpg_ros cocpg.launch.py', tmp_path / 'l.log')
    probe = Probe('probe_launch')
    try:
        ref = probe.record(JointState, '/cocpg/reference', joint_state)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 500, 30.0, '/cocpg/reference')
        # A whole number for a double, as users type it; then a refusal with the reason.
        ros2(workspace, 'param set /cocpg omega 1 --no-daemon',
             expect='Set parameter successful')
        ros2(workspace, 'param get /cocpg omega --no-daemon', expect='Double value is: 1.0')
        text = ros2(workspace, 'param set /cocpg omega 9 --no-daemon',
                    expect='Setting parameter failed')
        assert 'omega' in text
        ros2(workspace, 'service call /cocpg/enable std_srvs/srv/SetBool "{data: false}"',
             expect='blending to standing')
        ros2(workspace, 'service call /cocpg/reset_phase std_srvs/srv/Trigger',
             expect='success=True')
        n_before = len(probe.snapshot(ref))
        waited = launch.ctrl_c()
        time.sleep(0.2)
        got = probe.snapshot(ref)
    finally:
        probe.close()
        launch.kill()
    assert_all_finished_cleanly(launch, 1)
    # Not asserted: launch's own 'user interrupted with ctrl-c' line.  The node gets the same
    # SIGINT from the process group, may exit first, and launch can then shut down without
    # logging its own SIGINT (a race in upstream ros2 launch; seen once with exit 0 and the
    # node 'finished cleanly').  The stop as a terminal does it is what the checks above and
    # below hold: exit 0, the node finished cleanly, no traceback, no escalation, in time.
    assert waited < 5.0, f'{waited:.1f} s to stop'
    assert len(got) > n_before  # it published on while stopping
    np.testing.assert_allclose(got[-1][1][2], STANDING_RAD, atol=np.radians(0.05))


def test_closed_loop_launch_in_a_namespace_records_the_generator_to_its_end(
        workspace, tmp_path):
    bag = tmp_path / 'bag'
    launch = Started(workspace, f'ros2 launch cocpg_ros closed_loop.launch.py out_bag:={bag} '
                     'namespace:=lab1 sync:=true speed:=1', tmp_path / 'l.log')
    probe = Probe('probe_closed_loop')
    try:
        ref = probe.record(JointState, '/lab1/cocpg/reference', joint_state)
        meas = probe.record(JointState, '/lab1/daq/joint_states', joint_state)
        probe.wait_for(lambda: len(probe.snapshot(meas)) > 500, 40.0, '/lab1/daq/joint_states')
        launch.wait_output('[lab1.recorder]: recording', count=4)
        # The generator calibrates its cycle before it publishes: it may start after the DAQ.
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 500, 40.0, '/lab1/cocpg/reference')
        launch.wait_output('sync on: following right_hip on /lab1/daq/joint_states')
        time.sleep(2.0)
        launch.ctrl_c()
    finally:
        probe.close()
        launch.kill()
    assert_all_finished_cleanly(launch, 3)
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    ts = get_typestore(Stores.ROS2_JAZZY)
    with Reader(str(bag)) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
        conns = [c for c in reader.connections if c.topic == '/lab1/cocpg/reference']
        last = None
        for conn, _, raw in reader.messages(connections=conns):
            last = ts.deserialize_cdr(raw, conn.msgtype)
    assert topics['/lab1/cocpg/reference'] > 1000 and topics['/lab1/daq/joint_states'] > 1000, (
        topics, launch.output()[-3000:])
    assert '/lab1/cocpg/phase' in topics and '/lab1/cocpg/sync' in topics
    # The recorder outlasted the generator: the bag ends with its blend to standing.
    np.testing.assert_allclose(last.position, STANDING_RAD, atol=np.radians(0.05))


def test_ros2_run_nodes_stop_on_ctrl_c(workspace, tmp_path):
    gen = Started(workspace, 'ros2 run cocpg_ros cocpg_node', tmp_path / 'g.log')
    daq = Started(workspace, 'ros2 run cocpg_ros daq_node', tmp_path / 'd.log')
    probe = Probe('probe_run')
    try:
        ref = probe.record(JointState, '/cocpg/reference', joint_state)
        meas = probe.record(JointState, '/daq/joint_states', joint_state)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 500
                       and len(probe.snapshot(meas)) > 500, 40.0, 'both nodes')
        times = [gen.ctrl_c(), daq.ctrl_c()]
    finally:
        probe.close()
        gen.kill()
        daq.kill()
    for started, what in ((gen, 'cocpg_node'), (daq, 'daq_node')):
        out = started.output()
        assert started.proc.returncode == 0, f'{what}: {started.proc.returncode}: {out}'
        assert 'Traceback' not in out and 'KeyboardInterrupt' not in out, out
    assert max(times) < 5.0, times


def test_launch_arguments_trajectory_and_lean_and_the_follower_under_ros2_run(
        workspace, tmp_path):
    from trajectory_msgs.msg import JointTrajectory
    launch = Started(workspace, 'ros2 launch cocpg_ros cocpg.launch.py trajectory:=true '
                     'lean:=true', tmp_path / 'l.log')
    follower = Started(workspace, 'ros2 run cocpg_ros preview_follower --ros-args -r '
                       'trajectory:=/cocpg/trajectory', tmp_path / 'f.log')
    probe = Probe('probe_launch_lean')
    try:
        ref = probe.record(JointState, '/cocpg/reference', joint_state)
        traj = probe.record(JointTrajectory, '/cocpg/trajectory', lambda m: len(m.points))
        cmd = probe.record(JointState, '/preview_follower/command', joint_state)
        probe.wait_for(lambda: len(probe.snapshot(traj)) > 100
                       and len(probe.snapshot(cmd)) > 200, 60.0, 'previews and commands')
        assert probe.node.count_publishers('/cocpg/reference') == 0
        ros2(workspace, 'param get /cocpg publish_reference --no-daemon',
             expect='Boolean value is: False')
        times = [follower.ctrl_c(), launch.ctrl_c()]
        got_ref = probe.snapshot(ref)
        points = {n for _, n in probe.snapshot(traj)}
    finally:
        probe.close()
        follower.kill()
        launch.kill()
    assert_all_finished_cleanly(launch, 1)
    out = follower.output()
    assert follower.proc.returncode == 0 and 'Traceback' not in out, out[-3000:]
    assert not got_ref, 'lean:=true published on ~/reference'
    assert points == {21}, points  # horizon 0.2 s, a point every 0.01 s
    assert max(times) < 5.0, times
