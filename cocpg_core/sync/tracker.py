"""The estimator and its adaptation law: hip samples in, :class:`~.steer.Steer` out."""

from collections import deque
import math
from typing import Deque, Dict, List, Optional, Tuple

from .activity import GaitActivity
from .config import LEAD_S, LOCK_TOLERANCE, STARTUP_S, SyncConfig, wrap
from .events import HipEvents
from .history import PhaseHistory
from .steer import merge, Steer, SyncEvent

TRACKER_GAIN = 0.5       # share of each event's phase innovation taken by the tracker
OFFSET_GAIN = 0.2        # share of each stride's new place of an event in its learned phase
PERIOD_STRIDES = 1.0     # strides of period measurements whose median gives the cadence
MEDIAN_BAND = 0.1       # the tracker's frequency stays within this of the median period
PERIOD_OUTLIER = 0.3     # relative distance from the cadence beyond which a period is odd
# A persistent innovation raises the tracker's beta (frequency_gain): by BOOST_GAIN per unit
# of its z^2 beyond BOOST_FROM (at most BOOST_MAX units: 3 times), z the innovations' mean
# over about BOOST_STRIDES strides against its standard error.  A speed ramp pushes the
# innovations one way for many strides; one odd stride (stride-to-stride jitter) only for
# its own length, then back: over three strides its mean stays small (over one stride,
# every jittered stride would raise beta).
BOOST_FROM = 2.0
BOOST_MAX = 8.0
BOOST_GAIN = 0.25
BOOST_STRIDES = 3.0
REJECTS_TO_RESTART = 4   # outlier events in a row after which the tracker starts afresh
START_LEAD_S = 0.4       # s: a start's first swing began at most this before it is seen


