"""
The paper's knobs on the harmonic map: d11, d22, p1, p3, the per-leg trims and the shape.

The harmonic map's coefficients hold at the parameter values in force when they were given
(a params file, a fit, or the population default with the default parameters): its
*departure* (:attr:`cocpg_core.map_params.MapConfig.departure`).  At the departure the output
is exactly the coefficients' curves; a change from there acts as on the paper's map
(docs/MODEL.md, "The knobs on each map"):

- ``d11``: the hips' swing about their mean times ``d11_departure / d11`` (the paper's hip is
  ``x1 / d11``, Eq. 21);
- ``d22``: the knees' swing times the paper map's knee swing ratio at the departure
  (:class:`Basis`, tabulated from the model over d22);
- ``p1``, ``p3``: the hips and the knees shifted by their change (deg);
- ``{side}_{joint}_gain``: that joint's swing times ``gain / gain_departure``;
- ``{side}_{joint}_offset``: that joint shifted by its change (deg);
- the shape (``b``, and a, c, gamma, sigma, k): each leg's curves are read at a warped phase
  (:func:`warp`), so that the hip's flexion share changes as the paper map's does between
  the departure's locked cycle and the cycle in force.

Each joint's angle is ``c0 + offset + factor * rho * series(warp(phi))`` (output_map.py: c0
the curve's mean, ``rho`` the radius, ``phi`` its leg oscillator's phase).  The warp is a
smooth (C2) circle map with mean speed 1, so the stride frequency stays omega, both joints of
a leg are read at the same warped phase (the knee keeps its timing relative to its hip), and
the gait phase (~/phase) is unchanged: only where the curves are read moves.
"""

from collections import OrderedDict
import math
from typing import Sequence, Tuple

import numpy as np

from .cycle import locked_cycle
from .output_map import KNEE_GAIN, KNEE_HIP_MIX, peak_phase, series_pair
from .params import CocpgParams, GAIN_NAMES, OFFSET_NAMES, SPECS

KNOB_NAMES = ('d11', 'd22', 'p1', 'p3') + GAIN_NAMES + OFFSET_NAMES
# The warp's speed (d read phase / d gait phase) stays within these: the share follows the
# paper map's as far as the curves can be sped up or slowed down that much.
WARP_MIN_SPEED = 0.2
WARP_MAX_SPEED = 3.0
KNEE_GRID = 192  # d22 values of the knee swing table, log-spaced over d22's range
_F1 = 1.0 - 0.4 + 1.0 / 9.0  # F(1) of the warp's ramp (see _ramp)
_G_MAX = 1.0 / _F1           # the ramp's largest slope over a unit interval
# Over the extension the ramp is read at x ** EXTENSION_SKEW: its speed-up or slow-down comes
# later in stance, away from the knee's loading-response flexion (high curvature) just after
# the hip's maximum: at b = -35 the knee's peak acceleration falls by a quarter on the
# default curves and on GaitPrint's fit (docs/MODEL.md); C2 still (the ramp is flat to x^3).
EXTENSION_SKEW = 1.25
IDENTITY = ((1.0,) * 4, (0.0,) * 4)  # (swing factors, offsets): the departure's


def _ramp(x: float) -> float:
    """
    Return a C2 ramp from 0 at x = 0 to 1 at x = 1, flat at both ends.

    Its slope is ``(1 - y^4)^2 / F(1)`` with ``y = 2x - 1``: zero with its derivative at
    both ends and flatter in the middle than the smootherstep's (largest slope 1.41, not
    1.88), so the warp distorts the curve less for the same shift.
    """
    y = 2.0 * x - 1.0
    y4 = y * y * y * y
    return 0.5 + 0.5 * y * (1.0 - 0.4 * y4 + y4 * y4 / 9.0) / _F1


def warp(phi: float, mark: float, ext: float, shift: float) -> float:
    """
    Return the phase at which a leg's curves are read at gait phase ``phi`` (not wrapped).

    ``mark`` is the hip curve's maximum, ``ext`` the gait-phase length of its extension
    (maximum to minimum) after the warp, ``shift`` how much longer its flexion is than the
    curve's own (strides).  ``phi + shift * S(phi - mark)``, with S rising by the C2 ramp
    from 0 to 1 over the extension and falling back over the flexion: the maximum stays at
    ``mark``, the minimum moves ``shift`` earlier, and one stride stays one stride.
    """
    if shift == 0.0:
        return phi
    u = (phi - mark) % 1.0
    if u < ext:
        s = _ramp((u / ext) ** EXTENSION_SKEW)
    else:
        s = 1.0 - _ramp((u - ext) / (1.0 - ext))
    return phi + shift * s


