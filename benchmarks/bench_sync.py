"""
Measure the sync with the wearer: daq_node replays GaitPrint, cocpg_node follows it.

For each condition (replay speed 0.8, 1.0, 1.2, and 1.0 stepped to 1.2 mid-run) and each
repeat: ``daq_node`` (shipped GaitPrint bag, 1 kHz, default sensor noise) and ``cocpg_node``
(config/cocpg.yaml) run as separate processes; this script records ``/cocpg/reference``,
``/daq/joint_states``, ``/daq/heel_contact`` and ``/cocpg/sync`` with an in-process rclpy
node, enables ``sync.enabled`` live at ``ENABLE_AT`` s (the generator has walked at omega
0.9 from a phase of its own until then), for the step sets the DAQ's ``speed`` to 1.2 at
``STEP_AT`` s, and stops at ``--duration`` s.  One run per condition keeps sync off (the
shipped fixed omega 0.9).  Figures (cocpg_core/sync_sim.py ``evaluate``; gait events = the
recorded hip's maxima, the same event as the generator's phase 0):

- strides to lock: the gait event (1 = the first after enabling, or after the step) from
  which every |phase error| stays within 5 % of a stride;
- phase error RMS / max (% of a stride) at the wearer's hip maxima after ``STEADY_AFTER`` s
  of sync, and against the right heel strikes (deviation from their mean phase);
- frequency error: the reference's median stride frequency against the measured one;
- RMS reference - measured (deg, all four joints) from ``ENABLE_AT + STEADY_AFTER`` to the end.

The best fixed-frequency run is computed offline on each run's own measured stream: the
generator's locked cycle at a fixed omega (a grid of 0.6 to 1.3 Hz in 0.005 Hz steps) and
at its best constant phase (100 phases): an oracle no fixed run can beat.  Medians over the
repeats are printed as a Markdown table; ``--png`` writes the figure of the step run.
``--offline`` runs the same conditions through cocpg_core/sync_sim.py instead of nodes.

    export ROS_DOMAIN_ID=62 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    PYTHONPATH=. .venv/bin/python benchmarks/bench_sync.py --repeats 3 --png docs/img/sync.png
"""

import argparse
import os
import subprocess
import sys
import threading
import time

from bench_common import child_env, ROOT, stop
from cocpg_core.params import CocpgParams  # the repository on PYTHONPATH, as the docstring says
from cocpg_core.reference import Reference
from cocpg_core.sync_sim import evaluate, hip_peaks, phase_errors
import numpy as np

CONFIG = os.path.join(ROOT, 'config', 'cocpg.yaml')
ENABLE_AT = 4.0
STEP_AT = 16.0
STEADY_AFTER = 6.0  # s after enabling (or after the step) before the steady state
CONDITIONS = (('0.8', 0.8, None), ('1.0', 1.0, None), ('1.2', 1.2, None),
              ('1.0->1.2', 1.0, 1.2))
OMEGA_GRID = np.arange(0.6, 1.3001, 0.005)


def say(msg):
    """Print a progress line on stderr."""
    print(f'[bench_sync] {msg}', file=sys.stderr, flush=True)


