"""
Stands, starts, stops and turns made from a walk, and the figures of the sync's rest on them.

The recordings hold no stops: :func:`stand_walk` splices standing into a walk (the swing
fading out over ``fade`` strides to the wearer's standing pose, with postural sway, weight
shifts and noise while standing, and fading in again from it), :func:`standing` makes
minutes of standing with sway, weight shifts, a step on the spot and single glitches, and
``turns`` shortens the hips' swings asymmetrically for a few strides.  :func:`rest_figures`
measures a run of :func:`cocpg_core.sim.simulate` on them against the known rest intervals.
"""

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..blend import smootherstep
from ..locking import hip_peaks, phase_errors, strides_to_lock

RATE = 1000.0  # Hz: the spliced recordings' rate (the replay interpolates, noise per sample)
MOVE_S = 0.5   # s: the window of "the reference's movement"
# deg: the reference moving less than this within MOVE_S is at rest (it follows the wearer's
# sway and weight shifts, low-passed, by about a degree within MOVE_S)
REST_DEG = 2.0


def _smooth(x):
    return np.vectorize(smootherstep)(x)


def sway(t, seed: int = 0, amp_deg: float = 1.5, shifts_deg: float = 3.0,
         shift_every_s: float = 15.0) -> np.ndarray:
    """
    Return postural sway and weight shifts, (n, 4) deg.

    Sway (both hips and knees together) and weight shifts.

    two sines (0.1-0.4 Hz and 0.4-0.8 Hz, random phases) of ``amp_deg`` and half of
    it; weight shifts: every about ``shift_every_s`` s, over 1 s, one hip and knee move by up
    to ``shifts_deg`` and the other hip by a third of it the other way (seeded).
    """
    rng = np.random.default_rng(seed)
    t = np.asarray(t, float)
    f1, f2 = rng.uniform(0.1, 0.4), rng.uniform(0.4, 0.8)
    p1, p2 = rng.uniform(0, 2 * np.pi, 2)
    common = amp_deg * np.sin(2 * np.pi * f1 * t + p1) + 0.5 * amp_deg * np.sin(
        2 * np.pi * f2 * t + p2)
    out = np.column_stack([common, common, 0.5 * common, 0.5 * common])
    level = np.zeros(4)
    if len(t) and shifts_deg:
        t0 = t[0] + rng.uniform(1.0, shift_every_s)
        while t0 < t[-1]:
            side = rng.integers(2)
            size = rng.uniform(0.5, 1.0) * shifts_deg * rng.choice([-1, 1])
            new = np.zeros(4)
            new[side], new[1 - side], new[2 + side] = size, -size / 3, size
            s = _smooth(np.clip((t - t0) / 1.0, 0, 1))[:, None]
            out += s * (new - level)
            level = new
            t0 += rng.uniform(0.5, 1.5) * shift_every_s
    return out


