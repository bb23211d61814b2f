"""``cocpg simulate``: the CSV it writes, its argument forms, and its one-line errors."""

from cocpg_core import analysis
import numpy as np
import pytest
from support.cli import cocpg, read_csv
import yaml

pytestmark = pytest.mark.ros

HEADER = ['time', 'right_hip', 'left_hip', 'right_knee', 'left_knee', 'x1', 'x2', 'x3', 'x4']


def test_simulate_writes_the_documented_csv_and_a_plot(tmp_path):
    out, png = tmp_path / 'g.csv', tmp_path / 'g.png'
    r = cocpg('simulate', '--duration', '5', '--rate', '500', '-o', str(out), '--plot', str(png))
    assert r.returncode == 0, r.stderr
    header, data = read_csv(out)
    assert header == HEADER
    assert data.shape == (2501, 9)
    np.testing.assert_allclose(data[:, 0], np.arange(2501) / 500.0, atol=1e-9)
    # Angles in degrees: a hip swinging tens of degrees, not radians.
    assert 30.0 < np.ptp(data[:, 1]) < 60.0
    assert abs(analysis.stride_frequency(data[:, 0], data[:, 1]) - 0.9) < 0.01
    assert png.stat().st_size > 10000 and png.read_bytes()[:4] == b'\x89PNG'


@pytest.mark.parametrize('form', ['joined', 'separate'])
def test_negative_numbers_work_in_every_form(tmp_path, form):
    out = tmp_path / 'g.csv'
    state = '-14,152,10,90'
    state_args = [f'--initial-state={state}'] if form == 'joined' else ['--initial-state', state]
    pulse_args = (['--perturb=1:-45,0,0,0'] if form == 'joined'
                  else ['--perturb', '1:-45,0,0,0'])
    r = cocpg('simulate', '--duration', '2', *state_args, *pulse_args, '--set', 'p1=-3',
              '-o', str(out))
    assert r.returncode == 0, r.stderr
    _, data = read_csv(out)
    np.testing.assert_allclose(data[0, 5:], [-14.0, 152.0, 10.0, 90.0])
    assert np.all(np.isfinite(data))
    i = int(np.searchsorted(data[:, 0], 1.0))
    assert data[i, 5] < data[i - 1, 5] - 40.0  # the pulse of -45 on x1 at t = 1 s


def test_params_file_and_set_follow_the_node_names(tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text(yaml.safe_dump({'cocpg': {'ros__parameters': {
        'omega': 1.5, 'p1': 0.0, 'rate_hz': 1000}}}))
    out = tmp_path / 'g.csv'
    # p1 is a parameter of the paper's map (the harmonic map's offsets are its c0).
    r = cocpg('simulate', '--duration', '6', '--params-file', str(params), '--set', 'p1=10',
              '--output-map', 'paper', '-o', str(out))
    assert r.returncode == 0, r.stderr
    _, data = read_csv(out)
    assert abs(analysis.stride_frequency(data[:, 0], data[:, 1]) - 1.5) < 0.01
    ref = cocpg('simulate', '--duration', '6', '--set', 'omega=1.5', '--set', 'p1=0',
                '--output-map', 'paper', '-o', str(tmp_path / 'r.csv'))
    assert ref.returncode == 0
    _, base = read_csv(tmp_path / 'r.csv')
    np.testing.assert_allclose(data[:, 1] - base[:, 1], 10.0, atol=1e-5)


def test_simulate_uses_the_harmonic_map_and_its_params(tmp_path):
    from cocpg_core.map_params import MapConfig
    from cocpg_core.output_map import curve
    out = tmp_path / 'h.csv'
    r = cocpg('simulate', '--duration', '4', '--set', 'omega=1.1', '-o', str(out))
    assert r.returncode == 0, r.stderr
    _, data = read_csv(out)
    want = curve(MapConfig().at(1.1)[2], np.arange(500) / 500)  # the default's knee at 1.1 Hz
    late = data[:, 0] > 1.0
    assert abs(data[late, 3].max() - want.max()) < 0.3
    assert abs(data[late, 3].min() - want.min()) < 0.3
    # Coefficients from a params file; cadence following switched off by --set.
    coef = [10.0, 20.0, 0.0]
    params = tmp_path / 'h.yaml'
    params.write_text(yaml.safe_dump({'cocpg': {'ros__parameters': {
        'omega': 1.1, 'harmonic.right_hip': coef, 'harmonic.left_hip': coef}}}))
    r = cocpg('simulate', '--duration', '4', '--params-file', str(params), '--set',
              'harmonic.follow_cadence=0', '-o', str(out))
    assert r.returncode == 0, r.stderr
    _, data = read_csv(out)
    assert abs(data[late, 1].max() - 30.0) < 0.1 and abs(data[late, 1].min() + 10.0) < 0.1
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump({'cocpg': {'ros__parameters': {
        'harmonic.right_knee': [1.0, 2.0]}}}))
    r = cocpg('simulate', '--params-file', str(bad), '-o', str(out))
    assert r.returncode == 2 and 'harmonic.right_knee has 2 values' in r.stderr


@pytest.mark.parametrize('args, words', [
    (['--set', 'omega=9'], 'omega'),
    (['--set', 'omgea=1'], 'omgea'),
    (['--set', 'omega'], 'NAME=VALUE'),
    (['--set', 'omega=fast'], 'not a number'),
    (['--initial-state', '1,2,3'], '4 comma-separated'),
    (['--initial-state', '1,2,3,nan'], 'x4'),
    (['--initial-state', '1,2,3,5000'], 'x4'),
    (['--perturb', '0.5'], 'T:D1,D2,D3,D4'),
    (['--perturb', '99:1,0,0,0'], 'outside the run'),
    (['--rate', '0'], '--rate'),
    (['--duration', '-1'], '--duration'),
    (['--params-file', '/nonexistent.yaml'], 'nonexistent.yaml'),
    (['--bogus'], 'unrecognized'),
])
def test_bad_argument_one_line_error_exit_2(tmp_path, args, words):
    r = cocpg('simulate', *args, '-o', str(tmp_path / 'x.csv'))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert words in lines[0]
    assert not (tmp_path / 'x.csv').exists()


def test_missing_output_is_an_error():
    r = cocpg('simulate', '--duration', '1')
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
