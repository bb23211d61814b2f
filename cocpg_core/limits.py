"""
The output limiter: the last stage before the motor, and the safety-critical one.

:class:`Limiter` turns each target sample into the published one: per joint it bounds the
position, the velocity and the acceleration, brakes towards a position limit so that the
output reaches it with zero speed, and never passes on a value that is not finite (it holds
the last safe output and reports a fault instead).  Limits replaced while the output moves
may be narrower than the motion (:attr:`Limiter.limits`): the joint then brakes into them
within its acceleration bound (:func:`widenings` tells a narrowing from a widening).
docs/SAFETY.md says what this guarantees the controller; tests/test_limits.py shows it.  No
ROS, no numpy: plain floats, one call per sample.
"""

from dataclasses import dataclass
import math
from typing import List, Optional, Sequence, Tuple

JOINTS = ('right_hip', 'left_hip', 'right_knee', 'left_knee')
DEG = math.pi / 180.0

# Allowed ranges of the limits themselves (rad, rad/s, rad/s^2).
POSITION_RANGE = (-math.pi, math.pi)
VELOCITY_RANGE = (0.01, 100.0)
ACCELERATION_RANGE = (0.1, 1e5)


def braking_speed(d: float, a: float, dt: float) -> float:
    """
    Return the largest speed from which braking at ``a`` stops within distance ``d``.

    In whole samples of ``dt``: braking from ``v`` gives the speeds ``v, v - a dt, ...``
    down to 0, covering ``dt * sum`` of them.  With ``n`` the largest integer such that
    ``a dt^2 n (n + 1) / 2 <= d``, the answer is ``(d / dt + a dt n (n + 1) / 2) / (n + 1)``;
    after one sample at that speed the braking speed of what remains is exactly ``a dt``
    lower, so the bound never asks for more than ``a``.
    """
    adt2 = a * dt * dt
    n = math.floor(math.sqrt(0.25 + 2.0 * d / adt2) - 0.5)
    while n > 0 and adt2 * n * (n + 1) / 2.0 > d:  # guard the floor against rounding
        n -= 1
    return (d / dt + a * dt * n * (n + 1) / 2.0) / (n + 1)


@dataclass(frozen=True)
class Limits:
    """
    Per-joint output limits, in the order of ``JOINTS``; radians.

    Attributes
    ----------
    lower, upper : tuple of 4 float
        Position limits (rad), lower < upper, each within ``POSITION_RANGE``.
    max_velocity : tuple of 4 float
        Largest speed (rad/s), within ``VELOCITY_RANGE``.
    max_acceleration : tuple of 4 float
        Largest acceleration (rad/s^2), within ``ACCELERATION_RANGE``.

    """

    lower: Tuple[float, ...]
    upper: Tuple[float, ...]
    max_velocity: Tuple[float, ...]
    max_acceleration: Tuple[float, ...]

    def __post_init__(self):
        for name in ('lower', 'upper', 'max_velocity', 'max_acceleration'):
            v = getattr(self, name)
            if len(v) != 4 or not all(isinstance(x, (int, float)) and math.isfinite(x)
                                      for x in v):
                raise ValueError(f'{name} needs 4 finite numbers ({", ".join(JOINTS)}), '
                                 f'got {v!r}')
            object.__setattr__(self, name, tuple(float(x) for x in v))
        for j, joint in enumerate(JOINTS):
            if not self.lower[j] < self.upper[j]:
                raise ValueError(f'position limits of {joint}: lower {self.lower[j]:g} must be '
                                 f'below upper {self.upper[j]:g} rad')
            if self.max_velocity[j] <= 0.0 or self.max_acceleration[j] <= 0.0:
                raise ValueError(f'max_velocity and max_acceleration of {joint} must be > 0')
        # Bounded ranges keep the braking arithmetic finite (a tiny acceleration underflows
        # a * dt^2 to 0; huge limits overflow it to infinity) and are far beyond any joint.
        for name, (lo, hi), unit in (('lower', POSITION_RANGE, 'rad'),
                                     ('upper', POSITION_RANGE, 'rad'),
                                     ('max_velocity', VELOCITY_RANGE, 'rad/s'),
                                     ('max_acceleration', ACCELERATION_RANGE, 'rad/s^2')):
            for joint, x in zip(JOINTS, getattr(self, name)):
                if not lo <= x <= hi:
                    raise ValueError(f'{name} of {joint} is {x:g} {unit}; allowed: {lo:g} to '
                                     f'{hi:g} {unit}')


