"""
How late this machine wakes a thread sleeping to 1 ms deadlines, and what a wake-up costs.

The floor under the node's tick lateness and CPU (docs/BENCHMARKS.md).  The node's
sample thread sleeps with ``clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME)`` to each
sample's stamp, timer slack 1 ns (cocpg_ros/fixed_rate.py).  This does the same with
nothing else to do, in Python through ctypes (as the node) and, where a C compiler is found
(``cc``), in C, and prints the lateness percentiles (us) and the CPU a second of wake-ups
costs (% of one core).  Repeats alternate the two.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_wakeup.py --seconds 10 --repeats 3
"""

import argparse
import ctypes
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

PR_SET_TIMERSLACK = 29
CLOCK_REALTIME, TIMER_ABSTIME = 0, 1

C_SOURCE = r"""
#include <stdio.h>
#include <stdlib.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <time.h>
static int cmp(const void *a, const void *b) {
    long x = *(const long *)a, y = *(const long *)b; return (x > y) - (x < y); }
int main(int argc, char **argv) {
    int n = atoi(argv[1]); long *lat = malloc(n * sizeof(long));
    struct timespec t, now; struct rusage ru; struct timespec w0, w1;
    prctl(29, 1, 0, 0, 0);
    clock_gettime(CLOCK_REALTIME, &t); clock_gettime(CLOCK_MONOTONIC, &w0);
    for (int i = 0; i < n; i++) {
        t.tv_nsec += 1000000; if (t.tv_nsec >= 1000000000) { t.tv_nsec -= 1000000000; t.tv_sec++; }
        clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &t, NULL);
        clock_gettime(CLOCK_REALTIME, &now);
        lat[i] = (now.tv_sec - t.tv_sec) * 1000000000L + (now.tv_nsec - t.tv_nsec); }
    clock_gettime(CLOCK_MONOTONIC, &w1); getrusage(RUSAGE_SELF, &ru);
    double cpu = ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 + ru.ru_stime.tv_sec
        + ru.ru_stime.tv_usec * 1e-6;
    double wall = (w1.tv_sec - w0.tv_sec) + (w1.tv_nsec - w0.tv_nsec) * 1e-9;
    qsort(lat, n, sizeof(long), cmp);
    printf("%ld %ld %ld %ld %.3f\n", lat[n / 2], lat[n * 9 / 10], lat[n * 99 / 100],
           lat[n * 999 / 1000], 100.0 * cpu / wall);
    return 0; }
"""


class _Timespec(ctypes.Structure):
    _fields_ = [('tv_sec', ctypes.c_long), ('tv_nsec', ctypes.c_long)]


def python_run(n: int):
    """Return (p50, p90, p99, p99.9 lateness in ns, CPU %) of n wake-ups from Python."""
    libc = ctypes.CDLL('libc.so.6', use_errno=True)
    libc.prctl(PR_SET_TIMERSLACK, 1, 0, 0, 0)
    req = _Timespec()
    lat = [0] * n
    t = time.clock_gettime_ns(time.CLOCK_REALTIME)
    c0, w0 = time.process_time(), time.monotonic()
    for i in range(n):
        t += 1_000_000
        req.tv_sec, req.tv_nsec = divmod(t, 1_000_000_000)
        libc.clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, ctypes.byref(req), None)
        lat[i] = time.time_ns() - t
    cpu = 100.0 * (time.process_time() - c0) / (time.monotonic() - w0)
    lat.sort()
    return lat[n // 2], lat[n * 9 // 10], lat[n * 99 // 100], lat[n * 999 // 1000], cpu


def c_binary(folder: str):
    """Compile the C loop into ``folder``; return its path, or None without a compiler."""
    cc = shutil.which('cc') or shutil.which('gcc')
    if cc is None:
        return None
    src, exe = os.path.join(folder, 'wake.c'), os.path.join(folder, 'wake')
    with open(src, 'w', encoding='utf-8') as f:
        f.write(C_SOURCE)
    subprocess.run([cc, '-O2', '-o', exe, src], check=True)
    return exe


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--seconds', type=float, default=10.0, help='of wake-ups per run (1 kHz)')
    ap.add_argument('--repeats', type=int, default=3)
    a = ap.parse_args()
    n = int(a.seconds * 1000)
    rows = {'python (ctypes, as the node)': [], 'C': []}
    with tempfile.TemporaryDirectory() as tmp:
        exe = c_binary(tmp)
        if exe is None:
            del rows['C']
            print('[bench_wakeup] no C compiler (cc): Python only', file=sys.stderr)
        for r in range(a.repeats):
            for kind in rows:
                print(f'[bench_wakeup] {kind}: run {r + 1} of {a.repeats} ({a.seconds:g} s, '
                      f'load {os.getloadavg()[0]:.2f})', file=sys.stderr, flush=True)
                if kind == 'C':
                    out = subprocess.run([exe, str(n)], check=True, capture_output=True,
                                         text=True).stdout.split()
                    got = [int(x) for x in out[:4]] + [float(out[4])]
                else:
                    got = list(python_run(n))
                rows[kind].append(got)
    print('| loop | runs | lateness p50 / p90 / p99 / p99.9 (us), median of runs | '
          'p99 per run (us) | CPU % of one core, median |')
    print('| --- | --- | --- | --- | --- |')
    for kind, runs in rows.items():
        med = [statistics.median(r[k] for r in runs) for k in range(5)]
        p99s = ', '.join(f'{r[2] / 1000:.0f}' for r in runs)
        print(f'| {kind} | {len(runs)} | {med[0] / 1000:.0f} / {med[1] / 1000:.0f} / '
              f'{med[2] / 1000:.0f} / {med[3] / 1000:.0f} | {p99s} | {med[4]:.1f} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
