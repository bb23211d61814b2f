"""The fuzzing clients (``fuzz_client.py``) as processes, and what the node reported meanwhile."""

import json
import os
import subprocess
import sys

from support.paths import SUPPORT
from support.ros_helpers import node_env

FUZZ = os.path.join(SUPPORT, 'fuzz_client.py')


def run_clients(mode, tmp_path, count, seed):
    """Run two fuzzing clients at once (seeds ``seed``, ``seed + 1``); return their logs."""
    procs = []
    for i in range(2):
        out = tmp_path / f'{mode}_{i}.json'
        cmd = [sys.executable, FUZZ, mode, '--seed', str(seed + i), '--count', str(count),
               '--out', str(out)]
        procs.append((subprocess.Popen(cmd, env=node_env(), stdout=subprocess.PIPE,
                                       stderr=subprocess.PIPE, text=True), out))
    logs = []
    for proc, out in procs:
        try:
            stdout, stderr = proc.communicate(timeout=150)
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, stderr = proc.communicate()
        assert proc.returncode == 0, f'seed {seed}: {stdout}\n{stderr}'
        print(stdout.strip())
        logs.append(json.loads(out.read_text())['log'])
    return logs


def diag_levels(diag):
    """Return (level, message) of the cocpg node's statuses in recorded DiagnosticArrays."""
    return [(m.status[0].level, m.status[0].message) for _, m in diag if m.status and
            m.status[0].name.startswith('cocpg')]
