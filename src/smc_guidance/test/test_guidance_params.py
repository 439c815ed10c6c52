"""Every invalid guidance or attitude parameter gives one line naming it."""

import math

import pytest
from quad_common.params import ConfigError
from smc_guidance.attitude_pd import AttitudeNodeConfig
from smc_guidance.guidance_factory import GuidanceSetup
from smc_guidance.guidance_params import GuidanceConfig


def test_defaults_are_the_paper_values():
    c = GuidanceConfig.from_params({})
    assert c.sampling_time == 0.1 and c.mass == 1.0
    assert list(c.convergence_steps) == [60, 60, 60]
    assert list(c.disturbance_force_max) == [0.2, 0.2, 0.15]


@pytest.mark.parametrize('name, value, fragment', [
    ('sampling_time', 0.0, 'sampling_time: expected a finite number > 0'),
    ('sampling_time', -0.1, 'sampling_time: expected'),
    ('sampling_time', math.nan, 'sampling_time: expected'),
    ('sampling_time', math.inf, 'sampling_time: expected'),
    ('sampling_time', 10.5, 'sampling_time: expected a finite number > 0 and <= 10 (s)'),
    ('mass', 0.0, 'mass: expected a finite number > 0'),
    ('mass', -1.0, 'mass: expected'),
    ('mass', math.inf, 'mass: expected'),
    ('mass', 'heavy', 'mass: expected'),
    ('convergence_steps', [60, 0, 60], 'convergence_steps: expected a list of 3 finite integers'),
    ('convergence_steps', [-60, 60, 60], 'convergence_steps: expected'),
    ('convergence_steps', [60, 60, 0.5], 'convergence_steps: expected'),
    ('convergence_steps', [60, math.inf, 60], 'convergence_steps: expected'),
    ('convergence_steps', [60, 60, 60, 60], 'convergence_steps: expected a list of 3'),
    ('convergence_steps', [60, 60.5, 60], 'convergence_steps: expected'),
    ('convergence_steps', [60, 60], 'convergence_steps: expected a list of 3'),
    ('disturbance_force_min', [0.0, math.nan, 0.0], 'disturbance_force_min: expected'),
    ('disturbance_force_max', 0.2, 'disturbance_force_max: expected a list of 3'),
    ('disturbance_force_max', [0.2, math.inf, 0.15], 'disturbance_force_max: expected'),
    ('control_input_limit', [1.0, 1.0], 'control_input_limit: expected a list of 3'),
    ('control_input_limit', [1.0, -1.0, 1.0], 'control_input_limit: expected'),
    ('yaw_reference', math.nan, 'yaw_reference: expected'),
    ('thrust_min', math.nan, 'thrust_min: expected'),
    ('thrust_max', -1.0, 'thrust_max: expected a finite number >= 0'),
    ('disturbance_force_min', [0.3, -0.2, -0.15],
     'disturbance_force_min: expected <= disturbance_force_max'),
    ('max_tilt', 2.0, 'max_tilt: expected'),
    ('thrust_min', 20.0, 'thrust_min: expected <= thrust_max'),
])
def test_invalid_guidance_parameter(name, value, fragment):
    values = {'thrust_max': 15.0} if name == 'thrust_min' else {}
    values[name] = value
    with pytest.raises(ConfigError) as err:
        GuidanceSetup.from_params(values)
    message = str(err.value)
    assert message.startswith(f'smc_guidance_node.{name}: expected ')
    assert fragment in message and '\n' not in message


@pytest.mark.parametrize('thrust_min, thrust_max', [(20.0, 0.0), (15.0, 15.0), (0.0, 15.0)])
def test_thrust_max_zero_means_no_upper_bound(thrust_min, thrust_max):
    c = GuidanceConfig.from_params({'thrust_min': thrust_min, 'thrust_max': thrust_max})
    assert (c.thrust_min, c.thrust_max) == (thrust_min, thrust_max)


@pytest.mark.parametrize('name, value', [
    ('kp', 0.0), ('kd', -1.0), ('kp', math.nan), ('kd', math.inf),
    ('torque_limit', [1.0, 0.0, 0.1]), ('torque_limit', [1.0, 1.0]),
    ('torque_limit', [1.0, math.nan, 0.1]), ('attitude_rate', 0.0),
    ('sampling_time', 0.0), ('sampling_time', -0.1), ('sampling_time', math.nan),
    ('lockstep', 'yes'), ('peer_timeout', 0.0), ('peer_timeout', math.inf),
])
def test_invalid_attitude_parameter(name, value):
    with pytest.raises(ConfigError, match=rf'^attitude_pd_node\.{name}: expected .+, got [^\n]+$'):
        AttitudeNodeConfig.from_params({name: value})
