"""
The wearer's gait activity from the measured hips: standing, starting, walking, stopping.

Both hips are averaged into 5 ms bins, each bin the median of the last three (a single
glitched sample moves it little), then low-passed (``LOWPASS_S``).  Walking is told from
standing by the hips' *difference* ``d`` (driving hip minus the other): the hips swing in
antiphase, so ``d`` swings by about twice a hip's range, while postural sway and most of a
weight shift move both hips together and cancel in it.

- ``standing``: ``d`` stays within ``start_band`` of its resting level (low-passed over
  ``REST_TAU_S``).  The rest pose is the low-passed measured pose.
- ``starting``: ``d`` left the band on one side (one leg stepped out).  Nothing is driven
  yet.  Unless ``d`` crosses to the other side of the band within ``START_WINDOW_S`` (the
  other leg swings through: a step of a walk), it is a step on the spot and ``standing``
  again.
- ``walking``: the alternation was seen.  It stays so until both hips and ``d`` move less than
  ``rest_range`` within ``QUIET_S`` (a walking hip moves more than that within 0.4 s even at
  the ends of its swing, at every speed and stride length the recordings have).
- ``stopping``: the wearer has come to rest; the reference fades to the rest pose for
  ``STOP_S``, then ``standing``.  A loss of measurement while walking (:meth:`lost`) stops the
  same way.
"""

from collections import deque
import math
from typing import Deque, List, Optional, Tuple

BIN_S = 0.005           # s: samples are averaged into bins this long
LOWPASS_S = 0.03        # s: time constant of the low-pass of the binned hips
BLOCK_S = 0.05          # s: the hips' ranges are kept per block this long
BLOCKS_KEPT = 80        # blocks kept (4 s)
QUIET_S = 0.4           # s: movement less than rest_range within this long is rest
START_WINDOW_S = 1.5    # s: the other leg must swing through within this after the first
STOP_S = 0.6            # s: the fade to rest after a stop is declared
REST_TAU_S = 1.0        # s: low-pass of the resting level of d and of the rest pose
STRIDE_DEFAULT_S = 1.2  # s: the window of the wearer's swing before a cadence is known
REST_SEEN_S = 1.0       # s: a start after this much rest seen is a start from rest
GAP_S = 0.05            # s: samples farther apart are a gap (the filters start afresh)
DEG = math.pi / 180.0