def warp_array(phi, mark: float, ext: float, shift: float) -> np.ndarray:
    """Return :func:`warp` for an array of gait phases."""
    phi = np.asarray(phi, dtype=float)
    if shift == 0.0:
        return phi
    u = (phi - mark) % 1.0
    x = np.where(u < ext, (u / ext) ** EXTENSION_SKEW, (u - ext) / (1.0 - ext))
    y = 2.0 * x - 1.0
    y4 = y ** 4
    r = 0.5 + 0.5 * y * (1.0 - 0.4 * y4 + y4 * y4 / 9.0) / _F1
    return phi + shift * np.where(u < ext, r, 1.0 - r)


def _largest_slope(skew: float) -> float:
    x = np.linspace(0.0, 1.0, 20001)
    y = 2.0 * x ** skew - 1.0
    r = 0.5 + 0.5 * y * (1.0 - 0.4 * y ** 4 + y ** 8 / 9.0) / _F1
    return float((np.diff(r) / np.diff(x)).max())


_G_EXT = _largest_slope(EXTENSION_SKEW)  # the extension's ramp's largest slope


def shift_range(ext_curve: float) -> Tuple[float, float]:
    """Return the flexion shifts a curve of extension ``ext_curve`` can take (strides)."""
    v, w, e = WARP_MIN_SPEED, WARP_MAX_SPEED, ext_curve

    def slowed(g, arc):  # the slowed arc (length arc + d) stays at WARP_MIN_SPEED or faster
        return (1.0 - v) * arc / (g - 1.0 + v)

    def hurried(g, arc):  # the hurried arc (length arc - d) at WARP_MAX_SPEED or slower
        return (w - 1.0) * arc / (g + w - 1.0)

    return (-min(slowed(_G_EXT, e), hurried(_G_MAX, 1.0 - e)),
            min(slowed(_G_MAX, 1.0 - e), hurried(_G_EXT, e)))


def leg_warp(mark: float, ext_curve: float, share_shift: float) -> Tuple[float, float, float]:
    """Return ``(mark, ext, shift)`` of :func:`warp` for a flexion share change (clamped)."""
    lo, hi = shift_range(ext_curve)
    d = lo if share_shift < lo else (hi if share_shift > hi else share_shift)
    return mark, ext_curve - d, d


# --- what a departure and a cycle give ---------------------------------------------------

def flexion_share(cycle) -> float:
    """Return the paper map's hip flexion share on a locked cycle: x1's minimum to maximum."""
    hit = _SHARES.get(id(cycle))
    if hit is not None and hit[0] is cycle:
        return hit[1]
    x = np.asarray(cycle.states)[:, 0]
    n = len(x)
    i_max, i_min = _refined(x, int(np.argmax(x))), _refined(-x, int(np.argmin(x)))
    share = float(((i_max - i_min) / n) % 1.0)
    _SHARES[id(cycle)] = (cycle, share)
    _trim(_SHARES)
    return share


def _refined(v, i: int) -> float:
    """Return the index of the maximum of the periodic samples ``v`` near ``i`` (parabola)."""
    n = len(v)
    ym, y0, yp = v[(i - 1) % n], v[i], v[(i + 1) % n]
    den = ym - 2.0 * y0 + yp
    return i + (0.0 if den == 0.0 else 0.5 * (ym - yp) / den)


def paper_knee_swing(states, d11: float, d22, theta: float) -> np.ndarray:
    """Return the paper map's right knee swing (deg, peak to peak) on ``states`` per d22."""
    s = np.asarray(states, dtype=float)
    d22 = np.atleast_1d(np.asarray(d22, dtype=float))
    inner = KNEE_GAIN * (s[None, :, 1] / d22[:, None] - KNEE_HIP_MIX * s[None, :, 0] / d11) \
        + theta
    knee = inner * inner
    return knee.max(axis=1) - knee.min(axis=1)


