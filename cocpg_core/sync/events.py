"""Causal gait events of one hip: its extremes and its midline and flank crossings."""

from typing import List, Optional, Tuple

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
