"""A COCPG stepped at a fixed rate in real time: what the node and the simulator share."""

import copy
import math
from typing import Iterable, Optional, Sequence, Tuple

import numpy as np

from .cycle import locked_cycle
from .integrate import make_rk4_step
from .model import joint_angles, joint_velocities, STATE_LIMIT
from .params import check_value, CocpgParams

RATE_MIN_HZ = 1.0      # lowest stepping rate accepted (Hz)
RATE_MAX_HZ = 100000.0  # highest stepping rate accepted (Hz)
PHASE_ANCHOR_TICKS = 10  # ticks between pulls of the phase counter towards the cycle
PHASE_ANCHOR_GAIN = 0.1  # share of the phase error removed per pull
PHASE_ANCHOR_DISTANCE = 0.02  # pull only this close to the cycle (share of its width)


def check_state(state: Iterable[float], what: str = 'state') -> Tuple[float, ...]:
    """Validate a model state: four finite numbers with ``|x_i| <= STATE_LIMIT``."""
    try:
        values = tuple(float(v) for v in state)
    except (TypeError, ValueError):
        raise ValueError(f'{what} must be 4 numbers (x1, x2, x3, x4), got {state!r}') from None
    if len(values) != 4:
        raise ValueError(f'{what} must be 4 numbers (x1, x2, x3, x4), got {len(values)}')
    for i, v in enumerate(values):
        if not math.isfinite(v) or abs(v) > STATE_LIMIT:
            raise ValueError(f'{what}: x{i + 1} = {v!r} is outside the allowed box '
                             f'[-{STATE_LIMIT:g}, {STATE_LIMIT:g}] (model coordinates)')
    return values


class Generator:
    """
    The four-state COCPG advanced by one guarded RK4 step per tick of ``1 / rate_hz`` s.

    Parameters
    ----------
    params : CocpgParams
    rate_hz : float
        Ticks per second of real time.
    state : sequence of 4 float, optional
        Initial state in model coordinates; default: on the locked cycle at ``phase``.
    phase : float, optional
        Initial gait phase (0 = right hip maximum flexion).  Without ``state`` the state is
        put on the cycle there (default 0); with ``state`` it starts the phase counter
        (default: the projection of the state onto the cycle).

    Notes
    -----
    The model-time step is ``omega * T_cycle / rate_hz``: changing ``omega`` changes only the
    speed along the cycle, so the phase stays continuous.  Changing a shape parameter keeps
    the state, which then converges to the new cycle at the rate set by gamma.

    """

    def __init__(self, params: CocpgParams, rate_hz: float,
                 state: Optional[Sequence[float]] = None, phase: Optional[float] = None):
        if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float)) or not (
                RATE_MIN_HZ <= rate_hz <= RATE_MAX_HZ):
            raise ValueError(f'rate_hz must be a number in [{RATE_MIN_HZ:g}, {RATE_MAX_HZ:g}] '
                             f'Hz, got {rate_hz!r}')
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self.ticks = 0
        self._pull = 0.0
        self.guard_events = 0
        self.faults = 0
        self._params = None
        self.set_params(params)
        if state is None:
            self._phase = 0.0 if phase is None else float(phase) % 1.0
            self.state = self.cycle.state_at(self._phase)
        else:
            self.state = check_state(state, 'initial state')
            self._phase = (self.cycle.phase_of(self.state[0], self.state[1]) if phase is None
                           else float(phase) % 1.0)

    @property
    def params(self) -> CocpgParams:
        """Return the parameters in force."""
        return self._params

    def set_params(self, params: CocpgParams) -> None:
        """Switch to new parameters; the state is kept (no jump in the state)."""
        if not isinstance(params, CocpgParams):
            raise TypeError(f'params must be CocpgParams, got {type(params).__name__}')
        if self._params is None or params.shape != self._params.shape:
            self.cycle = locked_cycle(params)
            self._step = make_rk4_step(params.shape)
        self._params = params
        h = params.omega * self.cycle.period * self.dt
        # Sub-steps per tick, fixed per configuration (deterministic): enough that RK4 stays
        # accurate on the cycle at any rate and omega.  1 at the defaults and 1 kHz.
        self.substeps = self.cycle.substeps(h)
        self.h = h / self.substeps

    def set_omega(self, omega: float) -> None:
        """
        Change only the stride frequency (Hz), keeping the state: the fast path for ramps.

        ``omega`` must lie in the validated range (``check_value``).  Only omega and the
        step size change, so this is cheap enough for every tick of a ramp or of the sync.
        """
        p = self._params
        if omega == p.omega:
            return
        new = copy.copy(p)
        object.__setattr__(new, 'omega', check_value('omega', omega))  # frozen dataclass
        self._params = new
        h = new.omega * self.cycle.period * self.dt
        self.substeps = self.cycle.substeps(h)
        self.h = h / self.substeps

    def step(self) -> bool:
        """
        Advance one tick; return False on an integrator fault (the state is then kept).

        A fault (a step that would not be finite) is not expected from any state in the
        allowed box; it is counted in ``faults`` so that a caller can go to a safe state.
        """
        x1, x2, x3, x4 = self.state
        h = self.h
        guarded = False
        advanced = 0.0
        for _ in range(self.substeps):
            x1, x2, x3, x4, taken = self._step(x1, x2, x3, x4, h)
            if taken == 0.0:
                self.ticks += 1
                self.faults += 1
                return False
            guarded = guarded or taken != h
            advanced += taken
        self.ticks += 1
        self.guard_events += guarded
        self.state = (x1, x2, x3, x4)
        # The phase counter advances with model time (exact on the cycle, continuous always).
        # Near the cycle it is pulled towards the projected phase, which absorbs the phase
        # shift a perturbation leaves; the pull never makes the phase run slower than half or
        # faster than twice its nominal speed, so the phase stays monotonic and smooth.
        nominal = advanced / self.cycle.period
        if self.ticks % PHASE_ANCHOR_TICKS == 0:
            target, dist = self.cycle.phase_and_distance(x1, x2)
            err = (target - self._phase + 0.5) % 1.0 - 0.5
            self._pull = PHASE_ANCHOR_GAIN * err / PHASE_ANCHOR_TICKS if (
                dist < PHASE_ANCHOR_DISTANCE) else 0.0
        pull = min(max(self._pull, -0.5 * nominal), nominal)
        self._phase = (self._phase + nominal + pull) % 1.0
        return True

    def derivative(self) -> np.ndarray:
        """Return ``dy/dt`` (1/s) at the current state."""
        d = self._step.field(*self.state)
        return np.asarray(d) * (self.h * self.substeps * self.rate_hz)

    def angles(self) -> np.ndarray:
        """Return the joint angles in degrees: right hip, left hip, right knee, left knee."""
        return joint_angles(self.state, self._params)

    def velocities(self) -> np.ndarray:
        """Return the joint angular velocities in deg/s, same order as :meth:`angles`."""
        return joint_velocities(self.state, self.derivative(), self._params)

    def phase(self) -> float:
        """
        Return the right leg's gait phase in [0, 1) (0 = right hip maximum flexion).

        Continuous in time: a counter advanced by model time, anchored to the cycle near it.
        """
        return self._phase

    def perturb(self, delta: Sequence[float]) -> None:
        """Add a pulse ``delta`` (model coordinates) to the state, as in Section 3.1.2."""
        d = check_state(delta, 'perturbation')
        self.state = check_state([s + v for s, v in zip(self.state, d)], 'perturbed state')
