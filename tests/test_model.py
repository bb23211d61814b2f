"""The COCPG mathematics against oracles: invariants, scipy, the paper's claims, real gait."""

import itertools
import os

from cocpg_core import analysis
from cocpg_core.cycle import locked_cycle, point_on_cycle, rhs
from cocpg_core.generator import Generator
from cocpg_core.integrate import make_rk4_step, plain_rk4_step
from cocpg_core.model import cardioid, field, joint_angles, oscillator_field, STATE_LIMIT
from cocpg_core.params import CocpgParams, SPECS
from cocpg_core.simulate import simulate
import numpy as np
from numpy.testing import assert_allclose
import pytest
from scipy.integrate import solve_ivp
from support.paths import GAITPRINT_CSV

# Section 3.1 of the paper: the single oscillator of Figure 2.
PAPER_SHAPE = {'a': 5.0, 'b': 200.0, 'c': -4.0}
PAPER_INITIAL = [(-14.0, 152.0), (10.0, 90.0), (19.0, -120.0), (30.0, 0.0)]
DEFAULT = CocpgParams()


def _single(gamma=0.02, k=1.0, **shape):
    s = dict(PAPER_SHAPE, **shape)
    return lambda t, y: np.array(oscillator_field(y[0], y[1], s['a'], s['b'], s['c'], gamma, k))


def _distance_to_curve(x1, x2, a, b, c):
    f, fx1, fx2 = cardioid(x1, x2, a, b, c)
    return np.abs(f) / np.hypot(fx1, fx2)  # first-order distance to F = 0


def _distance_to_cycle(states, cycle):
    """Distance of each row's right oscillator to the locked cycle, over the cycle's size."""
    pts = cycle.states[:, :2]
    size = np.ptp(pts[:, 0])
    d = np.sqrt(((states[:, None, :2] - pts[None, :, :]) ** 2).sum(-1)).min(axis=1)
    return d / size


# --- Eqs. 7, 17, 18: invariance and Lyapunov decrease (single oscillator) -------------------

def test_curve_f0_is_invariant():
    a, b, c = PAPER_SHAPE.values()
    y0 = point_on_cycle(a, b, c)
    assert abs(cardioid(*y0, a, b, c)[0]) < 1e-9
    sol = solve_ivp(_single(), (0.0, 10 * 0.04485), y0, method='DOP853', rtol=1e-11,
                    atol=1e-11, max_step=1e-4)
    assert _distance_to_curve(sol.y[0], sol.y[1], a, b, c).max() < 1e-7


def test_dv_dt_is_minus_gamma_gradf_squared_f_squared():
    rng = np.random.default_rng(3)
    a, b, c = PAPER_SHAPE.values()
    for gamma, k in [(0.02, 1.0), (0.05, 0.64)]:
        x = rng.uniform(-5.0, 5.0, size=(2, 200))
        f, fx1, fx2 = cardioid(x[0], x[1], a, b, c)
        d1, d2 = oscillator_field(x[0], x[1], a, b, c, gamma, k)
        dv = f * (fx1 * d1 + fx2 * d2)
        assert_allclose(dv, -k * k * gamma * f * f * (fx1 ** 2 + fx2 ** 2), rtol=1e-10,
                        atol=1e-9)
        assert np.all(dv <= 1e-9)


def test_v_decreases_along_solutions():
    rng = np.random.default_rng(4)
    a, b, c = PAPER_SHAPE.values()
    for y0 in rng.uniform(-4.0, 4.0, size=(6, 2)):
        sol = solve_ivp(_single(), (0.0, 0.05), y0, method='DOP853', rtol=1e-10, atol=1e-12,
                        max_step=1e-5)
        v = 0.5 * cardioid(sol.y[0], sol.y[1], a, b, c)[0] ** 2
        assert np.all(np.diff(v) <= 1e-9 * v[0] + 1e-12)
        assert v[-1] < 1e-6 * v[0] + 1e-9


# --- RK4 against scipy ------------------------------------------------------------------------

