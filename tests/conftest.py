"""Shared test setup: the repository root on sys.path, and paths tests use."""

import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
# DDS stays on this machine, on a domain of the test run's own (scripts/run sets one too).
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 80))
SHARED = os.path.join(os.path.dirname(ROOT), 'shared')
GAITPRINT_CSV = os.path.join(SHARED, 'gait-data', 'gaitprint', 'healthy_young.csv')
