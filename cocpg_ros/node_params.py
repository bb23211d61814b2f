"""
Every parameter of the generator node, in one declarative table.

Like ``cocpg_core.params.PARAM_SPECS`` for the model (and generate_parameter_library's YAML
for ros2_control controllers), each row says a parameter's name, type, default, range,
unit, meaning, whether it is read-only, and, for arrays, their length and layout.  From this
table the node declares its parameters and their descriptors (cocpg_ros/ros_params.py) and
checks arrays, the params-file tools accept and check the node's parameters
(cocpg_ros/params_file.py) and write them (cocpg_ros/evaluation.py), and the tests check
that docs/NODE.md and config/cocpg.yaml hold exactly these parameters with these defaults
(tests/test_node_params.py).  Adding a parameter is one row here plus its use.

No ROS import here: the command-line tools read params files without a ROS install.
"""

from dataclasses import dataclass
import math
from typing import Callable, Dict, Optional, Sequence, Tuple

from cocpg_core.limits import (ACCELERATION_RANGE, DEFAULT_LIMITS, JOINTS, POSITION_RANGE,
                               VELOCITY_RANGE)
from cocpg_core.map_params import (CADENCE_RANGE, check_coefficients, COEFFICIENT_NAMES,
                                   DEFAULT_CADENCE, default_coefficients, FOLLOW_RANGE,
                                   OUTPUT_MAPS)
from cocpg_core.params import PARAM_SPECS
from cocpg_core.reference import DEFAULT_STANDING_POSE
from cocpg_core.sync import SYNC_SPECS

# The preview's ranges (cocpg_ros/trajectory.py keeps its own copy: no ROS import here).
TRAJECTORY_RATE_RANGE = (1, 500)  # Hz
HORIZON_RANGE = (0.01, 2.0)  # s
STEP_RANGE = (0.001, 0.1)  # s

NODE_NAME = 'cocpg'
KINDS = ('double', 'integer', 'bool', 'string', 'double_array', 'string_array')
PER_JOINT = 'per joint: ' + ', '.join(JOINTS)
# Largest perturbation component (model coordinates): the paper's pulse of 45 fits; larger
# ones only take the model further from the cycle, where the output limits then act.
MAX_PULSE = 50.0
# start_pose's values (cocpg_ros/start_pose.py, which checks it has the same).
START_POSES = ('standing', 'measured')


@dataclass(frozen=True)
class NodeParam:
    """
    One node parameter.

    ``low``/``high`` bound a number, or each element of a ``double_array`` (rclpy enforces
    them for numbers through the descriptor; :func:`check_array` for arrays).  An array's
    ``length`` is fixed, or None with ``check`` (a function that returns the checked values
    or raises ValueError saying what is allowed) for arrays whose length varies.  ``group``
    is ``model`` (the COCPG's, cocpg_core.params), ``sync`` (the sync with the wearer),
    ``map`` (the output map) or ``node``.  An array's ``default`` is kept as a tuple, so
    that no user of the table can change it; :attr:`declared_default` is the list ROS
    declares.
    """

    name: str
    kind: str
    default: object
    description: str
    unit: str = ''
    low: Optional[float] = None
    high: Optional[float] = None
    read_only: bool = False
    length: Optional[int] = None
    layout: str = ''
    group: str = 'node'
    check: Optional[Callable] = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f'{self.name}: kind {self.kind!r} is not one of {KINDS}')
        if self.kind.endswith('_array'):
            object.__setattr__(self, 'default', tuple(self.default))
        if self.kind.endswith('_array') and self.length is not None and \
                len(self.default) != self.length:
            raise ValueError(f'{self.name}: default has {len(self.default)} values, '
                             f'length says {self.length}')

    @property
    def text(self) -> str:
        """Return the description a user sees in ``ros2 param describe``."""
        out = self.description
        if self.unit:
            out += f' ({self.unit})'
        if self.layout:
            out += f'; {self.length} values, {self.layout}' if self.length else \
                f'; {self.layout}'
        if self.read_only:
            out += '; read-only'
        return out

    @property
    def declared_default(self):
        """Return the default as ROS declares it (a new list for an array)."""
        return list(self.default) if self.kind.endswith('_array') else self.default

    @property
    def live(self) -> bool:
        """Return True if the parameter may be changed while the node runs."""
        return not self.read_only


def _model_rows():
    for s in PARAM_SPECS:
        yield NodeParam(s.name, 'double', s.default, s.description, s.unit, s.low, s.high,
                        group='model')


def _sync_rows():
    yield NodeParam('sync.enabled', 'bool', False,
                    'lock omega and the phase to the measured gait on /daq/joint_states (live)',
                    group='sync')
    yield NodeParam('sync.joint', 'string', 'right_hip',
                    'the measured hip that anchors the sync: the right or the left hip, by its '
                    "name in joint_names (its maximum flexion is the generator's phase 0, or "
                    '0.5 for the left)', group='sync')
    yield NodeParam('sync.both_hips', 'bool', True,
                    'take gait events from both hips (16 per stride), not from sync.joint alone '
                    '(8)', group='sync')
    yield NodeParam('sync.rest_pose', 'string', 'measured',
                    "where the reference rests while the wearer stands: 'measured' (the "
                    "wearer's measured pose, low-passed) or 'standing' (standing_pose)",
                    group='sync')
    for s in SYNC_SPECS:
        yield NodeParam('sync.' + s.name, 'double', s.default, s.description, s.unit, s.low,
                        s.high, group='sync')


