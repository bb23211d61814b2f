"""
Where each microsecond of ``cocpg_node`` goes: a per-sample profile, stage by stage.

Runs the node (``config/cocpg.yaml``, ``rate_hz`` from ``--rate``) in this process, exactly
as ``cocpg_node`` does (``run_node``'s GIL switch interval, the guarded parameter services,
``fixed_rate.spin`` on the main thread, the sample thread), with a subscriber in another
process (``bench_node.py --role subscriber``, reliable, depth 1000), for ``--duration`` s
after a warm-up.  The stages of every sample are timed with ``time.perf_counter_ns`` by
wrapping, in this process only:

- **wait**: ``FixedRateLoop._wait_wall`` (the sleep to the deadline and any spin), and the
  loop's measured wake-up error and spin in use;
- **model**: ``Generator.step`` (the guarded RK4 step);
- **map**: ``Reference._angles_deg`` (model state to joint angles, today's default map);
- **limits**: ``Limiter.__call__`` (cocpg_core/limits.py);
- **tick, rest**: the rest of ``Reference.tick`` (ramps, blend);
- **publish**: the ``publish`` of ``~/reference`` and of ``~/phase``;
- **sample, rest**: the rest of ``_publish_sample`` (sync history, message fill);
- **commands**: the loop's ``between`` hook, where the sample thread runs the executor's
  commands (cocpg_ros/handoff.py; mostly an empty queue: the diagnostics' snapshot once a
  second).

Each as wall time (median and mean us per sample) and CPU time of the thread
(``time.thread_time_ns``; mean us per sample, and times the rate as % of one core): under load
the wall time includes the time the thread was preempted, the CPU time does not.  Then the
CPU of the threads over the window (``/proc/self/task``): the sample thread, the main thread
(the executor: diagnostics timer, services, parameters) and all others (Fast DDS, rclpy).

Run from the repository root (about ``duration + 10`` s)::

    export ROS_DOMAIN_ID=65 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    PYTHONPATH=. .venv/bin/python benchmarks/profile_node.py [--duration 20] [--rate 1000]

The wrappers add about 1 us per wrapped call to the sample thread's CPU.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time

import bench_common
from bench_common import cpu_seconds
import numpy as np

ROOT = bench_common.ROOT
CONFIG = os.path.join(ROOT, 'config', 'cocpg.yaml')


def progress(msg):
    """Print a progress line on stderr."""
    print(f'[{time.strftime("%H:%M:%S")}] {msg}', file=sys.stderr, flush=True)


def timed(fn, store):
    """Wrap ``fn`` so that each call's duration (ns) is appended to ``store``."""
    clock = time.perf_counter_ns

    def wrapper(*args, **kwargs):
        t = clock()
        try:
            return fn(*args, **kwargs)
        finally:
            store.append(clock() - t)
    return wrapper


def thread_cpu(tid):
    """Return the CPU seconds of thread ``tid`` of this process."""
    return cpu_seconds(os.getpid(), tid)


