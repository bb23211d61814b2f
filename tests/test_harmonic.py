"""The harmonic map in the reference, its population default and its fit."""

import math
import os

from cocpg_core.fit import fit_harmonic, RELIABLE_STRIDES
from cocpg_core.map_params import check_within_limits, MapConfig, population
from cocpg_core.normative import build_groups, PopulationDefault, read_schwartz
from cocpg_core.output_map import curve, curve_rate, fit_curve, HARMONICS, peak_phase
from cocpg_core.params import CocpgParams
from cocpg_core.reference import DEFAULT_LIMITS, Reference
import numpy as np
import pytest
from support.paths import GAITPRINT_CSV, ROOT, SHARED

RATE = 1000.0
DT = 1.0 / RATE
VMAX = np.array(DEFAULT_LIMITS.max_velocity)
PH = np.arange(400) / 400
DATA = next((d for d in (os.path.join(SHARED, 'gait-data'),
                         os.path.join(os.path.dirname(os.path.dirname(ROOT)), 'shared',
                                      'gait-data'),
                         os.environ.get('COCPG_GAIT_DATA', ''))
             if d and os.path.isdir(d)), None)
needs_data = pytest.mark.skipif(DATA is None, reason='shared gait data not present')


def run(ref, seconds):
    out = [ref.tick() for _ in range(int(round(seconds * RATE)))]
    return np.array([p for p, _ in out])


def assert_no_jump(pos):
    assert np.all(np.isfinite(pos))
    assert np.all(np.abs(np.diff(pos, axis=0)) <= VMAX * DT + 1e-12)


# --- the reference ----------------------------------------------------------------------

def test_reference_publishes_the_harmonic_curve_and_follows_cadence():
    ref = Reference(CocpgParams(), RATE, output_map=MapConfig())
    pos = np.degrees(run(ref, 5.0))[2000:]
    want = MapConfig().at(0.9)
    assert abs(pos[:, 2].max() - curve(want[2], PH).max()) < 0.2
    assert abs(pos[:, 2].min() - curve(want[2], PH).min()) < 0.2
    assert ref.limit_events == 0
    ref.set_params(CocpgParams(omega=1.2))
    pos = np.degrees(run(ref, 6.0))
    late = pos[3000:]
    fast = MapConfig().at(1.2)  # the population's faster gait: more knee flexion in swing
    assert abs(late[:, 2].max() - curve(fast[2], PH).max()) < 0.3
    assert curve(fast[2], PH).max() > curve(want[2], PH).max() + 1.0


@pytest.mark.parametrize('change', [
    {'coefficients': tuple(tuple(v + 10.0 if i == 0 else v for i, v in enumerate(c))
                           for c in MapConfig().coefficients)},
    {'kind': 'paper'}, {'cadence': 1.3}, {'follow_cadence': 0.0},
    {'coefficients': ((20.0, 15.0, 5.0),) * 2 + ((30.0, 10.0, -20.0, -5.0, -10.0),) * 2},
])
def test_map_changes_never_jump_and_land_on_the_new_map(change):
    ref = Reference(CocpgParams(), RATE, transition_time=1.0, output_map=MapConfig())
    before = run(ref, 3.0)
    new = MapConfig(**change)
    ref.set_output_map(new)
    pos = run(ref, 4.0)
    assert_no_jump(np.vstack([before, pos]))
    assert ref.limit_events == 0
    # After the transition the output is the new map's (the other map, or the new curves).
    check = Reference(CocpgParams(), RATE, transition_time=1.0, output_map=new)
    run(check, 3.0)
    ref2 = np.degrees(run(check, 4.0))[2000:]
    got = np.degrees(pos)[2000:]
    assert abs(got[:, 2].max() - ref2[:, 2].max()) < 0.3
    assert abs(got[:, 0].min() - ref2[:, 0].min()) < 0.3


