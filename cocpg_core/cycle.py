"""
The anti-phase locked limit cycle of the coupled COCPG: its period, phase and time scale.

The stride frequency must equal ``omega`` (Section 3.2.1).  The period of the coupled model
in model time depends on the shape (a, b, c, gamma, sigma, k): the coupling alone moves it by
several per cent.  So the period of the locked cycle is measured once per shape, and real
time is mapped to model time by ``dtau/dt = omega * T_cycle`` (docs/MODEL.md, Eq. 23).
"""

from collections import OrderedDict
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from .integrate import make_rk4_step
from .model import cardioid, field, stiffness_bound
from .params import CocpgParams, SHAPE_NAMES
from .strides import level_crossings, refined_max

# Model-time steps per period used to find the locked cycle (RK4 error far below 1e-6).
CALIBRATION_STEPS = 500
# Periods integrated from the half-period start before the period is measured.
CALIBRATION_PERIODS = 10
# Samples of the locked cycle kept for state_at / phase_of.
CYCLE_SAMPLES = 1024
# Largest h * L taken on the cycle, for accuracy: RK4's relative period error is about
# (h L)^4 / 120 < 4e-5 there.
ACCURACY_LAMBDA = 0.25
# Chunks of CALIBRATION_PERIODS periods tried before a shape is declared not to lock.
MAX_CHUNKS = 40


@dataclass(frozen=True)
class LockedCycle:
    """
    The anti-phase locked limit cycle of the coupled model for one shape, in model time.

    Attributes
    ----------
    period : float
        Period of the locked cycle in model time.
    states : numpy.ndarray, shape (CYCLE_SAMPLES, 4)
        One period sampled at gait phases ``i / CYCLE_SAMPLES``.  Phase 0 is the right hip's
        maximum flexion (the maximum of x1), which in walking falls just before heel contact.
    left_lag : float
        Phase by which the left hip follows the right one on the cycle (0.5 = anti-phase).
    max_stiffness : float
        Largest stiffness bound (``model.stiffness_bound``) on the cycle, 1/model time.

    """

    period: float
    states: np.ndarray
    left_lag: float
    max_stiffness: float

    def substeps(self, h: float) -> int:
        """Return the RK4 sub-steps needed for a model-time step ``h`` to stay accurate."""
        return max(1, int(np.ceil(h * self.max_stiffness / ACCURACY_LAMBDA)))

    def state_at(self, phase: float) -> Tuple[float, float, float, float]:
        """Return the state on the cycle at gait phase ``phase`` (linear interpolation)."""
        n = len(self.states)
        pos = (phase % 1.0) * n
        i = int(pos) % n
        w = pos - int(pos)
        s = (1.0 - w) * self.states[i] + w * self.states[(i + 1) % n]
        return tuple(float(v) for v in s)

    def phase_of(self, x1: float, x2: float) -> float:
        """
        Return the gait phase in [0, 1) of the oscillator state ``(x1, x2)``.

        The phase of the nearest point of the cycle (nearest sample, refined on the segment
        to its nearer neighbour): exact on the cycle, the closest-point projection off it,
        where it is only meaningful close to the cycle (inside the loop the nearest point can
        jump).  The same function serves the left oscillator, whose phase is offset by
        ``left_lag``.  See :meth:`phase_and_distance`.
        """
        return self.phase_and_distance(x1, x2)[0]

    def phase_and_distance(self, x1: float, x2: float) -> Tuple[float, float]:
        """Return ``(phase_of(x1, x2), distance to the cycle / width of the cycle in x1)``."""
        pts = self.states[:, :2]
        d = (pts[:, 0] - x1) ** 2 + (pts[:, 1] - x2) ** 2
        n = len(pts)
        i = int(np.argmin(d))
        nxt, prv = (i + 1) % n, (i - 1) % n
        j, sign = (nxt, 1.0) if d[nxt] < d[prv] else (prv, -1.0)
        seg = pts[j] - pts[i]
        den = float(seg @ seg)
        w = 0.0
        if den > 0.0:
            w = ((x1 - pts[i, 0]) * seg[0] + (x2 - pts[i, 1]) * seg[1]) / den
            w = min(max(w, 0.0), 1.0)
        px, py = pts[i] + w * seg
        dist = float(np.hypot(x1 - px, x2 - py)) / self.width
        return ((i + sign * w) / n) % 1.0, dist

    @property
    def width(self) -> float:
        """Return the width of the cycle along x1 (model units)."""
        return float(np.ptp(self.states[:, 0]))


def point_on_cycle(a: float, b: float, c: float) -> Tuple[float, float]:
    """Return the point ``(0, x2)``, x2 > 0, where F = 0 (Eq. 7), found by bisection."""
    lo, hi = 0.0, 1.0
    while cardioid(0.0, hi, a, b, c)[0] > 0.0:  # F(0, 0) = a^2 > 0 and F -> -inf as c < 0
        lo, hi = hi, hi * 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if cardioid(0.0, mid, a, b, c)[0] > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.0, 0.5 * (lo + hi)


def _run(step, y, h, n):
    out = np.empty((n + 1, 4))
    out[0] = y
    x1, x2, x3, x4 = y
    for i in range(1, n + 1):
        x1, x2, x3, x4, taken = step(x1, x2, x3, x4, h)
        if taken != h:
            raise RuntimeError('calibration left the cycle; the shape is outside its range')
        out[i] = (x1, x2, x3, x4)
    return out


