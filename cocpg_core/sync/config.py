"""The sync's parameters (``sync.<name>`` on the node), their validation, shared constants."""

from dataclasses import dataclass, fields
import math
from typing import Tuple

from ..params import ParamSpec, SPECS

# Phase error (strides) within which the sync reports ``locked``; it reports ``tracking``
# again only beyond twice this (a hysteresis, so that the state does not flip).
LOCK_TOLERANCE = 0.05
LEAD_S = 0.5     # s: an event may be this much newer than the generator's last sample
STARTUP_S = 3.0  # s: the first sample after enabling may take this long (DDS discovery of
#                 two processes started together)
HISTORY_SECONDS = 4.0  # generator phase kept for looking up phase_gen(t_k)
# ~/sync's state (its index is published): the tracker's while the wearer walks, the
# wearer's activity (cocpg_core/sync/activity.py) while not.
STATES = ('off', 'acquiring', 'tracking', 'locked', 'free', 'standing', 'starting', 'stopping')
REST_POSES = ('measured', 'standing')  # sync.rest_pose

# The sync parameters (the node declares them as ``sync.<name>``, docs/NODE.md).
SYNC_SPECS: Tuple[ParamSpec, ...] = (
    ParamSpec('timeout', 0.2, 0.01, 5.0, 's',
              'no valid measurement (or a bit-identical one) for this long is a dropout '
              '(or a frozen sensor): run free at the last cadence estimate'),
    ParamSpec('frequency_gain', 0.03, 0.0, 1.0, '1',
              'share of the way the cadence estimate moves to the median stride frequency '
              'of the last two strides at each stride-period measurement (16 per stride with '
              'both hips; 1: the median itself)'),
    ParamSpec('phase_gain', 0.3, 0.0, 1.0, '1',
              'share of the phase error to the wearer paid at each gait event (16 per stride '
              'with both hips), as a temporary frequency offset'),
    ParamSpec('omega_min', 0.3, SPECS['omega'].low, SPECS['omega'].high, 'Hz',
              'lowest stride frequency the sync may set'),
    ParamSpec('omega_max', 2.0, SPECS['omega'].low, SPECS['omega'].high, 'Hz',
              'highest stride frequency the sync may set'),
    ParamSpec('max_omega_rate', 2.0, 0.01, 20.0, 'Hz/s',
              'largest rate of change of the stride frequency under sync'),
    ParamSpec('max_phase_correction', 0.1, 0.0, 0.5, '1',
              'largest frequency offset from the cadence estimate for phase correction, as a '
              'share of it (omega stays within +-this of the cadence; more debt is paid over '
              'more strides)'),
    ParamSpec('phase_offset', 0.0, -0.5, 0.5, 'strides',
              "generator phase wanted at the wearer's maximum hip flexion (> 0: lead)"),
    ParamSpec('hysteresis', 4.0, 0.5, 30.0, 'deg',
              "band of the Schmitt trigger on each hip's midline that cuts it into half-"
              'cycles: larger than the noise, smaller than half the hip range'),
    ParamSpec('acquire_slowdown', 0.1, 0.0, 0.8, '1',
              'until the first lock (after enabling or a fault): largest slowdown below the '
              'cadence estimate to wait for the wearer, as a share of it'),
    ParamSpec('event_gate', 0.15, 0.02, 0.5, 'strides',
              "a gait event farther than this from the tracker's phase estimate is rejected "
              'as an outlier'),
    ParamSpec('backlog', 3.0, 0.0, 3.5, 's',
              'measurements of the last this many seconds, kept while the sync is off, that '
              "it starts from when enabled (the wearer's last strides: a lock about two "
              'strides sooner); 0: the measurements are subscribed to only while it is on'),
    ParamSpec('rephase_above', 0.1, 0.02, 0.5, 'strides',
              'until the first lock (after enabling or a fault): a phase error larger than '
              "this is taken out at once, by cross-fading the gait to the wearer's phase over "
              'transition_time (0.5: never; the error is then waited out, acquire_slowdown)'),
    ParamSpec('free_run_s', 0.5, 0.0, 10.0, 's',
              'a loss of measurement (dropout, NaN, frozen value) while the wearer walks runs '
              'free this long after the last valid measurement, then the reference comes to '
              'rest as on a stop (0.5: the fade then ends within 1 s of the last measurement, '
              'as after a stop)'),
    ParamSpec('start_band', 10.0, 3.0, 40.0, 'deg',
              "a start: the hips' difference leaves its resting level by more than this on "
              'one side, then on the other (larger than sway and weight shifts, smaller than '
              "a first step's swing)"),
    ParamSpec('rest_range', 4.0, 1.0, 20.0, 'deg',
              'a stop: both hips and their difference move less than this within 0.4 s '
              '(larger than sway and noise, smaller than a walking hip moves in 0.4 s)'),
)
SYNC_SPEC = {s.name: s for s in SYNC_SPECS}


