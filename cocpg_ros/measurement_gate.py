"""
The checks a measurement passes before the sync sees it (cocpg_ros/sync_wiring.py).

A JointState on ``/daq/joint_states`` is refused, with the reason, when

- its names and positions differ in number (``malformed``): which position belongs to
  which joint is then unknown;
- a joint the sync needs is not among its names (``missing_joint``);
- its stamps come faster than ``MAX_RATE_HZ`` (``burst``): the last ``RATE_WINDOW``
  stamps span less than ``RATE_WINDOW / MAX_RATE_HZ`` s; a DAQ samples at 1-2 kHz;
- its stamps run ahead of the clock (``ahead_of_time``): ``lead`` = stamp - the time it
  was taken runs more than ``MAX_LEAD_GAIN_S`` above the largest lead of the first
  ``ANCHOR_S`` s after a (re)start.  A steady stream keeps its lead (a constant latency
  and clock offset); a stream whose stamps advance faster than real time gains lead
  without bound.  The backlog taken at an enable (stamps up to ``sync.backlog`` s old)
  only has smaller leads.  A stream that runs at real time again (its stamps advance
  within ``REANCHOR_TOLERANCE`` of the clock for ``REANCHOR_S``) sets a new lead: a DAQ
  restarted on another clock is followed again.

Stamps that go back (a DAQ restarted) pass: the estimator counts a clock reset, and the
gate measures the new stream afresh.  A refused measurement is not given to the estimator:
the sync runs free as on a dropout
(cocpg_core/sync/), and /diagnostics says why (:meth:`MeasurementGate.warning`).
"""

from collections import deque
from typing import Dict, Optional

MAX_RATE_HZ = 5000.0
RATE_WINDOW = 50
ANCHOR_S = 0.5
MAX_LEAD_GAIN_S = 0.25
REANCHOR_S = 2.0
REANCHOR_TOLERANCE = 0.1
RECENT_S = 2.0  # a refusal is reported for this long (s)
KINDS = ('malformed', 'missing_joint', 'burst', 'ahead_of_time')


class MeasurementGate:
    """Checks of the measurements of one sync; :meth:`check` returns '' or the reason."""

    def __init__(self):
        self.counts: Dict[str, int] = dict.fromkeys(KINDS, 0)
        self.reason = ''  # the latest refusal's reason
        self._now = None  # the time of the measurement being checked
        self._refused_at = None  # the time of the latest refusal
        self.restart(None)

    def restart(self, now: Optional[float]) -> None:
        """Forget the stream (the sync is enabled again): a new lead is measured."""
        self._last_stamp = None
        self._stamps = deque(maxlen=RATE_WINDOW)
        self._anchor_until = None if now is None else now + ANCHOR_S
        self._lead = None  # the largest lead of the anchoring time
        self._window = None  # (stamp, now) where a run of refusals for lead began

    @property
    def refused(self) -> int:
        """Return how many measurements were refused in all."""
        return sum(self.counts.values())

    def refuse(self, kind: str, why: str) -> str:
        """Count a refusal of ``kind``; return its reason."""
        self.counts[kind] += 1
        self.reason = why
        self._refused_at = self._now
        return why

    def shape(self, n_names: int, n_positions: int, missing: str, now: float) -> str:
        """Check names against positions and the joints needed ('' or the reason)."""
        self._now = now
        if n_names != n_positions:
            return self.refuse('malformed', f'a JointState with {n_names} name'
                                            f'{"" if n_names == 1 else "s"} and {n_positions} '
                                            f'position{"" if n_positions == 1 else "s"}')
        if missing:
            return self.refuse('missing_joint', missing)
        return ''

    def check(self, stamp: float, now: float) -> str:
        """Check the stamp of a measurement taken at ``now`` (s); '' or the reason."""
        self._now = now
        last = self._last_stamp
        if last is not None and stamp < last:
            # A clock that went back (a DAQ restarted, a bag looped): the estimator's to
            # handle (a clock reset); the gate measures the new stream afresh.
            self.restart(now)
        stamps = self._stamps
        stamps.append(stamp)
        if len(stamps) == RATE_WINDOW and stamps[-1] - stamps[0] < RATE_WINDOW / MAX_RATE_HZ:
            rate = (RATE_WINDOW - 1) / max(stamps[-1] - stamps[0], 1e-9)
            return self.refuse('burst', f'stamps {rate:.0f} per second, more than a DAQ '
                                        f'gives ({MAX_RATE_HZ:.0f} per second at most)')
        lead = stamp - now
        if self._anchor_until is None:
            self._anchor_until = now + ANCHOR_S
        if now <= self._anchor_until or self._lead is None:
            self._lead = lead if self._lead is None else max(self._lead, lead)
        elif lead > self._lead + MAX_LEAD_GAIN_S:
            return self._ahead(stamp, now, lead)
        self._window = None
        self._last_stamp = stamp
        return ''

    def _ahead(self, stamp: float, now: float, lead: float) -> str:
        window = self._window
        if window is None:
            self._window = (stamp, now)
        elif now - window[1] >= REANCHOR_S:
            ratio = (stamp - window[0]) / (now - window[1])
            if abs(ratio - 1.0) <= REANCHOR_TOLERANCE:
                self._lead = lead  # at real time again, on another offset: followed
                self._window = None
                self._last_stamp = stamp
                return ''
            self._window = (stamp, now)
        return self.refuse('ahead_of_time', f'stamps running ahead of the clock by '
                                            f'{lead - self._lead:.2f} s (faster than real '
                                            'time)')

    def warning(self, now: float) -> str:
        """Return a warning while a refusal is recent (``RECENT_S``; '' otherwise)."""
        at = self._refused_at
        if at is None or now - at > RECENT_S:
            return ''
        return f'measurements refused ({self.refused} in all): {self.reason}'

    def diagnostics(self) -> Dict[str, str]:
        """Return the refusal counts (``sync_refused_<kind>``) and the latest reason."""
        out = {f'sync_refused_{k}': str(v) for k, v in self.counts.items()}
        out['sync_refused_reason'] = self.reason or '-'
        return out