def test_rk4_generator_agrees_with_dop853():
    gen = Generator(DEFAULT, 1000.0)
    y0 = np.array(gen.state)
    n = 2000
    out = np.empty((n + 1, 4))
    out[0] = y0
    for i in range(n):
        gen.step()
        out[i + 1] = gen.state
    t = np.arange(n + 1) / 1000.0
    sol = solve_ivp(rhs, (0.0, t[-1]), y0, method='DOP853', args=(DEFAULT,), t_eval=t,
                    rtol=1e-12, atol=1e-12)
    assert gen.guard_events == 0 and gen.faults == 0
    assert np.abs(out - sol.y.T).max() < 1e-6
    angles_rk4 = joint_angles(out.T, DEFAULT)
    angles_ref = joint_angles(sol.y, DEFAULT)
    assert np.abs(angles_rk4 - angles_ref).max() < 1e-4  # degrees


def test_rk4_error_falls_as_dt_to_the_fourth():
    shape = DEFAULT.shape
    cyc = locked_cycle(DEFAULT)
    step = make_rk4_step(shape)
    y0 = np.array(cyc.state_at(0.3)) + np.array([0.2, -0.1, 0.1, 0.15])  # off the cycle
    horizon = cyc.period
    ref = solve_ivp(lambda t, y: field(y, shape), (0.0, horizon), y0, method='DOP853',
                    rtol=1e-13, atol=1e-13).y[:, -1]
    errors, hs = [], []
    for n in (200, 400, 800, 1600):
        h = horizon / n
        y = tuple(y0)
        for _ in range(n):
            *y, taken = step(*y, h)
            assert taken == h  # the guard stays off near the cycle
        errors.append(np.abs(np.array(y) - ref).max())
        hs.append(h)
    slope = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    assert 3.8 < slope < 4.2, (slope, errors)


# --- The guard: finite from anywhere in the box -----------------------------------------------

def test_inlined_stiffness_bound_equals_the_models():
    # integrate.make_rk4_step inlines model.stiffness_bound for speed; they must agree.
    from cocpg_core.model import stiffness_bound
    rng = np.random.default_rng(8)
    for corner in SHAPE_CORNERS[::7] + [DEFAULT.as_dict()]:
        shape = DEFAULT.replace(**{k: v for k, v in corner.items()
                                   if k in ('a', 'b', 'c', 'gamma', 'sigma', 'k')}).shape
        bound = make_rk4_step(shape).bound
        for y in rng.uniform(-50.0, 50.0, size=(20, 4)):
            assert_allclose(bound(*y), stiffness_bound(y, shape), rtol=1e-12)


def test_plain_rk4_blows_up_from_the_papers_initial_conditions():
    # The reason for the guard (MODEL-NOTES.md): plain RK4 at 1 kHz diverges there.
    fun = lambda y: rhs(0.0, y, DEFAULT)  # noqa: E731
    left = np.array(locked_cycle(DEFAULT).state_at(0.5)[2:])
    with np.errstate(all='ignore'):
        for ic in PAPER_INITIAL:
            y = np.concatenate([ic, left])
            for _ in range(3000):
                y = plain_rk4_step(fun, y, 1e-3)
                if not np.all(np.isfinite(y)):
                    break
            assert not np.all(np.isfinite(y)), ic


@pytest.mark.parametrize('ic', PAPER_INITIAL)
@pytest.mark.parametrize('side', ['right', 'left'])
def test_papers_initial_conditions_return_to_the_cycle(ic, side):
    cyc = locked_cycle(DEFAULT)
    other = cyc.state_at(0.5)[2:] if side == 'right' else cyc.state_at(0.0)[:2]
    y0 = tuple(ic) + tuple(other) if side == 'right' else tuple(other) + tuple(ic)
    sim = simulate(DEFAULT, 20.0, 1000.0, initial_state=y0)
    assert np.all(np.isfinite(sim.states)) and np.all(np.isfinite(sim.angles))
    assert sim.faults == 0 and sim.guard_events > 0
    tail = sim.t >= 15.0
    assert _distance_to_cycle(sim.states[tail], cyc).max() < 0.01
    lag = analysis.phase_difference(sim.t[tail], sim.angles[tail, 0], sim.angles[tail, 1])
    assert abs(lag - 0.5) < 0.01


