"""
The paper's knobs on both output maps, offline: d11, d22, p1, p3, the per-leg trims and b.

On the harmonic map they act from the map's departure (cocpg_core/knobs.py); at the
departure the output is exactly the coefficients' curves.
"""

import math

from cocpg_core import knobs
from cocpg_core.analysis import stride_frequency, time_ratio
from cocpg_core.cycle import locked_cycle
from cocpg_core.knob_effects import changed, CHANGES, effect, measure, measure_angles
from cocpg_core.map_params import (check_within_limits, COEFFICIENT_NAMES, curve_extremes,
                                   MapConfig, population)
from cocpg_core.output_map import curve, harmonic_angles, harmonic_angles_array, polar_table
from cocpg_core.params import CocpgParams
from cocpg_core.reference import DEFAULT_LIMITS, Limits, Reference
from cocpg_core.simulate import simulate
import numpy as np
import pytest

RATE = 1000.0
DT = 1.0 / RATE
# The bounds: the harmonic map's effect against the paper map's (swing, mean, share).
SWING_TOL, MEAN_TOL, SHARE_TOL = 0.10, 0.5, 0.03


def run(ref, seconds):
    out = [ref.tick() for _ in range(int(round(seconds * RATE)))]
    return np.array([p for p, _ in out]), np.array([v for _, v in out])


def _assert_matches(h, p, quantity, label):
    if quantity == 'swing':
        assert abs(h / p - 1.0) <= SWING_TOL, f'{label}: harmonic x{h:.3f}, paper x{p:.3f}'
    elif quantity == 'mean':
        assert abs(h - p) <= MEAN_TOL, f'{label}: harmonic {h:+.2f}, paper {p:+.2f} deg'
    else:
        assert abs(h - p) <= SHARE_TOL, f'{label}: harmonic {h:+.3f}, paper {p:+.3f}'


# -- at the departure: today's curves, exactly ----------------------------------------------

# A wearer's departure unlike the defaults (a fitted file's values) and its own curves.
FITTED = CocpgParams(omega=1.1, d11=0.1, d22=0.02, p1=3.0, p3=1.0, b=5.0, theta=2.0,
                     right_hip_gain=1.2, left_knee_offset=-2.0)
FITTED_COEF = tuple(tuple(v) for v in population().coefficients(1.2))


@pytest.mark.parametrize('params, cfg', [
    (CocpgParams(omega=1.0), MapConfig()),
    (FITTED, MapConfig(coefficients=FITTED_COEF, cadence=1.2, follow_cadence=0.5)),
])
def test_at_the_departure_the_output_is_the_coefficients_curves_bit_for_bit(params, cfg):
    sim = simulate(params, 3.0, 200.0, output_map=cfg)
    today = harmonic_angles_array(sim.states, polar_table(locked_cycle(params)),
                                  cfg.at(params.omega))
    assert np.array_equal(sim.angles, today)
    # The reference, per sample: the same numbers as the plain harmonic map.
    ref = Reference(params, RATE, output_map=cfg)
    run(ref, 1.5)
    gen = ref._gait
    for _ in range(50):
        ref.tick()
        assert ref._ramps.angles_deg(gen) == harmonic_angles(
            *gen.state, polar_table(gen.cycle), ref._ramps.hcoef)


def test_a_knob_moved_away_and_back_gives_the_departure_curves_again():
    base = CocpgParams()
    ref = Reference(base, RATE, transition_time=0.2, output_map=MapConfig())
    run(ref, 1.0)
    ref.set_params(base.replace(d11=0.12, p1=9.0, right_knee_gain=1.3, b=-20.0))
    run(ref, 1.0)
    ref.set_params(base)
    run(ref, 1.0)
    gen = ref._gait
    assert ref._ramps.angles_deg(gen) == harmonic_angles(
        *gen.state, polar_table(gen.cycle), ref._ramps.hcoef)


# -- each knob on both maps: the knobs' table (docs/MODEL.md) ------------------------------

