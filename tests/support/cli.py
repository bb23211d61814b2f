"""The ``cocpg`` command line as a process, and the CSV files it writes."""

import csv
import os
import subprocess
import sys

import numpy as np
from support.paths import ROOT


def cocpg(*args, cwd=None):
    """Run ``python -m cocpg_ros.cli *args`` (the repository on PYTHONPATH); return the result."""
    env = dict(os.environ, PYTHONPATH=ROOT, MPLBACKEND='Agg')
    return subprocess.run([sys.executable, '-m', 'cocpg_ros.cli', *args], cwd=cwd or ROOT,
                          env=env, capture_output=True, text=True, timeout=120)


def read_csv(path):
    """Return the header and the rows (floats) of a CSV file."""
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)
