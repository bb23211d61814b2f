"""
The harmonic map's population default against normative data it was and was not built from.

1. Leave one speed group out: for Schwartz et al. 2008's Slow, Free and Fast groups (the end
   groups cannot be left out without extrapolating), the default built from the other four,
   at the left-out group's cadence, against that group's mean curves: hip and knee RMS and
   maximum error (deg) and peak knee speed against the group's (deg/s).
2. Against adults it was not built from: GaitPrint's mean stride (Wiles et al. 2023) and
   Winter's stride (Winter 2009, Table A.1, 6 Hz filtered; 0.973 s stride), each at its own
   cadence; both cut at their right hip maximum.  (Adult hips from IMUs and from a
   rib-cage-to-trochanter line differ from the children's pelvis-based hips: shapes, not
   absolute values, are the point here.)
3. Peak knee speed of the default across cadences (the paper's map at 1.3 Hz: 11.8 rad/s).

Run from the repository root (a few seconds)::

    PYTHONPATH=. .venv/bin/python benchmarks/bench_default.py [--plot OUT.png]

Markdown on stdout.
"""

import argparse
import csv
import os
import sys

from cocpg_core.compare import strides
from cocpg_core.map_params import population
from cocpg_core.normative import build_groups, PopulationDefault, read_schwartz
from cocpg_core.output_map import curve, curve_rate, fit_curve, HARMONICS, peak_phase
from cocpg_ros.gait_io import read_gaitprint_csv
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.environ.get('COCPG_GAIT_DATA', os.path.join(os.path.dirname(os.path.dirname(ROOT)),
                                                      'shared', 'gait-data'))
PH = np.arange(1000) / 1000


def schwartz():
    d = os.path.join(DATA, 'schwartz2008')
    return read_schwartz(os.path.join(d, 'schwartz2008_sagittal_angles_by_speed.csv'),
                         os.path.join(d, 'schwartz2008_cycle_events_and_speed_groups.csv'))


def leave_one_out():
    data = schwartz()
    groups = build_groups(data)
    rows = []
    for g in groups[1:-1]:
        pop = PopulationDefault(groups, leave_out=g.name)
        coef = pop.coefficients(g.frequency)
        f, ph, hip, knee = data[g.name]
        at = (ph - peak_phase(fit_curve(ph, hip, HARMONICS))) % 1.0
        eh, ek = curve(coef[0], at) - hip, curve(coef[2], at) - knee
        v_norm = np.abs(curve_rate(fit_curve(ph, knee, 12), PH)).max() * f
        v_ours = np.abs(curve_rate(coef[2], PH)).max() * g.frequency
        rows.append({'group': g.name, 'frequency': g.frequency, 'curves': (at, hip, knee, coef),
                     'hip_rms': float(np.sqrt(np.mean(eh ** 2))), 'hip_max': float(
                         np.abs(eh).max()), 'knee_rms': float(np.sqrt(np.mean(ek ** 2))),
                     'knee_max': float(np.abs(ek).max()), 'knee_speed': v_ours,
                     'knee_speed_norm': v_norm})
    return rows


def winter():
    path = os.path.join(DATA, 'winter-tableA1', 'winter_tableA1_derived_sagittal_angles.csv')
    with open(path, encoding='utf-8') as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith('#')))
    t = np.array([float(r['time_s'] if 'time_s' in r else r['time']) for r in rows])
    hip = np.array([float(r['hip_flexion_r_f6_deg']) for r in rows])
    knee = np.array([float(r['knee_flexion_r_f6_deg']) for r in rows])
    return t, hip, knee


