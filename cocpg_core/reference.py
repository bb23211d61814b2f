"""
The reference a controller follows: the COCPG with smooth transitions and output limits.

Everything that stands between the model and the motor, with no ROS in it, so that it is
deterministic and testable offline.  One :meth:`Reference.tick` per sample:

1. Sources.  The output is a weighted blend of sources: gait generators
   (:class:`~cocpg_core.generator.Generator`) and the standing pose.  A change that would
   step the output (a new shape a, b, c, gamma, sigma, k; a phase reset; a perturbation;
   enable or disable) adds a new source and cross-fades to it over ``transition_time`` with
   a C2 smootherstep, while the old sources keep running.  So no transition jumps.
2. Ramps.  omega ramps linearly (the phase stays continuous: only the speed along the cycle
   changes); the output map (d11, d22, p1, p3, theta and the per-leg gains and offsets)
   ramps with the smootherstep.
3. Limits.  The blended target goes through the :class:`~cocpg_core.limits.Limiter`
   (per joint: position limits, then a velocity and an acceleration bound).  A sample that
   is not finite is never passed on: the last safe output is held and the reference
   reports a fault.

The output map is the harmonic one (:func:`cocpg_core.output_map.harmonic_angles`,
:class:`~cocpg_core.map_params.MapConfig`) or the paper's
(:func:`cocpg_core.output_map.paper_angles`), evaluated per source from its state.  Its
coefficients ramp with the smootherstep like the other map parameters; a switch between the
two cross-fades their outputs over ``transition_time``.
"""

import math
from typing import List, Optional, Sequence, Tuple

from .generator import Generator
from .limits import (ACCELERATION_RANGE, braking_speed, DEFAULT_LIMITS, JOINTS,  # noqa: F401
                     Limiter, Limits, POSITION_RANGE, VELOCITY_RANGE)
from .map_params import effective, MapConfig
from .output_map import harmonic_angles, paper_angles, polar_table, top_centroid
from .output_map import KNEE_GAIN, KNEE_HIP_MIX  # noqa: F401,I100 (re-exported, as before)
from .params import CocpgParams, GAIN_NAMES, OFFSET_NAMES, SPECS

MAP_NAMES = ('d11', 'd22', 'p1', 'p3', 'theta') + GAIN_NAMES + OFFSET_NAMES
DEG = math.pi / 180.0


def smootherstep(u: float) -> float:
    """Return the C2 ramp ``6u^5 - 15u^4 + 10u^3`` of ``u`` clipped to [0, 1]."""
    if u <= 0.0:
        return 0.0
    if u >= 1.0:
        return 1.0
    return u * u * u * (u * (6.0 * u - 15.0) + 10.0)


# Standing pose (deg): hips and knees nearly straight.
DEFAULT_STANDING_POSE = (0.0, 0.0, 2.0, 2.0)


