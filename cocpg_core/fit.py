"""
Fit the COCPG, and by the same procedure the Rayleigh baseline, to a wearer's recorded gait.

The procedure (docs/RESULTS.md, "How the fit works"):

1. Target.  The recording (both hips and knees, deg) is cut into strides at the right hip's
   maximum flexion (:func:`cocpg_core.compare.strides`: pauses, outlier strides and strides
   over a sampling gap left out; at least ``MIN_STRIDES``) and averaged over phase: a mean
   stride of ``PHASE_POINTS`` phases per joint.  omega is one over the median stride.
2. Shape.  Each candidate shape gives a locked cycle over the same phases
   (:func:`cocpg_core.batch.locked_cycles`: all candidates of a round in one vectorised
   integration).  A coarse grid over the shape is scored, then refined by ``ROUNDS`` rounds
   of a 3-point grid per parameter around the best, at half the spacing each round.
3. Output map, for each candidate and each phase offset of up to ``MAX_SHIFT`` phases
   between the model's phase 0 and the wearer's (the best is kept: a wave whose shape differs
   from the wearer's is best placed elsewhere than peak on peak; the same for both models).
   Hips: ``hip = x / d11 + p1`` is linear in ``1 / d11`` and ``p1``: least squares in closed
   form, whose RMS scores the candidate.  For the best one, the knees:
   ``(0.05 (x2 / d22 - 0.8 hip') + theta)^2 + p3`` by nonlinear least squares in ``d22,
   theta, p3`` (scipy).  The hips choose the shape (with ``knee_weight`` > 0 the knees are
   weighted in) because the cardioid exists for them (the time ratio) and the knee map of
   Eq. 27, a single square, cannot follow a real knee's stance flexion: scored together, the
   knees pull the shape away from the hips' (docs/RESULTS.md).
4. Legs.  Where the recording's left and right legs differ (:func:`legs_differ`: ranges apart
   by more than ``ASYM_RANGE`` of their mean, or means by more than ``ASYM_OFFSET_DEG``), the
   hips' or the knees' map gets per-leg gains and offsets (``right_hip_gain`` ...).
5. Ranges.  Fitted values are brought into the node's ranges (:func:`_into_ranges`: a shared
   offset beyond its range passes the rest to the legs' offsets; what is clipped is listed
   in ``FitResult.adjustments``, with the values that sit at a bound of the search).

What a steady gait cannot tell: gamma (the pull towards the cycle) changes the locked cycle
by less than 0.35 deg over its whole range, so it is not fitted and keeps its default; sigma
and k change it by about 1 deg and are fitted, but loosely (tests/test_fit.py states the
tolerances).  The result is built into :class:`~cocpg_core.params.CocpgParams`, which
validates it against the node's ranges.
"""

from dataclasses import dataclass, field
import itertools
import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
from scipy.optimize import least_squares

from .batch import locked_cycles
from .compare import PHASE_POINTS, strides
from .cycle import locked_cycle
from .harmonic_fit import (  # noqa: F401  (the harmonic fit, imported from here too)
    fit_harmonic, harmonic_model, HarmonicFit, MIN_STRIDES, RELIABLE_STRIDES)
from .model import KNEE_GAIN, KNEE_HIP_MIX, map_angles
from .params import CocpgParams, GAIN_NAMES, OFFSET_NAMES, SHAPE_NAMES, SPECS
from .rayleigh import PAPER as RAYLEIGH_PAPER, rayleigh_cycles

