"""
Benchmark the core: one guarded RK4 step, and one simulated minute at 1 kHz.

What it measures, all in one run on the default ``CocpgParams``:

1. The CPython cost of one guarded RK4 step of the four-state model
   (``cocpg_core.integrate.make_rk4_step``), taken from a state on the locked cycle with the
   model-time step of 1 kHz, in a tight loop that feeds each result back in; and, as a
   baseline, one classic RK4 step written with numpy (``plain_rk4_step`` on ``model.field``).
   Reported as median and min of several repeats, in microseconds per step, and the ratio
   numpy / scalar.
2. The wall time of one simulated minute with the ``Generator`` the node uses (60000 ticks
   at 1 kHz), its error after 60 s against a tight DOP853 reference (rtol = atol = 1e-12),
   and the time scipy's DOP853 takes for the same minute at the loosest tolerance whose
   error is no larger than the generator's.  Also the generator's real-time CPU share at
   1 kHz (minute time / 60 s, in per cent of one core).
3. The target: one step <= 5 us (median), PASS or FAIL.

Run from the repository root::

    PYTHONPATH=. .venv/bin/python benchmarks/bench_core.py

It takes under a minute (about 20 s on two cores); progress goes to stderr, the results to
stdout as Markdown tables.  Timings are medians of repeats because shared machines are
noisy; the garbage collector is off while a loop is timed, as in ``timeit``.  The exit
status is 0 if the step target is met, 1 if not.
"""

import functools
import gc
import platform
import statistics
import sys
import time

import bench_common
from cocpg_core.cycle import locked_cycle, rhs
from cocpg_core.generator import Generator
from cocpg_core.integrate import make_rk4_step, plain_rk4_step
from cocpg_core.model import field
from cocpg_core.params import CocpgParams
import numpy as np
from scipy.integrate import solve_ivp

RATE_HZ = 1000.0           # stepping rate of the node (Hz)
STEP_LOOP = 200000         # scalar steps per timed repeat
NUMPY_LOOP = 20000         # numpy steps per timed repeat (each is about 10x slower)
STEP_REPEATS = 7           # repeats of each step loop
MINUTE_S = 60.0            # simulated time (s)
MINUTE_REPEATS = 5         # repeats of the generator minute
DOP_REPEATS = 3            # repeats of the timed DOP853 minute
REF_TOL = 1e-12            # rtol = atol of the DOP853 reference
DOP_TOLS = [10.0 ** -e for e in range(4, 13)]  # 1e-4 ... 1e-12, loosest first
TARGET_US = 5.0            # target cost of one step (us, median)


progress = bench_common.progress_printer('bench_core')


def timed(fn, repeats):
    """
    Call ``fn`` ``repeats`` times with the garbage collector off and time each call.

    Parameters
    ----------
    fn : callable
        Called with no argument; its return value is ignored.
    repeats : int
        Number of timed calls (one untimed warm-up call is made first).

    Returns
    -------
    list of float
        Wall time of each call in seconds (``time.perf_counter``).

    """
    fn()
    times = []
    enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
    finally:
        if enabled:
            gc.enable()
    return times


def bench_step(params):
    """
    Time one guarded scalar RK4 step and one numpy RK4 step from a state on the cycle.

    Parameters
    ----------
    params : CocpgParams
        Model parameters; the step is the model-time step of ``RATE_HZ``.

    Returns
    -------
    dict
        ``scalar`` and ``numpy``: lists of seconds per step, one per repeat; ``diff``: the
        largest difference between one scalar and one numpy step from the same state.

    """
    shape = params.shape
    cyc = locked_cycle(params)
    y0 = cyc.state_at(0.0)
    h = params.omega * cyc.period / RATE_HZ
    step = make_rk4_step(shape)
    fun = functools.partial(field, shape=shape)

    one_scalar = np.array(step(*y0, h)[:4])
    one_numpy = plain_rk4_step(fun, np.array(y0), h)
    diff = float(np.max(np.abs(one_scalar - one_numpy)))

    def scalar_loop():
        x1, x2, x3, x4 = y0
        for _ in range(STEP_LOOP):
            x1, x2, x3, x4, _taken = step(x1, x2, x3, x4, h)

    def numpy_loop():
        y = np.array(y0)
        for _ in range(NUMPY_LOOP):
            y = plain_rk4_step(fun, y, h)

    progress(f'scalar step: {STEP_REPEATS} x {STEP_LOOP} steps')
    scalar = [t / STEP_LOOP for t in timed(scalar_loop, STEP_REPEATS)]
    progress(f'numpy step: {STEP_REPEATS} x {NUMPY_LOOP} steps')
    numpy_ = [t / NUMPY_LOOP for t in timed(numpy_loop, STEP_REPEATS)]
    return {'scalar': scalar, 'numpy': numpy_, 'diff': diff}


def dop853(params, y0, tol):
    """
    Integrate one simulated minute with scipy's DOP853.

    Parameters
    ----------
    params : CocpgParams
        Model parameters, passed to ``cycle.rhs``.
    y0 : sequence of 4 float
        Initial state at t = 0.
    tol : float
        Used for both ``rtol`` and ``atol``.

    Returns
    -------
    scipy.integrate OdeResult
        The solution; ``sol.y[:, -1]`` is the state at ``MINUTE_S``.

    """
    sol = solve_ivp(rhs, (0.0, MINUTE_S), np.asarray(y0, dtype=float), method='DOP853',
                    args=(params,), rtol=tol, atol=tol)
    if not sol.success:
        raise RuntimeError(f'DOP853 at tol {tol:g} failed: {sol.message}')
    return sol


