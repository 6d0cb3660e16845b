"""Every spec'd parameter refuses wrong types, non-finite and out-of-range values by name."""

import dataclasses
import math

import pytest

from tsm_controller.config import ControllerConfig
from tsm_estimator.config import EstimatorConfig
from tsm_msgs_py.params import ParameterError, build, flatten, iter_specs, to_flat
from tsm_plant.plant import PlantParams
from tsm_tools.scenarios import SimParams

GROUPS = {'plant': PlantParams, 'estimator': EstimatorConfig, 'controller': ControllerConfig}
SPECS = [(g, name, f) for g, cls in GROUPS.items() for name, f in iter_specs(cls)]


def bad_values(f: dataclasses.Field) -> list:
    default = f.default
    if isinstance(default, bool):
        return [1, 'yes']
    if isinstance(default, str):
        return [3.0] + ([] if f.metadata['choices'] is None else ['no-such-choice'])
    rng = f.metadata['range']
    out: list = ['abc', True]
    if isinstance(default, float):
        out += [math.nan, math.inf]
    else:
        out += [1.5]
    if rng.low is not None:
        out.append(rng.low if rng.low_open else rng.low - 1)
    if rng.high is not None:
        out.append(rng.high if rng.high_open else rng.high + 1)
    return out


@pytest.mark.parametrize('group,name,f', SPECS, ids=[f'{g}.{n}' for g, n, _ in SPECS])
def test_every_invalid_value_is_refused_by_name(group, name, f):
    cls = GROUPS[group]
    for value in bad_values(f):
        with pytest.raises(ParameterError, match=rf'parameter {name} = .* must be'):
            build(cls, {name: value})


@pytest.mark.parametrize('cls', list(GROUPS.values()))
def test_defaults_round_trip(cls):
    built = cls()
    assert build(cls, to_flat(built)) == built


def test_paper_validity_ranges():
    for name, value, words in [('friction.sigma', 0.5, '> 0.5'), ('friction.n', 0.99, '>= 1'),
                               ('joint.m', 0.0, '> 0'), ('friction.rho', 0.0, '> 0'),
                               ('friction.rho', -1.0, '> 0')]:
        with pytest.raises(ParameterError, match=rf'{name} = .*{words}'):
            build(PlantParams, {name: value})


def test_unknown_parameter_is_named():
    with pytest.raises(ParameterError, match='unknown parameter friction.sgima'):
        build(PlantParams, {'friction': {'sgima': 1.0}})


def test_cross_field_checks():
    with pytest.raises(ParameterError, match='theta_min'):
        build(PlantParams, {'configuration.theta_min': 3.0, 'configuration.theta_max': 2.0})
    with pytest.raises(ParameterError, match='m_min'):
        build(ControllerConfig, {'adaptive_backstepping.m_min': 0.5, 'adaptive_backstepping.m_max': 0.1})
    with pytest.raises(ParameterError, match='rise_time'):
        build(ControllerConfig, {'reference': {'kind': 'step', 'frequency': 1.0, 'rise_time': 0.9}})


def test_direct_construction_validates():
    from tsm_plant.friction import FrictionParams
    with pytest.raises(ParameterError, match='sigma'):
        FrictionParams(sigma=0.2)


def test_flatten_nested():
    assert flatten({'a': {'b': 1, 'c': {'d': 2}}, 'e': 3}) == {'a.b': 1, 'a.c.d': 2, 'e': 3}


def test_sim_params_accept_any_description():
    assert SimParams(description='anything').description == 'anything'
