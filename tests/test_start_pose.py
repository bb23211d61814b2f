"""
cocpg_node with ``start_pose: measured`` beside a running replay, real processes.

Without a measurement the node publishes nothing, says why (log once, /diagnostics ERROR)
and refuses the commands; a measurement arriving starts it at the measured pose at zero
speed, blending into the gait within every limit.  Killed (SIGKILL) and restarted beside
the replay, its first sample is within 0.5 deg of the latest measured sample before it.
"""

import math
import time

import numpy as np
import pytest
from std_srvs.srv import SetBool, Trigger
from support.replay import BesideReplay, latest_before, START_LINE, started
from support.ros_helpers import assert_safe_stream, CONFIG, start_node

pytestmark = pytest.mark.ros

MEASURED = ('-p', 'start_pose:=measured')
TOLERANCE_DEG = 0.5


def runs(received):
    """Split a recorded stream into runs where the stamps jump by more than 0.2 s."""
    ns = np.array([m[0] for _, m in received], dtype=np.int64)
    cuts = np.flatnonzero(np.diff(ns) > 200_000_000) + 1
    return [received[a:b] for a, b in zip(np.r_[0, cuts], np.r_[cuts, len(received)])]


def run_of(received, first_ns):
    """Return the samples of the run whose first published sample is stamped ``first_ns``."""
    ns = np.array([m[0] for _, m in received], dtype=np.int64)
    i = int(np.argmin(np.abs(ns - first_ns)))
    assert abs(ns[i] - first_ns) < 2000, 'the first sample of the run was never received'
    cut = np.flatnonzero(np.diff(ns[i:]) > 200_000_000)
    return received[i:i + (int(cut[0]) + 1 if len(cut) else len(received))], i


def check_start(received, measured, err, what):
    """
    Check one start: the first sample is the latest measured one before it, at zero speed.

    Returns None when the probe missed the run's first samples (DDS discovery of the new
    process had not finished when it published them), else the difference in deg.
    """
    first_ns, meas_ns, logged = started(err)
    ns = np.array([m[0] for _, m in received], dtype=np.int64)
    run_ns = ns[(ns >= first_ns - 200_000_000) & (ns <= first_ns + 3_000_000_000)]
    if not len(run_ns) or run_ns.min() > first_ns + 2000:
        print(f'{what}: the probe missed the first sample (discovery); not judged')
        return None
    run, _ = run_of(received, first_ns)
    stamp, names, pos, vel = run[0][1]
    if not measured or measured[0][1][0] > stamp:
        # The probe's own subscription to the replay was matched after the node had taken
        # its measurement (DDS discovery of the new daq_node, seen once in CI-like runs).
        print(f'{what}: the probe got no measurement before the first sample; not judged')
        return None
    meas, age = latest_before(measured, stamp)
    assert names == meas[1]
    diff = np.degrees(np.abs(pos - meas[2]))
    print(f'{what}: first sample {np.degrees(pos).round(3)} deg, latest measured '
          f'{np.degrees(meas[2]).round(3)} deg ({age * 1e3:.2f} ms before; the node used the '
          f'one {(first_ns - meas_ns) * 1e-6:.2f} ms before); difference {diff.max():.3f} deg')
    # The node takes the newest measurement it has received; under a load that delays its
    # delivery by milliseconds the knee (up to 8 rad/s) moves 0.46 deg per ms meanwhile.
    assert diff.max() <= TOLERANCE_DEG, (
        f'{diff} deg; the node took a measurement {(first_ns - meas_ns) * 1e-6:.2f} ms older '
        f'than its first sample, the latest one before it is {age * 1e3:.2f} ms older')
    assert np.abs(np.degrees(pos) - logged).max() < 1e-3  # the pose the node says it took
    assert np.abs(vel).max() < 1e-9  # at zero speed
    figures = assert_safe_stream(run, max_gap_s=2.0)
    print(f'{what}: {figures}')
    # It blends from the measured pose into the gait: walking after transition_time.
    hip = np.array([m[2][0] for _, m in run])
    assert np.degrees(np.ptp(hip[-1000:])) > 10.0
    return diff.max()


RESTARTS = 4  # at most; stops at the first restart whose first sample the probe received


