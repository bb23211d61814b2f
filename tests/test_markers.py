"""The suite's marks (tests/support/markers.py): a process test left unmarked fails loudly."""

import os
import re

import pytest
from support.paths import ROOT

pytest_plugins = ['pytester']

CONFTEST = os.path.join(ROOT, 'tests', 'conftest.py')
PROCESS_TEST = 'import subprocess\n\n\n{mark}def test_runs_true():\n    subprocess.run(["true"])\n'


@pytest.fixture
def suite(pytester):
    """Return a suite in a temporary folder with this suite's conftest.py and pytest.ini."""
    with open(CONFTEST, encoding='utf-8') as f:
        pytester.makeconftest(f.read())
    with open(os.path.join(ROOT, 'pytest.ini'), encoding='utf-8') as f:
        pytester.makeini(f.read().replace('testpaths = tests', ''))
    return pytester


def test_a_test_that_can_start_processes_without_a_mark_is_a_collection_error(suite):
    suite.makepyfile(
        test_plain=PROCESS_TEST.format(mark=''),
        test_helper=('from support.ros_helpers import node_env\n\n\n'
                     'def test_uses_a_node_env():\n    assert node_env()\n'),
        test_both=PROCESS_TEST.format(mark='@pytest.mark.ros\n@pytest.mark.core\n')
        .replace('import subprocess\n', 'import subprocess\n\nimport pytest\n'),
        test_marked=('import subprocess\n\nimport pytest\n\npytestmark = pytest.mark.ros\n\n\n'
                     'def test_runs_true():\n    subprocess.run(["true"])\n'),
        test_core=PROCESS_TEST.format(mark='@pytest.mark.core\n')
        .replace('import subprocess\n', 'import subprocess\n\nimport pytest\n'),
        test_unrelated='def test_adds():\n    assert 1 + 1 == 2\n',
    )
    # -m ros deselects the unmarked tests, and still their marks are checked.
    result = suite.runpytest_inprocess('--collect-only', '-q', '-m', 'ros')
    assert result.ret == pytest.ExitCode.INTERRUPTED
    out = result.stdout.str()
    result.stdout.fnmatch_lines(['*3 errors during collection*'])
    assert re.search(r'test_plain.py::test_runs_true is in a module that starts processes '
                     r'and is marked\s+neither ros', out), out
    assert 'test_helper.py::test_uses_a_node_env is in a module that starts processes' in out
    assert 'test_both.py::test_runs_true is marked both ros and core' in out
    for fine in ('test_marked.py', 'test_core.py', 'test_unrelated.py'):
        assert f'ERROR collecting {fine}' not in out, out


@pytest.mark.ros
def test_a_test_not_marked_ros_that_starts_a_process_fails_naming_it(suite, monkeypatch):
    monkeypatch.setenv('PYTHONPATH', os.pathsep.join([ROOT, os.path.join(ROOT, 'tests')]))
    # No import of subprocess in the source: only the run-time check can see these.
    suite.makepyfile(test_hidden=(
        'import importlib\n\nimport pytest\n\n'
        'def run(cmd):\n    return importlib.import_module("sub" + "process").run(cmd)\n\n\n'
        'def test_unmarked():\n    run(["true"])\n\n\n'
        '@pytest.mark.core\ndef test_core_and_swallows_the_error():\n'
        '    try:\n        run(["true"])\n    except Exception:\n        pass\n\n\n'
        '@pytest.mark.ros\ndef test_marked_ros():\n    assert run(["true"]).returncode == 0\n'))
    result = suite.runpytest_subprocess('-q', '-p', 'no:cacheprovider')
    result.assert_outcomes(passed=1, failed=2, errors=0)
    out = result.stdout.str()
    for name in ('test_unmarked', 'test_core_and_swallows_the_error'):
        assert f'test_hidden.py::{name} is not marked ros and start' in out, out
    assert "['true']" in out
