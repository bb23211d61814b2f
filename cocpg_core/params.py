"""
COCPG parameters: names, units, allowed ranges and one validated frozen object.

The table ``PARAM_SPECS`` is the single source of truth for every model parameter:
the core validates against it, the ROS node builds its parameter descriptors from it,
and docs/MODEL.md documents it.  Symbols follow Fu et al. 2024 (Front. Neurobot.
18:1379906), Eqs. 7, 18-27, as read in docs/MODEL.md.
"""

from dataclasses import dataclass, fields, replace
import math
from typing import Dict, Tuple


@dataclass(frozen=True)
class ParamSpec:
    """One model parameter: its default, closed allowed range, unit and meaning."""

    name: str
    default: float
    low: float
    high: float
    unit: str
    description: str


# Defaults: omega is GaitPrint's stride frequency (0.89 Hz; Wiles et al. 2023, see
# docs/MODEL.md); b = 15 gives its hip extension share (64 %); d11 and p1 give a typical adult
# hip of -12..+30 deg; d22, theta, p3 were fitted to GaitPrint's mean knee (d22 = 0.0168 is
# also the paper's own value, Section 3.2.2); a, c, gamma, k are the paper's (Sections 3.1,
# 3.2); sigma = -2 locks the hips in anti-phase within 3 strides.
# The ranges are chosen so that every value gives a stable, finite gait (tests/test_model.py
# sweeps them) and joint motion no wider than a person's: the node's position limits still
# bound what is published, these ranges keep the model itself in its valid region.
PARAM_SPECS: Tuple[ParamSpec, ...] = (
    ParamSpec('omega', 0.9, 0.1, 3.0, 'Hz',
              'stride frequency: the generated gait completes omega strides per second'),
    ParamSpec('d11', 0.0785, 0.04, 2.0, 'model units/deg',
              'hip amplitude scale: hip angle = x1 / d11 + p1, so amplitude falls as d11 grows'),
    ParamSpec('d22', 0.0168, 0.01, 2.0, 'model units/deg',
              'knee scale: the knee map uses x2 / d22, so knee amplitude falls as d22 grows'),
    ParamSpec('p1', 6.1, -45.0, 45.0, 'deg', 'hip offset added to both hip angles'),
    ParamSpec('p3', 0.0, -45.0, 45.0, 'deg', 'knee offset added to both knee angles'),
    ParamSpec('a', 5.0, 3.0, 7.0, '1',
              'cardioid shape: shift of the cardioid along x1 (Eq. 7)'),
    ParamSpec('b', 15.0, -200.0, 200.0, '1',
              'cardioid shape: sets the time ratio; b > 0 makes hip extension the longer part'),
    ParamSpec('c', -4.0, -6.0, -2.0, '1',
              'cardioid shape: quartic term of Eq. 7 (negative for a closed cycle)'),
    ParamSpec('gamma', 0.02, 0.005, 0.05, '1',
              'convergence rate towards the cycle (pull term of Eq. 17)'),
    ParamSpec('sigma', -2.0, -4.0, -0.25, '1',
              'hip coupling gain; negative locks left and right hips in anti-phase'),
    ParamSpec('theta', 2.4, -10.0, 10.0, '1', 'knee map constant (Eq. 26)'),
    ParamSpec('k', 0.64, 0.3, 1.5, '1',
              'gain of the oscillator field (Eq. 23); with omega fixing the period it sets the '
              'effective convergence k*gamma and the relative coupling sigma/k'),
) + tuple(
    # Per-leg trims of the output map, for wearers whose legs differ (after a stroke, with a
    # prosthesis, or through sensor offsets).  The identity by default: the paper's model.
    ParamSpec(f'{side}_{joint}_{kind}', default, low, high, unit,
              f'{side} {joint}: {text}')
    for kind, default, low, high, unit, text in (
        ('gain', 1.0, 0.5, 2.0, '1', 'amplitude factor on top of the shared scale '
         '(hip: x / d11; knee: the square of Eq. 27)'),
        ('offset', 0.0, -20.0, 20.0, 'deg', 'offset added to the shared one (p1 or p3)'))
    for joint in ('hip', 'knee') for side in ('right', 'left'))

