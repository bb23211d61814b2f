"""
How many harmonics the harmonic map needs: held-out error against K (docs/MODEL.md).

1. GaitPrint (Wiles et al. 2023): the strides cut at the right hip's maxima; the mean of the
   even strides fitted with K harmonics per joint, the per-stride RMS (median) on the odd
   strides (held out) and on the even ones (in-sample).
2. Schwartz et al. 2008: the population default with one inner speed group left out, at its
   cadence, against that group (knee and hip RMS), for each K.

Run from the repository root (a few seconds)::

    PYTHONPATH=. .venv/bin/python benchmarks/bench_harmonics.py

Markdown on stdout.
"""

import os
import sys

from cocpg_core.compare import strides
from cocpg_core.normative import build_groups, PopulationDefault, read_schwartz
from cocpg_core.output_map import curve, fit_curve, peak_phase
from cocpg_ros.gait_io import read_gaitprint_csv
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.environ.get('COCPG_GAIT_DATA', os.path.join(os.path.dirname(os.path.dirname(ROOT)),
                                                      'shared', 'gait-data'))
KS = (1, 2, 3, 4, 5, 6, 7, 8, 10)


def gaitprint_rows():
    rec = read_gaitprint_csv(os.path.join(DATA, 'gaitprint', 'healthy_young.csv'))
    s = strides(rec.t, rec.angles).samples
    ph = np.arange(s.shape[1]) / s.shape[1]
    out = {}
    for k in KS:
        held, ins = [], []
        for j in range(4):
            m = curve(fit_curve(ph, s[0::2, :, j].mean(axis=0), k), ph)
            held.append(np.median(np.sqrt(np.mean((s[1::2, :, j] - m) ** 2, axis=1))))
            ins.append(np.median(np.sqrt(np.mean((s[0::2, :, j] - m) ** 2, axis=1))))
        out[k] = (held, ins)
    return out


def schwartz_rows():
    d = os.path.join(DATA, 'schwartz2008')
    data = read_schwartz(os.path.join(d, 'schwartz2008_sagittal_angles_by_speed.csv'),
                         os.path.join(d, 'schwartz2008_cycle_events_and_speed_groups.csv'))
    out = {}
    for k in KS:
        groups = build_groups(data, k)
        worst_h = worst_k = 0.0
        for g in groups[1:-1]:
            coef = PopulationDefault(groups, leave_out=g.name).coefficients(g.frequency)
            f, ph, hip, knee = data[g.name]
            at = (ph - peak_phase(fit_curve(ph, hip, k))) % 1.0
            worst_h = max(worst_h, float(np.sqrt(np.mean((curve(coef[0], at) - hip) ** 2))))
            worst_k = max(worst_k, float(np.sqrt(np.mean((curve(coef[2], at) - knee) ** 2))))
        out[k] = (worst_h, worst_k)
    return out


def main():
    gp, sw = gaitprint_rows(), schwartz_rows()
    print('| K | GaitPrint held-out RMS R hip / L hip / R knee / L knee | in-sample | '
          'Schwartz left-out groups, worst hip / knee RMS |')
    print('| --- | --- | --- | --- |')
    for k in KS:
        held, ins = gp[k]
        print(f'| {k} | ' + ' / '.join(f'{v:.2f}' for v in held) + ' | '
              + ' / '.join(f'{v:.2f}' for v in ins) + f' | {sw[k][0]:.2f} / {sw[k][1]:.2f} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
