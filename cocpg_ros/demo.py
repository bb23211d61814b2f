"""
The whole loop in software: fit the wearer, generate in sync with them, record, evaluate.

``python -m cocpg_ros.demo [--duration 20] [--out DIR]`` (the README's first command):

1. **fit**: ``cocpg fit`` on the first ``FIT_S`` seconds of the shipped GaitPrint walk
   (Wiles et al. 2023) writes the wearer's params file;
2. **run**: ``daq_node`` replays the rest of the walk (strides the fit never saw) on
   ``/daq/joint_states``, ``cocpg_node`` generates with the shipped config, the fitted
   parameters and ``sync.enabled``, and ``cocpg record`` records both streams, as three
   processes over DDS (with the shipped Fast DDS profile, config/fastdds.xml, unless the
   environment names one), for ``--duration`` seconds from the generator's start;
3. **stop**: SIGINT to all three, as a terminal's Ctrl-C: the generator blends to standing,
   the recorder (``--linger``) records until it is gone;
4. **report** with ``cocpg evaluate``'s code (:func:`cocpg_ros.evaluation.run_evaluate`):
   strides to lock and phase error, per-joint RMS and maximum, stride frequencies; and the
   figures ``closed_loop.png`` (the reference locking onto the measured gait) and
   ``evaluation.png`` (limit cycles, trajectories, error: the paper's Figures 11-13).
"""

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time

from cocpg_ros import dds_profile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(ROOT, 'config', 'cocpg.yaml')
BAG = os.path.join(ROOT, 'bags', 'gaitprint_healthy_young')
FIT_S = 25.0  # s of the walk the fit sees; the replay starts there
LINGER_S = 4.0  # the recorder's wait for the generator's blend to standing (s)
TOPICS = ('/cocpg/reference', '/cocpg/sync', '/daq/joint_states')  # not ~/phase: less load


def progress(msg):
    """Print a progress line on stderr."""
    print(f'[demo] {msg}', file=sys.stderr, flush=True)


class Process:
    """A process of the bench, its output in ``<out>/<name>.log``."""

    def __init__(self, name, args, out):
        self.name = name
        self.log = os.path.join(out, f'{name}.log')
        self._file = open(self.log, 'w')
        self.signalled = False
        env = dds_profile.environment(dict(
            os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get('PYTHONPATH', '')))
        self.proc = subprocess.Popen([sys.executable, '-m', *args], cwd=ROOT, env=env,
                                     stdout=self._file, stderr=subprocess.STDOUT)

    def text(self) -> str:
        with open(self.log) as f:
            return f.read()

    def wait_for(self, text, timeout=60.0):
        t_end = time.monotonic() + timeout
        while text not in self.text():
            if self.proc.poll() is not None:
                raise RuntimeError(f'{self.name} ended (status {self.proc.returncode}): '
                                   f'{self.text()[-1500:]}')
            if time.monotonic() > t_end:
                raise RuntimeError(f'{self.name}: no {text!r} after {timeout:g} s')
            time.sleep(0.1)

    def interrupt(self) -> None:
        """Send SIGINT (once: a second one would cut the orderly stop short)."""
        if self.proc.poll() is None and not self.signalled:
            self.proc.send_signal(signal.SIGINT)
            self.signalled = True

    def stop(self, timeout=15.0) -> int:
        self.interrupt()
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._file.close()
        return self.proc.returncode


def fit_wearer(out) -> str:
    """Fit the generator to the first FIT_S s of the walk with ``cocpg fit``; return the file."""
    from cocpg_ros import cli, gait_io
    rec = gait_io.read_bag(BAG)
    part = rec.t <= FIT_S
    contacts = rec.contacts[part] if rec.contacts is not None else None
    fit_bag = os.path.join(out, 'fit_bag')
    gait_io.write_bag(gait_io.GaitRecording(rec.t[part], rec.angles[part], contacts,
                                            f'{rec.source}, first {FIT_S:g} s'), fit_bag)
    params = os.path.join(out, 'wearer.yaml')
    status = cli.main(['fit', fit_bag, '-o', params])
    if status != 0:
        raise RuntimeError(f'cocpg fit failed (status {status})')
    return params


def _transition_time() -> float:
    """Return the shipped config's transition_time (s): the reference's blend-in."""
    import yaml
    with open(CONFIG, encoding='utf-8') as f:
        return float(yaml.safe_load(f)['cocpg']['ros__parameters']['transition_time'])


