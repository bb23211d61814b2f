"""use_sim_time: samples follow the ROS clock, not the wall clock, and survive a clock reset."""

import threading
import time

import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from support.ros_helpers import CONFIG, joint_state, running_node

pytestmark = pytest.mark.ros


class SimClock:
    """Publish /clock from a thread: ``speed`` sim seconds per wall second, 2 ms ticks."""

    def __init__(self, probe, start=100.0, speed=0.5):
        self.pub = probe.node.create_publisher(Clock, '/clock', 10)
        self.now = start
        self.speed = speed
        self._run = True
        self._t = threading.Thread(target=self._loop, daemon=True)
        self._t.start()

    def _loop(self):
        while self._run:
            self.now += 0.002 * self.speed
            msg = Clock()
            msg.clock.sec = int(self.now)
            msg.clock.nanosec = int(round((self.now - int(self.now)) * 1e9)) % 1_000_000_000
            self.pub.publish(msg)
            time.sleep(0.002)

    def stop(self):
        self._run = False
        self._t.join()


def test_samples_follow_sim_time_and_a_clock_reset():
    with running_node('--params-file', CONFIG, '-p', 'use_sim_time:=true') as (proc, probe):
        clock = SimClock(probe, start=100.0, speed=0.5)
        try:
            _check_sim_time(probe, clock)
        finally:
            clock.stop()
    assert proc.returncode == 0, proc.stderr_text


def _check_sim_time(probe, clock):
    ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=2000)
    probe.wait_for(lambda: len(probe.snapshot(ref)) > 200, 20.0, 'references in sim time')
    t_wall, sim0 = time.monotonic(), clock.now
    time.sleep(4.0)
    sim1 = clock.now
    window = [m for t, m in probe.snapshot(ref) if t >= t_wall]
    stamps = np.array([m[0] for m in window], dtype=np.int64) * 1e-9
    # One sample per millisecond of *sim* time (half the wall rate), stamped in sim time.
    assert abs(len(window) - (sim1 - sim0) * 1000.0) < 0.03 * (sim1 - sim0) * 1000.0
    assert abs(stamps[-1] - sim1) < 0.05 and abs(stamps[0] - sim0) < 0.05
    assert np.allclose(np.diff(stamps), 1e-3, atol=1e-6)
    # A sim-time reset backwards: the node re-anchors and goes on without a jump.
    n_before = len(probe.snapshot(ref))
    clock.now = 10.0
    time.sleep(2.0)
    after = probe.snapshot(ref)[n_before - 5:]
    pos = np.array([m[2] for _, m in after])
    stamps = np.array([m[0] for _, m in after], dtype=np.int64) * 1e-9
    assert stamps[-1] < 20.0  # now stamped in the new sim time
    assert np.abs(np.diff(pos, axis=0)).max() < 0.02  # rad per sample: no jump
