"""
The reference's own future: the samples a :class:`~cocpg_core.reference.Reference` will give.

The reference is deterministic: from a given state, with no command in between, its next
samples are fixed.  :class:`LookAhead` keeps a fork of it (:func:`fork`) running a horizon
ahead, and the samples that fork produced, so that a preview of the next ``horizon`` samples
costs one extra tick per sample instead of a fresh fork stepped over the whole horizon at
every message.  Everything the reference does is in those samples: the ramps and cross-fades
in flight, the sync's steering as it stands, the limiter, a fault (held from its sample on).
Any command changes the future: the owner calls :meth:`LookAhead.invalidate` and the next
use forks again from the reference as it now is.

Two ways to drive it:

- the owner ticks the reference itself and reports each sample (:meth:`LookAhead.observe`):
  a sample that differs from the one foreseen (a change nobody reported) also forks again;
- the owner lets the look-ahead advance the reference (:meth:`LookAhead.advance`, the lean
  mode): the reference then takes over the state the fork had at that sample (a snapshot,
  :func:`fork` of the fork), so that each sample is computed once, not twice.

No ROS here (cocpg_core).
"""

from collections import deque
from typing import Deque, Dict, List, NamedTuple, Optional, Tuple

from .blend import _Fade, OmegaSteer, Ramps, SourceBlend
from .generator import Generator
from .limits import Limiter
from .reference import Reference

# The classes whose objects hold the state of a Reference (forked object by object); every
# other attribute is either immutable or replaced whole, never changed in place, and shared.
_STATEFUL = (Reference, Generator, SourceBlend, _Fade, Ramps, OmegaSteer, Limiter)


_STATEFUL_TYPES = frozenset(_STATEFUL)


def _fork(obj, memo: dict):
    key = id(obj)
    got = memo.get(key)
    if got is not None:
        return got
    cls = type(obj)
    new = object.__new__(cls)
    memo[key] = new
    d = dict(obj.__dict__)
    stateful = _STATEFUL_TYPES
    for name, v in d.items():
        kind = type(v)
        if kind is list:
            d[name] = [_fork(x, memo) if type(x) in stateful else x for x in v]
        elif kind is dict:
            d[name] = v.copy()
        elif kind in stateful:
            d[name] = _fork(v, memo)
    new.__dict__ = d
    return new


def fork(ref: Reference) -> Reference:
    """
    Return an independent copy of ``ref`` that ticks exactly as ``ref`` would.

    The generators, blend, ramps and limiter are copied (a source shared by the blend and
    the gait stays shared in the copy); the locked cycles, the compiled steps, the parameters
    and the limits (immutable) are shared.  About as costly as one tick.
    """
    if type(ref) not in _STATEFUL_TYPES:
        raise TypeError(f'fork: a Reference, got {type(ref).__name__}')
    return _fork(ref, {})


class Sample(NamedTuple):
    """One sample of the reference: what it publishes, and its phase, omega and fault."""

    position: Tuple[float, ...]
    velocity: Tuple[float, ...]
    phase: float
    omega: float
    fault: Optional[str]


def _sample(ref: Reference, pos, vel) -> Sample:
    return Sample(tuple(pos), tuple(vel), ref.phase, ref.omega, ref.fault)


