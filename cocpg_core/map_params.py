"""
Which output map the reference uses, and the harmonic map's coefficients: validated.

``output_map`` is ``'harmonic'`` (the default) or ``'paper'`` (Eqs. 21-27,
the model parameters d11, d22, p1, p3, theta and the per-leg trims).  The harmonic map is
four coefficient arrays ``[c0, a1, b1, ..., aK, bK]`` (deg; right hip, left hip, right knee,
left knee, each over its own leg's phase; :mod:`cocpg_core.output_map`) that hold at the
stride frequency ``cadence``; as omega moves away from it, ``follow_cadence`` of the
population's change with speed (:mod:`cocpg_core.normative`) is added:

    curve(omega) = coefficients + follow_cadence * (N(omega) - N(cadence))

with ``N`` the normative coefficients.  The defaults are the normative curves at 0.9 Hz
with ``follow_cadence = 1``: the population default at every cadence.

``departure`` is the model parameters at which the coefficients hold (None: those in force
when the map is given, :meth:`MapConfig.with_departure`); from there d11, d22, p1, p3, the
per-leg trims and the shape act on the curves as on the paper's map
(:mod:`cocpg_core.knobs`).
"""

from dataclasses import dataclass, replace
import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

from .normative import PopulationDefault
from .output_map import COEFFICIENT_LIMIT, curve, MAX_HARMONICS
from .params import CocpgParams

OUTPUT_MAPS = ('harmonic', 'paper')
JOINTS = ('right_hip', 'left_hip', 'right_knee', 'left_knee')
COEFFICIENT_NAMES = tuple(f'harmonic.{j}' for j in JOINTS)
CADENCE_RANGE = (0.1, 3.0)   # Hz, as omega's
FOLLOW_RANGE = (0.0, 1.0)
DEFAULT_CADENCE = 0.9        # Hz: the default omega
DEPARTURE_OMEGA = 0.9        # Hz: omega of every departure (it plays no part there)
CHECK_POINTS = 400           # phases at which a curve is checked against the limits

_POPULATION: Optional[PopulationDefault] = None


def population() -> PopulationDefault:
    """Return the population default (built once from :mod:`cocpg_core.normative_table`)."""
    global _POPULATION
    if _POPULATION is None:
        _POPULATION = PopulationDefault()
    return _POPULATION


def default_coefficients() -> Tuple[Tuple[float, ...], ...]:
    """Return the default coefficient arrays: the normative curves at DEFAULT_CADENCE."""
    return tuple(tuple(round(v, 4) for v in c)
                 for c in population().coefficients(DEFAULT_CADENCE))


def check_coefficients(name: str, values) -> Tuple[float, ...]:
    """Return ``values`` as a tuple of floats, or raise ValueError saying what is wrong."""
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be an array of numbers [c0, a1, b1, ...] (deg), got '
                         f'{values!r}') from None
    n = len(out)
    if n < 3 or n % 2 == 0 or n > 1 + 2 * MAX_HARMONICS:
        raise ValueError(f'{name} has {n} values; it needs an odd number from 3 to '
                         f'{1 + 2 * MAX_HARMONICS}: [c0, a1, b1, ..., aK, bK] with 1 <= K <= '
                         f'{MAX_HARMONICS} harmonics (deg)')
    for i, v in enumerate(out):
        if not math.isfinite(v) or abs(v) > COEFFICIENT_LIMIT:
            raise ValueError(f'{name}[{i}] = {v!r}: each coefficient must be finite and within '
                             f'[-{COEFFICIENT_LIMIT:g}, {COEFFICIENT_LIMIT:g}] deg')
    return out


@dataclass(frozen=True)
class MapConfig:
    """The output map in force: its kind and the harmonic map's parameters (validated)."""

    kind: str = 'harmonic'
    coefficients: Tuple[Tuple[float, ...], ...] = None
    cadence: float = DEFAULT_CADENCE
    follow_cadence: float = 1.0
    departure: Optional[CocpgParams] = None

    def __post_init__(self):
        if self.departure is not None and not isinstance(self.departure, CocpgParams):
            raise TypeError(f'departure must be CocpgParams or None, got '
                            f'{type(self.departure).__name__}')
        if self.kind not in OUTPUT_MAPS:
            raise ValueError(f'output_map must be one of {", ".join(OUTPUT_MAPS)}, got '
                             f'{self.kind!r}')
        coef = default_coefficients() if self.coefficients is None else self.coefficients
        if len(coef) != 4:
            raise ValueError(f'the harmonic map needs 4 coefficient arrays ({", ".join(JOINTS)})'
                             f', got {len(coef)}')
        object.__setattr__(self, 'coefficients', tuple(
            check_coefficients(n, c) for n, c in zip(COEFFICIENT_NAMES, coef)))
        for name, v, (lo, hi), unit in (('harmonic.cadence', self.cadence, CADENCE_RANGE, 'Hz'),
                                        ('harmonic.follow_cadence', self.follow_cadence,
                                         FOLLOW_RANGE, '1')):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f'{name} = {v!r} is out of range: allowed [{lo:g}, {hi:g}] '
                                 f'{unit}')
        object.__setattr__(self, 'cadence', float(self.cadence))
        object.__setattr__(self, 'follow_cadence', float(self.follow_cadence))

    def with_departure(self, params: CocpgParams) -> 'MapConfig':
        """Return this map with its departure at ``params`` (omega aside) if it has none."""
        if self.departure is not None:
            return self
        return replace(self, departure=params.replace(omega=DEPARTURE_OMEGA))

    @property
    def harmonic(self) -> bool:
        """Return True if the harmonic map is selected."""
        return self.kind == 'harmonic'

    def base(self) -> List[List[float]]:
        """
        Return ``coefficients - follow_cadence * N(cadence)`` (4 lists, padded alike).

        ``curve(omega) = base + follow_cadence * N(omega)``, linear in every parameter, so
        that a ramp between two configurations blends their curves at every omega.
        """
        n = self.length
        pop = population().coefficients(self.cadence)
        f = self.follow_cadence
        out = []
        for c, p in zip(self.coefficients, pop):
            c = list(c) + [0.0] * (n - len(c))
            p = list(p) + [0.0] * (n - len(p))
            out.append([a - f * b for a, b in zip(c, p)])
        return out

    @property
    def length(self) -> int:
        """Return the longest coefficient array (the population's included)."""
        return max(max(len(c) for c in self.coefficients), population().length)

    def at(self, omega: float) -> List[List[float]]:
        """Return the four coefficient lists in force at stride frequency ``omega`` (Hz)."""
        return effective(self.base(), self.follow_cadence, omega)


