"""
The cardioid-oscillator CPG of Fu et al. 2024: vector field, output map and limit cycle.

Model coordinates (docs/MODEL.md): the state ``y = (x1, x2, x3, x4)`` holds the right hip
oscillator ``(x1, x2)`` and the left hip oscillator ``(x3, x4)`` in the unscaled
coordinates of Eq. 18, where the cardioid F = 0 of Eq. 7 has a size of a few units.  Model
time ``tau`` is the time of Eq. 18; real time ``t`` (seconds) relates to it through
``dtau/dt = omega * T_cycle``, with ``T_cycle`` the period of the coupled, anti-phase locked
cycle in model time.  So the stride frequency equals ``omega`` by construction, for every
shape (the reading of Section 3.2.1 in docs/MODEL.md).
"""

from typing import Sequence

import numpy as np

from .output_map import KNEE_GAIN, KNEE_HIP_MIX, paper_angles  # noqa: F401 (re-exported)
from .params import CocpgParams

# Largest |x_i| (model coordinates) accepted as a state.  The paper's initial conditions
# reach 152; states from this box are integrated without overflow (tests/test_model.py).
STATE_LIMIT = 1000.0
# Knee map of Eq. 27: knee = (KNEE_GAIN * (x2' - KNEE_HIP_MIX * x1') + theta)^2 + P3; the map
# itself lives in output_map.py.


def cardioid(x1, x2, a: float, b: float, c: float):
    """
    Return ``(F, dF/dx1, dF/dx2)`` of Eq. 7 with the exact derivatives.

    ``F = (x1 + a)^2 + x2^2 + b*x2 + c*(x1^2 + x2^2)^2``.  Eq. 18 prints ``2c`` in the x2
    derivative; the exact factor is ``4c`` (docs/MODEL.md, departure 1).  Works on floats
    and on numpy arrays of any shape.
    """
    r2 = x1 * x1 + x2 * x2
    u = x1 + a
    f = u * u + x2 * (x2 + b) + c * r2 * r2
    fx1 = 2.0 * u + 4.0 * c * x1 * r2
    fx2 = 2.0 * x2 + b + 4.0 * c * x2 * r2
    return f, fx1, fx2


def oscillator_field(x1, x2, a, b, c, gamma, k=1.0):
    """
    Return ``(dx1/dtau, dx2/dtau)`` of one uncoupled cardioid oscillator (Eqs. 17, 18).

    ``dx/dtau = k * J grad F - k^2 gamma F grad F`` with ``J = [[0, -1], [1, 0]]``; with
    ``k = 1`` this is Eq. 18 (with the derivative corrected).  F = 0 is invariant and
    ``V = F^2 / 2`` decreases along solutions.
    """
    f, fx1, fx2 = cardioid(x1, x2, a, b, c)
    pull = k * k * gamma * f
    return -k * fx2 - pull * fx1, k * fx1 - pull * fx2


def field(y, shape: Sequence[float]):
    """
    Return ``dy/dtau`` of the four-state COCPG (Eqs. 19, 27) in model time.

    Parameters
    ----------
    y : array_like, shape (4,) or (4, n)
        State ``(x1, x2, x3, x4)`` in model coordinates.
    shape : sequence of float
        ``(a, b, c, gamma, sigma, k)``, see ``CocpgParams.shape``.

    Returns
    -------
    numpy.ndarray, shape like ``y``
        The derivative with respect to model time.

    Notes
    -----
    The coupling is Eq. 27's ``sigma (x3 + x4) x2^2`` on x1' and ``-sigma (x3 + x4) x1 x2``
    on x2' (and symmetrically for the left oscillator), entering with the signs of Eq. 19.
    It is not multiplied by k, as in Eq. 27.

    """
    a, b, c, gamma, sigma, k = shape
    y = np.asarray(y, dtype=float)
    x1, x2, x3, x4 = y
    f1, f2 = oscillator_field(x1, x2, a, b, c, gamma, k)
    f3, f4 = oscillator_field(x3, x4, a, b, c, gamma, k)
    s_r = sigma * (x3 + x4)
    s_l = sigma * (x1 + x2)
    return np.array([f1 + s_r * x2 * x2, f2 - s_r * x1 * x2,
                     f3 + s_l * x4 * x4, f4 - s_l * x3 * x4])


