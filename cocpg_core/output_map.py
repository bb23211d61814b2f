"""
The output map: model state -> joint angles (deg), written once for every caller.

The paper's map (Eqs. 21, 24, 27 as read in docs/MODEL.md): per leg, the hip is the first
state of its oscillator scaled, ``hip = g_hip * x1 / d11 + o_hip``, and the knee one square
of a mix of both states, ``knee = g_knee * (KNEE_GAIN * (x2 / d22 - KNEE_HIP_MIX * x1 / d11)
+ theta)^2 + o_knee`` (x3, x4 for the left leg).  ``o`` are the full per-joint offsets (p1
or p3 plus the per-leg trim).

:func:`paper_angles` uses only arithmetic, so the same code maps one state of plain floats
(the reference pipeline, once per sample, where numpy's overhead would cost more than the
map) and arrays of states (fitting, plots, the simulator).

The harmonic map (:func:`harmonic_angles`, the node's default) reads each
joint from its leg oscillator's phase and radius on the locked cycle; see below.
"""

from collections import OrderedDict
import math
from typing import Sequence, Tuple

import numpy as np

KNEE_GAIN = 0.05  # scale of the knee's inner term (Eq. 27)
KNEE_HIP_MIX = 0.8  # share of the hip state subtracted in the knee map (Eq. 27)


def paper_angles(x1, x2, x3, x4, d11: float, d22: float, theta: float,
                 gains: Sequence[float] = (1.0,) * 4,
                 offsets: Sequence[float] = (0.0,) * 4) -> Tuple:
    """
    Return ``(right_hip, left_hip, right_knee, left_knee)`` in degrees.

    Parameters
    ----------
    x1, x2, x3, x4 : float or numpy.ndarray (same shape)
        The state in model coordinates.
    d11, d22, theta : float
        The shared scales and the knee constant.
    gains, offsets : 4 floats each
        Per-joint amplitude factors and full offsets (deg), order as the joints.

    """
    h_r = x1 / d11
    h_l = x3 / d11
    k_r = KNEE_GAIN * (x2 / d22 - KNEE_HIP_MIX * h_r) + theta
    k_l = KNEE_GAIN * (x4 / d22 - KNEE_HIP_MIX * h_l) + theta
    return (gains[0] * h_r + offsets[0], gains[1] * h_l + offsets[1],
            gains[2] * k_r * k_r + offsets[2], gains[3] * k_l * k_l + offsets[3])


# --- the harmonic map -------------------------------------------------------------------
#
# Each joint's angle is a truncated Fourier series of its leg oscillator's phase on the
# locked cycle, read from the state (docs/MODEL.md, "The harmonic output map"):
#
#     angle = c0 + rho * sum_k (a_k cos(2 pi k phi) + b_k sin(2 pi k phi))
#
# with ``phi`` the oscillator's phase and ``rho`` its radius relative to the cycle, both from
# the polar angle and radius of the state around the centroid of the cycle's loop (the cycle
# is star-shaped about it for every shape in the parameter ranges, tests/test_output_map.py).
# On the cycle rho = 1 and the angle is the curve; off it, the swing about the mean scales
# with the radius and the phase is the polar phase, so a perturbation shows in the output and
# decays as the state returns to the cycle.  Coefficients are ordered
# ``[c0, a1, b1, a2, b2, ...]`` (deg); each leg's phase is its own oscillator's (0 = that
# oscillator's maximum of x1 or x3, the right one being the gait phase of ~/phase).

HARMONICS = 6         # harmonics per joint of the fit and the population default (MODEL.md)
MAX_HARMONICS = 10    # most harmonics a coefficient array may hold (21 values)
COEFFICIENT_LIMIT = 180.0  # largest |coefficient| accepted (deg)
POLAR_BINS = 2048     # bins of the polar-angle tables (phase and radius), per cycle
RHO_MAX = 2.0         # the radius ratio is capped here: far off the cycle the swing stays
#                       within twice its amplitude about the mean (the limiter bounds it too)
TWO_PI = 2.0 * math.pi


