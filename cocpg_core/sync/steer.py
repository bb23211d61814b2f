"""What the sync asks of the reference (:class:`Steer`), and what it reports of an event."""

from dataclasses import dataclass
from typing import Optional

from .config import SYNC_SPEC, wrap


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
