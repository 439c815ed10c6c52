"""PlantConfig: the paper's values load; each invalid input gives a one-line ConfigError."""

import math
import re

import pytest
from quad_common.params import ConfigError
from quad_sim.measurement_params import MEASUREMENT_PARAMS
from quad_sim.plant_params import PLANT_PARAMS, PlantConfig, RPM_TO_RAD_PER_S
from quad_sim.sim_run_params import SIM_RUN_PARAMS

SHARED = {'attitude_rate', 'gravity'}


def test_schema_covers_the_yaml_section_and_defaults_are_its_values(paper_values):
    names = {spec.name for spec in PLANT_PARAMS}
    run_names = {spec.name for spec in SIM_RUN_PARAMS + MEASUREMENT_PARAMS}  # not the plant
    yaml_names = set(paper_values) - {'use_sim_time'} - run_names
    assert names == yaml_names
    assert SHARED <= names
    for spec in PLANT_PARAMS:
        assert spec.default == paper_values[spec.name], spec.name
        # no unit: a switch or a name
        assert spec.unit or spec.kind is bool or spec.name in ('seed', 'wind_model'), spec.name
        assert spec.description and spec.source, spec.name


def test_paper_values_convert_to_si_and_integer_ns(paper_config):
    c = paper_config
    assert (c.physics_step_ns, c.attitude_step_ns, c.wind_period_ns) == (
        1_000_000, 2_000_000, 100_000_000)   # 1 kHz, 500 Hz, T = 0.1 s
    # 10000 rpm = 10000 * 2 pi / 60 rad/s; one rounding of a product: 1e-15 relative
    assert math.isclose(c.max_rotor_speed, 1047.1975511965977, rel_tol=1e-15)
    assert c.inertia == (0.0171, 0.0171, 0.0286)
    assert (c.mass, c.gravity, c.seed) == (1.0, 9.81, 0)


def test_defaults_alone_equal_the_yaml(paper_config):
    assert PlantConfig.from_params({}) == paper_config


@pytest.mark.parametrize('overrides, parameter', [
    ({'mass': 0.0}, 'mass'),
    ({'mass': -1.0}, 'mass'),
    ({'mass': math.nan}, 'mass'),
    ({'mass': math.inf}, 'mass'),
    ({'mass': [1.0]}, 'mass'),
    ({'inertia': [0.0171, 0.0, 0.0286]}, 'inertia'),
    ({'inertia': [-0.0171, 0.0171, 0.0286]}, 'inertia'),
    ({'inertia': [0.0171, 0.0171]}, 'inertia'),
    ({'inertia': [0.0171, math.inf, 0.0286]}, 'inertia'),
    ({'inertia': [0.0171, 0.0171, math.nan]}, 'inertia'),
    ({'inertia': [0.0171, 0.0171, 0.0286, 0.0]}, 'inertia'),
    ({'inertia': [[0.0171], [0.0171], [0.0286]]}, 'inertia'),
    ({'inertia': 0.0171}, 'inertia'),
    ({'physics_rate': math.inf}, 'physics_rate'),
    ({'physics_rate': 500.0}, 'physics_rate'),
    ({'physics_rate': 2.0e9}, 'physics_rate'),         # a step of 0.5 ns: no whole ns
    ({'attitude_rate': 0.0}, 'attitude_rate'),
    ({'attitude_rate': 300.0}, 'attitude_rate'),       # 3.333 ms is not a whole number of 1 ms
    ({'attitude_rate': 2000.0}, 'attitude_rate'),      # shorter than the physics step
    ({'wind_period': 0.015}, 'wind_period'),           # 1.5 attitude steps
    ({'wind_period': 1.0e300}, 'wind_period'),         # beyond int64 ns
    ({'wind_period': 1.0e-12}, 'wind_period'),         # rounds to 0 ns
    ({'wind_force_min': [0.3, -0.2, -0.15]}, 'wind_force_min'),  # above max
    ({'wind_force_min': [0.1, -0.2, -0.15]}, 'wind_force_min'),  # 0 not inside
    ({'wind_force_max': [0.2, -0.1, 0.15], 'wind_force_min': [-0.2, -0.3, -0.15]},
     'wind_force_max'),
    ({'wind_force_max': [0.2, 0.2]}, 'wind_force_max'),
    ({'wind_covariance': [0.01, -0.01, 0.005625]}, 'wind_covariance'),
    ({'wind_covariance': [0.01, math.nan, 0.005625]}, 'wind_covariance'),
    ({'motor_time_constant': -0.01}, 'motor_time_constant'),
    ({'motor_time_constant': 0.0005}, 'motor_time_constant'),  # below the 1 ms physics step
    ({'ideal_attitude': 1}, 'ideal_attitude'),
    ({'ground_contact': 'off'}, 'ground_contact'),
    ({'thrust_coefficient': 0.0}, 'thrust_coefficient'),
    ({'moment_coefficient': -7.5e-7}, 'moment_coefficient'),
    ({'arm_length': 0.0}, 'arm_length'),
    ({'max_rotor_speed': 2000.0}, 'max_rotor_speed'),  # 4 k_f w_max^2 = 5.5 N < m g
    ({'seed': -1}, 'seed'),
    ({'seed': 1.5}, 'seed'),
    ({'gravity': 0.0}, 'gravity'),
    ({'initial_position': [0.0, 0.0, -0.1]}, 'initial_position'),
    ({'initial_position': [0.0, 0.0]}, 'initial_position'),
    ({'initial_yaw': 'north'}, 'initial_yaw'),
    ({'wind_model': 'storm'}, 'wind_model'),           # not one of gaussian, gust, slow
    ({'wind_model': 1}, 'wind_model'),
])
def test_invalid_input_names_the_parameter_on_one_line(paper_values, overrides, parameter):
    with pytest.raises(ConfigError) as err:
        PlantConfig.from_params({**paper_values, **overrides})
    message = str(err.value)
    assert re.fullmatch(rf'quad_sim_node\.{parameter}( period)?: expected .+, got .+', message), \
        message  # one line: '.' matches no newline


def test_huge_rotor_speed_does_not_overflow_the_hover_check(paper_values):
    # 4 k_f omega^2 once raised OverflowError above about 1e155 rpm
    config = PlantConfig.from_params({**paper_values, 'max_rotor_speed': 1.0e200})
    assert config.max_rotor_speed == 1.0e200 * RPM_TO_RAD_PER_S


def test_zero_width_wind_axis_and_zero_covariance_are_valid(paper_values):
    config = PlantConfig.from_params({**paper_values, 'wind_force_min': [-0.2, 0.0, -0.15],
                                      'wind_force_max': [0.2, 0.0, 0.15],
                                      'wind_covariance': [0.0, 0.01, 0.005625]})
    assert config.wind_force_min[1] == config.wind_force_max[1] == 0.0


@pytest.mark.parametrize('model', ['gaussian', 'gust', 'slow'])
def test_wind_model_is_one_of_three(paper_values, model):
    assert PlantConfig.from_params({**paper_values, 'wind_model': model}).wind_model == model
    assert PlantConfig.from_params({}).wind_model == 'gaussian'  # the paper's, by default