class Basis:
    """
    What the knobs act from, for one departure (:func:`basis`, cached).

    ``share``: the paper map's hip flexion share on the departure's locked cycle; the knee
    swing ratio of the paper's map over d22 (the departure's d11, theta and cycle), 1 at the
    departure's d22, tabulated on KNEE_GRID log-spaced values and interpolated in log d22.
    """

    def __init__(self, departure: CocpgParams):
        self.departure = departure
        self._cycle = locked_cycle(departure.shape)
        self.share = flexion_share(self._cycle)
        self._log_d22 = self._ratio = None  # the knee table, made at the first other d22
        dep = departure
        self._dep = (dep.d11, dep.d22, dep.p1, dep.p3) + dep.gains + tuple(
            getattr(dep, n) for n in OFFSET_NAMES)

    def knee_ratio(self, d22: float) -> float:
        """Return the paper map's knee swing at ``d22`` over that at the departure's."""
        if d22 == self.departure.d22:
            return 1.0
        if self._ratio is None:
            self._knee_table()
        x, r = self._log_d22, self._ratio
        u = math.log(d22)
        if u <= x[0]:
            return r[0]
        if u >= x[-1]:
            return r[-1]
        i = _bisect(x, u)
        w = (u - x[i]) / (x[i + 1] - x[i])
        return r[i] + w * (r[i + 1] - r[i])

    def _knee_table(self) -> None:
        dep, states = self.departure, self._cycle.states
        lo, hi = SPECS['d22'].low, SPECS['d22'].high
        grid = np.unique(np.r_[np.geomspace(lo, hi, KNEE_GRID), dep.d22])
        swing = paper_knee_swing(states, dep.d11, grid, dep.theta)
        own = paper_knee_swing(states, dep.d11, dep.d22, dep.theta)[0]
        self._log_d22 = np.log(grid).tolist()
        self._ratio = (swing / own).tolist()

    def factors(self, values) -> Tuple[Tuple[float, ...], Tuple[float, ...]]:
        """
        Return ``(swing factors, offsets deg)`` per joint for the knob ``values``.

        ``values``: a mapping (or an object with attributes) of KNOB_NAMES.
        """
        get = values.__getitem__ if hasattr(values, '__getitem__') else \
            (lambda n: getattr(values, n))
        d11, d22, p1, p3 = (get(n) for n in ('d11', 'd22', 'p1', 'p3'))
        dep = self._dep
        hip = dep[0] / d11 if d11 != dep[0] else 1.0
        knee = self.knee_ratio(d22)
        gains = [get(n) for n in GAIN_NAMES]
        offs = [get(n) for n in OFFSET_NAMES]
        factor = []
        offset = []
        for j in range(4):
            g = gains[j] / dep[4 + j] if gains[j] != dep[4 + j] else 1.0
            factor.append((hip if j < 2 else knee) * g)
            shared = (p1 - dep[2]) if j < 2 else (p3 - dep[3])
            offset.append(shared + (offs[j] - dep[8 + j]))
        return tuple(factor), tuple(offset)


def _bisect(x: Sequence[float], u: float) -> int:
    """Return i with x[i] <= u < x[i + 1] (x increasing, x[0] <= u < x[-1])."""
    lo, hi = 0, len(x) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if x[mid] <= u:
            lo = mid
        else:
            hi = mid
    return lo


CACHE = 32
_SHARES: 'OrderedDict[int, Tuple[object, float]]' = OrderedDict()
_BASES: 'OrderedDict[CocpgParams, Basis]' = OrderedDict()
_MARKS: 'OrderedDict[tuple, tuple]' = OrderedDict()


def basis(departure: CocpgParams) -> Basis:
    """
    Return the :class:`Basis` of ``departure`` (cached; its cycle is computed if new).

    The caches of this module are used by the node's executor thread (which fills them, in
    cocpg_ros/map_config.py) and its sample thread: each step is one dict operation, and an
    entry the other thread evicted meanwhile is only computed again.
    """
    hit = _BASES.get(departure)
    if hit is None:
        hit = _BASES[departure] = Basis(departure)
        _trim(_BASES)
    else:
        _touch(_BASES, departure)
    return hit


