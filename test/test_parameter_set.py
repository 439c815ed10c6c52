"""
`ros2 param set` on every node.

A bad value is refused with its reason and the old value stays in force; a good one takes effect;
what sets up the run is fixed while the node runs.

The nodes are built in this process (each on a context of its own, not spun): the set
callbacks are the ones `ros2 param set` reaches through the node's parameter services.
"""

from __future__ import annotations

import math

import pytest
from quad_sim.quad_sim_node import QuadSimNode
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from smc_guidance.attitude_pd_node import AttitudePdNode
from smc_guidance.smc_guidance_node import SmcGuidanceNode
from waypoint_manager.waypoint_manager_node import WaypointManagerNode

NODES = {'quad_sim_node': QuadSimNode, 'waypoint_manager_node': WaypointManagerNode,
         'smc_guidance_node': SmcGuidanceNode, 'attitude_pd_node': AttitudePdNode}
FIXED = 'fixed while the node runs (it sets up the run); set it in the params file'

REFUSED = [  # node, parameter, bad value, start of the reason
    ('quad_sim_node', 'mass', -1.0, 'Parameter mass out of range'),  # rclpy's range check
    ('quad_sim_node', 'mass', 0.0, 'quad_sim_node.mass: expected a finite number > 0'),
    ('quad_sim_node', 'inertia', [0.0171, -0.0171, 0.0286],
     'quad_sim_node.inertia: expected a list of 3 finite numbers each > 0'),
    ('quad_sim_node', 'max_duration', math.inf, 'Parameter max_duration out of range'),
    ('quad_sim_node', 'wind_force_min', [-0.2, -0.2, math.inf],
     'quad_sim_node.wind_force_min: expected a list of 3 finite numbers'),
    ('quad_sim_node', 'peer_grace_period', 1.0,
     'quad_sim_node.peer_grace_period: expected >= peer_timeout'),
    ('quad_sim_node', 'mass', 2.0, f'quad_sim_node.mass: {FIXED}'),
    ('waypoint_manager_node', 'waypoints', [],
     'waypoint_manager_node.waypoints: expected a non-empty list'),
    ('waypoint_manager_node', 'waypoints', [0.0, 0.0, 1.0, 2.0],
     'waypoint_manager_node.waypoints: expected a non-empty list of finite numbers whose '
     'length is a multiple of 3'),
    ('waypoint_manager_node', 'waypoints', [math.nan, 0.0, 1.0],
     'waypoint_manager_node.waypoints: expected a non-empty list'),
    ('waypoint_manager_node', 'waypoints', [0.0, 0.0, 1.0, 0.0, 0.0, 1.0],
     'waypoint_manager_node.waypoints: expected no two consecutive equal waypoints'),
    ('waypoint_manager_node', 'detection_radius', 0.0,
     'waypoint_manager_node.detection_radius: expected a finite number > 0'),
    ('waypoint_manager_node', 'detection_radius', math.nan,
     'Parameter detection_radius out of range'),
    ('waypoint_manager_node', 'sampling_time', 0.0,
     'waypoint_manager_node.sampling_time: expected a finite number > 0'),
    ('waypoint_manager_node', 'sampling_time', 0.2,
     f'waypoint_manager_node.sampling_time: {FIXED}'),
    ('smc_guidance_node', 'convergence_steps', [0, 60, 60],
     'smc_guidance_node.convergence_steps: expected a list of 3'),
    ('smc_guidance_node', 'mass', -1.0, 'Parameter mass out of range'),
    ('smc_guidance_node', 'mass', 0.0, 'smc_guidance_node.mass: expected a finite number > 0'),
    ('smc_guidance_node', 'disturbance_force_min', [0.5, -0.2, -0.15],
     'smc_guidance_node.disturbance_force_min: expected <= disturbance_force_max'),
    ('smc_guidance_node', 'sampling_time', 0.2, f'smc_guidance_node.sampling_time: {FIXED}'),
    ('attitude_pd_node', 'lockstep', False, f'attitude_pd_node.lockstep: {FIXED}'),
    ('attitude_pd_node', 'kp', math.nan, 'Parameter kp out of range'),
    ('attitude_pd_node', 'kp', 0.0, 'attitude_pd_node.kp: expected a finite number > 0'),
    ('attitude_pd_node', 'torque_limit', [1.0, 1.0],
     'attitude_pd_node.torque_limit: expected a list of 3 finite numbers'),
    ('attitude_pd_node', 'setpoint_timeout', 0.05,
     'attitude_pd_node.setpoint_timeout: expected > sampling_time'),
]


