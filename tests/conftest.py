"""
Shared test setup: the repository root on sys.path, DDS on this machine, the suite's markers.

The fast part of the suite, for a developer between edits (well under a minute):
``bash scripts/run test -m "not ros and not slow"``; the DDS/process tests alone:
``-m ros``.  Each test module marks its own tests (``pytestmark = pytest.mark.ros`` for a
module, ``@pytest.mark.ros`` / ``core`` / ``slow`` for a test); tests/support/markers.py
says what the marks mean and checks them, at collection and while the tests run.
"""

import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
# DDS stays on this machine, on a domain of the test run's own (scripts/run sets one too).
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 80))
# The shipped Fast DDS profile (discovery within a fraction of a second), for the tests'
# own nodes and every process they start, unless the environment names one already.
from cocpg_ros import dds_profile  # noqa: E402, I100 - needs ROOT on sys.path
os.environ.update(dds_profile.settings())

from support import markers  # noqa: E402  (after ROOT is on sys.path)


def pytest_configure(config):
    """Start the run-time check of the marks (tests/support/markers.py)."""
    config.pluginmanager.register(markers.ProcessGuard(), 'cocpg_process_guard')


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Check every collected test's marks (before -m deselects any)."""
    markers.report_unmarked(config, items)
