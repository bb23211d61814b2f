"""
Cost of one ``Reference.tick`` with the paper's and the harmonic output map (plain CPython).

At the defaults (1 kHz), after the start's blend: the paper's map, the harmonic map, the
harmonic map with omega steered every sample (the sync: the cadence-following coefficients
recomputed each tick), and the harmonic map with knobs away from its departure
(cocpg_core/knobs.py: swing factors, offsets and the warped phase).  Interleaved repeats of
``TICKS`` ticks; medians.  Run from the repository root::

    PYTHONPATH=. .venv/bin/python benchmarks/bench_map_cost.py

Quote the load average with the figures (the machine is shared).
"""

import os
import statistics
import sys
import time

from cocpg_core.map_params import MapConfig
from cocpg_core.params import CocpgParams
from cocpg_core.reference import Reference

TICKS = 3000
REPEATS = 9


def _ref(kind, steer, knobs=False):
    ref = Reference(CocpgParams(), 1000.0, output_map=MapConfig(kind=kind))
    for _ in range(1500):
        ref.tick()
    if knobs:  # away from the departure: factors, offsets and the warp of b
        ref.set_params(CocpgParams(d11=0.09, p1=8.0, left_knee_gain=1.2, b=0.0))
        for _ in range(1500):
            ref.tick()
    if steer:
        ref.steer_omega(1.0, 0.0, 0.3, 2.0, 2.0, 0.4)
    return ref


def main():
    cases = {'paper': _ref('paper', False), 'harmonic': _ref('harmonic', False),
             'harmonic, omega steered': _ref('harmonic', True),
             'harmonic, knobs moved (d11, p1, a gain, b)': _ref('harmonic', False, True)}
    times = {k: [] for k in cases}
    for _ in range(REPEATS):
        for name, ref in cases.items():
            t0 = time.perf_counter()
            for _ in range(TICKS):
                ref.tick()
            times[name].append((time.perf_counter() - t0) / TICKS * 1e6)
    load = os.getloadavg()
    print(f'| output map | us per tick (median of {REPEATS} x {TICKS}) |')
    print('| --- | --- |')
    for name, v in times.items():
        print(f'| {name} | {statistics.median(v):.1f} |')
    print(f'\nload average {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
