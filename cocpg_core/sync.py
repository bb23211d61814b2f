"""
Sync with the wearer: lock the generator's stride frequency and phase to a measured hip.

Pure Python, no ROS, so that it runs offline on the recordings and in tests exactly as in
the node (docs/NODE.md, "Sync with the wearer").

Estimator.  The gait event is the maximum flexion of the driving hip: the same event as
the generator's phase 0 (maximum right hip flexion), so no wearer-specific offset is needed
(the left hip's maximum is phase 0.5).  :class:`PeakDetector` finds it causally with a
Schmitt trigger on the hip angle (a maximum counts once the hip has fallen ``hysteresis``
below it, after having risen ``hysteresis`` from the last minimum) and times it by a
parabola fitted to the samples within ``hysteresis / 2`` of the top, so that noise and
quantisation on the flat top do not move it.  Each event k at time ``t_k`` gives:

- the stride period ``t_k - t_(k-1)`` and so a measured stride frequency;
- the **phase error** ``e_k = wrap(phase_gen(t_k) - phase_offset)`` in strides, in
  [-0.5, 0.5): the generator's phase (``~/phase``) at the instant the wearer's hip peaked,
  positive when the generator leads.

Adaptation law (once per event, so the sample thread does no estimation work):

- frequency: ``f_hat += frequency_gain * (1 / period - f_hat)``, clipped to
  ``[omega_min, omega_max]`` (the first period after enabling sets ``f_hat`` directly);
- phase: a phase debt ``-phase_gain * e_now`` (strides), ``e_now`` being the phase error
  carried forward to the latest sample at ``f_hat``.  It is paid as a bounded temporary
  frequency offset (:meth:`cocpg_core.reference.Reference.steer_omega`): the generator runs
  at ``f_hat + debt / tau`` (``tau`` a quarter stride), the offset capped at
  ``max_phase_correction * f_hat``, omega slewing at no more than ``max_omega_rate``; what
  it has run ahead of ``f_hat`` is taken off the debt each sample.  So omega is continuous,
  the phase is C1, and every output limit of the reference still applies.

Faults (:meth:`PhaseSync.sample`, :meth:`PhaseSync.check`): a sample that is not finite, a
value that stays bit-identical for ``timeout`` s (a frozen sensor), no valid sample for
``timeout`` s (dropout) or a stamp that goes backwards (a clock reset) put the sync in the
``free`` state: the generator keeps the last adapted frequency and runs free (no phase
correction), and the detector starts afresh.  The next gait event with good data re-locks
it through the same bounded correction, so there is no jump.
"""

from dataclasses import dataclass, fields, replace
import math
from typing import Dict, List, Optional, Tuple

from .params import ParamSpec, SPECS

# Phase error (strides) within which the sync reports ``locked``.
LOCK_TOLERANCE = 0.05
HISTORY_SECONDS = 4.0  # generator phase kept for looking up phase_gen(t_k)
STATES = ('off', 'acquiring', 'tracking', 'locked', 'free')

# The sync parameters (the node declares them as ``sync.<name>``).
SYNC_SPECS: Tuple[ParamSpec, ...] = (
    ParamSpec('timeout', 0.2, 0.01, 5.0, 's',
              'no valid measurement (or a bit-identical one) for this long is a dropout '
              '(or a frozen sensor): run free at the last adapted frequency'),
    ParamSpec('frequency_gain', 1.0, 0.0, 1.0, '1',
              'share of the stride-frequency error removed at each gait event'),
    ParamSpec('phase_gain', 1.0, 0.0, 1.0, '1',
              'share of the phase error removed after each gait event'),
    ParamSpec('omega_min', 0.3, SPECS['omega'].low, SPECS['omega'].high, 'Hz',
              'lowest stride frequency the sync may set'),
    ParamSpec('omega_max', 2.0, SPECS['omega'].low, SPECS['omega'].high, 'Hz',
              'highest stride frequency the sync may set'),
    ParamSpec('max_omega_rate', 2.0, 0.01, 20.0, 'Hz/s',
              'largest rate of change of the stride frequency under sync'),
    ParamSpec('max_phase_correction', 0.4, 0.0, 0.5, '1',
              'largest temporary frequency offset for phase correction, as a share of the '
              'adapted frequency'),
    ParamSpec('phase_offset', 0.0, -0.5, 0.5, 'strides',
              "generator phase wanted at the wearer's maximum hip flexion (> 0: lead)"),
    ParamSpec('hysteresis', 4.0, 0.5, 30.0, 'deg',
              'hip swing below its maximum (and above its minimum) that confirms a gait '
              'event; larger than the noise, smaller than half the hip range'),
)
SYNC_SPEC = {s.name: s for s in SYNC_SPECS}