@pytest.mark.slow
@pytest.mark.parametrize('omega', [1.0, 0.7, 1.4])
def test_each_knob_acts_on_the_default_map_as_on_the_paper_map(omega):
    base = CocpgParams(omega=omega)
    maps = {'harmonic': MapConfig().with_departure(base), 'paper': None}
    ref = {k: measure(base, m) for k, m in maps.items()}
    for label, change, joint, quantity in CHANGES:
        p = changed(base, change)
        h, q = (effect(ref[k], measure(p, m), joint, quantity) for k, m in maps.items())
        _assert_matches(h, q, quantity, f'{label} at omega {omega:g}')
        if quantity == 'swing' or quantity == 'mean':
            assert abs(h - (1.0 if quantity == 'swing' else 0.0)) > 0.05  # it does act


def test_the_combined_d11_and_p1_change_matches_the_paper_map():
    base = CocpgParams(omega=1.0)
    p = base.replace(d11=2.0 * base.d11, p1=base.p1 + 5.0)
    maps = {'harmonic': MapConfig().with_departure(base), 'paper': None}
    out = {}
    for k, m in maps.items():
        before, after = measure(base, m), measure(p, m)
        out[k] = (effect(before, after, 'right_hip', 'swing'),
                  effect(before, after, 'right_hip', 'mean'))
    (hs, hm), (ps, pm) = out['harmonic'], out['paper']
    assert abs(hs / ps - 1.0) <= 0.05 and abs(hm - pm) <= 0.5, out


def test_the_knobs_act_on_a_wearer_from_a_file_from_its_own_departure():
    # Left out of the design: another wearer's curves (the population at 1.3 Hz) and values.
    cfg = MapConfig(coefficients=FITTED_COEF, cadence=1.2, follow_cadence=0.0)
    base = FITTED.replace(omega=1.2)
    cfg = cfg.with_departure(base)
    before = measure(base, cfg)
    for change, joint, quantity, want in (
            ({'d11': 2.0 * base.d11}, 'right_hip', 'swing', 0.5),
            ({'left_hip_gain': 1.5}, 'left_hip', 'swing', 1.5),
            ({'p3': base.p3 - 3.0}, 'right_knee', 'mean', -3.0),
            ({'right_hip_offset': 6.0}, 'right_hip', 'mean', 6.0)):
        got = effect(before, measure(base.replace(**change), cfg), joint, quantity)
        assert abs(got - want) < 1e-6 * max(1.0, abs(want)) + 1e-9, (change, got)
    # b: the share moves by the paper map's change between the two cycles.
    paper = [measure(base.replace(b=b))['right_hip']['flexion_share'] for b in (5.0, -25.0)]
    h = measure(base.replace(b=-25.0), cfg)['right_hip']['flexion_share']
    assert abs((h - before['right_hip']['flexion_share']) - (paper[1] - paper[0])) <= SHARE_TOL


def test_a_trim_reaches_its_joint_only_on_the_harmonic_map():
    base = CocpgParams()
    cfg = MapConfig().with_departure(base)
    a = simulate(base, 2.0, 200.0, output_map=cfg).angles
    b = simulate(base.replace(left_hip_offset=5.0, right_knee_gain=1.2), 2.0, 200.0,
                 output_map=cfg).angles
    d = b - a
    assert np.allclose(d[:, 1], 5.0) and np.allclose(d[:, [0, 3]], 0.0)
    mean = cfg.at(base.omega)[2][0]
    assert np.allclose(b[:, 2] - mean, 1.2 * (a[:, 2] - mean))


# -- b: the warped phase --------------------------------------------------------------------