class OmegaSteer:
    """
    omega as the sync steers it: a base frequency plus a bounded phase-correcting offset.

    Each sample omega moves towards ``base + debt / tau`` (``tau`` =
    ``CORRECTION_STRIDES / base`` s), the offset capped at ``max_offset * base``, by at most
    ``max_rate * dt``, within ``[omega_min, omega_max]``; the phase the generator gains on
    ``base`` is taken off ``debt``.  So omega is continuous and the phase C1.
    """

    CORRECTION_STRIDES = 0.25

    def __init__(self):
        self.base = self.debt = 0.0
        self.omega_min, self.omega_max = SPECS['omega'].low, SPECS['omega'].high
        self.max_rate = self.max_offset = 0.0

    def retarget(self, base, debt, omega_min, omega_max, max_rate, max_offset) -> None:
        """Set the target; every argument is checked (ValueError names the bad one)."""
        lo, hi = SPECS['omega'].low, SPECS['omega'].high
        values = {'base': base, 'debt': debt, 'omega_min': omega_min, 'omega_max': omega_max,
                  'max_rate': max_rate, 'max_offset': max_offset}
        for name, v in values.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f'steer_omega: {name} must be a finite number, got {v!r}')
        if not lo <= omega_min < omega_max <= hi:
            raise ValueError(f'steer_omega: need {lo:g} <= omega_min < omega_max <= {hi:g} '
                             f'Hz, got {omega_min:g}, {omega_max:g}')
        if not omega_min <= base <= omega_max:
            raise ValueError(f'steer_omega: base {base:g} Hz outside [{omega_min:g}, '
                             f'{omega_max:g}] Hz')
        if not (max_rate > 0.0 and 0.0 <= max_offset <= 1.0 and abs(debt) <= 1.0):
            raise ValueError('steer_omega: need max_rate > 0, max_offset in [0, 1] and '
                             '|debt| <= 1 stride')
        self.base, self.debt = float(base), float(debt)
        self.omega_min, self.omega_max = float(omega_min), float(omega_max)
        self.max_rate, self.max_offset = float(max_rate), float(max_offset)

    def advance(self, omega: float, dt: float) -> float:
        """Return omega one sample of ``dt`` s after ``omega``; pay the debt."""
        base = self.base
        off = self.debt * base / self.CORRECTION_STRIDES
        cap = self.max_offset * base
        off = cap if off > cap else (-cap if off < -cap else off)
        step = self.max_rate * dt
        d = base + off - omega
        d = step if d > step else (-step if d < -step else d)
        omega += d
        omega = self.omega_max if omega > self.omega_max else (
            self.omega_min if omega < self.omega_min else omega)
        self.debt -= (omega - base) * dt
        return omega


class _Fade:
    """
    A cross-fade of the source weights towards the last source.

    ``start`` holds the weights when the fade began, the last one the target's (it may be
    above 0 when the target was itself still fading out).  The weights always sum to 1.
    """

    def __init__(self, start: List[float], duration_ticks: int):
        self.start = start
        self.duration = max(int(duration_ticks), 1)
        self.ticks = 0

    def weights(self) -> List[float]:
        s = smootherstep(self.ticks / self.duration)
        target = self.start[-1]
        return [w * (1.0 - s) for w in self.start[:-1]] + [target + (1.0 - target) * s]

    @property
    def done(self) -> bool:
        return self.ticks >= self.duration


