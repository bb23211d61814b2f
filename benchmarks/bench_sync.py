"""
Measure the sync with the wearer on any recording and on degraded versions of it.

For each condition (cocpg_core/sim ``CONDITIONS``: replay speed 0.8 / 1.0 / 1.2; stride
timing jittered by 5 % (each stride, heel strike to heel strike, time-warped by a factor
uniform in 0.95..1.05); hip maxima flattened (the top 20 % of each hip's range at a tenth of
its slope); 1 deg of white noise; the left leg offset by 10 deg; a speed ramp 0.8 -> 1.2 over
10 s; all of it at 1.2) and each repeat: ``daq_node`` replays the (degraded) recording, 1 kHz,
default sensor noise, and ``cocpg_node`` (config/cocpg.yaml, plus ``--params``) runs as its own
process (with ``--code``, that checkout's config/cocpg.yaml); this script records
``/cocpg/reference``, ``/daq/joint_states``, ``/cocpg/sync`` and
the diagnostics with an in-process rclpy node, restarts the replay (``/daq/restart``, whose
answer gives the stamp of recording time 0), enables ``sync.enabled`` live at ``ENABLE_AT`` s
(the generator has walked at its own omega from its own phase until then) and stops at
``--duration`` s.  A degraded recording is written as a bag in a temporary folder; the ramp is
baked into its time axis.  Figures (cocpg_core/locking.py ``sync_figures``), against the
right heel strikes of the recording (taken offline from it, mapped to run time by the replay;
the sync never sees them):

- strides to lock: the heel strike (1 = the first after enabling) from which the generator's
  phase there stays within 5 % of a stride of its steady mean;
- phase error RMS / max (% of a stride): that deviation, from ``STEADY_AFTER`` s after enabling;
- omega: its standard deviation in steady walking and its largest value after enabling, as a
  share of the cadence (the recording's stride frequency from its heel strikes times the
  replay speed), and from the steady state on;
- limit events of the reference in steady walking (the node's ``limit_events``);
- RMS reference - measured (deg, all four joints) in steady walking.

``--rest`` measures the rest, stops and starts instead (benchmarks/bench_rest.py, its own
flags; ``--rest --bag FOLDER``: a user's recording with stops, replayed once with the loop off).
``--offline`` runs the same through cocpg_core/sim (no ROS, deterministic);
``--code DIR`` runs the nodes (or, offline, the simulator) from another checkout, to compare
with an earlier sync; ``--heldout N`` (offline) adds the first N boys of
/work/shared/gait-data/fda-children played as 40 strides each with 5 % jitter and 1 deg noise.
``--seeds K`` draws the jitter and noise conditions K times (seeds ``--seed`` to
``--seed`` + K - 1), a run each, as one draw of a degraded walk is an anecdote.  Medians
over the runs are printed as a Markdown table (strides to lock: every run's); ``--png``
writes the figure of the first run of ``--png-condition``.

    export ROS_DOMAIN_ID=72 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    PYTHONPATH=. .venv/bin/python benchmarks/bench_sync.py --repeats 1 --png docs/img/sync.png
    PYTHONPATH=. .venv/bin/python benchmarks/bench_sync.py --bag my_bag --speed 1.1 --offline
    PYTHONPATH=. .venv/bin/python benchmarks/bench_sync.py --offline --seeds 10 \
        --conditions 'jitter 5%,all at 1.2'
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time

from bench_common import child_env, ROOT, stop

from cocpg_core import sim as M
from cocpg_core.sync.config import sync_overrides
import numpy as np

CONFIG = os.path.join(ROOT, 'config', 'cocpg.yaml')
ENABLE_AT = 4.0
STEADY_AFTER = 6.0  # s after enabling before the steady state
DEFAULT_BAG = os.path.join(ROOT, 'bags', 'gaitprint_healthy_young')
FDA = '/work/shared/gait-data/fda-children/gait_hip_knee_boys01-20.csv'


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
                    self.data['diag'].append((time.time(),
                                              {kv.key: kv.value for kv in st.values}))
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

    def begin(self, timeout=30.0):
        """
        Record from now once both streams flow, then restart the replay.

        Return the stamp (s) of the replay's first sample: recording time 0.
        """
        self.reset()
        self.recording = True
        t_end = time.monotonic() + timeout
        while not (len(self.data['ref']) > 500 and len(self.data['meas']) > 500):
            if time.monotonic() > t_end:
                raise RuntimeError('the nodes did not start publishing')
            time.sleep(0.05)
        return self.restart_daq()

    def restart_daq(self, timeout=20.0):
        """Call the DAQ's ~/restart; return the stamp (s) of the replay's first sample."""
        from std_srvs.srv import Trigger
        cli = self.node.create_client(Trigger, '/daq/restart')
        if not cli.wait_for_service(timeout_sec=timeout):
            raise RuntimeError('no /daq/restart service')
        fut = cli.call_async(Trigger.Request())
        t_end = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < t_end:
            time.sleep(0.01)
        res = fut.result()
        self.node.destroy_client(cli)
        if res is None or not res.success:
            raise RuntimeError(f'/daq/restart failed: {res and res.message}')
        return int(res.message.split('from stamp ')[1].split(' ')[0]) * 1e-9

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


def other_simulator(code):
    """Return ``simulate`` of another checkout's cocpg_core (imported under another name)."""
    import importlib
    import importlib.util
    pkg = os.path.join(os.path.abspath(code), 'cocpg_core')
    spec = importlib.util.spec_from_file_location(
        'other_cocpg_core', os.path.join(pkg, '__init__.py'), submodule_search_locations=[pkg])
    mod = importlib.util.module_from_spec(spec)
    sys.modules['other_cocpg_core'] = mod
    spec.loader.exec_module(mod)
    try:
        return importlib.import_module('other_cocpg_core.sim')
    except ImportError:  # a checkout from before the simulator was a package of its own
        return importlib.import_module('other_cocpg_core.sync_sim')