# Starting values of 0.05 / d22 times the cycle's x2 range (the defaults' is about 10).
KNEE_STARTS = (3.0, 10.0, 30.0)
FINE = 10  # a fitted model's cycle is kept at FINE * PHASE_POINTS phases
ASYM_RANGE = 0.05       # legs differ: ranges apart by more than this share of their mean ...
ASYM_OFFSET_DEG = 1.0   # ... or means apart by more than this (deg)
# The model's phase 0 may sit up to MAX_SHIFT / PHASE_POINTS of a stride from the measured
# one (the right hip's maximum); the best is fitted, for both models alike: a wave whose
# shape differs from the wearer's is best placed elsewhere than peak on peak.
MAX_SHIFT = 20
ROUNDS = 3
# Coarse grid of the COCPG shape: the ranges of a, b and c that give walking-like time
# ratios (|b| beyond 35 saturates, docs/MODEL.md), with sigma and k at their defaults.
COCPG_GRID = {
    'a': (3.5, 4.5, 5.5, 6.5),
    'b': tuple(np.arange(-30.0, 30.1, 5.0)),
    'c': (-5.5, -4.5, -3.5, -2.5),
    'sigma': (SPECS['sigma'].default,),
    'k': (SPECS['k'].default,),
}
COCPG_STEP = {'a': 1.0, 'b': 5.0, 'c': 1.0, 'sigma': 1.5, 'k': 0.4}
COCPG_BOUNDS_B = (-35.0, 35.0)  # beyond, the time ratio saturates (docs/MODEL.md)
# The Rayleigh oscillator's one shape parameter is mu = d l / k; d is searched with l and k
# at the paper's values (d = 0.14 is the paper's own; larger d makes a relaxation wave).
RAYLEIGH_GRID = {'d': (0.14, 1.0, 5.0, 10.0, 20.0, 40.0, 80.0)}
RAYLEIGH_STEP = {'d': 5.0}
RAYLEIGH_BOUNDS = {'d': (0.14, 150.0)}  # below 0.14 the wave is as sinusoidal


@dataclass
class MapFit:
    """The output map fitted to one cycle, and its RMS per joint (deg)."""

    d11: float
    d22: float
    theta: float
    gains: Tuple[float, float, float, float]
    offsets: Tuple[float, float, float, float]  # full per-joint offsets (deg)
    rms: np.ndarray
    asymmetric: Tuple[bool, bool] = (False, False)  # (hips, knees)

    def angles(self, states) -> np.ndarray:
        """Map model states (last axis of 4) to joint angles in deg (same shape)."""
        s = np.asarray(states, dtype=float)
        return map_angles(s.T, self.d11, self.d22, self.theta, self.gains, self.offsets).T


@dataclass
class FitResult:
    """A fitted model: its parameters, map, cycle over phase and how well it fits."""

    kind: str                       # 'COCPG' or 'ROCPG'
    omega: float
    shape: Dict[str, float]
    map: MapFit  # noqa: A003 - the output map, as the paper calls it
    cycle: np.ndarray               # (m, 4) model states over a stride, phase i / m
    target: np.ndarray              # (PHASE_POINTS, 4) measured mean stride (deg)
    strides: int
    evaluations: int
    seconds: float
    params: Optional[CocpgParams] = None   # COCPG only
    history: List[float] = field(default_factory=list)  # best RMS after each round
    phase_shift: float = 0.0  # stride share by which the model's phase 0 follows the wearer's
    adjustments: Optional['Adjustments'] = None  # COCPG only: clipped values, bounds reached

    @property
    def rms(self) -> float:
        """Return the RMS over all joints of the fitted mean stride (deg)."""
        return float(np.sqrt(np.mean(self.map.rms ** 2)))

    def angles_at(self, phase) -> np.ndarray:
        """Return the model's joint angles (n, 4) in deg at gait phases ``phase`` (n,)."""
        p = (np.asarray(phase, dtype=float) % 1.0) * len(self.cycle)
        n = len(self.cycle)
        i = np.floor(p).astype(int) % n
        w = (p - np.floor(p))[:, None]
        states = (1.0 - w) * self.cycle[i] + w * self.cycle[(i + 1) % n]
        return self.map.angles(states)

    def stream(self, t, t_phase0: float) -> np.ndarray:
        """Return the steady gait (n, 4) deg at times ``t``, at phase 0 at ``t_phase0``."""
        return self.angles_at(self.omega * (np.asarray(t, dtype=float) - t_phase0))


