"""The harmonic output map: phase and radius from the state, the curve, and the pulse."""

import itertools
import math

from cocpg_core.cycle import locked_cycle
from cocpg_core.map_params import MapConfig
from cocpg_core.output_map import (curve, curve_rate, fit_curve, harmonic_angles,
                                   harmonic_angles_array, peak_phase, polar_table, PolarTable,
                                   RHO_MAX, rotate)
from cocpg_core.params import CocpgParams
from cocpg_core.simulate import simulate
import numpy as np
from numpy.testing import assert_allclose
import pytest

DEFAULT = CocpgParams()
PHASES = np.arange(1000) / 1000


@pytest.mark.slow
@pytest.mark.parametrize('a, b, c, k', list(itertools.product(
    (3.0, 7.0), (-200.0, -35.0, 0.0, 35.0, 200.0), (-6.0, -2.0), (0.3, 1.5)))[::3] + [
        (5.0, 15.0, -4.0, 0.64)])
def test_polar_phase_is_the_cycle_phase_on_the_cycle(a, b, c, k):
    lc = locked_cycle((a, b, c, 0.02, -2.0, k))
    table = PolarTable(lc.states)  # raises if the loop were not star-shaped
    n = len(lc.states)
    for i in range(0, n, 37):
        x1, x2, x3, x4 = lc.states[i]
        ph, rho = table.phase_rho(x1, x2)
        assert abs((ph - i / n + 0.5) % 1.0 - 0.5) < 2e-4
        assert abs(rho - 1.0) < 1e-3
        # The left oscillator runs on the same loop, left_lag behind.
        ph_l, rho_l = table.phase_rho(x3, x4)
        assert abs((ph_l - (i / n - lc.left_lag) + 0.5) % 1.0 - 0.5) < 2e-4
        assert abs(rho_l - 1.0) < 1e-3


def test_radius_scales_with_the_distance_from_the_centroid():
    table = polar_table(locked_cycle(DEFAULT))
    x1, x2 = locked_cycle(DEFAULT).states[100, :2]
    for s in (0.0, 0.25, 0.5, 1.5):
        ph, rho = table.phase_rho(table.cx + s * (x1 - table.cx), table.cy + s * (x2 - table.cy))
        assert abs(rho - s) < 1e-3
    assert table.phase_rho(table.cx + 50.0 * (x1 - table.cx), table.cy)[1] == RHO_MAX


def test_on_the_cycle_the_map_is_the_curve_and_scalar_equals_array():
    lc = locked_cycle(DEFAULT)
    table = polar_table(lc)
    coef = MapConfig().at(DEFAULT.omega)
    out = harmonic_angles_array(lc.states, table, coef)
    n = len(lc.states)
    ph = np.arange(n) / n
    assert_allclose(out[:, 0], curve(coef[0], ph), atol=0.02)
    assert_allclose(out[:, 2], curve(coef[2], ph), atol=0.05)
    assert_allclose(out[:, 1], curve(coef[1], (ph - lc.left_lag) % 1.0), atol=0.02)
    for i in range(0, n, 101):
        assert_allclose(harmonic_angles(*lc.states[i], table, coef), out[i], atol=1e-9)
    # Phase 0 (the right oscillator's x1 maximum, ~/phase 0) is the right hip's maximum.
    assert abs((peak_phase(coef[0]) + 0.5) % 1.0 - 0.5) < 0.01


def test_fourier_helpers():
    rng = np.random.default_rng(1)
    c = rng.normal(size=13)
    assert_allclose(fit_curve(PHASES, curve(c, PHASES), 6), c, atol=1e-9)
    assert_allclose(curve(rotate(c, 0.3), PHASES), curve(c, (PHASES + 0.3) % 1.0), atol=1e-9)
    h = 1e-6
    num = (curve(c, PHASES + h) - curve(c, PHASES - h)) / (2 * h)
    assert_allclose(curve_rate(c, PHASES), num, atol=1e-4)


def _return_time(t, x, t0, level=0.01):
    after = t >= t0
    i = np.nonzero(x[after] > level)[0]
    return 0.0 if len(i) == 0 else float(t[after][i[-1] + 1] - t0)


# After the paper's pulse (45 on x1, Section 3.1.2) each leg's output is back within 1 % of
# its range of the cycle's output no later than this after its state is back within 1 % of
# the cycle's width, and not sooner than half that time (the pulse shows and decays).
PULSE_TOLERANCE_S = 0.05


def test_the_pulse_shows_in_the_output_and_decays_with_the_state():
    lc = locked_cycle(DEFAULT)
    table = polar_table(lc)
    coef = MapConfig().at(DEFAULT.omega)
    sim = simulate(DEFAULT, 8.0, 1000.0, perturbations=[(3.0, (45.0, 0.0, 0.0, 0.0))])
    out = harmonic_angles_array(sim.states, table, coef)
    assert np.all(np.isfinite(out))
    ranges = np.array([np.ptp(curve(c, PHASES)) for c in coef])
    for leg, cols, joints in (('right', slice(0, 2), (0, 2)), ('left', slice(2, 4), (1, 3))):
        proj = np.array([lc.phase_and_distance(a, b) for a, b in sim.states[:, cols]])
        on_cycle = np.column_stack([curve(coef[j], proj[:, 0]) for j in joints])
        err = (np.abs(out[:, joints] - on_cycle) / ranges[list(joints)]).max(axis=1)
        assert err[sim.t < 2.99].max() < 0.005, leg  # on the cycle before
        t_state = _return_time(sim.t, proj[:, 1], 3.0)
        t_out = _return_time(sim.t, err, 3.0)
        assert t_state > 1.0, leg
        assert 0.5 * t_state <= t_out <= t_state + PULSE_TOLERANCE_S, (leg, t_state, t_out)
    # Right after the pulse the right leg's output is far from its cycle's (it shows).
    i = int(np.searchsorted(sim.t, 3.0))
    proj = lc.phase_and_distance(*sim.states[i, :2])
    assert abs(out[i, 0] - curve(coef[0], [proj[0]])[0]) > 0.2 * ranges[0]
    assert math.isfinite(out[i, 2])