def run_bench(out, params, duration) -> str:
    """Run replay, generator and recorder; stop them as Ctrl-C does; return the bag."""
    bag = os.path.join(out, 'bag')
    procs = []
    try:
        progress(f'starting daq_node (the walk from {FIT_S:g} s on) and cocpg record')
        daq = Process('daq_node', ['cocpg_ros.daq_node', '--ros-args', '-p', f'bag:={BAG}',
                                   '-p', f'start_offset:={FIT_S}'], out)
        procs.append(daq)
        rec = Process('recorder', ['cocpg_ros.cli', 'record', '-o', bag, '--linger',
                                   str(LINGER_S), *TOPICS], out)
        procs.append(rec)
        rec.wait_for('recording /daq/joint_states')
        progress('starting cocpg_node: shipped config + fitted parameters, sync.enabled true')
        gen = Process('cocpg_node', ['cocpg_ros.cocpg_node', '--ros-args', '--params-file',
                                     CONFIG, '--params-file', params, '-p',
                                     'sync.enabled:=true'], out)
        procs.insert(0, gen)
        rec.wait_for('recording /cocpg/reference')
        progress(f'recording {", ".join(TOPICS)} for {duration:g} s into {bag}')
        t_end = time.monotonic() + duration
        while time.monotonic() < t_end:
            for p in procs:
                if p.proc.poll() is not None:
                    raise RuntimeError(f'{p.name} ended early: {p.text()[-1500:]}')
            time.sleep(0.2)
        progress('stopping all three with SIGINT (as Ctrl-C): the generator blends to '
                 'standing, the recorder waits for it')
        for p in procs:
            p.interrupt()
    finally:
        status = {p.name: p.stop() for p in procs}
    bad = {n: s for n, s in status.items() if s != 0}
    if bad:
        raise RuntimeError(f'not stopped cleanly: {bad} (logs in {out})')
    return bag


def main(argv=None) -> int:
    """Run the loop; return the exit status."""
    from cocpg_ros import evaluation
    parser = argparse.ArgumentParser(prog='python -m cocpg_ros.demo',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--duration', type=float, default=20.0,
                        help='seconds to run the generator (default 20; at most '
                        f'{50 - FIT_S:g}: the rest of the walk)')
    parser.add_argument('--out', default=os.path.join(ROOT, 'out', 'closed_loop'),
                        help='folder for the params file, the bag, the logs and the figures '
                        '(made anew)')
    args = parser.parse_args(argv)
    if not 6.0 <= args.duration <= 50.0 - FIT_S:
        parser.error(f'--duration must be 6 to {50 - FIT_S:g} s')
    t_start = time.monotonic()
    if os.path.exists(args.out):
        shutil.rmtree(args.out)
    os.makedirs(args.out)
    try:
        progress(f'1/4 fit: cocpg fit on the first {FIT_S:g} s of {BAG}')
        params = fit_wearer(args.out)
        progress('2/4 run the closed loop')
        bag = run_bench(args.out, params, args.duration)
    except RuntimeError as e:
        progress(str(e))
        return 1
    # The reference starts standing and blends into the gait over transition_time: left out
    # of its errors (a stride with the blend in it is the blend, not the tracking), so that
    # the figures do not depend on whether the recorder caught the node's first samples.
    blend = _transition_time()
    progress('3/4 evaluate: cocpg evaluate of the recorded reference against the replay '
             f'(--skip {blend:g}: its blend-in from standing)')
    try:
        result = evaluation.run_evaluate(bag, baseline=False, progress=progress, skip_s=blend)
    except ValueError as e:
        progress(f'too little recorded to evaluate ({e}); run longer (--duration)')
        return 1
    print()
    print(evaluation.format_table(result))
    progress('4/4 figures')
    png = os.path.join(args.out, 'closed_loop.png')
    if 'lock' in result['models']['COCPG']:
        evaluation.plot_lock(result, png, title=(
            'Closed loop: daq_node replays GaitPrint (Wiles et al. 2023), cocpg_node '
            '(Fu et al. 2024) fitted on other strides of the walk, sync on'))
    evaluation.plot_evaluation(result, os.path.join(args.out, 'evaluation.png'))
    print(f'\nwrote {params} (cocpg fit), {bag} (rosbag2 MCAP), {png} and '
          f'{os.path.join(args.out, "evaluation.png")}; logs in {args.out}/*.log '
          f'({time.monotonic() - t_start:.0f} s)')
    print(f'the same report: cocpg evaluate {bag} --no-baseline --skip {blend:g}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