_CACHE: 'OrderedDict[Tuple[float, ...], LockedCycle]' = OrderedDict()
CACHE_SIZE = 128  # shapes kept


def compute_locked_cycle(shape: Tuple[float, ...]) -> LockedCycle:
    """Find the locked cycle of ``shape`` without the cache (see :func:`locked_cycle`)."""
    return _locked_cycle(tuple(float(v) for v in shape))


def store_locked_cycle(shape: Tuple[float, ...], cycle: LockedCycle) -> None:
    """Put a cycle computed elsewhere (another process) into the cache."""
    _CACHE[tuple(float(v) for v in shape)] = cycle
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)


def is_cached(shape: Tuple[float, ...]) -> bool:
    """Return True if the locked cycle of ``shape`` is already known."""
    return tuple(float(v) for v in shape) in _CACHE


def _locked_cycle(shape: Tuple[float, ...]) -> LockedCycle:
    a, b, c, gamma, sigma, k = shape
    # 1. One uncoupled oscillator from a point of F = 0, once around: its period T1.
    solo = make_rk4_step((a, b, c, gamma, 0.0, k))
    x1, x2 = point_on_cycle(a, b, c)
    h = 0.02 / stiffness_bound((x1, x2, x1, x2), shape)
    going_up = solo.field(x1, x2, x1, x2)[0] > 0.0
    traj = [(x1, x2)]
    while True:
        y1, y2, _, _, taken = solo(x1, x2, x1, x2, h)
        if taken != h or len(traj) > 10 ** 6:
            raise RuntimeError(f'no limit cycle found for shape {shape}')
        crossed = (x1 < 0.0 <= y1) if going_up else (x1 > 0.0 >= y1)
        if crossed and len(traj) > 10:
            period1 = h * (len(traj) - 1 + x1 / (x1 - y1))
            break
        x1, x2 = y1, y2
        traj.append((x1, x2))
    # 2. The left oscillator half a period behind; the coupled model until the lag settles.
    left = traj[int(round(0.5 * period1 / h))]
    stiff = max(stiffness_bound(p * 2, shape) for p in traj)
    steps = max(CALIBRATION_STEPS, int(np.ceil(1.5 * period1 * stiff / ACCURACY_LAMBDA)))
    h = period1 / steps
    y = (traj[0][0], traj[0][1], left[0], left[1])
    coupled = make_rk4_step(shape)
    chunk = steps * CALIBRATION_PERIODS
    lag_prev = None
    for _ in range(MAX_CHUNKS):
        out = _run(coupled, y, h, chunk)
        y = tuple(out[-1])
        tau = np.arange(chunk + 1) * h
        level = 0.5 * (out[:, 0].max() + out[:, 0].min())
        up_r = level_crossings(out[:, 0], level) * h
        up_l = level_crossings(out[:, 2], level) * h
        period = float(np.mean(np.diff(up_r[-6:])))
        ref = up_r[-3]
        lag = float(((up_l[up_l > ref][0] - ref) / period) % 1.0)
        if lag_prev is not None and abs(lag - lag_prev) < 1e-4:
            break
        lag_prev = lag
    else:
        raise RuntimeError(f'the hips did not lock for shape {shape} (lag {lag:.3f})')
    # 3. One period ending at the last maximum of x1 (phase 0), resampled on a phase grid.
    last = min(int(round(ref / h)) + steps, chunk - 1)
    lo = last - steps
    t0 = refined_max(out[:, 0], lo, last) * h
    phases = t0 - period + np.arange(CYCLE_SAMPLES) / CYCLE_SAMPLES * period
    states = np.column_stack([np.interp(phases, tau, out[:, j]) for j in range(4)])
    stiff = max(stiffness_bound(s, shape) for s in states)
    return LockedCycle(period=period, states=states, left_lag=lag, max_stiffness=stiff)


def locked_cycle(params_or_shape) -> LockedCycle:
    """
    Return the anti-phase locked cycle of the coupled model (cached per shape).

    Found once per shape ``(a, b, c, gamma, sigma, k)``: the right oscillator starts on
    F = 0, the left one half an uncoupled period behind, and the coupled model is integrated
    with RK4 at ``CALIBRATION_STEPS`` steps per period, ``CALIBRATION_PERIODS`` periods at a
    time, until the left/right lag changes by less than 1e-4 of a period.  0.1 to 0.3 s for
    most shapes, up to about 8 s at the slowest corners of the ranges (weak sigma with large
    k * gamma); cached per shape.
    """
    if isinstance(params_or_shape, CocpgParams):
        shape = params_or_shape.shape
    else:
        shape = tuple(float(v) for v in params_or_shape)
    if len(shape) != len(SHAPE_NAMES):
        raise ValueError(f'shape must be the {len(SHAPE_NAMES)} values {SHAPE_NAMES}')
    if shape not in _CACHE:
        store_locked_cycle(shape, _locked_cycle(shape))
    _CACHE.move_to_end(shape)
    return _CACHE[shape]


def time_scale(params: CocpgParams) -> float:
    """Return ``dtau/dt = omega * T_cycle``: model time per second of real time."""
    return params.omega * locked_cycle(params).period


def rhs(t: float, y, params: CocpgParams):
    """
    Return ``dy/dt`` in real time (1/s): ``f(t, y, p)`` for ``scipy.integrate.solve_ivp``.

    ``dy/dt = omega * T_cycle * dy/dtau`` with ``dy/dtau`` from :func:`model.field`.
    """
    return time_scale(params) * field(y, params.shape)