class PolarTable:
    """
    Phase and radius of an oscillator state from its polar angle about the cycle's centroid.

    Built once per locked cycle (its right oscillator's loop; the left one runs on the same
    loop).  :meth:`phase_rho` costs one atan2, one hypot and two table interpolations.

    Parameters
    ----------
    states : numpy.ndarray, shape (n, >= 2)
        One period of the locked cycle at phases ``i / n`` (:attr:`LockedCycle.states`).

    Raises
    ------
    ValueError
        If the loop is not star-shaped about its centroid (the polar angle would not be a
        phase); no shape in the parameter ranges does this.

    """

    def __init__(self, states, bins: int = POLAR_BINS):
        pts = np.asarray(states, dtype=float)[:, :2]
        x, y = pts[:, 0], pts[:, 1]
        x2, y2 = np.roll(x, -1), np.roll(y, -1)
        cross = x * y2 - x2 * y
        area = 0.5 * float(cross.sum())
        if abs(area) < 1e-12:
            raise ValueError('the cycle has no area: no polar phase')
        self.cx = float(((x + x2) * cross).sum() / (6.0 * area))
        self.cy = float(((y + y2) * cross).sum() / (6.0 * area))
        psi = np.unwrap(np.arctan2(y - self.cy, x - self.cx))
        self.sign = 1.0 if psi[-1] > psi[0] else -1.0
        psi = self.sign * psi
        if not np.all(np.diff(psi) > 0.0):
            raise ValueError('the cycle is not star-shaped about its centroid: its polar angle '
                             'is not a phase')
        n = len(pts)
        r = np.hypot(x - self.cx, y - self.cy)
        self.psi0 = float(psi[0])
        grid = self.psi0 + TWO_PI * np.arange(bins + 1) / bins
        knots = np.r_[psi, psi[0] + TWO_PI]
        self.phase = np.interp(grid, knots, np.r_[np.arange(n) / n, 1.0])
        self.inv_radius = 1.0 / np.interp(grid, knots, np.r_[r, r[0]])
        self.bins = bins
        self._scale = bins / TWO_PI
        self._ph = self.phase.tolist()
        self._ir = self.inv_radius.tolist()

    def phase_rho(self, x: float, y: float) -> Tuple[float, float]:
        """Return ``(phase in [0, 1), radius / cycle radius capped at RHO_MAX)`` of (x, y)."""
        dx, dy = x - self.cx, y - self.cy
        u = (self.sign * math.atan2(dy, dx) - self.psi0) % TWO_PI
        pos = u * self._scale
        i = int(pos)
        if i >= self.bins:
            i = self.bins - 1
        w = pos - i
        ph, ir = self._ph, self._ir
        phase = (ph[i] + w * (ph[i + 1] - ph[i])) % 1.0
        rho = math.hypot(dx, dy) * (ir[i] + w * (ir[i + 1] - ir[i]))
        return phase, (rho if rho < RHO_MAX else RHO_MAX)

    def phase_rho_array(self, x, y) -> Tuple[np.ndarray, np.ndarray]:
        """Return :meth:`phase_rho` for arrays of states (same shapes)."""
        dx, dy = np.asarray(x, float) - self.cx, np.asarray(y, float) - self.cy
        u = (self.sign * np.arctan2(dy, dx) - self.psi0) % TWO_PI
        grid = np.arange(self.bins + 1) / self._scale
        phase = np.interp(u, grid, self.phase) % 1.0
        rho = np.hypot(dx, dy) * np.interp(u, grid, self.inv_radius)
        return phase, np.minimum(rho, RHO_MAX)


_TABLES: 'OrderedDict[int, Tuple[object, PolarTable]]' = OrderedDict()
TABLE_CACHE = 64  # cycles whose tables are kept


def polar_table(cycle) -> PolarTable:
    """Return the :class:`PolarTable` of a :class:`~cocpg_core.cycle.LockedCycle` (cached)."""
    key = id(cycle)
    hit = _TABLES.get(key)
    if hit is not None and hit[0] is cycle:
        _TABLES.move_to_end(key)
        return hit[1]
    table = PolarTable(cycle.states)
    _TABLES[key] = (cycle, table)  # the cycle is kept so that its id stays its own
    while len(_TABLES) > TABLE_CACHE:
        _TABLES.popitem(last=False)
    return table


def series(c: Sequence[float], cos1: float, sin1: float) -> float:
    """Return ``sum_k (a_k cos k t + b_k sin k t)`` (no c0) from cos t, sin t, plain floats."""
    out = 0.0
    ck, sk = cos1, sin1
    n = len(c)
    i = 1
    while i < n:
        out += c[i] * ck + c[i + 1] * sk
        i += 2
        if i < n:
            ck, sk = ck * cos1 - sk * sin1, sk * cos1 + ck * sin1
    return out


def harmonic_angles(x1: float, x2: float, x3: float, x4: float, table: PolarTable,
                    coefficients: Sequence[Sequence[float]]) -> Tuple[float, ...]:
    """
    Return ``(right_hip, left_hip, right_knee, left_knee)`` in deg: one state, plain floats.

    ``coefficients``: four ``[c0, a1, b1, ...]`` lists in the joints' order; the right joints
    use the phase and radius of (x1, x2), the left ones those of (x3, x4).
    """
    rh, lh, rk, lk = coefficients
    hip_r, knee_r = _leg(table, x1, x2, rh, rk)
    hip_l, knee_l = _leg(table, x3, x4, lh, lk)
    return hip_r, hip_l, knee_r, knee_l


def series_pair(ph: float, hip, knee) -> Tuple[float, float]:
    """
    Return the harmonic parts (no mean) of a leg's hip and knee series at phase ``ph``.

    The harmonics of the phase are computed once for both joints (by the angle-addition
    recurrence, one cos and one sin a call).
    """
    c1, s1 = math.cos(TWO_PI * ph), math.sin(TWO_PI * ph)
    ck, sk = c1, s1
    h = k = 0.0
    nh, nk = len(hip), len(knee)
    i = 1
    n = nh if nh > nk else nk
    while i < n:
        if i < nh:
            h += hip[i] * ck + hip[i + 1] * sk
        if i < nk:
            k += knee[i] * ck + knee[i + 1] * sk
        i += 2
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
    return h, k