class Condition:
    """A (degraded) recording and its replay speed schedule (run time from the restart)."""

    def __init__(self, name, rec, cond, speed, seed):
        self.name = name
        self.seed = seed
        cond = dict(cond)
        self.t, self.angles = M.degrade(rec.t, rec.angles, rec.contacts, seed=seed, **cond)
        self.contacts = rec.contacts
        sched = M.speeds_of(cond)
        self.speeds = [(t0, v * speed) for t0, v in sched]
        self.ramp = 'ramp' in cond
        self.modified = any(k in cond for k in ('jitter', 'flatten', 'noise', 'left_offset',
                                                'ramp'))
        hs = M.heel_strikes(self.t, self.contacts)
        self.f_rec = (len(hs) - 1) / (hs[-1] - hs[0])
        self.replay = M.Replay(self.t, self.angles, self.speeds)

    def cadence(self, t_run):
        """Return the wearer's stride frequency (Hz) at run times ``t_run`` (s from 0)."""
        return self.f_rec * np.array([M.rp_speed(self.speeds, x) for x in np.atleast_1d(t_run)])

    def heel(self, duration):
        """Right heel strikes in run time (s from the restart)."""
        return M.run_times(self.replay, M.heel_strikes(self.t, self.contacts), duration)

    def bag(self, folder, source):
        """
        Write the condition as a bag, the ramp in its time axis; return the path and speed.

        One bag per condition and seed (its name says both): a repeat of the run, or the same
        condition again, takes the bag already written.
        """
        from cocpg_ros.gait_io import GaitRecording, write_bag
        if not self.modified:
            return source, self.speeds[0][1]
        t = self.t
        speed = 1.0 if self.ramp else self.speeds[0][1]
        path = os.path.join(folder, self.name.replace(' ', '_').replace('>', '').replace(
            '%', 'pct').replace('+', 'p') + f'_seed{self.seed}')
        if os.path.isdir(path):
            return path, speed
        if self.ramp:  # run time at which the replay shows each sample
            grid = np.arange(0.0, 3.0 * t[-1], 1e-3)
            tau = np.array([self.replay.tau(x) for x in grid])
            t = np.interp(t, tau, grid)
        write_bag(GaitRecording(t=t - t[0], angles=self.angles, contacts=self.contacts,
                                source=self.name), path)
        return path, speed


