"""
``offline_runner --check``, run_mission.sh's gate before any node starts.

Each rule of the parameter validation refuses a bad config file with one line naming the parameter;
and quad_sim_node's run parameters (:class:`SimRunConfig`), which the nodes judge at start.
"""

import copy
import math
import re

from mission_runner import offline_runner
import pytest
from quad_common.params import ConfigError
from quad_sim.sim_run_params import SimRunConfig
import yaml

PAPER_WAYPOINTS = [0.0, 0.0, 3.0, 3.0, 0.0, 3.0, 3.0, 3.0, 3.0, 6.0, 3.0, 3.0, 6.0, 3.0, 0.0]

# (node section, parameter, bad value, start of the message after 'offline_runner: error: ')
BAD_VALUES = [
    ('waypoint_manager_node', 'waypoints', PAPER_WAYPOINTS[:-1],
     'waypoint_manager_node.waypoints: expected a non-empty list of finite numbers whose length '
     'is a multiple of 3 (m), got ['),
    ('waypoint_manager_node', 'waypoints', [],
     'waypoint_manager_node.waypoints: expected a non-empty list'),
    ('waypoint_manager_node', 'waypoints', [0.0, 0.0, math.nan],
     'waypoint_manager_node.waypoints: expected a non-empty list of finite numbers'),
    ('waypoint_manager_node', 'waypoints', [0.0, 0.0, 3.0, 0.0, 0.0, 3.0],
     'waypoint_manager_node.waypoints: expected no two consecutive equal waypoints, '
     'got w1 = w2 = [0.0, 0.0, 3.0]'),
    ('waypoint_manager_node', 'detection_radius', 0.0,
     'waypoint_manager_node.detection_radius: expected a finite number > 0'),
    ('waypoint_manager_node', 'detection_radius', -0.5,
     'waypoint_manager_node.detection_radius: expected a finite number > 0'),
    ('/**', 'sampling_time', 0.0,
     'waypoint_manager_node.sampling_time: expected a finite number > 0 and <= 10 (s), got 0.0'),
    ('/**', 'sampling_time', math.inf, 'waypoint_manager_node.sampling_time: expected'),
    ('smc_guidance_node', 'sampling_time', -0.1, 'smc_guidance_node.sampling_time: expected'),
    ('smc_guidance_node', 'thrust_min', 20.0, 'smc_guidance_node.thrust_min: expected <= '
                                              'thrust_max (15 N), got 20 N'),
    ('smc_guidance_node', 'disturbance_force_min', [0.3, -0.2, -0.15],
     'smc_guidance_node.disturbance_force_min: expected <= disturbance_force_max'),
    ('quad_sim_node', 'wind_force_min', [-0.2, 0.3, -0.15],
     'quad_sim_node.wind_force_min: expected each element <= wind_force_max'),
    ('smc_guidance_node', 'convergence_steps', [60, 0, 60],
     'smc_guidance_node.convergence_steps: expected a list of 3 finite integers each >= 1'),
    ('smc_guidance_node', 'convergence_steps', [60, 60],
     'smc_guidance_node.convergence_steps: expected a list of 3'),
    ('smc_guidance_node', 'mass', 0.0, 'smc_guidance_node.mass: expected a finite number > 0'),
    ('quad_sim_node', 'mass', -1.0, 'quad_sim_node.mass: expected a finite number > 0'),
    ('quad_sim_node', 'mass', math.nan, 'quad_sim_node.mass: expected a finite number > 0'),
    ('quad_sim_node', 'inertia', [0.0171, 0.0, 0.0286],
     'quad_sim_node.inertia: expected a list of 3 finite numbers each > 0'),
    ('quad_sim_node', 'inertia', [0.0171, -0.0171, 0.0286], 'quad_sim_node.inertia: expected'),
    ('quad_sim_node', 'inertia', [0.0171, 0.0171], 'quad_sim_node.inertia: expected a list of 3'),
    ('quad_sim_node', 'inertia', [0.0171, math.inf, 0.0286], 'quad_sim_node.inertia: expected'),
    ('attitude_pd_node', 'kp', math.nan, 'attitude_pd_node.kp: expected a finite number > 0'),
    ('attitude_pd_node', 'torque_limit', [1.0, 1.0],
     'attitude_pd_node.torque_limit: expected a list of 3'),
    ('smc_guidance_node', 'controller', 'lqr', 'smc_guidance_node.controller: expected'),
    ('quad_sim_node', 'max_duration', 0.0, 'quad_sim_node.max_duration: expected'),
    ('quad_sim_node', 'peer_grace_period', 1.0, 'quad_sim_node.peer_grace_period: expected >= '
     'peer_timeout'),
    ('attitude_pd_node', 'lockstep', 'yes', 'attitude_pd_node.lockstep: expected'),
    ('attitude_pd_node', 'setpoint_timeout', 0.05,
     'attitude_pd_node.setpoint_timeout: expected > sampling_time'),
]


