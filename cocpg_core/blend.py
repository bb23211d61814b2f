"""
The two smoothing stages of the reference (cocpg_core/reference.py), a small class each.

- :class:`SourceBlend`: the output is a weighted blend of sources (gait generators, the
  standing pose, a fixed pose); a new source is cross-faded in over a number of samples
  with the C2 :func:`smootherstep`, while the old ones keep their share until it is 0.
- :class:`Ramps`: omega ramps linearly (or follows the sync's steering, :class:`OmegaSteer`)
  and the output map's parameters (the paper's map and the harmonic coefficients) ramp with
  the smootherstep; :meth:`Ramps.angles_deg` evaluates the map, as it stands, from a
  source's state.

Neither knows of the other: :class:`~cocpg_core.reference.Reference` asks the ramps for
omega and for each source's angles, and the blend for the weights.
"""

import math
from typing import List, Optional

from . import knobs
from .map_params import effective, MapConfig
from .output_map import harmonic_angles, paper_angles, polar_table, top_centroid
from .params import CocpgParams, GAIN_NAMES, OFFSET_NAMES, SPECS

MAP_NAMES = ('d11', 'd22', 'p1', 'p3', 'theta') + GAIN_NAMES + OFFSET_NAMES


def smootherstep(u: float) -> float:
    """Return the C2 ramp ``6u^5 - 15u^4 + 10u^3`` of ``u`` clipped to [0, 1]."""
    if u <= 0.0:
        return 0.0
    if u >= 1.0:
        return 1.0
    return u * u * u * (u * (6.0 * u - 15.0) + 10.0)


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


class SourceBlend:
    """
    The sources of the output and their weights, cross-fading to the newest one.

    A source is anything the reference can turn into angles: a
    :class:`~cocpg_core.generator.Generator`, None (the standing pose) or a tuple (a fixed
    pose in degrees).
    """

    def __init__(self, first=None):
        self.reset(first)

    def reset(self, source) -> None:
        """Let ``source`` alone make the output, at once (no fade)."""
        self.sources, self.weights, self.fade = [source], [1.0], None

    def add(self, source, duration_ticks: int) -> None:
        """
        Cross-fade from the present blend to ``source`` over ``duration_ticks`` samples.

        Sources at weight 0 are dropped; a source that is still fading out keeps its weight
        as the start of its fade-in.
        """
        weights = self.current()
        keep = [(s, w) for s, w in zip(self.sources, weights) if w > 0.0 and s is not source]
        own = sum(w for s, w in zip(self.sources, weights) if s is source)
        self.sources = [s for s, _ in keep] + [source]
        self.fade = _Fade([w for _, w in keep] + [own], duration_ticks)
        self.weights = self.fade.weights()

    def current(self) -> List[float]:
        """Return the weights of this sample (they sum to 1)."""
        return self.fade.weights() if self.fade else list(self.weights)

    def advance(self) -> None:
        """Move the fade on by one sample; at its end only the newest source is left."""
        if self.fade is not None:
            self.fade.ticks += 1
            if self.fade.done:
                self.sources = [self.sources[-1]]
                self.weights = [1.0]
                self.fade = None

    @property
    def fading(self) -> bool:
        """Return True while a cross-fade runs."""
        return self.fade is not None


class OmegaSteer:
    """
    omega as the sync steers it: a base frequency plus a bounded phase-correcting offset.

    Each sample omega moves towards ``base + debt / tau`` (``tau`` =
    ``CORRECTION_STRIDES / base`` s), the offset capped at ``max_offset * base``, that target
    within ``[omega_min, omega_max]``, by at most ``max_rate * dt`` (an omega outside the
    range slews into it); the phase the generator gains on ``base`` is taken off ``debt``.
    So omega is continuous and the phase C1.
    """

    CORRECTION_STRIDES = 0.25

    def __init__(self):
        self.base = self.debt = 0.0
        self.omega_min, self.omega_max = SPECS['omega'].low, SPECS['omega'].high
        self.max_rate = self.max_offset = 0.0

    def retarget(self, base, debt, omega_min, omega_max, max_rate, max_offset) -> None:
        """
        Set the target; every argument is checked (ValueError names the bad one).

        ``debt`` None keeps the debt still to pay (a new base only).
        """
        lo, hi = SPECS['omega'].low, SPECS['omega'].high
        if debt is None:
            debt = self.debt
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
        # The target within [omega_min, omega_max]; omega slews to it, so that an omega
        # outside the range (the user's, when the sync takes over) moves in without a jump.
        target = base + off
        target = self.omega_max if target > self.omega_max else (
            self.omega_min if target < self.omega_min else target)
        d = target - omega
        d = step if d > step else (-step if d < -step else d)
        omega += d
        self.debt -= (omega - base) * dt
        return omega


