"""The reference pipeline without ROS: transitions without jumps, limits, and the fault hold."""

import math

from cocpg_core import analysis
from cocpg_core.params import CocpgParams
from cocpg_core.reference import DEFAULT_LIMITS, Limits, Reference, smootherstep
import numpy as np
import pytest
from support.reference import assert_within_limits, DT, RATE, run

VMAX = np.array(DEFAULT_LIMITS.max_velocity)
AMAX = np.array(DEFAULT_LIMITS.max_acceleration)


def test_smootherstep_is_a_c2_ramp():
    u = np.linspace(-0.5, 1.5, 2001)
    s = np.array([smootherstep(x) for x in u])
    assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) >= 0.0)
    assert abs(smootherstep(0.5) - 0.5) < 1e-12


def test_starts_standing_and_blends_into_the_gait():
    ref = Reference(CocpgParams(), RATE, transition_time=1.0)
    pos, vel = run(ref, 6.0)
    assert np.allclose(np.degrees(pos[0]), [0.0, 0.0, 2.0, 2.0], atol=0.05)
    assert_within_limits(pos, vel)
    t = np.arange(len(pos)) * DT
    late = t > 2.0
    assert abs(analysis.stride_frequency(t[late], pos[late, 0]) - 0.9) < 0.01
    assert ref.limit_events == 0  # the default gait never needs the limits


def test_starts_standing_when_not_enabled():
    ref = Reference(CocpgParams(), RATE, enabled=False)
    pos, vel = run(ref, 1.0)
    assert np.ptp(pos, axis=0).max() == 0.0 and np.abs(vel).max() == 0.0


@pytest.mark.parametrize('change', [
    {'omega': 1.5}, {'omega': 0.3}, {'d11': 0.05}, {'d22': 0.012}, {'p1': -20.0},
    {'p3': 30.0}, {'theta': -3.0}, {'b': -30.0}, {'a': 3.0, 'c': -6.0}, {'sigma': -0.25},
    {'gamma': 0.05, 'k': 1.5}, {'right_hip_gain': 2.0, 'left_knee_gain': 0.5},
    {'right_hip_offset': 20.0, 'left_knee_offset': -20.0},
])
def test_parameter_changes_never_jump(change):
    ref = Reference(CocpgParams(), RATE, transition_time=0.5)
    run(ref, 2.0)
    ref.set_params(CocpgParams().replace(**change))
    pos, vel = run(ref, 4.0)
    assert_within_limits(pos, vel)
    assert ref.fault is None


def test_omega_ramp_keeps_the_phase_continuous():
    ref = Reference(CocpgParams(), RATE, transition_time=1.0)
    run(ref, 2.0)
    phases = []
    ref.set_params(CocpgParams(omega=2.0))
    for _ in range(3000):
        ref.tick()
        phases.append(ref.phase)
    d = np.diff(np.unwrap(2 * np.pi * np.array(phases))) / (2 * np.pi)
    # The phase advances by omega * dt each sample (never by more than the final omega).
    assert np.all(d > 0.0) and d.max() < 2.0 * DT * 1.05


def test_commands_in_every_order_never_jump():
    ref = Reference(CocpgParams(), RATE, transition_time=0.3)
    run(ref, 1.5)
    actions = [lambda: ref.perturb((1.5, -0.5, 0.0, 0.3)), ref.reset_phase,
               lambda: ref.set_enabled(False), lambda: ref.set_enabled(True),
               lambda: ref.set_params(CocpgParams(b=-10.0, omega=1.2))]
    rng = np.random.default_rng(1)
    pos_all, vel_all = [], []
    for i in rng.integers(0, len(actions), size=40):
        actions[i]()
        pos, vel = run(ref, float(rng.uniform(0.01, 0.4)))
        pos_all.append(pos)
        vel_all.append(vel)
    assert_within_limits(np.vstack(pos_all), np.vstack(vel_all))
    assert ref.fault is None


def test_reenable_while_fading_out_does_not_restart_or_double_step():
    ref = Reference(CocpgParams(), RATE, transition_time=1.0)
    run(ref, 2.0)
    ref.set_enabled(False)
    run(ref, 0.3)
    ref.set_enabled(True)
    gens = [s for s in ref._sources if s is not None]
    assert len(gens) == len({id(g) for g in gens}) == 1
    pos, vel = run(ref, 6.0)
    assert_within_limits(pos, vel)
    t = np.arange(len(pos)) * DT
    assert abs(analysis.stride_frequency(t[t > 1.5], pos[t > 1.5, 0]) - 0.9) < 0.02