def test_the_warp_is_a_smooth_circle_map_of_mean_speed_one():
    for mark, ext in ((0.0, 0.63), (0.97, 0.6), (0.2, 0.45)):
        lo, hi = knobs.shift_range(ext)
        for d in (lo, -0.1, 0.0, 0.1, 0.34, hi):
            w = knobs.leg_warp(mark, ext, d)
            phi = np.linspace(0.0, 1.0, 20001)
            psi = knobs.warp_array(phi, *w)
            speed = np.diff(psi) / np.diff(phi)
            assert psi[-1] - psi[0] == pytest.approx(1.0, abs=1e-12)  # one stride a stride
            assert speed.min() >= knobs.WARP_MIN_SPEED - 1e-3
            assert speed.max() <= knobs.WARP_MAX_SPEED + 1e-3
            # C1 and C2: no jump of the speed, nor of its rate.
            assert np.abs(np.diff(speed)).max() < 0.01
            acc = np.diff(speed) / np.diff(phi)[1:]
            assert np.abs(np.diff(acc)).max() < 2.0
            assert knobs.warp(mark, *w) == pytest.approx(mark)            # the maximum stays
            assert knobs.warp(mark + w[1], *w) == pytest.approx(mark + ext)  # minimum moves
            scalar = [knobs.warp(x, *w) for x in phi[::1000]]
            assert np.allclose(scalar, psi[::1000], atol=1e-12)


def test_b_keeps_the_stride_frequency_the_knee_timing_and_the_hip_maximum():
    base = CocpgParams(omega=1.0)
    cfg = MapConfig().with_departure(base)
    a = simulate(base, 8.0, 500.0, output_map=cfg)
    for b in (-35.0, 35.0):
        s = simulate(base.replace(b=b), 8.0, 500.0, output_map=cfg)
        late = s.t > 2.0
        assert stride_frequency(s.t[late], s.angles[late, 0]) == pytest.approx(1.0, abs=2e-3)
        # The knee keeps its timing relative to its hip: every (hip, knee) pair lies on the
        # departure's hip-knee loop (read at another phase, never another pair).
        coef = cfg.at(base.omega)
        psi = np.arange(20000) / 20000
        for leg in ((0, 2), (1, 3)):
            pts = s.angles[late][::25][:, list(leg)]
            loop = np.column_stack([curve(coef[j], psi) for j in leg])
            dist = np.min(np.hypot(pts[:, None, 0] - loop[None, :, 0],
                                   pts[:, None, 1] - loop[None, :, 1]), axis=1)
            assert dist.max() < 0.05, (b, leg, dist.max())
        # The right hip's maximum stays at the same gait phase (the ~/phase it had).
        table, table_a = polar_table(locked_cycle(s.params)), polar_table(locked_cycle(base))
        i = int(np.argmax(s.angles[late, 0]))
        j = int(np.argmax(a.angles[late, 0]))
        ph = table.phase_rho(*s.states[late][i, :2])[0]
        ph_a = table_a.phase_rho(*a.states[late][j, :2])[0]
        assert abs((ph - ph_a + 0.5) % 1.0 - 0.5) < 0.01


def test_b_changed_live_on_the_harmonic_map_blends_without_a_jump():
    base = CocpgParams(omega=1.0)
    ref = Reference(base, RATE, transition_time=1.0, output_map=MapConfig())
    run(ref, 2.0)
    steady, _ = run(ref, 3.5)
    ref.set_params(base.replace(b=-35.0))
    moving, vel = run(ref, 2.0)
    after, _ = run(ref, 3.5)
    step = lambda p: np.abs(np.diff(p, axis=0)).max(axis=0)  # noqa: E731
    acc = lambda p: np.abs(np.diff(p, 2, axis=0)).max(axis=0)  # noqa: E731
    # No step or acceleration beyond the larger of the gaits before and after.
    assert np.all(step(moving) <= 1.05 * np.maximum(step(steady), step(after)))
    assert np.all(acc(moving) <= 1.5 * np.maximum(acc(steady), acc(after)) + 1e-9)
    assert ref.fault is None
    t = np.arange(len(after)) * DT
    share = time_ratio(t, after[:, 0]).flexion
    t0 = np.arange(len(steady)) * DT
    assert share - time_ratio(t0, steady[:, 0]).flexion > 0.3


