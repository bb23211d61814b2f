"""
Fit the harmonic output map per leg to a wearer's recording (``cocpg fit``'s default map).

Each joint's mean stride (cut at the right hip's maximum, :func:`cocpg_core.compare.strides`)
becomes a Fourier series over its own leg's phase (:func:`cocpg_core.output_map.fit_curve`);
the fit is judged on strides it did not see (even strides fitted, odd ones held out), and
warns when the recording is too short or too irregular for one average shape.
"""

from dataclasses import dataclass
import time
from typing import Dict, List, Optional, Tuple

import numpy as np

from .compare import strides
from .cycle import locked_cycle
from .params import CocpgParams

MIN_STRIDES = 5  # the fewest strides a fit (this one, and the shape fit's) takes

# short below RELIABLE_STRIDES kept strides, and too irregular when its stride durations vary
# by more than IRREGULAR_CV (coefficient of variation; GaitPrint's is 0.011), when a joint's
# strides differ from their mean by more than IRREGULAR_DEG RMS (median over strides;
# GaitPrint's largest is 1.3 deg), when more than IRREGULAR_DROPPED of the strides found had
# to be left out, or when the held-out error exceeds the in-sample one by HELD_OUT_GAP_DEG.
RELIABLE_STRIDES = 10
IRREGULAR_CV = 0.06
IRREGULAR_DEG = 6.0
IRREGULAR_DROPPED = 0.2
HELD_OUT_GAP_DEG = 2.0


@dataclass
class HarmonicFit:
    """
    The harmonic map fitted per leg to a recording, and how well it predicts strides.

    ``coefficients``: four ``[c0, a1, b1, ...]`` arrays (deg), right hip, left hip, right
    knee, left knee, each over its own leg's phase (the left one ``left_lag`` behind the
    right; map_params.py).  Errors are medians over strides of per-stride RMS and maximum
    (deg) of the fitted curve against each measured stride, phase-normalised from one right
    hip maximum to the next: ``in_sample`` on the strides fitted, ``held_out`` on the others
    (``split``: alternate strides; ``held_out_halves``: fitted on the first half, checked on
    the second).
    """

    coefficients: Tuple[Tuple[float, ...], ...]
    omega: float
    left_lag: float
    harmonics: int
    strides: int
    target: np.ndarray
    in_sample: Dict[str, Dict[str, float]]
    held_out: Dict[str, Dict[str, float]]
    held_out_halves: Dict[str, Dict[str, float]]
    warnings: List[str]
    seconds: float = 0.0
    kind: str = 'harmonic'

    def angles_at(self, phase) -> np.ndarray:
        """Return the joint angles (n, 4) in deg on the cycle at right-leg phases ``phase``."""
        from .output_map import curve
        ph = np.asarray(phase, dtype=float) % 1.0
        own = (ph, (ph - self.left_lag) % 1.0, ph, (ph - self.left_lag) % 1.0)
        return np.column_stack([curve(c, p) for c, p in zip(self.coefficients, own)])

    def stream(self, t, t_phase0: float) -> np.ndarray:
        """Return the steady gait (n, 4) deg at times ``t``, at phase 0 at ``t_phase0``."""
        return self.angles_at(self.omega * (np.asarray(t, dtype=float) - t_phase0))

    def map_config(self):
        """Return the node's :class:`~cocpg_core.map_params.MapConfig` of this fit."""
        from .map_params import MapConfig
        return MapConfig(kind='harmonic', coefficients=self.coefficients, cadence=self.omega,
                         follow_cadence=1.0)


def _stride_errors(coef_right_phase, samples, phases) -> Dict[str, Dict[str, float]]:
    from .output_map import curve
    fitted = np.column_stack([curve(c, phases) for c in coef_right_phase])
    d = samples - fitted[None]
    rms = np.sqrt(np.mean(d ** 2, axis=1))
    mx = np.abs(d).max(axis=1)
    return {j: {'rms': float(np.median(rms[:, i])), 'max_abs': float(np.median(mx[:, i]))}
            for i, j in enumerate(('right_hip', 'left_hip', 'right_knee', 'left_knee'))}


