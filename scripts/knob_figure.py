"""
Draw docs/img/knobs.png: what each knob does on the default (harmonic) output map.

    PYTHONPATH=. MPLBACKEND=Agg .venv/bin/python scripts/knob_figure.py [out.png]

One stride of the right hip or knee at omega 1 Hz, simulated as ``cocpg simulate`` does
(cocpg_core/knob_effects.py), at the defaults (the map's departure, grey) and with one knob
changed (colours).  docs/MODEL.md, "The knobs on each map", compares each effect with the
paper map's (scripts/knob_table.py).
"""

import os
import sys

from cocpg_core.knob_effects import changed
from cocpg_core.map_params import MapConfig
from cocpg_core.params import CocpgParams
from cocpg_core.simulate import simulate
import matplotlib.pyplot as plt

OMEGA = 1.0
RATE = 500.0
SETTLE = 3  # strides before the one drawn
PANELS = (
    ('d11: hip swing x d11_0 / d11', 0, [('d11 x2', {'d11': 2.0}), ('d11 x0.7', {'d11': 0.7})]),
    ("d22: knee swing as the paper map's", 2, [('d22 x1.5', {'d22': 1.5}),
                                               ('d22 x0.8', {'d22': 0.8})]),
    ('p1, p3: shifts (deg)', 0, [('p1 +5', {'p1': 5.0}), ('p1 -5', {'p1': -5.0})]),
    ('per-leg trims: right hip', 0, [('right_hip_gain 1.5', {'right_hip_gain': 1.5}),
                                     ('right_hip_offset +4', {'right_hip_offset': 4.0})]),
    ('b: time ratio (hip)', 0, [('b -35', {'b': -35.0}), ('b 0', {'b': 0.0}),
                                ('b 35', {'b': 35.0})]),
    ('b: the knee keeps its timing to its hip', 2,
     [('b -35', {'b': -35.0}), ('b 35', {'b': 35.0})]),
)


def _stride(params, cfg):
    sim = simulate(params, (SETTLE + 1) / OMEGA + 0.01, RATE, output_map=cfg)
    keep = (sim.t >= SETTLE / OMEGA) & (sim.t <= (SETTLE + 1) / OMEGA)
    return (sim.t[keep] - SETTLE / OMEGA) * OMEGA, sim.angles[keep]


def main(out):
    base = CocpgParams(omega=OMEGA)
    cfg = MapConfig().with_departure(base)
    phase, h0 = _stride(base, cfg)
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True)
    for ax, (title, joint, changes) in zip(axes.flat, PANELS):
        ax.plot(phase, h0[:, joint], color='0.6', lw=2.5, label='departure (defaults)')
        for (label, change), color in zip(changes, ('C0', 'C3', 'C2')):
            p = changed(base, change)
            _, h = _stride(p, cfg)
            ax.plot(phase, h[:, joint], color=color, lw=1.6, label=label)
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(('right hip', '', 'right knee')[joint] + ' (deg)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc='best')
    for ax in axes[-1]:
        ax.set_xlabel('gait phase (strides; 0 = right hip maximum)')
    fig.suptitle('The knobs on the default (harmonic) map at omega 1 Hz: one stride, each knob '
                 'changed from its default', fontsize=11)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f'wrote {out}')


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join('docs', 'img', 'knobs.png'))