def run_node(rec, cond, bag, speed, duration, params, code):
    """One run with real nodes; return the streams (times in s from the replay's restart)."""
    env = child_env()
    if code:
        env['PYTHONPATH'] = os.path.abspath(code) + os.pathsep + env['PYTHONPATH']
    t_launch = time.time()
    daq = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.daq_node', '--ros-args', '-p',
                            f'bag:={bag}', '-p', f'speed:={speed}'], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    config = os.path.join(os.path.abspath(code), 'config', 'cocpg.yaml') if code else CONFIG
    gen_args = ['--params-file', config] + (['--params-file', params] if params else [])
    gen = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cocpg_node', '--ros-args']
                           + gen_args, env=env, stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True)
    try:
        t0 = rec.begin()  # recording time 0 is shown at this stamp
        t_on = None
        while time.time() - t0 < duration:
            if t_on is None and time.time() - t0 >= ENABLE_AT:
                rec.set_param('cocpg', 'sync.enabled', True)
                t_on = time.time()
            time.sleep(0.01)
    finally:
        stop(gen, 'cocpg_node')
        stop(daq, 'daq_node')
        n, t_quiet = -1, time.monotonic()
        while time.monotonic() - t_quiet < 1.0:
            if len(rec.data['meas']) != n:
                n, t_quiet = len(rec.data['meas']), time.monotonic()
            time.sleep(0.05)
        rec.recording = False
    for key in ('ref', 'meas'):
        rec.data[key] = [r for r in rec.data[key] if t0 <= r[0] <= t0 + duration]
    t_r, ref = _arrays(rec.data['ref'])
    t_m, meas = _arrays(rec.data['meas'])
    t_s, sy = _arrays(rec.data['sync']) if rec.data['sync'] else (np.zeros(0), np.zeros((0, 5)))
    diag = list(rec.data['diag'])
    lim_t = np.array([d[0] for d in diag]) - t0
    lim = np.array([float(d[1].get('limit_events', 'nan')) for d in diag])
    return {'t_ref': t_r - t0, 'ref': ref, 't_meas': t_m - t0, 'meas': meas,
            't_omega': t_s - t0, 'omega': sy[:, 0] if len(sy) else np.zeros(0),
            'f_hat': sy[:, 1] if len(sy) else np.zeros(0), 't_on': t_on - t0,
            'limit_t': lim_t, 'limit': lim, 'diag': [d[1] for d in diag],
            'load': os.getloadavg()[0], 'launch_s': t0 - t_launch}


def run_offline(cond, duration, params_file, code, output_map='harmonic'):
    """Run the same through cocpg_core/sim (no ROS), from ``--code`` if given."""
    sim = other_simulator(code) if code else M
    params = None
    kw = {}
    if not code and output_map == 'paper':
        from cocpg_core.map_params import MapConfig
        kw['output_map'] = MapConfig(kind='paper')
    if params_file:
        CocpgParams = sim.CocpgParams
        from cocpg_ros.params_file import load_model_parameters
        params = CocpgParams(**load_model_parameters(params_file))
    if params_file:
        # As the node reads the file (its /** and cocpg sections, nested names flattened).
        from cocpg_ros.params_file import load_node_parameters
        sync_kw = sync_overrides(load_node_parameters(params_file), sim.SyncConfig)
        if sync_kw:
            kw['config'] = sim.SyncConfig(**sync_kw)
        if not code:  # the fitted output map too (another checkout: its own default)
            from cocpg_ros.params_file import load_map_config
            kw['output_map'] = load_map_config(params_file)
    replay = sim.Replay(cond.t, cond.angles, cond.speeds)
    out = sim.simulate(replay, duration, sync_from=ENABLE_AT, start_phase=0.37,
                       params=params, **kw)
    lim = out.get('limit_events')
    return {'t_ref': out['t'], 'ref': out['ref'], 't_meas': out['t'], 'meas': out['meas'],
            't_omega': out['t'], 'omega': out['omega'], 'f_hat': out['f_hat'],
            't_on': ENABLE_AT, 'limit_t': out['t'] if lim is not None else None,
            'limit': lim, 'load': os.getloadavg()[0]}


