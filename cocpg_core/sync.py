"""
Sync with the wearer: lock the generator's stride frequency and phase to the measured hips.

Pure Python, no ROS, so that it runs offline on the recordings and in tests exactly as in
the node (docs/NODE.md, "Sync with the wearer").  Designed for wearers whose hip maxima are
flat, doubled or noisy and whose strides vary in time; the hips only (heel contacts stay out,
so that they remain an independent check).

Gait events (:class:`HipEvents`, one per hip).  Each hip's samples are averaged into 5 ms
bins; a Schmitt trigger (band ``hysteresis``) on the hip's midline (the middle of its range
over the last stride and a half) cuts the signal into upper and lower half-cycles.  Each
half-cycle gives four events: its crossing of the midline (a least-squares line through the
bins within one band of it, where the hip moves fastest, so noise moves it least), its
crossings of the flank level halfway to its extreme, out and back (timed the same way, where
the hip still moves fast), and its extreme, timed as the centroid of the part of the
half-cycle beyond the top (or bottom) quarter of the range, so that a flat or double maximum
and noise move it little.  The crossings are known at once; an extreme only at the next
midline crossing, a quarter stride later.  Both hips give sixteen events per stride, at six
times of the stride (the hips' crossings come in pairs, as the hips swing in antiphase), where
the midline crossings and extremes alone came in two bursts a stride.

Phase of the wearer (:class:`PhaseSync`).  The top of the driving hip (``sync.joint``) is
the generator's phase 0 (the right hip's maximum; the left hip's is 0.5): the anchor.  The
phase of every other event in the stride is the wearer's own, learned from the events
themselves (its place between two anchors, averaged over strides; the other hip's top starts
at half a stride).  Each event is so a measurement of the wearer's phase; a tracker keeps the
phase estimate between events (``phase + cadence * (t - t_last)``) and moves it a share of
the way to each measurement; a measurement farther than ``event_gate`` from the estimate is
rejected as an outlier (after four rejections in a row the tracker starts afresh).

Cadence.  Each event type gives a stride period (the time since the same event of the last
stride); the cadence estimate follows the median of the periods of the last two strides
(outliers beyond 30 % of it are dropped unless they repeat: a real change of speed), by
``frequency_gain`` of the way at each period.

Steering (:meth:`cocpg_core.reference.Reference.steer_omega`).  At each event the generator
is sent to run at the cadence estimate with a phase debt ``-phase_gain * e`` (``e`` the
generator's phase minus the wearer's estimate minus ``phase_offset``, now), paid as a
temporary frequency offset of at most ``max_phase_correction`` of the cadence: omega stays
within +-10 % of the cadence by default and a larger debt is paid over more strides.  Until
the first lock after enabling (or after a fault) a large error is taken out by a re-phase
(a cross-fade to the wearer's phase: at the first hip maximum, and once more when the first
period is measured if the first was made on a guessed cadence); without one
(``rephase_above`` 0.5) by slowing down (to at most ``acquire_slowdown`` below the cadence,
default 10 %; never faster than the normal bound).  omega slews at no
more than ``max_omega_rate``; every output limit of the reference still applies.

Faults (:meth:`PhaseSync.sample`, :meth:`PhaseSync.check`): a sample that is not finite, a
value that stays bit-identical for ``timeout`` s (a frozen sensor), no valid sample for
``timeout`` s (dropout) or a stamp that goes backwards (a clock reset) put the sync in the
``free`` state: the generator keeps the last cadence estimate and runs free (no phase
correction), and the detectors start afresh.  Good data re-locks it through the same
bounded correction, so there is no jump.
"""

from collections import deque
from dataclasses import dataclass, fields
import math
from typing import Deque, Dict, List, Optional, Tuple

from .params import ParamSpec, SPECS

# Phase error (strides) within which the sync reports ``locked``; it reports ``tracking``
# again only beyond twice this (a hysteresis, so that the state does not flip).
LOCK_TOLERANCE = 0.05
LEAD_S = 0.5     # s: an event may be this much newer than the generator's last sample
STARTUP_S = 3.0  # s: the first sample after enabling may take this long (DDS discovery of
#                 two processes started together: 0.1-2.7 s measured here)
HISTORY_SECONDS = 4.0  # generator phase kept for looking up phase_gen(t_k)
STATES = ('off', 'acquiring', 'tracking', 'locked', 'free')

