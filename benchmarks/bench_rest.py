"""
Measure the sync's rest, stops and starts: stands spliced into walks, minutes of standing.

Conditions (cocpg_core/sim/stops.py), made from every walk given: ``stop/start at 0.8``,
``1.0``, ``1.2`` (stand 5 s, walk 14 s, stand 8 s, walk 12 s, stand 6 s, the recording
replayed at that speed, its swing fading out over 0.75 stride to the wearer's standing
pose and in again, sway and weight shifts while standing, 1 deg of noise); ``jitter 5%``
(the same at 1.0 with each stride time-warped by 0.95..1.05); ``turns`` (jittered, a turn
of three strides of shortened, asymmetric hip swings in each walk); ``standing`` (minutes of
standing with sway, weight shifts, noise, a step on the spot and two single glitched
samples).  Walks: the GaitPrint bag (designed on), the 20 fda children and Schwartz's five
speed groups played as walks of one mean cycle (held out: never designed on).  Figures
(``rest_figures``): time from the wearer's rest to the reference's, the reference's largest
movement within 0.5 s while the wearer stands, its distance from the wearer's pose, strides
to lock after each start and the swing against the wearer's from the third stride, false
starts and stops, limit events.

Offline (``--offline``: cocpg_core/sim) or on real nodes (daq_node -> cocpg_node with
``sync.enabled:=true``, everything else default; the condition written as a bag, replayed
once, loop off).  ``--bag FOLDER`` takes a user's own recording with stops in it instead,
replayed once (loop off): the wearer's rests are where both measured hips move less than
3 deg within 0.5 s for at least 2 s.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_rest.py --offline
    PYTHONPATH=. .venv/bin/python benchmarks/bench_sync.py --rest --offline --walks gaitprint
    PYTHONPATH=. .venv/bin/python benchmarks/bench_rest.py --bag my_walk_with_stops
"""

import argparse
import os
import sys
import time

from bench_common import ROOT
from cocpg_core import sim as M
from cocpg_core.sim import stops as S
import numpy as np

GAITPRINT = os.path.join(ROOT, 'bags', 'gaitprint_healthy_young')
DATA = '/work/shared/gait-data'
PLAN = [('stand', 5.0), ('walk', 14.0), ('stand', 8.0), ('walk', 12.0), ('stand', 6.0)]
CONDITIONS = ('stop/start at 0.8', 'stop/start at 1.0', 'stop/start at 1.2', 'jitter 5%',
              'turns', 'standing')


def say(msg):
    print(f'[bench_rest] {msg}', file=sys.stderr, flush=True)


def walks(which, fda=20):
    """Return ``[(name, t, angles deg, stride s, held out)]`` of the walks asked for."""
    out = []
    if 'gaitprint' in which:
        from cocpg_ros.gait_io import read_bag
        r = read_bag(GAITPRINT)
        out.append(('GaitPrint', r.t, r.angles, 1.0 / M.stride_frequency(r.t, r.contacts),
                    False))
    if 'fda' in which:
        boys = M.read_fda_children(os.path.join(DATA, 'fda-children',
                                                'gait_hip_knee_boys01-20.csv'))
        for name, (x, h, k) in list(boys.items())[:fda]:
            t, a, _ = M.cycle_stream(x, h, k, 1.0, 60, seed=1)
            out.append((f'fda {name}', t, a, 1.0, True))
    if 'schwartz' in which:
        from cocpg_core.normative import read_schwartz
        d = os.path.join(DATA, 'schwartz2008')
        groups = read_schwartz(os.path.join(d, 'schwartz2008_sagittal_angles_by_speed.csv'),
                               os.path.join(d, 'schwartz2008_cycle_events_and_speed_groups.csv'))
        for g, (f, x, h, k) in groups.items():
            t, a, _ = M.cycle_stream(x, h, k, 1.0 / f, int(60 * f) + 2, seed=1)
            out.append((f'Schwartz {g}', t, a, 1.0 / f, True))
    return out


def make(cond, t, a, stride, seed, standing_s):
    """Return ``(t, angles, clean, rests, walks, fade_s)`` of a condition on a walk."""
    if cond == 'standing':
        ts, ang = S.standing(standing_s, (a[:, 0].mean() - 4.0, a[:, 1].mean() - 4.0,
                                          a[:, 2].min() + 5.0, a[:, 3].min() + 5.0),
                             seed=seed, step_at=standing_s / 2, glitches=(7.0, standing_s - 9.0))
        return ts, ang, None, [(0.0, ts[-1])], [], 0.0
    speed = float(cond.split()[-1]) if cond.startswith('stop/start') else 1.0
    if cond in ('jitter 5%', 'turns'):
        t = _jitter(t, stride, seed)
    ts, ang, rests, clean = S.stand_walk(t, a, PLAN, stride, speed=speed, seed=seed)
    plan_walks, t0 = [], 0.0
    for kind, dur in PLAN:
        if kind == 'walk':
            plan_walks.append((t0, t0 + dur))
        t0 += dur
    if cond == 'turns':
        at = [w0 + 5.0 for w0, _ in plan_walks]
        ang = S.turns(ts, ang, at, stride / speed)
        clean = S.turns(ts, clean, at, stride / speed)
    return ts, ang, clean, rests, plan_walks, 0.75 * stride / speed