def from_params(params: CocpgParams, points: int = 1000) -> FitResult:
    """Return the COCPG of ``params`` (its locked cycle and map) as a model to evaluate."""
    lc = locked_cycle(params)
    cycle = np.array([lc.state_at(i / points) for i in range(points)])
    m = MapFit(d11=params.d11, d22=params.d22, theta=params.theta, gains=params.gains,
               offsets=params.offsets, rms=np.full(4, np.nan))
    shape = dict(zip(SHAPE_NAMES, params.shape))
    return FitResult(kind='COCPG', omega=params.omega, shape=shape, map=m, cycle=cycle,
                     target=np.zeros((0, 4)), strides=0, evaluations=0, seconds=0.0,
                     params=params)


# --- the output map ---------------------------------------------------------------------

def _fit_hips(x, target, asym):
    """Least squares ``target ≈ alpha x + beta`` per candidate; x (n, P, 2), target (P, 2)."""
    if asym:
        xm = x.mean(axis=1, keepdims=True)
        tm = target.mean(axis=0)
        dx = x - xm
        alpha = np.sum(dx * (target - tm), axis=1) / np.maximum(np.sum(dx * dx, axis=1), 1e-300)
        beta = tm - alpha * xm[:, 0]
    else:
        xf = x.reshape(len(x), -1)
        tf = target.reshape(-1)
        xm = xf.mean(axis=1, keepdims=True)
        dx = xf - xm
        a1 = np.sum(dx * (tf - tf.mean()), axis=1) / np.maximum(np.sum(dx * dx, axis=1), 1e-300)
        b1 = tf.mean() - a1 * xm[:, 0]
        alpha = np.column_stack([a1, a1])
        beta = np.column_stack([b1, b1])
    resid = alpha[:, None, :] * x + beta[:, None, :] - target
    return alpha, beta, np.sqrt(np.mean(resid ** 2, axis=1))


def _knee_residual(p, x2, hip, target, asym):
    a_, theta = p[0], p[1]
    u = a_ * x2 - KNEE_GAIN * KNEE_HIP_MIX * hip + theta
    # The knee gains multiply the square: not the same as scaling d22 and theta, since the
    # hip term inside keeps its fixed weight; so a common gain is fitted even for legs alike.
    if asym:
        return (np.exp(p[2:4]) * u * u + p[4:6] - target).ravel()
    return (np.exp(p[2]) * u * u + p[3] - target).ravel()


def _fit_knees(x2, hip, target, asym, bounded, starts=None):
    """
    Fit the knee map to one cycle: x2 (P, 2) states, hip (P, 2) deg without offsets.

    Started from several scales of ``0.05 / d22`` relative to the cycle's x2 range (so that
    a state of any size, the Rayleigh oscillator's too, starts near its fit) and both signs
    of theta; the COCPG is held to its parameter ranges (``bounded``).
    """
    inf = np.inf
    if bounded:
        lo_a, hi_a = KNEE_GAIN / SPECS['d22'].high, KNEE_GAIN / SPECS['d22'].low
        lo_t, hi_t, lim_p3, lim_o = -10.0, 10.0, 45.0, 65.0
    else:
        lo_a, hi_a, lo_t, hi_t, lim_p3, lim_o = 1e-12, inf, -inf, inf, inf, inf
    span = max(float(np.ptp(x2)), 1e-12)
    lg = (np.log(SPECS['right_knee_gain'].low), np.log(SPECS['right_knee_gain'].high))
    best = None
    for ratio in starts or KNEE_STARTS:
        for theta0 in (SPECS['theta'].default, -SPECS['theta'].default):
            a0 = float(np.clip(ratio / span, lo_a * 1.001, hi_a * 0.999))
            if asym:
                p0 = [a0, theta0, 0.0, 0.0, 0.0, 0.0]
                lb = [lo_a, lo_t, lg[0], lg[0], -lim_o, -lim_o]
                ub = [hi_a, hi_t, lg[1], lg[1], lim_o, lim_o]
            else:
                p0 = [a0, theta0, 0.0, 0.0]
                lb = [lo_a, lo_t, lg[0], -lim_p3]
                ub = [hi_a, hi_t, lg[1], lim_p3]
            r = least_squares(_knee_residual, p0, bounds=(lb, ub),
                              args=(x2, hip, target, asym), x_scale='jac', max_nfev=200)
            if best is None or r.cost < best.cost:
                best = r
    return best


