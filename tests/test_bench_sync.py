"""benchmarks/bench_sync.py as a user runs it: the degraded recordings it writes as bags."""

import os
import subprocess
import sys

from cocpg_core.sim import CONDITIONS, degrade
from cocpg_ros.gait_io import read_bag
import numpy as np
import pytest
from support.paths import ROOT

pytestmark = pytest.mark.ros  # runs the benchmark as a process

GAITPRINT = os.path.join(ROOT, 'bags', 'gaitprint_healthy_young')


def test_bench_sync_writes_one_bag_per_condition_and_seed(tmp_path):
    # --write-bags (and the runs on real nodes with --repeats or --seeds above 1): one bag
    # per condition and seed, and a bag already written is taken again, not written twice.
    rec = read_bag(GAITPRINT)
    cmd = [sys.executable, os.path.join(ROOT, 'benchmarks', 'bench_sync.py'),
           '--conditions', 'jitter 5%', '--seeds', '2', '--write-bags', str(tmp_path)]
    env = dict(os.environ, PYTHONPATH=ROOT)
    first = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    assert first.returncode == 0, first.stderr
    again = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    assert again.returncode == 0 and again.stdout == first.stdout, again.stderr
    paths = [line.split(': ', 1)[1].rsplit(' (', 1)[0] for line in first.stdout.splitlines()]
    assert len(paths) == 2 and paths[0] != paths[1], first.stdout
    got, drawn = read_bag(paths[0]), read_bag(paths[1])
    t0, _ = degrade(rec.t, rec.angles, rec.contacts, seed=0, **CONDITIONS['jitter 5%'])
    assert np.allclose(got.t, t0 - t0[0], atol=1e-6)
    assert not np.allclose(got.t, drawn.t, atol=1e-3)  # the other seed's own warp
