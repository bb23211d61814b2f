"""
The reference a controller follows: the COCPG with smooth transitions and output limits.

Everything that stands between the model and the motor, with no ROS in it, so that it is
deterministic and testable offline.  One :meth:`Reference.tick` per sample:

1. Sources (:class:`~cocpg_core.blend.SourceBlend`).  The output is a weighted blend of
   sources: gait generators (:class:`~cocpg_core.generator.Generator`) and the standing
   pose.  A change that would step the output (a new shape a, b, c, gamma, sigma, k; a
   phase reset; a perturbation; enable or disable) adds a new source and cross-fades to it
   over ``transition_time`` with a C2 smootherstep, while the old sources keep running.  So
   no transition jumps.
2. Ramps (:class:`~cocpg_core.blend.Ramps`).  omega ramps linearly (the phase stays
   continuous: only the speed along the cycle changes); the output map (d11, d22, p1, p3,
   theta and the per-leg gains and offsets) ramps with the smootherstep.  On the harmonic
   map these knobs act from the map's departure (:mod:`cocpg_core.knobs`); a new shape
   (b) is a new source, whose curves are read at its own warped phase.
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

from .blend import MAP_NAMES, OmegaSteer, Ramps, smootherstep, SourceBlend  # noqa: F401
from .gait_gate import GaitGate
from .generator import Generator
from .limits import (ACCELERATION_RANGE, braking_speed, DEFAULT_LIMITS, JOINTS,  # noqa: F401
                     Limiter, Limits, POSITION_RANGE, VELOCITY_RANGE)
from .map_params import MapConfig
from .output_map import KNEE_GAIN, KNEE_HIP_MIX  # noqa: F401 (re-exported, as before)
from .params import CocpgParams

DEG = math.pi / 180.0
# Standing pose (deg): hips and knees nearly straight.
DEFAULT_STANDING_POSE = (0.0, 0.0, 2.0, 2.0)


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
        # The stages: sources and their cross-fades, the ramps of omega and of the map
        # (cocpg_core/blend.py), the limiter (cocpg_core/limits.py).
        self._blend = SourceBlend(None)  # starts at the standing pose
        output_map = MapConfig(kind='paper') if output_map is None else output_map
        # The coefficients hold at the parameters in force when the map is given.
        self.output_map = output_map.with_departure(params)
        self._ramps = Ramps(params, self.output_map, self.dt)
        self.limiter = Limiter(limits, self.dt, [v * DEG for v in self.standing_pose])
        self.enabled = False
        # The sync's gait gate (cocpg_core/gait_gate.py): inactive, a no-op, until set_gate.
        self.gate = GaitGate(self.dt)
        self._gait_deg = None  # the current gait's angles (deg) of the last sample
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
        ramps = self._ramps
        if params.omega != old.omega or any(getattr(params, n) != ramps.map_to[n]
                                            for n in MAP_NAMES):
            ramps.start(self._transition_ticks, params.omega,
                        map_to={n: getattr(params, n) for n in MAP_NAMES})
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
        output_map = output_map.with_departure(self.params)
        if output_map == self.output_map:
            return
        self.output_map = output_map
        self._ramps.start(self._transition_ticks, self.params.omega, output_map=output_map)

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
        self._blend.reset(start)
        self.enabled = False
        if walk:
            self.set_enabled(True)
        elif start != tuple(self.standing_pose):
            self._blend.add(None, self._transition_ticks)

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

    def hip_event_phase(self, joint: int) -> Optional[float]:
        """
        Return the gait phase of the output's hip event for the sync, or None (paper map).

        See :meth:`cocpg_core.blend.Ramps.hip_event_phase`.
        """
        return self._ramps.hip_event_phase(joint, self._gait.cycle)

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
        self._blend.add(self._gait if enabled else None, self._transition_ticks)

    def _add_source(self, source) -> None:
        """Cross-fade to ``source`` over ``transition_time`` (SourceBlend.add)."""
        self._blend.add(source, self._transition_ticks)

    def _switch_gait(self, new: Generator) -> None:
        """Make ``new`` the gait; cross-fade to it if walking (else it starts when enabled)."""
        self._gait = new
        if self.enabled:
            self._blend.add(new, self._transition_ticks)

    def steer_omega(self, base: float, debt: Optional[float], omega_min: float,
                    omega_max: float, max_rate: float, max_offset: float) -> None:
        """
        Let the sync steer omega (Hz) from now on, instead of the ``omega`` parameter.

        omega moves towards ``base`` plus a temporary offset that adds ``debt`` strides of
        phase (:class:`OmegaSteer`), at no more than ``max_rate`` Hz/s, the offset within
        ``max_offset * base``, omega within ``[omega_min, omega_max]``.  Each call replaces
        the previous target and debt (``debt`` None: keeps the debt still to pay).  Raises
        ValueError for values out of range.
        """
        self._ramps.steer(base, debt, omega_min, omega_max, max_rate, max_offset)

    def set_gate(self, walking: bool, swing: Optional[float],
                 pose_deg: Optional[Sequence[float]], stride_s: Optional[float] = None) -> None:
        """
        Let the sync gate the gait's swing (:class:`~cocpg_core.gait_gate.GaitGate`).

        ``walking``: the wearer walks (the gait's swing aims at the wearer's ``swing``, rad,
        at most the full gait) or rests (the gait fades to the rest pose ``pose_deg``, 4
        angles in deg; None: the standing pose or the last one given).  ``stride_s``: the
        stride (s) over which the gait's own swing is measured.
        """
        if pose_deg is not None:  # a joint not measured: its standing angle
            pose_deg = [s if v is None else v for v, s in zip(pose_deg, self.standing_pose)]
        self.gate.update(walking, swing, pose_deg, stride_s)

    def release_gate(self) -> None:
        """End the gating: the gait's swing returns to the full gait smoothly."""
        self.gate.release()

    def release_omega(self) -> None:
        """End the steering: omega ramps back to its parameter over ``transition_time``."""
        self._ramps.release(self._transition_ticks, self.params.omega)

    # -- what it reports -------------------------------------------------------------------

    @property
    def omega(self) -> float:
        """Return the stride frequency in force (Hz), during a ramp or steering too."""
        return self._ramps.omega

    _omega = omega  # the name the methods above (and earlier code) use

    @property
    def steering(self) -> Optional[OmegaSteer]:
        """Return the sync's omega steering, or None when omega follows its parameter."""
        return self._ramps.steering

    @property
    def phase(self) -> float:
        """Return the gait phase of the current gait generator (right leg), in [0, 1)."""
        return self._gait.phase()

    @property
    def in_transition(self) -> bool:
        """Return True while a cross-fade or a ramp is running."""
        return self._blend.fading or self._ramps.ramping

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

    def status(self) -> dict:
        """Return a snapshot of what the diagnostics report (take it on the sample thread)."""
        gen = self._gait
        return {'enabled': self.enabled, 'in_transition': self.in_transition,
                'omega': self.omega, 'phase': gen.phase(), 'fault': self.fault,
                'limit_events': self.limit_events, 'limit_active': list(self.limit_active),
                'guard_events': gen.guard_events, 'integrator_faults': gen.faults,
                'braking': list(self.limiter.braking)}

    # The stages' state under the names earlier code and tests use.
    @property
    def _sources(self) -> list:
        return self._blend.sources

    @property
    def _hmap(self):
        return self._ramps.hmap

    # -- the sample ------------------------------------------------------------------------

    def _angles_deg(self, src):
        if src is None:
            return self.standing_pose
        if isinstance(src, tuple):  # a fixed pose (deg): where a restart began
            return src
        return self._ramps.angles_deg(src)

    def tick(self) -> Tuple[List[float], List[float]]:
        """
        Advance one sample; return ``(position rad, velocity rad/s)`` of the 4 joints.

        Ramps, then every source stepped and blended, then the limiter.  After a fault (a
        model step that failed or a sample that was not finite) the last safe position is
        held with zero velocity and ``fault`` says why; :meth:`reset_phase` clears it.
        """
        if self.fault is not None:
            return self.limiter(self.position)
        self._ramps.advance()
        omega = self._ramps.omega
        blend = self._blend
        gate = self.gate
        if gate.active:
            gate.advance(self._gait_deg, self.standing_pose)
            self._gait_deg = None
        target = [0.0] * 4
        weights = blend.fade.weights() if blend.fade else blend.weights
        for src, w in zip(blend.sources, weights):
            if isinstance(src, Generator):
                if src.params.omega != omega:
                    src.set_omega(omega)
                if not src.step():
                    return self._hold('the model step failed (integrator fault)')
            if w > 0.0:
                ang = self._angles_deg(src)
                if gate.active and isinstance(src, Generator):
                    if src is self._gait:
                        self._gait_deg = ang
                    ang = gate.apply(ang)
                for j in range(4):
                    target[j] += w * ang[j]
        blend.advance()
        return self.limiter([a * DEG for a in target])

    def _hold(self, why: str):
        return self.limiter.hold(why)