def fit_map(cycle, target, asym_hips=False, asym_knees=False,
            bounded=True, knee_starts=None) -> Optional[MapFit]:
    """
    Fit the output map to one cycle (P, 4) over phase; None if it needs values out of range.

    ``bounded``: keep d11 and the hip gains inside the COCPG's ranges (the Rayleigh baseline
    is not bound by them: its state has another scale).
    """
    alpha, beta, _ = _fit_hips(cycle[None, :, [0, 2]], target[:, :2], asym_hips)
    alpha, beta = alpha[0], beta[0]
    if np.any(alpha <= 0.0):
        return None
    d11 = 1.0 / float(np.sqrt(alpha[0] * alpha[1]))
    g_hip = (float(np.sqrt(alpha[0] / alpha[1])), float(np.sqrt(alpha[1] / alpha[0])))
    if bounded and not (SPECS['d11'].low <= d11 <= SPECS['d11'].high
                        and SPECS['right_hip_gain'].low <= g_hip[0] <= SPECS['right_hip_gain'].high
                        and SPECS['right_hip_gain'].low <= g_hip[1]
                        <= SPECS['right_hip_gain'].high):
        return None
    hip_shared = cycle[:, [0, 2]] / d11
    r = _fit_knees(cycle[:, [1, 3]], hip_shared, target[:, 2:], asym_knees, bounded,
                   knee_starts)
    a_, theta = r.x[0], r.x[1]
    if asym_knees:
        g_knee = (float(np.exp(r.x[2])), float(np.exp(r.x[3])))
        o_knee = (float(r.x[4]), float(r.x[5]))
    else:
        g_knee = (float(np.exp(r.x[2])),) * 2
        o_knee = (float(r.x[3]), float(r.x[3]))
    m = MapFit(d11=d11, d22=KNEE_GAIN / float(a_), theta=float(theta),
               gains=(g_hip[0], g_hip[1], g_knee[0], g_knee[1]),
               offsets=(float(beta[0]), float(beta[1]), o_knee[0], o_knee[1]),
               rms=np.zeros(4), asymmetric=(asym_hips, asym_knees))
    m.rms = np.sqrt(np.mean((m.angles(cycle) - target) ** 2, axis=0))
    return m


def _score_maps(cycles, target, bounded, knee_weight):
    """
    Score each cycle (inf where it fails): the weighted RMS over joints of its map's fit.

    With ``knee_weight`` 0 only the hips count and their closed-form fit is all it takes.
    """
    scores = np.full(len(cycles), np.inf)
    shifts = np.zeros(len(cycles), dtype=int)
    good = [i for i, c in enumerate(cycles) if c is not None]
    if not good:
        return scores, shifts
    x0 = np.array([cycles[i][:, [0, 2]] for i in good])
    hip_ms = np.full(len(good), np.inf)
    best_shift = np.zeros(len(good), dtype=int)
    for shift in range(-MAX_SHIFT, MAX_SHIFT + 1):
        alpha, _, hip_rms = _fit_hips(np.roll(x0, shift, axis=1), target[:, :2], False)
        d11 = 1.0 / np.maximum(alpha[:, 0], 1e-300)
        valid = alpha[:, 0] > 0.0
        if bounded:
            valid &= (d11 >= SPECS['d11'].low) & (d11 <= SPECS['d11'].high)
        ms = np.where(valid, np.mean(hip_rms ** 2, axis=1), np.inf)
        better = ms < hip_ms
        hip_ms[better], best_shift[better] = ms[better], shift
    for n, i in enumerate(good):
        if not np.isfinite(hip_ms[n]):
            continue
        shifts[i] = best_shift[n]
        if knee_weight > 0.0:
            m = fit_map(np.roll(cycles[i], best_shift[n], axis=0), target, bounded=bounded,
                        knee_starts=KNEE_STARTS[1:2])  # one start while screening
            if m is None:
                continue
            knee_ms = float(np.mean(m.rms[2:] ** 2))
            scores[i] = float(np.sqrt((hip_ms[n] + knee_weight * knee_ms) / (1.0 + knee_weight)))
        else:
            scores[i] = float(np.sqrt(hip_ms[n]))
    return scores, shifts


