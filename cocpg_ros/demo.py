"""
The closed-loop bench in software: DAQ replay, generator and recorder, then an evaluation.

``python -m cocpg_ros.demo [--duration 20] [--out DIR]`` (the README's first command):
starts ``daq_node`` replaying the shipped GaitPrint walk (Wiles et al. 2023), ``cocpg_node``
with ``config/cocpg.yaml`` and ``cocpg record`` as three separate processes, records for
``--duration`` seconds, stops them, and prints per-joint RMS and maximum differences (deg)
between the generated reference and the measured gait after phase alignment
(:mod:`cocpg_core.compare`), the stride frequencies, and writes ``closed_loop.png``.
"""

import argparse
import os
import signal
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(ROOT, 'config', 'cocpg.yaml')


def progress(msg):
    """Print a progress line on stderr."""
    print(f'[demo] {msg}', file=sys.stderr, flush=True)


def _start(args, log):
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get('PYTHONPATH', ''))
    return subprocess.Popen([sys.executable, '-m', *args], cwd=ROOT, env=env, stdout=log,
                            stderr=subprocess.STDOUT)


def read_streams(bag):
    """Return ``{topic: (t s, angles (n, 4) deg)}`` for the two JointState streams of a bag."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    ts = get_typestore(Stores.ROS2_JAZZY)
    out = {}
    with Reader(bag) as reader:
        for topic in ('/cocpg/reference', '/daq/joint_states'):
            conns = [c for c in reader.connections if c.topic == topic]
            t, a = [], []
            for conn, _, raw in reader.messages(connections=conns):
                msg = ts.deserialize_cdr(raw, conn.msgtype)
                t.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
                a.append(np.degrees(msg.position))
            if not t:
                raise RuntimeError(f'{bag}: nothing was recorded on {topic}')
            out[topic] = (np.array(t), np.array(a))
    return out


def plot(streams, cmp, path):
    """Write the demo's figure: the last strides over time and the mean strides."""
    from cocpg_ros.plots import _pyplot
    plt = _pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(16, 8))
    (t_r, a_r), (t_m, a_m) = streams['/cocpg/reference'], streams['/daq/joint_states']
    t0 = max(t_r[-1], t_m[-1]) - 5.0
    for row, (j, name) in enumerate(((0, 'hip'), (2, 'knee'))):
        ax = axes[row, 0]
        ax.plot(t_m[t_m >= t0] - t0, a_m[t_m >= t0, j], label='measured (GaitPrint replay)')
        ax.plot(t_r[t_r >= t0] - t0, a_r[t_r >= t0, j], label='COCPG reference')
        ax.set(xlabel='time (s, last 5 s)', ylabel=f'right {name} flexion (deg)',
               title=f'Right {name}: closed-loop run')
        ax.legend(loc='upper right', fontsize='small')
        phase = 100.0 * np.arange(len(cmp.mean_reference)) / len(cmp.mean_reference)
        for col, jj in ((1, j), (2, j + 1)):
            ax = axes[row, col]
            side = 'right' if jj % 2 == 0 else 'left'
            key = f'{side}_{name}'
            ax.plot(phase, cmp.mean_measured[:, jj], label='measured')
            ax.plot(phase, cmp.mean_reference[:, jj], label='COCPG')
            ax.set(xlabel='gait phase (% of stride, 0 = max hip flexion)',
                   ylabel=f'{side} {name} flexion (deg)',
                   title=f'{side} {name} mean stride: RMS {cmp.rms[key]:.1f} deg, '
                         f'max {cmp.max_abs[key]:.1f} deg')
            ax.legend(loc='upper right', fontsize='small')
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    fig.suptitle('Closed-loop bench: daq_node (GaitPrint, Wiles et al. 2023) + cocpg_node '
                 '(Fu et al. 2024), recorded by cocpg record')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def report(cmp) -> str:
    """Return the evaluation as a table for people."""
    lines = ['| joint | RMS difference (deg) | max difference (deg) |', '|---|---:|---:|']
    for j in cmp.rms:
        lines.append(f'| {j} | {cmp.rms[j]:.2f} | {cmp.max_abs[j]:.2f} |')
    f_ref, f_meas = cmp.stride_frequency
    lines.append(f'\nstride frequency: reference {f_ref:.3f} Hz, measured {f_meas:.3f} Hz; '
                 f'strides averaged: {cmp.strides[0]} and {cmp.strides[1]}')
    lines.append('alignment: mean strides over phase, each stride from one maximum of the '
                 'right hip to the next (cocpg_core/compare.py)')
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Run the bench; return the exit status."""
    from cocpg_core.compare import compare
    parser = argparse.ArgumentParser(prog='cocpg demo', description=__doc__.strip()
                                     .splitlines()[0])
    parser.add_argument('--duration', type=float, default=20.0, help='seconds to record')
    parser.add_argument('--out', default=os.path.join(ROOT, 'out', 'closed_loop'),
                        help='folder for the bag, the logs and the plot (made anew)')
    args = parser.parse_args(argv)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    if os.path.exists(args.out):
        import shutil
        shutil.rmtree(args.out)
    os.makedirs(args.out)
    bag = os.path.join(args.out, 'bag')
    logs = open(os.path.join(args.out, 'nodes.log'), 'w')
    procs = []
    try:
        progress('starting daq_node (GaitPrint replay) and cocpg_node (generator)')
        procs.append(_start(['cocpg_ros.daq_node'], logs))
        procs.append(_start(['cocpg_ros.cocpg_node', '--ros-args', '--params-file', CONFIG],
                            logs))
        time.sleep(2.0)
        progress(f'recording /cocpg/reference, /cocpg/phase, /daq/joint_states for '
                 f'{args.duration:g} s into {bag}')
        rec = subprocess.run([sys.executable, '-m', 'cocpg_ros.cli', 'record', '-o', bag,
                              '--duration', str(args.duration)], cwd=ROOT,
                             env=dict(os.environ, PYTHONPATH=ROOT), capture_output=True,
                             text=True)
        if rec.returncode != 0:
            progress(f'the recorder failed: {rec.stderr.strip()}')
            return 1
        progress(rec.stdout.strip())
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                p.kill()
        logs.close()
    streams = read_streams(bag)
    (t_r, a_r), (t_m, a_m) = streams['/cocpg/reference'], streams['/daq/joint_states']
    # The recorder starts 2 s after the generator, whose blend-in from standing (1 s) is over.
    try:
        cmp = compare(t_r, a_r, t_m, a_m)
    except ValueError as e:
        progress(f'too little recorded to compare ({e}); record longer (--duration)')
        return 1
    print(report(cmp))
    png = os.path.join(args.out, 'closed_loop.png')
    plot(streams, cmp, png)
    print(f'\nwrote {bag} (rosbag2 MCAP) and {png}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