class Reference:
    """
    The smoothed, limited reference of the four joints, one sample per :meth:`tick`.

    Parameters
    ----------
    params : CocpgParams
        Model parameters at start.
    rate_hz : float
        Samples per second.
    transition_time : float
        Seconds over which transitions (ramps and cross-fades) run, > 0.
    limits : Limits
        Output limits (rad, rad/s, rad/s^2).
    standing_pose : 4 floats
        Standing angles in degrees (``JOINTS`` order), used when disabled.
    enabled : bool
        Start walking (blending in from the standing pose) or standing.
    output_map : MapConfig, optional
        The output map; default the paper's (the node's default is the harmonic one).

    Notes
    -----
    The reference starts in the standing pose; when ``enabled`` it blends into the gait over
    ``transition_time``, so the first sample never jumps to a point of the gait.

    """

    CADENCE_TAU_S = 0.15  # s: each of the two lags of the cadence the harmonic map follows

    def __init__(self, params: CocpgParams, rate_hz: float, transition_time: float = 1.0,
                 limits: Limits = DEFAULT_LIMITS,
                 standing_pose: Sequence[float] = DEFAULT_STANDING_POSE,
                 enabled: bool = True, output_map: Optional[MapConfig] = None):
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self.set_transition_time(transition_time)
        self.standing_pose = self._check_pose(standing_pose)
        self.params = params
        self._gait = Generator(params, rate_hz)
        # Sources: Generator instances or None (the standing pose).
        self._sources: List[Optional[Generator]] = [None]
        self._weights: List[float] = [1.0]
        self._fade: Optional[_Fade] = None
        # Ramps of omega and of the output map.
        self._omega = params.omega
        self._omega_from = self._omega_to = params.omega
        self._map = {n: getattr(params, n) for n in MAP_NAMES}
        self._map_from = dict(self._map)
        self._map_to = dict(self._map)
        self._map_changed()
        self._ramp_ticks = self._ramp_len = 0
        # The output map's kind (a weight: 1 = harmonic, 0 = paper, between while they
        # cross-fade) and the harmonic curves as base + follow * N(omega) (map_params.py).
        self.output_map = MapConfig(kind='paper') if output_map is None else output_map
        self._hmap = self._hmap_to = self._hmap_state(self.output_map)
        self._hmap_from = self._hmap
        self._hcoef_omega = None
        # The cadence the harmonic curves follow: omega through two first-order lags of
        # CADENCE_TAU_S each, so that a kink of omega (a ramp's or the sync's slew starting
        # or stopping) is no kink of the curves' shape (it would be an acceleration spike of
        # the output: d angle / d omega times the jump of omega's rate per sample).
        self._cadence = [self._omega, self._omega]
        self._hcoef = effective(self._hmap[1], self._hmap[2], self._omega)
        self._steer: Optional[OmegaSteer] = None  # omega steered by the sync, if any
        # The output (rad, rad/s) and its bounds.
        self.limiter = Limiter(limits, self.dt, [v * DEG for v in self.standing_pose])
        self.enabled = False
        if enabled:
            self.set_enabled(True)

    # -- configuration ---------------------------------------------------------------------

    def set_transition_time(self, seconds: float) -> None:
        """Set the duration of later transitions (s), > 0 and finite."""
        if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds > 0.0):
            raise ValueError(f'transition_time must be a positive number of seconds, got '
                             f'{seconds!r}')
        self.transition_time = float(seconds)
        self._transition_ticks = max(int(round(seconds * self.rate_hz)), 1)

    @property
    def limits(self) -> Limits:
        """Return the output limits in force."""
        return self.limiter.limits

    @limits.setter
    def limits(self, limits: Limits) -> None:
        self.limiter.limits = limits

    @property
    def position(self) -> List[float]:
        """Return the last published positions (rad)."""
        return self.limiter.position

    @property
    def velocity(self) -> List[float]:
        """Return the last published velocities (rad/s)."""
        return self.limiter.velocity

    @property
    def fault(self) -> Optional[str]:
        """Return why the last safe output is held, or None."""
        return self.limiter.fault

    @property
    def limit_events(self) -> int:
        """Return the number of samples in which a limit acted."""
        return self.limiter.limit_events

    @property
    def limit_active(self) -> List[bool]:
        """Return, per joint, whether a limit acted in the last sample."""
        return self.limiter.limit_active

    @staticmethod
    def _check_pose(pose):
        values = tuple(float(v) for v in pose)
        if len(values) != 4 or not all(math.isfinite(v) for v in values):
            raise ValueError(f'standing_pose needs 4 finite angles in degrees, got {pose!r}')
        return values

    def set_params(self, params: CocpgParams) -> None:
        """
        Move to new model parameters without a jump.

        omega ramps linearly and the output map with the smootherstep over
        ``transition_time``; a new shape starts a new generator from the current state and
        cross-fades to it.
        """
        old = self.params
        self.params = params
        if params.omega != old.omega or any(getattr(params, n) != self._map_to[n]
                                            for n in MAP_NAMES):
            self._omega_from, self._omega_to = self._omega, params.omega
            self._start_ramp()
            self._map_to = {n: getattr(params, n) for n in MAP_NAMES}
        if params.shape != old.shape:
            new = Generator(params.replace(omega=self._omega), self.rate_hz,
                            state=self._gait.state, phase=self._gait.phase())
            self._switch_gait(new)

    def set_output_map(self, output_map: MapConfig) -> None:
        """
        Move to another output map without a jump.

        The harmonic coefficients (with cadence and follow_cadence) ramp with the smootherstep
        over ``transition_time``; a switch between the harmonic and the paper's map
        cross-fades their outputs over the same time.
        """
        if not isinstance(output_map, MapConfig):
            raise TypeError(f'output_map must be a MapConfig, got {type(output_map).__name__}')
        if output_map == self.output_map:
            return
        self.output_map = output_map
        self._omega_from, self._omega_to = self._omega, self.params.omega
        self._start_ramp()
        self._hmap_to = self._hmap_state(output_map)

    @staticmethod
    def _hmap_state(cfg: MapConfig):
        """Return ``(harmonic weight, base lists, follow)``: what ramps (map_params.py)."""
        return (1.0 if cfg.harmonic else 0.0, cfg.base(), cfg.follow_cadence)

    def _start_ramp(self) -> None:
        """Start a ramp of omega and the output map from where they are now."""
        self._map_from = dict(self._map)
        self._hmap_from = self._hmap
        self._ramp_ticks, self._ramp_len = 0, self._transition_ticks

    def _switch_gait(self, new: Generator) -> None:
        self._gait = new
        if self.enabled:
            self._add_source(new)

    def _add_source(self, source: Optional[Generator]) -> None:
        weights = self._fade.weights() if self._fade else list(self._weights)
        keep = [(s, w) for s, w in zip(self._sources, weights) if w > 0.0 and s is not source]
        # A source that is still fading out keeps its weight as the start of its fade-in.
        own = sum(w for s, w in zip(self._sources, weights) if s is source)
        self._sources = [s for s, _ in keep] + [source]
        self._fade = _Fade([w for _, w in keep] + [own], self._transition_ticks)
        self._weights = self._fade.weights()

    def restart(self, pose: Optional[Sequence[float]] = None, walk: bool = True) -> None:
        """
        Start again from ``pose`` (rad, default the standing pose) at zero speed.

        The next sample is ``pose`` (clipped into the position limits) with zero velocity;
        from there the output blends over ``transition_time`` into the gait, which resumes
        where it paused (``walk``), or into the standing pose.  Clears a fault.
        """
        if pose is None:
            pose = [v * DEG for v in self.standing_pose]
        self.limiter.reset(pose)
        start = tuple(p / DEG for p in self.limiter.position)
        self._sources, self._weights, self._fade = [start], [1.0], None
        self.enabled = False
        if walk:
            self.set_enabled(True)
        elif start != tuple(self.standing_pose):
            self._add_source(None)

    # -- commands --------------------------------------------------------------------------

    def reset_phase(self, phase: float = 0.0) -> None:
        """Blend to the locked cycle at ``phase`` (hips in anti-phase)."""
        new = Generator(self._gait.params.replace(omega=self._omega), self.rate_hz,
                        phase=phase)
        self.limiter.clear_fault()
        self._switch_gait(new)

    def rephase(self, shift: float) -> bool:
        """
        Cross-fade to the gait ``shift`` strides further along its cycle (the sync's re-phase).

        A new generator starts on the locked cycle at the current gait's phase plus
        ``shift`` and the output cross-fades to it over ``transition_time``, as for
        :meth:`reset_phase`; unlike that command it does not clear a fault (returns False
        and changes nothing while the last safe output is held).  Raises ValueError unless
        ``shift`` is a finite number of strides within [-1, 1].
        """
        if isinstance(shift, bool) or not isinstance(shift, (int, float)) or not (
                math.isfinite(shift) and abs(shift) <= 1.0):
            raise ValueError(f'rephase: the shift must be a finite number of strides in '
                             f'[-1, 1], got {shift!r}')
        if self.fault is not None:
            return False
        new = Generator(self._gait.params.replace(omega=self._omega), self.rate_hz,
                        phase=(self._gait.phase() + shift) % 1.0)
        self._switch_gait(new)
        return True

    def perturb(self, delta: Sequence[float]) -> None:
        """
        Blend to the current gait with the pulse ``delta`` added (model coordinates).

        Raises ValueError if the pulse is not 4 finite numbers or would leave the box.
        """
        new = Generator(self._gait.params.replace(omega=self._omega), self.rate_hz,
                        state=self._gait.state, phase=self._gait.phase())
        new.perturb(delta)
        self._switch_gait(new)

    def set_enabled(self, enabled: bool) -> None:
        """Walk (blend from wherever the output is into the gait) or stand (blend to pose)."""
        enabled = bool(enabled)
        if enabled == self.enabled:
            return
        self.enabled = enabled
        # Walking resumes the gait generator where it paused (or where it is still fading
        # out); standing fades to the pose.  The gait generator is not stepped while it has
        # no weight, so the gait pauses while standing.
        self._add_source(self._gait if enabled else None)

    def steer_omega(self, base: float, debt: float, omega_min: float, omega_max: float,
                    max_rate: float, max_offset: float) -> None:
        """
        Let the sync steer omega (Hz) from now on, instead of the ``omega`` parameter.

        omega moves towards ``base`` plus a temporary offset that adds ``debt`` strides of
        phase (:class:`OmegaSteer`), at no more than ``max_rate`` Hz/s, the offset within
        ``max_offset * base``, omega within ``[omega_min, omega_max]``.  Each call replaces
        the previous target and debt.  Raises ValueError for values out of range.
        """
        if self._steer is None:
            self._steer = OmegaSteer()
        self._steer.retarget(base, debt, omega_min, omega_max, max_rate, max_offset)

    def release_omega(self) -> None:
        """End the steering: omega ramps back to its parameter over ``transition_time``."""
        if self._steer is None:
            return
        self._steer = None
        self._omega_from, self._omega_to = self._omega, self.params.omega
        self._start_ramp()

    @property
    def omega(self) -> float:
        """Return the stride frequency in force (Hz), during a ramp or steering too."""
        return self._omega

    @property
    def steering(self) -> Optional['OmegaSteer']:
        """Return the sync's omega steering, or None when omega follows its parameter."""
        return self._steer

    # -- the sample ------------------------------------------------------------------------

    @property
    def phase(self) -> float:
        """Return the gait phase of the current gait generator (right leg), in [0, 1)."""
        return self._gait.phase()

    def hip_event_phase(self, joint: int) -> Optional[float]:
        """
        Return the gait phase of the output's hip event for the sync, or None (paper map).

        The harmonic map's hip curves need not peak where the gait's phase says the hip
        is at its maximum, and a skewed top moves the sync's event (the centroid of the top
        quarter) off the peak: this is that event's phase of hip ``joint`` (0 right, 1
        left) on the curve in force (cached until cadence moves by 1 mHz or the map ramps).
        With the paper's map (or mostly it, in a cross-fade) the gait phase 0 (right) and
        0.5 (left) are the hips' maxima: None.
        """
        if self._hmap[0] < 0.5:
            return None
        key = (joint, round(self._cadence[1], 3))
        if self._event_cache is None or self._event_cache[0] != key:
            coef = effective(self._hmap[1], self._hmap[2], key[1])[joint]
            self._event_cache = (key, top_centroid(coef))
        return self._event_cache[1]

    _event_cache = None

    def status(self) -> dict:
        """Return a snapshot of what the diagnostics report (take it under the caller's lock)."""
        gen = self._gait
        return {'enabled': self.enabled, 'in_transition': self.in_transition,
                'omega': self._omega, 'phase': gen.phase(), 'fault': self.fault,
                'limit_events': self.limit_events, 'limit_active': list(self.limit_active),
                'guard_events': gen.guard_events, 'integrator_faults': gen.faults,
                'braking': list(self.limiter.braking)}

    @property
    def in_transition(self) -> bool:
        """Return True while a cross-fade or a ramp is running."""
        return self._fade is not None or self._ramp_ticks < self._ramp_len

    def _advance_ramps(self) -> None:
        omega = self._omega
        if self._ramp_ticks < self._ramp_len:
            self._ramp_ticks += 1
            u = self._ramp_ticks / self._ramp_len
            self._omega = self._omega_from + (self._omega_to - self._omega_from) * u
            s = smootherstep(u)
            for n in MAP_NAMES:
                self._map[n] = self._map_from[n] + (self._map_to[n] - self._map_from[n]) * s
            self._map_changed()
            self._hmap = self._blend_hmap(s)
            self._hcoef_omega = None
            self._event_cache = None
        if self._steer is not None:  # the sync owns omega; the output map still ramps
            self._omega = self._steer.advance(omega, self.dt)
        # Under the sync the curves follow its cadence estimate (the steering's base), not
        # the phase-correcting offsets around it.
        c = self._cadence
        goal = self._steer.base if self._steer is not None else self._omega
        if c[1] != goal:
            k = self.dt / self.CADENCE_TAU_S
            c[0] += k * (goal - c[0])
            c[1] += k * (c[0] - c[1])
            if abs(c[1] - goal) < 1e-9 and abs(c[0] - goal) < 1e-9:
                c[0] = c[1] = goal
        if c[1] != self._hcoef_omega and self._hmap[0] > 0.0:
            # The harmonic curves follow cadence: recomputed whenever it moves.
            self._hcoef = effective(self._hmap[1], self._hmap[2], c[1])
            self._hcoef_omega = c[1]

    def _blend_hmap(self, s: float):
        (w0, b0, f0), (w1, b1, f1) = self._hmap_from, self._hmap_to
        if s >= 1.0:
            return self._hmap_to
        n = max(len(b0[0]), len(b1[0]))
        base = []
        for r0, r1 in zip(b0, b1):
            r0 = list(r0) + [0.0] * (n - len(r0))
            r1 = list(r1) + [0.0] * (n - len(r1))
            base.append([a + (b - a) * s for a, b in zip(r0, r1)])
        return (w0 + (w1 - w0) * s, base, f0 + (f1 - f0) * s)

    def _angles_deg(self, gen):
        if gen is None:
            return self.standing_pose
        if isinstance(gen, tuple):  # a fixed pose (deg): where a restart began
            return gen
        x1, x2, x3, x4 = gen.state
        mix = self._hmap[0]
        if mix >= 1.0:
            return harmonic_angles(x1, x2, x3, x4, polar_table(gen.cycle), self._hcoef)
        m = self._map
        paper = paper_angles(x1, x2, x3, x4, m['d11'], m['d22'], m['theta'], self._gains,
                             self._offsets)
        if mix <= 0.0:
            return paper
        # Cross-fade of a switch between the maps (smootherstep weight).
        h = harmonic_angles(x1, x2, x3, x4, polar_table(gen.cycle), self._hcoef)
        return tuple(p + mix * (q - p) for p, q in zip(paper, h))

    def _map_changed(self) -> None:
        m = self._map
        self._gains = tuple(m[n] for n in GAIN_NAMES)
        self._offsets = (m['p1'] + m['right_hip_offset'], m['p1'] + m['left_hip_offset'],
                         m['p3'] + m['right_knee_offset'], m['p3'] + m['left_knee_offset'])

    def tick(self) -> Tuple[List[float], List[float]]:
        """
        Advance one sample; return ``(position rad, velocity rad/s)`` of the 4 joints.

        After a fault (a model step that failed or a sample that was not finite) the last
        safe position is held with zero velocity and ``fault`` says why; :meth:`reset_phase`
        clears it.
        """
        if self.fault is not None:
            return self.limiter(self.position)
        self._advance_ramps()
        target = [0.0] * 4
        weights = self._fade.weights() if self._fade else self._weights
        for src, w in zip(self._sources, weights):
            if isinstance(src, Generator):
                if src.params.omega != self._omega:
                    src.set_omega(self._omega)
                if not src.step():
                    return self._hold('the model step failed (integrator fault)')
            if w > 0.0:
                ang = self._angles_deg(src)
                for j in range(4):
                    target[j] += w * ang[j]
        if self._fade is not None:
            self._fade.ticks += 1
            if self._fade.done:
                self._sources = [self._sources[-1]]
                self._weights = [1.0]
                self._fade = None
        return self.limiter([a * DEG for a in target])

    def _hold(self, why: str):
        return self.limiter.hold(why)
