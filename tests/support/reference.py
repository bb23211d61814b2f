"""Running a Reference without ROS, and the limits every sample must keep."""

from cocpg_core.reference import DEFAULT_LIMITS
import numpy as np

RATE = 1000.0
DT = 1.0 / RATE


def run(ref, seconds):
    """Tick ``ref`` for ``seconds`` at ``RATE``; return the positions and velocities."""
    out = [ref.tick() for _ in range(int(round(seconds * RATE)))]
    return np.array([p for p, _ in out]), np.array([v for _, v in out])


def assert_within_limits(pos, vel, lim=DEFAULT_LIMITS):
    """Check finite samples within ``lim``: positions, steps and changes of velocity."""
    assert np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))
    assert np.all(np.abs(np.diff(pos, axis=0)) <= np.array(lim.max_velocity) * DT + 1e-12)
    assert np.all(np.abs(np.diff(vel, axis=0)) <= np.array(lim.max_acceleration) * DT + 1e-9)
    assert np.all(pos >= np.array(lim.lower) - 1e-12)
    assert np.all(pos <= np.array(lim.upper) + 1e-12)