def check(path, capsys) -> tuple[int, str, str]:
    """``offline_runner --config path --check``: exit status, stdout, stderr."""
    status = offline_runner.main(['--config', str(path), '--check'])
    out = capsys.readouterr()
    return status, out.out, out.err


def test_paper_config_passes_and_nothing_is_written(paper_sections, tmp_path, capsys,
                                                    monkeypatch):
    path = tmp_path / 'paper.yaml'
    path.write_text(yaml.safe_dump(paper_sections))
    monkeypatch.chdir(tmp_path)
    assert check(path, capsys) == (0, f'{path}: valid mission configuration\n', '')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['paper.yaml']


@pytest.mark.parametrize('node, name, value, message', BAD_VALUES)
def test_check_refuses_each_bad_value_in_one_line(paper_sections, tmp_path, capsys,
                                                  node, name, value, message):
    sections = copy.deepcopy(paper_sections)
    params = sections[node]['ros__parameters']
    params[name] = value
    if name == 'thrust_min':
        params['thrust_max'] = 15.0
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(sections))
    status, out, err = check(path, capsys)
    assert (status, out) == (2, '')
    assert err.startswith('offline_runner: error: ' + message), err
    assert err.endswith('\n') and err.count('\n') == 1


@pytest.mark.parametrize('data, message', [
    (b'\xff', 'expected UTF-8 text, got byte 0xff at offset 0'),
    (b'quad_sim_node: [\n', 'malformed YAML at line 2'),
    (b'quad_sim_node:\n  mass: 1.0\n', "node 'quad_sim_node' must hold a ros__parameters mapping"),
])
def test_check_refuses_a_malformed_file_in_one_line(tmp_path, capsys, data, message):
    path = tmp_path / 'bad.yaml'
    path.write_bytes(data)
    assert check(path, capsys) == (2, '', f'offline_runner: error: {path}: {message}\n')


@pytest.mark.parametrize('name, value', [
    ('sampling_time', 0.0), ('sampling_time', -0.1), ('sampling_time', math.nan),
    ('realtime_factor', 0.0), ('realtime_factor', math.inf), ('realtime_factor', 1.0e4),
    ('max_duration', 0.0), ('max_duration', math.nan), ('max_duration', '120'),
    ('lockstep', 1), ('stop_on_mission_complete', 'true'), ('peer_timeout', 0.0),
    ('wait_for_nodes', []), ('wait_for_nodes', ['smc_guidance_node', 3]),
    ('wait_for_nodes', 'smc_guidance_node'), ('wait_for_nodes', ['']),
    ('wait_for_nodes', ['smc guidance']), ('wait_for_nodes', ['2nd_node']),
    ('wait_for_recorder', None),
    ('max_duration', 1.0e300),
])
def test_invalid_run_parameter_names_it_on_one_line(name, value):
    with pytest.raises(ConfigError) as err:
        SimRunConfig.from_params({name: value})
    assert re.fullmatch(rf'quad_sim_node\.{name}: expected .+, got .+', str(err.value))