BIN_S = 0.005            # s: the hips are averaged into bins this long
WINDOW_STRIDES = 1.5     # the hip's range is taken over this many strides
WINDOW_DEFAULT_S = 2.0   # s: that window before a cadence is known
WINDOW_MAX_S = 4.0       # s: bins kept
MIN_HALF = 0.15          # strides: the shortest half-cycle (shorter: noise on the band)
EXTREME_SHARE = 0.25     # an extreme is the centroid of the outer quarter of the range
FLANK = 0.25             # flank levels: this share of the range from the midline (halfway
#                          to the extremes)
FLANK_MIN = 0.1          # strides: the least time beyond a flank level (a sine: 0.33)
FLANK_FROM = 0.03        # strides: the least time from the midline to the flank level
GAP_S = 0.05             # s: bins farther apart are a gap in the data
TRACKER_GAIN = 0.5       # share of each event's phase innovation taken by the tracker
OFFSET_GAIN = 0.2        # share of each stride's new place of an event in its learned phase
PERIOD_STRIDES = 1.0     # strides of period measurements whose median gives the cadence
MEDIAN_BAND = 0.1       # the tracker's frequency stays within this of the median period
PERIOD_OUTLIER = 0.3     # relative distance from the cadence beyond which a period is odd
# A persistent innovation raises the tracker's beta (frequency_gain): by BOOST_GAIN per unit
# of its z^2 beyond BOOST_FROM (at most BOOST_MAX units: 3 times), z the innovations' mean
# over about BOOST_STRIDES strides against its standard error.  A speed ramp pushes the
# innovations one way for many strides; one odd stride (stride-to-stride jitter) only for
# its own length, then back: over three strides its mean stays small.  (Over one stride,
# until 2026-12-16, every jittered stride raised beta: omega spread 0.1-0.3 points more.)
BOOST_FROM = 2.0
BOOST_MAX = 8.0
BOOST_GAIN = 0.25
BOOST_STRIDES = 3.0
REJECTS_TO_RESTART = 4   # outlier events in a row after which the tracker starts afresh

# The sync parameters (the node declares them as ``sync.<name>``, docs/NODE.md).
SYNC_SPECS: Tuple[ParamSpec, ...] = (
    ParamSpec('timeout', 0.2, 0.01, 5.0, 's',
              'no valid measurement (or a bit-identical one) for this long is a dropout '
              '(or a frozen sensor): run free at the last cadence estimate'),
    ParamSpec('frequency_gain', 0.03, 0.0, 1.0, '1',
              'share of the way the cadence estimate moves to the median stride frequency '
              'of the last two strides at each stride-period measurement (16 per stride with '
              'both hips; 1: the median itself)'),
    ParamSpec('phase_gain', 0.3, 0.0, 1.0, '1',
              'share of the phase error to the wearer paid at each gait event (16 per stride '
              'with both hips), as a temporary frequency offset'),
    ParamSpec('omega_min', 0.3, SPECS['omega'].low, SPECS['omega'].high, 'Hz',
              'lowest stride frequency the sync may set'),
    ParamSpec('omega_max', 2.0, SPECS['omega'].low, SPECS['omega'].high, 'Hz',
              'highest stride frequency the sync may set'),
    ParamSpec('max_omega_rate', 2.0, 0.01, 20.0, 'Hz/s',
              'largest rate of change of the stride frequency under sync'),
    ParamSpec('max_phase_correction', 0.1, 0.0, 0.5, '1',
              'largest frequency offset from the cadence estimate for phase correction, as a '
              'share of it (omega stays within +-this of the cadence; more debt is paid over '
              'more strides)'),
    ParamSpec('phase_offset', 0.0, -0.5, 0.5, 'strides',
              "generator phase wanted at the wearer's maximum hip flexion (> 0: lead)"),
    ParamSpec('hysteresis', 4.0, 0.5, 30.0, 'deg',
              "band of the Schmitt trigger on each hip's midline that cuts it into half-"
              'cycles: larger than the noise, smaller than half the hip range'),
    ParamSpec('acquire_slowdown', 0.1, 0.0, 0.8, '1',
              'until the first lock (after enabling or a fault): largest slowdown below the '
              'cadence estimate to wait for the wearer, as a share of it'),
    ParamSpec('event_gate', 0.15, 0.02, 0.5, 'strides',
              "a gait event farther than this from the tracker's phase estimate is rejected "
              'as an outlier'),
    ParamSpec('backlog', 3.0, 0.0, 3.5, 's',
              'measurements of the last this many seconds, kept while the sync is off, that '
              "it starts from when enabled (the wearer's last strides: a lock about two "
              'strides sooner); 0: the measurements are subscribed to only while it is on'),
    ParamSpec('rephase_above', 0.1, 0.02, 0.5, 'strides',
              'until the first lock (after enabling or a fault): a phase error larger than '
              "this is taken out at once, by cross-fading the gait to the wearer's phase over "
              'transition_time (0.5: never; the error is then waited out, acquire_slowdown)'),
)
SYNC_SPEC = {s.name: s for s in SYNC_SPECS}