def _map_rows():
    yield NodeParam('output_map', 'string', 'harmonic',
                    "output map: harmonic (each joint a Fourier series of its leg oscillator's "
                    'phase, read from the state; docs/MODEL.md) or paper (Eqs. 21-27); d11, '
                    'd22, p1, p3, b and the per-leg trims act on both, theta on the paper map '
                    'only; ' + ' or '.join(OUTPUT_MAPS),
                    group='map')
    for name, coef in zip(COEFFICIENT_NAMES, default_coefficients()):
        yield NodeParam(name, 'double_array', list(coef),
                        f'harmonic map of {name.split(".")[1].replace("_", " ")}: [c0, a1, b1, '
                        '..., aK, bK], angle = c0 + sum a_k cos(2 pi k phi) + b_k sin(2 pi k '
                        "phi) over its own leg's phase phi (0 = that hip oscillator's "
                        'maximum); holds at harmonic.cadence', 'deg',
                        layout='an odd number of values, 3 to 21, each in [-180, 180]',
                        group='map', check=check_coefficients)
    yield NodeParam('harmonic.cadence', 'double', DEFAULT_CADENCE,
                    'stride frequency at which the harmonic coefficients hold (cocpg fit: the '
                    "wearer's)", 'Hz', *CADENCE_RANGE, group='map')
    yield NodeParam('harmonic.follow_cadence', 'double', 1.0,
                    "share of the population's change of shape with speed (Schwartz et al. "
                    '2008) added as omega moves away from harmonic.cadence (0: the curves stay '
                    'as given)', '1', *FOLLOW_RANGE, group='map')


_LIMIT_PAIRS = [v for pair in zip(DEFAULT_LIMITS.lower, DEFAULT_LIMITS.upper) for v in pair]

NODE_PARAMS: Tuple[NodeParam, ...] = tuple(_model_rows()) + (
    NodeParam('rate_hz', 'integer', 1000, 'samples published per second', 'Hz', 100, 2000,
              read_only=True),
    NodeParam('joint_names', 'string_array', list(JOINTS),
              'names in the JointState, in the order right hip, left hip, right knee, left '
              'knee', read_only=True, length=4, layout='4 distinct non-empty names'),
    NodeParam('transition_time', 'double', 1.0,
              'seconds over which parameter changes, reset_phase, perturb and enable blend',
              's', 0.05, 10.0),
    NodeParam('max_velocity', 'double_array', list(DEFAULT_LIMITS.max_velocity),
              'per-joint speed limit', 'rad/s', *VELOCITY_RANGE, length=4, layout=PER_JOINT),
    NodeParam('max_acceleration', 'double_array', list(DEFAULT_LIMITS.max_acceleration),
              'per-joint acceleration limit', 'rad/s^2', *ACCELERATION_RANGE, length=4,
              layout=PER_JOINT),
    NodeParam('position_limits', 'double_array', _LIMIT_PAIRS,
              'per-joint [lower, upper] position limits, lower < upper', 'rad',
              *POSITION_RANGE, length=8,
              layout='right_hip lower, right_hip upper, left_hip lower, ...'),
    NodeParam('standing_pose', 'double_array', list(DEFAULT_STANDING_POSE),
              'pose held when disabled, inside the position limits', 'deg', length=4,
              layout=PER_JOINT),
    NodeParam('perturbation', 'double_array', [1.0, 0.0, 0.0, 0.0],
              'state pulse added by ~/perturb, in model coordinates (docs/MODEL.md): one unit '
              'of x1 is 1/d11 deg of right hip', '', -MAX_PULSE, MAX_PULSE, length=4,
              layout='x1, x2, x3, x4'),
    NodeParam('publish_forward_command', 'bool', False,
              'also publish the positions as std_msgs/Float64MultiArray on ~/commands (for '
              'ros2_control forward-command position controllers)', read_only=True),
    NodeParam('realtime_priority', 'integer', 0,
              'SCHED_FIFO priority of the sample thread (1..98; 0 = normal scheduling). Needs '
              'CAP_SYS_NICE or an rtprio limit; if refused the node warns and runs normally',
              '', 0, 98, read_only=True),
    NodeParam('start_enabled', 'bool', True,
              'start walking (blending in from the standing pose) instead of standing',
              read_only=True),
    NodeParam('start_pose', 'string', 'standing',
              'where the output starts (at start, and at each lifecycle activation): the '
              'standing pose, or the measured pose on /daq/joint_states (remappable) at zero '
              'speed; with measured, nothing is published until a recent measurement inside '
              'position_limits has arrived; ' + ' | '.join(START_POSES), read_only=True),
    NodeParam('publish_reference', 'bool', True,
              'publish ~/reference and ~/phase at rate_hz; false (lean): neither, the model '
              'stepped in batches of one trajectory message each, ~/trajectory and '
              '~/commands still published', read_only=True),
    NodeParam('trajectory.enabled', 'bool', False,
              'publish ~/trajectory (trajectory_msgs/JointTrajectory): the next '
              'trajectory.horizon_s of the reference, positions, velocities, accelerations',
              read_only=True),
    NodeParam('trajectory.rate_hz', 'integer', 100,
              'messages per second on ~/trajectory (a divisor of rate_hz)', 'Hz',
              *TRAJECTORY_RATE_RANGE, read_only=True),
    NodeParam('trajectory.horizon_s', 'double', 0.2,
              'how far each ~/trajectory message reaches beyond its first point', 's',
              *HORIZON_RANGE, read_only=True),
    NodeParam('trajectory.step_s', 'double', 0.01,
              'spacing of the points of ~/trajectory (a whole number of samples)', 's',
              *STEP_RANGE, read_only=True),
    NodeParam('allow_widening_limits', 'bool', False,
              'let live changes widen position_limits, max_velocity and max_acceleration '
              '(bench work only); by default live changes may only narrow them',
              read_only=True),
) + tuple(_sync_rows()) + tuple(_map_rows())

