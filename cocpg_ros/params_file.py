"""
ROS 2 params files (``cocpg: ros__parameters: ...``): checked, read and written in one place.

The node takes them with ``--ros-args --params-file``, the command-line tools with
``--params-file``.  Three parts:

- :func:`preflight` checks every file a node's command line names, before rcl parses it
  (``run_node`` calls it ahead of ``rclpy.init``): a file too big (``MAX_FILE_BYTES``), an
  array longer than any parameter takes (``MAX_ARRAY_LENGTH``), YAML that does not parse,
  a section without ``ros__parameters``, an array of mixed types, and a file that holds
  nothing for the node (empty, comments only, or only sections that match other nodes: rcl
  would take nothing from it without a word) are refused with one line naming the file and
  the problem.  rcl's own YAML reader takes minutes on a million-element array and gives a
  multi-line traceback for a syntax error, so those never reach it.
- :func:`load_node_parameters`, :func:`load_model_parameters`, :func:`load_map_config`
  read a file for the tools, with the same checks, the sections merged and nested names
  flattened.
- :func:`write_params_file` writes one (``cocpg fit``) against the node's parameter table.

Section names match as rcl matches them: a name without a leading ``/`` is taken from the
root, ``*`` stands for one name of the node's fully qualified name, ``**`` for any number.
"""

import datetime
import os
import re
from typing import Dict, List, Optional, Sequence, Tuple

from cocpg_core.errors import CocpgError
from cocpg_core.map_params import COEFFICIENT_NAMES, MapConfig
from cocpg_core.params import check_value as check_model_value, CocpgParams, PARAM_SPECS, SPECS
from cocpg_ros import node_params
from cocpg_ros.node_params import check_value, names, NODE_NAME, ROS_PARAMETERS
import yaml

# Parameters the node has besides the model's (cocpg_ros/node_params.py); the tools check
# them and otherwise ignore them.
NODE_ONLY_PARAMETERS = (names() - names(group='model')) | ROS_PARAMETERS
# A params file of the node is a few kB (config/cocpg.yaml: about 6 kB); 256 kB leaves room
# for comments and other nodes' sections and is parsed in milliseconds.
MAX_FILE_BYTES = 256 * 1024
# The longest array any parameter takes (the harmonic coefficients), with room for the
# arrays of other nodes' sections in a shared file.
MAX_ARRAY_LENGTH = 1024
SHOWN_MAX = 60  # characters of a value shown in a message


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


