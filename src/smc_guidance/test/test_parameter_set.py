"""`ros2 param set` on a running node: a bad value is refused with the reason, the old stays."""

import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from smc_guidance.smc_guidance_node import SmcGuidanceNode


@pytest.fixture
def guidance_node():
    context = Context()
    rclpy.init(context=context)
    node = SmcGuidanceNode(context=context)  # the defaults: the paper's values
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


@pytest.mark.parametrize('value, reason', [
    (0.0, 'smc_guidance_node.mass: expected a finite number > 0'),  # our check (exclusive)
    (-1.0, 'Parameter mass out of range'),                          # rclpy's range check
])
def test_bad_value_is_refused_with_its_reason(guidance_node, value, reason):
    before = guidance_node.params.config
    [result] = guidance_node.set_parameters([Parameter('mass', value=value)])
    assert not result.successful
    assert result.reason.startswith(reason), result.reason
    assert guidance_node.params.config is before
    assert guidance_node.get_parameter('mass').value == 1.0


def test_cross_parameter_rule_is_checked_on_set(guidance_node):
    [result] = guidance_node.set_parameters(
        [Parameter('disturbance_force_min', value=[0.5, -0.2, -0.15])])
    assert not result.successful
    assert 'expected <= disturbance_force_max' in result.reason


def test_good_value_takes_effect_with_a_fresh_guidance(guidance_node):
    old_law = guidance_node.guidance
    [result] = guidance_node.set_parameters(
        [Parameter('convergence_steps', value=[50, 50, 50])])
    assert result.successful, result.reason
    assert list(guidance_node.params.config.smc.convergence_steps) == [50, 50, 50]
    assert guidance_node.guidance is not old_law