def wrap(x: float) -> float:
    """Return ``x`` (strides) wrapped to [-0.5, 0.5)."""
    return (x + 0.5) % 1.0 - 0.5


@dataclass(frozen=True)
class SyncConfig:
    """The sync's parameters (``SYNC_SPECS`` and ``both_hips``), validated on construction."""

    timeout: float = SYNC_SPEC['timeout'].default
    frequency_gain: float = SYNC_SPEC['frequency_gain'].default
    phase_gain: float = SYNC_SPEC['phase_gain'].default
    omega_min: float = SYNC_SPEC['omega_min'].default
    omega_max: float = SYNC_SPEC['omega_max'].default
    max_omega_rate: float = SYNC_SPEC['max_omega_rate'].default
    max_phase_correction: float = SYNC_SPEC['max_phase_correction'].default
    phase_offset: float = SYNC_SPEC['phase_offset'].default
    hysteresis: float = SYNC_SPEC['hysteresis'].default
    acquire_slowdown: float = SYNC_SPEC['acquire_slowdown'].default
    event_gate: float = SYNC_SPEC['event_gate'].default
    rephase_above: float = SYNC_SPEC['rephase_above'].default
    backlog: float = SYNC_SPEC['backlog'].default
    both_hips: bool = True  # events from both hips (else the driving hip only)

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == 'both_hips':
                if not isinstance(v, bool):
                    raise ValueError(f'sync.both_hips = {v!r} is invalid: allowed true or false')
                continue
            spec = SYNC_SPEC[f.name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and spec.low <= v <= spec.high):
                raise ValueError(f'sync.{f.name} = {v!r} is invalid: allowed [{spec.low:g}, '
                                 f'{spec.high:g}] {spec.unit} ({spec.description})')
            object.__setattr__(self, f.name, float(v))
        if not self.omega_min < self.omega_max:
            raise ValueError(f'sync.omega_min ({self.omega_min:g} Hz) must be below '
                             f'sync.omega_max ({self.omega_max:g} Hz)')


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

    def shift(self, delta: float) -> None:
        """
        Add ``delta`` strides to every phase held: the gait was re-phased by ``delta``.

        So events timed before the re-phase are compared with the phase the generator now
        runs on, not with the one it left.
        """
        n = min(self.count, self.n)
        ph = self.phases
        for i in range(n):
            ph[i] = (ph[i] + delta) % 1.0

    def oldest(self) -> Optional[float]:
        """Return the stamp (s) of the oldest sample held, or None."""
        if not self.count:
            return None
        return self.stamps[self.count % self.n if self.count > self.n else 0]

    def latest(self) -> Optional[Tuple[float, float, float]]:
        """Return ``(stamp, phase, omega)`` of the last sample, or None."""
        if not self.count:
            return None
        i = (self.count - 1) % self.n
        return self.stamps[i], self.phases[i], self.omega

    def at(self, t: float) -> Optional[float]:
        """
        Return the phase of the sample nearest ``t`` (s), or None if not held.

        The samples are on one grid except across a re-anchor of the generator's time base
        (a stall of its thread, docs/SAFETY.md L2): there the stamps jump forward and the
        sample nearest ``t`` is found by bisection; a ``t`` inside such a jump gets the
        phase of the last sample before it (the generator did not move meanwhile).
        """
        if not self.count:
            return None
        last = (self.count - 1) % self.n
        held = min(self.count, self.n)
        k = int(round((self.stamps[last] - t) * self.rate_hz))
        tol = 1.5 / self.rate_hz
        if 0 <= k < held:
            i = (last - k) % self.n
            if abs(self.stamps[i] - t) <= tol:
                return self.phases[i]
        first = (last - held + 1) % self.n
        if not self.stamps[first] - tol <= t <= self.stamps[last] + tol:
            return None
        st, n = self.stamps, self.n
        lo, hi = 0, held - 1  # offsets from the oldest; stamps increase with them
        while lo < hi:  # the last sample stamped at or before t (or the oldest)
            mid = (lo + hi + 1) // 2
            if st[(first + mid) % n] <= t:
                lo = mid
            else:
                hi = mid - 1
        i = (first + lo) % n
        if lo + 1 < held:
            j = (i + 1) % n
            if abs(st[j] - t) < abs(st[i] - t) and abs(st[j] - t) <= tol:
                i = j
        if st[i] > t + tol:
            return None  # (stamps not increasing: a clock reset; the sync resets itself)
        return self.phases[i]


