"""
The long run: generator, DAQ and recorder together at 1 kHz for 10 minutes.

``cocpg_node`` (``config/cocpg.yaml``), ``daq_node`` (the shipped GaitPrint bag) and
``cocpg record`` (``/cocpg/reference``, ``/cocpg/phase``, ``/daq/joint_states``) run as
three processes for ``--duration`` seconds (default 600).  This script samples their
resident memory (``VmRSS``) and CPU time every second, listens to ``/diagnostics`` for the
nodes' own rates and prints a progress line every ``--progress`` seconds.  Afterwards it
reads the recorder's bag (raw MCAP records, header stamps straight from the CDR bytes):

Figures are taken from the end of a warm-up on: ``min(60 s, duration / 4)`` after the first
message of both streams (the processes take seconds to start on a busy machine).

- **rate**: messages per second of receive time (the bag's log time), per stream;
- **loss**: header stamps expected on the 1 ms grid minus those in the bag;
- **drift of model time against the clock**: sample k of a stream stands for
  ``t0 + k / rate`` (its stamp), so model time is the stamp; its offset from the receive
  clock (log time - stamp), per 10 s, must not grow; and the stamp span must equal the
  receive-time span over the run.  The phase (``/cocpg/phase``, unwrapped) must advance at
  omega strides per second of stamps;
- **memory**: RSS growth from the end of the warm-up to the end, and its slope (least
  squares), per process.

It writes a PNG of rate, offset and RSS over time and prints the figures as tables.  Exit
status 0 only if: loss <= 0.1 % per stream, the stamp span within 10 ms of the receive span
and the offset slope within 100 us per minute, and no process grew by more than 5 MB after
the warm-up.  The machine's noise (two shared cores) moves the figures; repeat it.

Command (docs/BENCHMARKS.md)::

    export ROS_DOMAIN_ID=63 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    PYTHONPATH=. .venv/bin/python benchmarks/bench_long_run.py --out out/long_run
"""

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import threading
import time

import bench_common
from bench_common import child_env, cpu_seconds, tail
import numpy as np

ROOT = bench_common.ROOT
TOPICS = ('/cocpg/reference', '/cocpg/phase', '/daq/joint_states')
STAMPED = ('/cocpg/reference', '/daq/joint_states')
TARGET_LOSS = 0.001
TARGET_SPAN_MS = 10.0
TARGET_SLOPE_US_MIN = 100.0
TARGET_RSS_MB = 5.0


def say(msg):
    print(msg, file=sys.stderr, flush=True)


def rss_kb(pid):
    """Return the resident set size of ``pid`` in kB (NaN if it is gone)."""
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith('VmRSS:'):
                    return float(line.split()[1])
    except OSError:
        pass
    return float('nan')


class Diagnostics:
    """Listen to /diagnostics in a thread; keep the latest values per status name."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node('long_run_monitor')
        self.latest = {}
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._cb, 50)
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _cb(self, msg):
        for st in msg.status:
            self.latest[st.name.split(':')[0]] = (st.level, st.message,
                                                  {kv.key: kv.value for kv in st.values})

    def _spin(self):
        while self._running and self.rclpy.ok():
            self.rclpy.spin_once(self.node, timeout_sec=0.1)

    def close(self):
        self._running = False
        self._thread.join(timeout=2.0)
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def start(cmd, log_path):
    log = open(log_path, 'w')
    return subprocess.Popen(cmd, cwd=ROOT, env=child_env(), stdout=log,
                            stderr=subprocess.STDOUT), log


def read_bag(bag):
    """Return per topic the arrays (log time ns, stamp ns or data) from the bag's records."""
    from mcap.reader import make_reader
    path = os.path.join(bag, next(f for f in os.listdir(bag) if f.endswith('.mcap')))
    out = {t: ([], []) for t in TOPICS}
    with open(path, 'rb') as f:
        reader = make_reader(f)
        channels = {c.id: c.topic for c in reader.get_summary().channels.values()}
        for _, channel, message in reader.iter_messages():
            topic = channels.get(channel.id, channel.topic)
            if topic not in out:
                continue
            raw = message.data
            log, val = out[topic]
            log.append(message.log_time)
            if topic in STAMPED:  # CDR: 4-byte header, then int32 sec, uint32 nanosec
                sec = int.from_bytes(raw[4:8], 'little', signed=True)
                val.append(sec * 1_000_000_000 + int.from_bytes(raw[8:12], 'little'))
            else:  # std_msgs/Float64: the double right after the header
                val.append(np.frombuffer(raw[4:12], '<f8')[0])
    return {t: (np.array(a, dtype=np.int64),
                np.array(b, dtype=np.int64 if t in STAMPED else float))
            for t, (a, b) in out.items()}