def test_a_switch_cross_fades_between_the_maps():
    ref = Reference(CocpgParams(), RATE, transition_time=1.0, output_map=MapConfig())
    run(ref, 3.0)
    ref.set_output_map(MapConfig(kind='paper'))
    assert ref.in_transition
    run(ref, 0.5)
    assert 0.0 < ref._hmap[0] < 1.0  # halfway: both maps weighted
    run(ref, 0.6)
    assert ref._hmap[0] == 0.0 and not ref.in_transition


def test_curves_beyond_the_limits_are_refused_by_the_check():
    lo = [math.degrees(v) for v in DEFAULT_LIMITS.lower]
    hi = [math.degrees(v) for v in DEFAULT_LIMITS.upper]
    check_within_limits(MapConfig(), lo, hi)
    with pytest.raises(ValueError, match='harmonic.left_knee.*below the lower position'):
        check_within_limits(MapConfig(coefficients=MapConfig().coefficients[:3] + (
            (10.0, 0.0, 20.0),)), lo, hi)
    # The paper's map is not checked against the curve.
    check_within_limits(MapConfig(kind='paper', coefficients=((90.0, 80.0, 0.0),) * 4), lo, hi)
    for bad, words in (({'kind': 'x'}, 'output_map'),
                       ({'coefficients': ((1.0,),) * 4}, 'has 1 values'),
                       ({'coefficients': ((1.0, math.inf, 0.0),) * 4}, 'finite'),
                       ({'coefficients': ((1.0, 2.0, 3.0),) * 3}, '4 coefficient arrays'),
                       ({'cadence': 0.0}, 'harmonic.cadence'),
                       ({'follow_cadence': 2.0}, 'follow_cadence')):
        with pytest.raises(ValueError, match=words):
            MapConfig(**bad)


# --- the population default -------------------------------------------------------------

def _schwartz():
    d = os.path.join(DATA, 'schwartz2008')
    return read_schwartz(os.path.join(d, 'schwartz2008_sagittal_angles_by_speed.csv'),
                         os.path.join(d, 'schwartz2008_cycle_events_and_speed_groups.csv'))


@needs_data
def test_the_shipped_table_is_what_the_data_gives():
    built = build_groups(_schwartz())
    shipped = population().groups
    for b, s in zip(built, shipped):
        assert b.name == s.name and abs(b.frequency - s.frequency) < 1e-12
        np.testing.assert_allclose(b.hip, s.hip, atol=1e-6)
        np.testing.assert_allclose(b.knee, s.knee, atol=1e-6)