# Event kinds of one hip, in the order they come in a stride: maximum, the falling crossings
# of the upper flank level, the midline and the lower flank level, minimum, the rising
# crossings of the lower flank level, the midline and the upper flank level.
KINDS = ('top', 'down_hi', 'down', 'down_lo', 'bottom', 'up_lo', 'up', 'up_hi')


class HipEvents:
    """
    Causal gait events of one hip angle (rad): its extremes and midline crossings.

    ``feed`` takes each sample and returns the events it completes as ``(time, kind)``
    (``kind`` in ``KINDS``), each timed in the past (a crossing within a band of the
    midline, an extreme up to a quarter stride before).
    """

    def __init__(self, band_rad: float):
        self.band = float(band_rad)
        self.window_s = WINDOW_DEFAULT_S
        self.reset()

    def reset(self) -> None:
        """Forget everything: the range must be seen again."""
        self.bt: List[float] = []   # bin centre times (s)
        self.bv: List[float] = []   # bin means (rad)
        self._bin_t0: Optional[float] = None
        self._acc = 0.0
        self._n = 0
        self._mid: Optional[float] = None
        self._range = 0.0
        self._side = 0              # +1 upper half-cycle, -1 lower, 0 not known yet
        self._seg = -1              # index of the bin where the current half-cycle began
        self._partial = True        # the current half-cycle began before it was seen
        self._flanks = 2            # flank-level crossings of this half-cycle made (0-2)
        self._flank_t = 0.0         # time of the bin of the way out
        self._fresh_from: Optional[float] = None  # first bin after the last gap in the data
        self._since_levels = 0

    def interrupt(self) -> None:
        """Drop the current half-cycle (after a gap in the data); keep the hip's range."""
        self._side, self._seg = 0, -1

    @property
    def _stride_s(self) -> float:
        """Return the stride (s) the detector works with: its range window / WINDOW_STRIDES."""
        return self.window_s / WINDOW_STRIDES

    def set_cadence(self, f: Optional[float]) -> None:
        """Take the window for the hip's range from the cadence estimate ``f`` (Hz)."""
        if f:
            self.window_s = min(max(WINDOW_STRIDES / f, 0.5), WINDOW_MAX_S)

    def feed(self, t: float, v: float) -> List[Tuple[float, str]]:
        """Take one sample ``(t s, v rad)``; return the events it completes."""
        if self._bin_t0 is None:
            self._bin_t0 = t
        if t - self._bin_t0 >= BIN_S and self._n:
            out = self._close_bin()
            self._bin_t0 = self._last_t = t  # (a bin of one sample is centred on it)
            self._acc, self._n = v, 1
            return out
        self._acc += v
        self._n += 1
        self._last_t = t
        return []

    def _close_bin(self) -> List[Tuple[float, str]]:
        bt, bv = self.bt, self.bv
        bt.append(self._bin_t0 + 0.5 * (self._last_t - self._bin_t0))
        bv.append(self._acc / self._n)
        if len(bt) > 1 and bt[-1] - bt[-2] > GAP_S:
            self._fresh_from = bt[-1]  # a gap in the data: the range is kept a window
        if bt[-1] - bt[0] > WINDOW_MAX_S + 1.0:  # trim, keeping the current half-cycle
            cut = max(min(len(bt) // 4, self._seg if self._seg > 0 else len(bt) // 4), 1)
            del bt[:cut], bv[:cut]
            self._seg = self._seg - cut if self._seg >= 0 else -1
        self._since_levels += 1
        if self._mid is None or self._since_levels >= 4:
            self._levels()
        if self._mid is None:
            return []
        v, h = bv[-1], 0.5 * self.band
        side = 1 if v > self._mid + h else (-1 if v < self._mid - h else 0)
        if side == 0 or side == self._side:
            return self._flank(v, h)
        i = len(bv) - 1
        if self._seg >= 0 and bt[i] - bt[self._seg] < MIN_HALF * self._stride_s:
            return []  # noise across the band just after a crossing: not a half-cycle
        out = []
        if self._side != 0 and self._seg >= 0:
            # The first half-cycle after the side became known (a start, a gap) began before
            # it was seen: its extreme would be timed from its tail only, late.
            ext = None if self._partial else self._extreme(self._seg, i, self._side)
            if ext is not None:
                out.append((ext, 'top' if self._side > 0 else 'bottom'))
            cross = self._crossing(i)
            if cross is not None:
                out.append((cross, 'down' if side < 0 else 'up'))
        self._partial = self._side == 0
        self._side, self._seg = side, i
        self._flanks = 2 if self._partial else 0  # (a half-cycle seen from its start only)
        return out

    def _flank(self, v: float, h: float) -> List[Tuple[float, str]]:
        """
        Return the crossing of the half-cycle's flank level the last bin completes, if any.

        The flank level lies halfway from the midline to the half-cycle's extreme (``FLANK``
        of the range from the midline), where the hip still moves fast; it is crossed once
        on the way out and once on the way back (a Schmitt trigger of the same band), both
        timed like a midline crossing and known at once, where an extreme is known only at
        the next midline crossing.
        """
        if self._side == 0 or self._flanks >= 2 or self._seg < 0:
            return []
        side = self._side
        level = self._mid + side * FLANK * self._range
        beyond = (v - level) * side
        t_bin = self.bt[-1]
        stride = self._stride_s
        if self._flanks == 0 and beyond > h:
            if t_bin - self.bt[self._seg] < FLANK_FROM * stride:
                # At once after the midline: a jump in the signal, not a swing (a sine takes
                # 0.08 stride from the midline to the flank level): no flank events here.
                self._flanks = 2
                return []
            self._flanks, self._flank_t = 1, t_bin
            kind = 'up_hi' if side > 0 else 'down_lo'
        elif (self._flanks == 1 and beyond < -h
              and t_bin - self._flank_t >= FLANK_MIN * stride):
            # (Noise back across the band just after the way out is not the way back.)
            self._flanks = 2
            kind = 'down_hi' if side > 0 else 'up_lo'
        else:
            return []
        return [(self._crossing(len(self.bv) - 1, level), kind)]

    def _levels(self) -> None:
        """Set the midline and range from the bins of the last window (None until seen)."""
        self._since_levels = 0
        bt, bv = self.bt, self.bv
        if not bt:
            return
        t_from = bt[-1] - self.window_s
        if self._mid is not None and self._fresh_from is not None and (
                self._fresh_from > t_from):
            # Not a whole window since a gap: the few bins after it would give a range of a
            # part of a swing (flank levels near the midline, events early); keep the last.
            return
        j = len(bt) - 1
        while j > 0 and bt[j - 1] >= t_from:
            j -= 1
        w = bv[j:]
        if len(w) < 8:
            return
        hi, lo = max(w), min(w)
        rng = hi - lo
        if rng < 4.0 * self.band:
            self._mid = None if self._side == 0 else self._mid
            return
        if self._mid is None:
            # Both extremes must be turns (not at the window's ends): a whole swing seen.
            i_hi, i_lo = w.index(hi), w.index(lo)
            n = len(w)
            if not (2 <= i_hi < n - 2 and 2 <= i_lo < n - 2):
                return
        self._mid = 0.5 * (hi + lo)
        self._range = rng

    def _extreme(self, i0: int, i1: int, side: int) -> Optional[float]:
        """Centroid (s) of the half-cycle's bins beyond the outer quarter of the range."""
        level = self._mid + side * (0.5 - EXTREME_SHARE) * self._range
        sw = swt = 0.0
        bt, bv = self.bt, self.bv
        for k in range(i0, i1):
            w = (bv[k] - level) * side
            if w > 0.0:
                sw += w
                swt += w * bt[k]
        return swt / sw if sw > 0.0 else None

    def _crossing(self, i: int, level: Optional[float] = None) -> float:
        """Time (s) the hip crossed its midline (or ``level``): a line through the bins near it."""
        bt, bv, h = self.bt, self.bv, self.band
        mid = self._mid if level is None else level
        # The bins of the last tenth of a stride within two bands of the midline (where the
        # hip moves fastest; noise may put single bins farther out).
        t_from = bt[i] - 0.1 * self._stride_s
        j = i
        while j > 0 and bt[j - 1] >= t_from:
            j -= 1
        pts = [(bt[q], bv[q]) for q in range(j, i + 1) if abs(bv[q] - mid) <= 2.0 * h]
        n = len(pts)
        if n < 3:
            return bt[i]
        tm = sum(p[0] for p in pts) / n
        vm = sum(p[1] for p in pts) / n
        sxy = sxx = 0.0
        for t, v in pts:
            sxy += (t - tm) * (v - vm)
            sxx += (t - tm) ** 2
        if sxx == 0.0 or sxy == 0.0 or (sxy > 0.0) != (bv[i] > mid):
            return bt[i]
        t = tm + (mid - vm) * sxx / sxy
        return min(max(t, bt[j]), bt[i])


@dataclass(frozen=True)
class Steer:
    """
    What the sync asks of the reference: run at ``base`` Hz and add ``debt`` strides.

    ``debt`` None: keep the debt still to pay (a new base only).

    ``max_offset``: the largest frequency offset for paying the debt, share of ``base``.
    ``shift``: strides to add to the gait's phase at once, by a cross-fade of the output
    (:meth:`cocpg_core.reference.Reference.rephase`; 0: none).  The sync has already shifted
    the generator's :class:`PhaseHistory` by as much (:meth:`PhaseHistory.shift`).
    """

    base: float
    debt: Optional[float]
    max_offset: float = SYNC_SPEC['max_phase_correction'].default
    shift: float = 0.0


def map_offset(ref, event_phase: float) -> float:
    """
    Return where the output's hip event lies after ``event_phase`` (strides, wrapped).

    ``ref``: the :class:`~cocpg_core.reference.Reference` (its ``hip_event_phase``); the
    driving hip is the right one when ``event_phase`` is 0, the left one when 0.5.  0 for
    the paper's map.
    """
    got = ref.hip_event_phase(0 if event_phase < 0.25 else 1)
    return 0.0 if got is None else wrap(got - event_phase)


def merge(first: Optional[Steer], then: Optional[Steer]) -> Optional[Steer]:
    """Return the steering of ``first`` followed by ``then``: the last target, both shifts."""
    if then is None or first is None:
        return then or first
    debt = first.debt if then.debt is None else then.debt
    return Steer(then.base, debt, then.max_offset, first.shift + then.shift)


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

    def check(self, now: float, omega_now: Optional[float] = None) -> Optional[Steer]:
        """Detect a dropout at receive time ``now`` (s): no valid sample for ``timeout``."""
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
               other: Optional[float] = None) -> Optional[Steer]:
        """Take one measurement: ``stamp`` (s), driving hip ``value`` and ``other`` (rad)."""
        latest = history.latest()
        steer, events = self.measure(stamp, value, now, latest[2] if latest else None, other)
        for ev in events:
            steer = merge(steer, self.event(ev, history))
        return steer

    def measure(self, stamp: float, value: float, now: float,
                omega_now: Optional[float] = None, other: Optional[float] = None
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
        events = [(t, (0, k)) for t, k in self.detectors[0].feed(stamp, value)]
        if c.both_hips and other is not None and math.isfinite(other):
            events += [(t, (1, k)) for t, k in self.detectors[1].feed(stamp, other)]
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
        elif not self._periods and key[1] == 'top':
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
        # The tracker: predict to the event, reject an outlier, move part of the way.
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
                return None
            self._rejects = 0
            gain = TRACKER_GAIN if self._acquired else 1.0
            self._phi = pred + gain * r
            # The frequency: a second-order tracker, so that it follows a change of speed.
            # (an alpha-beta filter: frequency_gain is beta, per event, for events a
            # 1/n stride apart; n as the gains were set with 8 events a stride, before the
            # flank crossings doubled them: each event now moves the frequency as much as one
            # of those did.)
            n = 8.0 if c.both_hips else 4.0
            # A persistent innovation (a ramp of speed, not stride-to-stride noise) raises
            # beta: its mean over BOOST_STRIDES strides (of 2n events) against its
            # standard error.
            w = 1.0 / (BOOST_STRIDES * 2.0 * n)
            self._r_mean += w * (r - self._r_mean)
            self._r_var += 0.5 * w * (r * r - self._r_var)
            z2 = self._r_mean ** 2 / (self._r_var * w / (2.0 - w) + 1e-12)
            boost = 1.0 + min(max(z2 - BOOST_FROM, 0.0), BOOST_MAX) * BOOST_GAIN
            self.boost = boost
            self.f_hat *= 1.0 + c.frequency_gain * boost * n * r
            self._clamp()
        self._phi_t = t_k
        if key[1] == 'top':
            self._anchored = True
        phase_k = history.at(t_k)
        latest = history.latest()
        if phase_k is None and latest is not None and 0.0 <= t_k - latest[0] < LEAD_S:
            # An event newer than the generator's last sample (its thread runs late): the
            # generator's phase then, at its omega.
            phase_k = (latest[1] + latest[2] * (t_k - latest[0])) % 1.0
        if phase_k is None or latest is None:
            self.counters['stamp_mismatches'] += 1
            was_free = self.state == 'free'
            self.state, self.reason = 'free', (
                'measurement stamps do not match the generator clock (event at '
                f'{t_k:.3f} s, generator at {latest[0] if latest else float("nan"):.3f} s)')
            if was_free:
                return None
            return Steer(self._base(latest[2] if latest else None), 0.0,
                         c.max_phase_correction)
        e_k = wrap(phase_k - self._phi - c.phase_offset - self.map_offset)
        self.phase_error = e_k
        if key == (0, 'top') or self.last_event is None:
            self.last_event = SyncEvent(t_k, e_k, f_meas, self.f_hat)
        stamp_now, phase_now, omega_now = latest
        base = self._base(omega_now)
        e_now = wrap(phase_now - self.wearer_phase(stamp_now) - c.phase_offset
                     - self.map_offset)
        if abs(e_k) <= self.lock_tolerance:
            self._locked = True
            # Acquired (gentle correction from now on) once well inside the tolerance with a
            # measured cadence (not on a guessed one: its next events would drift off).
            self._acquired = self._acquired or (abs(e_k) <= 0.5 * self.lock_tolerance
                                                and self.f_med is not None)
        elif abs(e_k) > 2.0 * self.lock_tolerance:
            self._locked = False
        self.state, self.reason = ('locked' if self._locked else 'tracking'), ''
        steer = self._correction(base, e_now)
        self._last_offset = steer.max_offset
        if steer.shift:
            # The caller cross-fades the gait by as much (Reference.rephase): the phases held
            # move with it, so that later events compare with the phase now run on.
            history.shift(steer.shift)
        return steer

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
