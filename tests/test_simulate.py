"""cocpg simulate: the node's steps bit for bit, and the CSV as csv.writer wrote it."""

import csv
import io
import subprocess
import sys

from cocpg_core.generator import check_state, Generator
from cocpg_core.params import CocpgParams
from cocpg_core.simulate import simulate
import numpy as np
import pytest
from support.paths import ROOT


def reference_run(params, duration, rate_hz, initial_state=None, perturbations=()):
    """Simulate with Generator.step per sample: the reference simulate must match."""
    gen = Generator(params, rate_hz, state=initial_state)
    n = int(round(duration * gen.rate_hz)) + 1
    pulses = sorted((float(tp), check_state(d, 'perturbation')) for tp, d in perturbations)
    states = np.empty((n, 4))
    t = np.arange(n) / gen.rate_hz
    for i in range(n):
        while pulses and pulses[0][0] <= t[i] + 0.5 / gen.rate_hz:
            gen.perturb(pulses.pop(0)[1])
        states[i] = gen.state
        if i + 1 < n:
            gen.step()
    return states, gen.guard_events, gen.faults


@pytest.mark.core
@pytest.mark.parametrize('rate, state, pulses', [
    (1000.0, None, [(2.0, (45.0, 0.0, 0.0, 0.0)), (3.0005, (1.0, -2.0, 3.0, -4.0))]),
    (100.0, (100.0, -80.0, 20.0, 10.0), []),           # several sub-steps per sample
    (500.0, (900.0, -900.0, 900.0, 900.0), []),        # far out: the stiffness guard acts
])
def test_simulate_steps_exactly_as_the_generator(rate, state, pulses):
    params = CocpgParams()
    want, guards, faults = reference_run(params, 6.0, rate, state, pulses)
    sim = simulate(params, 6.0, rate, initial_state=state, perturbations=pulses)
    assert np.array_equal(sim.states, want)
    assert (sim.guard_events, sim.faults) == (guards, faults)
    if state is not None and state[0] == 900.0:
        assert guards > 0


@pytest.mark.ros
def test_the_csv_is_what_csv_writer_wrote(tmp_path):
    out = tmp_path / 'sim.csv'
    r = subprocess.run([sys.executable, '-m', 'cocpg_ros.cli', 'simulate', '--duration', '3',
                        '--perturb', '1:45,0,0,0', '--output-map', 'paper', '-o', str(out)],
                       cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    sim = simulate(CocpgParams(), 3.0, 1000.0, perturbations=[(1.0, (45.0, 0.0, 0.0, 0.0))])
    buf = io.StringIO(newline='')
    w = csv.writer(buf)
    w.writerow(('time', 'right_hip', 'left_hip', 'right_knee', 'left_knee', 'x1', 'x2', 'x3',
                'x4'))
    for t, ang, st in zip(sim.t, sim.angles, sim.states):
        w.writerow([f'{t:.6f}'] + [f'{v:.6f}' for v in ang] + [f'{v:.9g}' for v in st])
    assert out.read_bytes() == buf.getvalue().encode()