def _leg(table: PolarTable, x: float, y: float, hip, knee) -> Tuple[float, float]:
    """Return (hip, knee) of one leg at its oscillator's state ``(x, y)``."""
    ph, rho = table.phase_rho(x, y)
    h, k = series_pair(ph, hip, knee)
    return hip[0] + rho * h, knee[0] + rho * k


def basis(phase, harmonics: int) -> np.ndarray:
    """Return the Fourier basis, shape (n, 1 + 2 * harmonics), at ``phase`` (n,)."""
    ph = np.asarray(phase, dtype=float)
    cols = [np.ones_like(ph)]
    for k in range(1, harmonics + 1):
        cols += [np.cos(TWO_PI * k * ph), np.sin(TWO_PI * k * ph)]
    return np.column_stack(cols)


def curve(coefficients: Sequence[float], phase) -> np.ndarray:
    """Return the curve of ``[c0, a1, b1, ...]`` at phases ``phase`` (deg; arrays)."""
    c = np.asarray(coefficients, dtype=float)
    return basis(phase, (len(c) - 1) // 2) @ c


def curve_rate(coefficients: Sequence[float], phase) -> np.ndarray:
    """Return d(curve)/d(phase) (deg per stride) at phases ``phase``."""
    c = np.asarray(coefficients, dtype=float)
    ph = np.asarray(phase, dtype=float)
    out = np.zeros_like(ph)
    for k in range(1, (len(c) - 1) // 2 + 1):
        w = TWO_PI * k
        out += w * (-c[2 * k - 1] * np.sin(w * ph) + c[2 * k] * np.cos(w * ph))
    return out


def fit_curve(phase, values, harmonics: int = HARMONICS) -> np.ndarray:
    """Least-squares ``[c0, a1, b1, ...]`` of ``values`` (n,) at phases ``phase`` (n,)."""
    coef, *_ = np.linalg.lstsq(basis(phase, harmonics), np.asarray(values, float), rcond=None)
    return coef


def rotate(coefficients: Sequence[float], shift: float) -> np.ndarray:
    """Return the coefficients of ``phi -> curve(phi + shift)`` (shift in strides)."""
    c = np.array(coefficients, dtype=float)
    out = c.copy()
    for k in range(1, (len(c) - 1) // 2 + 1):
        a, b = c[2 * k - 1], c[2 * k]
        cs, sn = math.cos(TWO_PI * k * shift), math.sin(TWO_PI * k * shift)
        out[2 * k - 1] = a * cs + b * sn
        out[2 * k] = b * cs - a * sn
    return out


def peak_phase(coefficients: Sequence[float], points: int = 4000) -> float:
    """Return the phase in [0, 1) of the curve's maximum (grid, then a parabola)."""
    ph = np.arange(points) / points
    v = curve(coefficients, ph)
    i = int(np.argmax(v))
    ym, y0, yp = v[i - 1], v[i], v[(i + 1) % points]
    den = ym - 2.0 * y0 + yp
    off = 0.0 if den == 0.0 else 0.5 * (ym - yp) / den
    return float(((i + off) / points) % 1.0)


def top_centroid(coefficients: Sequence[float], share: float = 0.25,
                 points: int = 1000, read=None) -> float:
    """
    Return the phase in [0, 1) of the centroid of the curve's top ``share`` of its range.

    The same event as the sync's hip maximum (cocpg_core/sync/events.py, ``EXTREME_SHARE``): the
    part of the curve above its maximum minus ``share`` of its range, weighted by how far
    above, centred on the maximum (circular).  For a skewed top it differs from the maximum.
    ``read``: the phase at which the curve is read at each phase (arrays; the knobs' warp,
    cocpg_core/knobs.py), None for the phase itself.
    """
    ph = np.arange(points) / points
    v = curve(coefficients, ph if read is None else read(ph))
    i = int(np.argmax(v))
    level = v[i] - share * (v[i] - v.min())
    w = np.clip(v - level, 0.0, None)
    d = (ph - ph[i] + 0.5) % 1.0 - 0.5
    return float((ph[i] + np.sum(w * d) / np.sum(w)) % 1.0)


def harmonic_angles_array(states, table: PolarTable, coefficients) -> np.ndarray:
    """Return the harmonic map of states (n, 4) as angles (n, 4) in deg (numpy)."""
    s = np.asarray(states, dtype=float)
    ph_r, rho_r = table.phase_rho_array(s[:, 0], s[:, 1])
    ph_l, rho_l = table.phase_rho_array(s[:, 2], s[:, 3])
    out = np.empty((len(s), 4))
    for j, (ph, rho) in enumerate(((ph_r, rho_r), (ph_l, rho_l), (ph_r, rho_r),
                                   (ph_l, rho_l))):
        c = np.asarray(coefficients[j], dtype=float)
        out[:, j] = c[0] + rho * (curve(c, ph) - c[0])
    return out