def legs_differ(target) -> Tuple[bool, bool]:
    """
    Return whether the measured legs differ, (hips, knees), on the mean stride ``target``.

    They differ when the left and right ranges differ by more than ``ASYM_RANGE`` of their
    mean or their means by more than ``ASYM_OFFSET_DEG``: what per-leg gains and offsets can
    take up, and what a shared map would leave as error on both legs.
    """
    out = []
    for r, l in ((0, 1), (2, 3)):
        ranges = np.ptp(target[:, [r, l]], axis=0)
        means = target[:, [r, l]].mean(axis=0)
        out.append(bool(abs(ranges[0] - ranges[1]) > ASYM_RANGE * ranges.mean()
                        or abs(means[0] - means[1]) > ASYM_OFFSET_DEG))
    return out[0], out[1]


def choose_legs(cycle, target, bounded=True) -> MapFit:
    """Fit the map with per-leg trims for the joints whose legs differ (:func:`legs_differ`)."""
    hips, knees = legs_differ(target)
    best = fit_map(cycle, target, asym_hips=hips, asym_knees=knees, bounded=bounded)
    return best if best is not None else fit_map(cycle, target, bounded=bounded)


# --- the search -------------------------------------------------------------------------

def _grid(values: Dict[str, Sequence[float]]) -> List[Dict[str, float]]:
    names = list(values)
    return [dict(zip(names, combo)) for combo in itertools.product(*values.values())]


def _search(cycles_of: Callable, grid, step, bounds, target, bounded, knee_weight, progress,
            check=None):
    """Coarse grid, then ROUNDS rounds of 3-point refinement: (best, shift, n, history)."""
    candidates = _grid(grid)
    evaluations = 0
    history = []
    best, best_score, best_shift = None, np.inf, 0
    spacing = dict(step)
    for rnd in range(ROUNDS + 1):
        cycles = cycles_of(candidates)
        evaluations += len(candidates)
        if check is not None and rnd == 0:
            check(cycles, target)
        scores, shifts = _score_maps(cycles, target, bounded, knee_weight)
        i = int(np.argmin(scores))
        if scores[i] < best_score:
            best, best_score, best_shift = candidates[i], float(scores[i]), int(shifts[i])
        history.append(best_score)
        if progress:
            progress(f'round {rnd} of {ROUNDS}: {len(candidates)} candidates, best score '
                     f'{best_score:.2f} deg')
        if best is None:
            raise ValueError('no candidate shape fits the recording within the parameter '
                             'ranges: is it a walking gait, in degrees, flexion positive?')
        if rnd == ROUNDS:
            break
        spacing = {n: s / 2.0 for n, s in spacing.items()}
        around = {}
        for n, v in best.items():
            lo, hi = bounds[n]
            pts = sorted({float(np.clip(v + d, lo, hi)) for d in (-spacing[n], 0.0, spacing[n])})
            around[n] = pts
        candidates = _grid(around)
    return best, best_shift, evaluations, history