def test_the_table_module_imports_nothing_so_normative_and_it_form_no_cycle():
    import ast
    path = os.path.join(ROOT, 'cocpg_core', 'normative_table.py')
    with open(path, encoding='utf-8') as f:
        tree = ast.parse(f.read())
    imports = [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert imports == [], [ast.dump(n) for n in imports]
    assert population().groups[0].name == 'VerySlow'


@needs_data
@pytest.mark.parametrize('group', ['Slow', 'Free', 'Fast'])
def test_default_against_a_left_out_speed_group(group):
    """
    The default, built without one speed group, at that group's cadence against its curves.

    Within 5 deg RMS for hip and knee, peak knee speed within 20 %.
    """
    data = _schwartz()
    groups = build_groups(data)
    left = next(g for g in groups if g.name == group)
    pop = PopulationDefault(groups, leave_out=group)
    coef = pop.coefficients(left.frequency)
    f, ph, hip, knee = data[group]
    shift = peak_phase(fit_curve(ph, hip, HARMONICS))  # the group's hip maximum is phase 0
    at = (ph - shift) % 1.0
    for c, measured in ((coef[0], hip), (coef[2], knee)):
        rms = float(np.sqrt(np.mean((curve(c, at) - measured) ** 2)))
        assert rms < 5.0, rms
    normative = np.abs(curve_rate(fit_curve(ph, knee, 12), PH)).max() * f
    ours = np.abs(curve_rate(coef[2], PH)).max() * left.frequency
    assert abs(ours / normative - 1.0) < 0.2, (ours, normative)


def test_population_interpolates_and_holds_beyond_the_data():
    pop = population()
    lo, hi = pop.cadence_range
    assert 0.5 < lo < 0.6 and 1.2 < hi < 1.3
    np.testing.assert_allclose(pop.coefficients(0.2)[2], pop.coefficients(lo)[2])
    np.testing.assert_allclose(pop.coefficients(3.0)[0], pop.coefficients(hi)[0])
    mid = 0.5 * (pop.frequencies[1] + pop.frequencies[2])
    np.testing.assert_allclose(pop.coefficients(mid)[2], 0.5 * (
        np.array(pop.coefficients(pop.frequencies[1])[2])
        + np.array(pop.coefficients(pop.frequencies[2])[2])), atol=1e-9)


# --- the fit ----------------------------------------------------------------------------

def _gaitprint():
    from cocpg_ros.gait_io import read_gaitprint_csv
    path = GAITPRINT_CSV if os.path.exists(GAITPRINT_CSV) else (
        DATA and os.path.join(DATA, 'gaitprint', 'healthy_young.csv'))
    if not path or not os.path.exists(path):
        pytest.skip('shared gait data not present')
    return read_gaitprint_csv(path)


def test_fit_recovers_a_known_map_per_leg():
    rng = np.random.default_rng(3)
    true = [rng.normal(scale=[20, 10, 10, 4, 4, 2, 2]) for _ in range(4)]
    true[0][0], true[2][0] = 15.0, 25.0
    true[0] = np.array(true[0])
    # Make the right hip's maximum phase 0, as the fit puts it.
    from cocpg_core.output_map import rotate
    shift = peak_phase(true[0])
    right = [rotate(c, shift) for c in true]
    t = np.arange(0.0, 30.0, 0.005)
    ph = (1.1 * t) % 1.0
    angles = np.column_stack([curve(c, ph) for c in right])
    h = fit_harmonic(t, angles, left_lag=0.5, harmonics=3)
    assert abs(h.omega - 1.1) < 1e-3 and h.warnings == []
    assert np.abs(h.angles_at(PH) - np.column_stack([curve(c, PH) for c in right])).max() < 0.1
    for j in h.held_out:
        assert h.held_out[j]['rms'] < 0.1


def test_fit_on_gaitprint_and_on_degraded_versions():
    rec = _gaitprint()
    h = fit_harmonic(rec.t, rec.angles)
    assert h.warnings == [] and h.strides >= 40
    for j, e in h.held_out.items():
        assert e['rms'] < 2.0 and h.in_sample[j]['rms'] < 2.0, j
    assert h.seconds < 5.0
    # Noise and a sensor offset: still fitted; the offset moves c0 only.
    rng = np.random.default_rng(0)
    noisy = rec.angles + rng.normal(scale=1.0, size=rec.angles.shape) + [0, 0, 5.0, 0]
    hn = fit_harmonic(rec.t, noisy)
    assert abs(hn.coefficients[2][0] - h.coefficients[2][0] - 5.0) < 0.3
    # Held out, the noise counts (1 deg RMS) and it jitters the cuts at the hip maxima: seen
    # up to 3.0 deg RMS on the right knee against 1.2 without noise.
    assert all(e['rms'] < 3.5 for e in hn.held_out.values())
    # Time-warped strides (speed ramp 0.8 -> 1.2 of the original cadence): the shape holds.
    warp = rec.t[0] + np.cumsum(np.r_[0.0, np.diff(rec.t) / np.linspace(0.8, 1.2, len(rec.t) - 1)])
    hw = fit_harmonic(warp, rec.angles)
    assert any('irregular' in w for w in hw.warnings)  # durations vary by about 12 %
    assert np.abs(hw.angles_at(PH) - h.angles_at(PH)).max() < 4.0


def test_fit_warns_on_short_recordings_and_refuses_too_short_ones():
    rec = _gaitprint()
    n = np.searchsorted(rec.t, rec.t[0] + (RELIABLE_STRIDES - 2) * 1.13)
    h = fit_harmonic(rec.t[:n], rec.angles[:n])
    assert any('too short' in w for w in h.warnings)
    with pytest.raises(ValueError, match='strides'):
        fit_harmonic(rec.t[:500], rec.angles[:500])
