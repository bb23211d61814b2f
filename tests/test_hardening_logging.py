"""
A stderr nobody reads does not stall the node (cocpg_ros/log_outlet.py).

The node runs with stdout and stderr on pipes this test never reads (a stalled terminal,
an ssh session, a supervisor).  1500 accepted parameter sets used to log 1500 INFO lines,
fill the pipe, and block the process, the reference stream and the signal handlers with it.
Here the stream must have no gap over ``MAX_GAP_S`` in its stamps and the node must still
stop on SIGINT.  The outlet itself (lines dropped and counted, the caller never blocked)
is tested in-process on a pipe of the test's own.
"""

import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import qos_profile_parameters
from sensor_msgs.msg import JointState
from support.ros_helpers import CONFIG, joint_state, node_env, Probe

SETS = 1500
MAX_GAP_S = 0.020


@pytest.mark.ros
def test_1500_parameter_sets_with_an_unread_stderr_leave_the_stream_whole():
    cmd = [sys.executable, '-m', 'cocpg_ros.cocpg_node', '--ros-args', '--params-file',
           CONFIG]
    proc = subprocess.Popen(cmd, env=node_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)  # never read until the end
    probe = Probe('logging_probe')
    try:
        ref = probe.record(JointState, '/cocpg/reference', joint_state, depth=5000)
        # A deep response queue: the default (keep last 10) loses answers of a burst.
        params = AsyncParameterClient(probe.node, 'cocpg', qos_profile=qos_profile_parameters)
        assert params.wait_for_services(timeout_sec=20.0)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 1000, 40.0, 'the reference')
        t0 = time.time_ns()
        sent = 0
        while sent < SETS:
            futures = [params.set_parameters([Parameter('omega', value=0.9 + 0.001 * (i % 2))])
                       for i in range(sent, sent + 50)]
            probe.wait_for(lambda: all(f.done() for f in futures), 60.0, 'parameter sets')
            assert all(r.successful for f in futures for r in f.result().results)
            sent += 50
        t1 = time.time_ns()
        probe.wait_stamped(ref, t1 + 200_000_000, 20.0, 'the samples after the sets')
        stamps = np.array([s[0] for _, s in probe.snapshot(ref) if t0 <= s[0] <= t1])
        t_signal = time.monotonic()
        proc.send_signal(subprocess.signal.SIGINT)
        try:
            proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            pass
        exit_s = time.monotonic() - t_signal
    finally:
        probe.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        err = proc.stderr.read().decode('utf-8', 'replace')
    gaps = np.diff(stamps) * 1e-9
    print(f'{SETS} sets in {(t1 - t0) * 1e-9:.2f} s: {len(stamps)} samples, largest stamp gap '
          f'{gaps.max() * 1e3:.1f} ms; exit {exit_s:.2f} s after SIGINT; '
          f'{err.count("parameters changed")} "parameters changed" lines')
    assert len(stamps) > 0.99 * (t1 - t0) * 1e-6, 'samples missing'
    assert gaps.max() <= MAX_GAP_S, f'a gap of {gaps.max() * 1e3:.1f} ms in ~/reference'
    assert exit_s < 10.0 and proc.returncode == 0, f'SIGINT: exit {proc.returncode}'
    assert 0 < err.count('parameters changed') <= (t1 - t0) * 1e-9 + 2


class PipeSink:
    """A logger-like sink that writes each line to a pipe with a blocking os.write."""

    def __init__(self, fd):
        self.fd = fd

    def _write(self, text):
        os.write(self.fd, (text + '\n').encode())

    debug = info = warning = error = fatal = _write


@pytest.mark.core
def test_the_outlet_never_blocks_its_caller_on_a_full_pipe():
    from cocpg_ros.log_outlet import LogOutlet, QUEUE_MAX
    r, w = os.pipe()
    try:
        outlet = LogOutlet(PipeSink(w), fds=(w,))
        t0 = time.monotonic()
        longest = 0.0
        for i in range(3 * QUEUE_MAX):
            t = time.monotonic()
            outlet.info(f'line {i} ' + 'x' * 200)  # 3000 lines: 0.6 MB, the pipe holds 64 kB
            longest = max(longest, time.monotonic() - t)
        total = time.monotonic() - t0
        time.sleep(0.3)
        # Bounded (a blocked write would never return): scheduling on a loaded machine only.
        assert longest < 0.5 and total < 2.0, (longest, total)
        assert outlet.dropped > 0 and len(outlet._queue) <= QUEUE_MAX
        # Read the pipe: what was queued is written, with a line that counts the lost ones.
        got = []
        done = threading.Event()

        def reader():
            while not done.is_set():
                try:
                    got.append(os.read(r, 65536))
                except OSError:  # closed at the end of the test
                    return

        threading.Thread(target=reader, daemon=True).start()
        assert outlet.flush(5.0)
        text = b''.join(got).decode()
        assert f'{outlet.dropped} log line(s) dropped' in text or 'dropped' in text
        assert f'line {3 * QUEUE_MAX - 1} ' in text
        done.set()
        outlet.close(0.1)
        os.write(w, b'\n')
    finally:
        os.close(w)
        time.sleep(0.05)
        os.close(r)