def effective(base: Sequence[Sequence[float]], follow: float, omega: float):
    """Return ``base + follow * N(omega)`` (4 lists), N padded to the base's length."""
    if follow == 0.0:
        return [list(b) for b in base]
    pop = population().coefficients(omega)
    out = []
    for b, p in zip(base, pop):
        row = list(b)
        for i in range(min(len(b), len(p))):
            row[i] += follow * p[i]
        out.append(row)
    return out


def curve_extremes(config: MapConfig, factors=None) -> List[Tuple[float, float, float, float]]:
    """
    Return per joint ``(min deg, its omega, max deg, its omega)`` of the curve on the cycle.

    ``factors``: the knobs' swing factors and offsets per joint
    (:meth:`cocpg_core.knobs.Basis.factors`; None: at the departure).  The knobs' warp of
    the phase moves where the curve is read, never its extremes.

    The coefficients are piecewise linear in omega (between the speed groups, constant
    beyond), so every phase's extremes over omega lie at the groups' frequencies or at
    ``cadence``: checking there checks every omega.
    """
    omegas = sorted(set(population().frequencies) | {config.cadence})
    if config.follow_cadence == 0.0:
        omegas = [config.cadence]
    ph = np.arange(CHECK_POINTS) / CHECK_POINTS
    out = []
    per = [config.at(w) for w in omegas]
    for j in range(4):
        lo = (math.inf, 0.0)
        hi = (-math.inf, 0.0)
        for w, coef in zip(omegas, per):
            v = curve(coef[j], ph)
            if factors is not None:
                v = coef[j][0] + factors[1][j] + factors[0][j] * (v - coef[j][0])
            lo = min(lo, (float(v.min()), w))
            hi = max(hi, (float(v.max()), w))
        out.append((lo[0], lo[1], hi[0], hi[1]))
    return out


def check_within_limits(config: MapConfig, lower_deg: Sequence[float],
                        upper_deg: Sequence[float], factors=None) -> None:
    """
    Raise ValueError if a harmonic curve leaves the position limits (deg) at any omega.

    ``factors`` as for :func:`curve_extremes`: the curves with the knobs in force.
    """
    if not config.harmonic:
        return
    knobs = ''
    if factors is not None and any(factors[0][j] != 1.0 or factors[1][j] != 0.0
                                   for j in range(4)):
        knobs = ' with the knobs in force (d11, d22, p1, p3, the per-leg gains and offsets)'
    for j, (lo, w_lo, hi, w_hi) in enumerate(curve_extremes(config, factors)):
        if lo < lower_deg[j]:
            raise ValueError(f'{COEFFICIENT_NAMES[j]}: the curve{knobs} reaches {lo:.2f} deg (at '
                             f'omega {w_lo:.3g} Hz), below the lower position limit of '
                             f'{JOINTS[j]} ({lower_deg[j]:.2f} deg)')
        if hi > upper_deg[j]:
            raise ValueError(f'{COEFFICIENT_NAMES[j]}: the curve{knobs} reaches {hi:.2f} deg (at '
                             f'omega {w_hi:.3g} Hz), above the upper position limit of '
                             f'{JOINTS[j]} ({upper_deg[j]:.2f} deg)')


def largest_follow(config: MapConfig, lower_deg: Sequence[float],
                   upper_deg: Sequence[float], step: float = 0.05) -> Optional[float]:
    """
    Return the largest follow_cadence whose curves stay within the limits at every omega.

    A multiple of ``step``, at most the config's; None if even 0 leaves the limits.
    """
    f = config.follow_cadence
    while f >= -1e-12:
        cfg = MapConfig(kind='harmonic', coefficients=config.coefficients,
                        cadence=config.cadence, follow_cadence=max(f, 0.0))
        try:
            check_within_limits(cfg, lower_deg, upper_deg)
            return max(f, 0.0)
        except ValueError:
            f = round(f - step, 10)
    return None
