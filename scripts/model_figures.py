"""
Print the measured figures quoted in docs/MODEL.md.

Run from the repository root::

    PYTHONPATH=. .venv/bin/python scripts/model_figures.py

About two minutes; progress goes to stderr, the markdown tables to stdout.
"""

import sys

from cocpg_core import analysis
from cocpg_core.cycle import locked_cycle, point_on_cycle
from cocpg_core.integrate import make_rk4_step
from cocpg_core.model import cardioid, oscillator_field
from cocpg_core.params import CocpgParams
from cocpg_core.simulate import simulate
import numpy as np
from scipy.integrate import solve_ivp

DEFAULT = CocpgParams()
PAPER = (5.0, 200.0, -4.0)  # a, b, c of Figure 2 and Section 3.1


def progress(msg):
    """Print a progress line on stderr."""
    print(msg, file=sys.stderr, flush=True)


def single_oscillator():
    """Section 3.1 oscillator (Eq. 18, k = 1): cycle size, period, return times vs gamma."""
    a, b, c = PAPER
    progress('single oscillator of Section 3.1 ...')
    fun = lambda t, y: oscillator_field(y[0], y[1], a, b, c, 0.02)  # noqa: E731
    y0 = point_on_cycle(a, b, c)
    sol = solve_ivp(fun, (0.0, 0.2), y0, method='DOP853', rtol=1e-10, atol=1e-10,
                    dense_output=True)
    t = np.linspace(0.1, 0.2, 200001)
    y = sol.sol(t)
    up = analysis.upward_crossings(t, y[0])
    print('## Single oscillator, a = 5, b = 200, c = -4, gamma = 0.02 (Eq. 18)\n')
    print(f'- cycle: x1 in [{y[0].min():.2f}, {y[0].max():.2f}], x2 in [{y[1].min():.2f}, '
          f'{y[1].max():.2f}]; period {1e3 * np.mean(np.diff(up)):.2f} ms (model time)')
    print('\n| gamma | return from (30, 0), guarded RK4 (ms) | DOP853 (ms) | paper (ms) |')
    print('| --- | --- | --- | --- |')
    for gamma, paper in ((0.005, 15), (0.02, 5), (0.05, 2)):
        step = make_rk4_step((a, b, c, gamma, 0.0, 1.0))
        st, tau = (30.0, 0.0, 30.0, 0.0), 0.0
        while _dist(st[0], st[1]) > 0.01 * 5.25:
            *st, taken = step(*st, 1e-5)
            tau += taken
        f = lambda t, y: oscillator_field(y[0], y[1], a, b, c, gamma)  # noqa: E731,B023
        s = solve_ivp(f, (0.0, 0.05), (30.0, 0.0), method='DOP853', rtol=1e-10, atol=1e-10,
                      dense_output=True)
        tt = np.linspace(0.0, 0.05, 50001)
        d = _dist(*s.sol(tt))
        ref = tt[np.nonzero(d > 0.01 * 5.25)[0][-1] + 1]
        print(f'| {gamma} | {1e3 * tau:.2f} | {1e3 * ref:.2f} | {paper} |')
    print('\n"Returned": distance to F = 0 (|F| / |grad F|) below 1 % of the cycle width.\n')


def _dist(x1, x2):
    f, fx1, fx2 = cardioid(x1, x2, *PAPER)
    return np.abs(f) / np.hypot(fx1, fx2)


def time_ratio_against_b():
    """Hip extension share of the coupled generator against b."""
    print('## Time ratio against b (coupled generator, other parameters at their defaults)\n')
    print('| b | hip extension share | flexion share | period in model time |')
    print('| --- | --- | --- | --- |')
    for b in (-200, -100, -35, -20, -10, -5, 0, 5, 10, 15, 20, 35, 100, 200):
        progress(f'time ratio at b = {b} ...')
        p = DEFAULT.replace(b=float(b))
        sim = simulate(p, 10.0 / p.omega, 1000.0)
        keep = sim.t >= 2.0 / p.omega
        tr = analysis.time_ratio(sim.t[keep], sim.angles[keep, 0])
        print(f'| {b} | {100 * tr.extension:.1f} % | {100 * tr.flexion:.1f} % | '
              f'{locked_cycle(p).period:.4f} |')
    print()


def frequency_accuracy():
    """Stride frequency against omega at the node's rate limits."""
    print('## Stride frequency against omega\n')
    print('| omega (Hz) | rate (Hz) | measured (Hz) | error |')
    print('| --- | --- | --- | --- |')
    for omega in (0.3, 0.9, 3.0):
        for rate in (100.0, 1000.0, 2000.0):
            progress(f'frequency at omega {omega}, rate {rate} ...')
            p = DEFAULT.replace(omega=omega)
            sim = simulate(p, 12.0 / omega, rate)
            f = analysis.stride_frequency(sim.t, sim.angles[:, 0])
            print(f'| {omega} | {rate:g} | {f:.5f} | {100 * (f / omega - 1):+.3f} % |')
    print()


def lock_and_initial_conditions():
    """Strides to anti-phase lock from random states; the paper's initial conditions."""
    rng = np.random.default_rng(11)
    strides = []
    for i, y0 in enumerate(rng.uniform(-3.0, 3.0, size=(50, 4))):
        if i % 10 == 0:
            progress(f'anti-phase lock, start {i + 1} of 50 ...')
        sim = simulate(DEFAULT, 25.0 / DEFAULT.omega, 1000.0, initial_state=y0)
        lags = analysis.phase_differences(sim.t, sim.angles[:, 0], sim.angles[:, 1])
        late = np.nonzero(np.abs(lags - 0.5) > 0.01)[0]
        strides.append(int(late[-1] + 1) if len(late) else 0)
    s = np.array(strides)
    print('## Anti-phase lock (defaults)\n')
    print(f'- from 50 random states in [-3, 3]^4: strides until the left/right lag stays '
          f'within 0.50 +- 0.01: median {np.median(s):.0f}, 90th percentile '
          f'{np.percentile(s, 90):.0f}, max {s.max()}\n')
    print("## The paper's initial conditions, literally in model coordinates (right "
          'oscillator; left on the cycle)\n')
    print('| initial (x1, x2) | guard events | max lag error after 15 s | finite |')
    print('| --- | --- | --- | --- |')
    cyc = locked_cycle(DEFAULT)
    for ic in ((-14.0, 152.0), (10.0, 90.0), (19.0, -120.0), (30.0, 0.0)):
        progress(f'initial condition {ic} ...')
        sim = simulate(DEFAULT, 20.0, 1000.0, initial_state=ic + cyc.state_at(0.5)[2:])
        tail = sim.t >= 15.0
        lags = analysis.phase_differences(sim.t[tail], sim.angles[tail, 0],
                                          sim.angles[tail, 1])
        print(f'| {ic} | {sim.guard_events} | {np.abs(lags - 0.5).max():.4f} | '
              f'{bool(np.all(np.isfinite(sim.states)))} |')
    print()


def main():
    """Print every table."""
    single_oscillator()
    time_ratio_against_b()
    frequency_accuracy()
    lock_and_initial_conditions()


if __name__ == '__main__':
    main()
