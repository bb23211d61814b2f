"""
Benchmark ``cocpg simulate`` end to end against a naive pure-Python RK4 of the model.

- **candidate**: ``cocpg_ros.cli.main(['simulate', '--duration', D, '-o', OUT.csv])`` in this
  process (parameters, the node's guarded fixed-step RK4, the output map, the CSV), timed
  with ``time.perf_counter`` from the call to its return, per sample written;
- **baseline**: a plain RK4 of the four-state COCPG (Eqs. 17-19, 27; ``cocpg_core.model``'s
  field written out again here in floats and lists, no numpy, no guard, no output), at the
  same model step (``h = omega * T_cycle / rate``) and the same number of samples, per step.

The two alternate, ``--repeats`` times each (the order flips every repeat); the figure is the
ratio of the medians.  Target: ratio <= 1.2.  Exit status 0 if met.

Run from the repository root (about 30 s at the defaults)::

    PYTHONPATH=. .venv/bin/python benchmarks/bench_simulate.py [--duration 60] [--repeats 5]
"""

import argparse
import contextlib
import gc
import io
import os
import platform
import sys
import tempfile
import time

TARGET_RATIO = 1.2


def naive_field(x, a, b, c, gamma, sigma, k):
    """Return dx/dtau of the four-state model as a list (written plainly)."""
    out = []
    for i in (0, 2):
        u, v = x[i], x[i + 1]
        r2 = u * u + v * v
        f = (u + a) ** 2 + v * v + b * v + c * r2 * r2
        fu = 2 * (u + a) + 4 * c * u * r2
        fv = 2 * v + b + 4 * c * v * r2
        out.append(-k * fv - k * k * gamma * f * fu)
        out.append(k * fu - k * k * gamma * f * fv)
    s_r = sigma * (x[2] + x[3])
    s_l = sigma * (x[0] + x[1])
    out[0] += s_r * x[1] * x[1]
    out[1] -= s_r * x[0] * x[1]
    out[2] += s_l * x[3] * x[3]
    out[3] -= s_l * x[2] * x[3]
    return out


def naive_rk4(x, h, shape, n):
    """Take ``n`` classic RK4 steps of ``h`` from ``x``; return the states as a list."""
    states = [list(x)]
    for _ in range(n - 1):
        k1 = naive_field(x, *shape)
        k2 = naive_field([x[i] + 0.5 * h * k1[i] for i in range(4)], *shape)
        k3 = naive_field([x[i] + 0.5 * h * k2[i] for i in range(4)], *shape)
        k4 = naive_field([x[i] + h * k3[i] for i in range(4)], *shape)
        x = [x[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(4)]
        states.append(x)
    return states


def main(argv=None):
    """Run the benchmark; print a Markdown table; exit 0 if the target is met."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0, help='simulated seconds')
    parser.add_argument('--rate', type=float, default=1000.0)
    parser.add_argument('--repeats', type=int, default=5)
    a = parser.parse_args(argv)
    from cocpg_core.generator import Generator
    from cocpg_core.params import CocpgParams
    from cocpg_ros import cli
    params = CocpgParams()
    gen = Generator(params, a.rate)
    h, x0, shape = gen.h * gen.substeps, list(gen.state), params.shape
    n = int(round(a.duration * a.rate)) + 1
    tmp = tempfile.mkdtemp(prefix='bench_simulate_')
    load0 = os.getloadavg()
    times = {'candidate': [], 'baseline': []}
    print(f'bench_simulate: {a.repeats} x {n} samples; load {load0[0]:.2f}', file=sys.stderr)
    for r in range(a.repeats):
        for kind in (('baseline', 'candidate') if r % 2 == 0 else ('candidate', 'baseline')):
            out = os.path.join(tmp, f'sim_{r}.csv')
            gc.collect()
            t0 = time.perf_counter()
            if kind == 'baseline':
                naive_rk4(x0, h, shape, n)
            else:
                with contextlib.redirect_stdout(io.StringIO()), \
                        contextlib.redirect_stderr(io.StringIO()):
                    rc = cli.main(['simulate', '--duration', str(a.duration), '--rate',
                                   str(a.rate), '-o', out])
                assert rc == 0
            times[kind].append((time.perf_counter() - t0) / n * 1e6)
            print(f'  {kind}: {times[kind][-1]:.2f} us/sample', file=sys.stderr)
    load1 = os.getloadavg()
    med = {k: sorted(v)[len(v) // 2] for k, v in times.items()}
    ratio = med['candidate'] / med['baseline']
    print(f'## bench_simulate, {time.strftime("%a %b %d %Y %H:%M UTC", time.gmtime())}\n')
    print(f'Python {platform.python_version()}; {n} samples ({a.duration:g} s at {a.rate:g} '
          f'Hz), {a.repeats} alternating repeats; load average {load0[0]:.2f} at the start, '
          f'{load1[0]:.2f} at the end.\n')
    print('| | us per sample, median | range |')
    print('|---|---:|---|')
    print(f'| naive pure-Python RK4 (baseline) | {med["baseline"]:.2f} | '
          f'{min(times["baseline"]):.2f}-{max(times["baseline"]):.2f} |')
    print(f'| `cocpg simulate` end to end (model, map, CSV) | {med["candidate"]:.2f} | '
          f'{min(times["candidate"]):.2f}-{max(times["candidate"]):.2f} |')
    ok = ratio <= TARGET_RATIO
    print(f'\nRatio simulate / naive RK4: {ratio:.2f} (target <= {TARGET_RATIO}: '
          f'{"met" if ok else "NOT met"})')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