def test_pulse_of_45_leaves_and_returns():
    cyc = locked_cycle(DEFAULT)
    sim = simulate(DEFAULT, 20.0, 1000.0, perturbations=[(2.0, (45.0, 0.0, 0.0, 0.0))])
    assert np.all(np.isfinite(sim.states)) and sim.faults == 0
    d = _distance_to_cycle(sim.states, cyc)
    assert d[sim.t < 1.99].max() < 5e-3   # on the cycle before (sample spacing ~3e-3)
    assert d[np.searchsorted(sim.t, 2.0)] > 5.0  # far off right after the pulse
    assert d[sim.t >= 15.0].max() < 0.01  # back
    tail = sim.t >= 15.0
    lag = analysis.phase_difference(sim.t[tail], sim.angles[tail, 0], sim.angles[tail, 1])
    assert abs(lag - 0.5) < 0.01


@pytest.mark.slow
def test_every_state_in_the_box_stays_finite_and_returns():
    rng = np.random.default_rng(5)
    corners = np.array(list(itertools.product((-STATE_LIMIT, STATE_LIMIT), repeat=4)))
    starts = np.vstack([corners, rng.uniform(-STATE_LIMIT, STATE_LIMIT, size=(40, 4)),
                        rng.uniform(-20.0, 20.0, size=(40, 4))])
    cyc = locked_cycle(DEFAULT)
    for y0 in starts:
        gen = Generator(DEFAULT, 1000.0, state=y0)
        for _ in range(6000):
            assert gen.step()
        y = np.array(gen.state)
        assert np.all(np.isfinite(y)) and np.abs(y).max() <= STATE_LIMIT
        assert np.all(np.isfinite(gen.angles())) and np.all(np.isfinite(gen.velocities()))
        assert _distance_to_cycle(y[None, :], cyc)[0] < 0.05, y0


def test_single_oscillator_return_time_falls_with_gamma():
    # Figure 6: from (30, 0) to the cycle, 15, 5 and 2 ms for gamma 0.005, 0.02, 0.05, in the
    # time of Eq. 18.  Measured here with the guarded step (model time actually advanced).
    a, b, c = PAPER_SHAPE.values()
    times = []
    for gamma in (0.005, 0.02, 0.05):
        step = make_rk4_step((a, b, c, gamma, 0.0, 1.0))
        y, tau = (30.0, 0.0, 30.0, 0.0), 0.0
        while _distance_to_curve(y[0], y[1], a, b, c) > 0.01 * 5.25:
            *y, taken = step(*y, 1e-5)
            assert taken > 0.0 and tau < 1.0
            tau += taken
        times.append(tau)
    assert times[0] > times[1] > times[2]
    # Cross-check against DOP853 for gamma = 0.02.
    sol = solve_ivp(_single(0.02), (0.0, 0.02), (30.0, 0.0), method='DOP853', rtol=1e-10,
                    atol=1e-10, dense_output=True)
    tt = np.linspace(0.0, 0.02, 20001)
    d = _distance_to_curve(*sol.sol(tt), a, b, c)
    t_ref = tt[np.nonzero(d > 0.01 * 5.25)[0][-1] + 1]
    assert abs(times[1] - t_ref) < 2e-5


# --- Section 3.2: frequency, amplitude, offset ------------------------------------------------

@pytest.mark.parametrize('omega', [0.3, 0.5, 0.9, 1.5, 2.0, 3.0])
def test_stride_frequency_equals_omega(omega):
    p = DEFAULT.replace(omega=omega)
    sim = simulate(p, 12.0 / omega, 1000.0)
    f = analysis.stride_frequency(sim.t, sim.angles[:, 0])
    assert abs(f / omega - 1.0) < 0.005


@pytest.mark.parametrize('rate', [100.0, 2000.0])
@pytest.mark.parametrize('omega', [0.3, 3.0])
def test_stride_frequency_at_the_node_rate_limits(rate, omega):
    p = DEFAULT.replace(omega=omega, b=200.0)  # the paper's stiffest shape
    sim = simulate(p, 10.0 / omega, rate)
    assert sim.guard_events == 0
    f = analysis.stride_frequency(sim.t, sim.angles[:, 0])
    assert abs(f / omega - 1.0) < 0.005


def test_hip_amplitude_scales_as_one_over_d11():
    amps = {}
    for d11 in (0.0785, 0.136, 0.17, 0.2267):  # defaults and the paper's D11 (Figure 8A)
        sim = simulate(DEFAULT.replace(d11=d11), 3.0, 1000.0)
        amps[d11] = np.ptp(sim.angles[:, 0])
    products = np.array([a * d for d, a in amps.items()])
    assert_allclose(products, products[0], rtol=1e-9)
    assert amps[0.136] > amps[0.17] > amps[0.2267]


