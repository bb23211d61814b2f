"""The reference's look-ahead (cocpg_core/lookahead.py): forks and lean batches, offline."""

import math

from cocpg_core.limits import DEFAULT_LIMITS, Limits
from cocpg_core.lookahead import accelerations, fork, LookAhead
from cocpg_core.map_params import DEFAULT_CADENCE, default_coefficients, MapConfig
from cocpg_core.params import CocpgParams
from cocpg_core.reference import Reference
import pytest

HARMONIC = MapConfig(kind='harmonic',
                     coefficients=tuple(tuple(c) for c in default_coefficients()),
                     cadence=DEFAULT_CADENCE, follow_cadence=1.0)


def make(**kw):
    return Reference(CocpgParams(**kw), 1000, 0.5, output_map=HARMONIC)


def run(ref, n):
    return [tuple(map(tuple, ref.tick())) for _ in range(n)]


# Commands that change the future, each at its sample (the node's: parameters, the sync's
# steering and re-phase, enable, reset, perturb, narrowed limits).
COMMANDS = {
    100: lambda r: r.set_params(CocpgParams(omega=1.2)),
    400: lambda r: r.steer_omega(1.1, 0.05, 0.5, 2.0, 2.0, 0.1),
    700: lambda r: r.rephase(0.1),
    900: lambda r: r.perturb([5.0, 0.0, 0.0, 0.0]),
    1200: lambda r: setattr(r, 'limits', Limits(DEFAULT_LIMITS.lower, DEFAULT_LIMITS.upper,
                                                (2.0, 2.0, 6.0, 6.0),
                                                DEFAULT_LIMITS.max_acceleration)),
    1500: lambda r: r.set_enabled(False),
    2100: lambda r: r.set_enabled(True),
    2400: lambda r: r.reset_phase(0.3),
}


@pytest.mark.slow
def test_a_fork_ticks_exactly_as_the_reference_through_every_kind_of_change():
    ref = make()
    for k in range(2600):
        if k in COMMANDS:
            COMMANDS[k](ref)
        if k % 150 == 0:  # mid-ramp, mid-fade, under steering, braking: all states
            copy = fork(ref)
            assert run(copy, 300) == run(fork(ref), 300)
            assert copy._gait is not ref._gait and copy.limiter is not ref.limiter
        ref.tick()


@pytest.mark.slow
def test_lean_batches_give_the_samples_of_ticking_and_follow_each_command():
    plain, lean = make(), make()
    look = LookAhead(lean, snapshot_every=10)
    want, got = [], []
    for m in range(280):
        k = m * 10
        for at, cmd in COMMANDS.items():
            if k <= at < k + 10:  # a command taken between two batches
                cmd(plain)
                cmd(lean)
                look.invalidate()
        want += run(plain, 10)
        got += [(s.position, s.velocity) for s in look.advance(10)]
        look.extend(201)  # the preview's horizon, as the node keeps it
    assert got == want
    assert look.forks == 1 + len(COMMANDS)
    # The reference took over the look-ahead's state: it goes on exactly as the plain one.
    assert run(lean, 500) == run(plain, 500)


def test_an_unreported_change_is_caught_by_the_next_sample():
    ref = make()
    look = LookAhead(ref)
    for _ in range(50):
        look.observe(*ref.tick())
        look.extend(200)
    ref.set_params(CocpgParams(omega=1.3))  # not reported: the foreseen samples are stale
    for _ in range(30):
        look.observe(*ref.tick())
    assert look.mismatches >= 1
    look.extend(200)
    ahead = [look.ahead(k).position for k in range(1, 201)]
    assert ahead == [p for p, _ in run(fork(ref), 200)]


def test_accelerations_are_the_mean_rate_of_the_velocities_within_the_bound():
    from cocpg_core.lookahead import Sample
    a = Sample((0.0,) * 4, (0.0, 1.0, 2.0, -5.0), 0.0, 1.0, None)
    b = Sample((0.0,) * 4, (0.2, 1.0, 2.0 + 1.0, 5.0), 0.0, 1.0, None)
    acc = accelerations(a, a, b, 0.001, DEFAULT_LIMITS)
    assert acc[0] == pytest.approx(100.0) and acc[1] == 0.0
    assert acc[2] == DEFAULT_LIMITS.max_acceleration[2]  # 500 rad/s^2 clipped to 400
    assert acc[3] == DEFAULT_LIMITS.max_acceleration[3]
    nan = Sample((0.0,) * 4, (math.nan,) * 4, 0.0, 1.0, None)
    assert accelerations(nan, nan, nan, 0.001, DEFAULT_LIMITS) == (0.0,) * 4