def shown(value, limit: int = SHOWN_MAX) -> str:
    """Return ``repr(value)`` cut to ``limit`` characters (a message stays one short line)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + '...'


# -- sections -------------------------------------------------------------------------------

def fully_qualified(node_name: str = NODE_NAME, namespace: str = '/') -> str:
    """Return ``/namespace/node_name`` as rcl writes it."""
    ns = '/' + namespace.strip('/')
    return (ns.rstrip('/') + '/' + node_name) if ns != '/' else '/' + node_name


def section_matches(key: str, fqn: str) -> bool:
    """Return True if the params-file section ``key`` applies to the node ``fqn`` (as rcl)."""
    tokens = [t for t in str(key).strip().split('/') if t]
    pattern = ''
    for t in tokens:
        if t == '**':
            pattern += '(/[^/]+)*'
        elif t == '*':
            pattern += '/[^/]+'
        else:
            pattern += '/' + re.escape(t)
    return bool(tokens) and re.fullmatch(pattern, fqn) is not None


def node_identity(args: Optional[Sequence[str]]) -> Tuple[str, str, List[str]]:
    """
    Return ``(node name, namespace, params files)`` from a command line's ``--ros-args``.

    ``-r __node:=NAME`` and ``-r __ns:=NS`` (also ``--remap``, and ``node:__node:=``) give
    the name and namespace; ``--params-file FILE`` the files, in order.
    """
    name, ns, files = NODE_NAME, '/', []
    ros = False
    tokens = list(args or [])
    i = 0
    while i < len(tokens):
        t = tokens[i]
        if t == '--ros-args':
            ros = True
        elif t == '--':
            ros = False
        elif ros and t in ('--params-file',) and i + 1 < len(tokens):
            files.append(tokens[i + 1])
            i += 1
        elif ros and t in ('-r', '--remap') and i + 1 < len(tokens):
            rule = tokens[i + 1].split(':', 1)[-1] if tokens[i + 1].count(':=') == 1 and \
                tokens[i + 1].index(':') < tokens[i + 1].index(':=') else tokens[i + 1]
            if rule.startswith('__node:='):
                name = rule.split(':=', 1)[1]
            elif rule.startswith('__ns:='):
                ns = rule.split(':=', 1)[1]
            i += 1
        i += 1
    return name, ns, files


# -- reading --------------------------------------------------------------------------------

def _problem(e: yaml.YAMLError) -> str:
    """Return a YAML error in one line: what and where."""
    what = getattr(e, 'problem', None) or str(e).splitlines()[0]
    mark = getattr(e, 'problem_mark', None)
    where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark is not None else ''
    return f'not valid YAML: {what}{where}'


def _read_yaml(path: str):
    """Return the YAML document of ``path``, checked for size, or raise ParamsFileError."""
    try:
        if os.path.isdir(path):
            raise ParamsFileError(f'{path}: is a directory, not a params file')
        size = os.path.getsize(path)
        if size > MAX_FILE_BYTES:
            raise ParamsFileError(f'{path}: {size} bytes, more than a params file may have '
                                  f'({MAX_FILE_BYTES} bytes)')
        with open(path, 'rb') as f:
            data = f.read()
    except OSError as e:
        raise ParamsFileError(f'{path}: cannot read params file: '
                              f'{e.strerror or e}') from None
    if b'\0' in data:
        raise ParamsFileError(f'{path}: not a text file (it holds NUL bytes)')
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as e:
        raise ParamsFileError(f'{path}: not UTF-8 text (byte {e.start})') from None
    try:
        return yaml.load(text, Loader=_ParamsLoader)  # noqa: S506 - a safe loader, below
    except yaml.YAMLError as e:
        raise ParamsFileError(f'{path}: {_problem(e)}') from e


class _ParamsLoader(yaml.SafeLoader):
    """
    YAML's safe loader, plus the tuples of the files ``ros2 launch`` writes.

    launch_ros writes a node's ``parameters=[{...}]`` into a temporary params file with
    ``yaml.dump``, whose arrays are ``!!python/tuple``; rcl reads them as arrays, so do we.
    """


_ParamsLoader.add_constructor('tag:yaml.org,2002:python/tuple',
                              lambda loader, node: loader.construct_sequence(node))


def _check_values(path: str, key: str, params: dict, prefix: str = '') -> None:
    """Refuse arrays rcl cannot take: too long, of mixed types, of mappings."""
    for name, value in params.items():
        full = f'{prefix}{name}'
        if isinstance(value, dict):
            _check_values(path, key, value, full + '.')
        elif isinstance(value, list):
            if not value and full in node_params.PARAMS:
                # rcl takes [] as a parameter of no type ("not initialized"): say what fits.
                try:
                    check_value(full, value)
                except ValueError as e:
                    raise ParamsFileError(f'{path}: {key}: an empty array: {e}') from None
            if len(value) > MAX_ARRAY_LENGTH:
                raise ParamsFileError(f'{path}: {key}: {full} has {len(value)} values; no '
                                      f'parameter takes more than {MAX_ARRAY_LENGTH}')
            kinds = {'bool' if isinstance(v, bool) else 'integer' if isinstance(v, int) else
                     'double' if isinstance(v, float) else 'string' if isinstance(v, str)
                     else type(v).__name__ for v in value}
            if len(kinds) > 1 or kinds - {'bool', 'integer', 'double', 'string'}:
                raise ParamsFileError(
                    f'{path}: {key}: {full} = {shown(value)} mixes {", ".join(sorted(kinds))}; '
                    'an array holds one type (write 2.0, not 2, in an array of doubles)')


def _sections(path: str, doc) -> Dict[str, dict]:
    """Return the sections of a params file, each checked to have ``ros__parameters``."""
    if doc is None:
        raise ParamsFileError(f'{path}: the file is empty (or only comments): it sets no '
                              f'parameter')
    if not isinstance(doc, dict):
        raise ParamsFileError(f'{path}: expected a mapping "{NODE_NAME}: ros__parameters: '
                              f'...", got {type(doc).__name__} {shown(doc)}')
    out = {}
    for key, section in doc.items():
        if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'),
                                                           dict):
            raise ParamsFileError(f'{path}: section {str(key)!r} has no "ros__parameters" '
                                  'mapping')
        _check_values(path, str(key), section['ros__parameters'])
        out[str(key)] = section
    return out


def matching_sections(path: str, node_name: str = NODE_NAME, namespace: str = '/',
                      doc=None) -> List[str]:
    """
    Return the sections of the file at ``path`` that apply to the node, in the file's order.

    Raises ParamsFileError for every problem of :func:`preflight`, and when no section
    applies (naming the sections found and the ones that would).  ``doc``: the file's
    YAML, if read already.
    """
    sections = _sections(path, _read_yaml(path) if doc is None else doc)
    fqn = fully_qualified(node_name, namespace)
    keys = [k for k in sections if section_matches(k, fqn)]
    if not keys:
        found = ', '.join(repr(k) for k in sections) or 'none'
        want = "'/**'" + (f", '{fqn}'" if namespace.strip('/') else
                          f", '{node_name}', '{fqn}'")
        raise ParamsFileError(f'{path}: no section for node {node_name!r} ({fqn}), so it '
                              f'would set nothing: the sections found are {found}; it needs '
                              f'one named {want}')
    return keys


def preflight(args: Optional[Sequence[str]], node_name: str = NODE_NAME) -> None:
    """Check every ``--params-file`` of a command line for the node it starts (see above)."""
    name, ns, files = node_identity(args)
    if node_name != NODE_NAME and name == NODE_NAME:
        name = node_name
    for path in files:
        matching_sections(path, name, ns)


def load_node_parameters(path: str, node_name: str = NODE_NAME) -> Dict[str, object]:
    """
    Return every parameter the node would take from the params file at ``path``, flattened.

    The sections that apply to ``node_name`` (at the root namespace) are merged, the
    wildcards first and the node's own last (as rcl), nested names flattened
    (``sync.phase_gain``).  Raises ParamsFileError naming the problem.  Not rclpy's
    ``parameter_dict_from_yaml_file``: it turns every value into text and reads it back, so
    ``1e-05`` and ``[2, 2.5]`` come back as strings.
    """
    doc = _read_yaml(path)
    sections = _sections(path, doc)
    keys = matching_sections(path, node_name, doc=doc)
    merged = {}
    for key in sorted(keys, key=lambda k: '*' not in k):  # stable: the file's order within
        merged.update(flatten(sections[key]['ros__parameters']))
    return merged


def load_model_parameters(path: str, node_name: str = NODE_NAME) -> Dict[str, float]:
    """
    Return the model parameters set in the params file at ``path`` for ``node_name``.

    Every parameter is checked: the model's against their ranges, the node's against its
    table.  Raises ParamsFileError for a missing or unreadable file, bad YAML, no section
    for the node, an unknown parameter name or a bad value.
    """
    merged = load_node_parameters(path, node_name)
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
    merged = load_node_parameters(path, node_name)
    kwargs = {}
    if 'output_map' in merged:
        kwargs['kind'] = merged['output_map']
    if any(n in merged for n in COEFFICIENT_NAMES):
        defaults = MapConfig().coefficients
        for n in COEFFICIENT_NAMES:
            if n in merged and not isinstance(merged[n], list):
                raise ParamsFileError(f'{path}: {n} must be a list of numbers, got '
                                      f'{shown(merged[n])}')
        kwargs['coefficients'] = tuple(merged.get(n, d) for n, d in
                                       zip(COEFFICIENT_NAMES, defaults))
    for key, name in (('cadence', 'harmonic.cadence'),
                      ('follow_cadence', 'harmonic.follow_cadence')):
        if name in merged:
            kwargs[key] = merged[name]
    try:
        return MapConfig(**kwargs)
    except ValueError as e:
        raise ParamsFileError(f'{path}: {e}') from None


# -- writing --------------------------------------------------------------------------------

def yaml_float(value: float) -> str:
    """
    Return ``value`` as a YAML float that YAML 1.1 readers (PyYAML, ROS) read back exactly.

    ``repr`` writes ``3e-05``, which YAML 1.1 reads as a string: the mantissa needs a point.
    """
    text = repr(float(value))
    if 'e' in text and '.' not in text.split('e')[0]:
        mantissa, exponent = text.split('e')
        text = f'{mantissa}.0e{exponent}'
    return text


def yaml_value(value) -> str:
    """Return a float, a list of floats or a plain word as YAML (floats: :func:`yaml_float`)."""
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(yaml_float(v) for v in value) + ']'
    return yaml_float(value)


def write_params_file(params: CocpgParams, path: str, comment: str = '',
                      extra: Optional[Dict[str, Tuple[float, str]]] = None) -> None:
    """
    Write ``params`` as a ROS params file for node ``cocpg`` (every model parameter).

    ``extra``: node parameters to add, ``{name: (value, comment)}``; each is checked against
    the node's parameter table (cocpg_ros/node_params.py), so a file this writes always
    loads (ValueError names a bad one).
    """
    for name, (value, _) in (extra or {}).items():
        if name not in node_params.PARAMS or node_params.PARAMS[name].group == 'model':
            raise ValueError(f'write_params_file: {name!r} is not a node parameter')
        node_params.check_value(name, value)
    lines = ['# COCPG parameters written by cocpg fit ' +
             datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')]
    lines += [f'# {c}' for c in comment.splitlines()]
    lines += ['cocpg:', '  ros__parameters:']
    values = params.as_dict()
    for spec in PARAM_SPECS:
        lines.append(f'    {spec.name}: {yaml_float(values[spec.name])}    # {spec.unit}')
    for name, (value, note) in (extra or {}).items():
        lines.append(f'    {name}: {yaml_value(value)}    # {note}')
    with open(path, 'w', encoding='utf-8') as f:
        f.write('\n'.join(lines) + '\n')
