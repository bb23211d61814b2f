"""
The generator node's parameters: declared from the table, validated, handed to the sample thread.

:class:`NodeParameters` is a part of :class:`cocpg_ros.cocpg_node.CocpgNode` (a mixin of its
methods, on the executor thread): every parameter declared from cocpg_ros/node_params.py
with its descriptor, the on-set check of a change against the values accepted last
(cocpg_ros/node_config.py, the same validation ``cocpg simulate`` uses), the calibration of
a new shape (cocpg_ros/calibration.py, cancelled by a stop), and the post-set hand-over of
the accepted configuration to the sample thread (``_apply_config``, through the hand-off).
"""

import math
from typing import List

from cocpg_core.limits import widenings
from cocpg_ros.calibration import CalibrationCancelled
from cocpg_ros.node_config import ConfigError, validate
from cocpg_ros.node_params import NODE_NAME, NODE_PARAMS
from cocpg_ros.ros_params import declare_table
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter

# start_pose and allow_widening_limits are rows of the table; both read-only: they decide
# what may happen live, so nothing live may change them.  Limits may only narrow live.
LIMIT_NAMES = ('position_limits', 'max_velocity', 'max_acceleration')


def _as_doubles(param: Parameter) -> Parameter:
    """Turn a whole number sent to a double parameter into a double (ros2 param set x 2)."""
    if param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    if param.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in param.value])
    return param


class NodeParameters:
    """The parameter methods of the generator node (see the module docstring)."""

    def _accept_integer_overrides(self):
        # rclpy rejects a whole number given for a double parameter at declaration ("expected
        # DOUBLE got INTEGER"); a params file with "omega: 1" deserves better.  The overrides
        # live in Node._parameter_overrides (rclpy 7, Jazzy).
        overrides = getattr(self, '_parameter_overrides', None)
        if isinstance(overrides, dict):
            for name in list(overrides):
                if name in self._double_names | self._array_names:
                    overrides[name] = _as_doubles(overrides[name])

    def _declare(self):
        # Every parameter, with its descriptor, from the one table (cocpg_ros/node_params.py).
        declare_table(self, NODE_PARAMS)

    def _check_overrides(self):
        overrides = getattr(self, '_parameter_overrides', {}) or {}
        unknown = sorted(n for n in overrides if not self.has_parameter(n)
                         and not n.startswith('qos_overrides.'))
        if unknown:
            raise ConfigError(f'unknown parameter(s) for node {NODE_NAME!r}: '
                              f'{", ".join(unknown)}; known: '
                              f'{", ".join(sorted(self._parameters))}')
        names = self.get_parameter('joint_names').value
        if len(names) != 4 or len(set(names)) != 4 or not all(names):
            raise ConfigError(f'joint_names needs 4 distinct non-empty names, got {names!r}')

    def _config_from(self, changes: dict) -> dict:
        """Validate the parameters with ``changes`` applied; return what the node uses."""
        def value(name):
            return changes[name] if name in changes else self.get_parameter(name).value

        # One validation for the node and cocpg simulate (cocpg_ros/node_config.py).
        return validate(value, self.joint_names_param(), self._calibrate, changes,
                        cancelled=(CalibrationCancelled,),
                        departure=self._departure())

    def _departure(self):
        """Return the knobs' departure accepted last (None while the node is being built)."""
        accepted = getattr(self, '_accepted', None)
        return None if accepted is None else accepted['output_map'].departure

    def joint_names_param(self) -> List[str]:
        """Return the (read-only) joint names."""
        return list(self.get_parameter('joint_names').value)

    def _calibrate(self, shape) -> None:
        """
        Make sure the locked cycle of ``shape`` is known (0.1 s to 8 s for a new shape).

        In the worker process once the node runs (cocpg_ros/calibration.py: done in this
        process it would hold the GIL and delay the sample thread by milliseconds), here
        before.  A stop cancels it (CalibrationCancelled).
        """
        sampler = getattr(self, '_sampler', None)
        self._calibrations.ensure(shape, in_worker=sampler is not None and sampler.running)

    def _pre_set(self, parameters: List[Parameter]) -> List[Parameter]:
        return [_as_doubles(p) if p.name in self._double_names | self._array_names else p
                for p in parameters]

    def _on_set(self, parameters: List[Parameter]) -> SetParametersResult:
        changes = {}
        for p in parameters:
            if p.name in self._array_names and p.type_ != Parameter.Type.DOUBLE_ARRAY:
                return SetParametersResult(successful=False, reason=(
                    f'{p.name} must be an array of doubles, got {p.type_.name}'))
            if p.name in self._double_names and not math.isfinite(float(p.value)):
                return SetParametersResult(successful=False, reason=f'{p.name} must be finite')
            changes[p.name] = p.value
        try:
            self._pending = self._config_from(changes)
        except ConfigError as e:
            self._pending = None
            return SetParametersResult(successful=False, reason=str(e))
        wider = self._widened(changes, self._pending['limits'])
        if wider:
            self._pending = None
            return SetParametersResult(successful=False, reason=wider)
        return SetParametersResult(successful=True)

    def _widened(self, changes: dict, limits) -> str:
        """Return why ``limits`` may not replace those in force live ('' if they may)."""
        if not any(n in changes for n in LIMIT_NAMES):
            return ''
        if self.get_parameter('allow_widening_limits').value:
            return ''
        wider = widenings(self._accepted['limits'], limits)
        if not wider:
            return ''
        return ('live changes may only narrow the limits: ' + '; '.join(wider) + '. Widening '
                'needs a restart with a params file (or allow_widening_limits: true at start, '
                'for bench work)')

    def _post_set(self, parameters: List[Parameter]) -> None:
        cfg, self._pending = self._pending, None
        if cfg is None:
            return
        # Accepted: the sample thread applies it before its next sample; the answer of the
        # set call waits for that (a command posted, not called: an accepted change is never
        # taken back).
        self._accepted = cfg
        applied = self._commands.post(self._apply_config, cfg)
        self._sync.apply(cfg['sync'])
        # One line per burst of changes (a tuning script may set hundreds a second).
        self._outlet.burst('parameters changed', {p.name: p.value for p in parameters})
        if not applied.wait(self._commands.timeout_s):
            self.get_logger().warning('the sample thread has not applied the parameters yet')

    def _apply_config(self, cfg: dict) -> None:
        """Apply a validated configuration to the reference (the sample thread)."""
        ref = self._ref
        ref.limits = cfg['limits']
        ref.standing_pose = tuple(cfg['standing_pose'])
        ref.set_transition_time(cfg['transition_time'])
        ref.set_params(cfg['params'])
        ref.set_output_map(cfg['output_map'])
        self._perturbation = cfg['perturbation']

    # -- the hand-off to the sample thread (cocpg_ros/handoff.py) --------------------------