def _jitter(t, stride, seed, amount=0.05):
    """Time-warp each stride (of ``stride`` s from t[0]) by a factor in 1 -+ amount."""
    t = np.asarray(t, float)
    knots = np.arange(t[0], t[-1] + stride, stride)
    rng = np.random.default_rng(seed)
    f = rng.uniform(1.0 - amount, 1.0 + amount, len(knots) - 1)
    new = np.concatenate([[t[0]], t[0] + np.cumsum(np.diff(knots) * f)])
    return np.interp(t, knots, new)


def offline(ts, ang, clean, rests, plan_walks, fade_s):
    out = M.simulate(M.Replay(ts, ang, [(0.0, 1.0)]), ts[-1] - 0.01, start_phase=0.37)
    if clean is not None:
        clean = np.column_stack([np.interp(out['t'], ts, clean[:, j]) for j in range(4)])
    return S.rest_figures(out, rests, plan_walks, clean, fade_s=fade_s)


def summary(f):
    def mx(key):
        v = [x for x in f[key] if x is not None]
        return max(v) if v else float('nan')
    locks = list(f['lock_strides'])
    return {'rest_s': mx('rest_s'), 'move_deg': mx('move_deg'), 'pose_deg': mx('pose_deg'),
            'lock': ', '.join('-' if x is None else str(x) for x in locks) or '-',
            'swing': min(f['swing_ratio']) if f['swing_ratio'] else float('nan'),
            'false_starts': f['false_starts'], 'false_stops': f['false_stops'],
            'limit': f['limit_events']}


def table(rows):
    print('| walk | condition | rest after the wearer (s, max) | move in 0.5 s at rest (deg, '
          'max) | from the pose (deg, max) | strides to lock per start | swing / wearer '
          '(min) | false starts | false stops | limit events | load |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for walk, cond, s, load in rows:
        print(f"| {walk} | {cond} | {s['rest_s']:.2f} | {s['move_deg']:.2f} | "
              f"{s['pose_deg']:.2f} | {s['lock']} | {s['swing']:.2f} | {s['false_starts']} | "
              f"{s['false_stops']} | {s['limit']} | {load:.1f} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--offline', action='store_true')
    ap.add_argument('--walks', default='gaitprint,fda,schwartz',
                    help='comma-separated: gaitprint, fda, schwartz (default all)')
    ap.add_argument('--conditions', default=','.join(CONDITIONS))
    ap.add_argument('--standing', type=float, default=300.0,
                    help="s of the 'standing' condition (default 300)")
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--fda', type=int, default=20, help='the first this many fda children')
    ap.add_argument('--bag', default=None, help="a user's recording with stops, replayed "
                    'once (loop off)')
    args = ap.parse_args(argv)
    conds = args.conditions.split(',')
    for c in conds:
        if c not in CONDITIONS:
            ap.error(f'unknown condition {c!r}; known: {", ".join(CONDITIONS)}')
    if args.bag:
        import bench_rest_nodes as N
        rows = [(os.path.basename(args.bag.rstrip('/')), 'as recorded',
                 summary(N.run_bag(args.bag, args.offline)), os.getloadavg()[0])]
        table(rows)
        return
    rows = []
    for name, t, a, stride, held in walks(args.walks.split(','), args.fda):
        for cond in conds:
            if cond == 'standing' and name != 'GaitPrint' and 'gaitprint' in args.walks:
                continue  # standing alone: from one walk's pose
            made = make(cond, t, a, stride, args.seed, args.standing)
            say(f'{name}: {cond} (load {os.getloadavg()[0]:.1f})')
            t0 = time.time()
            if args.offline:
                f = offline(*made)
            else:
                import bench_rest_nodes as N
                f = N.run_made(*made)
            s = summary(f)
            say(f'  {s} ({time.time() - t0:.0f} s)')
            rows.append((name + (' (held out)' if held else ''), cond, s, os.getloadavg()[0]))
    table(rows)


if __name__ == '__main__':
    main()