class Recorder:
    """An in-process rclpy node recording the four topics with their stamps."""

    def __init__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray, UInt8MultiArray
        self.ctx = Context()
        rclpy.init(context=self.ctx)
        self.node = Node('bench_sync', context=self.ctx)
        qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        self.data = {'ref': [], 'meas': [], 'heel': [], 'sync': [], 'diag': []}
        self.recording = False
        self.last_meas = 0.0

        def js(key):
            def cb(msg):
                if self.recording:
                    stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
                    self.data[key].append((stamp, tuple(msg.position)))
                    if key == 'meas':
                        self.last_meas = stamp
            return cb

        def other(key):
            # Heel contacts carry no stamp: each is timed by the joint state the DAQ sent
            # with it (the last one received; the executor takes the two topics in turn),
            # not by its receive time, which a busy recorder delays.
            def cb(msg):
                if self.recording:
                    self.data[key].append((self.last_meas if key == 'heel' else time.time(),
                                           tuple(msg.data)))
            return cb

        self.node.create_subscription(JointState, '/cocpg/reference', js('ref'), qos)
        self.node.create_subscription(JointState, '/daq/joint_states', js('meas'), qos)
        self.node.create_subscription(UInt8MultiArray, '/daq/heel_contact', other('heel'), qos)
        self.node.create_subscription(Float64MultiArray, '/cocpg/sync', other('sync'), qos)
        from diagnostic_msgs.msg import DiagnosticArray

        def diag(msg):
            for st in msg.status:
                if self.recording and st.name.startswith('cocpg'):
                    self.data['diag'].append({kv.key: kv.value for kv in st.values})
        self.node.create_subscription(DiagnosticArray, '/diagnostics', diag, 50)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self._run = True
        self._t = threading.Thread(target=self._spin, daemon=True)
        self._t.start()

    def _spin(self):
        while self._run and self.ctx.ok():
            self.ex.spin_once(timeout_sec=0.05)

    def set_param(self, node_name, name, value, timeout=20.0):
        """Set a parameter of another node; raise if it is refused."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient
        client = AsyncParameterClient(self.node, node_name)
        if not client.wait_for_services(timeout_sec=timeout):
            raise RuntimeError(f'no parameter services on {node_name}')
        fut = client.set_parameters([Parameter(name, value=value)])
        t_end = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < t_end:
            time.sleep(0.01)
        res = fut.result().results[0]
        if not res.successful:
            raise RuntimeError(f'{node_name} refused {name}={value}: {res.reason}')

    def reset(self):
        """Drop what was recorded."""
        for v in self.data.values():
            v.clear()

    def close(self):
        """Stop spinning and shut the context down."""
        self._run = False
        self._t.join(timeout=2.0)
        self.ex.shutdown()
        self.node.destroy_node()
        import rclpy
        rclpy.shutdown(context=self.ctx)


def _arrays(rows):
    rows = sorted(rows)
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


def run_node(rec, speed, step, sync, duration, phase_offset=0.0):
    """One run with real nodes; return the streams (times: stamps / receive times, s)."""
    env = child_env()
    t_launch = t0 = time.time()
    daq = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.daq_node', '--ros-args', '-p',
                            f'speed:={speed}'], env=env, stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True)
    gen = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cocpg_node', '--ros-args',
                            '--params-file', CONFIG, '-p',
                            f'sync.phase_offset:={phase_offset}'], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        rec.reset()
        rec.recording = True
        t_end = time.monotonic() + 30.0
        while not (len(rec.data['ref']) > 500 and len(rec.data['meas']) > 500):
            if time.monotonic() > t_end:
                raise RuntimeError('the nodes did not start publishing')
            time.sleep(0.05)
        t0 = time.time()
        t_on = t_step = None
        while time.time() - t0 < duration:
            el = time.time() - t0
            if sync and t_on is None and el >= ENABLE_AT:
                rec.set_param('cocpg', 'sync.enabled', True)
                t_on = time.time()
            if step and t_step is None and el >= STEP_AT:
                rec.set_param('daq', 'speed', step)
                t_step = time.time()
            time.sleep(0.01)
    finally:
        stop(gen, 'cocpg_node')
        stop(daq, 'daq_node')
        # A busy recorder lags: take what is still queued, then stop recording.
        n, t_quiet = -1, time.monotonic()
        while time.monotonic() - t_quiet < 1.0 and time.monotonic() - t_launch < 1e4:
            if len(rec.data['meas']) != n:
                n, t_quiet = len(rec.data['meas']), time.monotonic()
            time.sleep(0.05)
        rec.recording = False
    for key in ('ref', 'meas'):  # messages of an earlier run still queued at the reset
        rec.data[key] = [r for r in rec.data[key] if t_launch <= r[0] <= t0 + duration]
    t_r, ref = _arrays(rec.data['ref'])
    t_m, meas = _arrays(rec.data['meas'])
    heel = list(rec.data['heel'])  # in the order received
    hs = [heel[i][0] for i in range(1, len(heel)) if heel[i][1][0] and not heel[i - 1][1][0]]
    t_s, sy = _arrays(rec.data['sync']) if rec.data['sync'] else (np.zeros(0), np.zeros((0, 5)))
    return {'t_ref': t_r, 'ref': ref, 't_meas': t_m, 'meas': meas, 'heel': np.array(hs),
            't_sync': t_s, 'sync': sy, 't0': t0, 't_on': t_on if sync else t0 + ENABLE_AT,
            't_step': t_step, 'diag': list(rec.data['diag'])}


def run_offline(speed, step, sync, duration, phase_offset=0.0):
    """Run the same through cocpg_core/sync_sim.py (no ROS); times from 0."""
    from cocpg_core.sync import SyncConfig
    from cocpg_core.sync_sim import Replay, simulate
    from cocpg_ros.gait_io import read_bag
    bag = read_bag(os.path.join(ROOT, 'bags', 'gaitprint_healthy_young'))
    speeds = [(0.0, speed)] + ([(STEP_AT, step)] if step else [])
    out = simulate(Replay(bag.t, bag.angles, speeds), duration, sync=sync,
                   sync_from=ENABLE_AT, start_phase=0.37,
                   config=SyncConfig(phase_offset=phase_offset))
    contact = None
    return {'t_ref': out['t'], 'ref': out['ref'], 't_meas': out['t'], 'meas': out['meas'],
            'heel': contact, 't_sync': out['t'][::100],
            'sync': np.column_stack([out['omega'], out['f_hat'], out['phase'], out['phase'],
                                     out['state']])[::100],
            't0': 0.0, 't_on': ENABLE_AT, 't_step': STEP_AT if step else None}


def cycle_waveform(points=1000):
    """Return the generator's steady output (rad, points x 4) over one stride of phase."""
    ref = Reference(CocpgParams(omega=1.0), 1000)
    for _ in range(8000):
        ref.tick()
    ph, pos = [], []
    for _ in range(2000):
        p, _ = ref.tick()
        ph.append(ref.phase)
        pos.append(p)
    ph, pos = np.array(ph), np.array(pos)
    order = np.argsort(ph)
    grid = np.arange(points) / points
    return np.column_stack([np.interp(grid, ph[order], pos[order, j], period=1.0)
                            for j in range(4)])


