"""Synthetic gaits of known shape, for the analysis and the fit."""

import numpy as np

F = 0.9  # Hz, stride frequency of the synthetic gaits


def synthetic_gait(t, rise=0.35, lag=0.5, amp=(25.0, 25.0, 30.0, 30.0)):
    """
    Hips rising for ``rise`` of each stride and falling for the rest, knees smooth.

    The right hip is at its maximum at phase 0; the left hip follows by ``lag`` of a stride.
    """
    def hip(phase):
        u = phase % 1.0
        # falling (cosine half-wave) for 1 - rise, then rising for rise
        fall = np.cos(np.pi * u / (1.0 - rise))
        up = -np.cos(np.pi * (u - (1.0 - rise)) / rise)
        return np.where(u < 1.0 - rise, fall, up)

    ph = F * np.asarray(t)
    return np.column_stack([amp[0] * hip(ph) + 10.0, amp[1] * hip(ph - lag) + 10.0,
                            amp[2] * (1.0 + np.cos(2 * np.pi * (ph - 0.15))),
                            amp[3] * (1.0 + np.cos(2 * np.pi * (ph - lag - 0.15)))])