def adults():
    out = []
    rec = read_gaitprint_csv(os.path.join(DATA, 'gaitprint', 'healthy_young.csv'))
    st = strides(rec.t, rec.angles)
    mean = st.samples.mean(axis=0)
    ph = np.arange(mean.shape[0]) / mean.shape[0]
    out.append(('GaitPrint (adult, IMU)', st.frequency, ph, mean[:, 0], mean[:, 2]))
    try:
        t, hip, knee = winter()
        # One stride between heel contacts at frames 29 and 97 (PROVENANCE.md); cut at the
        # hip maximum by rotating the periodic fit.
        seg = slice(28, 96)
        tt = t[seg] - t[28]
        period = t[96] - t[28]
        ph_w = tt / period
        s = peak_phase(fit_curve(ph_w, hip[seg], HARMONICS))
        out.append(('Winter (adult, markers)', 1.0 / period, (ph_w - s) % 1.0, hip[seg],
                    knee[seg]))
    except (OSError, KeyError, ValueError) as e:
        print(f'Winter skipped: {e}', file=sys.stderr)
    rows = []
    pop = population()
    for name, f, ph, hip, knee in out:
        coef = pop.coefficients(f)
        # Shapes: each curve against the default after removing the mean difference.
        dh = curve(coef[0], ph) - hip
        dk = curve(coef[2], ph) - knee
        rows.append({'name': name, 'frequency': f, 'hip_rms': float(np.std(dh)),
                     'knee_rms': float(np.std(dk)), 'hip_offset': float(np.mean(dh)),
                     'knee_offset': float(np.mean(dk))})
    return rows


def speeds():
    pop = population()
    out = []
    for f in (0.6, 0.9, 1.1, 1.3):
        c = pop.coefficients(f)[2]
        out.append((f, float(np.radians(np.abs(curve_rate(c, PH)).max() * f))))
    return out


def plot(loo, path):
    from cocpg_ros.plots import _pyplot
    plt = _pyplot()
    fig, axes = plt.subplots(2, len(loo), figsize=(4.5 * len(loo), 7))
    for c, r in enumerate(loo):
        at, hip, knee, coef = r['curves']
        order = np.argsort(at)
        for row, (j, meas, name) in enumerate(((0, hip, 'hip'), (2, knee, 'knee'))):
            ax = axes[row, c]
            ax.plot(at[order], meas[order], 'k', lw=2, label=f'Schwartz {r["group"]} (left out)')
            ax.plot(PH, curve(coef[j], PH), 'tab:green',
                    label='default from the other groups')
            ax.set(title=f'{r["group"]}, {r["frequency"]:.2f} Hz: {name} (RMS '
                   f'{r[name + "_rms"]:.2f} deg)', xlabel='phase from the hip maximum',
                   ylabel='deg')
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--plot')
    args = ap.parse_args(argv)
    loo = leave_one_out()
    lo, hi = population().cadence_range
    print(f'Cadence range of the data: {lo:.3f} to {hi:.3f} Hz stride frequency '
          f'({120 * lo:.0f} to {120 * hi:.0f} steps/min) with a 0.9 m leg.\n')
    print('| left-out group | stride freq (Hz) | hip RMS | hip max | knee RMS | knee max | '
          'peak knee speed, default / group (deg/s) |')
    print('| --- | --- | --- | --- | --- | --- | --- |')
    for r in loo:
        rel = 100 * (r['knee_speed'] / r['knee_speed_norm'] - 1)
        print(f'| {r["group"]} | {r["frequency"]:.3f} | {r["hip_rms"]:.2f} | {r["hip_max"]:.2f} '
              f'| {r["knee_rms"]:.2f} | {r["knee_max"]:.2f} | {r["knee_speed"]:.0f} / '
              f'{r["knee_speed_norm"]:.0f} ({rel:+.1f} %) |')
    print('\n| adult recording | stride freq (Hz) | hip shape RMS | knee shape RMS | mean '
          'offset hip / knee (default - recording) |')
    print('| --- | --- | --- | --- | --- |')
    for r in adults():
        print(f'| {r["name"]} | {r["frequency"]:.3f} | {r["hip_rms"]:.2f} | '
              f'{r["knee_rms"]:.2f} | {r["hip_offset"]:+.1f} / {r["knee_offset"]:+.1f} |')
    print('\n| omega (Hz) | peak knee speed of the default (rad/s) |\n| --- | --- |')
    for f, v in speeds():
        print(f'| {f:g} | {v:.2f} |')
    if args.plot:
        plot(loo, args.plot)
    return 0


if __name__ == '__main__':
    sys.exit(main())
