"""
The sync's gait gate: the gait's swing scaled about a rest pose, so that it rests with the wearer.

With the sync on, every gait source's angles ``G`` become ``rest + g * (G - rest)`` before
the blend and the limits (:meth:`cocpg_core.reference.Reference.tick`): ``g`` 0 is the rest
pose (the wearer's measured one, or the standing pose), ``g`` 1 the full gait.  While the
wearer walks ``g`` aims at ``min(1, wearer's hip swing / gait's hip swing)`` (never a swing
beyond the wearer's own; a start grows with the wearer), while the wearer stands at 0.

``g`` moves smoothly: its aim moves at most ``1 / RAMP_S`` per second and ``g`` follows the
aim through a critically damped second-order filter (``OMEGA`` rad/s), so that the output's
velocity stays continuous and its acceleration bounded (an output 30 deg from the rest pose:
at most about 30 rad/s^2 from the gate).  The rest pose is low-passed (``POSE_TAU_S``).
Inactive (the sync off) it changes nothing; :meth:`release` brings ``g`` back to 1, then it
goes inactive.
"""

from collections import deque
import math
from typing import Deque, List, Optional, Sequence

RAMP_S = 0.25       # s: the aim of g moves at most 1 per this long
OMEGA = 15.0        # rad/s: natural frequency of g's critically damped filter
POSE_TAU_S = 0.1    # s: low-pass of the rest pose the sync gives
BLOCK_S = 0.05      # s: the gait's hip range is kept per block this long
DONE = 1e-4         # g within this of its aim (and still): the fade is over


class GaitGate:
    """The gait gate of one :class:`~cocpg_core.reference.Reference` (``dt`` s a sample)."""

    def __init__(self, dt: float):
        self.dt = float(dt)
        self.active = False
        self.g, self.v, self.aim = 1.0, 0.0, 1.0
        self.walking = False
        self.swing: Optional[float] = None  # the wearer's hip swing (rad)
        self._pose_in: Optional[List[float]] = None  # deg, the rest pose asked
        self.pose: Optional[List[float]] = None       # deg, low-passed
        self._releasing = False
        self._blocks: Deque[tuple] = deque(maxlen=60)  # the gait's hips: min, max (rad)
        self._block: Optional[List[float]] = None
        self._block_t = 0.0
        self.stride_s = 1.0

    def update(self, walking: bool, swing: Optional[float],
               pose_deg: Optional[Sequence[float]], stride_s: Optional[float] = None) -> None:
        """
        Take the sync's view: ``walking``, the wearer's hip ``swing`` (rad) and rest pose.

        ``pose_deg``: 4 angles (deg) of the rest pose, or None to keep the last one; the
        first activation starts from the full gait (``g`` 1), never with a jump.
        """
        if not self.active:
            self.active, self.g, self.v, self.aim = True, 1.0, 0.0, 1.0
        self._releasing = False
        self.walking = bool(walking)
        if swing is not None and math.isfinite(swing) and swing >= 0.0:
            self.swing = float(swing)
        if pose_deg is not None:
            pose = [float(p) for p in pose_deg]
            if len(pose) == 4 and all(math.isfinite(p) for p in pose):
                self._pose_in = pose
        if stride_s is not None and math.isfinite(stride_s):
            self.stride_s = min(max(float(stride_s), 0.5), 3.0)

    def release(self) -> None:
        """Go back to the full gait (the sync goes off), then inactive."""
        if self.active:
            self._releasing = True

    def _target(self) -> float:
        if self._releasing:
            return 1.0
        if not self.walking:
            return 0.0
        gait = self.gait_swing()
        if gait is None:
            return 1.0  # just activated (the sync enabled mid-walk): the gait as it runs
        if self.swing is None or gait <= 0.0:
            return 0.0
        return min(1.0, self.swing / gait)

    def gait_swing(self) -> Optional[float]:
        """Return the gait's (ungated) hip range over the last stride (rad), or None."""
        n = max(int(round(self.stride_s / BLOCK_S)), 1)
        if len(self._blocks) < n:
            return None
        sel = list(self._blocks)[-n:]
        return max(max(b[1] for b in sel) - min(b[0] for b in sel),
                   max(b[3] for b in sel) - min(b[2] for b in sel))

    def advance(self, gait_deg: Optional[Sequence[float]], standing: Sequence[float]) -> None:
        """Advance one sample; ``gait_deg``: the gait's angles now (deg), or None."""
        if not self.active:
            return
        if gait_deg is not None:
            self._watch_ranges(gait_deg)
        target = self._target()
        step = self.dt / RAMP_S
        self.aim = min(max(target, self.aim - step), self.aim + step)
        w, dt = OMEGA, self.dt
        # Critically damped: g'' = w^2 (aim - g) - 2 w g', semi-implicit Euler.
        self.v += dt * (w * w * (self.aim - self.g) - 2.0 * w * self.v)
        self.g += dt * self.v
        want = self._pose_in if self._pose_in is not None else list(standing)
        if self.pose is None:
            self.pose = list(want)
        else:
            a = dt / (POSE_TAU_S + dt)
            self.pose = [p + a * (q - p) for p, q in zip(self.pose, want)]
        if self._releasing and abs(self.g - 1.0) < DONE and abs(self.v) < DONE:
            self.active, self.g, self.v, self._releasing = False, 1.0, 0.0, False

    def _watch_ranges(self, gait_deg: Sequence[float]) -> None:
        hips = (gait_deg[0] * math.pi / 180.0, gait_deg[1] * math.pi / 180.0)
        b = self._block
        if b is None:
            self._block = [hips[0], hips[0], hips[1], hips[1]]
            self._block_t = 0.0
            return
        b[0], b[1] = min(b[0], hips[0]), max(b[1], hips[0])
        b[2], b[3] = min(b[2], hips[1]), max(b[3], hips[1])
        self._block_t += self.dt
        if self._block_t >= BLOCK_S:
            self._blocks.append((b[0], b[1], b[2], b[3]))
            self._block = [hips[0], hips[0], hips[1], hips[1]]
            self._block_t = 0.0

    def apply(self, angles_deg: Sequence[float]) -> Sequence[float]:
        """Return a gait source's angles (deg) gated: ``rest + g * (G - rest)``."""
        if not self.active or self.pose is None:
            return angles_deg
        g, p = self.g, self.pose
        return [p[j] + g * (angles_deg[j] - p[j]) for j in range(4)]
