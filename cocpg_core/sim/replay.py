"""
The sync offline: a recording replayed into the sync and the reference, sample by sample.

:class:`~cocpg_core.sync.PhaseSync` and :class:`~cocpg_core.reference.Reference` run as
the node runs them (``cocpg_node`` with ``sync.enabled``), without ROS and without transport
delay (the measurement of each sample is taken before the sample is generated):
deterministic, used by the tests and by ``benchmarks/bench_sync.py --offline``.  The replay
is that of ``daq_node`` (linear interpolation of the recording at ``speed`` times real
time); faults (dropouts, NaN, a frozen value, a clock jumping back, a stall) are injected on
the measured stream.
"""

from dataclasses import dataclass
import math
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..map_params import MapConfig
from ..params import CocpgParams
from ..reference import Reference
from ..sync import map_offset, merge, PhaseHistory, PhaseSync, STATES, SyncConfig


@dataclass
class Fault:
    """A fault on the measured stream from ``start`` for ``duration`` s (run time)."""

    # 'dropout', 'nan', 'frozen', 'clock_back', or 'stall': the generator's process stalls
    # (no sample, no measurement taken; it resumes from its state, behind the wearer by the
    # stall, as the node's sample loop re-anchors its time base)
    kind: str
    start: float
    duration: float = 0.0


class Replay:
    """The recording as daq_node plays it: ``speed`` may change at given run times."""

    def __init__(self, t_rec, angles_deg, speeds: Sequence[Tuple[float, float]],
                 start_offset: float = 0.0):
        self.t_rec = np.asarray(t_rec, float)
        self.rad = np.radians(np.asarray(angles_deg, float))
        self.speeds = sorted(speeds)  # (run time from which, speed)
        self.start_offset = start_offset

    def tau(self, t: float) -> float:
        """Return the recording time shown at run time ``t`` (s), continuous over speed steps."""
        tau, t_prev, v = self.start_offset, 0.0, 1.0
        for t_from, speed in self.speeds:
            if t_from > t:
                break
            tau += v * (t_from - t_prev)
            t_prev, v = t_from, speed
        return tau + v * (t - t_prev)

    def angles(self, t: float) -> np.ndarray:
        """Return the four replayed joint positions at run time ``t`` (s), in rad."""
        tau = self.tau(t) % self.t_rec[-1]
        return np.array([np.interp(tau, self.t_rec, self.rad[:, j]) for j in range(4)])