class PhaseSync:
    """
    Estimator and adaptation law: hip samples in, :class:`Steer` commands out.

    ``sample`` takes each measurement (stamp and receive time in s on the generator's
    clock; values in rad: the driving hip and, if given, the other) with the generator's
    :class:`PhaseHistory`; ``check`` (called periodically) detects a dropout.  Both return a
    :class:`Steer` when the reference must change course, else None.  ``state`` is one of
    ``STATES``; ``reason`` says why it is ``free``.  ``f_hat`` is the cadence estimate (Hz),
    :meth:`wearer_phase` the phase estimate of the wearer at any time.
    """

    def __init__(self, config: SyncConfig, lock_tolerance: float = LOCK_TOLERANCE):
        self.config = config
        self.lock_tolerance = lock_tolerance
        self.event_phase = 0.0  # generator phase of the driving joint's maximum (left: 0.5)
        # Where the output's own hip event lies after event_phase (strides): set by the
        # caller from Reference.hip_event_phase (the harmonic map's skewed top), 0 for the
        # paper's map.  The wearer's hip event is matched to the output's.
        self.map_offset = 0.0
        self.detectors = (HipEvents(math.radians(config.hysteresis)),
                          HipEvents(math.radians(config.hysteresis)))
        self.f_hat: Optional[float] = None
        self.state = 'off'
        self.reason = ''
        self.phase_error: Optional[float] = None
        self.last_event: Optional[SyncEvent] = None
        self.counters: Dict[str, int] = dict.fromkeys(
            ('events', 'invalid_samples', 'dropouts', 'frozen', 'clock_resets',
             'stamp_mismatches', 'rejected_events', 'rephases'), 0)
        self._last_stamp: Optional[float] = None
        self._last_good_rx: Optional[float] = None
        self._last_value: Optional[float] = None
        self._same_since: Optional[float] = None
        self._got_sample = False
        # The wearer's activity: events steer only while the wearer starts or walks.
        self.activity = GaitActivity(config.start_band, config.rest_range)
        self.lost_reason = ''  # why the reference rests after a loss of measurement
        self._walk_from = -math.inf  # s: events before this are of the stand before a start
        self._start_acq = False  # this acquisition began with a start from rest
        self._reset_estimates()

    # -- configuration -------------------------------------------------------------------

    def reconfigure(self, config: SyncConfig) -> None:
        """Take new parameters; a new hysteresis or both_hips restarts the detectors."""
        if (config.hysteresis, config.both_hips) != (self.config.hysteresis,
                                                     self.config.both_hips):
            self.detectors = (HipEvents(math.radians(config.hysteresis)),
                              HipEvents(math.radians(config.hysteresis)))
            self._reset_estimates()
        self.config = config
        self.activity.start_band = math.radians(config.start_band)
        self.activity.rest_range = math.radians(config.rest_range)
        if self.f_hat is not None:
            self.f_hat = min(max(self.f_hat, config.omega_min), config.omega_max)

    def start(self) -> None:
        """Begin (or begin again) to acquire: forget the events, keep ``f_hat``."""
        self._offsets = {}  # the driving hip may have changed: learn the stride afresh
        self._restart_detection()
        self.state, self.reason = 'acquiring', ''
        self._last_stamp = self._last_good_rx = None
        self._got_sample = False
        self.last_event, self.phase_error = None, None  # (of an earlier enable)
        self.activity.reset()
        self.lost_reason = ''
        self._walk_from = -math.inf
        self._start_acq = False

    def stop(self) -> None:
        """Stop: the node hands omega back to its parameter."""
        self.state, self.reason = 'off', ''

    def _reset_estimates(self) -> None:
        """Forget the event history and the wearer's phase (the offsets learned stay)."""
        self._offsets: Dict[Tuple[int, str], Tuple[float, int]] = getattr(self, '_offsets', {})
        self._last_of: Dict[Tuple[int, str], float] = {}
        self._pending: List[Tuple[float, Tuple[int, str]]] = []
        self._periods: Deque[Tuple[float, float]] = deque(maxlen=32)
        self.f_med: Optional[float] = None
        self._odd: Deque[float] = deque(maxlen=3)
        self._anchor_t: Optional[float] = None
        self._phi: Optional[float] = None   # tracker: the wearer's phase at _phi_t
        self._phi_t = 0.0
        self._rejects = 0
        self._last_offset = self.config.max_phase_correction  # of the last Steer sent
        self._r_mean = 0.0  # the tracker's innovations: mean and mean square (strides)
        self._r_var = 1e-4
        self.boost = 1.0  # the factor on beta at the last event (BOOST_*)
        self._new_acquisition()

    def _new_acquisition(self) -> None:
        """Acquire again: full-gain tracking, the acquisition's corrections, its re-phases."""
        self._acquired = False
        self._locked = False
        self._rephased = False  # a re-phase in this acquisition
        self._rephased_on_guess = False  # ... made before any period was measured
        self._anchored = False  # a hip maximum seen in this acquisition
        self._locked_once = False  # locked in this acquisition

    def _restart_detection(self) -> None:
        for d in self.detectors:
            d.reset()
        self._reset_estimates()
        self._last_value = self._same_since = None

    def _fault(self, why: str, base: Optional[float], hard: bool = False) -> Optional[Steer]:
        """
        Go free: keep the last cadence estimate, drop any phase correction.

        A gap in the data (``hard`` False: dropout, NaN, a frozen value) keeps the hips'
        ranges, the cadence and the learned places of the events, so that the next
        half-cycle gives events again; a clock reset (``hard``) forgets everything.
        """
        if hard:
            self._restart_detection()
        else:
            for d in self.detectors:
                d.interrupt()
            # The tracker runs on at the cadence through the gap; if the wearer has changed
            # meanwhile, its first events are outliers and restart it.
            self._last_of, self._pending, self._anchor_t = {}, [], None
            self._last_value = self._same_since = None
        was_free = self.state == 'free'
        self.state, self.reason = 'free', why
        if was_free:
            return None
        return Steer(self._base(base), 0.0, self.config.max_phase_correction)

    def _base(self, omega_now: Optional[float]) -> float:
        c = self.config
        f = self.f_hat if self.f_hat is not None else (omega_now or c.omega_min)
        return min(max(f, c.omega_min), c.omega_max)

    def wearer_phase(self, t: float) -> Optional[float]:
        """Return the phase estimate of the wearer at ``t`` (s), in [0, 1), or None."""
        if self._phi is None or self.f_hat is None:
            return None
        return (self._phi + self.f_hat * (t - self._phi_t)) % 1.0

    # -- measurements --------------------------------------------------------------------

    @property
    def report(self) -> str:
        """Return the state ``~/sync`` reports: the tracker's while the wearer walks."""
        if self.state in ('off', 'free') or self.activity.walking:
            return self.state
        return self.activity.state

    def gate(self) -> Tuple[bool, Optional[float], Optional[Tuple[float, ...]]]:
        """
        Return what the reference's gait gate needs: ``(walking, swing rad, rest pose)``.

        The rest pose (deg, in joint order: right hip, left hip, right knee, left knee; a
        knee not measured None) is None with ``rest_pose: standing`` or before one is known.
        """
        act = self.activity
        # After a start from rest the swing grows once the gait runs near the wearer's phase
        # (re-phased, or within rephase_above), so that it blends in where the wearer is.
        near = self._locked_once or self._rephased or (
            self.phase_error is not None and abs(self.phase_error) <= self.config.rephase_above)
        walking = act.walking and self.state != 'off' and (near or not self._start_acq)
        pose = (act.rest_pose_deg(left=self.event_phase >= 0.25)
                if self.config.rest_pose == 'measured' else None)
        return walking, act.swing(), pose

    def check_free_run(self, now: float) -> None:
        """After ``free_run_s`` without a valid measurement while walking: rest (WARN)."""
        rx = self._last_good_rx
        if self.state == 'off' or rx is None or now - rx <= self.config.free_run_s:
            return
        if self.activity.lost(now) is not None:
            self.activity.state = 'standing'
            self.lost_reason = (f'no valid measurement for {now - rx:.2f} s while walking '
                                f'(sync.free_run_s {self.config.free_run_s:g} s): the '
                                'reference rests until the wearer walks again')

    def _activity(self, stamp: float, value: float, other: Optional[float], knees) -> None:
        """Feed the activity; a start begins a new acquisition (the events seen kept)."""
        h1 = other if other is not None and math.isfinite(other) else 0.0
        if self.activity.feed(stamp, value, h1, knees) != 'starting':
            return
        self.lost_reason = ''
        self._walk_from = stamp - START_LEAD_S
        if not self.activity.from_rest:
            return  # walking on (after enabling, or a loss): the tracker goes on as it was
        self._offsets = {}  # as on enabling: the first strides of a walk are its own
        self._reset_estimates()
        # The first steps of a walk from rest are short and growing: no period is guessed
        # from them (the cadence of the last walk, or omega, until one is measured).
        self._start_acq = True
        if self.state != 'off':
            self.state, self.reason = 'acquiring', ''

    def check(self, now: float, omega_now: Optional[float] = None) -> Optional[Steer]:
        """Detect a dropout at receive time ``now`` (s): no valid sample for ``timeout``."""
        self.check_free_run(now)
        if self.state in ('off', 'free') or self._last_good_rx is None:
            if self.state == 'acquiring' and self._last_good_rx is None:
                self._last_good_rx = now  # waiting for the first sample counts from here
            return None
        # Before the first sample the subscription may still be being matched (discovery).
        limit = self.config.timeout if self._got_sample else max(self.config.timeout,
                                                                 STARTUP_S)
        if now - self._last_good_rx > limit:
            self.counters['dropouts'] += 1
            return self._fault(f'no valid measurement for {now - self._last_good_rx:.2f} s '
                               f'(sync.timeout {self.config.timeout:g} s)', omega_now)
        return None

    def sample(self, stamp: float, value: float, now: float, history: PhaseHistory,
               other: Optional[float] = None, knees=None) -> Optional[Steer]:
        """Take one measurement: ``stamp`` (s), driving hip ``value`` and ``other`` (rad)."""
        latest = history.latest()
        steer, events = self.measure(stamp, value, now, latest[2] if latest else None, other,
                                     knees)
        for ev in events:
            steer = merge(steer, self.event(ev, history))
        return steer

    def measure(self, stamp: float, value: float, now: float,
                omega_now: Optional[float] = None, other: Optional[float] = None,
                knees: Optional[Tuple[float, float]] = None
                ) -> Tuple[Optional[Steer], List[Tuple[float, Tuple[int, str]]]]:
        """
        Check one measurement and feed the detectors; return ``(steer, events)``.

        The part of :meth:`sample` that needs no generator history (so the node runs it
        without holding the lock the sample thread takes); the events, ``(time, (hip,
        kind))`` with hip 0 the driving one, then go to :meth:`event`.
        """
        if self.state == 'off':
            return None, []
        c = self.config
        if not (math.isfinite(value) and math.isfinite(stamp)):
            self.check_free_run(now)
            self.counters['invalid_samples'] += 1
            if self._last_good_rx is not None and now - self._last_good_rx > c.timeout:
                return self._fault(f'measurements not finite for more than {c.timeout:g} s',
                                   omega_now), []
            return None, []
        last = self._last_stamp
        self._last_stamp = stamp
        if last is not None and stamp < last - 1e-6:
            self.counters['clock_resets'] += 1
            steer = self._fault(f'measurement clock jumped back by {last - stamp:.3f} s',
                                omega_now, hard=True)
            self._last_good_rx = now
            return steer, []
        if value == self._last_value:
            if stamp - self._same_since >= c.timeout:
                if self.state != 'free' or not self.reason.startswith('sensor frozen'):
                    self.counters['frozen'] += 1
                    steer = self._fault(f'sensor frozen at {value:.4f} rad for '
                                        f'{stamp - self._same_since:.2f} s', omega_now)
                    self._last_value, self._same_since = value, stamp - c.timeout
                    return steer, []
                self.check_free_run(now)
                return None, []
        else:
            self._last_value, self._same_since = value, stamp
        steer = None
        if (self._got_sample and self._last_good_rx is not None
                and now - self._last_good_rx > c.timeout):
            # Data again after a gap the periodic check may not have seen yet (before the
            # first sample, the wait is the start-up's: check() allows STARTUP_S for it).
            if self.state != 'free':
                self.counters['dropouts'] += 1
            steer = self._fault(f'measurement gap of {now - self._last_good_rx:.2f} s',
                                omega_now)
        elif last is not None and stamp - last > c.timeout:
            # A gap in the stamps that arrived without one in their arrival (a backlog taken
            # at once, a burst lost on the way): the events must not join across it.
            if self.state != 'free':
                self.counters['dropouts'] += 1
            steer = self._fault(f'measurement stamps jump forward by {stamp - last:.2f} s',
                                omega_now)
        self._last_good_rx = now
        self._got_sample = True
        self._activity(stamp, value, other, knees)
        events = [(t, (0, k)) for t, k in self.detectors[0].feed(stamp, value)]
        if c.both_hips and other is not None and math.isfinite(other):
            events += [(t, (1, k)) for t, k in self.detectors[1].feed(stamp, other)]
        if self.activity.state not in ('starting', 'walking'):
            events = []  # the wearer rests: sway and weight shifts steer nothing
        elif events and events[0][0] < self._walk_from:
            # (An extreme is known late: one of the stand before the start is no event.)
            events = [e for e in events if e[0] >= self._walk_from]
        return steer, events

    # -- estimation ----------------------------------------------------------------------

    def _anchor_phase(self, key: Tuple[int, str]) -> Optional[float]:
        """Return the wearer's phase of an event kind: fixed for the anchor, else learned."""
        if key == (0, 'top'):
            return self.event_phase
        got = self._offsets.get(key)
        if got is not None:
            return got[0]
        if key == (1, 'top'):  # the other hip's maximum: half a stride on, to begin with
            return (self.event_phase + 0.5) % 1.0
        return None

    def _learn(self, t: float, key: Tuple[int, str]) -> None:
        """Place the events since the last anchor between it and this one (``t``)."""
        if key != (0, 'top'):
            self._pending.append((t, key))
            return
        t0, self._anchor_t = self._anchor_t, t
        # Events after this anchor's time wait for the next: an extreme is reported only at
        # the next midline crossing, after the flank crossing that follows it.
        pending = self._pending
        self._pending = [(te, k) for te, k in pending if te > t]
        if t0 is None or self.f_hat is None or not 0.6 < (t - t0) * self.f_hat < 1.5:
            return
        for te, k in pending:
            if not t0 < te < t:
                continue
            x = (self.event_phase + (te - t0) / (t - t0)) % 1.0
            got = self._offsets.get(k)
            if got is None:
                self._offsets[k] = (x, 1)
            else:
                d = wrap(x - got[0])
                if got[1] >= 3 and abs(d) > self.config.event_gate:
                    continue  # an odd stride: keep what was learned
                self._offsets[k] = ((got[0] + OFFSET_GAIN * d) % 1.0, got[1] + 1)

    def _period(self, t: float, key: Tuple[int, str]) -> Optional[float]:
        """
        Take the stride period since the same event of the last stride; update ``f_med``.

        Before any period is known, twice the time since the other hip's maximum is a first
        guess.
        """
        c = self.config
        prev = self._last_of.get(key)
        self._last_of[key] = t
        period = None
        if prev is not None:
            period = t - prev
        elif not self._periods and key[1] == 'top' and not self._start_acq:
            other = self._last_of.get((1 - key[0], key[1]))
            if other is not None and 0.5 / c.omega_max < t - other < 0.5 / c.omega_min:
                period = 2.0 * (t - other)  # a first guess: asymmetric legs bias it
        if period is None or not 1.0 / c.omega_max <= period <= 1.0 / c.omega_min:
            return None
        f_meas = 1.0 / period
        if self.f_med is not None and abs(f_meas / self.f_med - 1.0) > PERIOD_OUTLIER:
            self._odd.append(f_meas)
            if len(self._odd) < 3 or max(self._odd) > 1.2 * min(self._odd):
                return None  # an outlier, unless three in a row agree (a new speed)
            self._periods.clear()
            self.f_hat = None
            if not self._acquired:
                # A re-phase made on the cadence now dropped was made on a guess too.
                self._rephased_on_guess = self._rephased_on_guess or self._rephased
        self._odd.clear()
        self._periods.append((t, period))
        span = PERIOD_STRIDES / (self.f_med or f_meas)
        recent = sorted(p for tp, p in self._periods if tp >= t - span)
        n = len(recent)
        self.f_med = 2.0 / (recent[(n - 1) // 2] + recent[n // 2])
        if self.f_hat is None or not self._acquired:
            self.f_hat = self.f_med  # until the first lock: the median itself
        self._clamp()
        return f_meas

    def _clamp(self) -> None:
        """Keep the tracker's frequency near the median period (the robust cadence)."""
        c = self.config
        f = self.f_hat
        if self.f_med is not None:
            f = min(max(f, (1.0 - MEDIAN_BAND) * self.f_med), (1.0 + MEDIAN_BAND) * self.f_med)
        self.f_hat = min(max(f, c.omega_min), c.omega_max)
        for d in self.detectors:
            d.set_cadence(self.f_hat)
        self.activity.set_cadence(self.f_hat)

    def event(self, ev: Tuple[float, Tuple[int, str]], history: PhaseHistory
              ) -> Optional[Steer]:
        """Handle a gait event ``(time s, (hip, kind))``: cadence, wearer phase, steering."""
        c = self.config
        t_k, key = ev
        prev = self._last_of.get(key)
        if prev is not None and t_k - prev < 1.0 / c.omega_max:
            self.counters['rejected_events'] += 1  # a spike or a double event
            return None
        f_before = self.f_hat
        f_meas = self._period(t_k, key)
        self._learn(t_k, key)
        self.counters['events'] += 1
        phi_m = self._anchor_phase(key)
        if phi_m is None:
            # Its place in the stride not learned yet: no phase measurement; but the cadence
            # estimate its period moved is the generator's base from now (the debt kept).
            if f_before is not None and self.f_hat is not None and self.f_hat != f_before \
                    and self.state in ('acquiring', 'tracking', 'locked'):
                return Steer(self._base(None), None, self._last_offset)
            return None
        if self.f_hat is None:  # no period yet: start from the generator's omega
            latest = history.latest()
            if latest is None:
                return None
            self.f_hat = self._base(latest[2])
        if not self._track(t_k, key, phi_m):
            return None
        latest = history.latest()
        phase_k = self._generator_phase(t_k, history, latest)
        if phase_k is None or latest is None:
            return self._stamp_mismatch(t_k, latest)
        e_k = wrap(phase_k - self._phi - c.phase_offset - self.map_offset)
        self.phase_error = e_k
        if key == (0, 'top') or self.last_event is None:
            self.last_event = SyncEvent(t_k, e_k, f_meas, self.f_hat)
        stamp_now, phase_now, omega_now = latest
        base = self._base(omega_now)
        e_now = wrap(phase_now - self.wearer_phase(stamp_now) - c.phase_offset
                     - self.map_offset)
        self._update_lock(e_k)
        steer = self._correction(base, e_now)
        self._last_offset = steer.max_offset
        if steer.shift:
            # The caller cross-fades the gait by as much (Reference.rephase): the phases held
            # move with it, so that later events compare with the phase now run on.
            history.shift(steer.shift)
        return steer

    def _track(self, t_k: float, key: Tuple[int, str], phi_m: float) -> bool:
        """
        Track the wearer's phase: predict to the event, reject an outlier, move part way.

        Return False when the event is rejected as an outlier.
        """
        c = self.config
        pred = self.wearer_phase(t_k)
        if pred is None or self._rejects >= REJECTS_TO_RESTART:
            if pred is not None:  # the wearer is elsewhere than tracked: acquire afresh
                self._new_acquisition()
            self._phi, self._rejects = phi_m, 0
        else:
            r = wrap(phi_m - pred)
            if abs(r) > c.event_gate and self._acquired:
                self._rejects += 1
                self.counters['rejected_events'] += 1
                return False
            self._rejects = 0
            gain = TRACKER_GAIN if self._acquired else 1.0
            self._phi = pred + gain * r
            self._track_frequency(r)
        self._phi_t = t_k
        if key[1] == 'top':
            self._anchored = True
        return True

    def _track_frequency(self, r: float) -> None:
        """
        Move the cadence estimate by the innovation ``r`` (strides): the tracker's beta.

        A second-order tracker (an alpha-beta filter), so that it follows a change of speed:
        ``frequency_gain`` is beta per event for events 1/n stride apart, with n 8 (both
        hips) or 4; so each of the 16 events a stride moves the frequency as much as one of
        8 events would.  A persistent innovation (a ramp of speed, not stride-to-stride
        noise) raises beta: its mean over BOOST_STRIDES strides (of 2n events) against its
        standard error.
        """
        c = self.config
        n = 8.0 if c.both_hips else 4.0
        w = 1.0 / (BOOST_STRIDES * 2.0 * n)
        self._r_mean += w * (r - self._r_mean)
        self._r_var += 0.5 * w * (r * r - self._r_var)
        z2 = self._r_mean ** 2 / (self._r_var * w / (2.0 - w) + 1e-12)
        boost = 1.0 + min(max(z2 - BOOST_FROM, 0.0), BOOST_MAX) * BOOST_GAIN
        self.boost = boost
        self.f_hat *= 1.0 + c.frequency_gain * boost * n * r
        self._clamp()

    @staticmethod
    def _generator_phase(t_k: float, history: PhaseHistory,
                         latest: Optional[Tuple[float, float, float]]) -> Optional[float]:
        """Return the generator's phase at the event's time ``t_k`` (s), or None."""
        phase_k = history.at(t_k)
        if phase_k is None and latest is not None and 0.0 <= t_k - latest[0] < LEAD_S:
            # An event newer than the generator's last sample (its thread runs late): the
            # generator's phase then, at its omega.
            phase_k = (latest[1] + latest[2] * (t_k - latest[0])) % 1.0
        return phase_k

    def _stamp_mismatch(self, t_k: float, latest) -> Optional[Steer]:
        """Go free (once), no correction: the generator's history cannot place the event."""
        self.counters['stamp_mismatches'] += 1
        was_free = self.state == 'free'
        self.state, self.reason = 'free', (
            'measurement stamps do not match the generator clock (event at '
            f'{t_k:.3f} s, generator at {latest[0] if latest else float("nan"):.3f} s)')
        if was_free:
            return None
        return Steer(self._base(latest[2] if latest else None), 0.0,
                     self.config.max_phase_correction)

    def _update_lock(self, e_k: float) -> None:
        """Set the lock state from the phase error at an event ``e_k`` (strides), hysteretic."""
        if abs(e_k) <= self.lock_tolerance:
            self._locked = self._locked_once = True
            # Acquired (gentle correction from now on) once well inside the tolerance with a
            # measured cadence (not on a guessed one: its next events would drift off).
            self._acquired = self._acquired or (abs(e_k) <= 0.5 * self.lock_tolerance
                                                and self.f_med is not None)
        elif abs(e_k) > 2.0 * self.lock_tolerance:
            self._locked = False
        self.state, self.reason = ('locked' if self._locked else 'tracking'), ''

    def _rephase_left(self) -> bool:
        """Whether this acquisition has a re-phase left (none, or one made on a guess)."""
        return not self._rephased or self._rephased_on_guess

    def _may_rephase(self) -> bool:
        """
        Whether a re-phase may be asked now: after a hip's maximum, at most twice.

        The wearer's phase then rests on an event whose phase is known (the anchor, or the
        other hip's maximum half a stride on) and on a short extrapolation from it, so that
        the gait is not sent to a guess; a wrong cadence estimate moves it by the
        extrapolation time times its error (0.4 s x 5 % of 1 Hz: 2 % of a stride).  One
        re-phase may be made on a guessed cadence (the generator's omega, before any period
        was measured), and one more once the cadence is measured.
        """
        if not self._anchored:
            return False
        return not self._rephased or (self._rephased_on_guess and self.f_med is not None)

    def _correction(self, base: float, e: float) -> Steer:
        """Return the debt and its bound for a generator phase error ``e`` (strides, > 0: lead)."""
        c = self.config
        up = c.max_phase_correction
        if self._acquired:
            return Steer(base, -c.phase_gain * e, up)
        if abs(e) <= 2.0 * self.lock_tolerance:  # near already (a re-lock): the whole debt
            return Steer(base, -e, up)
        # (|e| <= 0.5 always, so rephase_above 0.5 means never.)
        if abs(e) > c.rephase_above and self._rephase_left():
            if not self._may_rephase():
                # Far off, a re-phase not possible yet (no hip maximum, or the cadence not
                # measured since one on a guess): run at the cadence estimate, no debt.
                return Steer(base, 0.0, up)
            # Acquiring, far off: the gait cross-fades to the wearer's phase
            # (Reference.rephase), omega at the cadence estimate, no debt left.
            self._rephased = True
            self._rephased_on_guess = self.f_med is None
            self.counters['rephases'] += 1
            return Steer(base, 0.0, up, shift=-e)
        # Acquiring: a lead is waited out; a lag is caught up at +up or, when waiting for
        # the next stride is quicker (lag > up / (up + down)), waited out too.
        down = max(c.acquire_slowdown, up)
        if e > 0.0:
            return Steer(base, -e, down)
        lag = -e
        if lag * down <= (1.0 - lag) * up:
            return Steer(base, lag, up)
        return Steer(base, -(1.0 - lag), down)