# Defaults from human gait: GaitPrint's walker peaks at 3.6 rad/s (hip) and 7.9 rad/s (knee),
# docs/NODE.md, "Limits".  The bounds leave room for faster walking and act as a backstop,
# not as a shaping filter.
DEFAULT_LIMITS = Limits(
    lower=(-35.0 * DEG, -35.0 * DEG, -5.0 * DEG, -5.0 * DEG),
    upper=(60.0 * DEG, 60.0 * DEG, 90.0 * DEG, 90.0 * DEG),
    max_velocity=(8.0, 8.0, 14.0, 14.0),
    max_acceleration=(150.0, 150.0, 400.0, 400.0),
)


def widenings(old: Limits, new: Limits) -> List[str]:
    """
    Return what ``new`` widens against ``old``, one line per bound ([] for a narrowing).

    A lower position limit below the old one, an upper one above it, a larger
    ``max_velocity`` or ``max_acceleration`` each widen the envelope; equal values do not.
    """
    out = []
    for j, joint in enumerate(JOINTS):
        if new.lower[j] < old.lower[j]:
            out.append(f'position_limits lower of {joint}: {new.lower[j]:g} rad is below '
                       f'{old.lower[j]:g} rad in force')
        if new.upper[j] > old.upper[j]:
            out.append(f'position_limits upper of {joint}: {new.upper[j]:g} rad is above '
                       f'{old.upper[j]:g} rad in force')
        for name, unit in (('max_velocity', 'rad/s'), ('max_acceleration', 'rad/s^2')):
            n, o = getattr(new, name)[j], getattr(old, name)[j]
            if n > o:
                out.append(f'{name} of {joint}: {n:g} {unit} is above {o:g} {unit} in force')
    return out


