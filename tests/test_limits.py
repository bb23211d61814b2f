"""The output limiter on its own (cocpg_core/limits.py): the bounds docs/SAFETY.md promises."""

import math

from cocpg_core.limits import braking_speed, DEFAULT_LIMITS, Limiter, Limits
import numpy as np
import pytest

DT = 1e-3
TIGHT = Limits(lower=(-0.2,) * 4, upper=(0.3,) * 4, max_velocity=(1.0,) * 4,
               max_acceleration=(20.0,) * 4)


def drive(limiter, targets):
    """Feed rows of targets; return positions and velocities, one row per sample."""
    out = [limiter(list(t)) for t in targets]
    return np.array([p for p, _ in out]), np.array([v for _, v in out])


def check_bounds(pos, vel, lim, start_pos=(0.0,) * 4, start_vel=(0.0,) * 4):
    lo, hi = np.array(lim.lower), np.array(lim.upper)
    assert np.all(pos >= lo - 1e-12) and np.all(pos <= hi + 1e-12)
    assert np.all(np.abs(vel) <= np.array(lim.max_velocity) + 1e-9)
    v = np.vstack([[start_vel], vel])
    acc = np.abs(np.diff(v, axis=0)) / DT
    assert np.all(acc <= np.array(lim.max_acceleration) * (1 + 1e-9) + 1e-6)
    p = np.vstack([[start_pos], pos])
    assert np.allclose(np.diff(p, axis=0) / DT, vel, atol=1e-9)


def test_a_step_target_is_reached_within_every_bound():
    lim = Limiter(TIGHT, DT, (0.0,) * 4)
    pos, vel = drive(lim, [(0.25, -0.15, 0.1, 0.0)] * 2000)
    check_bounds(pos, vel, TIGHT)
    assert np.allclose(pos[-1], (0.25, -0.15, 0.1, 0.0), atol=1e-9)
    assert lim.limit_events > 0 and lim.fault is None


def test_a_target_beyond_a_position_limit_stops_there_with_zero_speed():
    lim = Limiter(TIGHT, DT, (0.0,) * 4)
    pos, vel = drive(lim, [(5.0, -5.0, 5.0, -5.0)] * 3000)
    check_bounds(pos, vel, TIGHT)
    assert np.allclose(pos[-1], (0.3, -0.2, 0.3, -0.2), atol=1e-9)
    assert np.all(vel[-1] == 0.0) and all(lim.limit_active)


def test_the_start_pose_is_clipped_into_the_limits():
    lim = Limiter(TIGHT, DT, (1.0, -1.0, 0.0, 0.1))
    assert lim.position == [0.3, -0.2, 0.0, 0.1] and lim.velocity == [0.0] * 4


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_a_target_that_is_not_finite_holds_the_last_safe_output(bad):
    lim = Limiter(DEFAULT_LIMITS, DT, (0.0,) * 4)
    drive(lim, [(0.1, 0.0, 0.2, 0.0)] * 100)
    last = list(lim.position)
    pos, vel = lim([0.0, bad, 0.0, 0.0])
    assert pos == last and vel == [0.0] * 4 and 'not finite' in lim.fault
    pos2, _ = drive(lim, [(0.5, 0.5, 0.5, 0.5)] * 50)  # held until cleared
    assert np.all(pos2 == np.array(last))
    lim.clear_fault()
    pos3, vel3 = drive(lim, [(0.1, 0.0, 0.2, 0.0)] * 50)
    check_bounds(pos3, vel3, DEFAULT_LIMITS, last)


def test_an_arithmetic_error_holds_instead_of_raising():
    own = Limits(DEFAULT_LIMITS.lower, DEFAULT_LIMITS.upper, DEFAULT_LIMITS.max_velocity,
                 DEFAULT_LIMITS.max_acceleration)
    lim = Limiter(own, DT, (0.0,) * 4)
    drive(lim, [(0.1, 0.0, 0.2, 0.0)] * 10)
    last = list(lim.position)
    object.__setattr__(own, 'max_acceleration', (5e-324,) * 4)  # past the validation
    pos, vel = lim([0.0, 0.0, 0.0, 0.0])
    assert pos == last and vel == [0.0] * 4 and 'limit stage failed' in lim.fault


def test_narrowed_limits_bring_the_output_inside_them():
    lim = Limiter(DEFAULT_LIMITS, DT, (0.0,) * 4)
    drive(lim, [(0.8, 0.8, 1.2, 1.2)] * 1500)
    lim.limits = TIGHT
    pos, vel = drive(lim, [(0.8, 0.8, 1.2, 1.2)] * 3000)
    assert np.all(np.isfinite(pos)) and np.allclose(pos[-1], 0.3, atol=1e-9)
    assert np.all(np.abs(vel) <= 1.0 + 1e-9)


@pytest.mark.parametrize('d, a', [(0.0, 20.0), (1e-4, 20.0), (0.05, 20.0), (0.3, 400.0)])
def test_braking_speed_stops_within_the_distance_at_the_acceleration(d, a):
    v = braking_speed(d, a, DT)
    covered = 0.0
    while v > 0.0:
        covered += v * DT
        v -= a * DT
    # Exactly the distance: the largest such speed, not merely a safe one.
    assert covered == pytest.approx(d, abs=1e-12)
