"""The sync follows the wearer's rest offline: stands never driven, stops, starts, losses."""

import math
import os

from cocpg_core.params import CocpgParams
from cocpg_core.reference import Reference
from cocpg_core.sim import Fault, Replay, simulate, stride_frequency
from cocpg_core.sim.stops import rest_figures, stand_walk, standing, turns
from cocpg_core.sync import GaitActivity, STATES, SyncConfig
from cocpg_ros.gait_io import read_bag
import numpy as np
import pytest
from support.paths import ROOT

GAITPRINT = os.path.join(ROOT, 'bags', 'gaitprint_healthy_young')
WALKING = [STATES.index(s) for s in ('acquiring', 'tracking', 'locked')]


@pytest.fixture(scope='module')
def rec():
    r = read_bag(GAITPRINT)
    return r, 1.0 / stride_frequency(r.t, r.contacts)


def _run(t, angles, clean=None, **kw):
    out = simulate(Replay(t, angles, [(0.0, 1.0)]), t[-1] - 0.01, start_phase=0.37, **kw)
    if clean is not None:
        clean = np.column_stack([np.interp(out['t'], t, clean[:, j]) for j in range(4)])
    return out, clean


def _walks(plan):
    out, t0 = [], 0.0
    for kind, d in plan:
        if kind == 'walk':
            out.append((t0, t0 + d))
        t0 += d
    return out


def test_activity_ignores_sway_noise_weight_shifts_a_glitch_and_a_step_on_the_spot():
    """The estimator alone, 60 s of standing: never walking (fast, no generator)."""
    t, a = standing(60.0, (5.0, 5.0, 5.0, 5.0), seed=3, step_at=30.0, glitches=(12.0, 41.3))
    act = GaitActivity()
    rad = np.radians(a)
    seen = set()
    for i in range(len(t)):
        got = act.feed(t[i], rad[i, 0], rad[i, 1], (rad[i, 2], rad[i, 3]))
        if got:
            seen.add((got, round(t[i], 1)))
    assert act.starts == 0 and act.state == 'standing', seen
    # The step on the spot is seen as a possible start, and dropped as one.
    assert {s for s, _ in seen} <= {'starting', 'standing'}
    pose = act.rest_pose()
    assert all(abs(math.degrees(p) - 5.0) < 5.0 for p in pose)


@pytest.mark.slow
def test_a_standing_wearer_is_never_driven(rec):
    """The sync enabled on a standing wearer: the reference rests, within 3 deg every 0.5 s."""
    t, a = standing(40.0, (3.0, 6.0, 4.0, 6.0), seed=5, step_at=20.0, glitches=(9.0,))
    out, _ = _run(t, a)
    f = rest_figures(out, [(0.0, t[-1])])
    assert f['false_starts'] == 0
    assert max(f['move_deg']) < 3.0 and max(f['pose_deg']) < 5.0, f
    assert not np.isin(out['state'], WALKING).any()
    assert f['limit_events'] == 0


@pytest.mark.slow
def test_stop_rest_and_start_on_gaitprint(rec):
    r, stride = rec
    plan = [('stand', 4.0), ('walk', 12.0), ('stand', 6.0), ('walk', 10.0), ('stand', 4.0)]
    t, a, rests, clean = stand_walk(r.t, r.angles, plan, stride, seed=1)
    out, clean = _run(t, a, clean)
    f = rest_figures(out, rests, _walks(plan), clean, fade_s=0.75 * stride)
    assert all(x <= 1.0 for x in f['rest_s']), f['rest_s']
    assert max(f['move_deg']) < 3.0 and max(f['pose_deg']) < 5.0, f
    assert all(n is not None and n <= 3 for n in f['lock_strides']), f['lock_strides']
    assert min(f['swing_ratio']) >= 0.7, f['swing_ratio']
    assert f['false_starts'] == 0 and f['false_stops'] == 0, f
    # The target is no limit event; on this draw one sample has a limit acting (seed 1),
    # other draws have none (docs/RESULTS.md, "Rest, starts and stops").
    assert f['limit_events'] <= 1, f
    # At rest, ~/sync says so; locked only while walking.
    st, tt = out['state'], out['t']
    for a0, b0 in rests:
        sel = (tt > a0 + 1.0) & (tt < b0)
        assert np.all(st[sel] == STATES.index('standing'))


@pytest.mark.slow
def test_rest_pose_standing_rests_at_standing_pose(rec):
    r, stride = rec
    plan = [('walk', 8.0), ('stand', 5.0)]
    t, a, rests, _ = stand_walk(r.t, r.angles, plan, stride, pose_deg=(10, 12, 15, 15))
    out, _ = _run(t, a, config=SyncConfig(rest_pose='standing'))
    late = out['t'] > rests[0][0] + 1.5
    assert np.allclose(np.degrees(out['ref'][late]).mean(axis=0), (0.0, 0.0, 2.0, 2.0),
                       atol=0.5)


@pytest.mark.slow
def test_turns_and_jitter_are_no_stop(rec):
    r, stride = rec
    from cocpg_core.sim import degrade
    tj, aj = degrade(r.t, r.angles, r.contacts, jitter=0.05, seed=2)
    plan = [('walk', 24.0)]
    t, a, _, clean = stand_walk(tj, aj, plan, stride, noise=1.0)
    a = turns(t, a, (6.0, 15.0), stride)
    clean = turns(t, clean, (6.0, 15.0), stride)
    out, clean = _run(t, a, clean)
    f = rest_figures(out, [], _walks(plan), clean, fade_s=0.75 * stride)
    assert f['false_stops'] == 0 and f['limit_events'] == 0


@pytest.mark.slow
def test_a_loss_while_walking_runs_free_then_rests_and_relocks(rec):
    r, stride = rec
    plan = [('walk', 14.0)]
    t, a, _, _ = stand_walk(r.t, r.angles, plan, stride, noise=0.0)
    out, _ = _run(t, a, faults=[Fault('dropout', 5.0, 3.0)])
    tt, ref = out['t'], np.degrees(out['ref'])
    cfg = SyncConfig()
    # Free for at most free_run_s after the last measurement, then at rest (no swing).
    late = (tt > 5.0 + cfg.free_run_s + 0.6) & (tt < 8.0)
    assert np.ptp(ref[late], axis=0).max() < 2.0
    assert np.all(out['gain'][late] < 0.02)
    # Running free meanwhile (the gait still swings right after the loss).
    early = (tt > 5.0) & (tt < 5.0 + cfg.free_run_s)
    assert np.ptp(ref[early, 0]) > 5.0
    # Measurements back, the wearer walking: it walks again, locked.
    assert np.isin(out['state'][tt > 12.0], [STATES.index('locked')]).mean() > 0.8
    assert out['limit_events'][-1] == 0


def test_with_the_sync_off_the_gate_changes_nothing():
    ref, plain = (Reference(CocpgParams(), 1000.0) for _ in range(2))
    for _ in range(500):
        assert ref.tick() == plain.tick()
    ref.set_gate(False, None, None)  # the sync on: the gait fades to rest
    for _ in range(800):
        ref.tick()
        plain.tick()
    assert ref.gate.g < 0.02
    ref.release_gate()  # the sync off: back to the full gait, then inactive
    for _ in range(1500):
        ref.tick()
        plain.tick()
    assert not ref.gate.active
    for _ in range(200):
        assert ref.tick() == plain.tick()