def simulate(replay: Replay, duration: float, sync: bool = True,
             config: Optional[SyncConfig] = None, params: Optional[CocpgParams] = None,
             rate_hz: int = 1000, meas_rate_hz: int = 1000, joint: int = 0,
             faults: Sequence[Fault] = (), start_phase: float = 0.0,
             sync_from: float = 0.0, output_map: Optional[MapConfig] = None
             ) -> Dict[str, np.ndarray]:
    """
    Run the generator for ``duration`` s against ``replay``; return the streams.

    With ``sync`` the driving joint (``joint``, 0 right hip, 1 left hip) is fed to the sync
    from run time ``sync_from``, starting from the measurements of the last
    ``config.backlog`` s before it (taken at once, as the node's reader keeps them while the
    sync is off).  Returns arrays ``t`` (s), ``ref`` (n, 4 rad), ``meas``
    (n, 4 rad, what was replayed, before faults), ``phase``, ``omega`` (Hz), ``f_hat``
    (the adapted frequency, Hz; NaN before the first), ``boost`` (the factor on the
    tracker's beta at the last event, ``PhaseSync.boost``), ``state``
    (index into ``cocpg_core.sync.STATES`` of ``PhaseSync.report``, as ``~/sync`` has it),
    ``gain`` (the gait gate's ``g``: 1 the full gait, 0 at rest), and ``events`` (rows:
    time, phase error, frequency estimate).  ``output_map``: default the node's, the harmonic map
    (``MapConfig()``); ``MapConfig(kind='paper')`` for the paper's.
    """
    config = config or SyncConfig()
    params = params or CocpgParams()
    ref = Reference(params, rate_hz, enabled=False,
                    output_map=MapConfig() if output_map is None else output_map)
    ref.reset_phase(start_phase)
    ref.set_enabled(True)
    history = PhaseHistory(rate_hz)
    ps = PhaseSync(config)
    ps.event_phase = 0.0 if joint == 0 else 0.5
    n = int(round(duration * rate_hz))
    every = max(int(round(rate_hz / meas_rate_hz)), 1)
    out = {k: np.zeros(n) for k in ('t', 'phase', 'omega', 'state', 'f_hat', 'boost',
                                    'limit_events', 'gain')}
    out['ref'], out['meas'] = np.zeros((n, 4)), np.zeros((n, 4))
    events: List[Tuple[float, float, float]] = []
    started = False
    pending = None  # the backlog's steering, applied with the next measurement
    clock_shift = 0.0
    frozen_value = None

    def store(i, t, pos, true):
        out['t'][i] = t + 1.0 / rate_hz
        out['ref'][i] = pos
        out['meas'][i] = true
        out['phase'][i] = ref.phase
        out['omega'][i] = ref.omega
        out['state'][i] = STATES.index(ps.report)
        out['gain'][i] = ref.gate.g
        out['f_hat'][i] = ps.f_hat or math.nan
        out['boost'][i] = ps.boost
        out['limit_events'][i] = ref.limit_events

    pos = None
    for i in range(n):
        t = i / rate_hz
        true = replay.angles(t)
        if pos is not None and any(f.kind == 'stall' and f.start <= t < f.start + f.duration
                                   for f in faults):
            store(i, t, pos, true)  # stalled: nothing published or taken, the last held
            continue
        if sync and t >= sync_from and not started:
            ps.start()
            started = True
            # The measurements of the last sync.backlog s, taken at once when enabling (as
            # the node does: its reader kept them while the sync was off); a dropout in
            # them is a hole in the stamps.
            ps.map_offset = map_offset(ref, ps.event_phase)
            for j in range(max(i - int(round(config.backlog * rate_hz)), 0), i, every):
                if any(f.kind == 'dropout' and f.start <= j / rate_hz < f.start + f.duration
                       for f in faults):
                    continue
                past = replay.angles(j / rate_hz)
                pending = merge(pending, ps.sample(j / rate_hz, float(past[joint]), t,
                                                   history, float(past[1 - joint]),
                                                   (past[2 + joint], past[3 - joint])))
            gate(ref, ps)
        if started and i % every == 0:
            value, stamp, skip = float(true[joint]), t + clock_shift, False
            for f in faults:
                if f.start <= t < f.start + f.duration:
                    if f.kind == 'dropout':
                        skip = True
                    elif f.kind == 'nan':
                        value = math.nan
                    elif f.kind == 'frozen':
                        frozen_value = value if frozen_value is None else frozen_value
                        value = frozen_value
                if f.kind == 'clock_back' and f.start <= t and clock_shift == 0.0:
                    clock_shift = -10.0  # the measurement clock restarts 10 s earlier
                    stamp = t + clock_shift
            if not any(f.kind == 'frozen' and f.start <= t < f.start + f.duration
                       for f in faults):
                frozen_value = None
            other = float(true[1 - joint]) if value == value else math.nan
            steer = None
            if i % 50 == 0:  # (the node sets it at each batch of events)
                ps.map_offset = map_offset(ref, ps.event_phase)
            if not skip:
                knees = (float(true[2 + joint]), float(true[3 - joint])) if value == value \
                    else None
                steer = ps.sample(stamp, value, t + clock_shift, _Shifted(history, clock_shift),
                                  other, knees)
            if i % 20 == 0:  # (the node sets it at each batch of measurements, 50 Hz)
                gate(ref, ps)
            steer = merge(pending, ps.check(t + clock_shift, ref.omega) or steer)
            pending = None
            if steer is not None:
                if steer.shift:
                    ref.rephase(steer.shift)  # (the sync has shifted the history already)
                ref.steer_omega(steer.base, steer.debt, config.omega_min, config.omega_max,
                                config.max_omega_rate, steer.max_offset)
                if ps.last_event is not None and ps.last_event.time not in (
                        e[0] for e in events[-1:]):
                    ev = ps.last_event
                    events.append((ev.time - clock_shift, ev.phase_error,
                                   ev.frequency_estimate or math.nan))
        pos, _ = ref.tick()
        history.record(t + 1.0 / rate_hz, ref.phase, ref.omega)
        store(i, t, pos, true)
    out['events'] = np.array(events).reshape(-1, 3)
    return out


def gate(ref: Reference, ps: PhaseSync) -> None:
    """Give the sync's view of the wearer to the reference's gait gate, as the node does."""
    walking, swing, pose = ps.gate()
    ref.set_gate(walking, swing, pose, 1.0 / ps.f_hat if ps.f_hat else None)


class _Shifted:
    """A PhaseHistory seen on a measurement clock ``clock`` s off the generator's."""

    def __init__(self, history: PhaseHistory, clock: float):
        self.h, self.clock = history, clock

    def latest(self):
        got = self.h.latest()
        return None if got is None else (got[0] + self.clock, got[1], got[2])

    def at(self, t):
        return self.h.at(t - self.clock)

    def shift(self, delta):
        self.h.shift(delta)


def run_times(replay: Replay, tau_rec, duration: float, rate_hz: int = 1000) -> np.ndarray:
    """Return the run times (s) at which ``replay`` shows the recording times ``tau_rec``."""
    t = np.arange(0.0, duration, 1.0 / rate_hz)
    tau = np.array([replay.tau(x) for x in t])
    end = replay.t_rec[-1]
    out = []
    for k in range(int(tau[-1] // end) + 1):  # the replay loops
        out.append(np.interp(np.asarray(tau_rec) + k * end, tau, t, left=np.nan,
                             right=np.nan))
    got = np.concatenate(out)
    return np.sort(got[np.isfinite(got)])
