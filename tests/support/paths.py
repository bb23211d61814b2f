"""Paths the tests use, and a copy of the package for a colcon build."""

import os
import shutil

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SUPPORT = os.path.join(ROOT, 'tests', 'support')
SHARED = os.path.join(os.path.dirname(ROOT), 'shared')
GAITPRINT_CSV = os.path.join(SHARED, 'gait-data', 'gaitprint', 'healthy_young.csv')
# What the package is made of; the rest of the checkout (.venv, out/, caches) stays out.
PACKAGE_SOURCES = ('cocpg_core', 'cocpg_ros', 'config', 'launch', 'bags', 'resource',
                   'package.xml', 'setup.py', 'setup.cfg')


def copy_package(workspace) -> None:
    """Copy the package into ``workspace/src/cocpg_ros`` for a colcon build there."""
    src = os.path.join(str(workspace), 'src', 'cocpg_ros')
    os.makedirs(src)
    for name in PACKAGE_SOURCES:
        path = os.path.join(ROOT, name)
        if os.path.isdir(path):
            shutil.copytree(path, os.path.join(src, name),
                            ignore=shutil.ignore_patterns('__pycache__', '*.pyc'))
        elif os.path.exists(path):
            shutil.copy(path, os.path.join(src, name))