def wrap(x: float) -> float:
    """Return ``x`` (strides) wrapped to [-0.5, 0.5)."""
    return (x + 0.5) % 1.0 - 0.5


@dataclass(frozen=True)
class SyncConfig:
    """The sync's parameters (``SYNC_SPECS``), validated on construction."""

    timeout: float = SYNC_SPEC['timeout'].default
    frequency_gain: float = SYNC_SPEC['frequency_gain'].default
    phase_gain: float = SYNC_SPEC['phase_gain'].default
    omega_min: float = SYNC_SPEC['omega_min'].default
    omega_max: float = SYNC_SPEC['omega_max'].default
    max_omega_rate: float = SYNC_SPEC['max_omega_rate'].default
    max_phase_correction: float = SYNC_SPEC['max_phase_correction'].default
    phase_offset: float = SYNC_SPEC['phase_offset'].default
    hysteresis: float = SYNC_SPEC['hysteresis'].default

    def __post_init__(self):
        for f in fields(self):
            spec = SYNC_SPEC[f.name]
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and spec.low <= v <= spec.high):
                raise ValueError(f'sync.{f.name} = {v!r} is invalid: allowed [{spec.low:g}, '
                                 f'{spec.high:g}] {spec.unit} ({spec.description})')
            object.__setattr__(self, f.name, float(v))
        if not self.omega_min < self.omega_max:
            raise ValueError(f'sync.omega_min ({self.omega_min:g} Hz) must be below '
                             f'sync.omega_max ({self.omega_max:g} Hz)')

    def replace(self, **changes) -> 'SyncConfig':
        """Return a validated copy with ``changes`` applied."""
        return replace(self, **changes)


class PhaseHistory:
    """
    The generator's phase per published sample, in a ring: written by the sample thread.

    ``record`` is a few list stores (cheap enough for every sample at 1 kHz); ``at`` and
    ``latest`` read it.  The caller serialises writers and readers (the node's lock).
    """

    def __init__(self, rate_hz: float, seconds: float = HISTORY_SECONDS):
        self.rate_hz = float(rate_hz)
        self.n = max(int(rate_hz * seconds), 2)
        self.stamps = [0.0] * self.n
        self.phases = [0.0] * self.n
        self.count = 0
        self.omega = 0.0

    def record(self, stamp: float, phase: float, omega: float) -> None:
        """Store the sample stamped ``stamp`` (s) with gait phase ``phase``, omega (Hz)."""
        i = self.count % self.n
        self.stamps[i] = stamp
        self.phases[i] = phase
        self.omega = omega
        self.count += 1

    def latest(self) -> Optional[Tuple[float, float, float]]:
        """Return ``(stamp, phase, omega)`` of the last sample, or None."""
        if not self.count:
            return None
        i = (self.count - 1) % self.n
        return self.stamps[i], self.phases[i], self.omega

    def at(self, t: float) -> Optional[float]:
        """Return the phase of the sample nearest ``t`` (s), or None if not held."""
        if not self.count:
            return None
        last = (self.count - 1) % self.n
        k = int(round((self.stamps[last] - t) * self.rate_hz))
        if k < 0 or k >= min(self.count, self.n):
            return None
        i = (last - k) % self.n
        if abs(self.stamps[i] - t) > 1.5 / self.rate_hz:  # not on one grid (a re-anchor)
            return None
        return self.phases[i]


class PeakDetector:
    """Causal detection of the maxima of a hip angle (rad), timed by a parabola fit."""

    def __init__(self, hysteresis_rad: float, fit_seconds: float = 1.0):
        self.h = float(hysteresis_rad)
        self.fit_seconds = fit_seconds
        self.reset()

    def reset(self) -> None:
        """Forget everything: the next maximum needs a full rise again."""
        self._rising = False
        self._ext = math.inf  # the running minimum (falling) or maximum (rising)
        self._top: List[Tuple[float, float]] = []  # samples near the running maximum

    def feed(self, t: float, v: float) -> Optional[float]:
        """Take one sample; return the time (s) of a maximum it confirms, else None."""
        if not self._rising:
            if v < self._ext:
                self._ext = v
            elif v > self._ext + self.h:
                self._rising, self._ext, self._top = True, v, [(t, v)]
            return None
        if v > self._ext:
            self._ext = v
            lo = v - 0.5 * self.h
            top = self._top
            if top and (top[0][1] < lo or t - top[0][0] > self.fit_seconds):
                self._top = [s for s in top if s[1] >= lo and t - s[0] <= self.fit_seconds]
        if v >= self._ext - 0.5 * self.h:
            self._top.append((t, v))
            return None
        if v < self._ext - self.h:
            t_peak = self._fit()
            self._rising, self._ext, self._top = False, v, []
            return t_peak
        return None

    def _fit(self) -> float:
        top = self._top
        i_max = max(range(len(top)), key=lambda i: top[i][1])
        tc = top[i_max][0]
        if len(top) < 5:
            return tc
        # Least-squares parabola v = a u^2 + b u + c, u = t - tc, by the normal equations.
        s = [0.0] * 5
        r = [0.0] * 3
        for t, v in top:
            u = t - tc
            p = 1.0
            for j in range(5):
                s[j] += p
                if j < 3:
                    r[j] += p * v
                p *= u
        m = [[s[4], s[3], s[2]], [s[3], s[2], s[1]], [s[2], s[1], s[0]]]
        det = _det3(m)
        if det == 0.0:
            return tc
        a = _det3([[r[2], m[0][1], m[0][2]], [r[1], m[1][1], m[1][2]],
                   [r[0], m[2][1], m[2][2]]]) / det
        b = _det3([[m[0][0], r[2], m[0][2]], [m[1][0], r[1], m[1][2]],
                   [m[2][0], r[0], m[2][2]]]) / det
        if not a < 0.0:
            return tc
        u = -b / (2.0 * a)
        return tc + min(max(u, top[0][0] - tc), top[-1][0] - tc)


