"""
Degraded recordings: versions of a recording that are harder to follow, as other wearers are.

The benchmark and the tests make them from the shipped recordings (and from others) instead
of tuning on one alone: time-warped strides, flattened maxima, noise, a left/right offset,
speed ramps; and walks made of one stride cycle (:func:`cycle_stream`, the fda children).
"""

from typing import Dict, List, Sequence, Tuple

import numpy as np

from ..locking import heel_strikes


def warp_strides(t, contacts, amount: float, seed: int = 0) -> np.ndarray:
    """
    Return new sample times: each stride (right heel strike to the next) time-warped.

    Every stride's duration is multiplied by its own factor, drawn uniformly from
    ``[1 - amount, 1 + amount]`` (seeded); within a stride time is scaled linearly, so the
    signal stays continuous and every event of the stride (heel strikes included) moves with
    it.  Samples before the first and after the last heel strike keep the neighbouring
    stride's factor.
    """
    t = np.asarray(t, float)
    hs = heel_strikes(t, contacts)
    if len(hs) < 2 or amount == 0.0:
        return t.copy()
    rng = np.random.default_rng(seed)
    knots = np.concatenate([[t[0]], hs, [t[-1]]])
    factors = rng.uniform(1.0 - amount, 1.0 + amount, len(knots) - 1)
    new_knots = np.concatenate([[t[0]], t[0] + np.cumsum(np.diff(knots) * factors)])
    return np.interp(t, knots, new_knots)


def flatten_maxima(angles_deg, joints=(0, 1), top: float = 0.2, keep: float = 0.1,
                   double: bool = False) -> np.ndarray:
    """
    Return the angles with each hip's maxima flattened (or made double).

    Above ``top`` of the hip's range from its maximum, the angle rises at ``keep`` of its
    slope (a flat top, as IMU angles near full flexion can be); with ``double``, it rises
    and falls back there instead (two maxima per stride, a dip between them).
    """
    a = np.array(angles_deg, float)
    for j in joints:
        v = a[:, j]
        hi, lo = np.percentile(v, 99.5), np.percentile(v, 0.5)
        level = hi - top * (hi - lo)
        x = np.clip((v - level) / (hi - level), 0.0, None)
        if double:
            bump = x * (1.0 - 0.8 * x)  # rises to 0.31 at x = 0.625, falls to 0.2 at the top
            a[:, j] = np.where(x > 0, level + (hi - level) * bump, v)
        else:
            a[:, j] = np.where(x > 0, level + keep * (v - level), v)
    return a


def add_noise(angles_deg, std_deg: float, seed: int = 0) -> np.ndarray:
    """Return the angles with white noise of ``std_deg`` on every sample (seeded)."""
    rng = np.random.default_rng(seed + 1000)
    return np.asarray(angles_deg, float) + rng.normal(0.0, std_deg, np.shape(angles_deg))


def offset_left(angles_deg, deg: float) -> np.ndarray:
    """Return the angles with the left hip and knee offset by ``deg`` (a sensor offset)."""
    a = np.array(angles_deg, float)
    a[:, 1] += deg
    a[:, 3] += deg
    return a


def ramp_speeds(v0: float, v1: float, t_start: float, duration: float,
                steps: int = 200) -> List[Tuple[float, float]]:
    """Return a speed schedule for :class:`Replay`: ``v0``, then a ramp to ``v1``."""
    out = [(0.0, v0)]
    for k in range(1, steps + 1):
        out.append((t_start + duration * (k - 0.5) / steps, v0 + (v1 - v0) * k / steps))
    return out


# The degraded conditions of the benchmark and the tests: name -> what is done to the recording.
CONDITIONS = {
    'speed 0.8': {'speed': 0.8}, 'speed 1.0': {'speed': 1.0}, 'speed 1.2': {'speed': 1.2},
    'jitter 5%': {'jitter': 0.05}, 'flat maxima': {'flatten': True},
    'noise 1 deg': {'noise': 1.0}, 'left +10 deg': {'left_offset': 10.0},
    'ramp 0.8->1.2': {'ramp': (0.8, 1.2, 10.0, 10.0)},
    'all at 1.2': {'speed': 1.2, 'jitter': 0.05, 'flatten': True, 'noise': 1.0,
                   'left_offset': 10.0},
}


