"""
The suite's two parts, and the checks that keep a process test out of the core part.

``scripts/run test`` runs the tests marked ``ros`` (they start nodes or tools as processes,
talk over DDS, or time a real-time loop) in the foreground, and the rest, the core part, beside
them at the lowest CPU priority.  A process test left in the core part would run at nice 19
beside the timed tests and flake, so two checks hold the marks to what the tests do:

* At collection: in a module that can start processes (its source imports ``subprocess`` or
  ``multiprocessing``, calls ``os.fork``/``os.system``/``os.spawn*``/``os.exec*``, or imports a
  module of ``tests/support`` that does), every test carries ``ros`` or ``core`` (it starts
  none); a test with neither, or with both, is a collection error naming it.
* At run time: a test not marked ``ros`` that starts a process (an audit hook sees every
  ``subprocess.Popen``, ``os.fork``, ``os.posix_spawn``, ``os.exec*``, ``os.spawn*`` and
  ``os.system`` of this interpreter, whatever helper makes it) fails, naming the command.
  The hook refuses the start, and the test fails even if it catches the error.  Only the
  starts of ``ALLOWED_STARTERS`` (a library look-up, the linter's pool) are let through.

The marks are the modules' own: ``pytestmark = pytest.mark.ros`` for a module,
``@pytest.mark.ros`` / ``@pytest.mark.core`` / ``@pytest.mark.slow`` for a test.
"""

import ast
import os
import re
import sys

import pytest

SUPPORT = os.path.dirname(os.path.abspath(__file__))
# What in a module's source can start a process.
_STARTS = re.compile(r'^\s*(import|from)\s+(subprocess|multiprocessing)\b'
                     r'|\bos\.(fork|forkpty|system|posix_spawnp?|spawn\w*|exec\w*)\s*\(',
                     flags=re.M)

# The audit events of a process start (https://docs.python.org/3/library/audit_events.html).
SPAWN_EVENTS = frozenset({'subprocess.Popen', 'os.fork', 'os.forkpty', 'os.posix_spawn',
                          'os.exec', 'os.spawn', 'os.system'})


def _read(path):
    with open(path, encoding='utf-8') as f:
        return f.read()


def _support_modules(source):
    """Return the names of the ``support`` modules that ``source`` imports."""
    names = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module:
            parts = node.module.split('.')
            if parts[0] == 'support':
                names |= ({parts[1]} if len(parts) > 1 else {a.name for a in node.names})
        elif isinstance(node, ast.Import):
            names |= {a.name.split('.')[1] for a in node.names
                      if a.name.startswith('support.')}
    return names


def process_support_modules(folder=SUPPORT):
    """Return the names of the modules of ``tests/support`` that can start processes."""
    found = set()
    sources = {os.path.splitext(n)[0]: _read(os.path.join(folder, n))
               for n in os.listdir(folder) if n.endswith('.py') and n != '__init__.py'}
    todo = {n for n, s in sources.items() if _STARTS.search(s)}
    while todo:
        found |= todo
        todo = {n for n, s in sources.items() if n not in found and _support_modules(s) & found}
    return found


def starts_processes(source, helpers):
    """Whether a test module of this ``source`` can start processes (``helpers``: see above)."""
    return bool(_STARTS.search(source)) or bool(_support_modules(source) & helpers)


def unmarked_process_tests(items, helpers):
    """Return ``(nodeid, what is wrong)`` for the tests that break the collection rule."""
    hinted = {}
    wrong = []
    for item in items:
        path = str(item.fspath)
        if path not in hinted:
            hinted[path] = starts_processes(_read(path), helpers)
        ros = item.get_closest_marker('ros') is not None
        core = item.get_closest_marker('core') is not None
        if ros and core:
            wrong.append((item.nodeid, 'is marked both ros and core'))
        elif hinted[path] and not (ros or core):
            wrong.append((item.nodeid, 'is in a module that starts processes and is marked '
                                       'neither ros (it starts processes, talks DDS or times a '
                                       'loop) nor core (it does none of that)'))
    return wrong


# The process starts let through in any test: the standard library's look-up of a shared
# library (``ctypes.util.find_library`` runs ``ldconfig -p``, as an import of
# ``cocpg_ros.fixed_rate`` does) and flake8's pool of checker processes (tests/test_lint.py).
ALLOWED_STARTERS = (os.path.join('ctypes', 'util.py'), os.path.join('flake8', 'checker.py'))


def _allowed_starter():
    """Whether the process start being audited comes from one of ``ALLOWED_STARTERS``."""
    frame = sys._getframe(2)
    while frame is not None:
        if frame.f_code.co_filename.endswith(ALLOWED_STARTERS):
            return True
        frame = frame.f_back
    return False


class ProcessGuard:
    """The run-time check: a test not marked ``ros`` may start no process."""

    def __init__(self):
        self.item = None     # the test running now if it is not marked ros
        self.started = []    # what it tried to start
        sys.addaudithook(self._hook)

    def _hook(self, event, args):
        if self.item is None or event not in SPAWN_EVENTS or _allowed_starter():
            return
        what = f'{event} {args[1] if event == "subprocess.Popen" else args[0]!r}'[:200]
        self.started.append(what)
        raise RuntimeError(f'{self.item.nodeid} is not marked ros and starts a process '
                           f'({what}): mark it @pytest.mark.ros, or its module '
                           'pytestmark = pytest.mark.ros')

    @pytest.hookimpl(wrapper=True, tryfirst=True)
    def pytest_runtest_protocol(self, item, nextitem):
        self.item = None if item.get_closest_marker('ros') else item
        self.started = []
        try:
            return (yield)
        finally:
            self.item = None

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_makereport(self, item, call):
        report = yield
        if self.started and self.item is item and report.outcome != 'failed':
            report.outcome = 'failed'
            report.longrepr = (f'{item.nodeid} is not marked ros and started a process '
                               f'({"; ".join(self.started)}): mark it @pytest.mark.ros, '
                               'or its module pytestmark = pytest.mark.ros')
        if self.item is item:
            self.started = []
        return report


def report_unmarked(config, items):
    """Report each test that breaks the collection rule as a collection error naming it."""
    for nodeid, wrong in unmarked_process_tests(items, process_support_modules()):
        config.hook.pytest_collectreport(report=pytest.CollectReport(
            nodeid, 'failed', f'{nodeid} {wrong} (tests/support/markers.py)', []))