def _det3(m) -> float:
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))


@dataclass(frozen=True)
class Steer:
    """What the sync asks of the reference: run at ``base`` Hz and add ``debt`` strides."""

    base: float
    debt: float


@dataclass(frozen=True)
class SyncEvent:
    """One gait event: its time (s), phase error (strides), measured and adapted freq (Hz)."""

    time: float
    phase_error: float
    measured_frequency: Optional[float]
    frequency_estimate: Optional[float]


class PhaseSync:
    """
    Estimator and adaptation law: hip samples in, :class:`Steer` commands out.

    ``sample`` takes each measurement (stamp and receive time in s on the generator's
    clock; value in rad) with the generator's :class:`PhaseHistory`; ``check`` (called
    periodically) detects a dropout.  Both return a :class:`Steer` when the reference must
    change course, else None.  ``state`` is one of ``STATES``; ``reason`` says why it is
    ``free``.
    """

    def __init__(self, config: SyncConfig, lock_tolerance: float = LOCK_TOLERANCE):
        self.config = config
        self.lock_tolerance = lock_tolerance
        self.event_phase = 0.0  # generator phase of the driving joint's maximum (left: 0.5)
        self.detector = PeakDetector(math.radians(config.hysteresis))
        self.f_hat: Optional[float] = None
        self.state = 'off'
        self.reason = ''
        self.phase_error: Optional[float] = None
        self.last_event: Optional[SyncEvent] = None
        self.counters: Dict[str, int] = dict.fromkeys(
            ('events', 'invalid_samples', 'dropouts', 'frozen', 'clock_resets',
             'stamp_mismatches', 'rejected_events'), 0)
        self._prev_event: Optional[float] = None
        self._last_stamp: Optional[float] = None
        self._last_good_rx: Optional[float] = None
        self._last_value: Optional[float] = None
        self._same_since: Optional[float] = None

    # -- configuration -------------------------------------------------------------------

    def reconfigure(self, config: SyncConfig) -> None:
        """Take new parameters; a new hysteresis restarts the detector."""
        if config.hysteresis != self.config.hysteresis:
            self.detector = PeakDetector(math.radians(config.hysteresis))
            self._prev_event = None
        self.config = config
        if self.f_hat is not None:
            self.f_hat = min(max(self.f_hat, config.omega_min), config.omega_max)

    def start(self) -> None:
        """Begin (or begin again) to acquire: forget the events, keep ``f_hat``."""
        self._restart_detection()
        self.state, self.reason = 'acquiring', ''
        self._last_stamp = self._last_good_rx = None

    def stop(self) -> None:
        """Stop: the node hands omega back to its parameter."""
        self.state, self.reason = 'off', ''

    def _restart_detection(self) -> None:
        self.detector.reset()
        self._prev_event = None
        self._last_value = self._same_since = None

    def _fault(self, why: str, base: Optional[float]) -> Optional[Steer]:
        """Go free: keep the last adapted frequency, drop any phase correction."""
        self._restart_detection()
        was_free = self.state == 'free'
        self.state, self.reason = 'free', why
        if was_free:
            return None
        return Steer(self._base(base), 0.0)

    def _base(self, omega_now: Optional[float]) -> float:
        c = self.config
        f = self.f_hat if self.f_hat is not None else (omega_now or c.omega_min)
        return min(max(f, c.omega_min), c.omega_max)

    # -- measurements --------------------------------------------------------------------

    def check(self, now: float, omega_now: Optional[float] = None) -> Optional[Steer]:
        """Detect a dropout at receive time ``now`` (s): no valid sample for ``timeout``."""
        if self.state in ('off', 'free') or self._last_good_rx is None:
            if self.state == 'acquiring' and self._last_good_rx is None:
                self._last_good_rx = now  # waiting for the first sample counts from here
            return None
        if now - self._last_good_rx > self.config.timeout:
            self.counters['dropouts'] += 1
            return self._fault(f'no valid measurement for {now - self._last_good_rx:.2f} s '
                               f'(sync.timeout {self.config.timeout:g} s)', omega_now)
        return None

    def sample(self, stamp: float, value: float, now: float,
               history: PhaseHistory) -> Optional[Steer]:
        """Take one measurement of the driving hip: ``stamp`` (s), ``value`` (rad)."""
        latest = history.latest()
        steer, t_k = self.measure(stamp, value, now, latest[2] if latest else None)
        if t_k is not None:
            steer = self.event(t_k, history) or steer
        return steer

    def measure(self, stamp: float, value: float, now: float,
                omega_now: Optional[float] = None) -> Tuple[Optional[Steer], Optional[float]]:
        """
        Check one measurement and feed the detector; return ``(steer, event time)``.

        The part of :meth:`sample` that needs no generator history (so the node runs it
        without holding the lock the sample thread takes); an event time, if any, then goes
        to :meth:`event`.
        """
        if self.state == 'off':
            return None, None
        c = self.config
        if not (math.isfinite(value) and math.isfinite(stamp)):
            self.counters['invalid_samples'] += 1
            if self._last_good_rx is not None and now - self._last_good_rx > c.timeout:
                return self._fault(f'measurements not finite for more than {c.timeout:g} s',
                                   omega_now), None
            return None, None
        last = self._last_stamp
        self._last_stamp = stamp
        if last is not None and stamp < last - 1e-6:
            self.counters['clock_resets'] += 1
            steer = self._fault(f'measurement clock jumped back by {last - stamp:.3f} s',
                                omega_now)
            self._last_good_rx = now
            return steer, None
        if value == self._last_value:
            if stamp - self._same_since >= c.timeout:
                if self.state != 'free' or not self.reason.startswith('sensor frozen'):
                    self.counters['frozen'] += 1
                    steer = self._fault(f'sensor frozen at {value:.4f} rad for '
                                        f'{stamp - self._same_since:.2f} s', omega_now)
                    self._last_value, self._same_since = value, stamp - c.timeout
                    return steer, None
                return None, None
        else:
            self._last_value, self._same_since = value, stamp
        steer = None
        if self._last_good_rx is not None and now - self._last_good_rx > c.timeout:
            # Data again after a gap the periodic check may not have seen yet.
            if self.state != 'free':
                self.counters['dropouts'] += 1
            steer = self._fault(f'measurement gap of {now - self._last_good_rx:.2f} s',
                                omega_now)
        self._last_good_rx = now
        return steer, self.detector.feed(stamp, value)

    def event(self, t_k: float, history: PhaseHistory) -> Optional[Steer]:
        """Handle a gait event at ``t_k`` (s): adapt the frequency, measure the phase."""
        c = self.config
        f_meas = None
        if self._prev_event is not None:
            period = t_k - self._prev_event
            if period < 1.0 / c.omega_max:
                self.counters['rejected_events'] += 1  # a spike or a double peak
                return None
            if period <= 1.0 / c.omega_min:
                f_meas = 1.0 / period
                self.f_hat = f_meas if self.f_hat is None else (
                    self.f_hat + c.frequency_gain * (f_meas - self.f_hat))
                self.f_hat = min(max(self.f_hat, c.omega_min), c.omega_max)
        self._prev_event = t_k
        self.counters['events'] += 1
        phase_k = history.at(t_k)
        latest = history.latest()
        if phase_k is None or latest is None:
            self.counters['stamp_mismatches'] += 1
            self.state, self.reason = 'free', (
                'measurement stamps do not match the generator clock (event at '
                f'{t_k:.3f} s, generator at {latest[0] if latest else float("nan"):.3f} s)')
            return None
        e_k = wrap(phase_k - self.event_phase - c.phase_offset)
        self.phase_error = e_k
        self.last_event = SyncEvent(t_k, e_k, f_meas, self.f_hat)
        stamp_now, phase_now, omega_now = latest
        base = self._base(omega_now)
        e_now = wrap(phase_now - self.event_phase - c.phase_offset - base * (stamp_now - t_k))
        locked = abs(e_k) <= self.lock_tolerance and self.f_hat is not None
        self.state, self.reason = ('locked' if locked else 'tracking'), ''
        return Steer(base, -c.phase_gain * e_now)
