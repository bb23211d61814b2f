"""Lint as ROS does: ament_flake8 (its configuration: 99 columns, single quotes) and pep257."""

import os

from ament_flake8.main import main_with_errors as flake8_main
from ament_pep257.main import main as pep257_main
import pytest
from support.paths import ROOT

PATHS = [os.path.join(ROOT, p) for p in
         ('cocpg_core', 'cocpg_ros', 'tests', 'benchmarks', 'launch', 'scripts', 'setup.py')
         if os.path.exists(os.path.join(ROOT, p))]


@pytest.mark.linter
def test_flake8():
    rc, errors = flake8_main(argv=PATHS)
    assert rc == 0, f'flake8 found {len(errors)} problem(s):\n' + '\n'.join(errors)


@pytest.mark.linter
def test_pep257():
    rc = pep257_main(argv=PATHS)
    assert rc == 0, 'pep257 found code style errors / warnings'
