"""
Print the knobs' table of docs/MODEL.md: each change's effect on both output maps.

    python scripts/knob_table.py [--omega 1.0]

Each row is one change of a parameter from its default (cocpg_core/knob_effects.py: swing
as a ratio, mean as a shift in deg, flexion share as a shift), simulated as
``cocpg simulate`` does.
"""

import argparse

from cocpg_core.knob_effects import changed, CHANGES, effect, measure
from cocpg_core.map_params import MapConfig
from cocpg_core.params import CocpgParams


def table(omega: float):
    """Return rows ``(label, harmonic effect, paper effect, quantity)``."""
    base = CocpgParams(omega=omega)
    # The coefficients hold at the defaults: the departure, from which each change acts.
    maps = {'harmonic': MapConfig().with_departure(base), 'paper': None}
    ref = {k: measure(base, m) for k, m in maps.items()}
    rows = []
    for label, changes, joint, quantity in CHANGES:
        p = changed(base, changes)
        eff = [effect(ref[k], measure(p, m), joint, quantity) for k, m in maps.items()]
        rows.append((label, eff[0], eff[1], quantity))
    return rows


def _fmt(v, quantity):
    if quantity == 'swing':
        return f'x{v:.2f}'
    if quantity == 'mean':
        return f'{v:+.2f} deg'
    return f'{v:+.3f}'


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--omega', type=float, default=1.0)
    args = ap.parse_args()
    print(f'| change (omega {args.omega:g} Hz) | default map (harmonic) | paper map |')
    print('| --- | --- | --- |')
    for label, h, p, q in table(args.omega):
        print(f'| {label} | {_fmt(h, q)} | {_fmt(p, q)} |')


if __name__ == '__main__':
    main()