def standing(duration: float, pose_deg: Sequence[float], seed: int = 0, noise: float = 1.0,
             step_at: Optional[float] = None, glitches: Sequence[float] = ()
             ) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return ``(t, angles deg)``: ``duration`` s of standing at ``pose_deg``.

    Sway and weight shifts (:func:`sway`), white noise of ``noise`` deg on every joint; a step
    on the spot at ``step_at`` s (one hip flexes by 25 deg and its knee by 45 deg and back
    over 0.8 s); a single sample 30 deg off on the right hip at each of ``glitches`` (s).
    """
    t = np.arange(0.0, duration, 1.0 / RATE)
    a = np.asarray(pose_deg, float)[None, :] + sway(t, seed)
    if step_at is not None:
        bump = np.sin(np.pi * np.clip((t - step_at) / 0.8, 0, 1)) ** 2
        a[:, 0] += 25.0 * bump
        a[:, 2] += 45.0 * bump
    if noise:
        a += np.random.default_rng(seed + 1).normal(0.0, noise, a.shape)
    for g in glitches:
        a[int(round(g * RATE)), 0] += 30.0
    return t, a


def turns(t, angles_deg, at: Sequence[float], stride_s: float, strides: float = 3.0,
          scale: Tuple[float, float] = (0.55, 0.8)) -> np.ndarray:
    """
    Return the angles with a turn at each of ``at`` (s).

    A turn: ``strides`` strides of shortened, asymmetric hip swings (the right hip's swing
    about its mean times ``scale[0]``, the left's times ``scale[1]``, the knees' times the
    mean of the two), faded in and out over half a stride.
    """
    a = np.array(angles_deg, float)
    t = np.asarray(t, float)
    mean = a.mean(axis=0)
    for t0 in at:
        dur = strides * stride_s
        e = _smooth(np.clip((t - t0) / (0.5 * stride_s), 0, 1)) * (
            1 - _smooth(np.clip((t - t0 - dur) / (0.5 * stride_s), 0, 1)))
        for j, k in enumerate((scale[0], scale[1], sum(scale) / 2, sum(scale) / 2)):
            a[:, j] = mean[j] + (a[:, j] - mean[j]) * (1 - e * (1 - k))
    return a


def stand_walk(t_rec, angles_deg, plan: Sequence[Tuple[str, float]], stride_s: float,
               pose_deg: Optional[Sequence[float]] = None, speed: float = 1.0, seed: int = 0,
               noise: float = 1.0, fade: float = 0.75, tau0: float = 2.0
               ) -> Tuple[np.ndarray, np.ndarray, List[Tuple[float, float]], np.ndarray]:
    """
    Return ``(t, angles deg, rests, clean)``: a walk with stands spliced in, at ``RATE``.

    ``plan``: ``('stand', s)`` and ``('walk', s)`` in turn.  A walk plays the recording
    (looped; from ``tau0`` s, on from where the last walk left it) at ``speed``; it fades in
    from and out to the standing pose over ``fade`` strides (``stride_s`` of the recording,
    the swing about the pose growing or shrinking with a smootherstep: shorter first and
    last steps), within the walk's time.  The pose (default: hips 4 deg, knees 5 deg below
    the recording's means and lows) carries sway and weight shifts (:func:`sway`), every
    joint ``noise`` deg of white noise.  ``rests``: the ``(from, to)`` times (s) the wearer
    stands still, from the end of a stop's fade to the start of the next start; ``clean``:
    the angles without the noise.
    """
    t_rec = np.asarray(t_rec, float)
    rec = np.asarray(angles_deg, float)
    if pose_deg is None:
        pose_deg = (rec[:, 0].mean() - 4.0, rec[:, 1].mean() - 4.0, rec[:, 2].min() + 5.0,
                    rec[:, 3].min() + 5.0)
    pose = np.asarray(pose_deg, float)
    total = sum(d for _, d in plan)
    t = np.arange(0.0, total, 1.0 / RATE)
    out = np.repeat(pose[None, :], len(t), axis=0) + sway(t, seed)
    rests, t0, tau, end = [], 0.0, tau0, t_rec[-1]
    fade_s = fade * stride_s / speed
    for kind, dur in plan:
        sel = (t >= t0) & (t < t0 + dur)
        if kind == 'walk':
            ts = t[sel] - t0
            taus = (tau + speed * ts) % end
            walk = np.column_stack([np.interp(taus, t_rec, rec[:, j]) for j in range(4)])
            env = _smooth(ts / fade_s) * (1 - _smooth((ts - (dur - fade_s)) / fade_s))
            out[sel] = out[sel] + env[:, None] * (walk - out[sel])
            tau = (tau + speed * dur) % end
        else:
            rests.append((t0, t0 + dur))
        t0 += dur
    clean = out.copy()
    if noise:
        out += np.random.default_rng(seed + 1).normal(0.0, noise, out.shape)
    return t, out, rests, clean


def _windows(t, x, width: float) -> Tuple[np.ndarray, np.ndarray]:
    """Return window start times and the largest per-joint range within each (deg)."""
    step = 0.05
    starts = np.arange(t[0], t[-1] - width, step)
    i0 = np.searchsorted(t, starts)
    i1 = np.searchsorted(t, starts + width)
    rng = np.array([np.max(np.ptp(x[a:b], axis=0)) if b > a else 0.0 for a, b in zip(i0, i1)])
    return starts, rng


def rest_figures(out: Dict[str, np.ndarray], rests: Sequence[Tuple[float, float]],
                 walks: Sequence[Tuple[float, float]] = (), true_angles=None,
                 fade_s: float = 1.0) -> Dict[str, object]:
    """
    Return the rest and start figures of a run against the wearer's rest intervals.

    ``out``: :func:`cocpg_core.sim.simulate`'s streams; ``rests``: ``(from, to)`` run times
    (s) the wearer stands still; ``walks``: ``(from, to)`` the wearer walks steadily (no
    fade), for false stops and the lock after each start; ``true_angles``: the wearer's
    angles without noise (deg, as ``out['t']``), default the measured ones.

    - ``rest_s``: per rest, the time from the wearer's rest to the reference's: the start of
      the first MOVE_S window after which every window until the rest's end moves less than
      REST_DEG (the first rest, from the start of the run, is left out if the run starts in it);
    - ``move_deg``: the reference's largest movement within MOVE_S, from 1 s into each rest;
    - ``pose_deg``: the largest per-joint distance of the reference's mean from the wearer's
      mean pose over the same part of each rest;
    - ``lock_strides`` per walk: the stride (hip maximum of the wearer, 1 the first of the
      walk) from which every hip maximum is within 5 % of a stride of the reference's; and
      ``swing_ratio``: the reference's hip range over the wearer's from the third stride on;
    - ``false_starts`` / ``false_stops``: activity states ``walking`` entered within a rest
      (after its first second) / ``stopping`` or ``standing`` within a walk;
    - ``limit_events``: of the whole run.
    """
    from ..sync import STATES
    t, ref = out['t'], np.degrees(out['ref'])
    meas = np.degrees(out['meas']) if true_angles is None else np.asarray(true_angles)
    hip = np.radians(meas[:, 0])
    st = out['state'].astype(int)
    walking = {STATES.index(s) for s in ('acquiring', 'tracking', 'locked', 'free')}
    resting = {STATES.index(s) for s in ('stopping', 'standing')}
    res: Dict[str, object] = {'rest_s': [], 'move_deg': [], 'pose_deg': [],
                              'lock_strides': [], 'swing_ratio': [], 'false_starts': 0,
                              'false_stops': 0, 'limit_events': int(out['limit_events'][-1])}
    for a, b in rests:
        sel = (t >= a) & (t < b)
        if not sel.any():
            continue
        ts, rs = t[sel], ref[sel]
        starts, rng = _windows(ts, rs, MOVE_S)
        if a > t[0] + 0.5:
            moving = np.flatnonzero(rng >= REST_DEG)
            res['rest_s'].append(float(starts[moving[-1] + 1] - a) if len(moving) and
                                 moving[-1] + 1 < len(starts) else 0.0 if not len(moving)
                                 else float('inf'))
        late = ts >= a + 1.0
        if late.sum() > MOVE_S * RATE:
            _, rng2 = _windows(ts[late], rs[late], MOVE_S)
            res['move_deg'].append(float(rng2.max()))
            res['pose_deg'].append(float(np.max(np.abs(rs[late].mean(axis=0)
                                                       - meas[sel][late].mean(axis=0)))))
            s = st[sel][late]
            res['false_starts'] += int(np.sum(np.isin(s[1:], list(walking))
                                              & ~np.isin(s[:-1], list(walking))))
    for a, b in walks:
        s = st[(t >= a + fade_s) & (t < b - fade_s)]
        sel = (t >= a) & (t < b)
        res['false_stops'] += int(np.sum(np.isin(s[1:], list(resting))
                                         & ~np.isin(s[:-1], list(resting))))
        ev = hip_peaks(t[sel], hip[sel])
        ev = ev[(ev > a + 0.3) & (ev < b - fade_s)]
        errs = phase_errors(ev, hip_peaks(t, out['ref'][:, 0]))
        res['lock_strides'].append(strides_to_lock(errs))
        if len(ev) > 3:
            w = (t >= ev[2]) & (t < b - fade_s)
            res['swing_ratio'].append(float(np.ptp(ref[w, 0]) / np.ptp(meas[w, 0])))
    return res
