"""
The output map: model state -> joint angles (deg), written once for every caller.

The paper's map (Eqs. 21, 24, 27 as read in docs/MODEL.md): per leg, the hip is the first
state of its oscillator scaled, ``hip = g_hip * x1 / d11 + o_hip``, and the knee one square
of a mix of both states, ``knee = g_knee * (KNEE_GAIN * (x2 / d22 - KNEE_HIP_MIX * x1 / d11)
+ theta)^2 + o_knee`` (x3, x4 for the left leg).  ``o`` are the full per-joint offsets (p1
or p3 plus the per-leg trim).

:func:`paper_angles` uses only arithmetic, so the same code maps one state of plain floats
(the reference pipeline, once per sample, where numpy's overhead would cost more than the
map) and arrays of states (fitting, plots, the simulator).
"""

from typing import Sequence, Tuple

KNEE_GAIN = 0.05  # scale of the knee's inner term (Eq. 27)
KNEE_HIP_MIX = 0.8  # share of the hip state subtracted in the knee map (Eq. 27)


def paper_angles(x1, x2, x3, x4, d11: float, d22: float, theta: float,
                 gains: Sequence[float] = (1.0,) * 4,
                 offsets: Sequence[float] = (0.0,) * 4) -> Tuple:
    """
    Return ``(right_hip, left_hip, right_knee, left_knee)`` in degrees.

    Parameters
    ----------
    x1, x2, x3, x4 : float or numpy.ndarray (same shape)
        The state in model coordinates.
    d11, d22, theta : float
        The shared scales and the knee constant.
    gains, offsets : 4 floats each
        Per-joint amplitude factors and full offsets (deg), order as the joints.

    """
    h_r = x1 / d11
    h_l = x3 / d11
    k_r = KNEE_GAIN * (x2 / d22 - KNEE_HIP_MIX * h_r) + theta
    k_l = KNEE_GAIN * (x4 / d22 - KNEE_HIP_MIX * h_l) + theta
    return (gains[0] * h_r + offsets[0], gains[1] * h_l + offsets[1],
            gains[2] * k_r * k_r + offsets[2], gains[3] * k_l * k_l + offsets[3])