def test_knee_amplitude_falls_as_d22_grows_and_follows_the_map():
    knee_amp = []
    for d22 in (0.0168, 0.021, 0.028):  # the paper's D22 (Figure 8B)
        p = DEFAULT.replace(d22=d22)
        sim = simulate(p, 3.0, 1000.0)
        x1, x2 = sim.states[:, 0], sim.states[:, 1]
        expected = (0.05 * (x2 / d22 - 0.8 * x1 / p.d11) + p.theta) ** 2 + p.p3
        assert_allclose(sim.angles[:, 2], expected, rtol=1e-12, atol=1e-9)
        knee_amp.append(np.ptp(sim.angles[:, 2]))
    assert knee_amp[0] > knee_amp[1] > knee_amp[2]


def test_offsets_shift_exactly():
    base = simulate(DEFAULT, 2.0, 1000.0).angles
    for p1 in (-10.0, 3.0):
        moved = simulate(DEFAULT.replace(p1=p1), 2.0, 1000.0).angles
        assert_allclose(moved[:, :2] - base[:, :2], p1 - DEFAULT.p1, atol=1e-9)
        assert_allclose(moved[:, 2:], base[:, 2:], atol=1e-9)
    for p3 in (-10.0, 10.0):  # the paper's P3 (Figure 9B)
        moved = simulate(DEFAULT.replace(p3=p3), 2.0, 1000.0).angles
        assert_allclose(moved[:, 2:] - base[:, 2:], p3 - DEFAULT.p3, atol=1e-9)
        assert_allclose(moved[:, :2], base[:, :2], atol=1e-9)


# --- Section 3.1.1: time ratio against b ------------------------------------------------------

def _extension_share(p, strides=8):
    sim = simulate(p, (strides + 2) / p.omega, 1000.0)
    keep = sim.t >= 2.0 / p.omega
    return analysis.time_ratio(sim.t[keep], sim.angles[keep, 0]).extension


@pytest.mark.slow
def test_b_moves_the_time_ratio_monotonically_across_38_to_62_percent():
    # Monotonic for |b| <= 35 (30-70 %); beyond, the share saturates (docs/MODEL.md).
    bs = np.arange(-35.0, 36.0, 5.0)
    shares = np.array([_extension_share(DEFAULT.replace(b=float(b))) for b in bs])
    assert np.all(np.diff(shares) > 0.0), dict(zip(bs, shares))
    assert shares[0] <= 0.38 and shares[-1] >= 0.62


@pytest.mark.parametrize('b', [SPECS['b'].low, -100.0, 100.0, SPECS['b'].high])
def test_every_b_in_range_gives_a_stable_gait(b):
    p = DEFAULT.replace(b=b)
    assert abs(locked_cycle(p).left_lag - 0.5) < 0.01
    sim = simulate(p, 8.0, 1000.0)
    assert np.all(np.isfinite(sim.angles)) and sim.guard_events == 0
    assert abs(analysis.stride_frequency(sim.t, sim.angles[:, 0]) / p.omega - 1.0) < 0.005


SHAPE_CORNERS = [dict(zip(('a', 'b', 'c', 'gamma', 'sigma', 'k'), v)) for v in itertools.product(
    *[(SPECS[n].low, SPECS[n].high) for n in ('a', 'b', 'c', 'gamma', 'sigma', 'k')])]


@pytest.mark.slow
@pytest.mark.parametrize('corner', [SHAPE_CORNERS[i] for i in
                                    np.random.default_rng(6).choice(64, 6, replace=False)],
                         ids=lambda d: ','.join(f'{k}={v:g}' for k, v in d.items()))
def test_corners_of_the_shape_ranges_give_a_stable_gait(corner):
    p = DEFAULT.replace(**corner)
    assert abs(locked_cycle(p).left_lag - 0.5) < 0.01
    sim = simulate(p, 6.0 / p.omega, 1000.0)
    assert np.all(np.isfinite(sim.angles)) and sim.guard_events == 0
    assert abs(analysis.stride_frequency(sim.t, sim.angles[:, 0]) / p.omega - 1.0) < 0.005