def best_fixed(run, wave, t_from):
    """Return (RMS deg, omega Hz) of the best fixed-frequency, best-phase reference."""
    m = run['t_meas'] > t_from
    t, meas = run['t_meas'][m][::5], run['meas'][m][::5]
    n = len(wave)
    best = (np.inf, None)
    for omega in OMEGA_GRID:
        base = omega * (t - t[0])
        for phi in np.arange(100) / 100.0:
            idx = (((base + phi) % 1.0) * n).astype(int) % n
            rms = np.sqrt(np.mean(np.degrees(wave[idx] - meas) ** 2))
            if rms < best[0]:
                best = (rms, omega)
    return best


def figures(run, label):
    """Return the figures of one run (cocpg_core.sync_sim.evaluate)."""
    t_from = run['t_step'] or run['t_on']
    res = evaluate(run['t_ref'], run['ref'], run['t_meas'], run['meas'], t_from,
                   t_from + STEADY_AFTER, heel_strikes=run['heel'])
    rms_all = evaluate(run['t_ref'], run['ref'], run['t_meas'], run['meas'], run['t_on'],
                       run['t_on'] + STEADY_AFTER)
    res['rms_deg'] = rms_all['rms_deg']  # from the steady state of the first lock to the end
    if run.get('diag'):  # what disturbed the run: the generator's clock, the measurements
        last = run['diag'][-1]
        for key in ('clock_reanchors', 'sync_dropouts', 'sync_stamp_mismatches',
                    'sync_clock_resets'):
            res[key] = int(last.get(key, -1))
        res['lateness_max_ms'] = max(float(d.get('tick_lateness_max_us', 0)) for d in
                                     run['diag']) * 1e-3
        res['lateness_p99_us'] = float(np.median([float(d.get('tick_lateness_p99_us', 0))
                                                  for d in run['diag']]))
    return res