class LookAhead:
    """
    The next samples of ``ref``, kept a horizon ahead by a fork of it.

    Parameters
    ----------
    ref : Reference
        The reference (its owner's; only the owner's thread may use this object).
    snapshot_every : int
        For :meth:`advance`: the reference moves on in steps of this many samples, and the
        fork keeps its state at each such step (0: no snapshots, :meth:`observe` only).

    Attributes
    ----------
    index : int
        Samples the reference has produced since this object was made.
    current : Sample or None
        The reference's last sample (None before the first).
    forks : int
        Times the fork was made again (a change, or the first use).

    """

    def __init__(self, ref: Reference, snapshot_every: int = 0):
        self.ref = ref
        self.snapshot_every = int(snapshot_every)
        self.index = 0
        self.current: Optional[Sample] = None
        self.previous: Optional[Sample] = None
        self.forks = 0
        self.mismatches = 0
        self._ahead: Optional[Reference] = None
        self._buf: Deque[Sample] = deque()
        self._snaps: Dict[int, Reference] = {}

    # -- the future ------------------------------------------------------------------------

    def invalidate(self) -> None:
        """Forget the foreseen samples: the reference was changed (a command, a restart)."""
        self._ahead = None
        self._buf.clear()
        self._snaps.clear()

    def _refork(self) -> None:
        self.invalidate()
        self._ahead = fork(self.ref)
        self.forks += 1

    def extend(self, n: int) -> None:
        """Make sure the next ``n`` samples after the reference's last one are foreseen."""
        if self._ahead is None:
            self._refork()
        ahead, buf, every = self._ahead, self._buf, self.snapshot_every
        while len(buf) < n:
            pos, vel = ahead.tick()
            buf.append(_sample(ahead, pos, vel))
            at = self.index + len(buf)
            if every and at % every == 0:
                self._snaps[at] = fork(ahead)

    def ahead(self, k: int) -> Sample:
        """Return the sample ``k`` after the last one (1: the next); extends as needed."""
        if k == 0 and self.current is not None:
            return self.current
        self.extend(k)
        return self._buf[k - 1]

    def window(self, n: int) -> List[Sample]:
        """Return the next ``n`` samples after the last one (1 to n), as a list; extends."""
        self.extend(n)
        buf = self._buf
        return list(buf) if len(buf) == n else [buf[i] for i in range(n)]

    def before_current(self) -> Optional[Sample]:
        """Return the sample before the reference's last one (None if not known)."""
        return self.previous

    # -- driving ---------------------------------------------------------------------------

    def observe(self, position, velocity) -> None:
        """Take the sample the owner just ticked the reference to; move on by one."""
        s = _sample(self.ref, position, velocity)
        buf = self._buf
        if buf:
            head = buf.popleft()
            if head.position != s.position or head.velocity != s.velocity:
                self.mismatches += 1
                self.invalidate()
        self._snaps.pop(self.index + 1, None)
        self.index += 1
        self.previous, self.current = self.current, s

    def advance(self, n: int) -> List[Sample]:
        """
        Move the reference on by ``n`` samples; return them.

        The samples come from the fork, and the reference takes the fork's state at the last
        of them (its snapshot) instead of ticking: the same state, computed once.  Without a
        snapshot there (``n`` not a multiple of ``snapshot_every``) it ticks.
        """
        target = self.index + n
        if not self.snapshot_every or target % self.snapshot_every:
            out = []
            for _ in range(n):
                pos, vel = self.ref.tick()
                out.append(_sample(self.ref, pos, vel))
                self.index += 1
            self.invalidate()
            self._set_current(out)
            return out
        self.extend(n)
        buf = self._buf
        out = [buf.popleft() for _ in range(n)]
        snap = self._snaps.pop(target)
        for k in [k for k in self._snaps if k <= target]:
            del self._snaps[k]
        self.ref.__dict__.update(snap.__dict__)
        self.index = target
        self._set_current(out)
        return out

    def _set_current(self, out: List[Sample]) -> None:
        if len(out) >= 2:
            self.previous, self.current = out[-2], out[-1]
        elif out:
            self.previous, self.current = self.current, out[-1]


def accelerations(before: Sample, at: Sample, after: Sample, dt: float,
                  limits) -> Tuple[float, ...]:
    """
    Return the acceleration (rad/s^2) at ``at``: the central difference of the velocities.

    Within ``limits.max_acceleration`` (each difference of the limiter's velocities is; their
    mean is too, and a braking into narrowed limits is clipped to the bound in force).
    """
    out = []
    two_dt = 2.0 * dt
    for v0, v1, amax in zip(before.velocity, after.velocity, limits.max_acceleration):
        a = (v1 - v0) / two_dt
        if a - a != 0.0:  # NaN or an infinity (a - a is NaN for both)
            a = 0.0
        out.append(amax if a > amax else (-amax if a < -amax else a))
    return tuple(out)
