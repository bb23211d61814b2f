"""
Benchmark the output maps on wearers: the 20 fda children and GaitPrint, as a user would.

For each wearer: a bag of the walking (``cocpg bag``-style, /daq/joint_states), ``cocpg fit``
on it, ``cocpg simulate --params-file`` with the result (the harmonic map, and the same
file with ``--output-map paper``), and the simulated gait against the wearer's:

1. fda children (Olshen et al. 1989; Ramsay and Silverman 2005; gait-data/fda-children):
   each boy's 20-point cycle, splined periodically, played as identical strides at 1 Hz
   (right leg; left leg half a stride later) for ``CHILD_SECONDS`` at 100 Hz.  The
   simulation against the child's strides as ``cocpg evaluate`` compares them (per stride,
   at the lag that best matches the hips; the strides are identical, so this is the cycle
   against the cycle): RMS and maximum error per joint.  Also, as a second figure, the two
   mean strides each cut at its own right hip maximum (:func:`cocpg_core.compare.compare`),
   which for a flat or double-peaked hip (boys 6, 7, 20) cuts the two at different peaks.
   Boys 1-10 were the design set, boys 11-20 are reported apart as left out.
2. GaitPrint (Wiles et al. 2023; bags/gaitprint_healthy_young): per stride, as ``cocpg
   evaluate`` measures it (each measured stride against the simulation at its best lag),
   median over strides.

Run from the repository root (about 5 minutes under load; progress on stderr)::

    PYTHONPATH=. .venv/bin/python benchmarks/bench_map.py [--children N] [--json OUT.json]
        [--plot OUT.png]

Markdown on stdout.
"""

import argparse
import contextlib
import csv
import io
import json
import os
import sys
import tempfile

from cocpg_core import evaluate as ev
from cocpg_core.compare import compare
from cocpg_ros import cli, gait_io
import numpy as np
from scipy.interpolate import CubicSpline

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.environ.get('COCPG_GAIT_DATA', os.path.join(os.path.dirname(os.path.dirname(ROOT)),
                                                      'shared', 'gait-data'))
CHILDREN_CSV = os.path.join(DATA, 'fda-children', 'gait_hip_knee_boys01-20.csv')
GAITPRINT_BAG = os.path.join(ROOT, 'bags', 'gaitprint_healthy_young')
CHILD_SECONDS = 30.0   # s of identical strides in each child's bag
CHILD_RATE = 100.0     # Hz
SIM_SECONDS = CHILD_SECONDS + 1.0  # s simulated per child
DESIGN = tuple(f'boy{i}' for i in range(1, 11))   # looked at while designing


def _say(msg):
    print(msg, file=sys.stderr, flush=True)


def read_children(path=CHILDREN_CSV):
    """Return ``{name: (phase (20,), hip (20,), knee (20,))}`` from the fda CSV."""
    out = {}
    with open(path, encoding='utf-8') as f:
        for r in csv.DictReader(f):
            out.setdefault(r['subject'], []).append(
                (float(r['cycle_fraction']), float(r['hip_deg']), float(r['knee_deg'])))
    return {k: tuple(np.array(v).T) for k, v in out.items()}


def child_cycle(phase, hip, knee):
    """Return a function phase -> (hip, knee) deg: the periodic cubic spline of the points."""
    p = np.r_[phase, phase[0] + 1.0]
    sh = CubicSpline(p, np.r_[hip, hip[0]], bc_type='periodic')
    sk = CubicSpline(p, np.r_[knee, knee[0]], bc_type='periodic')

    def at(ph):
        q = phase[0] + (np.asarray(ph) - phase[0]) % 1.0
        return sh(q), sk(q)
    return at


def child_recording(at, seconds=CHILD_SECONDS, rate=CHILD_RATE, frequency=1.0):
    """Return the child's cycle as identical strides (right leg; left half a stride later)."""
    t = np.arange(int(round(seconds * rate))) / rate
    ph = frequency * t
    hr, kr = at(ph)
    hl, kl = at(ph - 0.5)
    return gait_io.GaitRecording(t=t, angles=np.column_stack([hr, hl, kr, kl]), contacts=None,
                                 source='fda children, splined, identical strides')