class GaitActivity:
    """
    The wearer's gait activity from both hips (rad), sample by sample.

    ``feed`` takes each sample (stamp s, driving hip, other hip, optionally the two knees,
    rad) and returns the new state when it changed, else None.  ``state`` is one of
    ``ACTIVITY_STATES``; :meth:`swing` is the wearer's hip range over the last stride,
    :meth:`rest_pose` the measured rest pose (driving hip, other hip, knees or None).
    """

    def __init__(self, start_band_deg: float = 10.0, rest_range_deg: float = 4.0):
        self.start_band = start_band_deg * DEG
        self.rest_range = rest_range_deg * DEG
        self.stride_s = STRIDE_DEFAULT_S
        self.reset()

    def reset(self) -> None:
        """Forget everything: standing, with no pose known yet."""
        self.state = 'standing'
        self.since = None  # stamp of the last change of state
        self._bin_t0: Optional[float] = None
        self._acc = [0.0] * 4
        self._n = 0
        self._knees_n = 0
        self._raw: Deque[Tuple[float, float]] = deque(maxlen=3)
        self._y: Optional[List[float]] = None  # low-passed hips, then knees (rad)
        self._last_t: Optional[float] = None
        self._blocks: Deque[Tuple[float, float, float, float, float, float, float]] = deque(
            maxlen=BLOCKS_KEPT)
        self._block: Optional[List[float]] = None
        self._d_rest: Optional[float] = None
        self._pose: Optional[List[Optional[float]]] = None
        self._side = 0
        self._quiet_from: Optional[float] = None  # the wearer quiet since (stamp), or None
        self._quiet_last = -math.inf  # the last stamp at which the wearer was quiet
        self.from_rest = False  # the last start came after at least REST_SEEN_S of rest
        self.starts = 0  # starts (standing -> walking) seen
        self.stops = 0   # stops (walking -> stopping) seen

    def set_cadence(self, f_hz: Optional[float]) -> None:
        """Take the cadence estimate (Hz): the window of :meth:`swing`."""
        if f_hz:
            self.stride_s = min(max(1.0 / f_hz, 0.5), 3.0)

    # -- what it reports ---------------------------------------------------------------

    @property
    def walking(self) -> bool:
        return self.state == 'walking'

    def swing(self) -> Optional[float]:
        """Return the larger of the two hips' ranges over the last stride (rad), or None."""
        if not self._blocks:
            return None
        t_end = self._blocks[-1][0]
        sel = [b for b in self._blocks if b[0] > t_end - self.stride_s]
        return max(max(b[2] for b in sel) - min(b[1] for b in sel),
                   max(b[4] for b in sel) - min(b[3] for b in sel))

    def rest_pose(self) -> Optional[Tuple[float, float, Optional[float], Optional[float]]]:
        """Return the rest pose (rad: driving hip, other hip, knees or None), or None."""
        return None if self._pose is None else tuple(self._pose)

    def rest_pose_deg(self, left: bool = False) -> Optional[Tuple[Optional[float], ...]]:
        """
        Return the rest pose in joint order (deg), or None.

        Right hip, left hip, right knee, left knee; a knee not measured None.  ``left``: the
        driving hip is the left one.
        """
        if self._pose is None:
            return None
        p = [None if v is None else math.degrees(v) for v in self._pose]
        return (p[1], p[0], p[3], p[2]) if left else tuple(p)

    # -- samples -----------------------------------------------------------------------

    def feed(self, t: float, h0: float, h1: float,
             knees: Optional[Tuple[float, float]] = None) -> Optional[str]:
        """Take one sample (s, rad); return the new state if it changed, else None."""
        if self._last_t is not None and (t - self._last_t > GAP_S or t < self._last_t):
            self._restart_filters()
        self._last_t = t
        if self._bin_t0 is None:
            self._bin_t0 = t
        if t - self._bin_t0 >= BIN_S and self._n:
            got = self._close_bin(self._bin_t0 + BIN_S)
            self._bin_t0 = t
            self._acc, self._n, self._knees_n = [0.0] * 4, 0, 0
        else:
            got = None
        self._acc[0] += h0
        self._acc[1] += h1
        self._n += 1
        if knees is not None and all(math.isfinite(k) for k in knees):
            self._acc[2] += knees[0]
            self._acc[3] += knees[1]
            self._knees_n += 1
        return got

    def lost(self, t: float) -> Optional[str]:
        """Stop as on a rest (at the last pose): the measurements are lost while walking."""
        if self.state in ('walking', 'starting'):
            got = self._to('stopping', t)
            self._quiet_from = None  # a rest not seen
            return got
        return None

    def _restart_filters(self) -> None:
        """After a gap in the data: the filters and ranges start afresh, the pose kept."""
        self._bin_t0, self._acc, self._n, self._knees_n = None, [0.0] * 4, 0, 0
        self._raw.clear()
        self._y = None
        self._blocks.clear()
        self._block = None

    def _to(self, state: str, t: float) -> str:
        if state == 'starting':
            # (The first swing of a start ends the rest a little before the start is seen.)
            self.from_rest = (self._quiet_from is not None and t - self._quiet_last < 1.0
                              and self._quiet_last - self._quiet_from >= REST_SEEN_S - QUIET_S)
        if state == 'walking':
            self.starts += 1
        elif state == 'stopping':
            self.stops += 1
        self.state, self.since = state, t
        return state

    def _close_bin(self, t: float) -> Optional[str]:
        n = self._n
        self._raw.append((self._acc[0] / n, self._acc[1] / n))
        med = [sorted(r[j] for r in self._raw)[len(self._raw) // 2] for j in (0, 1)]
        knees = ([self._acc[2] / self._knees_n, self._acc[3] / self._knees_n]
                 if self._knees_n else [None, None])
        if self._y is None:
            self._y = med + knees
        else:
            a = BIN_S / (LOWPASS_S + BIN_S)
            y = self._y
            for j, v in enumerate(med + knees):
                if v is None:
                    y[j] = None
                else:
                    y[j] = v if y[j] is None else y[j] + a * (v - y[j])
        y0, y1 = self._y[0], self._y[1]
        d = y0 - y1
        self._add_to_block(t, y0, y1, d)
        return self._step(t, d)

    def _add_to_block(self, t: float, y0: float, y1: float, d: float) -> None:
        b = self._block
        if b is None or t - b[0] >= BLOCK_S:
            if b is not None:
                self._blocks.append(tuple([t] + b[1:]))
            self._block = [t, y0, y0, y1, y1, d, d]
            return
        b[1], b[2] = min(b[1], y0), max(b[2], y0)
        b[3], b[4] = min(b[3], y1), max(b[4], y1)
        b[5], b[6] = min(b[5], d), max(b[6], d)

    def _quiet(self, t: float) -> bool:
        """Whether both hips and their difference moved less than rest_range in QUIET_S."""
        sel = [b for b in self._blocks if b[0] > t - QUIET_S]
        if self._block is not None:
            sel.append(self._block)
        if len(self._blocks) < QUIET_S / BLOCK_S:
            return False  # not seen long enough
        return all(max(b[k + 1] for b in sel) - min(b[k] for b in sel) < self.rest_range
                   for k in (1, 3, 5))

    def _follow_pose(self, d: float) -> None:
        a = BIN_S / (REST_TAU_S + BIN_S)
        self._d_rest = d if self._d_rest is None else self._d_rest + a * (d - self._d_rest)
        y = self._y
        if self._pose is None:
            self._pose = list(y)
            return
        p = self._pose
        for j in range(4):
            if y[j] is None:
                p[j] = None
            else:
                p[j] = y[j] if p[j] is None else p[j] + a * (y[j] - p[j])

    def _step(self, t: float, d: float) -> Optional[str]:
        s = self.state
        quiet = self._quiet(t)
        if quiet:
            if self._quiet_from is None or t - self._quiet_last > 2 * BLOCK_S:
                self._quiet_from = t  # a new stretch of rest
            self._quiet_last = t
        if s in ('standing', 'stopping'):
            self._follow_pose(d)
            if len(self._blocks) * BLOCK_S < START_WINDOW_S:
                # Just begun (enabled, or after a gap): the resting level is the middle of
                # what was seen, and no start before half a second of it.
                self._d_rest = 0.5 * (max(b[6] for b in self._blocks) + min(
                    b[5] for b in self._blocks)) if self._blocks else d
                if len(self._blocks) * BLOCK_S < 0.5:
                    return None
            if s == 'stopping' and t - self.since >= STOP_S:
                return self._to('standing', t)
            off = d - self._d_rest
            if abs(off) > self.start_band:
                self._side = 1 if off > 0 else -1
                return self._to('starting', t)
            return None
        if s == 'starting':
            if (d - self._d_rest) * -self._side > self.start_band:
                return self._to('walking', t)
            if t - self.since > START_WINDOW_S:
                # No alternation: a step on the spot, or a resting level that was not (the
                # first samples were of a walk): the level is the middle of what was seen.
                sel = [b for b in self._blocks if b[0] > t - START_WINDOW_S]
                if sel:
                    self._d_rest = 0.5 * (max(b[6] for b in sel) + min(b[5] for b in sel))
                return self._to('standing', t)
            return None
        # walking
        if quiet:
            # The wearer's pose now: the rest pose from here (the fade starts from the gait).
            self._pose = list(self._y)
            self._d_rest = d
            return self._to('stopping', t)
        return None


ACTIVITY_STATES = ('standing', 'starting', 'walking', 'stopping')
