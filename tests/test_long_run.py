"""
The CI version of benchmarks/bench_long_run.py: the same three processes for 10 s.

The figures of a short run on a shared machine are noise (the 10-minute run and its figures
are in docs/BENCHMARKS.md), so only what must hold at any length is asserted: the three
processes ran and stopped cleanly, the bag holds the streams with hardly any loss, the
phase advanced at omega per second of model time, memory was sampled and the plot written.
"""

import json
import os
import subprocess
import sys

import pytest
from support.paths import ROOT
from support.ros_helpers import node_env

pytestmark = pytest.mark.ros

# The figures are taken after a warm-up of the first message's time + duration / 4 (1-3 s +
# 2.5 s here): 10 s leaves 4-6 s of each 1 kHz stream (over 4000 messages, > 2000 asserted),
# the phase fit over as long (its slope is exact at any length), RSS samples at 1 per s from
# 5 s on (3 needed) and a progress line at 5 s.
DURATION_S = 10


def test_long_run_benchmark_short(tmp_path):
    out = tmp_path / 'long_run'
    r = subprocess.run([sys.executable, os.path.join(ROOT, 'benchmarks', 'bench_long_run.py'),
                        '--duration', str(DURATION_S), '--out', str(out), '--progress', '5'],
                       cwd=ROOT, env=dict(node_env(), MPLBACKEND='Agg'), capture_output=True,
                       text=True, timeout=DURATION_S + 120)
    print(r.stdout)
    assert r.returncode in (0, 1), r.stderr  # 1: a target missed (noise at this length)
    assert (out / 'results.json').exists(), r.stderr
    res = json.loads((out / 'results.json').read_text())
    assert res['returncodes'] == {'node': 0, 'daq': 0, 'recorder': 0}, r.stderr
    assert os.path.getsize(res['png']) > 10_000
    assert ' s  cocpg ' in r.stderr  # progress lines
    for topic, f in res['streams'].items():
        assert f['received'] > 2000, (topic, f)
        assert f['lost'] <= 0.02 * f['expected'], (topic, f)
    ph = res['phase']
    assert abs(ph['strides_per_s'] / 0.9 - 1.0) < 0.01, ph
    assert all(m['end_mb'] > 10.0 for m in res['rss'].values()), res['rss']