def figures(run, cond, duration):
    """Return the figures of one run (cocpg_core.locking.sync_figures) and the RMS."""
    t_on = run['t_on']
    res = M.sync_figures(run['t_ref'], run['ref'], cond.heel(duration + 5.0), cond.cadence,
                         run['t_omega'], run['omega'], t_on, t_on + STEADY_AFTER,
                         run['limit_t'], run['limit'])
    m = run['t_ref'] > t_on + STEADY_AFTER
    meas = np.column_stack([np.interp(run['t_ref'][m], run['t_meas'], run['meas'][:, j])
                            for j in range(4)])
    res['rms_deg'] = float(np.sqrt(np.mean(np.degrees(run['ref'][m] - meas) ** 2)))
    res['load'] = run['load']
    # Self-check of the mapping from run time to the recording (which places the heel
    # strikes): the measured right hip against the recording there, deg RMS.
    tm = run['t_meas'][::50]
    end = cond.t[-1]
    tau = np.array([cond.replay.tau(x) for x in tm]) % end
    want = np.interp(tau, cond.t, cond.angles[:, 0])
    res['map_check_deg'] = float(np.sqrt(np.mean((np.degrees(run['meas'][::50, 0]) - want)
                                                 ** 2)))
    if run.get('diag'):
        last = run['diag'][-1]
        for key in ('clock_reanchors', 'sync_dropouts', 'sync_rejected_events'):
            res[key] = int(last.get(key, -1))
        res['lateness_p99_ms'] = float(np.median([float(d.get('tick_lateness_p99_us', 0))
                                                  for d in run['diag']])) * 1e-3
    return res


def plot(run, cond, duration, path, title):
    """Write the figure of a run: heel-strike phase error, omega and cadence, right hip."""
    from cocpg_ros.plots import _pyplot
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(12, 10), sharex=True)
    hs = cond.heel(duration + 5.0)
    hs = hs[hs > run['t_on']]
    err = M.phase_errors(hs, M.hip_peaks(run['t_ref'], run['ref'][:, 0]))
    ok = np.isfinite(err)
    steady = ok & (hs > run['t_on'] + STEADY_AFTER)
    ang = 2 * np.pi * err[steady]
    mean = np.arctan2(np.mean(np.sin(ang)), np.mean(np.cos(ang))) / (2 * np.pi)
    dev = np.array([M.wrap(e - mean) for e in err[ok]])
    ax = axes[0]
    ax.plot(hs[ok], 100 * dev, 'o-')
    ax.axhspan(-3, 3, color='g', alpha=0.15, label='+-3 %')
    ax.axvline(run['t_on'], color='k', ls=':', label='sync.enabled')
    ax.set(ylabel='phase error at right heel strike\n(% stride, minus its steady mean)',
           title=title)
    ax.legend(loc='upper right')
    ax = axes[1]
    t_c = np.linspace(0.0, run['t_ref'][-1], 500)
    ax.plot(t_c, cond.cadence(t_c), 'k--', label='cadence (recording x speed)')
    ax.fill_between(t_c, 0.9 * cond.cadence(t_c), 1.1 * cond.cadence(t_c), color='k',
                    alpha=0.08, label='+-10 %')
    ax.plot(run['t_omega'], run['omega'], label='omega in force')
    ok = np.isfinite(run['f_hat']) & (run['f_hat'] > 0)
    ax.plot(run['t_omega'][ok], run['f_hat'][ok], '.', ms=2, label='cadence estimate')
    ax.set(ylabel='Hz', ylim=(0.3, 1.6))
    ax.legend(loc='lower right')
    ax = axes[2]
    ax.plot(run['t_meas'], np.degrees(run['meas'][:, 0]), label='measured right hip')
    ax.plot(run['t_ref'], np.degrees(run['ref'][:, 0]), label='reference right hip')
    ax.set(xlabel='time from the replay start (s)', ylabel='deg',
           xlim=(run['t_on'] - 3.0, run['t_ref'][-1]))
    ax.legend(loc='upper right')
    fig.tight_layout()
    fig.savefig(path, dpi=80)