PARAMS: Dict[str, NodeParam] = {p.name: p for p in NODE_PARAMS}
# Parameters rclpy declares on every node (Jazzy); the tools accept them in a params file.
ROS_PARAMETERS = frozenset({'use_sim_time', 'start_type_description_service'})


def names(kind: Optional[str] = None, group: Optional[str] = None) -> frozenset:
    """Return the names of the parameters of ``kind`` and ``group`` (None: any)."""
    return frozenset(ordered(kind, group))


def ordered(kind: Optional[str] = None, group: Optional[str] = None) -> Tuple[str, ...]:
    """Return the same names as :func:`names`, in the table's order."""
    return tuple(p.name for p in NODE_PARAMS if (kind is None or p.kind == kind)
                 and (group is None or p.group == group))


def check_array(name: str, value: Sequence) -> list:
    """
    Return the double array ``value`` of parameter ``name`` as a list of floats.

    Raises ValueError, naming the parameter, the length and the allowed range, for a wrong
    length, a value that is not a finite number or an element outside the range.
    """
    p = PARAMS[name]
    if p.check is not None:
        return list(p.check(name, value))
    try:
        v = [float(x) for x in value]
    except (TypeError, ValueError):
        v = None
    unit = f' {p.unit}' if p.unit else ''
    shown = list(value) if isinstance(value, (list, tuple)) else value
    if v is None or len(v) != p.length or not all(math.isfinite(x) for x in v):
        raise ValueError(f'{name} needs {p.length} finite numbers ({p.layout}), got {shown}')
    if p.low is not None:
        for i, x in enumerate(v):
            if not p.low <= x <= p.high:
                raise ValueError(f'{name}[{i}] ({_element(p, i)}) is {x:g}{unit}; each must '
                                 f'be within [{p.low:g}, {p.high:g}]{unit}')
    return v


def _element(p: NodeParam, i: int) -> str:
    if p.layout == PER_JOINT:
        return JOINTS[i]
    if p.length == 8 and p.name == 'position_limits':
        return f'{JOINTS[i // 2]} {"lower" if i % 2 == 0 else "upper"}'
    return f'element {i}'


def check_value(name: str, value) -> object:
    """
    Return ``value`` checked against the row of ``name``, as a params file may give it.

    Whole numbers are accepted for doubles (as the node does).  Raises ValueError naming
    the parameter and what is allowed.
    """
    p = PARAMS[name]
    if p.kind == 'double_array':
        return check_array(name, value)
    if p.kind == 'string_array':
        if not isinstance(value, (list, tuple)) or not all(isinstance(x, str) for x in value):
            raise ValueError(f'{name} must be a list of strings, got {value!r}')
        if p.length is not None and (len(value) != p.length or len(set(value)) != p.length
                                     or not all(value)):
            raise ValueError(f'{name} needs {p.length} distinct non-empty names, got '
                             f'{list(value)}')
        return list(value)
    if p.kind == 'bool':
        if not isinstance(value, bool):
            raise ValueError(f'{name} must be true or false, got {value!r}')
        return value
    if p.kind == 'string':
        if not isinstance(value, str):
            raise ValueError(f'{name} must be a string, got {value!r}')
        return value
    integer = p.kind == 'integer'
    if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
        raise ValueError(f'{name} must be {"an integer" if integer else "a number"}, '
                         f'got {value!r}')
    v = int(value) if integer else float(value)
    if not math.isfinite(v):
        raise ValueError(f'{name} must be finite, got {value!r}')
    if p.low is not None and not p.low <= v <= p.high:
        raise ValueError(f'{name} = {value!r} is out of range: allowed [{p.low:g}, '
                         f'{p.high:g}] {p.unit}'.rstrip())
    return v
