"""Reference.restart without ROS: start from a given pose at zero speed, no jump."""

from cocpg_core.params import CocpgParams
from cocpg_core.reference import Reference
import numpy as np
import pytest
from support.reference import assert_within_limits, RATE, run

POSE = np.radians([25.0, -10.0, 55.0, 5.0])  # mid-stride, far from standing and the gait


@pytest.mark.parametrize('walk', [True, False])
def test_a_restart_starts_at_the_pose_at_zero_speed_and_blends_within_the_limits(walk):
    ref = Reference(CocpgParams(), RATE, transition_time=1.0)
    before, _ = run(ref, 2.3)  # walking somewhere in a stride
    ref.restart(list(POSE), walk)
    pos, vel = run(ref, 4.0)
    start_vel = np.zeros(4)
    assert np.allclose(pos[0], POSE, atol=1e-12) and np.abs(vel[0]).max() < 1e-9
    assert_within_limits(np.vstack([POSE, pos]), np.vstack([start_vel, vel]))
    late = pos[-1500:]
    if walk:
        assert np.degrees(np.ptp(late[:, 0])) > 30.0  # walking again
        assert not ref.in_transition
    else:
        assert np.allclose(np.degrees(late), [0.0, 0.0, 2.0, 2.0], atol=1e-9)  # standing
        assert not ref.enabled


def test_a_restart_clears_a_fault_and_a_pose_outside_the_limits_is_clipped():
    ref = Reference(CocpgParams(), RATE, transition_time=0.5)
    run(ref, 0.5)
    ref.limiter.hold('a test fault')
    ref.restart([2.0, 0.0, 0.0, 0.0], True)  # 115 deg of hip: beyond the 60 deg limit
    assert ref.fault is None
    pos, vel = run(ref, 1.0)
    assert abs(pos[0][0] - ref.limits.upper[0]) < 1e-12 and np.abs(vel[0]).max() < 1e-9
    assert_within_limits(pos, vel)