def stream_figures(log_ns, stamps, rate_hz, t_start_ns):
    """Rate, loss and drift figures of one stamped stream."""
    period = 1_000_000_000 // rate_hz
    order = np.argsort(stamps, kind='stable')
    s = stamps[order]
    unique = np.unique(s)
    steps = np.diff(unique)
    anchors = int(np.count_nonzero(steps % period))
    expected = int(np.sum(np.where(steps % period, 1, steps // period))) + 1
    offset_us = (log_ns - stamps) / 1e3
    t_rel = (log_ns - t_start_ns) * 1e-9
    per_s = np.bincount(np.floor(t_rel).astype(int))[1:-1]  # whole seconds only
    bins10 = np.floor(t_rel / 10.0).astype(int)
    med10 = np.array([np.median(offset_us[bins10 == b]) for b in np.unique(bins10)])
    t10 = np.array([10.0 * b + 5.0 for b in np.unique(bins10)])
    slope = float(np.polyfit(t_rel, offset_us, 1)[0] * 60.0) if len(t_rel) > 10 else np.nan
    span_stamp = (unique[-1] - unique[0]) * 1e-9
    span_log = (log_ns.max() - log_ns.min()) * 1e-9
    return {
        'received': int(len(stamps)), 'unique': int(len(unique)), 'expected': expected,
        'lost': expected - int(len(unique)), 'reanchors': anchors,
        'rate_median': float(np.median(per_s)) if len(per_s) else np.nan,
        'rate_min': float(per_s.min()) if len(per_s) else np.nan,
        'rate_max': float(per_s.max()) if len(per_s) else np.nan,
        'offset_p50_us': float(np.median(offset_us)),
        'offset_p99_us': float(np.percentile(offset_us, 99)),
        'offset_first10_us': float(med10[0]), 'offset_last10_us': float(med10[-1]),
        'offset_slope_us_per_min': slope,
        'span_diff_ms': (span_log - span_stamp) * 1e3, 'span_s': span_stamp,
        '_per_s': per_s, '_t10': t10, '_med10': med10,
    }


def phase_figures(log_ns, phase, rate_hz, omega):
    """How the unwrapped phase advances per model second (sample index / rate)."""
    turns = np.unwrap(2.0 * np.pi * phase) / (2.0 * np.pi)
    model_t = np.arange(len(turns)) / rate_hz
    fit = np.polyfit(model_t, turns, 1)
    resid = turns - np.polyval(fit, model_t)
    return {'phase_samples': int(len(turns)), 'strides': float(turns[-1] - turns[0]),
            'strides_per_s': float(fit[0]), 'omega': omega,
            'phase_resid_max': float(np.abs(resid).max())}


def rss_figures(samples, warm_s):
    """Growth of each process's RSS after the warm-up: end minus start, and the slope."""
    t = np.array([s[0] for s in samples])
    out = {}
    for i, name in enumerate(('node', 'daq', 'recorder')):
        kb = np.array([s[1 + i] for s in samples])
        ok = np.isfinite(kb) & (t >= warm_s)
        if ok.sum() < 3:
            out[name] = {'start_mb': np.nan, 'end_mb': np.nan, 'growth_mb': np.nan,
                         'slope_kb_per_min': np.nan, 'max_mb': np.nan}
            continue
        tw, kw = t[ok], kb[ok]
        out[name] = {'start_mb': kw[0] / 1024, 'end_mb': kw[-1] / 1024,
                     'growth_mb': (kw[-1] - kw[0]) / 1024, 'max_mb': kw.max() / 1024,
                     'slope_kb_per_min': float(np.polyfit(tw, kw, 1)[0] * 60.0)}
    return out


def plot(path, warm, figs, rss, duration):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    for topic in STAMPED:
        per_s = figs[topic]['_per_s']
        ax[0].plot(warm + np.arange(1, len(per_s) + 1) + 0.5, per_s, lw=0.8, label=topic)
        ax[1].plot(warm + figs[topic]['_t10'], figs[topic]['_med10'] / 1e3, 'o-', ms=3,
                   lw=0.8, label=topic)
    ax[0].set_ylabel('messages per s\n(receive time)')
    ax[0].legend(loc='lower right')
    ax[1].set_ylabel('receive - stamp (ms)\nmedian per 10 s')
    ax[1].legend(loc='upper right')
    t = np.array([s[0] for s in rss])
    for i, name in enumerate(('cocpg_node', 'daq_node', 'cocpg record')):
        ax[2].plot(t, np.array([s[1 + i] for s in rss]) / 1024, lw=1.0, label=name)
    ax[2].set_ylabel('RSS (MB)')
    ax[2].set_xlabel('time since start (s)')
    ax[2].legend(loc='center right')
    ax[2].set_xlim(0, duration)
    for a in ax[:2]:
        a.axvline(warm, color='0.6', lw=0.8, ls='--')
    fig.suptitle(f'Long run: generator + DAQ + recorder at 1 kHz, {duration:g} s')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def run(duration=600.0, out='out/long_run', png=None, progress=30.0, rate_hz=1000):
    """Run the benchmark; return (figures dict, exit status)."""
    if os.path.exists(out):
        raise SystemExit(f'{out} exists; choose a new --out')
    os.makedirs(out)
    bag = os.path.join(out, 'bag')
    py = sys.executable
    say(f'== long run: {duration:g} s at {rate_hz} Hz, ROS_DOMAIN_ID='
        f'{os.environ.get("ROS_DOMAIN_ID", "(unset)")}, output {out}')
    monitor = Diagnostics()
    node, node_log = start([py, '-m', 'cocpg_ros.cocpg_node', '--ros-args', '--params-file',
                            os.path.join(ROOT, 'config', 'cocpg.yaml'), '-p',
                            f'rate_hz:={rate_hz}'], os.path.join(out, 'node.log'))
    daq, daq_log = start([py, '-m', 'cocpg_ros.daq_node', '--ros-args', '-p',
                          f'rate_hz:={rate_hz}'], os.path.join(out, 'daq.log'))
    rec, rec_log = start([py, '-m', 'cocpg_ros.cli', 'record', '-o', bag, *TOPICS],
                         os.path.join(out, 'recorder.log'))
    procs = {'node': node, 'daq': daq, 'recorder': rec}
    samples, diag_rows = [], []
    t_start = time.monotonic()
    t_start_ns = time.time_ns()
    cpu0 = {k: cpu_seconds(p.pid) for k, p in procs.items()}
    next_progress = progress
    try:
        while True:
            el = time.monotonic() - t_start
            if el >= duration:
                break
            dead = [k for k, p in procs.items() if p.poll() is not None]
            if dead:
                raise RuntimeError(f'{", ".join(dead)} exited early')
            samples.append((el, *(rss_kb(p.pid) for p in procs.values())))
            d = monitor.latest
            row = [el]
            for name in ('cocpg', 'daq'):
                vals = d.get(name, (None, '', {}))[2]
                row += [float(vals.get('achieved_rate_hz', 'nan')) if name == 'cocpg'
                        else np.nan, float(vals.get('samples_published', 'nan'))]
            diag_rows.append(row)
            if el >= next_progress:
                next_progress += progress
                cg = d.get('cocpg', (None, '?', {}))
                dq = d.get('daq', (None, '?', {}))
                say(f'{el:6.0f} s  cocpg {cg[2].get("achieved_rate_hz", "?")} Hz '
                    f'({cg[1]}), {cg[2].get("samples_published", "?")} samples; daq '
                    f'{dq[2].get("samples_published", "?")} samples ({dq[1]}); RSS MB node '
                    f'{samples[-1][1] / 1024:.1f} daq {samples[-1][2] / 1024:.1f} '
                    f'recorder {samples[-1][3] / 1024:.1f}')
            time.sleep(max(0.0, 1.0 - (time.monotonic() - t_start - el)))
    finally:
        cpu = {k: (cpu_seconds(p.pid) - cpu0[k]) / max(time.monotonic() - t_start, 1e-9)
               for k, p in procs.items()}
        bench_common.stop(rec, 'recorder', signal.SIGTERM, timeout=60.0, say=say)
        bench_common.stop(node, 'cocpg_node', say=say)
        bench_common.stop(daq, 'daq_node', say=say)
        monitor.close()
        for f in (node_log, daq_log, rec_log):
            f.close()
    for name, p in procs.items():
        if p.returncode not in (0, None):
            say(f'{name} exited with {p.returncode}:\n{tail(os.path.join(out, name + ".log"))}')
    say('== reading the bag')
    data = read_bag(bag)
    # The streams from the end of the warm-up (start-up transients: imports, discovery),
    # counted from the first message of the later of the two streams.
    first_s = max(float(data[t][0].min() - t_start_ns) * 1e-9 for t in STAMPED)
    warm = first_s + min(60.0, duration / 4.0)
    t_from_ns = t_start_ns + int(warm * 1e9)
    figs = {}
    for t in STAMPED:
        log, val = data[t]
        sel = log >= t_from_ns
        figs[t] = stream_figures(log[sel], val[sel], rate_hz, t_from_ns)
    log, val = data['/cocpg/phase']
    ph = phase_figures(log[log >= t_from_ns], val[log >= t_from_ns], rate_hz, 0.9)
    rss = rss_figures(samples, min(warm, 0.5 * duration))
    diag = np.array(diag_rows)
    ok_rate = diag[:, 1][np.isfinite(diag[:, 1])]
    # Model time against the clock in the node itself: samples published per wall second.
    published = diag[:, 2]
    okp = np.isfinite(published)
    node_rate = (float(np.polyfit(diag[okp, 0], published[okp], 1)[0])
                 if okp.sum() > 3 else np.nan)
    png = png or os.path.join(out, 'long_run.png')
    plot(png, warm, figs, samples, duration)
    results = {'duration_s': duration, 'rate_hz': rate_hz, 'warm_up_s': warm, 'streams': {
        t: {k: v for k, v in f.items() if not k.startswith('_')} for t, f in figs.items()},
        'phase': ph, 'rss': rss, 'cpu_percent': {k: 100 * v for k, v in cpu.items()},
        'diag_rate_median': float(np.median(ok_rate)) if len(ok_rate) else np.nan,
        'diag_rate_min': float(ok_rate.min()) if len(ok_rate) else np.nan,
        'node_samples_per_s_fit': node_rate, 'png': png,
        'bag_bytes': sum(os.path.getsize(os.path.join(bag, f)) for f in os.listdir(bag)),
        'machine': f'{platform.machine()}, nproc {os.cpu_count()}, Python '
                   f'{platform.python_version()}',
        'returncodes': {k: p.returncode for k, p in procs.items()}}
    status = report(results)
    with open(os.path.join(out, 'results.json'), 'w') as f:
        json.dump(results, f, indent=1, default=float)
    return results, status


def report(r):
    """Print the tables; return the exit status (0 if every target is met)."""
    print(f'\nLong run: {r["duration_s"]:g} s at {r["rate_hz"]} Hz; {r["machine"]}; bag '
          f'{r["bag_bytes"] / 1e6:.0f} MB; figures from the end of the warm-up '
          f'({r["warm_up_s"]:g} s) on; receive-time bins from there')
    print('\n| Stream | received | expected on grid | lost | re-anchors | rate/s median | '
          'min | max | offset p50 (us) | p99 (us) | first 10 s | last 10 s | slope (us/min) '
          '| span diff (ms) |')
    print('|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|')
    ok = True
    for t, f in r['streams'].items():
        print(f'| {t} | {f["received"]} | {f["expected"]} | {f["lost"]} | {f["reanchors"]} | '
              f'{f["rate_median"]:.0f} | {f["rate_min"]:.0f} | {f["rate_max"]:.0f} | '
              f'{f["offset_p50_us"]:.0f} | {f["offset_p99_us"]:.0f} | '
              f'{f["offset_first10_us"]:.0f} | {f["offset_last10_us"]:.0f} | '
              f'{f["offset_slope_us_per_min"]:.1f} | {f["span_diff_ms"]:.2f} |')
        ok &= f['lost'] <= TARGET_LOSS * f['expected']
        ok &= abs(f['span_diff_ms']) <= TARGET_SPAN_MS
        ok &= abs(f['offset_slope_us_per_min']) <= TARGET_SLOPE_US_MIN
    p = r['phase']
    print(f'\nPhase: {p["phase_samples"]} samples, {p["strides"]:.2f} strides, '
          f'{p["strides_per_s"]:.6f} strides per model second (omega {p["omega"]:g} Hz), '
          f'largest deviation from a straight line {p["phase_resid_max"]:.2e} strides')
    print(f'Node diagnostics: achieved_rate_hz median {r["diag_rate_median"]:.2f}, min '
          f'{r["diag_rate_min"]:.2f}; samples_published per wall second (fit) '
          f'{r["node_samples_per_s_fit"]:.3f}')
    print('\n| Process | RSS after warm-up (MB) | at the end (MB) | growth (MB) | max (MB) | '
          'slope (kB/min) | CPU (% of one core) |')
    print('|---|---:|---:|---:|---:|---:|---:|')
    for name, m in r['rss'].items():
        print(f'| {name} | {m["start_mb"]:.1f} | {m["end_mb"]:.1f} | {m["growth_mb"]:+.2f} | '
              f'{m["max_mb"]:.1f} | {m["slope_kb_per_min"]:+.1f} | '
              f'{r["cpu_percent"][name]:.1f} |')
        ok &= not m['growth_mb'] > TARGET_RSS_MB
    print(f'\nTargets: loss <= {100 * TARGET_LOSS:g} %, |span diff| <= {TARGET_SPAN_MS:g} ms, '
          f'|offset slope| <= {TARGET_SLOPE_US_MIN:g} us/min, RSS growth <= '
          f'{TARGET_RSS_MB:g} MB -> {"PASS" if ok else "FAIL"}')
    print(f'Plot: {r["png"]}')
    return 0 if ok else 1


def main(argv=None):
    """Parse the arguments, run, print; return the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=600.0, help='seconds (default 600)')
    ap.add_argument('--out', default='out/long_run', help='output folder (must not exist)')
    ap.add_argument('--png', help='plot file (default OUT/long_run.png)')
    ap.add_argument('--progress', type=float, default=30.0, help='progress line every S s')
    args = ap.parse_args(argv)
    if args.duration < 5.0:
        ap.error('--duration must be at least 5 s')
    try:
        _, status = run(args.duration, args.out, args.png, args.progress)
    except Exception as e:  # noqa: B902 - say why, with a status apart from a missed target
        import traceback
        traceback.print_exc()
        say(f'bench_long_run: failed: {e}')
        return 2
    return status


if __name__ == '__main__':
    sys.exit(main())