def degrade(t, angles_deg, contacts, jitter: float = 0.0, flatten: bool = False,
            double: bool = False, noise: float = 0.0, left_offset: float = 0.0,
            seed: int = 0, **_) -> Tuple[np.ndarray, np.ndarray]:
    """Return ``(t, angles)`` of a recording made harder (see the functions above)."""
    t = warp_strides(t, contacts, jitter, seed) if jitter else np.asarray(t, float)
    a = np.asarray(angles_deg, float)
    if flatten or double:
        a = flatten_maxima(a, double=double)
    if noise:
        a = add_noise(a, noise, seed)
    if left_offset:
        a = offset_left(a, left_offset)
    return t, a


def speeds_of(cond: dict) -> List[Tuple[float, float]]:
    """Return the replay speed schedule of a condition."""
    if 'ramp' in cond:
        return ramp_speeds(*cond['ramp'])
    return [(0.0, cond.get('speed', 1.0))]


def rp_speed(speeds: Sequence[Tuple[float, float]], t: float) -> float:
    """Return the replay speed in force at run time ``t`` of a speed schedule."""
    v = 1.0
    for t_from, s in sorted(speeds):
        if t_from > t:
            break
        v = s
    return v


def cycle_stream(cycle_frac, hip_deg, knee_deg, stride_s: float, strides: int,
                 jitter: float = 0.0, seed: int = 0, rate_hz: float = 200.0,
                 stance: float = 0.6, harmonics: int = 6):
    """
    Return ``(t, angles, contacts)``: one leg's gait cycle played as a walk of ``strides``.

    For sources that give one mean cycle (fda-children, Schwartz 2008, Winter), which start
    at heel strike: the cycle (``cycle_frac`` in [0, 1), hip and knee in deg) is smoothed by
    a Fourier series of ``harmonics`` and played stride after stride, each stride lasting
    ``stride_s`` times its own factor uniform in ``[1 - jitter, 1 + jitter]`` (seeded); the
    left leg is the same cycle half a stride later; the right heel is on the ground for the
    first ``stance`` of each stride (heel strike at each stride's start).
    """
    x = np.asarray(cycle_frac, float)
    rng = np.random.default_rng(seed)
    k = np.arange(harmonics + 1)
    basis = np.column_stack([np.cos(2 * np.pi * np.outer(x, k)),
                             np.sin(2 * np.pi * np.outer(x, k[1:]))])
    coef = [np.linalg.lstsq(basis, np.asarray(y, float), rcond=None)[0]
            for y in (hip_deg, knee_deg)]

    def shape(p):
        b = np.column_stack([np.cos(2 * np.pi * np.outer(p, k)),
                             np.sin(2 * np.pi * np.outer(p, k[1:]))])
        return [b @ c for c in coef]

    durations = stride_s * rng.uniform(1.0 - jitter, 1.0 + jitter, strides)
    knots = np.concatenate([[0.0], np.cumsum(durations)])
    t = np.arange(0.0, knots[-1], 1.0 / rate_hz)
    phase = np.interp(t, knots, np.arange(strides + 1))  # strides, from heel strike
    hip_r, knee_r = shape(phase % 1.0)
    hip_l, knee_l = shape((phase - 0.5) % 1.0)
    angles = np.column_stack([hip_r, hip_l, knee_r, knee_l])
    contacts = np.column_stack([(phase % 1.0) < stance, ((phase - 0.5) % 1.0) < stance])
    return t, angles, contacts


def read_fda_children(path: str) -> Dict[str, Tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Return ``{boy: (cycle fraction, hip deg, knee deg)}`` of the fda-children CSV."""
    import csv
    out: Dict[str, List[Tuple[float, float, float]]] = {}
    with open(path) as f:
        for row in csv.DictReader(f):
            out.setdefault(row['subject'], []).append(
                (float(row['cycle_fraction']), float(row['hip_deg']), float(row['knee_deg'])))
    return {k: tuple(np.array(c) for c in zip(*v)) for k, v in out.items()}