def test_perturbation_outside_the_box_is_refused():
    ref = Reference(CocpgParams(), RATE)
    with pytest.raises(ValueError, match='box'):
        ref.perturb((5000.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        ref.perturb((math.nan, 0.0, 0.0, 0.0))


def test_a_huge_pulse_is_bounded_by_the_limits():
    ref = Reference(CocpgParams(), RATE, transition_time=0.2)
    run(ref, 1.5)
    ref.perturb((300.0, -300.0, 200.0, 100.0))
    pos, vel = run(ref, 8.0)
    assert_within_limits(pos, vel)
    assert ref.limit_events > 0 and ref.fault is None


def test_limits_bound_a_target_beyond_them():
    tight = Limits(lower=(-0.1,) * 4, upper=(0.1,) * 4, max_velocity=(0.5,) * 4,
                   max_acceleration=(5.0,) * 4)
    ref = Reference(CocpgParams(), RATE, limits=tight, standing_pose=(0.0, 0.0, 2.0, 2.0))
    pos, vel = run(ref, 4.0)
    assert_within_limits(pos, vel, tight)
    assert ref.limit_events > 0
    # The gait would swing the hip over 0.7 rad; it is held within +-0.1 rad and reaches it.
    assert np.abs(pos[:, 0]).max() > 0.099


def test_not_finite_target_holds_the_last_safe_reference():
    # The guard makes this unreachable from the model; the output stage must hold anyway.
    ref = Reference(CocpgParams(), RATE)
    run(ref, 1.0)
    last = list(ref.position)
    pos, vel = ref.limiter([math.nan, 0.0, 0.0, 0.0])
    assert pos == last and vel == [0.0] * 4 and 'not finite' in ref.fault
    pos2, vel2 = run(ref, 0.5)
    assert np.all(pos2 == np.array(last)) and np.all(vel2 == 0.0)
    ref.reset_phase()
    assert ref.fault is None
    pos3, vel3 = run(ref, 2.0)
    assert_within_limits(np.vstack([[last], pos3]), np.vstack([[0.0] * 4, vel3]))


@pytest.mark.parametrize('kwargs, words', [
    ({'lower': (0.0,) * 4, 'upper': (0.0,) * 4}, 'below'),
    ({'max_velocity': (0.0,) * 4}, '> 0'),
    ({'max_acceleration': (1.0, 1.0, 1.0)}, '4 finite'),
    ({'lower': (math.nan,) * 4}, '4 finite'),
    # Extreme but finite: before the ranges, max_acceleration 5e-324 made every tick raise
    # ZeroDivisionError (a dt^2 underflows to 0), so the node published nothing at all.
    ({'max_acceleration': (5e-324,) * 4}, 'allowed'),
    ({'max_acceleration': (1e308,) * 4}, 'allowed'),
    ({'max_velocity': (1e-300,) * 4}, 'allowed'),
    ({'lower': (-1e308,) * 4, 'upper': (1e308,) * 4}, 'allowed'),
])
def test_bad_limits_are_refused(kwargs, words):
    base = {'lower': DEFAULT_LIMITS.lower, 'upper': DEFAULT_LIMITS.upper,
            'max_velocity': DEFAULT_LIMITS.max_velocity,
            'max_acceleration': DEFAULT_LIMITS.max_acceleration}
    base.update(kwargs)
    with pytest.raises(ValueError, match=words):
        Limits(**base)


def test_published_phase_is_continuous_through_a_perturbation():
    ref = Reference(CocpgParams(), RATE, transition_time=0.5)
    phases = []
    for n, action in ((3000, None), (8000, lambda: ref.perturb((3.0, -1.0, 0.0, 0.0)))):
        if action:
            action()
        for _ in range(n):
            ref.tick()
            phases.append(ref.phase)
    step = np.diff(np.unwrap(2 * np.pi * np.array(phases))) / (2 * np.pi)
    nominal = 0.9 * DT
    assert np.all(step[10:] >= 0.5 * nominal - 1e-12)
    assert np.all(step[10:] <= 2.0 * nominal + 1e-12)
    gen = ref._gait
    err = (gen.cycle.phase_of(*gen.state[:2]) - gen.phase() + 0.5) % 1.0 - 0.5
    assert abs(err) < 0.005  # re-anchored to the cycle after the perturbation


def test_per_leg_trims_reach_their_joint_only():
    base = Reference(CocpgParams(), RATE, transition_time=0.2)
    trimmed = Reference(CocpgParams(), RATE, transition_time=0.2)
    run(base, 2.0)
    run(trimmed, 2.0)
    trimmed.set_params(CocpgParams(left_hip_offset=5.0, right_knee_gain=1.2))
    a, _ = run(base, 3.0)
    b, _ = run(trimmed, 3.0)
    d = np.degrees(b - a)[-1000:]  # after the ramp
    assert np.allclose(d[:, 1], 5.0, atol=1e-6)            # left hip: +5 deg
    assert np.allclose(d[:, 0], 0.0) and np.allclose(d[:, 3], 0.0)
    knee = np.degrees(a[-1000:, 2])                          # right knee: 1.2 x the square
    assert np.allclose(d[:, 2], 0.2 * knee, atol=1e-6)


@pytest.mark.parametrize('corner', ['low', 'high'])
def test_limits_at_the_ends_of_their_ranges_give_finite_samples(corner):
    from cocpg_core.reference import ACCELERATION_RANGE, POSITION_RANGE, VELOCITY_RANGE
    i = 0 if corner == 'low' else 1
    lim = Limits(lower=(POSITION_RANGE[0],) * 4, upper=(POSITION_RANGE[1],) * 4,
                 max_velocity=(VELOCITY_RANGE[i],) * 4,
                 max_acceleration=(ACCELERATION_RANGE[i],) * 4)
    ref = Reference(CocpgParams(), RATE, limits=lim)
    ref.perturb((40.0, -40.0, 30.0, 0.0))
    pos, vel = run(ref, 3.0)
    assert ref.fault is None and np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))
    assert_within_limits(pos, vel, lim)


def test_an_arithmetic_error_in_the_limit_stage_holds_instead_of_raising():
    own = Limits(DEFAULT_LIMITS.lower, DEFAULT_LIMITS.upper, DEFAULT_LIMITS.max_velocity,
                 DEFAULT_LIMITS.max_acceleration)
    ref = Reference(CocpgParams(), RATE, limits=own)
    run(ref, 0.5)
    last = list(ref.position)
    # Bypass the Limits validation, as a future bug might: the tick must still not raise.
    object.__setattr__(own, 'max_acceleration', (5e-324,) * 4)
    pos, vel = ref.tick()
    assert pos == last and vel == [0.0] * 4 and 'limit stage failed' in ref.fault