def test_measured_start_waits_for_a_measurement_then_starts_there_and_survives_a_restart():
    logs = []
    with BesideReplay(start_node('--params-file', CONFIG, *MEASURED, killed=True),
                      'probe_start_pose') as run:
        probe, ref, diag, gen = run.probe, run.ref, run.diag, run.node
        # No measurement: nothing published, ERROR on /diagnostics, commands refused.
        probe.wait_for(lambda: any(m and m[0] == b'\x02' for _, m in probe.snapshot(diag)),
                       30.0, 'the ERROR diagnostics of the waiting node')
        refusals = [probe.call(SetBool, '/cocpg/enable', SetBool.Request(data=True)),
                    probe.call(Trigger, '/cocpg/perturb', Trigger.Request()),
                    probe.call(Trigger, '/cocpg/reset_phase', Trigger.Request())]
        time.sleep(1.0)
        assert not probe.snapshot(ref), 'published before any measurement'
        level, message = [m for _, m in probe.snapshot(diag) if m][-1]
        assert level == b'\x02' and 'no measured joint state' in message, message
        for r in refusals:
            assert not r.success and 'publishes nothing' in r.message, r.message
        # The replay starts: the generator starts at the measured pose.
        run.start_replay()
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 2500, 40.0, 'the first run')
        for i in range(RESTARTS):
            gen.kill()  # SIGKILL beside the running replay: no goodbye
            gen.wait(timeout=10.0)
            logs.append(_peek_log.lines.pop(gen.pid, '') + gen.stderr.read())
            time.sleep(0.5)
            n_before = len(probe.snapshot(ref))
            gen = run.node = start_node('--params-file', CONFIG, *MEASURED, killed=True)
            probe.wait_for(lambda: len(probe.snapshot(ref)) > n_before + 2500, 40.0,
                           f'restart {i + 1}')
            first_ns = started(_peek_log(gen))[0]
            got = probe.snapshot(ref)[n_before:]
            if got and min(m[0] for _, m in got) <= first_ns + 2000:
                break  # the probe received this restart's first sample
        time.sleep(0.5)
    received, measured, err = run.received, run.measured, run.err
    logs.append(_peek_log.lines.pop(gen.pid, '') + err)
    assert gen.returncode == 0 and 'Traceback' not in err, err
    assert logs[0].count('no measured joint state') == 1, logs[0]  # said once
    diffs = [check_start(received, measured, log, f'run {k + 1}') for k, log in
             enumerate(logs)]
    # The first start is judged unless the probe's own match with the new daq_node came after
    # the node's (then its first measurement is after the node's first sample: printed).
    assert any(d is not None for d in diffs[1:]), 'no restart was observed from its start'


def _peek_log(proc, timeout=10.0):
    """Read ``proc``'s stderr up to its start line (kept for later); return what was read."""
    lines = _peek_log.lines.setdefault(proc.pid, '')
    t_end = time.monotonic() + timeout
    while not START_LINE.search(lines) and time.monotonic() < t_end:
        line = proc.stderr.readline()
        if not line:
            break
        lines += line
    _peek_log.lines[proc.pid] = lines
    return lines


_peek_log.lines = {}


def test_a_measured_pose_outside_the_position_limits_publishes_nothing_and_says_why():
    # Right hip limits 50..60 deg (the standing pose moved inside them): the replayed hip
    # (GaitPrint, about -12..+30 deg) never is inside, so the node keeps waiting.
    lo, hi = math.radians(50.0), math.radians(60.0)
    limits = f'position_limits:=[{lo}, {hi}, -0.6109, 1.0472, -0.0873, 1.5708, -0.0873, 1.5708]'
    daq = start_node(module='cocpg_ros.daq_node')
    # The paper's map: the harmonic map's curve would itself leave such limits, and the
    # node refuses to start with a curve outside them (docs/NODE.md), which is not the case
    # tested here.
    gen = start_node('--params-file', CONFIG, *MEASURED, '-p', limits,
                     '-p', 'standing_pose:=[55.0, 0.0, 2.0, 2.0]', '-p', 'output_map:=paper')
    with BesideReplay(gen, 'probe_outside', daq) as run:
        run.probe.wait_for(lambda: any(m and 'outside its position_limits' in m[1]
                                       for _, m in run.probe.snapshot(run.diag)), 30.0,
                           'the ERROR naming the position limits')
        run.probe.wait_for(lambda: len(run.probe.snapshot(run.meas)) > 1000, 20.0,
                           'the measurements')
        time.sleep(0.5)
    received, measured, err = run.received, run.measured, run.err
    hip = np.array([m[2][0] for _, m in measured])
    assert len(hip) > 500 and hip.max() < lo  # measured all along, never inside the limits
    assert not received, f'{len(received)} samples published from outside the limits'
    assert err.count('outside its position_limits') == 1, err  # said once