def heldout(n, duration, output_map='harmonic'):
    """Offline on fda-children boys played as jittered, noisy walks (not designed on)."""
    from cocpg_core.map_params import MapConfig
    kw = {'output_map': MapConfig(kind='paper')} if output_map == 'paper' else {}
    boys = M.read_fda_children(FDA)
    rows = []
    for name in list(boys)[:n]:
        x, h, k = boys[name]
        t, a, c = M.cycle_stream(x, h, k, 1.0, 40, jitter=0.05, seed=1)
        a = M.add_noise(a, 1.0, 1)
        replay = M.Replay(t, a, [(0.0, 1.0)])
        out = M.simulate(replay, duration, sync_from=ENABLE_AT, start_phase=0.37, **kw)
        hs = M.run_times(replay, M.heel_strikes(t, c), duration)
        f = M.stride_frequency(t, c)
        lim = out.get('limit_events')
        res = M.sync_figures(out['t'], out['ref'], hs, lambda q: f + 0.0 * np.asarray(q),
                             out['t'], out['omega'], ENABLE_AT, ENABLE_AT + STEADY_AFTER,
                             out['t'] if lim is not None else None, lim)
        say(f'{name}: ' + ', '.join(f'{k} {v:.3g}' if isinstance(v, float) else f'{k} {v}'
                                    for k, v in res.items()))
        rows.append((f'fda {name}', [res]))
    return rows


def write_bags(args, names, recording) -> int:
    """Write each condition (and seed) as a bag into ``args.write_bags``; print the paths."""
    os.makedirs(args.write_bags, exist_ok=True)
    for name in names:
        random = any(k in M.CONDITIONS[name] for k in ('jitter', 'noise'))
        for sd in [args.seed + j for j in range(args.seeds if random else 1)]:
            cond = Condition(name, recording, M.CONDITIONS[name], args.speed, sd)
            path, speed = cond.bag(args.write_bags, args.bag)
            print(f'{name}: {path} (replay speed {speed:g})', flush=True)
    return 0


