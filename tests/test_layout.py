"""
The layout of the house: the core imports without ROS, no module imports itself back.

``cocpg_core`` is the mathematics (numpy/scipy): it must import, and every one of its
modules must, on a machine without rclpy, message packages or rosbags.  No two modules of
the package import each other, directly or round a longer loop, at module level or inside
a function (a late import that hides a loop is still one).
"""

import ast
import os
import subprocess
import sys

import pytest
from support.paths import ROOT

PACKAGES = ('cocpg_core', 'cocpg_ros')
ROS_MODULES = ('rclpy', 'rosbags', 'mcap', 'sensor_msgs', 'std_msgs', 'diagnostic_msgs',
               'rcl_interfaces', 'lifecycle_msgs', 'trajectory_msgs', 'builtin_interfaces',
               'std_srvs')


def _modules(package):
    """Return ``{dotted name: path}`` of every module of ``package``."""
    out = {}
    base = os.path.join(ROOT, package)
    for folder, _, files in os.walk(base):
        for name in files:
            if not name.endswith('.py'):
                continue
            rel = os.path.relpath(os.path.join(folder, name), ROOT)[:-3].split(os.sep)
            if rel[-1] == '__init__':
                rel = rel[:-1]
            out['.'.join(rel)] = os.path.join(folder, name)
    return out


def _imports(module, path, known):
    """Return the modules of ``known`` that ``module`` (at ``path``) imports, anywhere."""
    is_pkg = path.endswith('__init__.py')
    here = module if is_pkg else module.rpartition('.')[0]
    got = set()
    for node in ast.walk(ast.parse(open(path).read(), path)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = here.split('.')
                base = '.'.join(parts[:len(parts) - node.level + 1])
                stem = base + ('.' + node.module if node.module else '')
            else:
                stem = node.module
            names = [stem] + [stem + '.' + a.name for a in node.names]
        else:
            continue
        for n in names:
            # the module itself, or the package it names (``from . import x``)
            while n and n not in known:
                n = n.rpartition('.')[0]
            if n and n != module:
                got.add(n)
    return got


@pytest.mark.core
def test_no_module_imports_itself_back():
    known = {}
    for p in PACKAGES:
        known.update(_modules(p))
    graph = {m: _imports(m, path, known) for m, path in known.items()}
    # A package's __init__ re-exporting its modules is not a loop with them: the edges
    # from a module to its own package are dropped.
    for m, deps in graph.items():
        graph[m] = {d for d in deps if not m.startswith(d + '.')}
    loops = []
    state = {}

    def visit(m, stack):
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                loops.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert not loops, 'import loops: ' + '; '.join(' -> '.join(lp) for lp in loops)


@pytest.mark.ros  # a fresh interpreter: a process
def test_the_core_imports_without_ros():
    # Every module of cocpg_core, in a fresh interpreter where the ROS modules cannot be
    # imported: an import of one of them anywhere at module level fails the test.
    mods = sorted(_modules('cocpg_core'))
    code = (
        'import importlib, sys\n'
        'class Block:\n'
        '    def find_spec(self, name, path=None, target=None):\n'
        f'        if name.split(".")[0] in {ROS_MODULES!r}:\n'
        '            raise ImportError("cocpg_core imported " + name)\n'
        'sys.meta_path.insert(0, Block())\n'
        f'for m in {mods!r}:\n'
        '    importlib.import_module(m)\n'
        f'bad = [m for m in sys.modules if m.split(".")[0] in {ROS_MODULES!r}]\n'
        'assert not bad, bad\n')
    res = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert len(mods) > 20  # the walk found the package


@pytest.mark.core
def test_every_exception_of_the_package_derives_from_its_one_base():
    # Control flow (a BaseException such as the signal handlers' StopRequested) aside.
    import importlib
    import inspect
    from cocpg_core.errors import CocpgError
    found = []
    for package in PACKAGES:
        for name in sorted(_modules(package)):
            mod = importlib.import_module(name)
            for obj in vars(mod).values():
                if (inspect.isclass(obj) and issubclass(obj, Exception)
                        and obj.__module__ == name):
                    found.append(obj)
    assert found, 'no exception classes found'
    bad = [f'{c.__module__}.{c.__name__}' for c in found if not issubclass(c, CocpgError)]
    assert not bad, bad