SPECS: Dict[str, ParamSpec] = {s.name: s for s in PARAM_SPECS}

# Parameters that change the shape of the limit cycle and so its period in model time; the
# others (omega, d11, d22, p1, p3, theta) only rescale time or map the state to angles.
SHAPE_NAMES: Tuple[str, ...] = ('a', 'b', 'c', 'gamma', 'sigma', 'k')
# Per-leg trims, order right_hip, left_hip, right_knee, left_knee (as the joints).
GAIN_NAMES: Tuple[str, ...] = ('right_hip_gain', 'left_hip_gain', 'right_knee_gain',
                               'left_knee_gain')
OFFSET_NAMES: Tuple[str, ...] = ('right_hip_offset', 'left_hip_offset', 'right_knee_offset',
                                 'left_knee_offset')


def check_value(name: str, value) -> float:
    """
    Validate one parameter value and return it as a float.

    Raises
    ------
    KeyError
        If ``name`` is not a model parameter.
    ValueError
        If the value is not a finite real number inside the allowed range; the message
        names the parameter, the value and the range.

    """
    if name not in SPECS:
        raise KeyError(f'unknown COCPG parameter {name!r}; known: {", ".join(SPECS)}')
    spec = SPECS[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'{name} must be a number in [{spec.low:g}, {spec.high:g}] '
                         f'{spec.unit}, got {value!r}')
    v = float(value)
    if not math.isfinite(v) or not (spec.low <= v <= spec.high):
        raise ValueError(f'{name} = {v!r} is out of range: allowed [{spec.low:g}, '
                         f'{spec.high:g}] {spec.unit} ({spec.description})')
    return v


@dataclass(frozen=True)
class CocpgParams:
    """
    The COCPG parameters, validated on construction.

    Every field is a float with the meaning, unit and range given in ``PARAM_SPECS``.
    Construction raises ``ValueError`` naming the first bad field and its allowed range.
    Use :meth:`replace` to derive a changed copy (it validates again).
    """

    omega: float = SPECS['omega'].default
    d11: float = SPECS['d11'].default
    d22: float = SPECS['d22'].default
    p1: float = SPECS['p1'].default
    p3: float = SPECS['p3'].default
    a: float = SPECS['a'].default
    b: float = SPECS['b'].default
    c: float = SPECS['c'].default
    gamma: float = SPECS['gamma'].default
    sigma: float = SPECS['sigma'].default
    theta: float = SPECS['theta'].default
    k: float = SPECS['k'].default
    right_hip_gain: float = 1.0
    left_hip_gain: float = 1.0
    right_knee_gain: float = 1.0
    left_knee_gain: float = 1.0
    right_hip_offset: float = 0.0
    left_hip_offset: float = 0.0
    right_knee_offset: float = 0.0
    left_knee_offset: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, check_value(f.name, getattr(self, f.name)))

    def replace(self, **changes) -> 'CocpgParams':
        """Return a validated copy with ``changes`` applied; unknown names raise KeyError."""
        for name in changes:
            if name not in SPECS:
                check_value(name, 0.0)  # raises KeyError with the list of known names
        return replace(self, **changes)

    def as_dict(self) -> Dict[str, float]:
        """Return the parameters as a plain ``{name: value}`` dict."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def gains(self) -> Tuple[float, ...]:
        """Return the per-joint amplitude factors (``GAIN_NAMES`` order)."""
        return tuple(getattr(self, n) for n in GAIN_NAMES)

    @property
    def offsets(self) -> Tuple[float, ...]:
        """Return the per-joint offsets in deg, shared plus trim: p1 + hip, p3 + knee."""
        shared = (self.p1, self.p1, self.p3, self.p3)
        return tuple(s + getattr(self, n) for s, n in zip(shared, OFFSET_NAMES))

    @property
    def shape(self) -> Tuple[float, ...]:
        """Return the parameters that set the limit cycle in model time (``SHAPE_NAMES``)."""
        return tuple(getattr(self, n) for n in SHAPE_NAMES)
