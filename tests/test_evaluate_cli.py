"""``cocpg evaluate``, ``cocpg fit`` and ``cocpg reproduce`` as users run them."""

import json
import os

from cocpg_core.params import CocpgParams
from cocpg_ros.gait_io import GaitRecording, write_bag
from cocpg_ros.params_file import load_model_parameters
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from support.cli import cocpg, read_csv
from support.gaits import synthetic_gait
from support.paths import ROOT
from support.ros_helpers import joint_state, running_node

GAITPRINT_BAG = os.path.join(ROOT, 'bags', 'gaitprint_healthy_young')
RESULTS_DIR = os.path.join(ROOT, 'docs', 'results')
RESULTS_MD = os.path.join(ROOT, 'docs', 'RESULTS.md')


def _results_json():
    with open(os.path.join(RESULTS_DIR, 'results.json'), encoding='utf-8') as f:
        return json.load(f)


@pytest.mark.ros
def test_evaluate_a_recorded_reference_against_the_measured_stream(tmp_path):
    t = np.arange(0.0, 20.0, 0.005)
    meas = synthetic_gait(t)
    ref = synthetic_gait(t + 0.05)  # 50 ms ahead ...
    ref[:, 0] += 2.0                # ... and the right hip 2 deg higher
    bag = tmp_path / 'run'
    write_bag(GaitRecording(t=t + 100.0, angles=meas, contacts=None, source='test'), str(bag),
              extra=[('/cocpg/reference', GaitRecording(t=t + 100.0, angles=ref, contacts=None,
                                                        source='test'))])
    out = tmp_path / 'e.json'
    r = cocpg('evaluate', str(bag), '--no-baseline', '--json', str(out), '--plot',
              str(tmp_path / 'e.png'))
    assert r.returncode == 0, r.stderr
    assert 'recorded on /cocpg/reference' in r.stdout and 'COCPG per stride RMS' in r.stdout
    res = json.loads(out.read_text())['models']['COCPG']
    assert res['per_stride']['rms']['right_hip'] == pytest.approx(2.0, abs=0.02)
    assert res['per_stride']['rms']['left_knee'] < 0.05
    assert res['single_lag']['lag_s'] == pytest.approx(-0.05, abs=1e-3)
    assert res['single_lag']['rms']['right_hip'] == pytest.approx(2.0, abs=0.05)
    assert res['reference']['strides'] == res['per_stride']['strides'] >= 15
    assert (tmp_path / 'e.png').read_bytes()[:4] == b'\x89PNG'


@pytest.mark.ros
def test_evaluate_errors_are_one_line(tmp_path):
    r = cocpg('evaluate', str(tmp_path / 'nothing'))
    assert r.returncode == 2 and r.stderr.count('\n') == 1 and 'no such bag' in r.stderr
    r = cocpg('evaluate', GAITPRINT_BAG, '--measured', '/nope')
    assert r.returncode == 2 and 'no topic /nope' in r.stderr and 'Traceback' not in r.stderr


@pytest.mark.ros
def test_evaluate_on_the_shipped_bag_reproduces_docs_results(tmp_path):
    out = tmp_path / 'g.json'
    r = cocpg('evaluate', GAITPRINT_BAG, '--json', str(out))
    assert r.returncode == 0, r.stderr
    now = json.loads(out.read_text())
    doc = next(row for row in _results_json()['section4']
               if row['bag'].endswith('gaitprint_healthy_young'))
    for model in ('COCPG', 'ROCPG'):
        for align in ('per_stride', 'single_lag'):
            for stat in ('rms', 'max_abs'):
                for joint, v in doc['models'][model][align][stat].items():
                    assert now['models'][model][align][stat][joint] == pytest.approx(
                        v, abs=0.01), (model, align, stat, joint)
        assert now['models'][model]['reference']['forward_share'] == pytest.approx(
            doc['models'][model]['reference']['forward_share'], abs=1e-3)
    # And docs/RESULTS.md quotes them: its Section 4 table row for the COCPG.
    ps = now['models']['COCPG']['per_stride']
    with open(RESULTS_MD, encoding='utf-8') as f:
        text = f.read()
    assert f'| {ps["rms"]["right_hip"]:.2f} / {ps["rms"]["left_hip"]:.2f} |' in text