class Limiter:
    """
    Position, velocity and acceleration bounds on a stream of target samples, per joint.

    Limits narrowed while the output moves (:attr:`limits` replaced between samples) can be
    narrower than the motion: a joint faster than its new ``max_velocity``, beyond a new
    position limit, or too fast to stop before one.  Such a joint brakes into them: its speed
    changes by at most its acceleration bound per sample until its position, speed and
    braking distance fit the new bounds; from then on they hold as always.  Braking uses the
    largest ``max_acceleration`` in force since the joint last fitted its bounds, so a
    narrowed ``max_acceleration`` (which needs more room to stop) does not carry the joint
    beyond the position limits it had before; with ``max_acceleration`` unchanged or
    widened, braking is within the acceleration bound in force.

    Parameters
    ----------
    limits : Limits
        The bounds in force; may be replaced between samples (:attr:`limits`).
    dt : float
        Sample period (s).
    position : 4 floats
        Starting output (rad), clipped into the position limits; the speed starts at 0.

    Attributes
    ----------
    position, velocity : list of 4 float
        The last output (rad, rad/s).
    fault : str or None
        Why the output is held, once a target was not finite or the arithmetic failed.
    limit_events : int
        Samples in which any bound changed the target.
    limit_active : list of 4 bool
        Per joint, whether a bound changed the last sample.
    braking : list of 4 bool
        Per joint, whether the last sample braked into narrowed limits.

    """

    def __init__(self, limits: Limits, dt: float, position: Sequence[float]):
        self._limits = limits
        # Per joint, the deceleration allowed while braking into narrowed limits (rad/s^2).
        self._brake = list(limits.max_acceleration)
        self.braking = [False] * 4
        self.dt = float(dt)
        self.position = [min(max(float(p), lo), hi) for p, lo, hi in
                         zip(position, limits.lower, limits.upper)]
        self.velocity = [0.0] * 4
        self.fault: Optional[str] = None
        self.limit_events = 0
        self.limit_active = [False] * 4

    @property
    def limits(self) -> Limits:
        """Return the limits in force."""
        return self._limits

    @limits.setter
    def limits(self, limits: Limits) -> None:
        """Put ``limits`` in force from the next sample; a motion beyond them brakes."""
        self._brake = [max(b, a) for b, a in zip(self._brake, limits.max_acceleration)]
        self._limits = limits

    def reset(self, position: Sequence[float]) -> None:
        """Start again at ``position`` (rad, clipped into the limits) with zero speed."""
        lim = self._limits
        self.position = [min(max(float(p), lo), hi) for p, lo, hi in
                         zip(position, lim.lower, lim.upper)]
        self.velocity = [0.0] * 4
        self._brake = list(lim.max_acceleration)
        self.braking = [False] * 4
        self.fault = None

    def hold(self, why: str) -> Tuple[List[float], List[float]]:
        """Hold the last safe position with zero speed from now on; ``why`` is the fault."""
        self.fault = why
        self.velocity = [0.0] * 4
        return self.position, self.velocity

    def clear_fault(self) -> None:
        """Pass targets on again (after a reset to a good state)."""
        self.fault = None

    def __call__(self, target: Sequence[float]) -> Tuple[List[float], List[float]]:
        """
        Return ``(position, velocity)`` of the next sample towards ``target`` (rad).

        The velocity of each sample lies in the acceleration window ``vel +- a dt``, within
        ``+-max_velocity``, and below the braking speed of each position limit
        (:func:`braking_speed`), so the output reaches a limit with zero speed and never
        crosses it.  When the window is empty (limits narrowed below the motion) the
        joint brakes: its speed moves towards the bounds by at most the braking
        acceleration per sample (the class notes).  While :attr:`fault` is set, or for a
        target that is not finite, the last safe position is held.
        """
        if self.fault is not None:
            self.velocity = [0.0] * 4
            return self.position, self.velocity
        # A NaN or an infinity anywhere makes the sum non-finite (inf - inf is NaN too).
        if not math.isfinite(target[0] + target[1] + target[2] + target[3]):
            return self.hold('the model produced a value that is not finite')
        try:
            return self._bound(target)
        except ArithmeticError as e:  # unreachable within the Limits ranges; hold, not raise
            return self.hold(f'the limit stage failed ({e})')

    def _bound(self, target: Sequence[float]):
        lim, dt = self.limits, self.dt
        pos, vel = self.position, self.velocity
        new_pos, new_vel = [0.0] * 4, [0.0] * 4
        active = self.limit_active
        brake, braking = self._brake, self.braking
        event = False
        for j in range(4):
            lo, hi, pj, vj = lim.lower[j], lim.upper[j], pos[j], vel[j]
            goal = target[j]
            acted = False
            if goal > hi:
                goal, acted = hi, True
            elif goal < lo:
                goal, acted = lo, True
            v_want = (goal - pj) / dt
            a = lim.max_acceleration[j]
            adt = a * dt
            vmax = lim.max_velocity[j]
            # Farther from a limit than braking from vmax needs, its braking speed is above
            # vmax and cannot bind: skip the square root (the usual case).
            far = vmax * vmax / (2.0 * a) + 2.0 * vmax * dt
            d_up, d_down = hi - pj, pj - lo
            up = vmax if d_up > far else braking_speed(max(d_up, 0.0), a, dt)
            down = vmax if d_down > far else braking_speed(max(d_down, 0.0), a, dt)
            speed_hi = vmax if vmax < up else up        # position and speed bounds
            speed_lo = -(vmax if vmax < down else down)
            if lo <= pj <= hi and speed_lo <= vj <= speed_hi:
                brake[j] = a  # the joint fits its bounds: braking needs no more than a
            v_hi = vj + adt if vj + adt < speed_hi else speed_hi
            v_lo = vj - adt if vj - adt > speed_lo else speed_lo
            braked = False
            if v_lo > v_hi:
                # No speed meets every bound (limits narrowed below the motion, or rounding
                # at a limit): move towards the position and speed bounds by at most the
                # braking acceleration (rounding: onto them).
                bound = speed_lo if vj < speed_lo else (speed_hi if vj > speed_hi else vj)
                bdt = brake[j] * dt
                v = vj - bdt if bound < vj - bdt else (vj + bdt if bound > vj + bdt else bound)
                braked = v != bound
            else:
                v = v_lo if v_want < v_lo else (v_hi if v_want > v_hi else v_want)
            braking[j] = braked
            if v != v_want:
                acted = True
            p = pj + v * dt
            if not braked and lo <= pj <= hi and not lo <= p <= hi:  # rounding only
                p = lo if p < lo else hi
                v = (p - pj) / dt
            new_pos[j], new_vel[j] = p, v
            active[j] = acted
            event = event or acted
        self.limit_events += event
        self.position, self.velocity = new_pos, new_vel
        return new_pos, new_vel