def bench_minute(params):
    """
    Time one simulated minute with the Generator and with DOP853 at matched accuracy.

    Parameters
    ----------
    params : CocpgParams
        Model parameters.

    Returns
    -------
    dict
        ``gen``: seconds per minute, one per repeat; ``gen_err``: max abs difference of the
        generator's final state from the reference; ``scan``: ``(tol, error, nfev)`` per
        tolerance tried; ``tol``, ``dop_err``, ``dop_nfev``: the chosen tolerance, its error
        and its function evaluations; ``dop``: seconds per DOP853 minute at ``tol``.

    """
    ticks = int(round(MINUTE_S * RATE_HZ))
    y0 = Generator(params, RATE_HZ).state

    def gen_minute():
        g = Generator(params, RATE_HZ)
        for _ in range(ticks):
            g.step()
        return g

    g = gen_minute()
    if g.faults or g.guard_events or g.substeps != 1:
        raise RuntimeError(f'unexpected generator run: faults={g.faults}, '
                           f'guard_events={g.guard_events}, substeps={g.substeps}')
    gen_final = np.array(g.state)

    progress(f'generator minute: {MINUTE_REPEATS} x {ticks} ticks')
    gen = timed(gen_minute, MINUTE_REPEATS)

    progress(f'DOP853 reference, rtol = atol = {REF_TOL:g}')
    t0 = time.perf_counter()
    ref_sol = dop853(params, y0, REF_TOL)
    ref_time = time.perf_counter() - t0
    ref = ref_sol.y[:, -1]
    gen_err = float(np.max(np.abs(gen_final - ref)))

    scan = []
    chosen = None
    for tol in DOP_TOLS:
        progress(f'DOP853 error scan, tol {tol:g}')
        sol = dop853(params, y0, tol)
        err = float(np.max(np.abs(sol.y[:, -1] - ref)))
        scan.append((tol, err, int(sol.nfev)))
        if chosen is None and err <= gen_err:
            chosen = (tol, err, int(sol.nfev))
    if chosen is None:  # cannot happen: the REF_TOL run is in the scan and has error 0
        raise RuntimeError('no DOP853 tolerance reached the generator error')
    tol, dop_err, dop_nfev = chosen

    progress(f'DOP853 minute at tol {tol:g}: {DOP_REPEATS} repeats')
    dop = timed(lambda: dop853(params, y0, tol), DOP_REPEATS)
    return {'gen': gen, 'gen_err': gen_err, 'ref_time': ref_time,
            'ref_nfev': int(ref_sol.nfev), 'scan': scan, 'tol': tol, 'dop_err': dop_err,
            'dop_nfev': dop_nfev, 'dop': dop}


def main():
    """
    Run both benchmarks and print the results as a table.

    Returns
    -------
    int
        0 if the median step meets ``TARGET_US``, else 1.

    """
    params = CocpgParams()
    progress('locked cycle calibration')
    locked_cycle(params)
    t_start = time.perf_counter()
    s = bench_step(params)
    m = bench_minute(params)
    total = time.perf_counter() - t_start

    us = 1e6
    sc_med, sc_min = statistics.median(s['scalar']) * us, min(s['scalar']) * us
    np_med, np_min = statistics.median(s['numpy']) * us, min(s['numpy']) * us
    gen_med, gen_min = statistics.median(m['gen']), min(m['gen'])
    dop_med, dop_min = statistics.median(m['dop']), min(m['dop'])
    share = 100.0 * gen_med / MINUTE_S
    ok = sc_med <= TARGET_US

    print(f'python {platform.python_version()}, numpy {np.__version__}, '
          f'scipy {sys.modules["scipy"].__version__}, {platform.machine()}')
    print()
    print('| Measurement | Median | Min | Repeats |')
    print('|---|---:|---:|---:|')
    print(f'| Guarded RK4 step, scalar CPython (us/step) | {sc_med:.2f} | {sc_min:.2f} '
          f'| {STEP_REPEATS} x {STEP_LOOP} |')
    print(f'| Classic RK4 step, numpy (us/step) | {np_med:.2f} | {np_min:.2f} '
          f'| {STEP_REPEATS} x {NUMPY_LOOP} |')
    print(f'| Generator, one simulated minute at 1 kHz (s) | {gen_med:.3f} | {gen_min:.3f} '
          f'| {MINUTE_REPEATS} |')
    print(f'| DOP853 at rtol = atol = {m["tol"]:.0e}, same minute (s) | {dop_med:.3f} '
          f'| {dop_min:.3f} | {DOP_REPEATS} |')
    print()
    print('| Ratio (medians) | Value |')
    print('|---|---:|')
    print(f'| numpy step / scalar step | {np_med / sc_med:.1f} |')
    print(f'| DOP853 minute / Generator minute | {dop_med / gen_med:.2f} |')
    print(f'| Generator CPU share in real time at 1 kHz (% of one core) | {share:.2f} % |')
    print()
    print('| Accuracy after 60 s vs DOP853 at 1e-12 | Max abs error | rhs evaluations |')
    print('|---|---:|---:|')
    print(f'| Generator (guarded RK4, 60000 steps) | {m["gen_err"]:.2e} '
          f'| {4 * int(MINUTE_S * RATE_HZ)} |')
    for tol, err, nfev in m['scan']:
        mark = ' (chosen)' if tol == m['tol'] else ''
        print(f'| DOP853 rtol = atol = {tol:.0e}{mark} | {err:.2e} | {nfev} |')
    print()
    print(f'Scalar and numpy step agree to {s["diff"]:.1e} from the same state.  '
          f'DOP853 reference took {m["ref_time"]:.2f} s ({m["ref_nfev"]} rhs evaluations).')
    print(f'Target: one step <= {TARGET_US:g} us (median): {sc_med:.2f} us -> '
          f'{"PASS" if ok else "FAIL"}')
    progress(f'done in {total:.0f} s')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
