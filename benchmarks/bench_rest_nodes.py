"""
Run bench_rest.py's conditions on real nodes.

A condition (or a user's bag) is replayed once through daq_node into cocpg_node
(``sync.enabled:=true``, everything else default), the streams recorded, the figures of
cocpg_core/sim/stops.py ``rest_figures`` taken from them.
"""

import os
import subprocess
import sys
import tempfile
import time

from bench_common import child_env, ROOT, stop
from bench_sync import Recorder
from cocpg_core.sim import stops as S
from cocpg_core.sync import STATES
import numpy as np

CONFIG = os.path.join(ROOT, 'config', 'cocpg.yaml')
RATE = 1000.0


def _streams(rec, t0, duration):
    """Return the recorded streams on a 1 kHz grid from the replay's start (s, rad)."""
    def arr(key):
        rows = [r for r in rec.data[key] if t0 <= r[0] <= t0 + duration]
        return np.array([r[0] for r in rows]) - t0, np.array([r[1] for r in rows])
    t_r, ref = arr('ref')
    t_m, meas = arr('meas')
    grid = np.arange(0.0, min(t_r[-1], t_m[-1]), 1.0 / RATE)
    out = {'t': grid,
           'ref': np.column_stack([np.interp(grid, t_r, ref[:, j]) for j in range(4)]),
           'meas': np.column_stack([np.interp(grid, t_m, meas[:, j]) for j in range(4)])}
    diag = [(d[0] - t0, d[1]) for d in rec.data['diag'] if d[1]]
    dt = np.array([d[0] for d in diag])
    # The activity and counters as the diagnostics report them (about 1 Hz), held between.
    idx = np.clip(np.searchsorted(dt, grid, side='right') - 1, 0, len(diag) - 1)
    state = np.array([STATES.index(d[1].get('sync_state', 'off')) for d in diag])
    lim = np.array([float(d[1].get('limit_events', 'nan')) for d in diag])
    out['state'] = state[idx]
    out['limit_events'] = lim[idx] - lim[0]
    out['starts'] = np.array([int(d[1].get('sync_starts', 0)) for d in diag])[idx]
    out['stops'] = np.array([int(d[1].get('sync_stops', 0)) for d in diag])[idx]
    return out


def _replay(bag, duration):
    """Replay ``bag`` once through the nodes; return the streams (s from the replay's start)."""
    rec = Recorder()
    env = child_env()
    daq = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.daq_node', '--ros-args', '-p',
                            f'bag:={bag}', '-p', 'loop:=false'], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    gen = subprocess.Popen([sys.executable, '-m', 'cocpg_ros.cocpg_node', '--ros-args',
                            '--params-file', CONFIG, '-p', 'sync.enabled:=true'], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        t0 = rec.begin()
        while time.time() - t0 < duration + 1.0:
            time.sleep(0.05)
    finally:
        stop(gen, 'cocpg_node')
        stop(daq, 'daq_node')
        rec.recording = False
    out = _streams(rec, t0, duration)
    rec.close()
    return out


def _counted(out, f, rests, walks, fade_s):
    """Count false starts / stops by the node's counters (exact, unlike its 1 Hz state)."""
    t = out['t']
    f['false_starts'] = int(sum(np.ptp(out['starts'][(t >= a + 1.0) & (t < b)])
                                for a, b in rests if ((t >= a + 1.0) & (t < b)).any()))
    f['false_stops'] = int(sum(np.ptp(out['stops'][(t >= a + fade_s) & (t < b - fade_s)])
                               for a, b in walks if ((t >= a + fade_s) & (t < b - fade_s)).any()))
    return f


def run_made(ts, ang, clean, rests, walks, fade_s):
    """Run a made condition on the nodes; return its figures."""
    from cocpg_ros.gait_io import GaitRecording, write_bag
    folder = tempfile.mkdtemp(prefix='bench_rest_')
    bag = os.path.join(folder, 'condition')
    keep = slice(None, None, 5)  # 200 Hz: daq_node interpolates to its 1 kHz
    # The noise is daq_node's own (its default sensor noise): the clean angles are replayed.
    write_bag(GaitRecording(ts[keep], (ang if clean is None else clean)[keep], None,
                            'bench_rest'), bag)
    out = _replay(bag, ts[-1])
    if clean is not None:
        clean = np.column_stack([np.interp(out['t'], ts, clean[:, j]) for j in range(4)])
    f = S.rest_figures(out, rests, walks, clean, fade_s=fade_s)
    return _counted(out, f, rests, walks, fade_s)


def wearer_rests(t, meas_deg, quiet_deg=3.0, width=0.5, least=2.0):
    """Return ``(from, to)`` where both hips move less than ``quiet_deg`` in ``width`` s."""
    starts, rng = S._windows(t, meas_deg[:, :2], width)
    quiet = rng < quiet_deg
    out, a = [], None
    for s, q in zip(starts, quiet):
        if q and a is None:
            a = s
        elif not q and a is not None:
            if s + width - a >= least:
                out.append((a, s + width))
            a = None
    if a is not None and t[-1] - a >= least:
        out.append((a, t[-1]))
    return out


def run_bag(path, offline=False):
    """Replay a user's recording with stops once; return its figures against its own rests."""
    from cocpg_ros.gait_io import read_bag
    r = read_bag(path)
    if offline:
        from cocpg_core import sim as M
        out = M.simulate(M.Replay(r.t, r.angles, [(0.0, 1.0)]), r.t[-1] - 0.01,
                         start_phase=0.37)
    else:
        out = _replay(path, r.t[-1] - r.t[0])
    meas = np.column_stack([np.interp(out['t'], r.t - r.t[0], r.angles[:, j])
                            for j in range(4)])
    rests = wearer_rests(out['t'], meas)
    walks, prev = [], 0.0
    for a, b in rests:
        if a - prev > 2.0:
            walks.append((prev, a))
        prev = b
    if out['t'][-1] - prev > 2.0:
        walks.append((prev, out['t'][-1]))
    f = S.rest_figures(out, rests, walks, meas, fade_s=1.0)
    return f if offline else _counted(out, f, rests, walks, 1.0)