def _cocpg_cycles(candidates):
    shapes = np.array([[c['a'], c['b'], c['c'], SPECS['gamma'].default, c['sigma'], c['k']]
                       for c in candidates])
    res = locked_cycles(shapes, PHASE_POINTS)
    return [res.states[i] if res.ok[i] else None for i in range(len(candidates))]


def _rayleigh_cycles(candidates):
    res = rayleigh_cycles([c['d'] for c in candidates], points=PHASE_POINTS)
    return [res.states[i] if res.ok[i] else None for i in range(len(candidates))]


def measured_target(t, angles) -> Tuple[np.ndarray, int, float]:
    """
    Return the mean stride (P, 4) deg, its stride count and the stride frequency (Hz).

    Strides as :func:`cocpg_core.compare.strides` keeps them (pauses, outliers and strides
    over a gap left out); the frequency is one over the median stride.  At least
    ``MIN_STRIDES`` are needed.
    """
    st = strides(t, angles, min_strides=MIN_STRIDES)
    return st.samples.mean(axis=0), len(st), st.frequency


@dataclass
class Adjustments:
    """What the fit changed to stay inside the node's ranges, and what sits at a bound."""

    clipped: List[str] = field(default_factory=list)
    at_bounds: List[str] = field(default_factory=list)


def _into_ranges(values: Dict[str, float]) -> Tuple[Dict[str, float], Adjustments]:
    """
    Bring fitted values into the parameter ranges, saying what changed.

    A shared offset (p1, p3) beyond its range passes the rest to both legs' offsets, which
    keeps the output; anything still outside is clipped, and listed.
    """
    out = dict(values)
    adj = Adjustments()
    for shared, legs in (('p1', OFFSET_NAMES[:2]), ('p3', OFFSET_NAMES[2:])):
        v = out[shared]
        c = min(max(v, SPECS[shared].low), SPECS[shared].high)
        if c != v:
            out[shared] = c
            for leg in legs:
                out[leg] += v - c
            adj.clipped.append(f'{shared} {v:.4g} -> {c:.4g} deg, the rest moved to both '
                               "legs' offsets")
    for name, v in out.items():
        spec = SPECS[name]
        c = min(max(v, spec.low), spec.high)
        if c != v:
            adj.clipped.append(f'{name} {v:.4g} -> {c:.4g} {spec.unit}')
            out[name] = c
    for name in ('a', 'b', 'c', 'sigma', 'k', 'd11', 'd22', 'theta') + GAIN_NAMES:
        lo, hi = COCPG_BOUNDS_B if name == 'b' else (SPECS[name].low, SPECS[name].high)
        if out[name] <= lo or out[name] >= hi:
            adj.at_bounds.append(f'{name} = {out[name]:.4g} (range [{lo:g}, {hi:g}])')
    return out, adj


def _check_reach(cycles, target) -> None:
    """Refuse a recording whose hip swing no shape of the grid reaches within d11's range."""
    widths = [float(np.ptp(c[:, 0])) for c in cycles if c is not None]
    lo, hi = min(widths) / SPECS['d11'].high, max(widths) / SPECS['d11'].low
    hip = np.ptp(target[:, :2], axis=0)
    if not (lo <= hip.min() and hip.max() <= hi):
        raise ValueError(
            f'the recording swings the hips {hip[0]:.0f} / {hip[1]:.0f} deg (right / left, '
            f'mean stride); the generator, with d11 in [{SPECS["d11"].low:g}, '
            f'{SPECS["d11"].high:g}], reaches {lo:.1f} to {hi:.0f} deg: is it a walking gait, '
            'in degrees, flexion positive?')


