"""
A node given a params file with a key it does not declare logs an error naming it.

Each of the four mission nodes is started with the paper mission plus a section holding a
typo of one of its parameters, as a user would write it; the node must say so (an error
line with the node and the key), while the keys of the shared ``/**`` section, which every
node receives whether or not it declares them, stay silent.
"""

from __future__ import annotations

import pytest

from support.processes import LoggedProcess, logs

LOG_TIMEOUT_S = 120   # a node's start on a loaded 2-core machine (rclpy import, declare)

TYPOS = [('waypoint_manager', 'waypoint_manager_node', 'detection_radus'),
         ('quad_sim', 'quad_sim_node', 'physics_rat'),
         ('smc_guidance', 'smc_guidance_node', 'convergence_step'),
         ('smc_guidance', 'attitude_pd_node', 'kpp')]


@pytest.mark.parametrize('package, node, key', TYPOS, ids=[t[1] for t in TYPOS])
def test_an_undeclared_key_is_logged_as_an_error(package, node, key, ros_env, ros_executable,
                                                 repo_root, tmp_path):
    extra = tmp_path / 'typo.yaml'
    extra.write_text(f'{node}:\n  ros__parameters:\n    {key}: 1.0\n')
    process = LoggedProcess(node, [
        ros_executable(package, node), '--ros-args', '--params-file',
        repo_root / 'config/paper_mission.yaml', '--params-file', extra], ros_env)
    try:
        expected = f'{node}.{key}: unknown parameter'
        assert process.wait_for_line(expected, LOG_TIMEOUT_S), logs(process)
        line = next(text for text in process.lines if expected in text)
        assert '[ERROR]' in line, line
        shared = ('sampling_time', 'attitude_rate', 'gravity', 'lockstep', 'peer_timeout')
        assert not any(f'.{name}: unknown' in text for text in process.lines
                       for name in shared), logs(process)
    finally:
        if process.interrupt(20) is None:
            process.kill()