def _quiet(args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli.main(args)
    if rc != 0:
        raise RuntimeError(f'cocpg {" ".join(args)} failed: {err.getvalue()}')
    return out.getvalue(), err.getvalue()


def fit_and_simulate(bag, work, seconds):
    """Run ``cocpg fit`` and ``cocpg simulate`` (both maps); return the streams and output."""
    params = os.path.join(work, 'params.yaml')
    fit_out, fit_err = _quiet(['fit', bag, '-o', params, '--force'])
    sims = {}
    for kind in ('harmonic', 'paper'):
        out_csv = os.path.join(work, f'sim_{kind}.csv')
        _quiet(['simulate', '--params-file', params, '--duration', str(seconds),
                '--output-map', kind, '-o', out_csv])
        data = np.loadtxt(out_csv, delimiter=',', skiprows=1)
        sims[kind] = (data[:, 0], data[:, 1:5])
    return sims, fit_out, fit_err, params


def children(n, work):
    """Benchmark 1; return per-child rows."""
    kids = read_children()
    names = sorted(kids, key=lambda s: int(s[3:]))[:n]
    rows = []
    for i, name in enumerate(names):
        at = child_cycle(*kids[name])
        rec = child_recording(at)
        bag = os.path.join(work, name)
        gait_io.write_bag(rec, bag)
        sims, fit_out, fit_err, _ = fit_and_simulate(bag, os.path.join(work, name), SIM_SECONDS)
        row = {'child': name, 'set': 'design' if name in DESIGN else 'left out',
               'warnings': [w for w in fit_err.splitlines() if w.startswith('warning')]}
        for kind, (t, ang) in sims.items():
            res = ev.evaluate(t, ang, rec.t, rec.angles)
            c = compare(t, ang, rec.t, rec.angles)
            row[kind] = {'rms': res['per_stride']['rms'], 'max_abs': res['per_stride']['max_abs'],
                         'cut_rms': c.rms, 'cut_max_abs': c.max_abs,
                         'mean_sim': c.mean_reference.tolist(),
                         'mean_child': c.mean_measured.tolist()}
        h = row['harmonic']
        _say(f'{i + 1}/{len(names)} {name}: harmonic knee RMS '
             f'{max(h["rms"]["right_knee"], h["rms"]["left_knee"]):.2f}, max '
             f'{max(h["max_abs"]["right_knee"], h["max_abs"]["left_knee"]):.2f}, hip max '
             f'{max(h["max_abs"]["right_hip"], h["max_abs"]["left_hip"]):.2f} deg')
        rows.append(row)
    return rows


def gaitprint(work):
    """Benchmark 2: per-stride errors on GaitPrint (median over strides)."""
    rec = gait_io.read_bag(GAITPRINT_BAG)
    os.makedirs(work, exist_ok=True)
    sims, fit_out, fit_err, params = fit_and_simulate(GAITPRINT_BAG, work, rec.t[-1] + 1.0)
    out = {'warnings': [w for w in fit_err.splitlines() if w.startswith('warning')],
           'fit_output': fit_out}
    for kind, (t, ang) in sims.items():
        res = ev.evaluate(t, ang, rec.t, rec.angles)
        out[kind] = {'rms': res['per_stride']['rms'], 'max_abs': res['per_stride']['max_abs'],
                     'strides': res['per_stride']['strides'],
                     'mean_sim': res['mean_stride']['mean_reference'].tolist(),
                     'mean_measured': res['mean_stride']['mean_measured'].tolist()}
    return out


def _worst(d, joint):
    return max(d[f'right_{joint}'], d[f'left_{joint}'])


def summary(rows):
    """Return the benchmark figures of a set of children rows, per map."""
    out = {}
    for kind in ('harmonic', 'paper'):
        for pre in ('', 'cut_'):
            k_rms = [_worst(r[kind][pre + 'rms'], 'knee') for r in rows]
            out[pre + kind] = {
                'knee_rms_median': float(np.median(k_rms)),
                'knee_max_worst': max(_worst(r[kind][pre + 'max_abs'], 'knee') for r in rows),
                'hip_max_worst': max(_worst(r[kind][pre + 'max_abs'], 'hip') for r in rows),
                'hip_rms_median': float(np.median([_worst(r[kind][pre + 'rms'], 'hip')
                                                   for r in rows])),
                'children': len(rows)}
    return out


def markdown(rows, gp):
    """Return the Markdown tables of the results."""
    lines = ['| children | map | knee RMS median | knee max, worst child | hip RMS median | '
             'hip max, worst child |', '| --- | --- | --- | --- | --- | --- |']
    for label, sel in (('all', rows), ('design (boys 1-10)',
                                       [r for r in rows if r['set'] == 'design']),
                       ('left out (boys 11-20)', [r for r in rows if r['set'] == 'left out'])):
        if not sel:
            continue
        s = summary(sel)
        for kind in ('harmonic', 'paper', 'cut_harmonic', 'cut_paper'):
            v = s[kind]
            name = kind.replace('cut_', '') + (', cut at hip max' if 'cut' in kind else '')
            lines.append(f'| {label} ({v["children"]}) | {name} | {v["knee_rms_median"]:.2f} | '
                         f'{v["knee_max_worst"]:.2f} | {v["hip_rms_median"]:.2f} | '
                         f'{v["hip_max_worst"]:.2f} |')
    lines += ['', "(deg; per child the worse leg; simulated against the child's cycle at the "
              'best lag (as cocpg evaluate per stride), or each mean stride cut at its own '
              'right hip maximum)', '']
    lines += ['| child | set | harmonic knee RMS | knee max | hip max | paper knee RMS | '
              'knee max | hip max | fit warnings |', '| --- | --- | --- | --- | --- | --- | '
              '--- | --- | --- |']
    for r in rows:
        h, p = r['harmonic'], r['paper']
        lines.append(f'| {r["child"]} | {r["set"]} | {_worst(h["rms"], "knee"):.2f} | '
                     f'{_worst(h["max_abs"], "knee"):.2f} | {_worst(h["max_abs"], "hip"):.2f} | '
                     f'{_worst(p["rms"], "knee"):.2f} | {_worst(p["max_abs"], "knee"):.2f} | '
                     f'{_worst(p["max_abs"], "hip"):.2f} | {len(r["warnings"])} |')
    lines.append('')
    if gp:
        lines += ['| GaitPrint, per stride (median over strides) | map | hip RMS R/L | '
                  'hip max R/L | knee RMS R/L | knee max R/L |',
                  '| --- | --- | --- | --- | --- | --- |']
        for kind in ('harmonic', 'paper'):
            r, m = gp[kind]['rms'], gp[kind]['max_abs']
            lines.append(f'| {gp[kind]["strides"]} strides | {kind} | {r["right_hip"]:.2f} / '
                         f'{r["left_hip"]:.2f} | {m["right_hip"]:.2f} / {m["left_hip"]:.2f} | '
                         f'{r["right_knee"]:.2f} / {r["left_knee"]:.2f} | '
                         f'{m["right_knee"]:.2f} / {m["left_knee"]:.2f} |')
    return '\n'.join(lines)


def plot(rows, gp, path):
    """Write the figure: measured, harmonic map and paper map over phase, per joint."""
    from cocpg_ros.plots import _pyplot
    plt = _pyplot()
    show = [r for r in rows if r['set'] == 'left out'][:3] or rows[:3]
    cols = len(show) + (1 if gp else 0)
    fig, axes = plt.subplots(2, cols, figsize=(4.2 * cols, 7), squeeze=False)
    ph = np.arange(100)
    panels = [(r['child'] + ' (left out)' if r['set'] == 'left out' else r['child'],
               r['harmonic']['mean_child'], r['harmonic']['mean_sim'], r['paper']['mean_sim'])
              for r in show]
    if gp:
        panels.append(('GaitPrint (mean stride)', gp['harmonic']['mean_measured'],
                       gp['harmonic']['mean_sim'], gp['paper']['mean_sim']))
    for c, (title, meas, harm, pap) in enumerate(panels):
        meas, harm, pap = np.array(meas), np.array(harm), np.array(pap)
        for row, (j, joint) in enumerate(((0, 'right hip'), (2, 'right knee'))):
            ax = axes[row, c]
            ax.plot(ph, meas[:, j], 'k', lw=2, label='measured')
            ax.plot(ph, harm[:, j], 'tab:green', label='harmonic map')
            ax.plot(ph, pap[:, j], 'tab:blue', ls='--', label="paper's map")
            ax.set(title=f'{title}: {joint}', xlabel='% stride from right hip maximum',
                   ylabel='deg')
            ax.grid(True, alpha=0.3)
            if row == 0 and c == 0:
                ax.legend(fontsize=8)
    fig.suptitle('cocpg fit + cocpg simulate: harmonic map vs paper map vs the wearer')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--children', type=int, default=20)
    ap.add_argument('--no-gaitprint', action='store_true')
    ap.add_argument('--json')
    ap.add_argument('--plot')
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as work:
        rows = children(args.children, work)
        gp = None
        if not args.no_gaitprint:
            _say('GaitPrint ...')
            gp = gaitprint(os.path.join(work, 'gaitprint'))
    print(markdown(rows, gp))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as f:
            json.dump({'children': rows, 'summary': summary(rows), 'gaitprint': gp}, f,
                      indent=1)
    if args.plot:
        plot(rows, gp, args.plot)
    return 0


if __name__ == '__main__':
    sys.exit(main())