def fit_cocpg(t, angles, knee_weight: float = 0.0, progress=None) -> FitResult:
    """
    Fit the COCPG to a recording; return a :class:`FitResult` whose ``params`` the node takes.

    ``t`` (s), ``angles`` (n, 4) deg in the order right hip, left hip, right knee, left knee.
    ``knee_weight``: weight of the knees against the hips in the choice of the shape (0: the
    shape is fitted to the hips, the knee map then to the knees; see the module).
    """
    t0 = time.perf_counter()
    target, n_strides, omega = measured_target(t, angles)
    lo, hi = SPECS['omega'].low, SPECS['omega'].high
    if not lo <= omega <= hi:
        raise ValueError(f'the recording walks at {omega:.3f} strides/s; the generator '
                         f'allows omega in [{lo:g}, {hi:g}] Hz')
    bounds = {n: (SPECS[n].low, SPECS[n].high) for n in COCPG_STEP}
    bounds['b'] = COCPG_BOUNDS_B
    best, shift, n_eval, history = _search(_cocpg_cycles, COCPG_GRID, COCPG_STEP, bounds,
                                           target, True, knee_weight, progress, _check_reach)
    cycle = np.roll(_cocpg_cycles([best])[0], shift, axis=0)
    m = choose_legs(cycle, target)
    shape = dict(best, gamma=SPECS['gamma'].default)
    values = dict(shape, omega=omega, d11=m.d11, d22=m.d22, theta=m.theta,
                  p1=0.5 * (m.offsets[0] + m.offsets[1]), p3=0.5 * (m.offsets[2] + m.offsets[3]))
    for j, (g, o) in enumerate(zip(GAIN_NAMES, OFFSET_NAMES)):
        shared = values['p1'] if j < 2 else values['p3']
        values[g] = m.gains[j]
        values[o] = m.offsets[j] - shared
    values, adj = _into_ranges({n: float(v) for n, v in values.items()})
    params = CocpgParams(**values)
    # What the node will run: the scalar calibration's cycle and the (range-checked) map,
    # FINE times finer than the target (smooth streams from angles_at), shifted as fitted.
    lc = locked_cycle(params)
    n = FINE * PHASE_POINTS
    cycle = np.array([lc.state_at((i - shift * FINE) / n) for i in range(n)])
    m = MapFit(d11=params.d11, d22=params.d22, theta=params.theta, gains=params.gains,
               offsets=params.offsets, rms=np.zeros(4), asymmetric=m.asymmetric)
    m.rms = np.sqrt(np.mean((m.angles(cycle[::FINE]) - target) ** 2, axis=0))
    return FitResult(kind='COCPG', omega=omega, shape=shape, map=m, cycle=cycle, target=target,
                     strides=n_strides, evaluations=n_eval + 1,
                     seconds=time.perf_counter() - t0, params=params, history=history,
                     phase_shift=shift / PHASE_POINTS, adjustments=adj)


def fit_rayleigh(t, angles, knee_weight: float = 0.0, progress=None) -> FitResult:
    """Fit the Rayleigh baseline (ROCPG) to a recording with the COCPG's procedure."""
    t0 = time.perf_counter()
    target, n_strides, omega = measured_target(t, angles)
    best, shift, n_eval, history = _search(_rayleigh_cycles, RAYLEIGH_GRID, RAYLEIGH_STEP,
                                           RAYLEIGH_BOUNDS, target, False, knee_weight,
                                           progress)
    cycle = np.roll(_rayleigh_cycles([best])[0], shift, axis=0)
    m = choose_legs(cycle, target, bounded=False)
    fine = rayleigh_cycles([best['d']], points=FINE * PHASE_POINTS).states[0]
    shape = {'d': best['d'], 'l': RAYLEIGH_PAPER['l'], 'k': RAYLEIGH_PAPER['k']}
    return FitResult(kind='ROCPG', omega=omega, shape=shape, map=m,
                     cycle=np.roll(fine, shift * FINE, axis=0), target=target,
                     strides=n_strides, evaluations=n_eval + 1,
                     seconds=time.perf_counter() - t0, history=history,
                     phase_shift=shift / PHASE_POINTS)


# --- the harmonic map, per leg ----------------------------------------------------------