# --- Coupling: anti-phase hips ----------------------------------------------------------------

LOCK_STRIDES = 5  # stated in docs/MODEL.md (measured: median 2, max 4 of 50 starts)


def test_hips_lock_to_anti_phase_from_random_states():
    rng = np.random.default_rng(7)
    for y0 in rng.uniform(-3.0, 3.0, size=(12, 4)):
        sim = simulate(DEFAULT, (LOCK_STRIDES + 5) / DEFAULT.omega, 1000.0, initial_state=y0)
        lags = analysis.phase_differences(sim.t, sim.angles[:, 0], sim.angles[:, 1])
        late = np.nonzero(np.abs(lags - 0.5) > 0.01)[0]
        strides = late[-1] + 1 if len(late) else 0
        assert strides <= LOCK_STRIDES, (y0, lags)
        assert np.all(np.abs(lags[LOCK_STRIDES:] - 0.5) <= 0.01)


def test_locked_cycle_lag_and_phase_zero():
    cyc = locked_cycle(DEFAULT)
    assert abs(cyc.left_lag - 0.5) < 1e-3
    # Phase 0 is the right hip's maximum flexion.
    assert np.argmax(cyc.states[:, 0]) in (0, len(cyc.states) - 1)
    for ph in (0.0, 0.25, 0.5, 0.9):
        s = cyc.state_at(ph)
        assert abs(((cyc.phase_of(s[0], s[1]) - ph) + 0.5) % 1.0 - 0.5) < 2e-3
        # The left oscillator is the right one half a stride later.
        s_half = cyc.state_at(ph + 0.5)
        assert_allclose(s[2:], s_half[:2], atol=2e-2)


# --- The default gait against real gait -------------------------------------------------------

def _mean_stride(t, hip, knee, n=100):
    up = analysis.upward_crossings(t, hip)
    maxima = []
    for t0, t1 in zip(up[:-1], up[1:]):
        m = (t >= t0) & (t < t1)
        maxima.append(t[m][np.argmax(hip[m])])
    ph = np.arange(n) / n
    hs, ks = [], []
    for t0, t1 in zip(maxima[:-1], maxima[1:]):
        tt = t0 + ph * (t1 - t0)
        hs.append(np.interp(tt, t, hip))
        ks.append(np.interp(tt, t, knee))
    return np.mean(hs, axis=0), np.mean(ks, axis=0)


def test_default_gait_is_natural():
    sim = simulate(DEFAULT, 12.0, 1000.0)
    hip, knee = sim.angles[:, 0], sim.angles[:, 2]
    assert -16.0 < hip.min() < -8.0 and 25.0 < hip.max() < 35.0
    assert -3.0 < knee.min() < 5.0 and 55.0 < knee.max() < 75.0
    assert abs(analysis.stride_frequency(sim.t, hip) - 0.9) < 0.005
    assert 0.60 < analysis.forward_share(sim.t, hip) < 0.68
    assert abs(analysis.phase_difference(sim.t, hip, sim.angles[:, 1]) - 0.5) < 0.01


@pytest.mark.skipif(not os.path.exists(GAITPRINT_CSV), reason='shared gait data not present')
def test_default_gait_resembles_gaitprint():
    # GaitPrint (Wiles et al. 2023, Sci Data 10:867), via nonanR: real overground walking.
    d = np.genfromtxt(GAITPRINT_CSV, delimiter=',', names=True)
    h_ref, k_ref = _mean_stride(d['time'], d['hip_flexion_rt_deg'], d['knee_flexion_rt_deg'])
    sim = simulate(DEFAULT, 12.0, 1000.0)
    h_gen, k_gen = _mean_stride(sim.t, sim.angles[:, 0], sim.angles[:, 2])
    # Shapes, not absolute values: the IMU angles carry per-sensor offsets (PROVENANCE.md).
    assert np.corrcoef(h_gen, h_ref)[0, 1] > 0.95
    assert np.corrcoef(k_gen, k_ref)[0, 1] > 0.75
    tr_ref = analysis.time_ratio(d['time'], d['hip_flexion_rt_deg']).extension
    tr_gen = analysis.forward_share(sim.t, sim.angles[:, 0])
    assert abs(tr_gen - tr_ref) < 0.03