def main(argv=None):
    """Profile the node; print Markdown tables."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--duration', type=float, default=20.0)
    parser.add_argument('--warmup', type=float, default=3.0)
    parser.add_argument('--rate', type=int, default=1000)
    a = parser.parse_args(argv)

    import rclpy
    from cocpg_core import generator as gen_mod
    from cocpg_core import limits as limits_mod
    from cocpg_core import reference as ref_mod
    from cocpg_ros import fixed_rate
    from cocpg_ros.cocpg_node import CocpgNode
    from cocpg_ros.ros_params import guard_parameter_services

    stages = {k: [] for k in ('wait', 'model', 'map', 'limits', 'tick', 'publish_ref',
                              'publish_phase', 'sample', 'commands')}
    recording = threading.Event()

    def gated(name, fn):
        store = []
        stages[name] = store
        clock, cpu = time.perf_counter_ns, time.thread_time_ns

        def wrapper(*args, **kwargs):
            if not recording.is_set():
                return fn(*args, **kwargs)
            t, c = clock(), cpu()
            try:
                return fn(*args, **kwargs)
            finally:
                store.append((clock() - t, cpu() - c))
        return wrapper

    gen_mod.Generator.step = gated('model', gen_mod.Generator.step)
    ref_mod.Reference._angles_deg = gated('map', ref_mod.Reference._angles_deg)
    limits_mod.Limiter.__call__ = gated('limits', limits_mod.Limiter.__call__)
    ref_mod.Reference.tick = gated('tick', ref_mod.Reference.tick)
    fixed_rate.FixedRateLoop._wait_wall = gated('wait', fixed_rate.FixedRateLoop._wait_wall)

    tmp = tempfile.mkdtemp(prefix='profile_node_')
    sub = subprocess.Popen([sys.executable, os.path.join(ROOT, 'benchmarks', 'bench_node.py'),
                            '--role', 'subscriber', '--out', tmp, '--topic',
                            '/cocpg/reference'], env=bench_common.child_env(),
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sys.setswitchinterval(fixed_rate.GIL_SWITCH_INTERVAL_S)
    rclpy.init(args=['--ros-args', '--params-file', CONFIG, '-p', f'rate_hz:={a.rate}'])
    node = CocpgNode()
    node._pub_ref.publish = gated('publish_ref', node._pub_ref.publish)
    node._pub_phase.publish = gated('publish_phase', node._pub_phase.publish)
    tids = {}
    inner = node._publish_sample

    def sample(stamp_ns):
        tids.setdefault('sample', threading.get_native_id())
        return inner(stamp_ns)
    node._sampler.emit = gated('sample', sample)
    node._sampler.between = gated('commands', node._sampler.between)
    guard_parameter_services(node)
    tids['main'] = threading.get_native_id()
    node.start()
    load0 = os.getloadavg()

    def measure():
        t_end = time.monotonic() + 30.0
        while not os.path.exists(os.path.join(tmp, 'ready')) and time.monotonic() < t_end:
            time.sleep(0.1)
        time.sleep(a.warmup)
        progress(f'profiling {a.duration:g} s at {a.rate} Hz; load {os.getloadavg()[0]:.2f}')
        all_tids = [int(t) for t in os.listdir('/proc/self/task')]
        c0 = {t: thread_cpu(t) for t in all_tids}
        n0 = node._sampler.samples
        w0 = time.monotonic()
        recording.set()
        time.sleep(a.duration)
        recording.clear()
        w1 = time.monotonic()
        c1 = {t: thread_cpu(t) for t in all_tids}
        measure.result = (c0, c1, w1 - w0, node._sampler.samples - n0)
        rclpy.try_shutdown(context=node.context)

    measure.result = None
    threading.Thread(target=measure, daemon=True).start()
    try:
        fixed_rate.spin(node)
    except Exception:  # noqa: B902 - the context went away at the end of the measurement
        pass
    node.stop()
    bench_common.stop(sub, 'subscriber')
    c0, c1, wall, samples = measure.result
    load1 = os.getloadavg()

    per = {}  # stage: (wall median, wall mean, CPU mean) in us per sample
    for k, v in stages.items():
        arr = np.array(v, dtype=np.float64).reshape(-1, 2) / 1e3
        per[k] = (float(np.median(arr[:, 0])) if len(arr) else 0.0,
                  float(arr[:, 0].sum()) / max(samples, 1),
                  float(arr[:, 1].sum()) / max(samples, 1))

    def rest(total, *parts):
        return tuple(per[total][i] - sum(per[p][i] for p in parts) for i in (1, 2))
    rest_tick = rest('tick', 'model', 'map', 'limits')
    rest_sample = rest('sample', 'tick', 'publish_ref', 'publish_phase')
    rate = samples / wall
    print(f'## profile_node, {time.strftime("%a %b %d %Y %H:%M UTC", time.gmtime())}\n')
    print(f'{samples} samples in {wall:.1f} s ({rate:.1f} Hz), rate_hz {a.rate}; load average '
          f'{load0[0]:.2f} at the start, {load1[0]:.2f} at the end; sync off, default output '
          f'map; spin in use {1e6 * node._sampler.spin_s:.0f} us; wake-up error of the sleep '
          f'p50 / p90 / p99 {" / ".join(f"{x:.0f}" for x in wake_us(node))} us.\n')
    print('| Stage, per sample | wall median (us) | wall mean (us) | CPU mean (us) | CPU '
          'share of one core at the rate |')
    print('|---|---:|---:|---:|---:|')

    def row(label, med, mean, cpu_mean):
        print(f'| {label} | {med} | {mean:.1f} | {cpu_mean:.1f} | {cpu_mean * rate / 1e4:.2f} % |')
    for label, k in (
            ('wait (sleep to the deadline, spin if any; mostly asleep)', 'wait'),
            ('model: Generator.step (guarded RK4)', 'model'),
            ('map: Reference._angles_deg', 'map'),
            ('limits: Limiter.__call__', 'limits')):
        row(label, f'{per[k][0]:.1f}', per[k][1], per[k][2])
    row('tick, rest (ramps, blend)', '-', *rest_tick)
    for label, k in (('publish ~/reference (JointState)', 'publish_ref'),
                     ('publish ~/phase (Float64)', 'publish_phase')):
        row(label, f'{per[k][0]:.1f}', per[k][1], per[k][2])
    row('sample, rest (sync history, message fill)', '-', *rest_sample)
    row('**whole sample** (_publish_sample)', f'{per["sample"][0]:.1f}', per['sample'][1],
        per['sample'][2])
    row('commands between samples (Handoff.drain)', f'{per["commands"][0]:.1f}',
        per['commands'][1], per['commands'][2])
    print()
    cpu = {t: 100.0 * (c1[t] - c0[t]) / wall for t in c0 if c1[t] == c1[t]}
    sample_cpu = cpu.get(tids.get('sample'), float('nan'))
    main_cpu = cpu.get(tids['main'], float('nan'))
    other = sum(v for t, v in cpu.items() if t not in (tids.get('sample'), tids['main']))
    print('| Thread CPU over the window | % of one core |')
    print('|---|---:|')
    print(f'| sample thread (wait, sample, the loop itself) | {sample_cpu:.1f} |')
    print(f'| main thread (executor: diagnostics, services, parameters) | {main_cpu:.1f} |')
    print(f'| the other {len(cpu) - 2} threads (Fast DDS, rclpy) | {other:.1f} |')
    print(f'| **process** | {sum(cpu.values()):.1f} |')
    return 0


def wake_us(node):
    """Return p50, p90, p99 of the loop's measured wake-up errors (us)."""
    errs = sorted(node._sampler.wake_errors)
    if not errs:
        return [float('nan')] * 3
    return [1e6 * errs[min(int(q * len(errs)), len(errs) - 1)] for q in (0.5, 0.9, 0.99)]


if __name__ == '__main__':
    sys.exit(main())
