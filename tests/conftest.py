"""Shared test setup: the repository root on sys.path, and paths tests use."""

import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
SHARED = os.path.join(os.path.dirname(ROOT), 'shared')
GAITPRINT_CSV = os.path.join(SHARED, 'gait-data', 'gaitprint', 'healthy_young.csv')
