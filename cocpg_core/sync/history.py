"""The generator's phase per published sample, looked up at the time of a gait event."""

from typing import Optional, Tuple

from .config import HISTORY_SECONDS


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
