"""
Read the model parameters from a ROS 2 params file (``cocpg: ros__parameters: ...``).

The same file the node takes with ``--ros-args --params-file``; the command-line tools read
it with PyYAML so that they need no ROS installation.
"""

from typing import Dict

from cocpg_core.errors import CocpgError
from cocpg_core.map_params import COEFFICIENT_NAMES, MapConfig
from cocpg_core.params import check_value as check_model_value, SPECS
from cocpg_ros.node_params import check_value, names, NODE_NAME, ROS_PARAMETERS
import yaml

# Parameters the node has besides the model's (cocpg_ros/node_params.py); the tools check
# them and otherwise ignore them.
NODE_ONLY_PARAMETERS = (names() - names(group='model')) | ROS_PARAMETERS


class ParamsFileError(CocpgError, ValueError):
    """A params file that cannot be used; the message names the file and the problem."""


def flatten(section: dict, prefix: str = '') -> Dict[str, object]:
    """Return nested mappings as ROS does: ``{'sync': {'enabled': x}}`` -> ``sync.enabled``."""
    out = {}
    for key, value in section.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out.update(flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def load_model_parameters(path: str, node_name: str = NODE_NAME) -> Dict[str, float]:
    """
    Return the model parameters set in the params file at ``path`` for ``node_name``.

    Sections for ``node_name``, ``/node_name`` and the wildcard ``/**`` are merged (the
    node's own section wins).  Values are validated against the model's ranges.

    Raises
    ------
    ParamsFileError
        For a missing or unreadable file, bad YAML, no section for the node, an unknown
        parameter name or a bad value.

    """
    merged = _node_section(path, node_name)
    out = {}
    for name, value in merged.items():
        if name in SPECS:
            try:
                out[name] = check_model_value(name, value)
            except ValueError as e:
                raise ParamsFileError(f'{path}: parameter {e}') from None
        elif name in ROS_PARAMETERS:
            continue
        elif name in NODE_ONLY_PARAMETERS:
            try:
                check_value(name, value)
            except ValueError as e:
                raise ParamsFileError(f'{path}: {e}') from None
        else:
            raise ParamsFileError(f'{path}: unknown parameter {name!r} for node {node_name!r}')
    return out


def load_map_config(path: str, node_name: str = NODE_NAME) -> MapConfig:
    """
    Return the output map the params file at ``path`` sets (defaults for what it leaves out).

    ``output_map``, ``harmonic.right_hip`` ... ``harmonic.left_knee``, ``harmonic.cadence``
    and ``harmonic.follow_cadence``; ParamsFileError names a bad one.
    """
    merged = _node_section(path, node_name)
    kwargs = {}
    if 'output_map' in merged:
        kwargs['kind'] = merged['output_map']
    if any(n in merged for n in COEFFICIENT_NAMES):
        defaults = MapConfig().coefficients
        kwargs['coefficients'] = tuple(merged.get(n, d) for n, d in
                                       zip(COEFFICIENT_NAMES, defaults))
        for n in COEFFICIENT_NAMES:
            if n in merged and not isinstance(merged[n], list):
                raise ParamsFileError(f'{path}: {n} must be a list of numbers, got '
                                      f'{merged[n]!r}')
    for key, name in (('cadence', 'harmonic.cadence'),
                      ('follow_cadence', 'harmonic.follow_cadence')):
        if name in merged:
            kwargs[key] = merged[name]
    try:
        return MapConfig(**kwargs)
    except ValueError as e:
        raise ParamsFileError(f'{path}: {e}') from None


def load_node_parameters(path: str, node_name: str = NODE_NAME) -> Dict[str, object]:
    """
    Return every parameter the node would take from the params file at ``path``, flattened.

    Its ``/**``, ``/<node_name>`` and ``<node_name>`` sections merged in that order, nested
    names flattened (``sync.phase_gain``).  Raises ParamsFileError naming the problem.
    """
    return _node_section(path, node_name)


def _node_section(path: str, node_name: str) -> Dict[str, object]:
    """Return the flattened parameters of ``node_name`` in the params file at ``path``."""
    try:
        with open(path, encoding='utf-8') as f:
            doc = yaml.safe_load(f)
    except OSError as e:
        raise ParamsFileError(f'{path}: cannot read params file: {e.strerror}') from None
    except yaml.YAMLError as e:
        raise ParamsFileError(f'{path}: not valid YAML: {e}') from None
    if not isinstance(doc, dict):
        raise ParamsFileError(f'{path}: expected a mapping "{node_name}: ros__parameters: ..."')
    merged = {}
    found = False
    for key in ('/**', f'/{node_name}', node_name):
        section = doc.get(key)
        if section is None:
            continue
        if not isinstance(section, dict) or not isinstance(
                section.get('ros__parameters'), dict):
            raise ParamsFileError(f'{path}: section {key!r} has no "ros__parameters" mapping')
        merged.update(flatten(section['ros__parameters']))
        found = True
    if not found:
        raise ParamsFileError(f'{path}: no section for node {node_name!r} '
                              f'(top-level keys: {", ".join(map(str, doc))})')
    return merged
