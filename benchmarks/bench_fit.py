"""
Benchmark ``cocpg fit``: its wall time, and the cost of one model evaluation inside it.

On the 50 s GaitPrint recording; the evaluation batched (vectorised over candidates) and one
at a time.

What it measures:

1. The wall time of :func:`cocpg_core.fit.fit_cocpg` on bags/gaitprint_healthy_young
   (10,000 samples, 50 s, 42 strides), median of ``FIT_REPEATS`` runs, and the number of
   candidate shapes it evaluates.  Target: well under a minute.
2. The cost of one candidate's locked cycle (the model evaluation the fit repeats):
   a. batched: :func:`cocpg_core.batch.locked_cycles` on the fit's coarse grid (208 shapes)
      at once, per candidate;
   b. the same vectorised code called with one candidate at a time;
   c. the scalar calibration the node uses (:func:`cocpg_core.cycle.compute_locked_cycle`),
      one at a time.
   b and c on ``SAMPLE`` shapes of the grid, in the same run; ratios b / a and c / a.

Run from the repository root::

    PYTHONPATH=. .venv/bin/python benchmarks/bench_fit.py

About two minutes; progress on stderr, Markdown on stdout.  Medians of repeats, because the
machine (2 shared cores) is noisy.
"""

import statistics
import sys
import time

from cocpg_core.batch import locked_cycles
from cocpg_core.cycle import compute_locked_cycle
from cocpg_core.fit import _grid, COCPG_GRID, fit_cocpg
from cocpg_core.params import SPECS
from cocpg_ros.gait_io import read_bag
import numpy as np

BAG = 'bags/gaitprint_healthy_young'
FIT_REPEATS = 3
BATCH_REPEATS = 3
SAMPLE = 12  # shapes timed one at a time


def progress(msg):
    """Print a progress line to stderr."""
    print(f'[bench_fit] {msg}', file=sys.stderr, flush=True)


def main():
    """Run the measurements and print the tables."""
    rec = read_bag(BAG)
    progress(f'{BAG}: {len(rec.t)} samples over {rec.t[-1]:.1f} s')
    fits, evals = [], 0
    for i in range(FIT_REPEATS):
        t0 = time.perf_counter()
        res = fit_cocpg(rec.t, rec.angles)
        fits.append(time.perf_counter() - t0)
        evals = res.evaluations
        progress(f'fit {i + 1} of {FIT_REPEATS}: {fits[-1]:.2f} s, {evals} candidates, '
                 f'hip RMS {res.map.rms[0]:.2f} / {res.map.rms[1]:.2f} deg')
    shapes = np.array([[c['a'], c['b'], c['c'], SPECS['gamma'].default, c['sigma'], c['k']]
                       for c in _grid(COCPG_GRID)])
    batch = []
    for i in range(BATCH_REPEATS):
        t0 = time.perf_counter()
        locked_cycles(shapes)
        batch.append((time.perf_counter() - t0) / len(shapes))
        progress(f'batched {len(shapes)} shapes, repeat {i + 1}: {1e3 * batch[-1]:.2f} ms each')
    pick = shapes[np.linspace(0, len(shapes) - 1, SAMPLE).astype(int)]
    single, scalar = [], []
    for i, s in enumerate(pick):
        t0 = time.perf_counter()
        locked_cycles(s[None, :])
        single.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        compute_locked_cycle(tuple(s))
        scalar.append(time.perf_counter() - t0)
        progress(f'one at a time, shape {i + 1} of {SAMPLE}: vectorised code '
                 f'{1e3 * single[-1]:.0f} ms, scalar calibration {1e3 * scalar[-1]:.0f} ms')
    fit_s = statistics.median(fits)
    per = statistics.median(batch)
    one = statistics.median(single)
    sca = statistics.median(scalar)
    print('## cocpg fit on the 50 s GaitPrint recording\n')
    print('| measurement | median | runs |')
    print('| --- | --- | --- |')
    print(f'| fit wall time | {fit_s:.2f} s (min {min(fits):.2f}, max {max(fits):.2f}) | '
          f'{FIT_REPEATS} |')
    print(f'| candidate shapes evaluated per fit | {evals} | |')
    print(f'| fit time per candidate (all included) | {1e3 * fit_s / evals:.1f} ms | |')
    print('\n## One model evaluation (a locked cycle) inside the fit\n')
    print('| how | per candidate | ratio against batched |')
    print('| --- | --- | --- |')
    print(f'| batched, {len(shapes)} at once | {1e3 * per:.2f} ms | 1 |')
    print(f'| same code, one at a time ({SAMPLE} shapes) | {1e3 * one:.0f} ms | '
          f'{one / per:.0f} |')
    print(f'| scalar calibration of the node, one at a time ({SAMPLE} shapes) | '
          f'{1e3 * sca:.0f} ms | {sca / per:.0f} |')
    print(f'\nTarget "well under a minute": {"PASS" if fit_s < 30.0 else "FAIL"} '
          f'({fit_s:.1f} s)')


if __name__ == '__main__':
    main()