def stiffness_bound(y, shape: Sequence[float]) -> float:
    """
    Return a bound on the spectral radius of the field's Jacobian at ``y``, in 1/model time.

    Per oscillator the Jacobian of ``k J grad F - k^2 gamma F grad F`` is bounded by
    ``k |H| + k^2 gamma (|F| |H| + |grad F|^2)`` with ``|H| <= 2 + 12 |c| r^2`` the Hessian
    bound of Eq. 7; the coupling adds at most ``3 |sigma| (r1^2 + r2^2)``.  Far from the
    cycle this grows like r^6: the reason plain RK4 blows up there (docs/MODEL.md).
    """
    a, b, c, gamma, sigma, k = shape
    x1, x2, x3, x4 = (float(v) for v in y)
    return _stiffness(x1, x2, x3, x4, a, b, c, gamma, sigma, k)


def oscillator_stiffness(u, v, a, b, c, gamma, k):
    """
    Return the Jacobian bound of one uncoupled oscillator at ``(u, v)`` (floats or arrays).

    ``k |H| + k^2 gamma (|F| |H| + |grad F|^2)`` with ``|H| <= 2 + 12 |c| r^2``
    (:func:`stiffness_bound`); the shape parameters may be arrays (one per candidate).
    """
    f, fu, fv = cardioid(u, v, a, b, c)
    hess = 2.0 + 12.0 * abs(c) * (u * u + v * v)
    return k * hess + k * k * gamma * (abs(f) * hess + fu * fu + fv * fv)


def _stiffness(x1, x2, x3, x4, a, b, c, gamma, sigma, k):
    out = max(oscillator_stiffness(x1, x2, a, b, c, gamma, k),
              oscillator_stiffness(x3, x4, a, b, c, gamma, k))
    return out + 3.0 * abs(sigma) * (x1 * x1 + x2 * x2 + x3 * x3 + x4 * x4)


def joint_angles(y, params: CocpgParams):
    """
    Map states to joint angles in degrees (Eqs. 21, 24, 27, read as in docs/MODEL.md).

    Parameters
    ----------
    y : array_like, shape (4,) or (4, n)
        States in model coordinates.
    params : CocpgParams
        Supplies d11, d22, p1, p3, theta and the per-leg trims (gains ``g``, offsets ``o``).

    Returns
    -------
    numpy.ndarray, shape (4,) or (4, n)
        ``(right_hip, left_hip, right_knee, left_knee)`` in degrees, flexion positive:
        ``hip = g_hip * x1 / d11 + p1 + o_hip`` and
        ``knee = g_knee * (0.05 * (x2 / d22 - 0.8 * x1 / d11) + theta)^2 + p3 + o_knee``
        (x3, x4 for the left leg).  With the default trims (g = 1, o = 0) this is the
        paper's symmetric map.

    """
    return map_angles(y, params.d11, params.d22, params.theta, params.gains, params.offsets)


def map_angles(y, d11, d22, theta, gains=(1.0,) * 4, offsets=(0.0,) * 4):
    """
    Return the output map of :func:`joint_angles` with its constants given one by one.

    ``offsets`` are the full per-joint offsets (p1 or p3 plus the trim).  Also used for the
    Rayleigh baseline (:mod:`cocpg_core.rayleigh`), whose scales lie outside the COCPG's
    parameter ranges.
    """
    y = np.asarray(y, dtype=float)
    return np.array(paper_angles(y[0], y[1], y[2], y[3], d11, d22, theta, gains, offsets))


def joint_velocities(y, dydt, params: CocpgParams):
    """
    Return the joint angular velocities in deg/s for states ``y`` moving at ``dydt`` (1/s).

    The chain rule applied to :func:`joint_angles`; shapes as there.
    """
    y = np.asarray(y, dtype=float)
    dydt = np.asarray(dydt, dtype=float)
    g = params.gains
    out = []
    for i, j in ((0, 1), (2, 3)):
        inner = KNEE_GAIN * (y[j] / params.d22 - KNEE_HIP_MIX * y[i] / params.d11) + params.theta
        d_inner = KNEE_GAIN * (dydt[j] / params.d22 - KNEE_HIP_MIX * dydt[i] / params.d11)
        out.append((dydt[i] / params.d11, 2.0 * inner * d_inner))
    return np.array([g[0] * out[0][0], g[1] * out[1][0], g[2] * out[0][1], g[3] * out[1][1]])
