"""
The knobs' effect on the output, measured: swing, mean and hip flexion share of each joint.

The measure of what a parameter change does on either output map (docs/MODEL.md, "The
knobs on each map"): the output is simulated exactly as ``cocpg simulate`` does, the first
strides (the approach to the cycle) are left out, and each joint's swing (peak to peak) and
mean are taken over whole strides of the right hip, the flexion share with
:func:`cocpg_core.analysis.time_ratio`.
"""

from typing import Dict, Optional, Sequence

import numpy as np

from .analysis import time_ratio
from .map_params import JOINTS, MapConfig
from .params import CocpgParams
from .simulate import simulate
from .strides import upward_crossings

SETTLE_STRIDES = 3   # strides left out at the start
MEASURE_STRIDES = 6  # whole strides measured after them


def measure_angles(t, angles) -> Dict[str, Dict[str, float]]:
    """Return per joint ``{'swing', 'mean'}`` (deg) over whole strides, and the hips' shares."""
    t = np.asarray(t, float)
    a = np.asarray(angles, float)
    up = upward_crossings(t, a[:, 0])
    if len(up) < 3:
        raise ValueError('need at least 2 whole strides of the right hip')
    m = (t >= up[0]) & (t < up[-1])
    out = {}
    for j, name in enumerate(JOINTS):
        v = a[m, j]
        out[name] = {'swing': float(v.max() - v.min()), 'mean': float(v.mean())}
    for j in (0, 1):
        out[JOINTS[j]]['flexion_share'] = time_ratio(t, a[:, j]).flexion
    return out


def measure(params: CocpgParams, output_map: Optional[MapConfig] = None,
            rate_hz: float = 200.0) -> Dict[str, Dict[str, float]]:
    """Simulate ``params`` on ``output_map`` (None: the paper's) and measure the output."""
    duration = (SETTLE_STRIDES + MEASURE_STRIDES + 0.5) / params.omega
    sim = simulate(params, duration, rate_hz, output_map=output_map)
    keep = sim.t >= SETTLE_STRIDES / params.omega
    return measure_angles(sim.t[keep], sim.angles[keep])


def effect(before: Dict, after: Dict, joint: str, quantity: str) -> float:
    """Return the change of ``quantity`` of ``joint``: a ratio for the swing, else a shift."""
    a, b = before[joint][quantity], after[joint][quantity]
    return b / a if quantity == 'swing' else b - a


# The changes of the knobs' table (docs/MODEL.md): (label, changes, joint, quantity).
CHANGES: Sequence = (
    ('d11 x2: right hip swing', {'d11': 2.0}, 'right_hip', 'swing'),
    ('d22 x1.5: right knee swing', {'d22': 1.5}, 'right_knee', 'swing'),
    ('p1 +5: right hip mean', {'p1': 5.0}, 'right_hip', 'mean'),
    ('p3 +5: left knee mean', {'p3': 5.0}, 'left_knee', 'mean'),
    ('right_hip_gain 1.5: right hip swing', {'right_hip_gain': 1.5}, 'right_hip', 'swing'),
    ('left_knee_offset +4: left knee mean', {'left_knee_offset': 4.0}, 'left_knee', 'mean'),
    ('b -35: hip flexion share', {'b': -35.0}, 'right_hip', 'flexion_share'),
    ('b 0: hip flexion share', {'b': 0.0}, 'right_hip', 'flexion_share'),
    ('b 35: hip flexion share', {'b': 35.0}, 'right_hip', 'flexion_share'),
)
SCALED = ('d11', 'd22')  # changes given as factors; the others are shifts, b a value


def changed(params: CocpgParams, changes: dict) -> CocpgParams:
    """Return ``params`` with a change of :data:`CHANGES` applied."""
    new = {}
    for name, v in changes.items():
        if name in SCALED:
            new[name] = getattr(params, name) * v
        elif name == 'b' or name.endswith('_gain'):
            new[name] = v
        else:
            new[name] = getattr(params, name) + v
    return params.replace(**new)