def plot(run, path):
    """Write the figure of a run: phase error, adapted omega, right hip ref vs measured."""
    from cocpg_ros.plots import _pyplot
    plt = _pyplot()
    t0 = run['t0']
    fig, axes = plt.subplots(3, 1, figsize=(12, 10), sharex=True)
    ev = hip_peaks(run['t_meas'], run['meas'][:, 0])
    err = phase_errors(ev, hip_peaks(run['t_ref'], run['ref'][:, 0]))
    ax = axes[0]
    ax.plot(ev - t0, 100 * err, 'o-')
    ax.axhspan(-3, 3, color='g', alpha=0.15, label='target +-3 %')
    ax.set(ylabel='phase error at hip max (% stride)', title='Sync with the wearer: enabled '
           f'at {run["t_on"] - t0:.0f} s, replay speed 1.0 -> 1.2 at '
           f'{(run["t_step"] or t0) - t0:.0f} s (daq_node -> cocpg_node)')
    ax.legend(loc='upper right')
    ax = axes[1]
    if len(run['t_sync']):
        ax.plot(run['t_sync'] - t0, run['sync'][:, 0], label='omega in force (~/sync)')
        f_hat = run['sync'][:, 1]
        ok = f_hat > 0
        ax.plot(run['t_sync'][ok] - t0, f_hat[ok], '.', label='adapted frequency')
    ax.plot(ev[1:] - t0, 1.0 / np.diff(ev), 'k+', label='measured stride frequency')
    ax.set(ylabel='Hz')
    ax.legend(loc='lower right')
    ax = axes[2]
    ax.plot(run['t_meas'] - t0, np.degrees(run['meas'][:, 0]), label='measured right hip')
    ax.plot(run['t_ref'] - t0, np.degrees(run['ref'][:, 0]), label='reference right hip')
    ax.set(xlabel='time (s)', ylabel='deg',
           xlim=(run['t_on'] - t0 - 3.0, run['t_ref'][-1] - t0))
    ax.legend(loc='upper right')
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main():
    """Run the conditions; print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--duration', type=float, default=32.0)
    ap.add_argument('--png', default=None)
    ap.add_argument('--offline', action='store_true')
    ap.add_argument('--conditions', default=','.join(c[0] for c in CONDITIONS),
                    help='comma-separated subset of ' + ', '.join(c[0] for c in CONDITIONS))
    ap.add_argument('--phase-offset', type=float, default=0.0,
                    help='sync.phase_offset of the sync runs (strides; default 0)')
    args = ap.parse_args()
    rec = None if args.offline else Recorder()
    wave = cycle_waveform()
    rows = []
    try:
        for name, speed, step in (c for c in CONDITIONS if c[0] in args.conditions.split(',')):
            on, off = [], None
            for r in range(args.repeats + 1):
                sync = r < args.repeats
                say(f'{name}: {"sync on" if sync else "sync off"} run {r + 1}')
                run = (run_offline(speed, step, sync, args.duration, args.phase_offset)
                       if args.offline else
                       run_node(rec, speed, step, sync, args.duration, args.phase_offset))
                res = figures(run, name)
                res['best_fixed_rms'], res['best_fixed_omega'] = best_fixed(
                    run, wave, run['t_on'] + STEADY_AFTER)
                say('  ' + ', '.join(f'{k} {v:.3g}' if isinstance(v, float) else f'{k} {v}'
                                     for k, v in res.items()))
                if sync:
                    on.append(res)
                    if step and r == 0 and args.png:
                        plot(run, args.png)
                        say(f'  wrote {args.png}')
                else:
                    off = res
            rows.append((name, on, off))
    finally:
        if rec is not None:
            rec.close()

    def med(items, key):
        vals = [i[key] for i in items if i.get(key) is not None]
        return float(np.median(vals)) if vals else float('nan')

    print('| speed | strides to lock (runs) | phase error RMS % | max % | vs heel strike RMS % '
          '| frequency error % | RMS on deg | RMS off (omega 0.9) deg | best fixed deg '
          '(omega Hz) |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for name, on, off in rows:
        locks = ', '.join(str(i['strides_to_lock']) for i in on)
        print(f'| {name} | {locks} | {med(on, "phase_rms_pct"):.2f} | '
              f'{med(on, "phase_max_pct"):.1f} | {med(on, "heel_phase_rms_pct"):.2f} | '
              f'{med(on, "frequency_error_pct"):+.2f} | {med(on, "rms_deg"):.2f} | '
              f'{off["rms_deg"]:.2f} | {med(on, "best_fixed_rms"):.2f} '
              f'({med(on, "best_fixed_omega"):.3f}) |')


if __name__ == '__main__':
    main()
