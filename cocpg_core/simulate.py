"""Offline simulation of the COCPG at a fixed rate, exactly as the node steps it."""

from dataclasses import dataclass
import sys
from typing import Optional, Sequence, Tuple

import numpy as np

from .generator import check_state, Generator
from .map_params import MapConfig
from .model import joint_angles
from .params import CocpgParams


@dataclass(frozen=True)
class Simulation:
    """
    A simulated run.

    Attributes
    ----------
    t : numpy.ndarray, shape (n,)
        Sample times in s, ``t[i] = i / rate_hz``.
    states : numpy.ndarray, shape (n, 4)
        Model states ``x1..x4`` (model coordinates).
    angles : numpy.ndarray, shape (n, 4)
        Right hip, left hip, right knee, left knee in degrees.
    guard_events : int
        Ticks in which the stiffness guard shortened a step.
    faults : int
        Ticks that failed (never expected; the state was held).

    """

    params: CocpgParams
    t: np.ndarray
    states: np.ndarray
    angles: np.ndarray
    guard_events: int
    faults: int
    output_map: Optional[MapConfig] = None  # the map of ``angles``; None: the paper's


def simulate(params: CocpgParams, duration: float, rate_hz: float,
             initial_state: Optional[Sequence[float]] = None,
             perturbations: Sequence[Tuple[float, Sequence[float]]] = (),
             progress: bool = False, output_map: Optional[MapConfig] = None) -> Simulation:
    """
    Simulate ``duration`` seconds at ``rate_hz`` with the node's fixed-step integrator.

    Parameters
    ----------
    params : CocpgParams
        The model parameters.
    duration : float
        Seconds of real time, > 0.
    rate_hz : float
        Steps (and samples) per second.
    initial_state : 4 floats, optional
        Model coordinates; default: on the locked cycle at phase 0.
    perturbations : sequence of (time_s, (d1, d2, d3, d4))
        State pulses (model coordinates) added at the first sample at or after ``time_s``.
    progress : bool
        Print progress to stderr for long runs.
    output_map : MapConfig, optional
        The output map of ``angles``; default the paper's (``joint_angles``).  The harmonic
        one is evaluated from the states with its curves at ``params.omega`` and the knobs
        of ``params`` acting from its departure (none: ``params``, cocpg_core/knobs.py).

    """
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not (
            0.0 < duration <= 86400.0):
        raise ValueError(f'duration must be in (0, 86400] s, got {duration!r}')
    gen = Generator(params, rate_hz, state=initial_state)
    n = int(round(duration * gen.rate_hz)) + 1
    pulses = sorted((float(tp), check_state(d, 'perturbation')) for tp, d in perturbations)
    t = np.arange(n) / gen.rate_hz
    report = max(n // 10, 1) if progress and n > 200000 else 0
    # Generator.step's integration, inlined (a third of the per-sample cost is the call and
    # the gait-phase counter, which a simulation does not output): the same
    # guarded RK4 step, sub-steps, fault and guard counting, so the states are the node's
    # bit for bit (tests/test_model.py::test_simulate_steps_exactly_as_the_generator).
    step, h, substeps = gen._step, gen.h, gen.substeps
    states = [None] * n
    x1, x2, x3, x4 = gen.state
    guard_events = faults = 0
    half = 0.5 / gen.rate_hz
    next_pulse = pulses[0][0] if pulses else float('inf')
    times = t.tolist()
    for i in range(n):
        if next_pulse <= times[i] + half:
            gen.state = (x1, x2, x3, x4)
            while pulses and pulses[0][0] <= times[i] + half:
                gen.perturb(pulses.pop(0)[1])
            x1, x2, x3, x4 = gen.state
            next_pulse = pulses[0][0] if pulses else float('inf')
        states[i] = (x1, x2, x3, x4)
        if i + 1 < n:
            y1, y2, y3, y4 = x1, x2, x3, x4
            guarded = False
            for _ in range(substeps):
                y1, y2, y3, y4, taken = step(y1, y2, y3, y4, h)
                if taken == 0.0:
                    break
                guarded = guarded or taken != h
            if taken == 0.0:
                faults += 1  # the state is kept, as Generator.step keeps it
            else:
                x1, x2, x3, x4 = y1, y2, y3, y4
                guard_events += guarded
        if report and (i + 1) % report == 0:
            print(f'simulated {t[i]:.1f} of {duration:g} s', file=sys.stderr, flush=True)
    states = np.array(states, dtype=float).reshape(n, 4)
    if output_map is not None and output_map.harmonic:
        from .knobs import knob_angles_array, map_knobs
        from .output_map import polar_table
        output_map = output_map.with_departure(params)
        factors, warps = map_knobs(output_map, params)
        angles = knob_angles_array(states, polar_table(gen.cycle),
                                   output_map.at(params.omega), factors, warps)
    else:
        angles = joint_angles(states.T, params).T
    return Simulation(params=params, t=t, states=states, angles=angles,
                      guard_events=guard_events, faults=faults, output_map=output_map)
