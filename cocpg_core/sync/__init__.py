"""
Sync with the wearer: lock the generator's stride frequency and phase to the measured hips.

Pure Python, no ROS, so that it runs offline on the recordings and in tests exactly as in
the node (docs/SYNC.md).  Designed for wearers whose hip maxima are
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

The package, one module an idea: :mod:`.config` (the parameters and their validation),
:mod:`.history` (the generator's phase per sample), :mod:`.activity` (the wearer's gait
activity: standing, starting, walking, stopping), :mod:`.events` (the causal hip-event
detector), :mod:`.steer` (what the sync asks of the reference), :mod:`.tracker` (the
estimator and its steering law).
"""

from .activity import ACTIVITY_STATES, GaitActivity
from .config import (HISTORY_SECONDS, LEAD_S, LOCK_TOLERANCE, REST_POSES, STARTUP_S, STATES,
                     SYNC_SPEC, SYNC_SPECS, SyncConfig, wrap)
from .events import HipEvents, KINDS
from .history import PhaseHistory
from .steer import map_offset, merge, Steer, SyncEvent
from .tracker import PhaseSync

__all__ = ['ACTIVITY_STATES', 'GaitActivity', 'HISTORY_SECONDS', 'HipEvents', 'KINDS', 'LEAD_S',
           'LOCK_TOLERANCE', 'map_offset', 'merge', 'REST_POSES', 'PhaseHistory', 'PhaseSync',
           'STARTUP_S', 'STATES', 'Steer', 'SYNC_SPEC', 'SYNC_SPECS', 'SyncConfig', 'SyncEvent',
           'wrap']
