"""The reference's smoothing stages on their own (cocpg_core/blend.py)."""

from cocpg_core.blend import MAP_NAMES, Ramps, smootherstep, SourceBlend
from cocpg_core.map_params import MapConfig
from cocpg_core.params import CocpgParams
import pytest


def test_a_cross_fade_keeps_the_weights_summing_to_one_and_ends_on_the_new_source():
    blend = SourceBlend('a')
    blend.add('b', 10)
    seen = []
    for _ in range(10):
        w = blend.current()
        assert sum(w) == pytest.approx(1.0) and all(0.0 <= x <= 1.0 for x in w)
        seen.append(w[-1])
        blend.advance()
    assert seen == sorted(seen) and seen[0] == 0.0  # b fades in monotonically from 0
    assert blend.sources == ['b'] and blend.weights == [1.0] and not blend.fading


def test_a_source_fading_out_fades_back_in_from_its_weight_and_zero_weights_go():
    blend = SourceBlend('a')
    blend.add('b', 10)
    for _ in range(5):
        blend.advance()
    w_a = blend.current()[0]
    blend.add('a', 10)  # back to a halfway: a starts from the weight it still has
    assert blend.sources == ['b', 'a']
    assert blend.current()[-1] == pytest.approx(w_a)
    blend.reset('c')
    blend.add('d', 4)
    assert blend.sources == ['c', 'd']


def test_omega_ramps_linearly_and_the_map_with_the_smootherstep():
    ramps = Ramps(CocpgParams(), MapConfig(kind='paper'), 1e-3)
    start = dict(ramps.map)
    target = CocpgParams(omega=1.4, d11=0.05)
    ramps.start(100, target.omega, map_to={n: getattr(target, n) for n in MAP_NAMES})
    for k in range(1, 101):
        ramps.advance()
        u = k / 100
        assert ramps.omega == pytest.approx(0.9 + 0.5 * u)
        assert ramps.map['d11'] == pytest.approx(start['d11'] + (0.05 - start['d11'])
                                                 * smootherstep(u))
    assert not ramps.ramping


def test_the_steering_owns_omega_until_released_then_omega_ramps_to_its_parameter():
    ramps = Ramps(CocpgParams(), MapConfig(), 1e-3)
    ramps.steer(1.0, 0.0, 0.5, 2.0, 2.0, 0.1)
    for _ in range(1000):
        ramps.advance()
    # At 2 Hz/s at the base within 0.05 s; the phase it lost on the way is paid back after
    # (the debt), within the offset bound, and almost paid after 1 s.
    assert 1.0 <= ramps.omega <= 1.1 and ramps.omega == pytest.approx(1.0, abs=1e-3)
    with pytest.raises(ValueError, match='base 3 Hz outside'):
        ramps.steer(3.0, 0.0, 0.5, 2.0, 2.0, 0.1)
    assert ramps.release(100, 0.9) and not ramps.release(100, 0.9)
    for _ in range(100):
        ramps.advance()
    assert ramps.omega == pytest.approx(0.9) and ramps.steering is None
