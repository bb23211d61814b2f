"""CocpgParams: validation with errors that name the parameter and its range."""

import dataclasses
import math
import os

from cocpg_core.params import CocpgParams, PARAM_SPECS, SPECS
from cocpg_ros.params_file import load_model_parameters, ParamsFileError
import pytest
from support.paths import ROOT
import yaml


def test_defaults_are_the_specs_defaults():
    p = CocpgParams()
    assert p.as_dict() == {s.name: s.default for s in PARAM_SPECS}


@pytest.mark.parametrize('spec', PARAM_SPECS, ids=lambda s: s.name)
@pytest.mark.parametrize('bad', ['low', 'high', math.nan, math.inf, -math.inf, True, '1.0',
                                 None])
def test_bad_value_names_parameter_and_range(spec, bad):
    if bad == 'low':
        bad = spec.low - max(abs(spec.low) * 0.01, 1e-3)
    elif bad == 'high':
        bad = spec.high + max(abs(spec.high) * 0.01, 1e-3)
    with pytest.raises(ValueError) as e:
        CocpgParams(**{spec.name: bad})
    msg = str(e.value)
    assert spec.name in msg
    assert f'{spec.low:g}' in msg and f'{spec.high:g}' in msg


@pytest.mark.parametrize('spec', PARAM_SPECS, ids=lambda s: s.name)
def test_range_ends_and_integers_accepted(spec):
    assert CocpgParams(**{spec.name: spec.low}).as_dict()[spec.name] == spec.low
    assert CocpgParams(**{spec.name: spec.high}).as_dict()[spec.name] == spec.high
    if spec.low <= round(spec.default) <= spec.high:
        v = CocpgParams(**{spec.name: int(round(spec.default))}).as_dict()[spec.name]
        assert isinstance(v, float)


def test_frozen_and_replace_validates():
    p = CocpgParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.omega = 2.0
    assert p.replace(omega=2.0).omega == 2.0
    with pytest.raises(ValueError, match='omega'):
        p.replace(omega=30.0)
    with pytest.raises(KeyError, match='omgea'):
        p.replace(omgea=1.0)


def test_sigma_must_be_negative():
    # The sign of sigma picks anti-phase (negative) or in-phase (positive) hips; a walking
    # gait needs anti-phase, so positive values are outside the range.
    assert SPECS['sigma'].high < 0.0
    with pytest.raises(ValueError, match='sigma'):
        CocpgParams(sigma=0.5)


def test_shipped_params_file_holds_the_documented_defaults():
    path = os.path.join(ROOT, 'config', 'cocpg.yaml')
    loaded = load_model_parameters(path)
    assert loaded == {s.name: s.default for s in PARAM_SPECS}


def _write(tmp_path, doc):
    path = tmp_path / 'p.yaml'
    path.write_text(yaml.safe_dump(doc) if not isinstance(doc, str) else doc)
    return str(path)


def test_params_file_errors_name_file_and_problem(tmp_path):
    bad_value = _write(tmp_path, {'cocpg': {'ros__parameters': {'omega': 9.0}}})
    with pytest.raises(ParamsFileError, match=r'p\.yaml.*omega = 9\.0.*\[0\.1, 3\]'):
        load_model_parameters(bad_value)
    unknown = _write(tmp_path, {'cocpg': {'ros__parameters': {'omgea': 1.0}}})
    with pytest.raises(ParamsFileError, match="unknown parameter 'omgea'"):
        load_model_parameters(unknown)
    other_node = _write(tmp_path, {'daq': {'ros__parameters': {'omega': 1.0}}})
    with pytest.raises(ParamsFileError, match="no section for node 'cocpg'"):
        load_model_parameters(other_node)
    with pytest.raises(ParamsFileError, match='not valid YAML'):
        load_model_parameters(_write(tmp_path, 'cocpg: [unclosed'))
    with pytest.raises(ParamsFileError, match='cannot read'):
        load_model_parameters(str(tmp_path / 'missing.yaml'))
    nan = _write(tmp_path, 'cocpg:\n  ros__parameters:\n    d11: .nan\n')
    with pytest.raises(ParamsFileError, match='d11'):
        load_model_parameters(nan)


def test_params_file_wildcard_and_node_section_merge(tmp_path):
    path = _write(tmp_path, {'/**': {'ros__parameters': {'omega': 1.2, 'b': 10.0}},
                             'cocpg': {'ros__parameters': {'omega': 1.5, 'rate_hz': 1000}}})
    assert load_model_parameters(path) == {'omega': 1.5, 'b': 10.0}