def _hmap_state(cfg: MapConfig):
    """Return ``(harmonic weight, base lists, follow)``: what ramps (map_params.py)."""
    return (1.0 if cfg.harmonic else 0.0, cfg.base(), cfg.follow_cadence)


def _knob_state(cfg: MapConfig):
    """Return ``(Basis, hip landmarks)`` of the knobs on a map with a departure (knobs.py)."""
    return knobs.basis(cfg.departure), knobs.landmarks(cfg.coefficients)


class Ramps:
    """
    omega and the output map in force, and their ramps (one :meth:`advance` per sample).

    omega ramps linearly, so that only the speed along the cycle changes; the map's
    parameters ramp with the smootherstep.  The harmonic map's kind is a weight (1 =
    harmonic, 0 = the paper's, between while a switch cross-fades) and its curves are
    ``base + follow * N(cadence)`` (map_params.py), the cadence being omega (under the sync
    its cadence estimate) through two lags (``CADENCE_TAU_S``).  With a steering
    (:meth:`steer`) the sync owns omega and only the map ramps.
    """

    CADENCE_TAU_S = 0.15  # s: each of the two lags of the cadence the harmonic map follows

    def __init__(self, params: CocpgParams, output_map: MapConfig, dt: float):
        self.dt = float(dt)
        self.omega = params.omega
        self.omega_from = self.omega_to = params.omega
        self.map = {n: getattr(params, n) for n in MAP_NAMES}
        self.map_from = dict(self.map)
        self.map_to = dict(self.map)
        self._map_changed()
        self.ticks = self.length = 0
        self.hmap = self.hmap_to = _hmap_state(output_map)
        self.hmap_from = self.hmap
        # The knobs on the harmonic map (knobs.py): the departure's basis and the hips'
        # landmarks of the map ramped from and to; their factors and warps in force.
        self._params = params  # a departure for a map given without one: these, with the
        #                        map's values in force (Reference gives its maps one)
        self.knobs_to = self.knobs_from = _knob_state(output_map.with_departure(params))
        self._knob_s = 1.0
        self._knobs_changed()
        self._hcoef_omega = None
        # The cadence the harmonic curves follow: omega (under the sync its cadence
        # estimate, the steering's base) through two first-order lags of CADENCE_TAU_S
        # each, so that a kink of omega (a ramp's or the sync's slew starting or stopping)
        # is no kink of the curves' shape (it would be an acceleration spike of the output:
        # d angle / d omega times the jump of omega's rate per sample).
        self.cadence = [self.omega, self.omega]
        self._event_cache = None
        self.hcoef = effective(self.hmap[1], self.hmap[2], self.omega)
        self.steering: Optional[OmegaSteer] = None

    def start(self, ticks: int, omega_to: float, map_to: Optional[dict] = None,
              output_map: Optional[MapConfig] = None) -> None:
        """
        Ramp from where omega and the map are now over ``ticks`` samples.

        To ``omega_to`` (Hz), and to ``map_to`` (the paper's map parameters by name) and
        ``output_map`` where given (else towards the targets already set).
        """
        self.omega_from, self.omega_to = self.omega, omega_to
        self.map_from = dict(self.map)
        self.hmap_from = self.hmap
        self.ticks, self.length = 0, ticks
        if map_to is not None:
            self.map_to = dict(map_to)
        self.knobs_from = self._knobs_now()
        self._knob_s = 0.0
        if output_map is not None:
            self.hmap_to = _hmap_state(output_map)
            self.knobs_to = _knob_state(output_map.with_departure(self._params.replace(
                **{n: self.map_to[n] for n in MAP_NAMES})))

    def steer(self, base, debt, omega_min, omega_max, max_rate, max_offset) -> None:
        """Let the sync steer omega from now on (:class:`OmegaSteer`; ValueError if bad)."""
        if self.steering is None:
            self.steering = OmegaSteer()
        self.steering.retarget(base, debt, omega_min, omega_max, max_rate, max_offset)

    def release(self, ticks: int, omega_to: float) -> bool:
        """End the steering, ramping omega to ``omega_to``; return False if none ran."""
        if self.steering is None:
            return False
        self.steering = None
        self.start(ticks, omega_to)
        return True

    @property
    def ramping(self) -> bool:
        """Return True while a ramp runs."""
        return self.ticks < self.length

    def advance(self) -> None:
        """Move omega and the map on by one sample."""
        omega = self.omega
        if self.ticks < self.length:
            self.ticks += 1
            u = self.ticks / self.length
            self.omega = self.omega_from + (self.omega_to - self.omega_from) * u
            s = smootherstep(u)
            for n in MAP_NAMES:
                self.map[n] = self.map_from[n] + (self.map_to[n] - self.map_from[n]) * s
            if s >= 1.0:
                self.map = dict(self.map_to)  # the targets exactly (a + (b - a) may not be b)
            self._map_changed()
            self.hmap = self._blend_hmap(s)
            self._knob_s = s
            self._knobs_changed()
            self._hcoef_omega = None
            self._event_cache = None
        if self.steering is not None:  # the sync owns omega; the output map still ramps
            self.omega = self.steering.advance(omega, self.dt)
        c = self.cadence
        goal = self.steering.base if self.steering is not None else self.omega
        if c[1] != goal:
            k = self.dt / self.CADENCE_TAU_S
            c[0] += k * (goal - c[0])
            c[1] += k * (c[0] - c[1])
            if abs(c[1] - goal) < 1e-9 and abs(c[0] - goal) < 1e-9:
                c[0] = c[1] = goal
        if c[1] != self._hcoef_omega and self.hmap[0] > 0.0:
            # The harmonic curves follow cadence: recomputed whenever it moves.
            self.hcoef = effective(self.hmap[1], self.hmap[2], c[1])
            self._hcoef_omega = c[1]

    def hip_event_phase(self, joint: int, cycle=None) -> Optional[float]:
        """
        Return the gait phase of the output's hip event for the sync, or None (paper map).

        The harmonic map's hip curves need not peak where the gait's phase says the hip
        is at its maximum, and a skewed top moves the sync's event (the centroid of the top
        quarter) off the peak: this is that event's phase of hip ``joint`` (0 right, 1
        left) on the curve in force, read at the knobs' warped phase on ``cycle`` (the
        gait's locked cycle; None: no warp) (cached until cadence moves by 1 mHz, the map
        ramps or the cycle changes).  With the paper's map (or mostly it, in a cross-fade)
        the gait phase 0 (right) and 0.5 (left) are the hips' maxima: None.
        """
        if self.hmap[0] < 0.5:
            return None
        warps = None if cycle is None else self._warps(cycle)
        w = None if warps is None else warps[joint]
        key = (joint, round(self.cadence[1], 3), w)
        if self._event_cache is None or self._event_cache[0] != key:
            coef = effective(self.hmap[1], self.hmap[2], key[1])[joint]
            read = None if w is None else (lambda ph: knobs.warp_array(ph, *w))
            self._event_cache = (key, top_centroid(coef, read=read))
        return self._event_cache[1]

    def _knobs_now(self):
        """Return what the knobs act from now: ``(Basis, landmarks)``, or a blend's."""
        if self._knob_s >= 1.0 or self.knobs_from is self.knobs_to:
            return self.knobs_to
        return ('blend', self._factors, self._marks, self._share)

    def _knobs_changed(self) -> None:
        """Recompute the knobs' factors, landmarks and departure share in force."""
        s = self._knob_s
        kt = self.knobs_to
        ft, mt, st = self._knob_parts(kt)
        if s < 1.0 and self.knobs_from is not kt:
            ff, mf, sf = self._knob_parts(self.knobs_from)
            ft = (tuple(a + (b - a) * s for a, b in zip(ff[0], ft[0])),
                  tuple(a + (b - a) * s for a, b in zip(ff[1], ft[1])))
            mt = (knobs.circular_mix(mf[0], mt[0], s), mf[1] + (mt[1] - mf[1]) * s,
                  knobs.circular_mix(mf[2], mt[2], s), mf[3] + (mt[3] - mf[3]) * s)
            st = sf + (st - sf) * s
        self._factors, self._marks, self._share = ft, mt, st
        self._warp_cache = {}

    def _knob_parts(self, state):
        if state[0] == 'blend':  # a blend frozen where a new ramp began
            return state[1], state[2], state[3]
        basis, marks = state
        return basis.factors(self.map), marks, basis.share

    def _warps(self, cycle):
        """
        Return both legs' warps on ``cycle`` with the knobs in force (cached).

        None at the departure (no factor, offset or shift): the plain harmonic map.
        """
        hit = self._warp_cache.get(id(cycle))
        if hit is None or hit[0] is not cycle:
            warps = knobs.warps_for(cycle, self._share, self._marks)
            plain = self._factors == knobs.IDENTITY and warps[0][2] == warps[1][2] == 0.0
            hit = (cycle, None if plain else warps)
            if len(self._warp_cache) > 8:
                self._warp_cache.clear()
            self._warp_cache[id(cycle)] = hit
        return hit[1]

    def _blend_hmap(self, s: float):
        (w0, b0, f0), (w1, b1, f1) = self.hmap_from, self.hmap_to
        if s >= 1.0:
            return self.hmap_to
        n = max(len(b0[0]), len(b1[0]))
        base = []
        for r0, r1 in zip(b0, b1):
            r0 = list(r0) + [0.0] * (n - len(r0))
            r1 = list(r1) + [0.0] * (n - len(r1))
            base.append([a + (b - a) * s for a, b in zip(r0, r1)])
        return (w0 + (w1 - w0) * s, base, f0 + (f1 - f0) * s)

    def _map_changed(self) -> None:
        m = self.map
        self._gains = tuple(m[n] for n in GAIN_NAMES)
        self._offsets = (m['p1'] + m['right_hip_offset'], m['p1'] + m['left_hip_offset'],
                         m['p3'] + m['right_knee_offset'], m['p3'] + m['left_knee_offset'])

    def angles_deg(self, gen):
        """Return the joint angles (deg) of a generator's state through the map in force."""
        x1, x2, x3, x4 = gen.state
        mix = self.hmap[0]
        if mix >= 1.0:
            warps = self._warps(gen.cycle)
            if warps is None:  # at the departure: the coefficients' curves as they are
                return harmonic_angles(x1, x2, x3, x4, polar_table(gen.cycle), self.hcoef)
            return knobs.knob_angles(x1, x2, x3, x4, polar_table(gen.cycle), self.hcoef,
                                     self._factors, warps)
        m = self.map
        paper = paper_angles(x1, x2, x3, x4, m['d11'], m['d22'], m['theta'], self._gains,
                             self._offsets)
        if mix <= 0.0:
            return paper
        # Cross-fade of a switch between the maps (smootherstep weight).
        warps = self._warps(gen.cycle)
        table = polar_table(gen.cycle)
        h = harmonic_angles(x1, x2, x3, x4, table, self.hcoef) if warps is None else \
            knobs.knob_angles(x1, x2, x3, x4, table, self.hcoef, self._factors, warps)
        return tuple(p + mix * (q - p) for p, q in zip(paper, h))
