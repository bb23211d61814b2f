"""
Fixed-step RK4 for the COCPG, with a stiffness guard that keeps it finite everywhere.

Classic RK4 at 1 kHz blows up from states far from the cycle: the pull term
``gamma F grad F`` grows like r^7 and the Jacobian like r^6 (docs/MODEL.md, "The guard").
The guard here is a state-dependent change of the time parametrisation: before each step
the model-time step ``h`` is capped so that ``h * L(y) <= GUARD_LAMBDA``, with ``L`` the
Jacobian bound of :func:`cocpg_core.model.stiffness_bound`.  Multiplying a vector field by
a positive scalar keeps its orbits, so the invariant curve F = 0 and the decrease of
``V = F^2 / 2`` hold as before; only the speed far from the cycle is limited.  Near the
cycle the cap is never reached (``h * L`` is about 0.03 at 1 kHz and 1 Hz), so there the
step is plain RK4.  The step stays one RK4 step per tick: fixed rate, deterministic.
"""

import math
from typing import Callable, Sequence, Tuple

from .model import STATE_LIMIT

# Largest h * L one RK4 step may take.  RK4 is stable for h*lambda up to about 2.8 on the
# real and imaginary axes; 0.5 leaves room for L to grow within the step (it can at most
# double: one guarded step moves a far state by at most 1/8 of its radius).
GUARD_LAMBDA = 0.5

Step = Callable[[float, float, float, float, float], Tuple[float, float, float, float, float]]


def make_rk4_step(shape: Sequence[float]) -> Step:
    """
    Build the guarded RK4 step for one shape ``(a, b, c, gamma, sigma, k)``.

    Returns
    -------
    step(x1, x2, x3, x4, h) -> (x1, x2, x3, x4, h_taken)
        One RK4 step of the four-state field in model time.  ``h_taken == h`` for a plain
        step, ``0 < h_taken < h`` when the guard shortened it, and ``h_taken == 0.0`` with
        the state returned unchanged if the result would not be finite or would leave
        ``|x_i| <= STATE_LIMIT`` (a fault: it is not expected to happen, and the caller
        must treat it as one).

    Notes
    -----
    Written with plain floats and local names: one step costs about 5 us in CPython, a numpy
    version of the same step about 27 us (benchmarks/bench_core.py, docs/BENCHMARKS.md).

    """
    a, b, c, gamma, sigma, k = (float(v) for v in shape)
    c4 = 4.0 * c
    kkg = k * k * gamma
    ac12 = 12.0 * abs(c)
    s3 = 3.0 * abs(sigma)
    lam = GUARD_LAMBDA
    limit = STATE_LIMIT
    isfinite = math.isfinite

    def f(x1, x2, x3, x4):
        # Right oscillator: Eq. 18 (exact derivative) scaled by k as in Eq. 27, plus coupling.
        r = x1 * x1 + x2 * x2
        u = x1 + a
        q = c4 * r
        g1 = 2.0 * u + q * x1
        g2 = 2.0 * x2 + b + q * x2
        p = kkg * (u * u + x2 * (x2 + b) + c * r * r)
        s = sigma * (x3 + x4)
        d1 = -k * g2 - p * g1 + s * x2 * x2
        d2 = k * g1 - p * g2 - s * x1 * x2
        # Left oscillator.
        r = x3 * x3 + x4 * x4
        u = x3 + a
        q = c4 * r
        g1 = 2.0 * u + q * x3
        g2 = 2.0 * x4 + b + q * x4
        p = kkg * (u * u + x4 * (x4 + b) + c * r * r)
        s = sigma * (x1 + x2)
        return (d1, d2,
                -k * g2 - p * g1 + s * x4 * x4,
                k * g1 - p * g2 - s * x3 * x4)

    def bound(x1, x2, x3, x4):
        # Same bound as model.stiffness_bound, inlined.
        r1 = x1 * x1 + x2 * x2
        u = x1 + a
        q = c4 * r1
        g1 = 2.0 * u + q * x1
        g2 = 2.0 * x2 + b + q * x2
        hs = 2.0 + ac12 * r1
        L1 = k * hs + kkg * (abs(u * u + x2 * (x2 + b) + c * r1 * r1) * hs + g1 * g1 + g2 * g2)
        r2 = x3 * x3 + x4 * x4
        u = x3 + a
        q = c4 * r2
        g1 = 2.0 * u + q * x3
        g2 = 2.0 * x4 + b + q * x4
        hs = 2.0 + ac12 * r2
        L2 = k * hs + kkg * (abs(u * u + x4 * (x4 + b) + c * r2 * r2) * hs + g1 * g1 + g2 * g2)
        return (L1 if L1 > L2 else L2) + s3 * (r1 + r2)

    def step(x1, x2, x3, x4, h):
        L = bound(x1, x2, x3, x4)
        if h * L > lam:
            h = lam / L
        k11, k12, k13, k14 = f(x1, x2, x3, x4)
        hh = 0.5 * h
        k21, k22, k23, k24 = f(x1 + hh * k11, x2 + hh * k12, x3 + hh * k13, x4 + hh * k14)
        k31, k32, k33, k34 = f(x1 + hh * k21, x2 + hh * k22, x3 + hh * k23, x4 + hh * k24)
        k41, k42, k43, k44 = f(x1 + h * k31, x2 + h * k32, x3 + h * k33, x4 + h * k34)
        h6 = h / 6.0
        y1 = x1 + h6 * (k11 + 2.0 * (k21 + k31) + k41)
        y2 = x2 + h6 * (k12 + 2.0 * (k22 + k32) + k42)
        y3 = x3 + h6 * (k13 + 2.0 * (k23 + k33) + k43)
        y4 = x4 + h6 * (k14 + 2.0 * (k24 + k34) + k44)
        m = abs(y1) + abs(y2) + abs(y3) + abs(y4)
        if not (isfinite(m) and abs(y1) <= limit and abs(y2) <= limit
                and abs(y3) <= limit and abs(y4) <= limit):
            return x1, x2, x3, x4, 0.0
        return y1, y2, y3, y4, h

    step.field = f
    step.bound = bound
    return step


def plain_rk4_step(fun: Callable, y, h: float):
    """
    One classic RK4 step of ``y' = fun(y)`` with no guard (reference and tests).

    ``y`` and the result are numpy arrays; ``fun`` maps an array to an array.
    """
    k1 = fun(y)
    k2 = fun(y + 0.5 * h * k1)
    k3 = fun(y + 0.5 * h * k2)
    k4 = fun(y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