def _touch(cache, key) -> None:
    try:
        cache.move_to_end(key)
    except KeyError:  # evicted by the other thread since it was read
        pass


def _trim(cache) -> None:
    while len(cache) > CACHE:
        try:
            cache.popitem(last=False)
        except KeyError:
            return


def landmarks(coefficients) -> Tuple[float, float, float, float]:
    """
    Return ``(mark, extension)`` of the right hip's curve, then of the left hip's (strides).

    ``mark`` is the phase of the curve's maximum, ``extension`` how long it takes from there
    to its minimum; ``coefficients`` the four arrays (the hips first), cached.
    """
    key = (tuple(coefficients[0]), tuple(coefficients[1]))
    hit = _MARKS.get(key)
    if hit is None:
        out = []
        for c in key:
            top = peak_phase(c)
            low = peak_phase([-v for v in c])
            out += [top, (low - top) % 1.0]
        hit = _MARKS[key] = tuple(out)
        _trim(_MARKS)
    return hit


# --- the map with its knobs ---------------------------------------------------------------

def knob_angles(x1: float, x2: float, x3: float, x4: float, table, coefficients,
                factors, warps) -> Tuple[float, ...]:
    """
    Return ``(right_hip, left_hip, right_knee, left_knee)`` in deg: one state, plain floats.

    As :func:`cocpg_core.output_map.harmonic_angles` with ``factors`` (swing factors and
    offsets per joint, :meth:`Basis.factors`) and ``warps`` (``(mark, ext, shift)`` per leg,
    right then left); with :data:`IDENTITY` and zero shifts the very same numbers.
    """
    rh, lh, rk, lk = coefficients
    f, o = factors
    hip_r, knee_r = _leg(table, x1, x2, rh, rk, warps[0])
    hip_l, knee_l = _leg(table, x3, x4, lh, lk, warps[1])
    return (rh[0] + o[0] + f[0] * hip_r, lh[0] + o[1] + f[1] * hip_l,
            rk[0] + o[2] + f[2] * knee_r, lk[0] + o[3] + f[3] * knee_l)


def _leg(table, x: float, y: float, hip, knee, w) -> Tuple[float, float]:
    """Return the swings (rho times the series) of one leg's hip and knee."""
    ph, rho = table.phase_rho(x, y)
    h, k = series_pair(warp(ph, w[0], w[1], w[2]), hip, knee)
    return rho * h, rho * k


def knob_angles_array(states, table, coefficients, factors, warps) -> np.ndarray:
    """Return :func:`knob_angles` for states (n, 4) as angles (n, 4) in deg (numpy)."""
    from .output_map import curve
    s = np.asarray(states, dtype=float)
    f, o = factors
    out = np.empty((len(s), 4))
    for leg, (x, y) in enumerate(((s[:, 0], s[:, 1]), (s[:, 2], s[:, 3]))):
        ph, rho = table.phase_rho_array(x, y)
        ph = warp_array(ph, *warps[leg])
        for j in (leg, leg + 2):
            c = np.asarray(coefficients[j], dtype=float)
            out[:, j] = c[0] + o[j] + f[j] * (rho * (curve(c, ph) - c[0]))
    return out


def warps_for(cycle, share_departure: float, marks: Sequence[float]):
    """Return the two legs' ``(mark, ext, shift)`` on ``cycle`` (:func:`leg_warp`)."""
    d = flexion_share(cycle) - share_departure
    return (leg_warp(marks[0], marks[1], d), leg_warp(marks[2], marks[3], d))


def map_knobs(config, params: CocpgParams):
    """Return ``(factors, warps)`` of a map with a departure for ``params`` (on its cycle)."""
    dep = config.departure
    if dep.replace(omega=params.omega) == params:  # at the departure: nothing to compute
        return IDENTITY, ((0.0, 0.5, 0.0), (0.0, 0.5, 0.0))
    b = basis(dep)
    return (b.factors(params),
            warps_for(locked_cycle(params.shape), b.share, landmarks(config.coefficients)))


def circular_mix(a: float, b: float, s: float) -> float:
    """Return the phase ``s`` of the way from ``a`` to ``b`` the short way round, in [0, 1)."""
    d = (b - a + 0.5) % 1.0 - 0.5
    return (a + s * d) % 1.0
