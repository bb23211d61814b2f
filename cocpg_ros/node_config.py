"""
The validation of the node's parameters, one function for cocpg_node and ``cocpg simulate``.

:func:`validate` takes ``value(name)`` (the value a parameter would have) and returns what
the node uses, or raises :class:`ConfigError` saying what is wrong and what is allowed:
the model's ranges, the arrays (cocpg_ros/node_params.py), limits in order, the standing
pose inside them, a shape with a locked gait (``calibrate``), the sync's joint a hip,
``start_pose``, and the output map's curve inside the position limits.  The node calls it
at start and for every live change (cocpg_ros/cocpg_node.py); ``cocpg simulate`` for its
``--params-file`` (:func:`validate_params_file`), so both accept and refuse the same files
with the same messages.  No ROS import: the command-line tools use it without a ROS install.
"""

import math
from typing import Callable, Dict, List, Optional

from cocpg_core.errors import CocpgError
from cocpg_core.limits import JOINTS, Limits
from cocpg_core.params import CocpgParams, PARAM_SPECS, SHAPE_NAMES
from cocpg_core.sync import SYNC_SPECS, SyncConfig
from cocpg_ros.map_config import node_map_config
from cocpg_ros.node_params import check_array, ordered, PARAMS, START_POSES

DEG = math.pi / 180.0
SYNC_PREFIX = 'sync.'


class ConfigError(CocpgError, ValueError):
    """A parameter value the node cannot start with; the message names it."""


def sync_config(value: Callable, joint_names: List[str]) -> dict:
    """Validate the sync parameters (``value(name)`` gives each); raise ValueError."""
    cfg = SyncConfig(both_hips=bool(value(SYNC_PREFIX + 'both_hips')),
                     rest_pose=value(SYNC_PREFIX + 'rest_pose'),
                     **{s.name: float(value(SYNC_PREFIX + s.name)) for s in SYNC_SPECS})
    joint = value(SYNC_PREFIX + 'joint')
    if joint not in joint_names[:2]:
        raise ValueError(f'sync.joint must be a hip: {joint_names[0]!r} or '
                         f'{joint_names[1]!r}, got {joint!r}')
    return {'config': cfg, 'enabled': bool(value(SYNC_PREFIX + 'enabled')), 'joint': joint}


def validate(value: Callable, joint_names: List[str], calibrate: Optional[Callable] = None,
             changes: Optional[dict] = None, cancelled: tuple = (),
             departure: Optional[CocpgParams] = None) -> dict:
    """
    Validate the parameters ``value(name)`` gives; return what the node uses.

    ``calibrate(shape)`` makes sure the shape's locked cycle is known (RuntimeError: it has
    none; one of ``cancelled``: a stop cancelled it).  ``changes``: the live change being
    checked (the map's curve is checked only when the map or a knob changes, or at start).
    ``departure``: the knobs' departure accepted last (cocpg_ros/map_config.py; None at
    start: the parameters now).
    """
    changes = changes or {}
    try:
        params = CocpgParams(**{s.name: value(s.name) for s in PARAM_SPECS})
    except ValueError as e:
        raise ConfigError(str(e)) from None
    try:
        arrays = {name: check_array(name, value(name)) for name in ordered('double_array')}
    except ValueError as e:
        raise ConfigError(str(e)) from None
    pl = arrays['position_limits']
    try:
        limits = Limits(lower=tuple(pl[0::2]), upper=tuple(pl[1::2]),
                        max_velocity=tuple(arrays['max_velocity']),
                        max_acceleration=tuple(arrays['max_acceleration']))
    except ValueError as e:
        raise ConfigError(str(e)) from None
    for j, joint in enumerate(JOINTS):
        pose = arrays['standing_pose'][j] * DEG
        if not limits.lower[j] <= pose <= limits.upper[j]:
            raise ConfigError(f'standing_pose of {joint} ({arrays["standing_pose"][j]:g} '
                              f'deg) is outside its position_limits')
    if calibrate is not None:
        try:
            calibrate(params.shape)
        except cancelled as e:
            raise ConfigError(f'not applied: {e}') from None
        except RuntimeError as e:
            raise ConfigError(f'shape {dict(zip(SHAPE_NAMES, params.shape))} gives no '
                              f'locked gait: {e}') from None
    try:
        sync = sync_config(value, joint_names)
    except ValueError as e:
        raise ConfigError(str(e)) from None
    try:
        output_map = node_map_config(value, changes, limits, params, departure)
    except ValueError as e:
        raise ConfigError(str(e)) from None
    start_pose = value('start_pose')
    if start_pose not in START_POSES:
        raise ConfigError(f'start_pose must be one of {", ".join(START_POSES)}, got '
                          f'{start_pose!r}')
    return {'params': params, 'limits': limits, 'transition_time':
            float(value('transition_time')), 'standing_pose': arrays['standing_pose'],
            'perturbation': arrays['perturbation'], 'sync': sync,
            'output_map': output_map, 'start_pose': start_pose}


def file_values(merged: Dict[str, object]) -> Callable:
    """Return ``value(name)`` for a params file's parameters, defaults for the rest."""
    def value(name):
        v = merged.get(name, PARAMS[name].declared_default)
        kind = PARAMS[name].kind
        if kind == 'double' and isinstance(v, int) and not isinstance(v, bool):
            return float(v)  # as the node takes a whole number for a double
        return v
    return value


def validate_params_file(path: str, calibrate: Optional[Callable] = None) -> dict:
    """
    Validate the params file at ``path`` as the node validates it at start.

    Raises ParamsFileError (cocpg_ros/params_file.py) for a file that cannot be read, and
    ConfigError (its message prefixed with the file) for values the node would refuse.
    """
    from cocpg_ros.params_file import load_model_parameters, load_node_parameters
    load_model_parameters(path)  # unknown names, types and ranges, as the tools check them
    value = file_values(load_node_parameters(path))
    try:
        names_ = value('joint_names')
        return validate(value, list(names_), calibrate)
    except ConfigError as e:
        raise ConfigError(f'{path}: {e}') from None