def wrap(x: float) -> float:
    """Return ``x`` (strides) wrapped to [-0.5, 0.5)."""
    return (x + 0.5) % 1.0 - 0.5


@dataclass(frozen=True)
class SyncConfig:
    """The sync's parameters (``SYNC_SPECS`` and ``both_hips``), validated on construction."""

    timeout: float = SYNC_SPEC['timeout'].default
    frequency_gain: float = SYNC_SPEC['frequency_gain'].default
    phase_gain: float = SYNC_SPEC['phase_gain'].default
    omega_min: float = SYNC_SPEC['omega_min'].default
    omega_max: float = SYNC_SPEC['omega_max'].default
    max_omega_rate: float = SYNC_SPEC['max_omega_rate'].default
    max_phase_correction: float = SYNC_SPEC['max_phase_correction'].default
    phase_offset: float = SYNC_SPEC['phase_offset'].default
    hysteresis: float = SYNC_SPEC['hysteresis'].default
    acquire_slowdown: float = SYNC_SPEC['acquire_slowdown'].default
    event_gate: float = SYNC_SPEC['event_gate'].default
    rephase_above: float = SYNC_SPEC['rephase_above'].default
    backlog: float = SYNC_SPEC['backlog'].default
    free_run_s: float = SYNC_SPEC['free_run_s'].default
    start_band: float = SYNC_SPEC['start_band'].default
    rest_range: float = SYNC_SPEC['rest_range'].default
    both_hips: bool = True  # events from both hips (else the driving hip only)
    rest_pose: str = 'measured'  # at rest: the wearer's measured pose or standing_pose

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == 'both_hips':
                if not isinstance(v, bool):
                    raise ValueError(f'sync.both_hips = {v!r} is invalid: allowed true or false')
                continue
            if f.name == 'rest_pose':
                if v not in REST_POSES:
                    raise ValueError(f'sync.rest_pose = {v!r} is invalid: allowed '
                                     + ' or '.join(REST_POSES))
                continue
            spec = SYNC_SPEC[f.name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and spec.low <= v <= spec.high):
                raise ValueError(f'sync.{f.name} = {v!r} is invalid: allowed [{spec.low:g}, '
                                 f'{spec.high:g}] {spec.unit} ({spec.description})')
            object.__setattr__(self, f.name, float(v))
        if not self.omega_min < self.omega_max:
            raise ValueError(f'sync.omega_min ({self.omega_min:g} Hz) must be below '
                             f'sync.omega_max ({self.omega_max:g} Hz)')


def sync_overrides(ros_parameters: dict, config_class=SyncConfig) -> dict:
    """
    Return the ``sync.*`` values of a params file's ``ros__parameters`` for ``config_class``.

    As the node takes them: written flat (``sync.phase_gain: 0.6``) or nested (``sync:
    {phase_gain: 0.6}``); numbers as floats, true/false and names as they are.
    """
    rp = ros_parameters
    nested = rp.get('sync') if isinstance(rp.get('sync'), dict) else {}
    out = {}
    for f in fields(config_class):
        v = rp.get('sync.' + f.name, nested.get(f.name))
        if v is not None:
            out[f.name] = v if isinstance(v, (bool, str)) else float(v)
    return out
