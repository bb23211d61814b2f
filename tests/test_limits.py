"""The output limiter on its own (cocpg_core/limits.py): the bounds docs/SAFETY.md promises."""

import math

from cocpg_core.limits import braking_speed, DEFAULT_LIMITS, Limiter, Limits, widenings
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


# -- limits narrowed below the motion: braking into them ----------------------------------

WIDE = Limits(lower=(-1.0,) * 4, upper=(1.0,) * 4, max_velocity=(6.0,) * 4,
              max_acceleration=(150.0,) * 4)


def swing(n, amp=0.9, hz=1.5, phase=(0.0, 0.5, 1.0, 1.5)):
    """Targets of a fast swing, one row per sample: it runs into WIDE's speed bound."""
    t = np.arange(n)[:, None] * DT
    return amp * np.sin(2 * np.pi * hz * t + np.array(phase)[None, :])


def narrow_during(old, new, k_switch, n, targets=None):
    """Drive WIDE-like ``old`` limits, put ``new`` in force at sample ``k_switch``."""
    lim = Limiter(old, DT, (0.0,) * 4)
    targets = swing(n) if targets is None else targets
    pos, vel, brake = [], [], []
    for k, t in enumerate(targets):
        if k == k_switch:
            lim.limits = new
        p, v = lim(list(t))
        pos.append(list(p))
        vel.append(list(v))
        brake.append(list(lim.braking))
    return np.array(pos), np.array(vel), np.array(brake), lim


def accelerations(vel):
    return np.abs(np.diff(np.vstack([[np.zeros(4)], vel]), axis=0)) / DT


def inside(pos, vel, lim, tol=1e-9):
    return ((pos >= np.array(lim.lower) - tol) & (pos <= np.array(lim.upper) + tol)
            & (np.abs(vel) <= np.array(lim.max_velocity) + tol))


def test_a_speed_narrowed_below_the_motion_is_reached_by_braking_within_the_acceleration():
    new = Limits(WIDE.lower, WIDE.upper, (1.0,) * 4, WIDE.max_acceleration)
    pos, vel, brake, _ = narrow_during(WIDE, new, 1000, 3000)
    v0 = np.abs(vel[999])
    assert v0.max() > 4.0  # moving fast when the bound narrows
    acc = accelerations(vel)
    assert np.all(acc <= 150.0 * (1 + 1e-9) + 1e-6), acc.max()  # never beyond the bound
    check_bounds(pos, vel, WIDE)  # and within the old limits throughout
    # Within the new speed bound as soon as braking at 150 rad/s^2 allows, and from then on.
    settle = int(np.ceil((v0.max() - 1.0) / (150.0 * DT))) + 2
    assert np.all(np.abs(vel[1000 + settle:]) <= 1.0 + 1e-9)
    assert brake[1000:1000 + 5].any() and not brake[1000 + settle:].any()


def test_a_position_narrowed_behind_the_motion_brakes_then_returns_inside():
    # Each joint is somewhere in its swing; the new limits leave it outside, moving outwards.
    new = Limits((-0.1,) * 4, (0.1,) * 4, WIDE.max_velocity, WIDE.max_acceleration)
    k = 1250
    pos, vel, brake, _ = narrow_during(WIDE, new, k, 5000)
    assert np.any(np.abs(pos[k - 1]) > 0.5)  # far outside the new limits at the switch
    acc = accelerations(vel)
    assert np.all(acc <= 150.0 * (1 + 1e-9) + 1e-6), acc.max()
    check_bounds(pos, vel, WIDE)  # the overshoot stays inside the old limits
    ok = inside(pos, vel, new).all(axis=1)
    first = int(np.argmax(ok[k:])) + k
    # Braking from 6 rad/s at 150 rad/s^2 takes 40 ms and the way back about 0.3 s.
    assert ok[first:].all() and (first - k) * DT < 0.6, (first - k) * DT
    assert brake[k:k + 5].any()


def test_a_narrowed_acceleration_brakes_with_the_old_one_and_keeps_the_old_position_limits():
    new = Limits((-0.5,) * 4, (0.5,) * 4, (3.0,) * 4, (20.0,) * 4)
    k = 1100
    pos, vel, brake, lim = narrow_during(WIDE, new, k, 6000)
    acc = accelerations(vel)
    assert np.all(acc <= 150.0 * (1 + 1e-9) + 1e-6)  # no more than the old bound
    check_bounds(pos, vel, WIDE)
    ok = inside(pos, vel, new).all(axis=1)
    first = int(np.argmax(ok[k:])) + k
    assert ok[first:].all()
    # Once every joint fits the new bounds the new acceleration bound holds too.
    settled = np.flatnonzero(~brake.any(axis=1) & ok)
    after = settled[settled > first][0]
    assert np.all(acc[after + 1:] <= 20.0 * (1 + 1e-9) + 1e-6)
    assert lim.braking == [False] * 4


@pytest.mark.parametrize('seed', range(12))
def test_random_narrowings_keep_the_acceleration_and_the_old_limits(seed):
    rng = np.random.default_rng(20261216 + seed)
    k = int(rng.integers(300, 2000))
    lo = -rng.uniform(0.05, 1.0, 4)
    hi = rng.uniform(0.05, 1.0, 4)
    new = Limits(tuple(lo), tuple(hi), tuple(rng.uniform(0.5, 6.0, 4)),
                 tuple(rng.uniform(1.0, 150.0, 4)))
    # Long enough to come back from the far side at the slowest new speed (2 rad / 0.5 rad/s).
    targets = swing(6000, amp=float(rng.uniform(0.3, 1.5)), hz=float(rng.uniform(0.5, 2.5)),
                    phase=tuple(rng.uniform(0, 6.3, 4)))
    pos, vel, _, _ = narrow_during(WIDE, new, k, len(targets), targets)
    assert np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))
    assert np.all(accelerations(vel) <= 150.0 * (1 + 1e-9) + 1e-6)
    check_bounds(pos, vel, WIDE)
    assert inside(pos[-500:], vel[-500:], new).all()  # settled into the new envelope


def test_widenings_names_every_bound_that_a_change_widens():
    assert widenings(WIDE, WIDE) == []
    assert widenings(WIDE, TIGHT) == []
    both = widenings(TIGHT, WIDE)
    assert len(both) == 16  # 4 joints x (lower, upper, speed, acceleration)
    one = Limits(WIDE.lower, (1.0, 1.2, 1.0, 1.0), WIDE.max_velocity, WIDE.max_acceleration)
    assert widenings(WIDE, one) == ['position_limits upper of left_hip: 1.2 rad is above 1 rad '
                                    'in force']