@pytest.fixture
def make_node():
    built = []

    def make(name):
        context = Context()
        rclpy.init(context=context)
        node = NODES[name](context=context)
        built.append((node, context))
        return node
    yield make
    for node, context in built:
        node.destroy_node()
        rclpy.shutdown(context=context)


@pytest.mark.parametrize('name, parameter, value, reason', REFUSED,
                         ids=[f'{n}.{p}={v}' for n, p, v, _ in REFUSED])
def test_bad_value_is_refused_with_its_reason_and_the_old_one_stays(make_node, name, parameter,
                                                                    value, reason):
    node = make_node(name)
    before_value = node.get_parameter(parameter).value
    before_config = node.params.config
    [result] = node.set_parameters([Parameter(parameter, value=value)])
    assert not result.successful
    assert result.reason.startswith(reason), result.reason
    assert '\n' not in result.reason
    assert node.get_parameter(parameter).value == before_value
    assert node.params.config is before_config


def test_thrust_bounds_refuse_f_min_above_f_max(make_node):
    node = make_node('smc_guidance_node')
    [accepted] = node.set_parameters([Parameter('thrust_max', value=12.0)])
    assert accepted.successful, accepted.reason
    [result] = node.set_parameters([Parameter('thrust_min', value=15.0)])
    assert not result.successful
    assert result.reason.startswith('smc_guidance_node.thrust_min: expected <= thrust_max')
    assert node.params.config.smc.thrust_min == 0.0


def test_a_new_mission_starts_at_w1(make_node):
    node = make_node('waypoint_manager_node')
    node.sequencer.active_index = 2   # as if w1 and w2 were detected
    node.sequencer.detection_ticks = [10, 20]
    [result] = node.set_parameters([Parameter('waypoints', value=[1.0, 1.0, 1.0, 2.0, 2.0, 2.0])])
    assert result.successful, result.reason
    assert node.sequencer.active_index == 0 and node.sequencer.detection_ticks == []
    assert node.sequencer.active_waypoint.tolist() == [1.0, 1.0, 1.0]


def test_a_new_radius_keeps_the_mission_progress(make_node):
    node = make_node('waypoint_manager_node')
    node.sequencer.active_index = 2
    node.sequencer.detection_ticks = [10, 20]
    [result] = node.set_parameters([Parameter('detection_radius', value=0.3)])
    assert result.successful, result.reason
    assert node.sequencer.config.detection_radius == 0.3
    assert node.sequencer.active_index == 2 and node.sequencer.detection_ticks == [10, 20]


def test_live_parameters_of_the_simulator_take_effect(make_node):
    node = make_node('quad_sim_node')
    [result] = node.set_parameters([Parameter('max_duration', value=60.0)])
    assert result.successful, result.reason
    assert node.run.max_duration_ns == 60_000_000_000


def test_new_guidance_parameters_take_effect_with_a_fresh_guidance(make_node):
    node = make_node('smc_guidance_node')
    old_law = node.guidance
    [result] = node.set_parameters([Parameter('convergence_steps', value=[50, 50, 50])])
    assert result.successful, result.reason
    assert list(node.params.config.smc.convergence_steps) == [50, 50, 50]
    assert node.guidance is not old_law


def test_new_pd_gains_take_effect(make_node):
    node = make_node('attitude_pd_node')
    results = node.set_parameters([Parameter('kp', value=30.0),
                                   Parameter('hover_thrust', value=9.0)])
    assert all(r.successful for r in results), results
    assert node.pd.config.kp == 30.0 and node.params.config.hover_thrust == 9.0