def test_knob_ramps_live_never_jump_and_stay_within_the_limits():
    base = CocpgParams()
    ref = Reference(base, RATE, transition_time=0.5, output_map=MapConfig())
    run(ref, 2.0)
    for change in ({'d11': 0.05}, {'d22': 0.03}, {'p1': -10.0, 'p3': 8.0},
                   {'right_hip_gain': 2.0, 'left_knee_gain': 0.5},
                   {'right_hip_offset': 10.0, 'left_knee_offset': -5.0}, {'b': 30.0}):
        ref.set_params(base.replace(**change))
        pos, vel = run(ref, 1.5)
        lim = DEFAULT_LIMITS
        assert np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))
        assert np.all(np.abs(np.diff(pos, axis=0)) <= np.array(lim.max_velocity) * DT + 1e-12)
        assert np.all(pos >= np.array(lim.lower) - 1e-12)
        assert np.all(pos <= np.array(lim.upper) + 1e-12)
        assert ref.fault is None


# -- limits at every cadence ----------------------------------------------------------------

def test_a_knob_that_takes_a_curve_outside_the_limits_at_some_cadence_is_refused():
    lo = [math.degrees(v) for v in DEFAULT_LIMITS.lower]
    hi = [math.degrees(v) for v in DEFAULT_LIMITS.upper]
    cfg = MapConfig().with_departure(CocpgParams())
    b = knobs.basis(cfg.departure)
    check_within_limits(cfg, lo, hi, b.factors(CocpgParams()))
    with pytest.raises(ValueError, match='above the upper position limit of right_hip'):
        check_within_limits(cfg, lo, hi, b.factors(CocpgParams(p1=6.1 + 25.0)))
    # A swing that fits at harmonic.cadence but not at every cadence the curves follow.
    f = b.factors(CocpgParams(d11=0.0785 / 1.5))
    at_cadence = curve_extremes(MapConfig(follow_cadence=0.0).with_departure(CocpgParams()),
                                f)[0][2]
    top, omega_top = curve_extremes(cfg, f)[0][2:]
    assert top > at_cadence + 1.0 and omega_top != cfg.cadence
    upper = list(hi)
    upper[0] = 0.5 * (top + at_cadence)
    check_within_limits(MapConfig(follow_cadence=0.0).with_departure(CocpgParams()), lo,
                        upper, f)
    with pytest.raises(ValueError, match=r'right_hip: the curve with the knobs in force '
                       r'.*at omega'):
        check_within_limits(cfg, lo, upper, f)


@pytest.mark.parametrize('omega', [0.3, 0.9, 2.0])
def test_the_limiter_holds_with_an_extreme_knob_at_every_cadence(omega):
    base = CocpgParams(omega=omega)
    ref = Reference(base, RATE, transition_time=0.3, output_map=MapConfig())
    run(ref, 1.0)
    ref.set_params(base.replace(d11=0.04, d22=0.01, right_hip_gain=2.0, p3=20.0, b=-200.0))
    pos, vel = run(ref, 3.0)
    lim = DEFAULT_LIMITS
    assert np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))
    assert np.all(pos >= np.array(lim.lower) - 1e-12)
    assert np.all(pos <= np.array(lim.upper) + 1e-12)
    assert np.all(np.abs(np.diff(pos, axis=0)) <= np.array(lim.max_velocity) * DT + 1e-12)
    assert ref.fault is None


# -- the simulator and the reference give the same output -----------------------------------