@pytest.mark.ros
def test_fit_writes_a_params_file_the_node_and_simulate_load(tmp_path):
    params = tmp_path / 'wearer.yaml'
    r = cocpg('fit', GAITPRINT_BAG, '-o', str(params))
    assert r.returncode == 0, r.stderr
    assert 'fit quality (deg)' in r.stdout and 'per stride RMS' in r.stdout
    assert 'round 3 of 3' in r.stderr  # progress
    assert 'sync.phase_offset:' in params.read_text()
    values = load_model_parameters(str(params))
    p = CocpgParams(**values)
    assert p.omega == pytest.approx(0.887, abs=0.005)
    # Refused without --force; then simulate and the node take it.
    again = cocpg('fit', GAITPRINT_BAG, '-o', str(params))
    assert again.returncode == 2 and 'exists already' in again.stderr
    csv = tmp_path / 'sim.csv'
    r = cocpg('simulate', '--params-file', str(params), '--duration', '3', '-o', str(csv))
    assert r.returncode == 0, r.stderr
    _, data = read_csv(csv)
    assert np.all(np.isfinite(data))
    with running_node('--params-file', str(params)) as (proc, probe):
        ref = probe.record(JointState, '/cocpg/reference', joint_state)
        probe.wait_for(lambda: len(probe.snapshot(ref)) > 50, 30.0, 'references')
        client = probe.params()
        got = probe.get_params(client, 'omega', 'b', 'd11', 'right_hip_gain', 'sync.phase_offset')
        assert got[:4] == pytest.approx([p.omega, p.b, p.d11, p.right_hip_gain])
        assert -0.5 <= got[4] <= 0.5
    assert 'Traceback' not in proc.stderr_text


def _assert_close(a, b, where=''):
    if isinstance(a, dict):
        assert sorted(a) == sorted(b), where
        for k in a:
            _assert_close(a[k], b[k], f'{where}.{k}')
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_close(x, y, f'{where}[{i}]')
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=1e-6, abs=1e-9), where
    else:
        assert a == b, where


@pytest.mark.ros
def test_reproduce_sections_3_match_docs_results(tmp_path):
    r = cocpg('reproduce', str(tmp_path), '--bags')
    assert r.returncode == 0, r.stderr
    now = json.loads((tmp_path / 'results.json').read_text())
    doc = _results_json()
    for key in ('time_ratio', 'single', 'sweeps'):
        _assert_close(now[key], doc[key], key)
    for png in ('time_ratio_b.png', 'section3_1.png', 'section3_2.png'):
        assert (tmp_path / png).read_bytes()[:4] == b'\x89PNG'


@pytest.mark.core
def test_results_md_holds_the_output_of_reproduce_unchanged():
    with open(RESULTS_MD, encoding='utf-8') as f:
        text = f.read()
    block = text.split('<!-- reproduce:begin', 1)[1].split('-->', 1)[1]
    block = block.split('<!-- reproduce:end -->', 1)[0]
    with open(os.path.join(RESULTS_DIR, 'results.md'), encoding='utf-8') as f:
        generated = f.read().split('\n', 1)[1]
    assert block.strip() == generated.strip()


@pytest.mark.ros
def test_evaluate_skip_leaves_the_blend_in_of_a_recorded_reference_out_of_its_errors(tmp_path):
    t = np.arange(0.0, 20.0, 0.005)
    meas = synthetic_gait(t)
    ref = synthetic_gait(t)
    ref[t < 1.5] *= (t[t < 1.5] / 1.5)[:, None]  # a blend-in from standing (zero) over 1.5 s
    bag = tmp_path / 'run'
    write_bag(GaitRecording(t=t + 100.0, angles=meas, contacts=None, source='test'), str(bag),
              extra=[('/cocpg/reference', GaitRecording(t=t + 100.0, angles=ref, contacts=None,
                                                        source='test'))])
    rms = {}
    for skip in ('0', '1.5'):
        out = tmp_path / f'e{skip}.json'
        r = cocpg('evaluate', str(bag), '--no-baseline', '--skip', skip, '--json', str(out))
        assert r.returncode == 0, r.stderr
        with open(out, encoding='utf-8') as f:
            rms[skip] = json.load(f)['models']['COCPG']['per_stride']['rms']
    assert 'the first 1.5 s left out' in r.stdout
    assert max(rms['1.5'].values()) < 0.5 < max(rms['0'].values()), rms
    r = cocpg('evaluate', str(bag), '--no-baseline', '--skip', '-1')
    assert r.returncode != 0 and '--skip must be' in r.stderr and 'Traceback' not in r.stderr