def fit_harmonic(t, angles, left_lag: float = 0.5, harmonics: Optional[int] = None
                 ) -> HarmonicFit:
    """
    Fit the harmonic output map per leg to a recording (``t`` s, ``angles`` (n, 4) deg).

    The strides are cut at the right hip's maxima and phase-normalised
    (:func:`cocpg_core.compare.strides`); each joint's curve is the least-squares Fourier
    series of ``harmonics`` terms (default ``output_map.HARMONICS``) over all strides; the
    four curves are shifted together so that the right hip's maximum is at phase 0 (gait
    phase 0, ``~/phase``), and the left ones are expressed in the left oscillator's own
    phase, ``left_lag`` behind (the locked cycle's).  Raises ValueError for fewer than
    ``MIN_STRIDES`` strides; ``warnings`` says when the recording is too short or too
    irregular to trust (module constants).
    """
    from .output_map import fit_curve, HARMONICS, peak_phase, rotate
    t0 = time.perf_counter()
    k = HARMONICS if harmonics is None else int(harmonics)
    st = strides(t, angles, min_strides=MIN_STRIDES)
    samples = st.samples
    m, points = samples.shape[0], samples.shape[1]
    phases = np.arange(points) / points

    def fit(sel):
        mean = samples[sel].mean(axis=0)
        return [fit_curve(phases, mean[:, j], k) for j in range(4)]

    def aligned(coef):
        shift = peak_phase(coef[0])
        return [rotate(c, shift) for c in coef], shift

    idx = np.arange(m)
    even, odd = idx[0::2], idx[1::2]
    first, second = idx[:m // 2], idx[m // 2:]
    c_even = fit(even)
    in_sample = _stride_errors(c_even, samples[even], phases)
    held_out = _stride_errors(c_even, samples[odd], phases)
    held_halves = _stride_errors(fit(first), samples[second], phases)
    coef, _ = aligned(fit(idx))
    # The left leg in its own oscillator's phase: left(phi_R) = C_L(phi_R - left_lag).
    own = [coef[0], rotate(coef[1], left_lag), coef[2], rotate(coef[3], left_lag)]
    warnings = []
    if m < RELIABLE_STRIDES:
        warnings.append(f'only {m} strides: too short to trust (held-out errors rest on '
                        f'{len(odd)} strides); record at least {RELIABLE_STRIDES} strides of '
                        'steady walking')
    cv = float(np.std(st.durations) / np.mean(st.durations))
    if cv > IRREGULAR_CV:
        warnings.append(f'irregular: stride durations vary by {100 * cv:.1f} % (more than '
                        f'{100 * IRREGULAR_CV:.0f} %); the fitted shape is an average of '
                        'different gaits')
    spread = np.sqrt(np.mean((samples - samples.mean(axis=0)) ** 2, axis=1))
    worst = float(np.median(spread, axis=0).max())
    if worst > IRREGULAR_DEG:
        warnings.append(f'irregular: strides differ from their mean by {worst:.1f} deg RMS '
                        f'(median over strides; more than {IRREGULAR_DEG:g} deg)')
    found = m + st.dropped
    if found and st.dropped / found > IRREGULAR_DROPPED:
        warnings.append(f'irregular: {st.dropped} of {found} strides left out (pauses, gaps, '
                        'outliers)')
    gap = max(held_out[j]['rms'] - in_sample[j]['rms'] for j in held_out)
    gap_h = max(held_halves[j]['rms'] - in_sample[j]['rms'] for j in held_halves)
    if max(gap, gap_h) > HELD_OUT_GAP_DEG:
        warnings.append(f'held-out strides fit worse than the fitted ones by up to '
                        f'{max(gap, gap_h):.1f} deg RMS: the gait changes within the '
                        'recording')
    return HarmonicFit(coefficients=tuple(tuple(float(v) for v in c) for c in own),
                       omega=st.frequency, left_lag=float(left_lag), harmonics=k, strides=m,
                       target=samples.mean(axis=0), in_sample=in_sample, held_out=held_out,
                       held_out_halves=held_halves, warnings=warnings,
                       seconds=time.perf_counter() - t0)


def harmonic_model(config, params: CocpgParams) -> HarmonicFit:
    """
    Return the harmonic map of ``config`` at ``params.omega`` as a model to evaluate.

    On the cycle (its steady gait): the curves in force at omega, the left leg
    ``left_lag`` of the shape's locked cycle behind.  No errors: nothing was fitted.
    """
    empty = {j: {'rms': float('nan'), 'max_abs': float('nan')}
             for j in ('right_hip', 'left_hip', 'right_knee', 'left_knee')}
    coef = config.at(params.omega)
    return HarmonicFit(coefficients=tuple(tuple(c) for c in coef), omega=params.omega,
                       left_lag=locked_cycle(params).left_lag,
                       harmonics=(max(len(c) for c in coef) - 1) // 2, strides=0,
                       target=np.zeros((0, 4)), in_sample=empty, held_out=empty,
                       held_out_halves=empty, warnings=[])