def test_simulate_and_the_reference_give_the_same_output_with_knobs_moved():
    base = CocpgParams(omega=1.0)
    p = base.replace(d11=0.1, p1=8.0, d22=0.02, left_knee_offset=3.0, b=-10.0)
    cfg = MapConfig().with_departure(base)
    wide = Limits(lower=(-3.0,) * 4, upper=(3.0,) * 4, max_velocity=(100.0,) * 4,
                  max_acceleration=(1e5,) * 4)
    ref = Reference(p, RATE, transition_time=0.05, limits=wide, output_map=cfg)
    pos, _ = run(ref, 3.0)
    sim = simulate(p, 3.0, RATE, output_map=cfg)
    n = len(pos)
    # The reference's k-th sample is the state after k steps (sim.angles[k]).
    assert np.allclose(np.degrees(pos[200:]), sim.angles[201:n + 1], atol=1e-9)


def test_measure_reads_swing_mean_and_share_of_a_known_signal():
    t = np.arange(0, 6.0, 0.001)
    x = 10.0 + 20.0 * np.sin(2 * np.pi * t)
    a = np.column_stack([x, x, x, x])
    m = measure_angles(t, a)
    assert m['right_hip']['swing'] == pytest.approx(40.0, abs=0.01)
    assert m['right_hip']['mean'] == pytest.approx(10.0, abs=0.01)
    assert m['right_hip']['flexion_share'] == pytest.approx(0.5, abs=0.01)


def test_a_wearers_file_and_a_later_tweak_compose(tmp_path):
    # A file as cocpg fit writes it: the model parameters in force with the coefficients.
    from cocpg_ros.cli import build_map, build_params
    from cocpg_ros.evaluation import write_params_file
    path = str(tmp_path / 'wearer.yaml')
    extra = {'output_map': ('harmonic', 'the fitted harmonic map'),
             'harmonic.cadence': (1.2, 'Hz'), 'harmonic.follow_cadence': (0.5, '1')}
    for name, coef in zip(COEFFICIENT_NAMES, FITTED_COEF):
        extra[name] = (list(coef), 'deg')
    write_params_file(FITTED, path, 'a wearer', extra=extra)
    params, cfg = build_params(path, []), build_map(path, [], None)
    assert cfg.departure == FITTED.replace(omega=0.9)
    sim = simulate(params, 3.0, 200.0, output_map=cfg)
    today = harmonic_angles_array(sim.states, polar_table(locked_cycle(params)),
                                  cfg.at(params.omega))
    assert np.array_equal(sim.angles, today)  # the wearer's curves, as they are
    # cocpg simulate --params-file wearer.yaml --set d11=0.2: from the file's d11 (0.1).
    tweak = ['d11=0.2', 'left_knee_offset=1.0']
    p2, cfg2 = build_params(path, tweak), build_map(path, tweak, None)
    assert cfg2.departure == cfg.departure
    a, b = measure(params, cfg), measure(p2, cfg2)
    assert effect(a, b, 'right_hip', 'swing') == pytest.approx(0.5, rel=1e-6)
    assert effect(a, b, 'left_knee', 'mean') == pytest.approx(3.0, abs=1e-6)  # -2 -> +1


@pytest.mark.slow
def test_cocpg_simulate_set_acts_on_both_maps_as_the_table_says(tmp_path):
    # The command line as a user runs it: cocpg simulate --set NAME=VALUE [--output-map paper].
    from cocpg_ros.cli import main

    def run_cli(*args):
        out = str(tmp_path / f'run{len(list(tmp_path.iterdir()))}.csv')
        assert main(['simulate', '--duration', '9.5', '--rate', '200', '-o', out,
                     '--set', 'omega=1.0', *args]) == 0
        data = np.loadtxt(out, delimiter=',', skiprows=1)
        keep = data[:, 0] >= 3.0
        return measure_angles(data[keep, 0], data[keep, 1:5])

    for kind in ('harmonic', 'paper'):
        base = run_cli('--output-map', kind)
        got = run_cli('--output-map', kind, '--set', 'd11=0.157', '--set', 'p1=11.1')
        assert effect(base, got, 'right_hip', 'swing') == pytest.approx(0.5, abs=0.01)
        shift = effect(base, got, 'right_hip', 'mean')
        assert abs(shift - (5.0 if kind == 'harmonic' else 4.72)) < 0.05, (kind, shift)
