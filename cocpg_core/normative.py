"""
The population default of the harmonic map: normative hip and knee curves that follow cadence.

Source: Schwartz MH, Rozumalski A, Trost JP (2008), *The effect of walking speed on the gait
of typically developing children*, J Biomech 41(8):1639-1650: mean sagittal hip and knee
angles at five walking speeds (very slow ... very fast; gait-data/schwartz2008, read its
PROVENANCE.md).  Each speed group's curves are fitted by ``HARMONICS`` harmonics over the
gait cycle and shifted so that phase 0 is the hip's maximum flexion (gait phase 0 of
docs/MODEL.md); the result is the table in :mod:`cocpg_core.normative_table`
(``scripts/build_normative.py`` writes it as plain rows, tests/test_harmonic.py checks it
against the data).

Cadence.  Schwartz et al. give the cadence of each group non-dimensionalised (Hof 1996):
steps per second divided by ``sqrt(g / L_leg)``.  With an adult leg of ``LEG_LENGTH_M`` the
stride frequency is ``f = cadence * sqrt(g / L) / 2`` (two steps per stride): 0.56, 0.75,
0.93, 1.09 and 1.25 Hz for the five groups.  Between those the coefficients are interpolated
linearly in omega (so every point of the curve is); below the slowest and above the fastest
they stay at the end group's (the data covers 0.56-1.25 Hz, 67-150 steps/min).
"""

import csv
from dataclasses import dataclass
import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

from .normative_table import GROUPS as _TABLE_ROWS
from .output_map import fit_curve, HARMONICS, peak_phase, rotate

G = 9.81            # m/s^2
LEG_LENGTH_M = 0.9  # adult leg length used to turn Schwartz's cadence into stride frequency
GROUPS = ('VerySlow', 'Slow', 'Free', 'Fast', 'VeryFast')


@dataclass(frozen=True)
class SpeedGroup:
    """One speed group: its stride frequency (Hz) and hip and knee coefficients (deg)."""

    name: str
    frequency: float
    hip: Tuple[float, ...]
    knee: Tuple[float, ...]


def stride_frequency(dimless_cadence: float, leg_length: float = LEG_LENGTH_M) -> float:
    """Return the stride frequency (Hz) of a non-dimensional cadence (steps, Hof 1996)."""
    return 0.5 * dimless_cadence * math.sqrt(G / leg_length)


def read_schwartz(angles_csv: str, events_csv: str):
    """
    Return ``{group: (cadence_hz, phase (50,), hip (50,), knee (50,))}`` from the two CSVs.

    Phase from foot contact, 0 to 0.98 (the 100 % point repeats 0 % and is left out).
    """
    def rows(path):
        with open(path, encoding='utf-8') as f:
            return list(csv.DictReader(line for line in f if not line.startswith('#')))

    cadence = {r['speed_group']: stride_frequency(float(r['dimless_cadence_mean']))
               for r in rows(events_csv)}
    curves = {}
    for r in rows(angles_csv):
        pct = float(r['pct_gait_cycle'])
        if pct < 100.0:
            curves.setdefault(r['speed_group'], []).append(
                (pct / 100.0, float(r['hip_flexion_mean_deg']), float(r['knee_flexion_mean_deg'])))
    out = {}
    for g in GROUPS:
        a = np.array(sorted(curves[g]))
        out[g] = (cadence[g], a[:, 0], a[:, 1], a[:, 2])
    return out


def build_groups(data, harmonics: int = HARMONICS) -> List[SpeedGroup]:
    """Fit each group's curves and put phase 0 at its hip maximum; slowest first."""
    out = []
    for g in GROUPS:
        f, ph, hip, knee = data[g]
        ch, ck = fit_curve(ph, hip, harmonics), fit_curve(ph, knee, harmonics)
        shift = peak_phase(ch)
        out.append(SpeedGroup(g, float(f), tuple(float(v) for v in rotate(ch, shift)),
                              tuple(float(v) for v in rotate(ck, shift))))
    return out


class PopulationDefault:
    """
    The normative curves at any cadence: coefficients interpolated between speed groups.

    Parameters
    ----------
    groups : sequence of SpeedGroup
        At least one, in order of rising frequency (default: all five of the table).
    leave_out : str, optional
        A group left out of the construction (for the leave-one-group-out check).

    """

    def __init__(self, groups: Optional[Sequence[SpeedGroup]] = None,
                 leave_out: Optional[str] = None):
        if groups is None:
            groups = [SpeedGroup(*row) for row in _TABLE_ROWS]
        groups = [g for g in groups if g.name != leave_out]
        if not groups:
            raise ValueError('the population default needs at least one speed group')
        self.groups = groups
        self.frequencies = [g.frequency for g in groups]
        # Per group, the four joints' coefficients (right hip, left hip, right knee, left
        # knee: the legs share the population's curves, each in its own phase).
        self._rows = [[list(g.hip), list(g.hip), list(g.knee), list(g.knee)] for g in groups]
        self.length = len(groups[0].hip)

    @property
    def cadence_range(self) -> Tuple[float, float]:
        """Return the stride frequencies (Hz) the data covers."""
        return self.frequencies[0], self.frequencies[-1]

    def segment(self, omega: float) -> Tuple[int, float]:
        """Return ``(i, u)``: omega lies at share u between groups i and i + 1 (clamped)."""
        f = self.frequencies
        if len(f) == 1 or omega <= f[0]:
            return 0, 0.0
        if omega >= f[-1]:
            return len(f) - 2, 1.0
        i = 0
        while omega > f[i + 1]:
            i += 1
        return i, (omega - f[i]) / (f[i + 1] - f[i])

    def coefficients(self, omega: float) -> List[List[float]]:
        """Return the four joints' coefficient lists at stride frequency ``omega`` (Hz)."""
        if len(self._rows) == 1:
            return [list(c) for c in self._rows[0]]
        i, u = self.segment(omega)
        lo, hi = self._rows[i], self._rows[i + 1]
        return [[a + u * (b - a) for a, b in zip(lo[j], hi[j])] for j in range(4)]