def main():
    """Run the conditions; print the table."""
    if '--rest' in sys.argv[1:]:
        # The rest, stops and starts (benchmarks/bench_rest.py; --bag: a recording with
        # stops, replayed once, loop off).
        import bench_rest
        return bench_rest.main([a for a in sys.argv[1:] if a != '--rest'])
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--bag', default=DEFAULT_BAG, help='rosbag2 folder with both hips and '
                    'knees and heel contacts (default: the shipped GaitPrint walk)')
    ap.add_argument('--speed', type=float, default=1.0,
                    help='multiplies the replay speed of every condition (default 1)')
    ap.add_argument('--repeats', type=int, default=1)
    ap.add_argument('--duration', type=float, default=32.0)
    ap.add_argument('--params', default=None, help='a params file (cocpg fit) on top of '
                    'config/cocpg.yaml')
    ap.add_argument('--png', default=None)
    ap.add_argument('--png-condition', default='all at 1.2')
    ap.add_argument('--offline', action='store_true')
    ap.add_argument('--output-map', choices=('harmonic', 'paper'), default='harmonic',
                    help="offline: the output map (default the node's, harmonic)")
    ap.add_argument('--code', default=None, help='checkout to run the nodes (or the '
                    'simulator) from, e.g. an earlier sync')
    ap.add_argument('--heldout', type=int, default=0)
    ap.add_argument('--seed', type=int, default=0, help='seed of jitter and noise')
    ap.add_argument('--seeds', type=int, default=1,
                    help='draw the jitter and noise conditions this many times (seeds '
                         '--seed, --seed + 1, ...), a run each; default 1')
    ap.add_argument('--conditions', default=None, help='comma-separated subset of: '
                    + ', '.join(M.CONDITIONS).replace('%', '%%'))
    ap.add_argument('--write-bags', metavar='DIR', default=None,
                    help='only write the degraded recordings of the conditions (each seed) '
                    'as bags into DIR, for a replay of your own (daq_node bag:=...), and '
                    'stop; a bag already there is kept')
    args = ap.parse_args()
    if not args.speed > 0.0:
        ap.error(f'--speed must be > 0, got {args.speed}')
    for flag in ('repeats', 'seeds'):
        if getattr(args, flag) < 1:
            ap.error(f'--{flag} must be at least 1, got {getattr(args, flag)}')
    from cocpg_ros.gait_io import GaitDataError, read_bag
    try:
        recording = read_bag(args.bag)
    except GaitDataError as e:
        ap.error(str(e))
    if recording.contacts is None:
        ap.error(f'{args.bag}: no heel contacts ({"/daq/heel_contact"}): the figures are '
                 'scored against them')
    names = args.conditions.split(',') if args.conditions else list(M.CONDITIONS)
    for n in names:
        if n not in M.CONDITIONS:
            ap.error(f'unknown condition {n!r}; known: {", ".join(M.CONDITIONS)}')
    if args.write_bags:
        return write_bags(args, names, recording)
    rec = None if args.offline else Recorder()
    folder = tempfile.mkdtemp(prefix='bench_sync_')
    rows = []
    try:
        for name in names:
            # A condition drawn at random (jitter, noise) is drawn --seeds times: one draw
            # of a degraded walk is an anecdote.
            random = any(k in M.CONDITIONS[name] for k in ('jitter', 'noise'))
            seeds = [args.seed + j for j in range(args.seeds if random else 1)]
            runs = []
            plan = [(sd, r) for sd in seeds for r in range(args.repeats)]
            for k, (sd, r) in enumerate(plan):
                if r == 0:
                    cond = Condition(name, recording, M.CONDITIONS[name], args.speed, sd)
                say(f'{name}: run {k + 1} of {len(plan)}'
                    + (f' (seed {sd})' if random else '')
                    + f' (load {os.getloadavg()[0]:.1f})')
                if args.offline:
                    run = run_offline(cond, args.duration, args.params, args.code,
                                      args.output_map)
                else:
                    bag, speed = cond.bag(folder, args.bag)
                    run = run_node(rec, cond, bag, speed, args.duration, args.params, args.code)
                res = figures(run, cond, args.duration)
                say('  ' + ', '.join(f'{k} {v:.3g}' if isinstance(v, float) else f'{k} {v}'
                                     for k, v in res.items()))
                runs.append(res)
                if args.png and k == 0 and name == args.png_condition:
                    plot(run, cond, args.duration, args.png,
                         f'Sync with the wearer: {name} ({os.path.basename(args.bag)}, '
                         f'{"offline" if args.offline else "daq_node -> cocpg_node"})')
                    say(f'  wrote {args.png}')
            rows.append((name, runs))
        if args.heldout:
            rows += heldout(args.heldout, args.duration, args.output_map)
    finally:
        if rec is not None:
            rec.close()
        shutil.rmtree(folder, ignore_errors=True)

    def med(items, key):
        vals = [i[key] for i in items if i.get(key) is not None]
        return float(np.median(vals)) if vals else float('nan')

    print('| condition | strides to lock (runs) | phase error RMS % | max % | omega sd % '
          '| omega max / cadence: after enabling, once at cadence, steady '
          '| omega min / cadence once at cadence | limit events (steady) '
          '| RMS deg | load |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for name, runs in rows:
        locks = ', '.join(str(i['strides_to_lock']) for i in runs)
        print(f'| {name} | {locks} | {med(runs, "heel_phase_rms_pct"):.2f} | '
              f'{med(runs, "heel_phase_max_pct"):.1f} | {med(runs, "omega_sd_pct"):.2f} | '
              f'{med(runs, "omega_max_ratio"):.2f}, {med(runs, "omega_reached_max_ratio"):.2f}, '
              f'{med(runs, "omega_steady_max_ratio"):.2f} '
              f'| {med(runs, "omega_reached_min_ratio"):.2f} '
              f'| {med(runs, "limit_events_steady"):.0f} | {med(runs, "rms_deg"):.2f} | '
              f'{med(runs, "load"):.1f} |')


if __name__ == '__main__':
    main()
